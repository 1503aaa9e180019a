"""The ``sb3-decairl`` command line: record demonstrations, train Dec-AIRL, evaluate, quickstart.

Run ``sb3-decairl COMMAND --help`` for the options of each command.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

DOMAINS = ("onion",)


def _write_json(path: pathlib.Path, data: Any) -> None:
    """Write JSON atomically (temporary file, then rename), numpy values converted."""
    from sb3_decairl.common.files import write_json

    write_json(path, data, default=_json_default)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


# ---------------------------------------------------------------------- commands
def cmd_record(args: argparse.Namespace) -> dict[str, Any]:
    """Record expert demonstrations to ``.npz`` and print the expert's table."""
    from sb3_decairl.common.metrics import evaluate_team, format_table
    from sb3_decairl.envs.onion_sorting import OnionSortingExpert, OnionSortingVecEnv
    from sb3_decairl.tasks import record_onion_demos

    start = time.perf_counter()
    demos = record_onion_demos(n_episodes=args.episodes, n_pairs=args.pairs, seed=args.seed)
    demos.save(args.output)
    expert_row = evaluate_team(OnionSortingVecEnv(16, seed=args.seed), OnionSortingExpert(), n_episodes=100, seed=args.seed)
    print(f"recorded {len(demos)} joint state-action pairs in {demos.n_episodes} episodes -> {args.output} "
          f"({time.perf_counter() - start:.1f} s)")
    print(format_table({"expert": expert_row}, columns=["mean_reward", "mean_steps", "mean_adverse", "n_episodes"]))
    return {"pairs": len(demos), "episodes": demos.n_episodes, "expert": expert_row}


def _train(demos_path: str, args: argparse.Namespace, callback: Any = None) -> Any:
    import torch

    from sb3_decairl import DecAIRL

    torch.set_num_threads(1)  # small nets: one thread is fastest (DESIGN 8), and two runs side by side don't thrash
    trainer = DecAIRL("sb3_decairl/OnionSorting-v0", demos_path, n_envs=args.n_envs, seed=args.seed,
                      policy_kwargs={"actor_obs": args.actor_obs}, gen_reward=args.gen_reward, verbose=args.verbose)
    trainer.learn(args.timesteps, callback=callback, progress_bar=not args.no_progress)
    return trainer


def cmd_train(args: argparse.Namespace) -> dict[str, Any]:
    """Train Dec-AIRL on a demonstrations file and save the trainer."""
    start = time.perf_counter()
    trainer = _train(args.demos, args)
    trainer.save(args.output)
    print(f"trained for {trainer.num_timesteps} env steps in {time.perf_counter() - start:.1f} s -> {args.output}")
    return {"timesteps": trainer.num_timesteps}


def _print_evaluation(results: dict[str, dict[str, Any]]) -> None:
    from sb3_decairl.common.metrics import format_table

    columns = [
        "lba_demo_robot", "lba_demo_human", "lba_reachable_robot", "lba_reachable_human",
        "adverse_combinations", "adverse_reachable", "mean_reward", "mean_steps", "mean_adverse",
        "team_precision", "team_recall",
    ]
    print(format_table(results, columns=[c for c in columns if any(c in row for row in results.values())]))


def cmd_evaluate(args: argparse.Namespace) -> dict[str, Any]:
    """Evaluate a trained model with the DESIGN 6 metrics, with and without perception noise."""
    from sb3_decairl import DecAIRL
    from sb3_decairl.common.demos import JointDemos
    from sb3_decairl.tasks import evaluate_onion

    trainer = DecAIRL.load(args.model)
    demos = JointDemos.load(args.demos) if args.demos else None
    results = evaluate_onion(trainer, demos, n_episodes=args.episodes, eps=args.eps, seed=args.seed)
    _print_evaluation(results)
    if args.json:
        _write_json(pathlib.Path(args.json), results)
        print(f"metrics -> {args.json}")
    return results


def cmd_quickstart(args: argparse.Namespace) -> dict[str, Any]:
    """Record demonstrations on the onion line, train Dec-AIRL, evaluate, print the table, save a plot.

    Training runs for the whole budget; the policies kept are those that scored best on demonstration
    episodes held out from training (what a user without the optimal policy can do). LBA against the optimal
    policy on every expert-reachable state is tracked and reported, never used to stop or select.
    """
    import torch

    from sb3_decairl.common.callbacks import HeldOutDemoCallback, LBACallback
    from sb3_decairl.tasks import evaluate_onion, onion_action_masks, onion_reachable_states, record_onion_demos

    torch.set_num_threads(1)
    out = pathlib.Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    demos = record_onion_demos(n_pairs=args.pairs, seed=args.seed)
    demos_path = out / "onion_demos.npz"
    demos.save(demos_path)
    train_demos, selection_demos = demos.split_episodes(args.held_out, seed=args.seed)
    train_path = out / "onion_demos_train.npz"
    train_demos.save(train_path)
    print(f"[1/3] recorded {len(demos)} expert pairs ({demos.n_episodes} episodes) -> {demos_path}; "
          f"{selection_demos.n_episodes} episodes held out for model selection")
    selector = HeldOutDemoCallback(selection_demos)
    reachable, expert_actions = onion_reachable_states()
    reachable_tracker = LBACallback(reachable, expert_actions, demos.layout, onion_action_masks(reachable))
    print(f"[2/3] training Dec-AIRL for {args.timesteps} env steps, keeping the policies best on the held-out episodes")
    trainer = _train(str(train_path), args, callback=[selector, reachable_tracker])
    trainer.save(out / "dec_airl_onion.zip")
    train_time = time.perf_counter() - start
    print(f"[3/3] evaluating the policies of step {selector.best_timesteps} (held-out LBA {selector.best_score:.3f}; "
          f"training took {train_time:.1f} s, {trainer.num_timesteps} env steps)")
    evaluation_demos = record_onion_demos(n_pairs=2000, seed=args.seed + 1000)
    results = evaluate_onion(trainer, evaluation_demos, n_episodes=args.episodes, eps=args.eps, seed=args.seed)
    _print_evaluation(results)
    summary = {"results": results, "selected_timesteps": selector.best_timesteps, "held_out_lba_history": selector.history,
               "reachable_lba_history": reachable_tracker.history, "train_seconds": train_time}
    _write_json(out / "quickstart.json", summary)
    curves = {"held-out demonstration episodes (selection)": selector.history,
              "expert-reachable states (reported only)": reachable_tracker.history}
    _plot_lba(curves, demos.layout.agents, out / "lba_curve.png", selected=selector.best_timesteps)
    print(f"table -> {out / 'quickstart.json'}, plot -> {out / 'lba_curve.png'} "
          f"(total {time.perf_counter() - start:.1f} s)")
    return summary


