"""Env steps per second of onion sorting: PettingZoo env, joint env in a DummyVecEnv, batched VecEnv.

Run ``python -m benchmarks.env_throughput``. Actions are uniformly random valid actions (drawn from the
masks outside the timed region); only ``step`` calls are timed. Every configuration is measured
``--repeats`` times, interleaved, and the median is reported. Writes
``benchmarks/results/env_throughput.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.envs import OnionSortingEnv, OnionSortingVecEnv

RESULTS = Path(__file__).parent / "results" / "env_throughput.json"


def _masked_choice(masks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A uniformly random valid joint action per row of joint masks ``[n, 12]``."""
    u = rng.random(masks.shape) * masks
    return np.stack([u[:, :6].argmax(1), u[:, 6:].argmax(1)], axis=1)


def bench_parallel_env(n_steps: int, seed: int) -> float:
    """Joint steps per second of the PettingZoo env (random valid actions, reset on episode end)."""
    env = OnionSortingEnv()
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    elapsed = 0.0
    for _ in range(n_steps):
        masks = np.concatenate([env.action_mask("robot"), env.action_mask("human")])[None]
        a = _masked_choice(masks, rng)[0]
        start = time.perf_counter()
        env.step({"robot": int(a[0]), "human": int(a[1])})
        if not env.agents:
            env.reset()
        elapsed += time.perf_counter() - start
    return n_steps / elapsed


def bench_vec_env(make: Callable[[], object], n_envs: int, n_steps: int, seed: int) -> float:
    """Joint steps per second (summed over copies) of a VecEnv with ``action_masks`` support."""
    venv = make()
    venv.seed(seed)
    venv.reset()
    rng = np.random.default_rng(seed)
    get_masks = venv.action_masks if isinstance(venv, OnionSortingVecEnv) else (lambda: np.stack(venv.env_method("action_masks")))
    elapsed = 0.0
    for _ in range(n_steps):
        actions = _masked_choice(get_masks(), rng)
        start = time.perf_counter()
        venv.step(actions)
        elapsed += time.perf_counter() - start
    venv.close()
    return n_envs * n_steps / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--joint-steps", type=int, default=60_000, help="about this many joint steps per measurement")
    args = parser.parse_args()
    torch.set_num_threads(1)

    def dummy(n: int) -> Callable[[], object]:
        return lambda: make_joint_vec_env("sb3_decairl/OnionSorting-v0", n_envs=n)

    def batched(n: int) -> Callable[[], object]:
        return lambda: OnionSortingVecEnv(n)

    total = args.joint_steps
    configs: dict[str, Callable[[int], float]] = {
        "pettingzoo_env": lambda seed: bench_parallel_env(total // 4, seed),
        "dummy_vec_env_1": lambda seed: bench_vec_env(dummy(1), 1, total // 4, seed),
        "dummy_vec_env_64": lambda seed: bench_vec_env(dummy(64), 64, max(total // 4 // 64, 20), seed),
        "onion_vec_env_1": lambda seed: bench_vec_env(batched(1), 1, total // 4, seed),
        "onion_vec_env_64": lambda seed: bench_vec_env(batched(64), 64, max(total // 64, 50), seed),
        "onion_vec_env_1024": lambda seed: bench_vec_env(batched(1024), 1024, max(4 * total // 1024, 100), seed),
    }
    raw: dict[str, list[float]] = {name: [] for name in configs}
    for repeat in range(args.repeats):
        for name, run in configs.items():
            raw[name].append(run(repeat))
    median = {name: statistics.median(values) for name, values in raw.items()}
    ratios = {
        "onion_vec_env_1024 / dummy_vec_env_1": median["onion_vec_env_1024"] / median["dummy_vec_env_1"],
        "onion_vec_env_1024 / dummy_vec_env_64": median["onion_vec_env_1024"] / median["dummy_vec_env_64"],
        "onion_vec_env_64 / dummy_vec_env_64": median["onion_vec_env_64"] / median["dummy_vec_env_64"],
        "dummy_vec_env_1 / pettingzoo_env": median["dummy_vec_env_1"] / median["pettingzoo_env"],
    }
    print(f"{'configuration':<24}{'median joint steps/s':>22}{'min':>14}{'max':>14}")
    for name, values in raw.items():
        print(f"{name:<24}{median[name]:>22,.0f}{min(values):>14,.0f}{max(values):>14,.0f}")
    for name, value in ratios.items():
        print(f"{name:<40}{value:>10.1f}x")
    result = {
        "unit": "joint env steps per second (summed over copies), random valid actions, step() timed only",
        "repeats": args.repeats,
        "median": median,
        "raw": raw,
        "ratios": ratios,
        "targets": {"onion_vec_env_1024_min": 1_000_000, "ratio_vs_dummy_min": 50},
        "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(),
                    "loadavg_at_end": list(os.getloadavg())},
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    tmp = RESULTS.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result, indent=2))
    tmp.replace(RESULTS)
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
