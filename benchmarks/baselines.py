"""Dec-AIRL against the paper's baselines on the onion line, at the END of the same fixed budget.

Per seed, every method gets the same demonstrations (``--pairs`` expert pairs recorded with that seed, as in
``onion_end_of_budget.py``) and the same budget (``--timesteps`` env steps; BC, which takes no env steps, fits
on as many demonstration rows), is built with its package defaults through its public API
(``Method(OnionSortingVecEnv(32, seed=s), demos, seed=s).learn(T)``; SB3 PPO over SuperSuit gets the env id, whose
PettingZoo env it converts itself, 32 copies by default), and is measured on what it returns (no
early stop, no selection) with ``evaluate_onion``: LBA per agent on the held-out demonstration states and on every
expert-reachable joint state, adverse interactions over the 2,304 combinations and over the reachable states,
episode reward (100 episodes), team precision/recall (the human following the expert, the robot the learned
policy), each without and with perception noise (``--eps``: each agent sees the other's prediction mislabelled
with that probability). Wilcoxon rank-sum tests of Dec-AIRL against each method over seeds.

Methods (``--methods``): ``dec_airl`` (:class:`sb3_decairl.DecAIRL`), ``ma_airl`` (:class:`MAAIRL`),
``co_gail`` (:class:`CoGAIL`), ``bc`` (:class:`BC`), ``supersuit_ppo`` (SB3 PPO over SuperSuit on the AIRL
reward), each run only if the package has it.

    python -m benchmarks.baselines --seeds 10

``--noisy-demos`` corrupts 5% of the demonstrations' state labels and 5% of their action labels (seeded), as
``onion_end_of_budget.py --noisy`` does.

Rows are appended to ``<output>.jsonl`` as they finish, so a cut run resumes (``--resume``) where it stopped.
Writes ``benchmarks/results/baselines.json`` and a PNG of the per-seed robot LBA, adverse counts and rewards;
``--replot results.json [--note TEXT]`` redraws that PNG from the JSON alone.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import pathlib
import time
from typing import Any

import numpy as np

from benchmarks.onion_end_of_budget import _demos  # the headline rows' demonstrations, one definition

RESULTS = pathlib.Path(__file__).resolve().parent / "results"
METHODS = ("dec_airl", "ma_airl", "co_gail", "bc", "supersuit_ppo")
MEASURES = (
    "lba_reachable_robot", "lba_reachable_human", "lba_demo_robot", "lba_demo_human",
    "adverse_combinations", "adverse_reachable", "mean_reward", "mean_adverse", "team_precision", "team_recall",
)
LOWER_IS_BETTER = ("adverse_combinations", "adverse_reachable", "mean_adverse")


def method_class(name: str) -> Any:
    """The public class of a method (ImportError if this version of the package lacks it)."""
    import sb3_decairl
    from sb3_decairl import baselines

    classes = {"dec_airl": "DecAIRL", "ma_airl": "MAAIRL", "co_gail": "CoGAIL", "bc": "BC", "supersuit_ppo": "SuperSuitPPO"}
    source = sb3_decairl if name == "dec_airl" else baselines
    if not hasattr(source, classes[name]):
        raise ImportError(f"this package has no {classes[name]}")
    return getattr(source, classes[name])


def run_one(job: dict[str, Any]) -> dict[str, Any]:
    """One seed of one method: train to the end of the budget, then measure (in a worker process)."""
    import torch

    torch.set_num_threads(1)
    from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
    from sb3_decairl.tasks import evaluate_onion, record_onion_demos

    seed = job["seed"]
    demos = _demos(job["pairs"], seed, job["noisy"])
    held_out = record_onion_demos(n_pairs=2000, seed=10_000 + seed)
    start = time.perf_counter()
    cls = method_class(job["method"])
    # SB3 PPO over SuperSuit converts the PettingZoo env itself (from the id); the others take the batched joint env
    env = "sb3_decairl/OnionSorting-v0" if job["method"] == "supersuit_ppo" else OnionSortingVecEnv(32, seed=seed)
    model = cls(env, demos, seed=seed).learn(job["timesteps"])
    seconds = time.perf_counter() - start
    results = evaluate_onion(model, held_out, n_episodes=100, eps=job["eps"], seed=seed)
    out: dict[str, Any] = {"method": job["method"], "seed": seed, "seconds": seconds, "timesteps": int(model.num_timesteps)}
    for condition, row in results.items():
        out[condition] = {k: float(row[k]) for k in MEASURES}
    print(json.dumps(out), flush=True)
    return out


def summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Median and worst seed of every measure, per condition."""
    out: dict[str, Any] = {"seeds": len(rows), "seconds_median": float(np.median([r["seconds"] for r in rows]))}
    for condition in ("clean", "noisy"):
        out[condition] = {}
        for key in MEASURES:
            vals = np.array([r[condition][key] for r in rows])
            worst = vals.max() if key in LOWER_IS_BETTER else vals.min()
            out[condition][key] = {"median": float(np.median(vals)), "worst": float(worst)}
    return out


