"""DecAIRL vs DecPPO training throughput with the same generator settings on the same env.

``DecAIRL(OnionSortingVecEnv(32), demos)`` with its defaults, and ``DecPPO`` built with exactly the
generator's arguments (``DEFAULT_GEN_KWARGS``, ``n_steps=128``, ``DEFAULT_POLICY_KWARGS``) learning from the
env reward. Runs alternate (DecPPO, DecAIRL, DecPPO, ...); each times one ``learn()`` of ``--steps`` env steps
(construction excluded). Reported: the median steps/s of each, the median of the per-pair ratios
DecAIRL/DecPPO (goal >= 0.8), and one DecAIRL round's time split (rollout, discriminator and relabel, policy
update) from cProfile.

    python -m benchmarks.dec_airl_vs_dec_ppo [--pairs 7] [--steps 65536]

Writes ``benchmarks/results/dec_airl_vs_dec_ppo.json``.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import platform
import pstats
import statistics
import time
from pathlib import Path
from typing import Any

import torch as th

from sb3_decairl import DecAIRL, DecPPO
from sb3_decairl.dec_airl.dec_airl import DEFAULT_GEN_KWARGS, DEFAULT_POLICY_KWARGS
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from sb3_decairl.tasks import record_onion_demos

RESULTS = Path(__file__).parent / "results"
N_ENVS = 32


def build(kind: str, demos: Any, seed: int) -> tuple[Any, DecPPO]:
    """The model to time and its DecPPO (the generator, for DecAIRL)."""
    env = OnionSortingVecEnv(N_ENVS, seed=seed)
    if kind == "dec_airl":
        trainer = DecAIRL(env, demos, seed=seed)
        return trainer, trainer.gen_algo
    kwargs = {**DEFAULT_GEN_KWARGS, "n_steps": 4096 // N_ENVS}
    model = DecPPO("DecMlpPolicy", env, policy_kwargs=dict(DEFAULT_POLICY_KWARGS), seed=seed, **kwargs)
    return model, model


def timed_learn(kind: str, demos: Any, steps: int, seed: int) -> float:
    model, _ = build(kind, demos, seed)
    start = time.perf_counter()
    model.learn(steps)
    return steps / (time.perf_counter() - start)


def round_split(demos: Any, seed: int) -> dict[str, float]:
    """Seconds per round in the rollout, the discriminator + relabel hook and the policy update (cProfile)."""
    trainer, gen = build("dec_airl", demos, seed)
    rounds = 8
    profiler = cProfile.Profile()
    profiler.enable()
    trainer.learn(rounds * gen.n_steps * N_ENVS)
    profiler.disable()
    stats = pstats.Stats(profiler)
    cumulative = {f"{func[0].split('/')[-1]}:{func[2]}": row[3] for func, row in stats.stats.items()}  # type: ignore[attr-defined]

    def seconds(name: str) -> float:
        return sum(v for k, v in cumulative.items() if k.endswith(name)) / rounds

    hook = seconds("dec_airl.py:_relabel")
    rollout = seconds("dec_ppo.py:collect_rollouts") - hook
    update = seconds("dec_ppo.py:train")
    return {"rollout_s": rollout, "discriminator_and_relabel_s": hook, "policy_update_s": update}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--pairs", type=int, default=7, help="alternating run pairs")
    parser.add_argument("--steps", type=int, default=65_536, help="env steps per timed learn()")
    parser.add_argument("--output", default=str(RESULTS / "dec_airl_vs_dec_ppo.json"))
    args = parser.parse_args()
    th.set_num_threads(1)
    demos = record_onion_demos(n_pairs=10_000, seed=0)
    timed_learn("dec_airl", demos, 4096, seed=99)  # warm-up (imports, allocator)
    speeds: dict[str, list[float]] = {"dec_ppo": [], "dec_airl": []}
    for pair in range(args.pairs):
        for kind in ("dec_ppo", "dec_airl"):
            speeds[kind].append(timed_learn(kind, demos, args.steps, seed=pair))
        print(f"pair {pair}: DecPPO {speeds['dec_ppo'][-1]:,.0f} steps/s, DecAIRL {speeds['dec_airl'][-1]:,.0f} steps/s",
              flush=True)
    ratios = [a / p for a, p in zip(speeds["dec_airl"], speeds["dec_ppo"])]
    result = {
        "what": "DecAIRL / DecPPO training steps per second, same generator settings, OnionSortingVecEnv(32), "
                "runs alternating, one torch thread",
        "generator": {**DEFAULT_GEN_KWARGS, "n_steps": 4096 // N_ENVS, "policy_kwargs": DEFAULT_POLICY_KWARGS},
        "steps_per_run": args.steps,
        "dec_ppo_steps_per_s": speeds["dec_ppo"],
        "dec_airl_steps_per_s": speeds["dec_airl"],
        "median_dec_ppo": statistics.median(speeds["dec_ppo"]),
        "median_dec_airl": statistics.median(speeds["dec_airl"]),
        "ratios": ratios,
        "median_ratio": statistics.median(ratios),
        "goal": 0.8,
        "dec_airl_round_split": round_split(demos, seed=0),
        "machine": {"python": platform.python_version(), "torch": th.__version__, "threads": th.get_num_threads()},
    }
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    print(json.dumps({k: result[k] for k in ("median_dec_ppo", "median_dec_airl", "median_ratio", "dec_airl_round_split")},
                     indent=2))


if __name__ == "__main__":
    main()
