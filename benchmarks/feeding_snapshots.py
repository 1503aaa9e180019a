"""Learning curve of a feeding DecAIRL run from its snapshots, and model selection on held-out demonstrations.

Run ``python -m benchmarks.feeding_snapshots runs/feeding_dec_airl_checkpoint_*.zip [--episodes 12]``.

For every snapshot (written by ``train_feeding_dec_airl.py`` every ``--checkpoint-freq`` steps, with its
``_vecnormalize.pkl``):

- held-out demonstration fit, with no env reward: the mean squared error of the deterministic joint action
  against the scripted expert's on ``--held-out-pairs`` pairs recorded from other seeds than the training
  demonstrations, and the mean negative log-likelihood of those actions; the snapshot with the lowest error
  is the oracle-free choice (``selected_on_held_out_demos``);
- for diagnosis only (it reads the true reward, which an IRL method does not have): the mean episode reward,
  steps, adverse contacts and food eaten of ``--episodes`` deterministic episodes (no perception offset).

Writes ``--output`` (JSON).
"""

from __future__ import annotations

import argparse
import json
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import torch as th

from benchmarks.train_feeding_dec_airl import load_for_evaluation

from sb3_decairl.demos import JointDemos
from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.evaluation import evaluate_team
from sb3_decairl.envs.feeding import FeedingEnv
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert


def held_out_fit(model: Any, demos: JointDemos) -> dict[str, float]:
    """Deterministic-action MSE and mean negative log-likelihood of the held-out expert actions."""
    actions, _ = model.predict(demos.obs, deterministic=True)
    obs = demos.obs
    vec_normalize = getattr(model, "vec_normalize", None)
    if vec_normalize is not None:
        obs = vec_normalize.normalize_obs(obs)
    policy = model.policy
    with th.no_grad():
        _, log_prob, _ = policy.evaluate_actions(th.as_tensor(obs, dtype=th.float32), th.as_tensor(demos.acts))
    return {"held_out_action_mse": float(np.mean((actions - demos.acts) ** 2)),
            "held_out_nll": float(-log_prob.mean())}


def _steps_of(path: Path) -> int:
    match = re.search(r"_(\d+)\.zip$", path.name)
    return int(match.group(1)) if match else -1


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description="feeding DecAIRL snapshots: held-out demo fit and episode reward")
    parser.add_argument("snapshots", nargs="+")
    parser.add_argument("--held-out-pairs", type=int, default=2000)
    parser.add_argument("--held-out-seed", type=int, default=1000)
    parser.add_argument("--episodes", type=int, default=12, help="diagnostic episodes per snapshot (0: none)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--output", default="runs/feeding_snapshots.json")
    args = parser.parse_args(argv)
    th.set_num_threads(1)
    venv = make_joint_vec_env(FeedingEnv, n_envs=2, seed=args.held_out_seed)
    held_out = JointDemos.record(venv, FeedingScriptedExpert(venv.envs), n_pairs=args.held_out_pairs,
                                 seed=args.held_out_seed)
    venv.close()
    rows = []
    for path in sorted((Path(p) for p in args.snapshots), key=_steps_of):
        model = load_for_evaluation(path)
        row: dict[str, Any] = {"snapshot": path.name, "timesteps": int(model.num_timesteps), **held_out_fit(model, held_out)}
        if args.episodes > 0:
            env = make_joint_vec_env(FeedingEnv, n_envs=4, seed=args.seed)
            res = evaluate_team(env, model, n_episodes=args.episodes, seed=args.seed, adverse_key="adverse",
                                count_keys=("food_eaten",), count_mode="last")
            env.close()
            row.update({k: float(res[k]) for k in ("mean_reward", "mean_steps", "mean_adverse")})
            row["mean_food_eaten"] = float(np.mean(res["food_eaten"]))
        rows.append(row)
        print(json.dumps(row), flush=True)
    best = min(rows, key=lambda r: r["held_out_action_mse"])
    result = {"held_out_pairs": args.held_out_pairs, "held_out_seed": args.held_out_seed,
              "diagnostic_episodes": args.episodes, "snapshots": rows,
              "selected_on_held_out_demos": best["snapshot"]}
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(json.dumps(result, indent=2))
    os.replace(tmp, out)
    print("selected on held-out demos:", best["snapshot"])
    return result


if __name__ == "__main__":
    main()
