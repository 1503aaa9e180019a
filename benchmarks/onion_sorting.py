"""Dec-AIRL against its MMDP ablation on the onion line (the paper's Figure 6 and adverse-interaction counts).

For each number of demonstration pairs, method (``local`` = Dec-AIRL, ``global`` = the MMDP ablation
whose actors read the global state) and seed: train DecAIRL with its default settings for exactly
``--timesteps`` env steps, then measure, on the policies training returned (end of budget): LBA per agent
(held-out demonstration states, expert-reachable joint states), adverse interactions (over the 2,304
combinations and the reachable joint states) and rollout reward, each without and with perception noise
(``--eps``). Also: training from noisy demonstrations (5% of state labels and 5% of action labels
corrupted), and the wall-clock time to LBA 0.95 and 1.0 of the default settings at 10k pairs, measured
one run at a time (``--timing-seeds`` runs, nothing else started by this script).

Best-moment figures (the highest reachable-state LBA seen during training, and when LBA 1.0 was first
reached) need the optimal policy, which no user has: they are reported apart, under ``best_moment``, and
never used to stop or select.

    python benchmarks/onion_sorting.py            # full run
    python benchmarks/onion_sorting.py --quick    # small smoke version

Writes ``benchmarks/results/onion_sorting.json`` and ``benchmarks/results/onion_sorting.png``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import pathlib
import time
from typing import Any

import numpy as np

RESULTS = pathlib.Path(__file__).resolve().parent / "results"
AGENTS = ("robot", "human")


def _run(job: dict[str, Any]) -> dict[str, Any]:
    """One training run and its evaluation (executed in a worker process)."""
    import torch

    torch.set_num_threads(1)
    from stable_baselines3.common.callbacks import BaseCallback

    from sb3_decairl import DecAIRL
    from sb3_decairl.common.callbacks import LBACallback
    from sb3_decairl.common.metrics import evaluate_team
    from sb3_decairl.envs.onion_model import JOINT_OBS
    from sb3_decairl.envs.onion_sorting import OnionSortingExpert, OnionSortingVecEnv
    from sb3_decairl.tasks import onion_action_masks, onion_perceiving_team, onion_static_metrics, record_onion_demos

    class WallClockLimit(BaseCallback):
        def __init__(self, seconds: float) -> None:
            super().__init__()
            self.seconds = seconds

        def _on_training_start(self) -> None:
            self.start = time.perf_counter()

        def _on_step(self) -> bool:
            return time.perf_counter() - self.start < self.seconds

    seed = job["seed"]
    demos = record_onion_demos(n_pairs=max(job["pairs"], 1000), seed=seed).subsample(job["pairs"], seed=seed)
    if job["noisy_demos"]:
        blocks = {agent: [4, 4, 3, 2] for agent in AGENTS}
        demos = demos.corrupt(0.05, 0.05, seed=seed, onehot_blocks=blocks)
    held_out = record_onion_demos(n_pairs=2000, seed=10_000 + seed)
    masks = onion_action_masks(held_out.obs)
    tracker = LBACallback(held_out.obs, held_out.acts, held_out.layout, masks, eval_freq=1)
    expert = OnionSortingExpert()
    reachable = JOINT_OBS[expert.reachable_state_indices()]
    # Stop once every expert-reachable joint state gets the expert's action (= every reachable local state,
    # since the policies are decentralized): the goal's "LBA 1.0 on all reachable local states".
    reach_tracker = LBACallback(
        reachable, expert.predict(reachable)[0], held_out.layout, onion_action_masks(reachable), eval_freq=1,
        target=1.0 if job["stop_at_reachable_lba"] else None,
    )
    trainer = DecAIRL(OnionSortingVecEnv(32, seed=seed), demos, seed=seed, policy_kwargs={"actor_obs": job["actor_obs"]})
    start = time.perf_counter()
    trainer.learn(job["timesteps"], callback=[tracker, reach_tracker, WallClockLimit(job["max_seconds"])])
    wall = time.perf_counter() - start
    out: dict[str, Any] = {**job, "train_seconds": wall, "env_steps": trainer.num_timesteps}
    for name, source in (("lba", tracker), ("reachable_lba", reach_tracker)):
        for target in (0.95, 1.0):
            hit = source.reached(target)
            out[f"seconds_to_{name}_{target}"] = None if hit is None else hit["wall_time"]
            out[f"steps_to_{name}_{target}"] = None if hit is None else hit["timesteps"]
    out["lba_curve"] = tracker.history
    out["reachable_lba_curve"] = reach_tracker.history
    out["best_moment"] = {
        f"max_reachable_lba_{a}": max(h[a] for h in reach_tracker.history) for a in AGENTS
    } | {"first_step_at_reachable_lba_1.0": out["steps_to_reachable_lba_1.0"]}
    out["steps_per_second"] = trainer.num_timesteps / wall
    for label, eps in (("clean", 0.0), ("noisy", job["eps"])):
        row = onion_static_metrics(trainer, held_out, eps=eps, seed=seed)
        team = onion_perceiving_team(trainer, eps, seed) if eps > 0 else trainer
        rollout = evaluate_team(
            OnionSortingVecEnv(16, seed=seed + 1), team, n_episodes=job["episodes"], seed=seed + 1,
            use_action_masks=True, vec_adverse=lambda venv: venv.last_adverse,
        )
        row["mean_reward"] = rollout["mean_reward"]
        row["mean_adverse_per_episode"] = rollout["mean_adverse"]
        out[label] = row
    return out


def _summary(runs: list[dict[str, Any]], keys: list[str]) -> dict[str, Any]:
    table: dict[str, Any] = {}
    for run in runs:
        name = f"{run['method']}|{run['pairs']}|{'noisy_demos' if run['noisy_demos'] else 'clean_demos'}"
        table.setdefault(name, []).append(run)
    out = {}
    for name, group in table.items():
        entry: dict[str, Any] = {"n_seeds": len(group)}
        for label in ("clean", "noisy"):
            for key in keys:
                values = np.array([g[label][key] for g in group], dtype=float)
                worst = values.max() if key.startswith("adverse") else values.min()
                entry[f"{label}/{key}"] = {"median": float(np.median(values)), "worst_seed": float(worst),
                                           "mean": float(values.mean()), "std": float(values.std())}
        entry["best_moment (oracle, not what training returns)"] = {
            k: float(np.median([g["best_moment"][k] for g in group])) for k in group[0]["best_moment"]
            if all(g["best_moment"][k] is not None for g in group)
        }
        entry["runs_cut_by_wall_clock"] = sum(g["env_steps"] < g["timesteps"] for g in group)
        out[name] = entry
    return out


def _plot(runs: list[dict[str, Any]], sizes: list[int], path: pathlib.Path) -> None:
    """LBA on held-out demo states and on every expert-reachable state, and adverse interactions, vs data size."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [
        ("LBA, held-out demo states", lambda r, lab, agent: r[lab][f"lba_demo_{agent}"], AGENTS),
        ("LBA, every expert-reachable state", lambda r, lab, agent: r[lab][f"lba_reachable_{agent}"], AGENTS),
        ("adverse interactions, reachable states", lambda r, lab, agent: r[lab]["adverse_reachable"], ("team",)),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for ax, (title, value, who) in zip(axes, panels):
        for method, color in (("Dec-AIRL", "tab:blue"), ("MMDP ablation", "tab:red")):
            for label, style in (("clean", "-o"), ("noisy", ":x")):
                for agent, alpha in zip(who, (1.0, 0.5)):
                    vals = [[value(r, label, agent) for r in runs
                             if r["method"] == method and r["pairs"] == n and not r["noisy_demos"]] for n in sizes]
                    ax.errorbar(sizes, [np.mean(v) for v in vals], yerr=[np.std(v) for v in vals], fmt=style,
                                color=color, alpha=alpha, capsize=3,
                                label=f"{method}, {agent}, {'eps=0' if label == 'clean' else 'perception noise'}")
        ax.set_xscale("log")
        ax.set_xlabel("demonstration pairs")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    axes[2].legend(fontsize=6, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 sizes, 2 seeds, small budgets")
    parser.add_argument("--seeds", type=int, default=5, help="seeds per configuration (default: %(default)s)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[500, 1000, 5000, 25000], help="demonstration pairs")
    parser.add_argument("--timesteps", type=int, default=300_000, help="env-step budget per run (default: %(default)s)")
    parser.add_argument("--max-seconds", type=float, default=600.0,
                        help="wall-clock safety cap per run; a run that hits it is marked (default: %(default)s)")
    parser.add_argument("--eps", type=float, default=0.3, help="perception noise (default: %(default)s)")
    parser.add_argument("--episodes", type=int, default=50, help="rollout episodes per evaluation (default: %(default)s)")
    parser.add_argument("--workers", type=int, default=2, help="parallel processes for the sweep (default: %(default)s)")
    parser.add_argument("--timing-seeds", type=int, default=3, help="sequential timing runs at 10k pairs (default: %(default)s)")
    parser.add_argument("--timing-only", action="store_true",
                        help="only the sequential timing runs, to benchmarks/results/onion_sorting_timing.json")
    parser.add_argument("--replot", action="store_true", help="redraw the PNG from the existing JSON and stop")
    args = parser.parse_args()
    if args.replot:
        saved = json.loads((RESULTS / "onion_sorting.json").read_text())
        _plot(saved["runs"], saved["settings"]["sizes"], RESULTS / "onion_sorting.png")
        return
    if args.quick:
        args.seeds, args.sizes, args.timesteps, args.episodes, args.timing_seeds = 2, [1000, 10000], 60_000, 10, 1

    from sb3_decairl.common.metrics import wilcoxon_rank_sum

    base = {"timesteps": args.timesteps, "max_seconds": args.max_seconds, "eps": args.eps, "episodes": args.episodes,
            "stop_at_reachable_lba": False}
    methods = {"Dec-AIRL": "local", "MMDP ablation": "global"}
    jobs = [
        {**base, "method": m, "actor_obs": a, "pairs": n, "seed": s, "noisy_demos": False}
        for n in args.sizes for m, a in methods.items() for s in range(args.seeds)
    ]
    jobs += [
        {**base, "method": m, "actor_obs": a, "pairs": 10_000, "seed": s, "noisy_demos": True}
        for m, a in methods.items() for s in range(args.seeds)
    ]
    start = time.perf_counter()
    # Timing runs first, one at a time, so that no other run of this script shares the cores.
    timing = [_run({**base, "timesteps": 1_000_000, "max_seconds": 180.0, "method": "Dec-AIRL", "actor_obs": "local",
                    "pairs": 10_000, "seed": s, "noisy_demos": False}) for s in range(args.timing_seeds)]
    for t in timing:
        print(f"timing seed {t['seed']}: held-out LBA 0.95 after {t['seconds_to_lba_0.95']} s, 1.0 after "
              f"{t['seconds_to_lba_1.0']} s; reachable-state LBA 0.95 after {t['seconds_to_reachable_lba_0.95']} s, "
              f"1.0 after {t['seconds_to_reachable_lba_1.0']} s ({t['steps_per_second']:.0f} env steps/s)", flush=True)
    if args.timing_only:
        RESULTS.mkdir(exist_ok=True)
        summary = {
            f"seconds_to_{name}_{t}": [r[f"seconds_to_{name}_{t}"] for r in timing]
            for name in ("lba", "reachable_lba") for t in (0.95, 1.0)
        }
        (RESULTS / "onion_sorting_timing.json").write_text(
            json.dumps({"settings": vars(args), "summary": summary, "runs": timing}, indent=2, default=float)
        )
        print(json.dumps(summary, indent=1))
        return
    with mp.get_context("spawn").Pool(args.workers) as pool:
        runs = []
        for run in pool.imap_unordered(_run, jobs):
            runs.append(run)
            print(f"{run['method']:14s} pairs={run['pairs']:6d} seed={run['seed']} noisy_demos={run['noisy_demos']!s:5s} "
                  f"LBA clean {run['clean']['lba_demo_robot']:.3f}/{run['clean']['lba_demo_human']:.3f} "
                  f"noisy {run['noisy']['lba_demo_robot']:.3f}/{run['noisy']['lba_demo_human']:.3f} "
                  f"adverse(2304) {run['clean']['adverse_combinations']}/{run['noisy']['adverse_combinations']} "
                  f"({run['train_seconds']:.0f} s)", flush=True)
    keys = ["lba_demo_robot", "lba_demo_human", "lba_reachable_robot", "lba_reachable_human",
            "adverse_combinations", "adverse_reachable", "mean_reward", "mean_adverse_per_episode"]
    summary = _summary(runs, keys)
    tests = {}
    for n in args.sizes:
        abl = [r for r in runs if r["method"] == "MMDP ablation" and r["pairs"] == n and not r["noisy_demos"]]
        dec = [r for r in runs if r["method"] == "Dec-AIRL" and r["pairs"] == n and not r["noisy_demos"]]
        tests[f"ablation noisy vs clean reward, {n} pairs"] = wilcoxon_rank_sum(
            [r["noisy"]["mean_reward"] for r in abl], [r["clean"]["mean_reward"] for r in abl])
        tests[f"ablation noisy vs clean robot LBA, {n} pairs"] = wilcoxon_rank_sum(
            [r["noisy"]["lba_demo_robot"] for r in abl], [r["clean"]["lba_demo_robot"] for r in abl])
        tests[f"Dec-AIRL vs ablation noisy reward, {n} pairs"] = wilcoxon_rank_sum(
            [r["noisy"]["mean_reward"] for r in dec], [r["noisy"]["mean_reward"] for r in abl])
    result = {
        "settings": vars(args),
        "timing_runs_10k_pairs": timing,
        "summary": summary,
        "wilcoxon": tests,
        "runs": runs,
        "total_seconds": time.perf_counter() - start,
    }
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "onion_sorting.json").write_text(json.dumps(result, indent=2, default=float))
    _plot(runs, args.sizes, RESULTS / "onion_sorting.png")
    print(json.dumps({"summary": summary, "wilcoxon": tests}, indent=1, default=float))
    print(f"-> {RESULTS / 'onion_sorting.json'}, {RESULTS / 'onion_sorting.png'}")


if __name__ == "__main__":
    main()
