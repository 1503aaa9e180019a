"""The feeding recipe's behaviour-cloning start, measured apart: BC alone, deployed in the paper's condition.

For each actor variant and seed: a DecAIRL with the package's feeding recipe (``FEEDING_DEC_AIRL_CONFIG``, the
training perception model ``FEEDING_TRAINING_ENV_KWARGS``; the observation statistics fitted to the demonstration
states and frozen, as the recipe does) and the variant's actor, its BC warm start alone (``learn(0)``: no adversarial
round), saved, loaded back as a user would (``load_for_evaluation``) and run on raw observations with the robot's view
of the human offset by 0.1, ``--episodes`` episodes from env seed ``--eval-seed``. An episode *fails* when no food is
delivered or its reward is below 0.

Variants (the issue's grid): the actor net and activation (256x256 tanh, the recipe's; 128x128 ReLU), the initial
log standard deviation (0, -3.2) and gSDE (off, on), named ``<net>_std<log_std_init>[_sde]``.

Run::

    python -m benchmarks.feeding_bc_start [--demos runs/feeding_demos.npz] [--seeds 0 1 2] [--episodes 100] \
        [--variants NAME ...] [--out runs/feeding_bc_start] [--replot]

Each finished (variant, seed) is one line of ``benchmarks/results/feeding_bc_start_runs.jsonl``; a restarted run
skips the lines already there. The summary is ``feeding_bc_start.json`` and the figure ``feeding_bc_start.png``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from benchmarks.figures import save_figure
from benchmarks.repo_paths import display_path
from benchmarks.train_feeding_dec_airl import load_for_evaluation

from sb3_decairl.common.files import write_json
from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.dec_airl import DecAIRL
from sb3_decairl.demos import JointDemos
from sb3_decairl.envs.feeding import FeedingEnv
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert
from sb3_decairl.envs.feeding.training import FEEDING_DEC_AIRL_CONFIG, FEEDING_TRAINING_ENV_KWARGS
from sb3_decairl.evaluation import evaluate_team

ROOT = Path(__file__).resolve().parent.parent

RESULTS = ROOT / "benchmarks" / "results"
FEEDING = "sb3_decairl/Feeding-v0"
DEPLOYED_OFFSET = 0.1

#: net name -> (hidden sizes of actors and critic, activation)
NETS: dict[str, tuple[list[int], type[nn.Module]]] = {"256tanh": ([256, 256], nn.Tanh), "128relu": ([128, 128], nn.ReLU)}
LOG_STD_INITS = (0.0, -3.2)


def variant_names() -> list[str]:
    """Every variant of the grid, the recipe's first."""
    return [f"{net}_std{std:g}{'_sde' if sde else ''}" for net in NETS for std in LOG_STD_INITS for sde in (False, True)]


def variant_settings(name: str) -> dict[str, Any]:
    """The DecAIRL keyword arguments that differ from the recipe for variant ``name``."""
    net, rest = name.split("_std", 1)
    sde = rest.endswith("_sde")
    log_std = float(rest.removesuffix("_sde"))
    sizes, activation = NETS[net]
    policy_kwargs = {"net_arch": {"pi": list(sizes), "vf": list(sizes)}, "activation_fn": activation,
                     "log_std_init": log_std}
    settings: dict[str, Any] = {"policy_kwargs": policy_kwargs, "use_sde": sde}
    if sde:
        settings["sde_sample_freq"] = 16
    return settings


def failed_episodes(res: dict[str, Any]) -> np.ndarray:
    """Per episode: no food delivered, or an episode reward below 0."""
    food = np.asarray(res.get("food_eaten", np.zeros(res["n_episodes"])))
    return (food <= 0) | (np.asarray(res["rewards"]) < 0)


