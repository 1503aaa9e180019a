"""Where the feeding failures come from: a rare start mode of the scripted expert, and what BC needs to learn it.

In a few percent of episodes the scripted expert starts by swinging the arm's base joint fully negative (its first
robot action has joint 0 at or below ``SWING_START_JOINT0``): a *swing start*. This script counts the swing starts among
the demonstrations' episodes and among env seeds ``--eval-seed`` .. ``--eval-seed + --pool - 1``, then, for each
behaviour-cloning variant and seed, trains the feeding recipe's BC warm start alone (``learn(0)``: no adversarial
round; the recipe's training perception model), saves it, loads it back as a user would (``load_for_evaluation``)
and runs it on raw observations with the robot's view of the human offset by 0.1:

* on the Table-1 episodes (env seeds ``--eval-seed`` + 0..99, ``benchmarks/feeding_failures.py``'s), and
* on every swing start of the pool (the same policy, one episode per such seed);

and records the fit: the mean absolute error of its deterministic robot action on the demonstration states (as
recorded, without the perception model), on the swing-start episodes' rows and on the others'.

Variants (the recipe's settings with): ``recipe``; ``epochs100`` (100 BC epochs); ``pairs300k`` (300k
demonstration pairs, ``--demos-large``); ``pairs300k_epochs100``; ``net256_epochs100`` (256x256 ReLU actor and
critic, 100 epochs); ``swing_x10`` (the recorded demonstrations with each swing-start episode held 10 times,
:func:`with_repeated_swing_episodes`: the rare mode weighed up by its label; the fit is measured on the recorded
demonstrations). The same demonstrations for a full run::

    python -c "from benchmarks.feeding_rare_starts import *; \
        with_repeated_swing_episodes(JointDemos.load('runs/feeding_demos.npz')).save('runs/feeding_demos_swing_x10.npz')"

Run::

    python -m benchmarks.feeding_rare_starts [--demos runs/feeding_demos.npz] \
        [--demos-large runs/feeding_demos_300k.npz] [--seeds 0 1 2] [--variants NAME ...] [--pool 2000]

``--demos-large`` is recorded by ``python -m benchmarks.train_feeding_dec_airl --record-only --demo-pairs 300000
--demos runs/feeding_demos_300k.npz``. Each finished (variant, seed) is one line of
``benchmarks/results/feeding_rare_starts_runs.jsonl``; a restarted run skips the lines already there. The summary is
``feeding_rare_starts.json``, the figure ``feeding_rare_starts.png``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import torch
from torch import nn

from benchmarks.feeding import deployed_team
from benchmarks.feeding_failures import run_seeded_episodes
from benchmarks.figures import save_figure
from benchmarks.repo_paths import display_path
from benchmarks.train_feeding_dec_airl import load_for_evaluation

from sb3_decairl.common.files import write_json
from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.dec_airl import DecAIRL
from sb3_decairl.demos import JointDemos
from sb3_decairl.envs.feeding import FeedingEnv
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert
from sb3_decairl.envs.feeding.training import (FEEDING_DEC_AIRL_CONFIG, FEEDING_SWING_START_REPEATS,
                                               FEEDING_TRAINING_ENV_KWARGS, SWING_START_JOINT0, swing_start_episodes)

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
FEEDING = "sb3_decairl/Feeding-v0"
DEPLOYED_OFFSET = 0.1
#: the robot's action entries in the joint action
ROBOT_ACTION = slice(0, 7)
TABLE1_EPISODES = 100

VARIANTS: dict[str, dict[str, Any]] = {
    "recipe": {},
    "epochs100": {"bc_epochs": 100},
    "pairs300k": {"demos": "large"},
    "pairs300k_epochs100": {"demos": "large", "bc_epochs": 100},
    "net256_epochs100": {"bc_epochs": 100, "policy_kwargs": {"net_arch": {"pi": [256, 256], "vf": [256, 256]},
                                                               "activation_fn": nn.ReLU, "log_std_init": -3.2}},
    "swing_x10": {"demos": "swing_x10"},
}
#: how many times the ``swing_x10`` variant's demonstrations hold each swing-start episode
SWING_REPEATS = FEEDING_SWING_START_REPEATS


def swing_episode_rows(demos: JointDemos) -> np.ndarray:
    """Per demonstration row: whether its episode is a swing start (the episode's first robot action, joint 0)."""
    return np.isin(np.asarray(demos.episode_index), swing_start_episodes(demos))


def with_repeated_swing_episodes(demos: JointDemos, repeats: int = SWING_REPEATS) -> JointDemos:
    """``demos`` with each swing-start episode held ``repeats`` times (``JointDemos.repeat_episodes``): the rare mode
    weighed up by its label, an upper bound on what drawing rows by weight gives."""
    swing = swing_start_episodes(demos)
    if len(swing) == 0:
        raise ValueError("the demonstrations hold no swing start: nothing to weigh up")
    return demos.repeat_episodes(swing, repeats)


def swing_seeds(first_seed: int, pool: int) -> list[int]:
    """The env seeds of ``first_seed .. first_seed + pool - 1`` whose episode is a swing start for the expert."""
    venv = make_joint_vec_env(FeedingEnv, n_envs=1, seed=first_seed, env_kwargs={"perception_offset": DEPLOYED_OFFSET})
    expert = FeedingScriptedExpert(venv.envs)
    seeds = []
    for seed in range(first_seed, first_seed + pool):
        venv.seed(seed)
        action, _ = expert.predict(venv.reset())
        if float(np.asarray(action).reshape(-1)[0]) <= SWING_START_JOINT0:
            seeds.append(seed)
    venv.close()
    return seeds


def fit_error(model: Any, demos: JointDemos, swing_rows: np.ndarray) -> dict[str, float]:
    """Mean absolute error of the model's deterministic robot action on the demonstration states, swing-start
    episodes' rows and the others'."""
    actions, _ = model.predict(np.asarray(demos.obs, dtype=np.float32), deterministic=True)
    error = np.abs(np.asarray(actions)[:, ROBOT_ACTION] - np.asarray(demos.acts)[:, ROBOT_ACTION]).mean(axis=1)
    return {"swing_rows": float(error[swing_rows].mean()), "other_rows": float(error[~swing_rows].mean())}


def episode_summary(res: dict[str, Any]) -> dict[str, Any]:
    """The episode lists and means of :func:`run_seeded_episodes`, without the start poses."""
    return {k: v for k, v in res.items() if k != "start_pose"}


def run_variant(name: str, seed: int, demos: JointDemos, swing_rows: np.ndarray, table1_seeds: Sequence[int],
                pool_swing_seeds: Sequence[int], out_dir: Path, fit_demos: JointDemos | None = None,
                fit_swing_rows: np.ndarray | None = None) -> dict[str, Any]:
    """Train, save, reload and evaluate the BC start of variant ``name`` with ``seed`` (trained on ``demos``; its fit
    measured on ``fit_demos``, the recorded demonstrations, default ``demos``)."""
    settings = {k: v for k, v in VARIANTS[name].items() if k != "demos"}
    config = {**FEEDING_DEC_AIRL_CONFIG, **settings}
    trainer = DecAIRL(FEEDING, demos, env_kwargs=FEEDING_TRAINING_ENV_KWARGS, seed=seed, **config)
    t = time.perf_counter()
    trainer.learn(0)
    bc_seconds = time.perf_counter() - t
    path = out_dir / f"{name}_seed{seed}.zip"
    path.parent.mkdir(parents=True, exist_ok=True)
    trainer.save(path)
    trainer.env.close()
    model = load_for_evaluation(path)
    policy = lambda venv: deployed_team(model, venv)  # noqa: E731
    return {"variant": name, "seed": seed, "bc_seconds": bc_seconds, "model": display_path(path),
            "bc_final_loss": float(trainer.bc_losses[-1]),
            "fit_error": fit_error(model, demos if fit_demos is None else fit_demos,
                                   swing_rows if fit_swing_rows is None else fit_swing_rows),
            "table1": episode_summary(run_seeded_episodes(policy, table1_seeds, DEPLOYED_OFFSET)),
            "swing_starts": episode_summary(run_seeded_episodes(policy, pool_swing_seeds, DEPLOYED_OFFSET))}


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Per variant: each seed's Table-1 mean reward and failed episodes, failed swing starts, fit errors."""
    out: dict[str, Any] = {}
    for name in VARIANTS:
        rows = sorted((r for r in runs if r["variant"] == name), key=lambda r: r["seed"])
        if not rows:
            continue
        out[name] = {
            "seeds": [r["seed"] for r in rows],
            "table1_mean_reward": [r["table1"]["mean_reward"] for r in rows],
            "table1_failed": [r["table1"]["failed_episodes"] for r in rows],
            "table1_mean_adverse": [r["table1"]["mean_adverse"] for r in rows],
            "swing_failed": [r["swing_starts"]["failed_episodes"] for r in rows],
            "swing_episodes": [r["swing_starts"]["n_episodes"] for r in rows],
            "swing_mean_reward": [r["swing_starts"]["mean_reward"] for r in rows],
            "fit_error_swing_rows": [r["fit_error"]["swing_rows"] for r in rows],
            "fit_error_other_rows": [r["fit_error"]["other_rows"] for r in rows],
            "bc_seconds": [r["bc_seconds"] for r in rows],
        }
    return out


def plot(summary: dict[str, Any], expert_reward: float, path: Path) -> None:
    """Per variant and seed: Table-1 mean reward, share of failed swing starts, fit error on swing vs other rows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(summary)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for i, name in enumerate(names):
        row = summary[name]
        x = np.full(len(row["seeds"]), i, dtype=float) + np.linspace(-0.15, 0.15, len(row["seeds"]))
        axes[0].scatter(x, row["table1_mean_reward"], color="tab:blue")
        axes[1].scatter(x, np.asarray(row["swing_failed"]) / np.maximum(1, row["swing_episodes"]), color="tab:red")
        axes[2].scatter(x, row["fit_error_swing_rows"], color="tab:red", label="swing-start rows" if i == 0 else None)
        axes[2].scatter(x, row["fit_error_other_rows"], color="tab:blue", label="other rows" if i == 0 else None)
    axes[0].axhline(expert_reward, color="k", ls="--", lw=1, label="scripted expert")
    axes[0].axhline(0.964 * expert_reward, color="tab:green", ls=":", lw=1, label="goal 0.964x expert")
    axes[0].set_ylabel("Table-1 episodes: mean reward (offset 0.1)")
    axes[1].set_ylabel("swing starts: share failed (offset 0.1)")
    axes[2].set_ylabel("BC fit: mean |robot action error|")
    for ax in axes:
        ax.set_xticks(range(len(names)), names, rotation=20, fontsize=8)
    axes[0].legend(fontsize=7)
    axes[2].legend(fontsize=7)
    fig.suptitle("Feeding: the BC start on the expert's rare swing starts, per variant (dots: seeds)", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", default=str(ROOT / "runs" / "feeding_demos.npz"))
    parser.add_argument("--demos-large", default=str(ROOT / "runs" / "feeding_demos_300k.npz"))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--eval-seed", type=int, default=1000)
    parser.add_argument("--pool", type=int, default=2000, help="env seeds searched for swing starts")
    parser.add_argument("--out", default=str(ROOT / "runs" / "feeding_rare_starts"))
    parser.add_argument("--output-name", default="feeding_rare_starts")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    runs_path = RESULTS / f"{args.output_name}_runs.jsonl"
    summary_path = RESULTS / f"{args.output_name}.json"
    done = {(r["variant"], r["seed"]) for r in map(json.loads, runs_path.read_text().splitlines())} \
        if runs_path.exists() else set()
    demo_sets: dict[str, JointDemos] = {}
    swing_rows: dict[str, np.ndarray] = {}
    keys = {VARIANTS[v].get("demos", "small") for v in args.variants}
    for key, file in (("small", args.demos), ("large", args.demos_large)):
        if key in keys or (key == "small" and "swing_x10" in keys):
            demo_sets[key] = JointDemos.load(file)
            swing_rows[key] = swing_episode_rows(demo_sets[key])
            print(f"{file}: {len(demo_sets[key])} pairs, swing-start rows {swing_rows[key].mean():.4f}", flush=True)
    if "swing_x10" in keys:
        demo_sets["swing_x10"] = with_repeated_swing_episodes(demo_sets["small"])
        swing_rows["swing_x10"] = swing_episode_rows(demo_sets["swing_x10"])
    pool_swing = swing_seeds(args.eval_seed, args.pool)
    table1_seeds = list(range(args.eval_seed, args.eval_seed + TABLE1_EPISODES))
    print(f"swing starts among env seeds {args.eval_seed}..{args.eval_seed + args.pool - 1}: {len(pool_swing)}; "
          f"among the Table-1 episodes: {[s - args.eval_seed for s in pool_swing if s in table1_seeds]}", flush=True)
    expert = {key: run_seeded_episodes(lambda venv: FeedingScriptedExpert(venv.envs), seeds, DEPLOYED_OFFSET)
              for key, seeds in (("table1", table1_seeds), ("swing_starts", pool_swing))}
    print(f"scripted expert: Table-1 {expert['table1']['mean_reward']:.1f}; swing starts "
          f"{expert['swing_starts']['mean_reward']:.1f}, failed {expert['swing_starts']['failed_episodes']}", flush=True)
    for name in args.variants:
        key = VARIANTS[name].get("demos", "small")
        for seed in args.seeds:
            if (name, seed) in done:
                continue
            row = run_variant(name, seed, demo_sets[key], swing_rows[key], table1_seeds, pool_swing, Path(args.out),
                              fit_demos=demo_sets.get("small") if key == "swing_x10" else None,
                              fit_swing_rows=swing_rows.get("small") if key == "swing_x10" else None)
            with runs_path.open("a") as f:
                f.write(json.dumps(row) + "\n")
            print(f"{name} seed {seed}: Table-1 {row['table1']['mean_reward']:.1f} failed "
                  f"{row['table1']['failed_episodes']}; swing starts failed {row['swing_starts']['failed_episodes']}/"
                  f"{row['swing_starts']['n_episodes']}; fit error swing {row['fit_error']['swing_rows']:.3f} other "
                  f"{row['fit_error']['other_rows']:.3f}; BC {row['bc_seconds']:.0f} s", flush=True)
    runs = [json.loads(line) for line in runs_path.read_text().splitlines()]
    summary = {"what": __doc__.splitlines()[0], "swing_joint0": SWING_START_JOINT0, "offset": DEPLOYED_OFFSET,
               "eval_seed": args.eval_seed, "pool": args.pool, "pool_swing_seeds": pool_swing,
               "demo_swing_row_share": {k: float(v.mean()) for k, v in swing_rows.items()},
               "expert": {k: episode_summary(v) for k, v in expert.items()}, "variants": summarize(runs)}
    write_json(summary_path, summary)
    plot(summary["variants"], expert["table1"]["mean_reward"], RESULTS / f"{args.output_name}.png")
    return summary


if __name__ == "__main__":
    main()
