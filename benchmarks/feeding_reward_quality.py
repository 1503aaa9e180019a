"""Is the reward Dec-AIRL learned on feeding a reward? ``reward_quality`` of saved feeding trainers.

Each model (``--model NAME=PATH``) is loaded with the recipe's training env (``FEEDING_TRAINING_ENV_KWARGS``, 4 copies,
seed 77) and the recipe's demonstrations, then checked on 1,000 demonstration states: the expert's joint action
against 10 uniformly random ones under ``g``, and the discriminator's labels on expert rows and on 2,048 of the
learner's own transitions (``sb3_decairl.evaluation.reward_quality``).

Run::

    python -m benchmarks.feeding_reward_quality --model NAME=PATH [--model ...] [--demos runs/feeding_demos.npz] \
        [--output-name feeding_reward_quality]
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import torch

from benchmarks.repo_paths import display_path

from sb3_decairl.algorithms import load_trainer
from sb3_decairl.common.files import write_json
from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.demos import JointDemos
from sb3_decairl.envs.feeding.training import FEEDING_TRAINING_ENV_KWARGS
from sb3_decairl.evaluation import reward_quality

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", default=[], metavar="NAME=PATH", required=True)
    parser.add_argument("--demos", default=str(ROOT / "runs" / "feeding_demos.npz"))
    parser.add_argument("--output-name", default="feeding_reward_quality")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    demos = JointDemos.load(args.demos)
    result: dict[str, Any] = {"what": __doc__.splitlines()[0], "demos": display_path(Path(args.demos)), "models": {}}
    for item in args.model:
        name, path = item.split("=", 1)
        env = make_joint_vec_env("sb3_decairl/Feeding-v0", n_envs=4, seed=77, env_kwargs=FEEDING_TRAINING_ENV_KWARGS)
        trainer = load_trainer(path, env=env, demos=demos)
        report = reward_quality(trainer, demos, env=env, n_states=1000, gen_steps=2048, seed=0)
        env.close()
        result["models"][name] = {"path": path, **report}
        print(f"{name:>28s}: expert ranked first {report['expert_ranked_first']:.3f}, above an alternative "
              f"{report['expert_above_alternative']:.3f}, its classifier on expert rows {report['disc_acc_expert']:.2f}, "
              f"on the learner's {report['disc_acc_gen']:.2f}", flush=True)
    write_json(ROOT / "benchmarks" / "results" / f"{args.output_name}.json", result)
    return result


if __name__ == "__main__":
    main()