def wilcoxon_against_dec_airl(runs: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """Rank-sum p-values of Dec-AIRL against each other method, per condition and measure, over seeds."""
    from sb3_decairl.evaluation import wilcoxon_rank_sum

    if "dec_airl" not in runs:
        return {}
    out: dict[str, Any] = {}
    for method, rows in runs.items():
        if method == "dec_airl":
            continue
        out[method] = {}
        for condition in ("clean", "noisy"):
            out[method][condition] = {}
            for key in MEASURES:
                ours, theirs = [r[condition][key] for r in runs["dec_airl"]], [r[condition][key] for r in rows]
                try:
                    out[method][condition][key] = wilcoxon_rank_sum(ours, theirs)
                except ValueError as error:  # e.g. precision undefined (NaN) on some seed
                    out[method][condition][key] = {"not_tested": str(error)}
    return out


METHOD_LABELS = {"dec_airl": "Dec-AIRL", "ma_airl": "MA-AIRL", "co_gail": "Co-GAIL", "bc": "BC",
                 "supersuit_ppo": "SB3 PPO over\nSuperSuit"}
PANELS = (
    ("lba_reachable_robot", "robot's learned behaviour accuracy (LBA)\non every expert-reachable joint state",
     "robot LBA (fraction of states)"),
    ("adverse_combinations", "adverse interactions: joint states where the robot\nacts while the human has right of way",
     "adverse states (count, of 2,304)"),
    ("mean_reward", "episode reward of the learned team\n(mean over 100 episodes per seed)", "mean episode reward"),
)


def _seed_range(results: dict[str, Any]) -> str:
    """The seeds of the runs, as ``seeds 0-9`` when they are consecutive."""
    seeds = sorted({r["seed"] for rows in results["runs"].values() for r in rows})
    if seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 2:
        return f"{len(seeds)} seeds ({seeds[0]}-{seeds[-1]})"
    return f"{len(seeds)} seed{'s' if len(seeds) > 1 else ''} ({', '.join(map(str, seeds))})"


def _plot_panel(ax: Any, results: dict[str, Any], key: str, title: str, ylabel: str) -> None:
    """One measure, one column per method: a dot per seed, without (left) and with (right) perception noise."""
    from matplotlib.ticker import MaxNLocator

    methods = list(results["runs"])
    for k, method in enumerate(methods):
        rows = results["runs"][method]
        x = np.full(len(rows), k) + np.linspace(-0.12, 0.12, len(rows))
        ax.scatter(x - 0.18, [r["clean"][key] for r in rows], s=14, color="C0", label="no perception noise: one seed")
        ax.scatter(x + 0.18, [r["noisy"][key] for r in rows], s=14, color="C3", marker="x",
                   label=f"perception noise {results['eps']} (the other's prediction mislabelled): one seed")
    ax.set_xticks(range(len(methods)), [METHOD_LABELS.get(m, m) for m in methods], fontsize=8)
    ax.set_xlabel("method (package defaults)", fontsize=9)
    ax.set_ylabel(ylabel, fontsize=9)
    ax.set_title(title, fontsize=9)
    if key.startswith("lba"):
        ax.set_ylim(top=1.01)
    if key.startswith("adverse"):
        ax.set_ylim(bottom=-0.03 * max(1.0, ax.get_ylim()[1]))
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))