def deployed(policy_factory: Any, episodes: int, seed: int, n_envs: int) -> dict[str, Any]:
    """``evaluate_team`` with the robot's view of the human offset by 0.1; per-episode lists and means."""
    venv = make_joint_vec_env(FeedingEnv, n_envs=n_envs, seed=seed, env_kwargs={"perception_offset": DEPLOYED_OFFSET})
    res = evaluate_team(venv, policy_factory(venv), n_episodes=episodes, seed=seed, adverse_key="adverse",
                        count_keys=("food_eaten",), count_mode="last")
    venv.close()
    failed = failed_episodes(res)
    out = {key: np.asarray(res[key]).tolist() for key in ("rewards", "steps", "adverse")}
    out["food_eaten"] = np.asarray(res.get("food_eaten", np.zeros(res["n_episodes"]))).tolist()
    out.update(mean_reward=float(np.mean(out["rewards"])), median_reward=float(np.median(out["rewards"])),
               mean_steps=float(np.mean(out["steps"])), mean_adverse=float(np.mean(out["adverse"])),
               failed_episodes=int(failed.sum()), n_episodes=int(res["n_episodes"]))
    return out


def bc_start(variant: str, seed: int, demos: JointDemos, path: Path) -> dict[str, Any]:
    """Train the BC start of ``variant`` with ``seed`` and save it to ``path``; its losses and seconds."""
    config = {**FEEDING_DEC_AIRL_CONFIG, **variant_settings(variant)}
    trainer = DecAIRL(FEEDING, demos, env_kwargs=FEEDING_TRAINING_ENV_KWARGS, seed=seed, **config)
    t = time.perf_counter()
    trainer.learn(0)
    seconds = time.perf_counter() - t
    path.parent.mkdir(parents=True, exist_ok=True)
    trainer.save(path)
    trainer.env.close()
    return {"bc_losses": [float(x) for x in trainer.bc_losses], "bc_seconds": seconds}


def summarize(runs: list[dict[str, Any]], expert: dict[str, Any] | None) -> dict[str, Any]:
    """Per variant: each seed's deployed mean reward and failed episodes; median and worst seed."""
    out: dict[str, Any] = {}
    for name in variant_names():
        rows = sorted((r for r in runs if r["variant"] == name), key=lambda r: r["seed"])
        if not rows:
            continue
        means = [r["deployed"]["mean_reward"] for r in rows]
        fails = [r["deployed"]["failed_episodes"] for r in rows]
        out[name] = {
            "settings": {k: (v.__name__ if isinstance(v, type) else v) for k, v in variant_settings(name).items()
                         if k != "policy_kwargs"} | {
                "policy_kwargs": {k: (v.__name__ if isinstance(v, type) else v)
                                  for k, v in variant_settings(name)["policy_kwargs"].items()}},
            "seeds": [r["seed"] for r in rows], "mean_reward": means, "failed_episodes": fails,
            "mean_steps": [r["deployed"]["mean_steps"] for r in rows],
            "mean_adverse": [r["deployed"]["mean_adverse"] for r in rows],
            "median_seed_reward": float(np.median(means)), "worst_seed_reward": float(np.min(means)),
            "worst_seed_failed": int(np.max(fails)),
        }
        if expert is not None:
            out[name]["median_seed_ratio_to_expert"] = float(np.median(means)) / expert["mean_reward"]
    return out


