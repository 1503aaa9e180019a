"""What the behaviour-cloning term costs: DecAIRL's training throughput with ``bc_coef=1.0`` (the default) against
``bc_coef=0`` (the paper's method), side by side.

``DecAIRL(OnionSortingVecEnv(32, seed=i), demos, seed=i, bc_coef=c)`` with 10k demonstration pairs; runs alternate
(``bc_coef=0``, ``bc_coef=1``, ...), each timing one ``learn()`` of ``--steps`` env steps (construction excluded),
one torch thread. Reported: each run's steps/s and the median of the per-pair ratios (with / without).

    python -m benchmarks.bc_term_cost [--pairs 5] [--steps 65536]

Writes ``benchmarks/results/bc_term_cost.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import torch as th

from sb3_decairl import DecAIRL
from sb3_decairl.envs import OnionSortingVecEnv
from sb3_decairl.tasks import record_onion_demos

RESULTS = Path(__file__).resolve().parent / "results"


def steps_per_second(demos, seed: int, bc_coef: float, steps: int, **kwargs) -> float:
    """Env steps per second of one ``learn(steps)`` of ``DecAIRL(..., bc_coef=bc_coef, **kwargs)`` on the onion line."""
    trainer = DecAIRL(OnionSortingVecEnv(32, seed=seed), demos, seed=seed, bc_coef=bc_coef, **kwargs)
    start = time.perf_counter()
    trainer.learn(steps)
    return trainer.num_timesteps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=5, help="alternating run pairs (default: %(default)s)")
    parser.add_argument("--steps", type=int, default=65_536, help="env steps per timed learn() (default: %(default)s)")
    args = parser.parse_args()
    th.set_num_threads(1)
    demos = record_onion_demos(n_pairs=10_000, seed=0)
    pairs = []
    for i in range(args.pairs):
        without = steps_per_second(demos, i, 0.0, args.steps)
        with_term = steps_per_second(demos, i, 1.0, args.steps)
        pairs.append({"seed": i, "bc_coef_0_steps_per_s": without, "bc_coef_1_steps_per_s": with_term,
                      "ratio": with_term / without})
        print(f"pair {i}: bc_coef=0 {without:.0f} steps/s, bc_coef=1 {with_term:.0f} steps/s, ratio {with_term / without:.3f}",
              flush=True)
    result = {"what": __doc__.splitlines()[0], "steps": args.steps, "pairs": pairs,
              "median_ratio": statistics.median(p["ratio"] for p in pairs)}
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "bc_term_cost.json").write_text(json.dumps(result, indent=2))
    print(f"median ratio (bc_coef=1 / bc_coef=0): {result['median_ratio']:.3f} -> {RESULTS / 'bc_term_cost.json'}")


if __name__ == "__main__":
    main()
