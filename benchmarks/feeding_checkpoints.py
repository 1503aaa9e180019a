"""The team's reward at every checkpoint of a feeding run, in the deployment condition (the 0.1 offset) and without:
does the adversarial phase keep what the BC warm start gives?

Run::

    python -m benchmarks.feeding_checkpoints --bc runs/feeding_deployed_bc.zip \
        --checkpoints 'runs/feeding_deployed_dec_airl_checkpoint_*.zip' [--episodes 20] \
        [--output benchmarks/results/feeding_checkpoints.json]

Writes the JSON and a PNG of reward against env steps (mean over the episodes, the expert's for reference);
``--replot [--output JSON]`` redraws the PNG from the JSON alone.
"""

from __future__ import annotations

import argparse
import glob
from pathlib import Path

import torch

from benchmarks.feeding import OFFSETS, evaluate

from sb3_decairl.algorithms import load_trainer
from sb3_decairl.common.files import atomic_write, write_json
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

RESULTS = Path(__file__).resolve().parent / "results"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bc", help="the trainer right after its BC warm start (step 0)")
    parser.add_argument("--checkpoints", help="glob of the run's numbered checkpoints")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=2000)
    parser.add_argument("--output", default=str(RESULTS / "feeding_checkpoints.json"))
    parser.add_argument("--replot", action="store_true", help="only redraw the PNG from the --output JSON (no evaluation)")
    args = parser.parse_args(argv)
    if args.replot:
        return replot(Path(args.output))
    if not (args.bc and args.checkpoints):
        parser.error("--bc and --checkpoints are required (unless --replot)")
    torch.set_num_threads(1)
    paths = [Path(args.bc)] + sorted(Path(p) for p in glob.glob(args.checkpoints))
    rows = []
    expert = evaluate(lambda venv: FeedingScriptedExpert(venv.envs), args.episodes, args.seed, 4)
    for path in paths:
        trainer = load_trainer(path)
        res = evaluate(lambda venv, t=trainer: t, args.episodes, args.seed, 4)
        row = {"checkpoint": path.name, "timesteps": int(trainer.num_timesteps)}
        for cond in OFFSETS:
            row[cond] = {k: float(res[cond][k]) for k in ("mean_reward", "mean_steps", "mean_adverse")}
        rows.append(row)
        print(f"{row['timesteps']:>8d} steps: reward {row['offset_0.1']['mean_reward']:7.1f} with the offset, "
              f"{row['no_offset']['mean_reward']:7.1f} without", flush=True)
    rows.sort(key=lambda row: row["timesteps"])  # the files' names need not sort by step (..._50000_steps.zip)
    result = {"episodes": args.episodes, "seed": args.seed, "rows": rows,
              "expert": {cond: float(expert[cond]["mean_reward"]) for cond in OFFSETS}}
    write_json(args.output, result)
    _plot(result, Path(args.output).with_suffix(".png"))
    return result


def _title(result: dict) -> str:
    """What the figure shows: which run, how often it was saved, how each point was measured."""
    steps = [r["timesteps"] for r in result["rows"]]
    every = steps[2] - steps[1] if len(steps) > 2 else None
    saved = f"checkpoints every {every:,} env steps" if every else f"{len(steps)} checkpoints"
    return (f"Feeding, Dec-AIRL trained as deployed: one training run, {saved} to {steps[-1]:,}\n"
            f"the team's mean reward over {result['episodes']} episodes per checkpoint (evaluation seed {result['seed']})")


def _plot(result: dict, path: Path) -> None:
    """Mean episode reward at every checkpoint, with and without the perception offset, against the references."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import StrMethodFormatter

    steps = [r["timesteps"] for r in result["rows"]]
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    for cond, color, label in (("offset_0.1", "tab:red", "with the 0.1 perception offset (deployment)"),
                               ("no_offset", "tab:blue", "without the offset")):
        ax.plot(steps, [r[cond]["mean_reward"] for r in result["rows"]], "-o", color=color, label=f"Dec-AIRL, {label}")
    ax.axhline(result["expert"]["offset_0.1"], color="gray", linestyle="--",
               label=f"scripted expert ({result['expert']['offset_0.1']:.1f}, the same with and without the offset)")
    ax.axhline(result["rows"][0]["offset_0.1"]["mean_reward"], color="tab:red", linestyle=":", alpha=0.6,
               label="BC warm start alone, with the offset")
    ax.set_xlabel("env steps of the adversarial phase (0 = right after the BC warm start)")
    ax.set_ylabel(f"mean episode reward ({result['episodes']} episodes)")
    ax.xaxis.set_major_formatter(StrMethodFormatter("{x:,.0f}"))
    ax.set_title(_title(result), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120)
    plt.close(fig)
    atomic_write(path, buffer.getvalue())


def replot(path: Path) -> dict:
    """Redraw the PNG next to a results JSON this script wrote (no evaluation)."""
    import json

    result = json.loads(path.read_text())
    _plot(result, path.with_suffix(".png"))
    print(f"-> {path.with_suffix('.png')}")
    return result


if __name__ == "__main__":
    main()