def _plot(results: dict[str, Any], path: pathlib.Path, note: str = "") -> None:
    """Per-seed robot LBA, adverse interactions and episode reward of each method, without and with perception noise."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.8))
    for ax, panel in zip(axes, PANELS):
        _plot_panel(ax, results, *panel)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles[:2], labels[:2], loc="lower center", ncol=2, fontsize=8, frameon=False)
    demos = f"{results['pairs']:,} demonstration pairs per seed" + (
        " (5% of state and action labels corrupted)" if results.get("noisy_demos") else " (clean)")
    title = f"Onion line, each method at the end of a {results['timesteps']:,}-step budget, {demos}, {_seed_range(results)}"
    fig.suptitle(title + (f"\n{note}" if note else ""), fontsize=10)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def replot(path: pathlib.Path, note: str = "") -> None:
    """Redraw the PNG next to a results JSON this script wrote (no training)."""
    _plot(json.loads(path.read_text()), path.with_suffix(".png"), note)
    print(f"-> {path.with_suffix('.png')}")


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS))
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--pairs", type=int, default=10_000)
    parser.add_argument("--timesteps", type=int, default=300_000)
    parser.add_argument("--eps", type=float, default=0.3, help="perception noise of the noisy condition")
    parser.add_argument("--noisy-demos", action="store_true",
                        help="demonstrations with 5%% of state labels and 5%% of action labels corrupted (as onion_end_of_budget.py --noisy)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--output", default=str(RESULTS / "baselines.json"))
    parser.add_argument("--resume", action="store_true", help="keep the rows already in <output>.jsonl")
    parser.add_argument("--no-plot", action="store_true")
    parser.add_argument("--replot", default=None, metavar="JSON", help="only redraw the PNG of this results JSON and stop")
    parser.add_argument("--note", default="", help="a second title line for --replot (e.g. what the defaults were)")
    args = parser.parse_args(argv)
    if args.replot:
        replot(pathlib.Path(args.replot), args.note)
        return json.loads(pathlib.Path(args.replot).read_text())
    methods = []
    for name in args.methods:
        try:
            method_class(name)
            methods.append(name)
        except ImportError as error:
            print(f"skipping {name}: {error}", flush=True)
    out = pathlib.Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    log = out.with_suffix(".jsonl")
    done = [json.loads(line) for line in log.read_text().splitlines() if line.strip()] if args.resume and log.exists() else []
    if not args.resume:
        log.write_text("")
    have = {(r["method"], r["seed"]) for r in done}
    jobs = [
        {"method": m, "seed": s, "pairs": args.pairs, "timesteps": args.timesteps, "eps": args.eps, "noisy": args.noisy_demos}
        for s in range(args.first_seed, args.first_seed + args.seeds)
        for m in methods
        if (m, s) not in have
    ]
    start = time.perf_counter()
    rows = list(done)
    with mp.get_context("spawn").Pool(args.workers) as pool, log.open("a") as sink:
        for row in pool.imap_unordered(run_one, jobs):
            rows.append(row)
            sink.write(json.dumps(row) + "\n")
            sink.flush()
    runs = {m: sorted((r for r in rows if r["method"] == m), key=lambda r: r["seed"]) for m in methods}
    results = {
        "what": "each method with its package defaults, measured at the end of the budget (no early stop, no selection)",
        "pairs": args.pairs,
        "timesteps": args.timesteps,
        "eps": args.eps,
        "noisy_demos": args.noisy_demos,
        "summary": {m: summarize(r) for m, r in runs.items() if r},
        "wilcoxon_dec_airl_vs": wilcoxon_against_dec_airl(runs),
        "runs": runs,
        "wall_seconds_this_call": time.perf_counter() - start,
    }
    from sb3_decairl.common.files import write_json

    write_json(out, results)
    print(json.dumps(results["summary"], indent=2))
    if not args.no_plot:
        _plot(results, out.with_suffix(".png"))
    return results


if __name__ == "__main__":
    main()
