"""Dec-AIRL on the onion line at the END of a fixed budget, through each entry point a user has.

Per seed: record ``--pairs`` expert pairs (seeded), train with the package defaults for exactly
``--timesteps`` env steps (no early stop, no model selection), then measure on the returned policies:
LBA per agent on every expert-reachable joint state, adverse interactions there and over the 2,304
combinations, LBA on held-out demonstration states. Entry points (``--entry``):

- ``snippet``: the README's Python example, ``DecAIRL(OnionSortingVecEnv(n_envs=32, seed=s), demos, seed=s)``
- ``id``: ``DecAIRL("sb3_decairl/OnionSorting-v0", demos, seed=s)``
- ``gym``: ``DecAIRL(gymnasium.make("sb3_decairl/OnionSorting-v0"), demos, seed=s)`` (one env, slower)
- ``cli``: ``sb3-decairl train demos.npz --seed s --timesteps T`` in a subprocess, then ``DecAIRL.load``
- ``ablation``: the snippet with ``policy_kwargs={"actor_obs": "global"}`` (each actor reads the global state:
  the MMDP version of the method)

Also the mean episode reward of the learned team (100 episodes, masks, deterministic; the expert's exact mean
return is 86.44) and Wilcoxon rank-sum tests of Dec-AIRL (``snippet``) against the ablation over seeds.

``--set key=value`` passes extra DecAIRL arguments (for experiments; the headline rows use none).
``--noisy`` trains on demonstrations with 5% of state labels and 5% of action labels corrupted.

    python -m benchmarks.onion_end_of_budget --entry snippet id cli --seeds 10

Writes ``benchmarks/results/onion_end_of_budget.json`` (``--output`` to change) and a PNG of the
per-seed robot LBA and adverse counts; ``--replot results.json [--note TEXT]`` redraws that PNG from the JSON alone.
"""

from __future__ import annotations

import argparse
import ast
import json
import multiprocessing as mp
import pathlib
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

RESULTS = pathlib.Path(__file__).resolve().parent / "results"
AGENTS = ("robot", "human")
ENTRIES = ("snippet", "id", "gym", "cli", "ablation")


def _demos(pairs: int, seed: int, noisy: bool) -> Any:
    from sb3_decairl.demos import JointDemos
    from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv

    demos = JointDemos.record(OnionSortingVecEnv(32, seed=seed), OnionSortingExpert(), n_pairs=pairs, seed=seed)
    if noisy:
        demos = demos.corrupt(0.05, 0.05, seed=seed, onehot_blocks={agent: [4, 4, 3, 2] for agent in AGENTS})
    return demos


def _train(job: dict[str, Any], demos: Any, workdir: pathlib.Path) -> Any:
    import gymnasium as gym

    from sb3_decairl import DecAIRL
    from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

    seed, steps, extra = job["seed"], job["timesteps"], job["set"]
    if job["entry"] == "cli":
        path = workdir / "demos.npz"
        demos.save(path)
        model = workdir / "model.zip"
        cmd = [sys.executable, "-m", "sb3_decairl.cli", "train", str(path), "--seed", str(seed),
               "--timesteps", str(steps), "--output", str(model), "--no-progress"]
        subprocess.run(cmd, check=True, capture_output=True)
        return DecAIRL.load(model)
    if job["entry"] == "ablation":
        extra = {**extra, "policy_kwargs": {**extra.get("policy_kwargs", {}), "actor_obs": "global"}}
    if job["entry"] in ("snippet", "ablation"):
        env: Any = OnionSortingVecEnv(n_envs=32, seed=seed)
    elif job["entry"] == "id":
        env = "sb3_decairl/OnionSorting-v0"
    else:
        env = gym.make("sb3_decairl/OnionSorting-v0")
    return DecAIRL(env, demos, seed=seed, **extra).learn(steps)


def run_one(job: dict[str, Any]) -> dict[str, Any]:
    """One seed of one entry point: train to the end of the budget, then measure (in a worker process)."""
    import torch

    torch.set_num_threads(1)
    from sb3_decairl.evaluation import evaluate_team
    from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
    from sb3_decairl.tasks import onion_static_metrics, record_onion_demos

    demos = _demos(job["pairs"], job["seed"], job["noisy"])
    held_out = record_onion_demos(n_pairs=2000, seed=10_000 + job["seed"])
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        trainer = _train(job, demos, pathlib.Path(tmp))
    seconds = time.perf_counter() - start
    row = onion_static_metrics(trainer, held_out)
    keep = [f"lba_reachable_{a}" for a in AGENTS] + [f"lba_demo_{a}" for a in AGENTS]
    keep += ["adverse_reachable", "adverse_combinations"]
    out = {k: float(row[k]) for k in keep}
    rollout = evaluate_team(OnionSortingVecEnv(16, seed=job["seed"]), trainer, n_episodes=100, seed=job["seed"],
                            use_action_masks=True, vec_adverse=lambda venv: venv.last_adverse)
    out["mean_reward"] = float(rollout["mean_reward"])
    out.update(entry=job["entry"], seed=job["seed"], seconds=seconds, timesteps=int(trainer.num_timesteps))
    print(json.dumps(out), flush=True)
    return out


