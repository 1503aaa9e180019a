"""Do the package defaults generalize? Dec-AIRL with its defaults on the small Dec-MDPs of ``small_dec_mdps.py``.

For each task of ``SUITE``: record ``DEMO_PAIRS`` expert state-action pairs with ``JointDemos.record`` (the same size
on every task), train ``DecAIRL(env, demos, seed=s)`` with the package defaults (no tuned argument) for the whole
budget (150,000 env steps by default; no early stopping, no model selection), and evaluate the policies as they are
at the end:

* discrete tasks: learned behaviour accuracy (LBA, ``sb3_decairl.evaluation.lba``) of each agent on the states
  of 100 held-out expert episodes (recorded with another seed than the training demonstrations; every state the
  expert visits there, repeats included), also on the robot's waiting states alone (where the expert robot waits),
  and the adverse interactions of the learned team over 100 episodes (``evaluate_team``). Goal: LBA >= 0.95 for
  both agents and 0 adverse interactions, in every seed.
* continuous tasks: the learned team's mean return over 100 episodes and its fraction of the way from a uniformly
  random team's return to the expert's (``sb3_decairl.evaluation.RandomTeam`` and ``fraction_of_expert``; all three
  measured on the same 100 episodes). Goal: >= 0.95 in every seed.

The env given to DecAIRL: the raw PettingZoo env for a task with ``n_envs == 1`` (DecAIRL wraps it), else a VecEnv of
``n_envs`` copies from ``make_joint_vec_env``. ``n_steps`` is the package's default ``ceil(4096 / n_envs)``.

Resumable: each finished (task, seed) run is appended as one JSON line to ``results/defaults_suite_runs.jsonl``
(``defaults_suite_<variant>_runs.jsonl`` with ``--variant``) and skipped on restart. ``--report`` writes
``defaults_suite.json`` and ``defaults_suite.png`` from the runs file.

    python -m benchmarks.defaults_suite                       # every task, seeds 0 1 2, 150k steps
    python -m benchmarks.defaults_suite --tasks point_reach --seeds 0 --timesteps 20000
    python -m benchmarks.defaults_suite --report
    python -m benchmarks.defaults_suite --tasks handover_wait --variant n_steps512 --gen-kwargs '{"n_steps": 512}'
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

torch.set_num_threads(1)

from benchmarks.small_dec_mdps import SUITE, Task  # noqa: E402 - after the thread count

from sb3_decairl import DecAIRL  # noqa: E402
from sb3_decairl.common.joint_env import make_joint_vec_env  # noqa: E402

from sb3_decairl.demos import JointDemos  # noqa: E402
from sb3_decairl.evaluation import RandomTeam, evaluate_team, fraction_of_expert, lba  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
#: Demonstration pairs per task: the size of the package's headline onion results (10k pairs); it holds at least 50
#: complete expert episodes even on the 200-step task, and costs well under a second to record on any task.
DEMO_PAIRS = 10_000
TIMESTEPS = 150_000
SEEDS = (0, 1, 2)
LBA_GOAL = 0.95
FRACTION_GOAL = 0.95
EVAL_EPISODES = 100
DEMO_SEED, HELD_OUT_SEED, EVAL_SEED = 0, 10_000, 20_000
WAIT_ACTION = 0  # the robot's wait action on every discrete task of the suite


def vec_env(task: Task, n_envs: int, seed: int):
    return make_joint_vec_env(task.env_factory, n_envs=n_envs, seed=seed, env_kwargs={"horizon": task.horizon})


def record_demos(task: Task) -> JointDemos:
    return JointDemos.record(vec_env(task, 8, DEMO_SEED), task.expert, n_pairs=DEMO_PAIRS, seed=DEMO_SEED)


def team_eval(task: Task, policy: Any) -> dict[str, Any]:
    out = evaluate_team(vec_env(task, 10, EVAL_SEED), policy, n_episodes=EVAL_EPISODES, seed=EVAL_SEED,
                        adverse_key="adverse")
    return {"mean_reward": float(out["mean_reward"]), "std_reward": float(out["std_reward"]),
            "mean_adverse": float(out["mean_adverse"]), "total_adverse": int(np.sum(out["adverse"]))}


def package_commit() -> str | None:
    import sb3_decairl

    root = Path(sb3_decairl.__file__).resolve().parent.parent
    try:
        return subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              check=True).stdout.strip() or None
    except (OSError, subprocess.CalledProcessError):
        return None


def policy_metrics(task: Task, trainer: Any) -> dict[str, Any]:
    """The suite's measures of a trained team: its and the expert's returns, then LBA on held-out expert states
    (discrete tasks) or the fraction of the way from a random team's return to the expert's (continuous tasks);
    ``metric`` and ``passed`` say how it stands against the task's goal."""
    row: dict[str, Any] = {}
    learned = team_eval(task, trainer)
    expert = team_eval(task, task.expert)  # batched global obs -> {agent: actions}, as evaluate_team takes it
    row.update({"learned": learned, "expert": expert})
    if task.kind == "discrete":
        held = JointDemos.record(vec_env(task, 8, HELD_OUT_SEED), task.expert, n_episodes=EVAL_EPISODES,
                                 seed=HELD_OUT_SEED)
        scores = lba(trainer, held.obs, expert_actions=held.acts)
        waits = held.acts[:, 0] == WAIT_ACTION
        wait_scores = lba(trainer, held.obs[waits], expert_actions=held.acts[waits]) if waits.any() else {}
        row.update({
            "lba_states": int(len(held)), "lba_robot": scores["robot"], "lba_human": scores["human"],
            "robot_wait_states": int(waits.sum()), "lba_robot_on_waits": wait_scores.get("robot"),
            "metric": min(scores["robot"], scores["human"]),
        })
        row["passed"] = bool(row["metric"] >= LBA_GOAL and learned["total_adverse"] == 0)
    else:
        random = team_eval(task, RandomTeam(task.make_env(), EVAL_SEED))
        fraction = fraction_of_expert(learned, random, expert)
        row.update({"random": random, "fraction": float(fraction), "metric": float(fraction)})
        row["passed"] = bool(fraction >= FRACTION_GOAL)
    return row