def plot(summary: dict[str, Any], expert: dict[str, Any] | None, path: Path, title: str) -> None:
    """Deployed mean reward per variant (a dot per seed, a bar at the median), failed episodes beside."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(summary)
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [3, 2]})
    x = np.arange(len(names))
    ax.bar(x, [summary[n]["median_seed_reward"] for n in names], color="#9ecae1", label="median seed")
    for i, n in enumerate(names):
        ax.scatter([i] * len(summary[n]["mean_reward"]), summary[n]["mean_reward"], color="#08519c", s=18, zorder=3,
                   label="one seed" if i == 0 else None)
    if expert is not None:
        ax.axhline(expert["mean_reward"], color="k", ls="--", lw=1, label=f"scripted expert {expert['mean_reward']:.1f}")
    ax.set_xticks(x, names, rotation=35, ha="right", fontsize=8)
    ax.set_ylabel("mean episode reward, deployed (offset 0.1)")
    ax.legend(fontsize=8)
    for i, n in enumerate(names):
        ax2.scatter([i] * len(summary[n]["failed_episodes"]), summary[n]["failed_episodes"], color="#a50f15", s=18)
    ax2.set_xticks(x, names, rotation=35, ha="right", fontsize=8)
    ax2.set_ylabel("failed episodes per seed (no food, or reward < 0)")
    ax2.axhline(2, color="k", ls=":", lw=1, label="goal: at most 2 per 100")
    ax2.legend(fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", default=str(ROOT / "runs" / "feeding_demos.npz"))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--variants", nargs="+", default=variant_names(), choices=variant_names())
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--eval-seed", type=int, default=1000)
    parser.add_argument("--eval-envs", type=int, default=4)
    parser.add_argument("--out", default=str(ROOT / "runs" / "feeding_bc_start"))
    parser.add_argument("--output-name", default="feeding_bc_start")
    parser.add_argument("--replot", action="store_true", help="rewrite the summary and figure from the runs file")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    runs_path = RESULTS / f"{args.output_name}_runs.jsonl"
    runs = [json.loads(line) for line in runs_path.read_text().splitlines()] if runs_path.exists() else []
    expert_path = RESULTS / f"{args.output_name}_expert.json"
    expert = json.loads(expert_path.read_text()) if expert_path.exists() else None
    if not args.replot:
        if expert is None:
            expert = deployed(lambda venv: FeedingScriptedExpert(venv.envs), args.episodes, args.eval_seed,
                              args.eval_envs)
            write_json(expert_path, expert)
        demos = JointDemos.load(args.demos)
        done = {(r["variant"], r["seed"]) for r in runs}
        for seed in args.seeds:
            for variant in args.variants:
                if (variant, seed) in done:
                    continue
                model_path = Path(args.out) / f"{variant}_seed{seed}.zip"
                trained = bc_start(variant, seed, demos, model_path)
                model = load_for_evaluation(model_path)
                result = deployed(lambda venv, m=model: m, args.episodes, args.eval_seed, args.eval_envs)
                row = {"variant": variant, "seed": seed, **trained, "deployed": result,
                       "model": display_path(model_path)}
                runs.append(row)
                with open(runs_path, "a") as f:
                    f.write(json.dumps(row) + "\n")
                print(f"{variant:>20s} seed {seed}: deployed reward {result['mean_reward']:7.1f} "
                      f"(median episode {result['median_reward']:6.1f}), failed {result['failed_episodes']:3d}, "
                      f"steps {result['mean_steps']:5.1f}, adverse {result['mean_adverse']:4.1f}, "
                      f"BC {trained['bc_seconds']:.0f} s", flush=True)
    summary = summarize(runs, expert)
    result = {
        "what": "BC warm start alone (the feeding recipe's demonstrations, perception model and observation "
                "normalization; no adversarial round), deployed with the robot's view of the human offset by 0.1",
        "episodes": args.episodes, "eval_seed": args.eval_seed, "demos": display_path(Path(args.demos)),
        "expert_mean_reward": None if expert is None else expert["mean_reward"],
        "expert_failed_episodes": None if expert is None else expert["failed_episodes"],
        "variants": summary,
    }
    write_json(RESULTS / f"{args.output_name}.json", result)
    plot(summary, expert, RESULTS / f"{args.output_name}.png",
         f"Feeding: BC start alone, deployed (offset 0.1), {args.episodes} episodes per seed; seeds "
         f"{sorted({r['seed'] for r in runs})}")
    for name, row in summary.items():
        print(f"{name:>20s}: median seed {row['median_seed_reward']:7.1f}, worst {row['worst_seed_reward']:7.1f}, "
              f"failed per seed {row['failed_episodes']}")
    return result


if __name__ == "__main__":
    main()
