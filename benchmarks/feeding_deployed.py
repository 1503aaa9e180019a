"""Feeding in the paper's deployment condition (Table 1): saved trainers evaluated with and without the 0.1 offset on
what the robot perceives of the human, 100 episodes each, beside the scripted expert.

Run::

    python -m benchmarks.feeding_deployed --model NAME=PATH [--model NAME=PATH ...] [--episodes 100] \
        [--output benchmarks/results/feeding_deployed.json]

Each model is loaded with ``train_feeding_dec_airl.load_for_evaluation`` (its observation statistics applied) and run
by ``evaluate_team`` on raw observations; a model whose actors read the global state acts, for the robot, on the state
as the robot perceives it (``feeding.deployed_team``), as in the paper. The expert reads the simulator, so the offset
cannot change it.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.feeding import OFFSETS, deployed_team, evaluate, summary, tests
from benchmarks.train_feeding_dec_airl import load_for_evaluation

from sb3_decairl.common.files import write_json
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

RESULTS = Path(__file__).resolve().parent / "results"


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", default=[], metavar="NAME=PATH", required=True)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--eval-envs", type=int, default=4)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--output", default=str(RESULTS / "feeding_deployed.json"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    result: dict[str, Any] = {"episodes": args.episodes, "seed": args.seed, "offsets": OFFSETS}
    t = time.perf_counter()
    raw = {"expert": evaluate(lambda venv: FeedingScriptedExpert(venv.envs), args.episodes, args.seed, args.eval_envs)}
    for item in args.model:
        name, path = item.split("=", 1)
        model = load_for_evaluation(path)
        raw[name] = evaluate(lambda venv, m=model: deployed_team(m, venv), args.episodes, args.seed, args.eval_envs)
    for name, by_offset in raw.items():
        result[name] = {cond: summary(res) for cond, res in by_offset.items()}
        for cond, res in result[name].items():
            print(f"{name:>24s} {cond:>11s}: reward {res['mean_reward']:7.1f}  steps {res['mean_steps']:6.1f}  "
                  f"adverse {res['mean_adverse']:5.1f}  food {np.mean(res['food_eaten']):4.2f}")
    expert = result["expert"]
    for name in [n for n in raw if n != "expert"]:
        for cond in OFFSETS:
            mine, theirs = result[name][cond], expert[cond]
            mine["reward_ratio_to_expert"] = mine["mean_reward"] / theirs["mean_reward"]
            mine["steps_ratio_to_expert"] = mine["mean_steps"] / theirs["mean_steps"]
            mine["wilcoxon_vs_expert"] = tests(mine, theirs)
    result["seconds"] = time.perf_counter() - t
    write_json(args.output, result)
    print(f"-> {args.output} ({result['seconds']:.0f} s)")
    return result


if __name__ == "__main__":
    main()