def run_one(task: Task, seed: int, timesteps: int, gen_kwargs: dict[str, Any]) -> dict[str, Any]:
    demos = record_demos(task)
    env = task.make_env() if task.n_envs == 1 else vec_env(task, task.n_envs, 100 + seed)
    t0 = time.time()
    trainer = DecAIRL(env, demos, seed=seed, **gen_kwargs)
    trainer.learn(timesteps)
    train_seconds = time.time() - t0
    row: dict[str, Any] = {
        "task": task.name, "seed": seed, "kind": task.kind, "horizon": task.horizon, "n_envs": task.n_envs,
        "n_steps": int(trainer.gen_algo.n_steps), "timesteps": int(trainer.gen_algo.num_timesteps),
        "demo_pairs": len(demos), "demo_episodes": int(demos.n_episodes), "gen_kwargs": gen_kwargs,
        "train_seconds": round(train_seconds, 1),
    }
    row.update(policy_metrics(task, trainer))
    row.update({"eval_seconds": round(time.time() - t0 - train_seconds, 1), "package_commit": package_commit(),
                "torch_threads": torch.get_num_threads(), "python": platform.python_version(),
                "finished": time.strftime("%Y-%m-%dT%H:%M:%S")})
    return row


def runs_path(variant: str | None) -> Path:
    return RESULTS / (f"defaults_suite_{variant}_runs.jsonl" if variant else "defaults_suite_runs.jsonl")


