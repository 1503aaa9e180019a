"""Dec-AIRL against its MMDP ablation and behaviour cloning on the onion line, by the number of demonstration pairs
(the paper's Figure 6 and adverse-interaction counts).

For each number of demonstration pairs, method (``Dec-AIRL``; the ``MMDP ablation`` whose actors read the global
state; ``BC``, fitted on as many demonstration rows as the others take env steps) and seed: train with the package
defaults for exactly ``--timesteps`` env steps (``--short-timesteps`` too, at 10k pairs), then measure, on the policies training returned (end of budget): LBA per agent
(held-out demonstration states, expert-reachable joint states), adverse interactions (over the 2,304
combinations and the reachable joint states) and rollout reward, each without and with perception noise
(``--eps``). Also: training from noisy demonstrations (5% of state labels and 5% of action labels
corrupted), and the wall-clock time to LBA 0.95 and 1.0 of the default settings at 10k pairs, measured
one run at a time (``--timing-seeds`` runs, nothing else started by this script).

Best-moment figures (the highest reachable-state LBA seen during training, and when LBA 1.0 was first
reached) need the optimal policy, which no user has: they are reported apart, under ``best_moment``, and
never used to stop or select.

    python -m benchmarks.onion_sorting            # full run (resumes from the runs already recorded)
    python -m benchmarks.onion_sorting --quick    # small smoke version

Each finished run is appended to ``benchmarks/results/onion_sorting_runs.jsonl`` at once, and a restarted sweep skips
the runs found there, so a cut sweep resumes. Writes ``benchmarks/results/onion_sorting.json`` and ``.png``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import pathlib
import time
from typing import Any

import numpy as np

from benchmarks.repo_paths import display_path

RESULTS = pathlib.Path(__file__).resolve().parent / "results"


def _settings(args: Any) -> dict[str, Any]:
    """The command line as the results keep it: the runs file relative to the repository (no path of this machine)."""
    return {**vars(args), "runs_file": display_path(args.runs_file)}


AGENTS = ("robot", "human")


def _run(job: dict[str, Any]) -> dict[str, Any]:
    """One training run and its evaluation (executed in a worker process)."""
    import torch

    torch.set_num_threads(1)
    from stable_baselines3.common.callbacks import BaseCallback

    from sb3_decairl import DecAIRL
    from sb3_decairl.evaluation.callbacks import LBACallback
    from sb3_decairl.evaluation import evaluate_team
    from sb3_decairl.envs.onion.model import JOINT_OBS
    from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv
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
    tracker = LBACallback(held_out.obs, held_out.acts, held_out.agent_layout, masks, eval_freq=1)
    expert = OnionSortingExpert()
    reachable = JOINT_OBS[expert.reachable_state_indices()]
    # Stop once every expert-reachable joint state gets the expert's action (= every reachable local state,
    # since the policies are decentralized): the goal's "LBA 1.0 on all reachable local states".
    reach_tracker = LBACallback(
        reachable, expert.predict(reachable)[0], held_out.agent_layout, onion_action_masks(reachable), eval_freq=1,
        target=1.0 if job["stop_at_reachable_lba"] else None,
    )
    if job["method"] == "BC":
        from sb3_decairl.baselines import BC

        trainer = BC(OnionSortingVecEnv(32, seed=seed), demos, seed=seed)
    else:
        kwargs = {"bc_epochs": job.get("bc_epochs", 0), **({"bc_coef": job["bc_coef"]} if "bc_coef" in job else {}),
                  **job.get("dec_airl_kwargs", {})}
        trainer = DecAIRL(OnionSortingVecEnv(32, seed=seed), demos, seed=seed,
                          policy_kwargs={"actor_obs": job["actor_obs"]}, **kwargs)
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


def _goal_met(run: dict[str, Any]) -> bool:
    """Issue goal: LBA >= 0.99 for both agents on every expert-reachable state and no adverse interaction there."""
    clean = run["clean"]
    return clean["lba_reachable_robot"] >= 0.99 and clean["lba_reachable_human"] >= 0.99 and clean["adverse_reachable"] == 0


def _job_key(job: dict[str, Any]) -> str:
    coef = f"|bc_coef={job['bc_coef']}" if job.get("bc_coef") else ""
    extra = f"|{json.dumps(job['dec_airl_kwargs'], sort_keys=True)}" if job.get("dec_airl_kwargs") else ""
    return f"{job['method']}|{job['pairs']}|{job['timesteps']}|{job['seed']}|{job['noisy_demos']}{coef}{extra}"


def _summary(runs: list[dict[str, Any]], keys: list[str]) -> dict[str, Any]:
    table: dict[str, Any] = {}
    for run in runs:
        name = (f"{run['method']}|{run['pairs']} pairs|{run['timesteps']} steps|"
                f"{'noisy_demos' if run['noisy_demos'] else 'clean_demos'}")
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
        entry["seeds_meeting_the_goal"] = sum(_goal_met(g) for g in group)
        out[name] = entry
    return out


def _plot(runs: list[dict[str, Any]], sizes: list[int], timesteps: int, path: pathlib.Path, note: str = "",
          settings: str = "package defaults") -> None:
    """Learned behaviour accuracy on every expert-reachable state (robot, human) and adverse interactions there, by
    the number of demonstration pairs, at the end of the budget: median over seeds (line) and worst seed (marker).
    ``settings`` says what the runs had; ``note`` goes on a second title line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    panels = [
        ("robot: learned behaviour accuracy (LBA)\non every expert-reachable state", "lba_reachable_robot", min),
        ("human: learned behaviour accuracy (LBA)\non every expert-reachable state", "lba_reachable_human", min),
        ("adverse interactions\non the expert-reachable states", "adverse_reachable", max),
    ]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    colors = {"Dec-AIRL": "tab:blue", "MMDP ablation": "tab:red", "BC": "tab:green", "Dec-AIRL + BC warm start": "tab:purple",
              "Dec-AIRL + BC term": "tab:orange"}
    for ax, (title, key, worst) in zip(axes, panels):
        for method, color in colors.items():
            rows = [[r["clean"][key] for r in runs if r["method"] == method and r["pairs"] == n
                     and r["timesteps"] == timesteps and not r["noisy_demos"]] for n in sizes]
            have = [(n, v) for n, v in zip(sizes, rows) if v]
            if not have:
                continue
            xs = [n for n, _ in have]
            ax.plot(xs, [np.median(v) for _, v in have], "-o", color=color, label=f"{method}, median of seeds")
            ax.plot(xs, [worst(v) for _, v in have], "v" if worst is min else "^", color=color, alpha=0.6,
                    linestyle="none", label=f"{method}, worst seed")
        ax.set_xscale("log")
        ax.set_xticks(sizes, [str(n) for n in sizes])
        ax.set_xlabel("demonstration pairs")
        ax.set_title(title, fontsize=10)
        if key.startswith("lba"):
            ax.axhline(0.99, color="gray", lw=0.8, ls="--", label="goal: LBA 0.99")
            ax.set_ylim(min(0.5, ax.get_ylim()[0]), 1.02)
            ax.set_ylabel("LBA (fraction of states)")
        else:
            ax.set_ylim(bottom=-0.5)  # counts: nothing below 0
            ax.yaxis.set_major_locator(MaxNLocator(integer=True))
            ax.set_ylabel("reachable joint states (count)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    counts = [sum(1 for r in runs if r["method"] == m and r["pairs"] == n and r["timesteps"] == timesteps
                  and not r["noisy_demos"]) for m in colors for n in sizes]
    counts = [c for c in counts if c] or [0]
    seeds = f"{min(counts)}" if min(counts) == max(counts) else f"{min(counts)}-{max(counts)}"
    note = note.lstrip(", ")
    fig.suptitle(f"Onion line: end of the {timesteps // 1000}k-step budget, {settings}, {seeds} seeds per point"
                 + (f"\n{note}" if note else ""), fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 sizes, 2 seeds, small budgets")
    parser.add_argument("--seeds", type=int, default=10, help="seeds per configuration (default: %(default)s)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000, 3000, 10000], help="demonstration pairs")
    parser.add_argument("--timesteps", type=int, default=300_000, help="env-step budget per run (default: %(default)s)")
    parser.add_argument("--short-timesteps", type=int, default=150_000,
                        help="the shorter budget, at 10k pairs, Dec-AIRL only (0: none; default: %(default)s)")
    parser.add_argument("--noisy", action="store_true", help="also 10k corrupted pairs (5%% states, 5%% actions)")
    parser.add_argument("--methods", nargs="+", default=None,
                        help="run only these methods (Dec-AIRL, 'MMDP ablation', BC, 'Dec-AIRL + BC warm start')")
    parser.add_argument("--output-name", default="onion_sorting", help="name of the JSON and PNG under results/")
    parser.add_argument("--bc-warm-start-epochs", type=int, default=20,
                        help="epochs of the 'Dec-AIRL + BC warm start' variant (a tried change, not the default)")
    parser.add_argument("--bc-coef", type=float, default=1.0,
                        help="DecAIRL's bc_coef in the 'Dec-AIRL + BC term' variant (default: %(default)s)")
    parser.add_argument("--max-seconds", type=float, default=600.0,
                        help="wall-clock safety cap per run; a run that hits it is marked (default: %(default)s)")
    parser.add_argument("--eps", type=float, default=0.3, help="perception noise (default: %(default)s)")
    parser.add_argument("--episodes", type=int, default=50, help="rollout episodes per evaluation (default: %(default)s)")
    parser.add_argument("--workers", type=int, default=2, help="parallel processes for the sweep (default: %(default)s)")
    parser.add_argument("--timing-seeds", type=int, default=0, help="sequential timing runs at 10k pairs (default: %(default)s)")
    parser.add_argument("--runs-file", default=str(RESULTS / "onion_sorting_runs.jsonl"),
                        help="finished runs, one JSON a line, appended as they end and skipped on a restart")
    parser.add_argument("--timing-only", action="store_true",
                        help="only the sequential timing runs, to benchmarks/results/onion_sorting_timing.json")
    parser.add_argument("--dec-airl-kwargs", type=json.loads, default={}, metavar="JSON",
                        help="extra DecAIRL arguments of the Dec-AIRL and ablation runs, e.g. '{\"bc_state_weights\": \"visited\"}'")
    parser.add_argument("--title-note", default="", help="appended to the plot's title (e.g. which defaults the runs had)")
    parser.add_argument("--replot", action="store_true", help="redraw the PNG from the existing JSON and stop")
    parser.add_argument("--report", action="store_true",
                        help="write the JSON and PNG from the runs already in --runs-file, running none (a partial sweep)")
    args = parser.parse_args()
    if args.replot:
        saved = json.loads((RESULTS / f"{args.output_name}.json").read_text())
        _plot(saved["runs"], saved["settings"]["sizes"], saved["settings"]["timesteps"], RESULTS / f"{args.output_name}.png")
        return
    if args.quick:
        args.seeds, args.sizes, args.timesteps, args.episodes = 2, [1000, 10000], 60_000, 10
        args.short_timesteps, args.runs_file = 30_000, str(RESULTS / "onion_sorting_quick_runs.jsonl")

    from sb3_decairl.evaluation import wilcoxon_rank_sum

    if not isinstance(args.dec_airl_kwargs, dict):
        raise ValueError(f"--dec-airl-kwargs must be a JSON object, got {args.dec_airl_kwargs!r}")
    base = {"timesteps": args.timesteps, "max_seconds": args.max_seconds, "eps": args.eps, "episodes": args.episodes,
            "stop_at_reachable_lba": False}
    dec_airl_extra = {"dec_airl_kwargs": args.dec_airl_kwargs} if args.dec_airl_kwargs else {}
    methods = {"Dec-AIRL": "local", "MMDP ablation": "global", "BC": "local", "Dec-AIRL + BC warm start": "local",
               "Dec-AIRL + BC term": "local"}
    chosen = args.methods or ["Dec-AIRL", "MMDP ablation", "BC"]
    jobs = [
        {**base, "method": m, "actor_obs": methods[m], "pairs": n, "seed": s, "noisy_demos": False,
         **({"bc_epochs": args.bc_warm_start_epochs} if m == "Dec-AIRL + BC warm start" else {}),
         **({"bc_coef": args.bc_coef} if m == "Dec-AIRL + BC term" else {}), **({} if m == "BC" else dec_airl_extra)}
        for s in range(args.seeds) for n in args.sizes for m in chosen
    ]
    if args.short_timesteps and "Dec-AIRL" in chosen:
        jobs += [{**base, "timesteps": args.short_timesteps, "method": "Dec-AIRL", "actor_obs": "local", "pairs": 10_000,
                  "seed": s, "noisy_demos": False, **dec_airl_extra} for s in range(args.seeds)]
    if args.noisy:
        jobs += [
            {**base, "method": m, "actor_obs": a, "pairs": 10_000, "seed": s, "noisy_demos": True,
             **({} if m == "BC" else dec_airl_extra)}
            for m, a in methods.items() for s in range(args.seeds)
        ]
    runs_file = pathlib.Path(args.runs_file)
    done = [json.loads(line) for line in runs_file.read_text().splitlines() if line.strip()] if runs_file.exists() else []
    wanted = {_job_key(j) for j in jobs}
    runs = [r for r in done if _job_key(r) in wanted]
    finished = {_job_key(r) for r in runs}
    todo = [j for j in jobs if _job_key(j) not in finished]
    print(f"{len(jobs)} runs: {len(runs)} already in {runs_file}, {len(todo)} to go", flush=True)
    start = time.perf_counter()
    # Timing runs first, one at a time, so that no other run of this script shares the cores.
    timing = [] if args.report else [_run({**base, "timesteps": 1_000_000, "max_seconds": 180.0, "method": "Dec-AIRL", "actor_obs": "local",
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
            json.dumps({"settings": _settings(args), "summary": summary, "runs": timing}, indent=2, default=float)
        )
        print(json.dumps(summary, indent=1))
        return
    if args.report:
        todo = []
    with mp.get_context("spawn").Pool(args.workers) as pool:
        for run in pool.imap_unordered(_run, todo):
            runs.append(run)
            runs_file.parent.mkdir(parents=True, exist_ok=True)
            with runs_file.open("a", encoding="utf-8") as f:  # at once: a cut sweep loses at most the runs in flight
                f.write(json.dumps(run, default=float) + "\n")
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
        main_budget = [r for r in runs if r["pairs"] == n and not r["noisy_demos"] and r["timesteps"] == args.timesteps]
        abl = [r for r in main_budget if r["method"] == "MMDP ablation"]
        dec = [r for r in main_budget if r["method"] == "Dec-AIRL"]
        if not (abl and dec):  # a selection of methods (--methods) or a partial sweep
            continue
        tests[f"ablation noisy vs clean reward, {n} pairs"] = wilcoxon_rank_sum(
            [r["noisy"]["mean_reward"] for r in abl], [r["clean"]["mean_reward"] for r in abl])
        tests[f"ablation noisy vs clean robot LBA, {n} pairs"] = wilcoxon_rank_sum(
            [r["noisy"]["lba_demo_robot"] for r in abl], [r["clean"]["lba_demo_robot"] for r in abl])
        tests[f"Dec-AIRL vs ablation noisy reward, {n} pairs"] = wilcoxon_rank_sum(
            [r["noisy"]["mean_reward"] for r in dec], [r["noisy"]["mean_reward"] for r in abl])
    result = {
        "settings": _settings(args),
        "complete": len(runs) == len(jobs),
        "runs_done": len(runs),
        "runs_planned": len(jobs),
        "timing_runs_10k_pairs": timing,
        "summary": summary,
        "wilcoxon": tests,
        "runs": runs,
        "total_seconds": time.perf_counter() - start,
    }
    RESULTS.mkdir(exist_ok=True)
    from sb3_decairl.common.files import write_json

    name = f"{args.output_name}_quick" if args.quick else args.output_name
    write_json(RESULTS / f"{name}.json", result)
    note = args.title_note + ("" if len(runs) == len(jobs) else f" (partial sweep: {len(runs)} of {len(jobs)} runs)")
    settings = "package defaults" if not args.dec_airl_kwargs else "Dec-AIRL and the ablation with " + ", ".join(
        f"{k}={v!r}" for k, v in args.dec_airl_kwargs.items())
    _plot(runs, args.sizes, args.timesteps, RESULTS / f"{name}.png", note, settings)
    print(json.dumps({"summary": summary, "wilcoxon": tests}, indent=1, default=float))
    print(f"-> {RESULTS / (name + '.json')}, {RESULTS / (name + '.png')}")


if __name__ == "__main__":
    main()
