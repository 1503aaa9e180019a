"""The team's reward at every checkpoint of a feeding run, in the deployment condition (the 0.1 offset) and without:
does the adversarial phase keep what the BC warm start gives?

Run::

    python benchmarks/feeding_checkpoints.py --bc runs/feeding_deployed_bc.zip \
        --checkpoints 'runs/feeding_deployed_dec_airl_checkpoint_*.zip' [--episodes 20] \
        [--output benchmarks/results/feeding_checkpoints.json]

Writes the JSON and a PNG of reward against env steps (mean over the episodes, the expert's for reference).
"""

from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from feeding import OFFSETS, evaluate  # noqa: E402

from sb3_decairl.algorithms import load_trainer  # noqa: E402
from sb3_decairl.common.files import atomic_write, write_json  # noqa: E402
from sb3_decairl.envs.feeding_expert import FeedingScriptedExpert  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bc", required=True, help="the trainer right after its BC warm start (step 0)")
    parser.add_argument("--checkpoints", required=True, help="glob of the run's numbered checkpoints")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=2000)
    parser.add_argument("--output", default=str(RESULTS / "feeding_checkpoints.json"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    paths = [Path(args.bc)] + sorted((Path(p) for p in glob.glob(args.checkpoints)),
                                     key=lambda p: int(p.stem.split("_")[-1]))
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
    result = {"episodes": args.episodes, "seed": args.seed, "rows": rows,
              "expert": {cond: float(expert[cond]["mean_reward"]) for cond in OFFSETS}}
    write_json(args.output, result)
    _plot(result, Path(args.output).with_suffix(".png"))
    return result


def _plot(result: dict, path: Path) -> None:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [r["timesteps"] for r in result["rows"]]
    fig, ax = plt.subplots(figsize=(7, 4))
    for cond, color, label in (("offset_0.1", "tab:red", "with the 0.1 perception offset (deployment)"),
                               ("no_offset", "tab:blue", "without the offset")):
        ax.plot(steps, [r[cond]["mean_reward"] for r in result["rows"]], "-o", color=color, label=f"Dec-AIRL, {label}")
    ax.axhline(result["expert"]["offset_0.1"], color="gray", linestyle="--", label="scripted expert")
    ax.axhline(result["rows"][0]["offset_0.1"]["mean_reward"], color="tab:red", linestyle=":", alpha=0.6,
               label="BC warm start, with the offset")
    ax.set_xlabel("env steps of the adversarial phase (0 = right after the BC warm start)")
    ax.set_ylabel(f"mean episode reward ({result['episodes']} episodes)")
    ax.set_title("Feeding trained as deployed: the team's reward at every checkpoint", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120)
    plt.close(fig)
    atomic_write(path, buffer.getvalue())


if __name__ == "__main__":
    main()