def read_runs(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def describe(row: dict[str, Any]) -> str:
    head = f"{row['task']:18s} seed {row['seed']}  {row['train_seconds']:6.0f} s  "
    if row["kind"] == "discrete":
        waits = row["lba_robot_on_waits"]
        return (head + f"LBA robot {row['lba_robot']:.3f} human {row['lba_human']:.3f} (robot on its "
                f"{row['robot_wait_states']} wait states {waits if waits is None else round(waits, 3)}), adverse "
                f"{row['learned']['total_adverse']} in {EVAL_EPISODES} episodes, return {row['learned']['mean_reward']:.2f} "
                f"(expert {row['expert']['mean_reward']:.2f})  {'PASS' if row['passed'] else 'FAIL'}")
    return (head + f"return {row['learned']['mean_reward']:.2f} (random {row['random']['mean_reward']:.2f}, expert "
            f"{row['expert']['mean_reward']:.2f}): fraction {row['fraction']:.3f}, adverse/episode "
            f"{row['learned']['mean_adverse']:.2f}  {'PASS' if row['passed'] else 'FAIL'}")


# ---------------------------------------------------------------------- report
def summarize(rows: list[dict[str, Any]], timesteps: int) -> dict[str, Any]:
    tasks: dict[str, Any] = {}
    for name, task in SUITE.items():
        runs = sorted((r for r in rows if r["task"] == name and r["timesteps"] >= timesteps), key=lambda r: r["seed"])
        entry: dict[str, Any] = {"kind": task.kind, "horizon": task.horizon, "n_envs": task.n_envs,
                                 "description": task.description, "seeds": [r["seed"] for r in runs]}
        if not runs:
            entry["status"] = "not run"
            tasks[name] = entry
            continue
        metric = np.array([r["metric"] for r in runs])
        worst = runs[int(np.argmin(metric))]
        entry.update({
            "n_runs": len(runs), "seeds_passed": int(sum(r["passed"] for r in runs)),
            "passed": bool(all(r["passed"] for r in runs)) and len(runs) >= len(SEEDS),
            "seconds_per_run_median": float(np.median([r["train_seconds"] + r["eval_seconds"] for r in runs])),
            "train_seconds_median": float(np.median([r["train_seconds"] for r in runs])),
            "worst_seed": worst["seed"],
            "expert_return": runs[0]["expert"]["mean_reward"],
        })
        if task.kind == "discrete":
            entry["goal"] = f"LBA >= {LBA_GOAL} for both agents and 0 adverse interactions in {EVAL_EPISODES} episodes"
            for key in ("lba_robot", "lba_human"):
                vals = np.array([r[key] for r in runs])
                entry[f"{key}_median"], entry[f"{key}_worst"] = float(np.median(vals)), float(vals.min())
            waits = [r["lba_robot_on_waits"] for r in runs if r["lba_robot_on_waits"] is not None]
            if waits:
                entry["lba_robot_on_waits_median"], entry["lba_robot_on_waits_worst"] = float(np.median(waits)), float(min(waits))
            adv = np.array([r["learned"]["total_adverse"] for r in runs])
            entry["adverse_median"], entry["adverse_worst"] = float(np.median(adv)), int(adv.max())
            entry["lba_states"] = runs[0]["lba_states"]
        else:
            entry["goal"] = f"return >= {FRACTION_GOAL} of the way from a random policy's to the expert's"
            vals = np.array([r["fraction"] for r in runs])
            entry["fraction_median"], entry["fraction_worst"] = float(np.median(vals)), float(vals.min())
            rets = np.array([r["learned"]["mean_reward"] for r in runs])
            entry["return_median"], entry["return_worst"] = float(np.median(rets)), float(rets.min())
            entry["random_return"] = runs[0]["random"]["mean_reward"]
            adv = [r["learned"]["mean_adverse"] for r in runs]
            entry["adverse_per_episode_median"], entry["adverse_per_episode_worst"] = float(np.median(adv)), float(max(adv))
            entry["expert_adverse_per_episode"] = runs[0]["expert"]["mean_adverse"]
        entry["per_seed"] = {str(r["seed"]): {k: r[k] for k in ("metric", "passed", "train_seconds")} for r in runs}
        tasks[name] = entry
    return tasks


def plot(tasks: dict[str, Any], path: Path, rows: list[dict[str, Any]], title_extra: str, timesteps: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    disc = [n for n, t in tasks.items() if t["kind"] == "discrete" and t.get("n_runs")]
    cont = [n for n, t in tasks.items() if t["kind"] == "continuous" and t.get("n_runs")]
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.8), gridspec_kw={"width_ratios": [max(len(disc), 1), max(len(cont), 1)]})
    rng = np.random.default_rng(0)

    def seeds_of(name, key):
        return [min(max(r[key], 0.0), 1.0) for r in rows if r["task"] == name and r.get(key) is not None]

    ax = axes[0]
    width = 0.36
    for k, (key, label, colour) in enumerate((("lba_robot", "robot", "tab:blue"), ("lba_human", "human", "tab:orange"))):
        x = np.arange(len(disc)) + (k - 0.5) * width
        med = [min(max(tasks[n][f"{key}_median"], 0.0), 1.0) for n in disc]
        ax.bar(x, med, width, color=colour, alpha=0.55, label=f"{label}: median over seeds")
        for xi, n in zip(x, disc):
            vals = seeds_of(n, key)
            ax.scatter(xi + rng.uniform(-0.08, 0.08, len(vals)), vals, color=colour, edgecolor="black", s=22, zorder=3,
                       label=f"{label}: one seed" if n == disc[0] else None)
    ax.axhline(LBA_GOAL, color="black", linestyle="--", linewidth=1, label=f"goal {LBA_GOAL}")
    ax.set_xticks(np.arange(len(disc)))
    ax.set_xticklabels([f"{n}\n(H={tasks[n]['horizon']}, {tasks[n]['n_envs']} env{'s' if tasks[n]['n_envs'] > 1 else ''})\n"
                        f"adverse interactions in {EVAL_EPISODES}\nepisodes, worst seed: {tasks[n]['adverse_worst']}\n"
                        f"goal met in {tasks[n]['seeds_passed']}/{tasks[n]['n_runs']} seeds" for n in disc], fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("learned behaviour accuracy (LBA): fraction of\nheld-out expert episodes' states")
    ax.set_title("discrete tasks: LBA per agent")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=3)

    ax = axes[1]
    x = np.arange(len(cont))
    med = [min(max(tasks[n]["fraction_median"], 0.0), 1.0) for n in cont]
    ax.bar(x, med, 0.5, color="tab:green", alpha=0.55, label="median over seeds")
    for xi, n in zip(x, cont):
        vals = seeds_of(n, "fraction")
        ax.scatter(xi + rng.uniform(-0.08, 0.08, len(vals)), vals, color="tab:green", edgecolor="black", s=22, zorder=3,
                   label="one seed" if n == cont[0] else None)
    ax.axhline(FRACTION_GOAL, color="black", linestyle="--", linewidth=1, label=f"goal {FRACTION_GOAL}")
    ax.set_xticks(x)
    ax.set_xticklabels([f"{n}\n(H={tasks[n]['horizon']}, {tasks[n]['n_envs']} env{'s' if tasks[n]['n_envs'] > 1 else ''})\n"
                        f"adverse interactions per\nepisode, median: {tasks[n]['adverse_per_episode_median']:.2f}\n"
                        f"goal met in {tasks[n]['seeds_passed']}/{tasks[n]['n_runs']} seeds" for n in cont], fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("fraction of the way from random to expert return\n(clipped to [0, 1])")
    ax.set_title("continuous tasks: return, random = 0, expert = 1")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=3)
    fig.suptitle(f"Dec-AIRL with {'non-default settings' if title_extra else 'package defaults'} on small Dec-MDPs: {DEMO_PAIRS:,} demonstration pairs per task, "
                 f"end of a {timesteps:,}-step budget, seeds {', '.join(map(str, sorted({r['seed'] for r in rows})))}"
                 f"{title_extra}", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _call(gen_kwargs: dict[str, Any]) -> str:
    """DecAIRL's keyword arguments as a call, ``DecAIRL(env, demos, bc_coef=0.0)``."""
    return f"DecAIRL(env, demos, {', '.join(f'{k}={v!r}' for k, v in gen_kwargs.items())})"


def report(variant: str | None, timesteps: int) -> None:
    rows = read_runs(runs_path(variant))
    tasks = summarize(rows, timesteps)
    stem = f"defaults_suite_{variant}" if variant else "defaults_suite"
    out = {
        "what": f"Dec-AIRL with {'the package defaults and gen_kwargs over them' if variant else 'package defaults'} at the "
                "end of the budget on the small Dec-MDPs of benchmarks/small_dec_mdps.py",
        "demo_pairs": DEMO_PAIRS, "timesteps": timesteps, "seeds": list(SEEDS), "eval_episodes": EVAL_EPISODES,
        "lba_states": "every state of 100 held-out expert episodes (seed 10000; training demos: seed 0)",
        "variant": variant, "gen_kwargs": rows[0]["gen_kwargs"] if rows else {},
        "package_commit": sorted({r.get("package_commit") for r in rows if r.get("package_commit")}),
        "all_passed": bool(tasks) and all(t.get("passed", False) for t in tasks.values()),
        "tasks": tasks,
    }
    (RESULTS / f"{stem}.json").write_text(json.dumps(out, indent=2) + "\n")
    rows = [r for r in rows if r["timesteps"] >= timesteps]
    plot(tasks, RESULTS / f"{stem}.png", rows,
         "\n" + textwrap.fill(f"variant {variant!r}: {_call(out['gen_kwargs'])}", 160) if variant else "",
         timesteps)
    print(f"{'task':18s} {'kind':10s} runs  metric median / worst (goal)                 pass  s/run")
    for name, t in tasks.items():
        if not t.get("n_runs"):
            print(f"{name:18s} not run")
            continue
        if t["kind"] == "discrete":
            m = (f"LBA robot {t['lba_robot_median']:.3f}/{t['lba_robot_worst']:.3f} human {t['lba_human_median']:.3f}/"
                 f"{t['lba_human_worst']:.3f} adverse {t['adverse_median']:.0f}/{t['adverse_worst']}")
        else:
            m = (f"fraction {t['fraction_median']:.3f}/{t['fraction_worst']:.3f} (return {t['return_median']:.2f}; "
                 f"adverse/ep {t['adverse_per_episode_median']:.2f})")
        print(f"{name:18s} {t['kind']:10s} {t['n_runs']}     {m:46s} {'yes' if t['passed'] else 'no':4s} "
              f"{t['seconds_per_run_median']:.0f}")
    print(f"wrote {RESULTS / (stem + '.json')} and {RESULTS / (stem + '.png')}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="+", default=list(SUITE), choices=list(SUITE))
    parser.add_argument("--seeds", nargs="+", type=int, default=list(SEEDS))
    parser.add_argument("--timesteps", type=int, default=TIMESTEPS)
    parser.add_argument("--report", action="store_true", help="summarize the runs file into the JSON and PNG")
    parser.add_argument("--variant", default=None, help="name of a non-default setting (its own output files)")
    parser.add_argument("--gen-kwargs", default="{}", help="JSON of DecAIRL keyword arguments; needs --variant")
    args = parser.parse_args(argv)
    gen_kwargs = json.loads(args.gen_kwargs)
    if gen_kwargs and not args.variant:
        parser.error("--gen-kwargs changes the defaults: name the variant with --variant (own output files)")
    if args.report:
        report(args.variant, args.timesteps)
        return
    path = runs_path(args.variant)
    path.parent.mkdir(parents=True, exist_ok=True)
    done = {(r["task"], r["seed"]) for r in read_runs(path) if r["timesteps"] >= args.timesteps}
    # seed-major order: every task gets its first seed before any task gets its second
    todo = [(t, s) for s in args.seeds for t in args.tasks if (t, s) not in done]
    print(f"{len(todo)} runs to do ({len(done)} done in {path.name}); {DEMO_PAIRS} demo pairs, {args.timesteps} steps, "
          f"gen_kwargs {gen_kwargs}, torch threads {torch.get_num_threads()}", flush=True)
    for name, seed in todo:
        row = run_one(SUITE[name], seed, args.timesteps, gen_kwargs)
        with open(path, "a") as f:
            f.write(json.dumps(row) + "\n")
        print(describe(row), flush=True)


if __name__ == "__main__":
    main()
