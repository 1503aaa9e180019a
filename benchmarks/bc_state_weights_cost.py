"""What the behaviour-cloning term's draw modes cost: DecAIRL's training throughput with ``bc_state_weights="visited"``
against ``"uniform"`` (and ``"balanced"``), side by side.

``DecAIRL(OnionSortingVecEnv(32, seed=i), demos, seed=i, bc_state_weights=m)`` with 10k demonstration pairs and the
other package defaults; the modes alternate within each round of runs, each run timing one ``learn()`` of ``--steps``
env steps (construction excluded), one torch thread. Reported: each run's steps/s and, per mode, the median over the
rounds of its ratio to the ``"uniform"`` run of the same round.

    python -m benchmarks.bc_state_weights_cost [--rounds 5] [--steps 65536]

Writes ``benchmarks/results/bc_state_weights_cost.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import torch as th

from benchmarks.bc_term_cost import steps_per_second
from sb3_decairl.tasks import record_onion_demos

RESULTS = Path(__file__).resolve().parent / "results"
MODES = ("uniform", "visited", "balanced")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5, help="rounds of alternating runs (default: %(default)s)")
    parser.add_argument("--steps", type=int, default=65_536, help="env steps per timed learn() (default: %(default)s)")
    args = parser.parse_args()
    if args.rounds < 1 or args.steps < 1:
        raise ValueError(f"--rounds and --steps must be >= 1, got {args.rounds} and {args.steps}")
    th.set_num_threads(1)
    demos = record_onion_demos(n_pairs=10_000, seed=0)
    rounds = []
    for i in range(args.rounds):
        speeds = {mode: steps_per_second(demos, i, 1.0, args.steps, bc_state_weights=mode) for mode in MODES}
        rounds.append({"seed": i, "steps_per_s": speeds,
                       "ratio_to_uniform": {m: speeds[m] / speeds["uniform"] for m in MODES[1:]}})
        print(f"round {i}: " + ", ".join(f"{m} {s:.0f} steps/s" for m, s in speeds.items()), flush=True)
    result = {"what": __doc__.splitlines()[0], "steps": args.steps, "rounds": rounds,
              "median_ratio_to_uniform": {m: statistics.median(r["ratio_to_uniform"][m] for r in rounds)
                                          for m in MODES[1:]}}
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / "bc_state_weights_cost.json"
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"median ratio to uniform: {result['median_ratio_to_uniform']} -> {out}")


if __name__ == "__main__":
    main()
