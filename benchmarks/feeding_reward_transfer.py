"""Reward transfer on feeding: does the reward a saved Dec-AIRL feeding trainer learned train a FRESH learner?

For each learner seed ``s`` and reward (``--rewards``), a fresh ``DecPPO`` with the DecPPO feeding entry of
``zoo_configs/dec_ppo.yml`` (the settings that reach the scripted expert's reward on the env's reward in 200k steps,
``benchmarks/train_feeding_expert.py``; observations and env rewards under ``VecNormalize`` as the entry says) is
trained from scratch for ``--timesteps`` env steps on the clean feeding env, with:

- ``g_maxent``: the learned common reward ``g(s, a)`` of ``--model`` under the maximum-entropy objective it was learned
  for, ``g(s, a) - sum_i log pi_i(a_i | s_i)`` with the learner's own log-probs
  (``reward_fn_of(trainer, entropy_bonus=True)`` through DecPPO's ``reward_fn`` hook): the env's reward never
  reaches it;
- ``f_maxent``: the same with the shaped ``f = g + gamma (1 - terminated) h(s') - h(s)``
  (``reward_fn_of(trainer, shaped=True, entropy_bonus=True)``);
- ``env``: the env's true reward (the control: the same learner and budget).

The learner's TRUE reward is then measured on ``--episodes`` clean episodes (env seeds ``10_000 + i``, one env,
deterministic) beside the scripted expert's on the same episodes, and the untrained learner's as the floor. Each
finished (reward, seed) run is appended to ``<output-name>_runs.jsonl`` and skipped when the script is run again.

Run::

    python -m benchmarks.feeding_reward_transfer --model benchmarks/results/feeding_dec_airl_separate_net_seed0.zip \
        [--seeds 0 1 2] [--rewards g_maxent f_maxent env] [--timesteps 200000] [--episodes 50]

Writes ``benchmarks/results/<output-name>.json`` (per reward: each seed, the median and the worst seed, as a share
of the way from the untrained learner to the expert) and ``<output-name>_runs.jsonl``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.feeding_failures import run_seeded_episodes
from benchmarks.repo_paths import display_path
from benchmarks.train_feeding_expert import _NormalizedPolicy, build_model, load_config

from sb3_decairl.algorithms import load_trainer
from sb3_decairl.common.files import write_json
from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.demos import JointDemos
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert
from sb3_decairl.envs.feeding.training import FEEDING_TRAINING_ENV_KWARGS
from sb3_decairl.interop.imitation import reward_fn_of

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
REWARDS = ("g_maxent", "f_maxent", "env")
EVAL_SEED = 10_000


def _measure(policy_factory: Any, episodes: int) -> dict[str, Any]:
    out = run_seeded_episodes(policy_factory, range(EVAL_SEED, EVAL_SEED + episodes), offset=0.0)
    return {k: out[k] for k in ("mean_reward", "median_reward", "mean_steps", "mean_adverse", "failed_episodes",
                                "n_episodes")}


def run_one(trainer: Any, reward: str, seed: int, timesteps: int, episodes: int) -> dict[str, Any]:
    """Train one fresh learner on ``reward`` and measure its true reward before and after."""
    reward_fn = None if reward == "env" else reward_fn_of(trainer, shaped=reward == "f_maxent", entropy_bonus=True)
    learner = build_model(load_config(), seed=1_000 + seed, reward_fn=reward_fn)
    untrained = _measure(lambda venv: _NormalizedPolicy(learner, learner.get_vec_normalize_env()), episodes)
    start = time.perf_counter()
    learner.learn(timesteps)
    seconds = time.perf_counter() - start
    trained = _measure(lambda venv: _NormalizedPolicy(learner, learner.get_vec_normalize_env()), episodes)
    learner.get_env().close()
    return {"reward": reward, "seed": seed, "timesteps": int(learner.num_timesteps), "train_seconds": round(seconds, 1),
            "untrained": untrained, **trained}


def summarize(rows: list[dict[str, Any]], expert_reward: float) -> dict[str, Any]:
    """Per reward: each seed's true reward and its share of the way from the untrained learner to the expert."""
    table: dict[str, Any] = {}
    for reward in sorted({row["reward"] for row in rows}):
        mine = sorted((row for row in rows if row["reward"] == reward), key=lambda row: row["seed"])
        shares = [(row["mean_reward"] - row["untrained"]["mean_reward"])
                  / (expert_reward - row["untrained"]["mean_reward"]) for row in mine]
        table[reward] = {"seeds": [row["seed"] for row in mine],
                         "mean_reward": [row["mean_reward"] for row in mine],
                         "failed_episodes": [row["failed_episodes"] for row in mine],
                         "share_of_way": shares, "median_share": float(np.median(shares)),
                         "worst_share": float(np.min(shares)),
                         "median_ratio_to_expert": float(np.median([row["mean_reward"] for row in mine]) / expert_reward)}
    return table


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True, help="a saved DecAIRL feeding trainer (zip)")
    parser.add_argument("--demos", default=str(ROOT / "runs" / "feeding_demos.npz"),
                        help="the trainer's demonstrations (loading a trainer needs them)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--rewards", nargs="+", choices=REWARDS, default=["g_maxent", "env"])
    parser.add_argument("--timesteps", type=int, default=200_000)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--output-name", default="feeding_reward_transfer")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    runs_path = RESULTS / f"{args.output_name}_runs.jsonl"
    done = [json.loads(line) for line in runs_path.read_text().splitlines()] if runs_path.exists() else []
    env = make_joint_vec_env("sb3_decairl/Feeding-v0", n_envs=4, seed=77, env_kwargs=FEEDING_TRAINING_ENV_KWARGS)
    trainer = load_trainer(args.model, env=env, demos=JointDemos.load(args.demos))
    for seed in args.seeds:
        for reward in args.rewards:
            if any(row["reward"] == reward and row["seed"] == seed and row["timesteps"] >= args.timesteps for row in done):
                continue
            row = run_one(trainer, reward, seed, args.timesteps, args.episodes)
            print(f"{reward:>9s} seed {seed}: true reward {row['untrained']['mean_reward']:.1f} -> "
                  f"{row['mean_reward']:.1f} ({row['failed_episodes']} failed) in {row['train_seconds']:.0f} s", flush=True)
            done.append(row)
            with runs_path.open("a", encoding="utf-8") as f:
                f.write(json.dumps(row) + "\n")
    env.close()
    expert = _measure(lambda venv: FeedingScriptedExpert(venv.envs), args.episodes)
    result = {"what": __doc__.splitlines()[0], "model": display_path(Path(args.model)), "timesteps": args.timesteps,
              "episodes": args.episodes, "scripted_expert": expert,
              "table": summarize(done, expert["mean_reward"]), "runs": done}
    for reward, entry in result["table"].items():
        print(f"{reward:>9s}: true reward {entry['mean_reward']}, share of the way from untrained to the expert "
              f"({expert['mean_reward']:.1f}): median {entry['median_share']:.3f}, worst {entry['worst_share']:.3f}")
    write_json(RESULTS / f"{args.output_name}.json", result)
    return result


if __name__ == "__main__":
    main()
