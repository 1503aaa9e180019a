"""The cost of checking every env step during training (``sb3_decairl.common.env_checks``): DecPPO and DecAIRL on the
batched onion line (32 envs) with the checks on and off, alternating runs, median ratio.

Run::

    python -m benchmarks.env_checks_cost [--pairs 7] [--timesteps 65536] [--vec-env batched|dummy]

``--vec-env dummy`` trains on a ``DummyVecEnv`` of 32 joint env copies of the onion line's PettingZoo env instead:
the checks there include each copy's (``EnvCopyChecks``) and each agent's (``JointEnv``), off in the unchecked runs.

Writes ``benchmarks/results/env_checks_cost.json``: each run's seconds and the median of checked / unchecked.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import torch

from sb3_decairl import DecAIRL, DecPPO
from sb3_decairl.common import env_checks, joint_env
from sb3_decairl.common.compat import stack_description
from sb3_decairl.common.files import write_json
from sb3_decairl.dec_ppo import dec_ppo as dec_ppo_module
from sb3_decairl.dec_airl.dec_airl import DEFAULT_GEN_KWARGS, DEFAULT_POLICY_KWARGS, DEFAULT_ROLLOUT_SIZE
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from sb3_decairl.tasks import record_onion_demos

RESULTS = Path(__file__).resolve().parent / "results"
CHECKS = ("observations", "rewards", "dones", "action_masks")
#: what is switched off in the unchecked runs besides the batch's checks: (module or class, name, stand-in)
OTHER_CHECKS = ((dec_ppo_module, "install_copy_checks", lambda *args, **kwargs: 0),
                (joint_env.JointEnv, "_check_parts", lambda *args, **kwargs: None),
                (joint_env, "mask_error", lambda *args, **kwargs: None))


def _make_env(vec_env: str):
    if vec_env == "batched":
        return OnionSortingVecEnv(n_envs=32, seed=0)
    from stable_baselines3.common.vec_env import DummyVecEnv

    return joint_env.make_joint_vec_env("sb3_decairl/OnionSorting-v0", n_envs=32, seed=0, vec_env_cls=DummyVecEnv)


def _timed(kind: str, checked: bool, timesteps: int, demos, vec_env: str = "batched") -> float:
    saved = {name: getattr(env_checks.EnvStepChecker, name) for name in CHECKS}
    others = [(owner, name, getattr(owner, name)) for owner, name, _ in OTHER_CHECKS]
    if not checked:
        for name in CHECKS:
            setattr(env_checks.EnvStepChecker, name, lambda *args, **kwargs: None)
        for owner, name, stand_in in OTHER_CHECKS:
            setattr(owner, name, stand_in)
    try:
        env = _make_env(vec_env)
        if kind == "dec_ppo":  # the generator's settings in DecAIRL (rounds of 4,096 steps)
            model = DecPPO("DecMlpPolicy", env, seed=0, policy_kwargs=DEFAULT_POLICY_KWARGS,
                           **{**DEFAULT_GEN_KWARGS, "n_steps": DEFAULT_ROLLOUT_SIZE // env.num_envs})
        else:
            model = DecAIRL(env, demos, seed=0)
        start = time.perf_counter()
        model.learn(timesteps)
        return time.perf_counter() - start
    finally:
        for name, method in saved.items():
            setattr(env_checks.EnvStepChecker, name, method)
        for owner, name, original in others:
            setattr(owner, name, original)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=7, help="alternating (checked, unchecked) pairs per trainer")
    parser.add_argument("--timesteps", type=int, default=65_536)
    parser.add_argument("--vec-env", choices=("batched", "dummy"), default="batched",
                        help="the batched onion VecEnv (default) or a DummyVecEnv of joint env copies")
    parser.add_argument("--output", default=str(RESULTS / "env_checks_cost.json"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    demos = record_onion_demos(n_pairs=2000, seed=0)
    result: dict = {"stack": stack_description(), "timesteps": args.timesteps, "pairs": args.pairs,
                    "vec_env": args.vec_env}
    for kind in ("dec_ppo", "dec_airl"):
        _timed(kind, True, 8192, demos, args.vec_env)  # warm-up
        runs = []
        for i in range(args.pairs):
            order = (True, False) if i % 2 == 0 else (False, True)
            times = {checked: _timed(kind, checked, args.timesteps, demos, args.vec_env) for checked in order}
            runs.append({"checked_s": times[True], "unchecked_s": times[False], "ratio": times[True] / times[False]})
        ratio = statistics.median(r["ratio"] for r in runs)
        result[kind] = {"runs": runs, "median_ratio": ratio, "median_overhead_percent": 100 * (ratio - 1)}
        print(f"{kind}: checked / unchecked median {ratio:.4f} ({100 * (ratio - 1):+.2f}%) over {args.pairs} pairs")
    write_json(args.output, result)
    print(f"-> {args.output}")
    return result


if __name__ == "__main__":
    main()