def _plot_lba(
    curves: dict[str, list[dict[str, Any]]], agents: Sequence[str], path: pathlib.Path, selected: int | None = None
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for (label, history), style in zip(curves.items(), ("-", "--")):
        steps = [h["timesteps"] for h in history]
        for agent in agents:
            ax.plot(steps, [h[agent] for h in history], style, marker=".", label=f"{agent}, {label}")
    if selected is not None:
        ax.axvline(selected, color="gray", lw=0.8, ls=":", label="kept policies")
    ax.set_xlabel("env steps")
    ax.set_ylabel("LBA")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("Dec-AIRL on the onion line")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ---------------------------------------------------------------------- parser
def _add_train_options(parser: argparse.ArgumentParser, timesteps: int) -> None:
    parser.add_argument("--timesteps", type=int, default=timesteps, help="env steps of training (default: %(default)s)")
    parser.add_argument("--n-envs", type=int, default=32, help="parallel env copies (default: %(default)s)")
    parser.add_argument("--actor-obs", choices=("local", "global"), default="local",
                        help="local: Dec-AIRL (default); global: the MMDP ablation")
    parser.add_argument("--gen-reward", choices=("airl", "softplus", "shaped"), default="airl",
                        help="generator reward (default: %(default)s)")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (default: %(default)s)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sb3-decairl``."""
    parser = argparse.ArgumentParser(prog="sb3-decairl", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    rec = sub.add_parser("record", help="record expert demonstrations to .npz", description=cmd_record.__doc__)
    rec.add_argument("--env", choices=DOMAINS, default="onion", help="domain (default: %(default)s)")
    rec.add_argument("--episodes", type=int, default=40, help="episodes to record (default: %(default)s)")
    rec.add_argument("--pairs", type=int, default=None, help="record this many state-action pairs instead")
    rec.add_argument("--seed", type=int, default=0, help="seed (default: %(default)s)")
    rec.add_argument("--output", default="onion_demos.npz", help="output file (default: %(default)s)")
    rec.set_defaults(func=cmd_record)

    tr = sub.add_parser("train", help="train Dec-AIRL from a demonstrations file", description=cmd_train.__doc__)
    tr.add_argument("demos", help="demonstrations .npz (from `sb3-decairl record`)")
    tr.add_argument("--env", choices=DOMAINS, default="onion", help="domain (default: %(default)s)")
    tr.add_argument("--seed", type=int, default=0, help="seed (default: %(default)s)")
    tr.add_argument("--output", default="dec_airl_onion.zip", help="model file (default: %(default)s)")
    _add_train_options(tr, 300_000)
    tr.set_defaults(func=cmd_train)

    ev = sub.add_parser("evaluate", help="evaluate a trained model (table + JSON)", description=cmd_evaluate.__doc__)
    ev.add_argument("model", help="model .zip (from `sb3-decairl train`)")
    ev.add_argument("--env", choices=DOMAINS, default="onion", help="domain (default: %(default)s)")
    ev.add_argument("--demos", default=None, help="demonstrations .npz for LBA on demonstration states")
    ev.add_argument("--episodes", type=int, default=100, help="rollout episodes (default: %(default)s)")
    ev.add_argument("--eps", type=float, default=0.3, help="perception noise of the noisy evaluation (default: %(default)s)")
    ev.add_argument("--seed", type=int, default=0, help="seed (default: %(default)s)")
    ev.add_argument("--json", default="evaluation.json", help="JSON output (default: %(default)s)")
    ev.set_defaults(func=cmd_evaluate)

    qs = sub.add_parser("quickstart", help="record, train, evaluate and plot on the onion line",
                        description=cmd_quickstart.__doc__)
    qs.add_argument("--pairs", type=int, default=10_000, help="expert pairs to record (default: %(default)s)")
    qs.add_argument("--seed", type=int, default=0, help="seed (default: %(default)s)")
    qs.add_argument("--episodes", type=int, default=100, help="evaluation episodes (default: %(default)s)")
    qs.add_argument("--eps", type=float, default=0.3, help="perception noise (default: %(default)s)")
    qs.add_argument("--held-out", type=float, default=0.1,
                    help="fraction of the demonstration episodes held out for model selection (default: %(default)s)")
    qs.add_argument("--output-dir", default="quickstart_output", help="where files go (default: %(default)s)")
    _add_train_options(qs, 300_000)
    qs.set_defaults(func=cmd_quickstart)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sb3-decairl`` console script."""
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except (ValueError, FileNotFoundError) as error:
        print(f"sb3-decairl {args.command}: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