def summarize(rows: list[dict[str, Any]], threshold: float = 0.99) -> dict[str, Any]:
    """Median and worst seed per measure, and the seeds meeting LBA >= threshold for both agents and 0 adverse."""
    out: dict[str, Any] = {}
    for key in ("lba_reachable_robot", "lba_reachable_human", "lba_demo_robot", "lba_demo_human"):
        vals = np.array([r[key] for r in rows])
        out[key] = {"median": float(np.median(vals)), "worst": float(vals.min())}
    rewards = np.array([r["mean_reward"] for r in rows])
    out["mean_reward"] = {"median": float(np.median(rewards)), "worst": float(rewards.min())}
    for key in ("adverse_reachable", "adverse_combinations", "seconds"):
        vals = np.array([r[key] for r in rows])
        out[key] = {"median": float(np.median(vals)), "worst": float(vals.max())}
    good = [r for r in rows if min(r["lba_reachable_robot"], r["lba_reachable_human"]) >= threshold and r["adverse_reachable"] == 0]
    out["seeds_meeting_goal"] = f"{len(good)}/{len(rows)}"
    return out


def _wilcoxon(runs: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """Rank-sum tests of Dec-AIRL (the snippet) against the MMDP ablation, per measure, over seeds."""
    if "snippet" not in runs or "ablation" not in runs:
        return {}
    from sb3_decairl.evaluation import wilcoxon_rank_sum

    keys = ("lba_reachable_robot", "lba_reachable_human", "adverse_reachable", "adverse_combinations", "mean_reward")
    return {k: wilcoxon_rank_sum([r[k] for r in runs["snippet"]], [r[k] for r in runs["ablation"]]) for k in keys}


def _parse_set(items: list[str]) -> dict[str, Any]:
    extra = {}
    for item in items:
        key, _, value = item.partition("=")
        try:
            extra[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            extra[key] = value
    return extra


ENTRY_LABELS = {"snippet": "Dec-AIRL\n(README code)", "id": "Dec-AIRL\n(env id)", "gym": "Dec-AIRL\n(gym env)",
                "cli": "Dec-AIRL\n(command line)", "ablation": "MMDP ablation\n(global actors)"}


def _title(results: dict[str, Any], note: str) -> str:
    """What was run: budget, seeds, demonstrations, DecAIRL's arguments (and ``note``, a line of context)."""
    seeds = sorted({r["seed"] for rows in results["runs"].values() for r in rows})
    span = f"{seeds[0]}-{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1)) else ", ".join(map(str, seeds))
    demos = "noisy demonstrations (5% of states, 5% of actions relabelled)" if results.get("noisy_demos") else "clean demonstrations"
    extra = results.get("extra_arguments") or {}
    setting = f"DecAIRL with {', '.join(f'{k}={v!r}' for k, v in extra.items())}" if extra else "DecAIRL package defaults"
    return (f"Onion line at the end of a {results['timesteps']:,}-step budget, {len(seeds)} seeds ({span}), one dot per seed\n"
            f"{results['pairs']:,} pairs of {demos}; {setting}" + (f"\n{note}" if note else ""))


def _plot_lba(ax: Any, results: dict[str, Any]) -> None:
    """Robot and human LBA on every expert-reachable joint state, a dot per seed, and the goal line."""
    for k, rows in enumerate(results["runs"].values()):
        x = np.full(len(rows), k) + np.linspace(-0.15, 0.15, len(rows))
        ax.scatter(x, [r["lba_reachable_robot"] for r in rows], label="robot: one seed" if k == 0 else None, color="C0", s=18)
        ax.scatter(x, [r["lba_reachable_human"] for r in rows], label="human: one seed" if k == 0 else None, color="C1",
                   s=18, marker="x")
    ax.axhline(0.99, color="gray", lw=0.8, ls="--", label="goal 0.99")
    lowest = min(min(r["lba_reachable_robot"], r["lba_reachable_human"]) for rows in results["runs"].values() for r in rows)
    ax.set_ylim(min(0.9, lowest - 0.01), 1.005)
    ax.set_ylabel("LBA (fraction of reachable joint states)")
    ax.set_title("learned behaviour accuracy (LBA) on every\nexpert-reachable joint state", fontsize=9)
    ax.legend(fontsize=8, loc="best")


def _plot_adverse(ax: Any, results: dict[str, Any]) -> None:
    """Adverse interactions over the reachable states, a dot per seed; counts, so the axis starts at 0."""
    from matplotlib.ticker import MaxNLocator

    for k, rows in enumerate(results["runs"].values()):
        x = np.full(len(rows), k) + np.linspace(-0.15, 0.15, len(rows))
        ax.scatter(x, [r["adverse_reachable"] for r in rows], color="C3", s=18, label="one seed" if k == 0 else None)
    most = max(r["adverse_reachable"] for rows in results["runs"].values() for r in rows)
    ax.set_ylim(-0.05 * max(2.0, most) - 0.2, max(2.0, most) * 1.05 + 0.2)
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("adverse reachable joint states (count)")
    ax.set_title("adverse interactions: reachable states where\nthe robot acts while the human has right of way", fontsize=9)
    ax.legend(fontsize=8, loc="best")


def _plot(results: dict[str, Any], path: pathlib.Path, note: str = "") -> None:
    """Per-seed LBA and adverse interactions of every entry point, titled with what was run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    entries = list(results["runs"])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6 if note else 4.2))
    _plot_lba(axes[0], results)
    _plot_adverse(axes[1], results)
    for ax in axes:
        ax.set_xticks(range(len(entries)), [ENTRY_LABELS.get(e, e) for e in entries], fontsize=8)
        ax.set_xlim(-0.5, len(entries) - 0.5)
    fig.suptitle(_title(results, note), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def replot(path: pathlib.Path, note: str = "") -> None:
    """Redraw the PNG next to a results JSON this script wrote (no training)."""
    _plot(json.loads(path.read_text()), path.with_suffix(".png"), note)
    print(f"-> {path.with_suffix('.png')}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--entry", nargs="+", choices=ENTRIES, default=["snippet", "id", "cli"])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--pairs", type=int, default=10_000)
    parser.add_argument("--timesteps", type=int, default=300_000)
    parser.add_argument("--noisy", action="store_true")
    parser.add_argument("--set", nargs="*", default=[], help="extra DecAIRL arguments key=value (experiments)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--output", default=str(RESULTS / "onion_end_of_budget.json"))
    parser.add_argument("--no-plot", action="store_true")
    parser.add_argument("--merge", nargs="+", default=None, metavar="JSON",
                        help="write the union of these results' runs (same pairs, budget, demos) to --output and stop")
    parser.add_argument("--replot", default=None, metavar="JSON", help="only redraw the PNG of this results JSON and stop")
    parser.add_argument("--note", default="", help="a last title line for --replot (e.g. what the defaults were)")
    args = parser.parse_args()
    if args.replot:
        replot(pathlib.Path(args.replot), args.note)
        return
    if args.merge:
        results = merge_results([json.loads(pathlib.Path(p).read_text()) for p in args.merge])
        _write(results, pathlib.Path(args.output), plot=not args.no_plot)
        return
    extra = _parse_set(args.set)
    jobs = [
        {"entry": e, "seed": s, "pairs": args.pairs, "timesteps": args.timesteps, "noisy": args.noisy, "set": extra}
        for e in args.entry
        for s in range(args.first_seed, args.first_seed + args.seeds)
    ]
    start = time.perf_counter()
    with mp.get_context("spawn").Pool(args.workers) as pool:
        rows = pool.map(run_one, jobs, chunksize=1)
    runs = {e: [r for r in rows if r["entry"] == e] for e in args.entry}
    results = {
        "what": "Dec-AIRL with the package defaults, measured at the end of the budget (no early stop, no selection)",
        "pairs": args.pairs,
        "timesteps": args.timesteps,
        "noisy_demos": args.noisy,
        "extra_arguments": extra,
        "summary": {e: summarize(r) for e, r in runs.items()},
        "wilcoxon_dec_airl_vs_ablation": _wilcoxon(runs),
        "runs": runs,
        "wall_seconds": time.perf_counter() - start,
    }
    _write(results, pathlib.Path(args.output), plot=not args.no_plot)


def _write(results: dict[str, Any], out: pathlib.Path, plot: bool) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    print(json.dumps(results["summary"], indent=2))
    if plot:
        _plot(results, out.with_suffix(".png"))


def merge_results(parts: list[dict[str, Any]]) -> dict[str, Any]:
    """One result from several runs of this script on disjoint seeds (e.g. a sweep resumed with ``--first-seed``).

    The parts must agree on what was run (pairs, budget, demonstrations, extra arguments); a seed found twice for one
    entry point is refused rather than counted twice.
    """
    same = ("what", "pairs", "timesteps", "noisy_demos", "extra_arguments")
    for part in parts[1:]:
        differing = [k for k in same if part.get(k) != parts[0].get(k)]
        if differing:
            raise ValueError(f"cannot merge results that differ in {differing}")
    runs: dict[str, list[dict[str, Any]]] = {}
    for part in parts:
        for entry, rows in part["runs"].items():
            runs.setdefault(entry, []).extend(rows)
    for entry, rows in runs.items():
        seeds = [r["seed"] for r in rows]
        if len(seeds) != len(set(seeds)):
            raise ValueError(f"entry {entry!r}: a seed appears in more than one part: {sorted(seeds)}")
        rows.sort(key=lambda r: r["seed"])
    return {
        **{k: parts[0][k] for k in same},
        "summary": {e: summarize(r) for e, r in runs.items()},
        "wilcoxon_dec_airl_vs_ablation": _wilcoxon(runs),
        "runs": runs,
        "wall_seconds": sum(p["wall_seconds"] for p in parts),
        "merged_from": len(parts),
    }


if __name__ == "__main__":
    main()
