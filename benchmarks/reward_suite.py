"""Both outputs of Dec-AIRL at the end of a fixed budget: the policies, and the learned reward as a reward.

For each task (the six small Dec-MDPs of ``small_dec_mdps.py`` and the onion line), seed and variant (the package
defaults, or ``--set KEY=JSON`` settings over them):

1. record the demonstrations (the defaults suite's: 10k pairs; the onion line's ``record_onion_demos(10_000, seed)``),
   train ``DecAIRL(env, demos, seed=s, **settings)`` for the task's budget (150k env steps on the small tasks, 300k
   on the onion line), with no early stopping and no model selection;
2. **the policies**: the small tasks' goal of ``defaults_suite.py`` (discrete: LBA >= 0.95 for both agents and 0
   adverse interactions; continuous: >= 0.95 of the way from a random team's return to the expert's); the onion line:
   the team's return over 100 masked episodes, goal >= 0.99 of the expert's 86.44;
3. **the reward**: ``sb3_decairl.evaluation.learned_reward`` on 1,000 demonstration states (the expert's action ranked
   first against every other valid joint action, or 10 uniformly random ones; the discriminator's accuracy on expert
   rows and on 2,048 of the learner's own transitions);
4. **transfer**: a fresh DecPPO (DecAIRL's generator defaults, new weights, seed ``1000 + s``) trained from scratch
   for the same budget on the learned reward alone with its own max-ent term (``reward_fn_of(trainer,
   entropy_bonus=True)``: the env's reward never reaches it); its true return as the fraction of the way from a random
   team's return to the expert's (``--transfer-rewards g_maxent f_maxent`` trains one more fresh learner on the
   shaped ``f`` with the same max-ent term, ``reward_fn_of(trainer, shaped=True, entropy_bonus=True)``). Beside it,
   the **control**: the same learner and budget on the env's own reward
   (one per task and seed, shared by the variants).

Goals (the reward issue): expert ranked first on >= 0.95 of states, transfer >= 0.9 of the way (the onion line
>= 0.95 of the expert's return), the policy goals as above, in every seed.

Resumable: each finished (task, seed, variant) is one JSON line of ``results/reward_suite_runs.jsonl``; the summary is
``reward_suite.json`` and the figure ``reward_suite.png`` (``--report`` rewrites them from the runs file).

    python -m benchmarks.reward_suite                                  # the package defaults, seeds 0 1 2
    python -m benchmarks.reward_suite --variant disc8x256 --set n_disc_updates_per_round=8 --set demo_batch_size=256
    python -m benchmarks.reward_suite --variant defaults_g_and_f --transfer-rewards g_maxent f_maxent
    python -m benchmarks.reward_suite --variant random_team_negatives --transfer-rewards g_maxent f_maxent \
        --random-team-negatives 50000
    python -m benchmarks.reward_suite --report
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

torch.set_num_threads(1)

from benchmarks import defaults_suite as suite  # noqa: E402 - after the thread count
from benchmarks.figures import save_figure  # noqa: E402
from benchmarks.small_dec_mdps import SUITE  # noqa: E402

from sb3_decairl import DecAIRL, DecPPO  # noqa: E402
from sb3_decairl.demos import JointDemos  # noqa: E402
from sb3_decairl.dec_airl.dec_airl import DEFAULT_GEN_KWARGS, DEFAULT_POLICY_KWARGS, DEFAULT_ROLLOUT_SIZE  # noqa: E402
from sb3_decairl.evaluation import RandomTeam, evaluate_team, fraction_of_expert  # noqa: E402
from sb3_decairl.evaluation.learned_reward import reward_quality  # noqa: E402
from sb3_decairl.interop.imitation import reward_fn_of  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
TASKS = (*SUITE, "onion")
ONION_TIMESTEPS, ONION_EXPERT_RETURN, ONION_ENVS = 300_000, 86.44, 32
RANK_GOAL, TRANSFER_GOAL, ONION_TRANSFER_GOAL = 0.95, 0.9, 0.95
#: the learned rewards a fresh learner can be trained on (``reward_fn_of(trainer, shaped=..., entropy_bonus=True)``)
TRANSFER_REWARDS = ("g_maxent", "f_maxent")
EVAL_EPISODES = 100


def fresh_learner(env: Any, seed: int, reward_fn: Any) -> DecPPO:
    """DecAIRL's generator as it starts: DecPPO with the package's generator defaults, new weights."""
    kwargs = {**DEFAULT_GEN_KWARGS, "n_steps": -(-DEFAULT_ROLLOUT_SIZE // env.num_envs)}
    return DecPPO("DecMlpPolicy", env, policy_kwargs=dict(DEFAULT_POLICY_KWARGS), seed=seed, reward_fn=reward_fn,
                  **kwargs)


class _Onion:
    """The onion line as a task of this benchmark (its demonstrations, envs and masked evaluation)."""

    name, kind = "onion", "onion"

    @staticmethod
    def demos(seed: int) -> Any:
        from sb3_decairl.tasks import record_onion_demos

        return record_onion_demos(n_pairs=10_000, seed=seed)

    @staticmethod
    def env(n_envs: int, seed: int) -> Any:
        from sb3_decairl.envs import OnionSortingVecEnv

        return OnionSortingVecEnv(n_envs, seed=seed)

    @classmethod
    def mean_return(cls, policy: Any, seed: int) -> float:
        env = cls.env(16, 10_000 + seed)
        out = evaluate_team(env, policy, n_episodes=EVAL_EPISODES, seed=10_000 + seed, use_action_masks=True,
                            vec_adverse=lambda venv: venv.last_adverse)
        return float(out["mean_reward"])


def _small_task_return(task: Any, policy: Any) -> float:
    return suite.team_eval(task, policy)["mean_reward"]


def train_and_measure(name: str, seed: int, settings: dict[str, Any], control: bool,
                      transfer_rewards: tuple[str, ...] = ("g_maxent",),
                      random_team_pairs: int = 0) -> dict[str, Any]:
    """One (task, seed, settings) run: the trainer's policy and reward figures, the transfer on each of
    ``transfer_rewards`` (the row's ``transfer_*`` figures are the first's, ``transfers`` has them all), and (with
    ``control``) the env-reward control. ``random_team_pairs``: the separate reward net's negatives are that many
    transitions of a random team (``DecAIRL(..., reward_negatives=...)``) instead of the rollouts'."""
    t0 = time.time()
    if name == "onion":
        demos, env, budget = _Onion.demos(seed), _Onion.env(ONION_ENVS, seed), ONION_TIMESTEPS
        returns = lambda policy: _Onion.mean_return(policy, seed)  # noqa: E731
        learner_env = lambda: _Onion.env(ONION_ENVS, 1_000 + seed)  # noqa: E731
        expert_return = ONION_EXPERT_RETURN
        random_return = returns(RandomTeam(_Onion.env(1, 0), seed=seed))
    else:
        task = SUITE[name]
        demos, budget = suite.record_demos(task), suite.TIMESTEPS
        env = task.make_env() if task.n_envs == 1 else suite.vec_env(task, task.n_envs, 100 + seed)
        returns = lambda policy: _small_task_return(task, policy)  # noqa: E731
        learner_env = lambda: suite.vec_env(task, max(task.n_envs, 1), 1_000 + seed)  # noqa: E731
        expert_return = returns(task.expert)
        random_return = returns(RandomTeam(task.make_env(), suite.EVAL_SEED))
    negatives = None
    if random_team_pairs:  # a random team's transitions on 8 further copies of the env, seeded apart
        pool_env = _Onion.env(8, 7_000 + seed) if name == "onion" else suite.vec_env(SUITE[name], 8, 7_000 + seed)
        negatives = JointDemos.record(pool_env, RandomTeam(pool_env, seed=7_000 + seed), n_pairs=random_team_pairs,
                                      seed=7_000 + seed)
    trainer = DecAIRL(env, demos, seed=seed, reward_negatives=negatives, **settings)
    trainer.learn(budget)
    train_seconds = time.time() - t0
    quality_env = _Onion.env(4, 5_000 + seed) if name == "onion" else suite.vec_env(SUITE[name], 4, 5_000 + seed)
    quality = reward_quality(trainer, demos, env=quality_env, n_states=1000, seed=seed)
    row: dict[str, Any] = {"task": name, "seed": seed, "settings": settings, "timesteps": int(trainer.num_timesteps),
                           "train_seconds": round(train_seconds, 1), "reward": quality,
                           "expert_return": expert_return, "random_return": random_return}
    if name == "onion":
        row["policy_return"] = returns(trainer)
        row["policy_metric"] = row["policy_return"] / expert_return
        row["policy_passed"] = bool(row["policy_return"] >= 0.99 * expert_return)
    else:
        policy = suite.policy_metrics(SUITE[name], trainer)
        row.update(policy=policy, policy_metric=policy["metric"], policy_passed=policy["passed"])
    row["transfers"] = {}
    for reward in transfer_rewards:
        learner = fresh_learner(learner_env(), 1_000 + seed,
                                reward_fn_of(trainer, shaped=reward == "f_maxent", entropy_bonus=True))
        learner.learn(budget)
        learned_return = returns(learner)
        row["transfers"][reward] = {"return": learned_return,
                                    "fraction": fraction_of_expert(learned_return, random_return, expert_return),
                                    "of_expert_return": learned_return / expert_return}
    first = row["transfers"][transfer_rewards[0]]
    row["transfer_reward"] = transfer_rewards[0]
    row["transfer_return"], row["transfer_fraction"] = first["return"], first["fraction"]
    row["transfer_of_expert_return"] = first["of_expert_return"]
    if control:
        env_learner = fresh_learner(learner_env(), 1_000 + seed, None)
        env_learner.learn(budget)
        row["control_return"] = returns(env_learner)
        row["control_fraction"] = fraction_of_expert(row["control_return"], random_return, expert_return)
    row["reward_passed"] = _reward_goal(row, first)
    row["seconds"] = round(time.time() - t0, 1)
    return row


def runs_path() -> Path:
    return RESULTS / "reward_suite_runs.jsonl"


def read_runs() -> list[dict[str, Any]]:
    path = runs_path()
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def describe(row: dict[str, Any]) -> str:
    q = row["reward"]
    control = f", control {row['control_fraction']:.3f}" if "control_fraction" in row else ""
    share = f" ({row['transfer_of_expert_return']:.3f} of the expert's return)" if row["task"] == "onion" else ""
    others = "".join(f", on {reward} {t['fraction']:.3f}" for reward, t in row.get("transfers", {}).items()
                     if reward != row.get("transfer_reward", "g_maxent"))
    return (f"{row['variant']:>12s} {row['task']:>18s} seed {row['seed']}: policy {row['policy_metric']:.3f} "
            f"({'pass' if row['policy_passed'] else 'FAIL'}), expert ranked first {q['expert_ranked_first']:.3f}, "
            f"disc acc expert {q['disc_acc_expert']:.2f} / gen {q['disc_acc_gen']:.2f}, transfer "
            f"{row['transfer_fraction']:.3f} of the way{share}{others}{control}  {row['seconds']:.0f} s")


def _reward_goal(row: dict[str, Any], transfer: dict[str, float]) -> bool:
    """The reward issue's goal for one run and one transfer: the expert ranked first on >= 0.95 of states, and the
    fresh learner at 0.9 of the way (the onion line: at 0.95 of the expert's return)."""
    reached = (transfer["of_expert_return"] >= ONION_TRANSFER_GOAL if row["task"] == "onion"
               else transfer["fraction"] >= TRANSFER_GOAL)
    return bool(row["reward"]["expert_ranked_first"] >= RANK_GOAL and reached)


def summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per variant and task: median and worst seed of each figure, and whether every seed met each goal."""
    out: dict[str, Any] = {}
    controls = {(r["task"], r["seed"]): r["control_fraction"] for r in rows if "control_fraction" in r}
    for variant in sorted({r["variant"] for r in rows}):
        out[variant] = {"settings": next(r["settings"] for r in rows if r["variant"] == variant), "tasks": {}}
        for name in TASKS:
            runs = sorted((r for r in rows if r["variant"] == variant and r["task"] == name), key=lambda r: r["seed"])
            if not runs:
                continue
            entry: dict[str, Any] = {"seeds": [r["seed"] for r in runs]}
            for key, values in (
                ("policy_metric", [r["policy_metric"] for r in runs]),
                ("expert_ranked_first", [r["reward"]["expert_ranked_first"] for r in runs]),
                ("disc_acc_expert", [r["reward"]["disc_acc_expert"] for r in runs]),
                ("disc_acc_gen", [r["reward"]["disc_acc_gen"] for r in runs]),
                ("transfer_fraction", [r["transfer_fraction"] for r in runs]),
                ("transfer_of_expert_return", [r["transfer_of_expert_return"] for r in runs]),
            ):
                entry[key] = {"per_seed": values, "median": float(np.median(values)), "worst": float(np.min(values))}
            for reward in sorted({key for r in runs for key in r.get("transfers", {})}):
                with_it = [r for r in runs if reward in r.get("transfers", {})]
                values = [r["transfers"][reward]["fraction"] for r in with_it]
                entry[f"transfer_fraction_{reward}"] = {"per_seed": values, "median": float(np.median(values)),
                                                        "worst": float(np.min(values))}
                entry[f"reward_goal_every_seed_{reward}"] = all(_reward_goal(r, r["transfers"][reward]) for r in with_it)
            seeds_control = [controls[(name, r["seed"])] for r in runs if (name, r["seed"]) in controls]
            if seeds_control:
                entry["control_fraction"] = {"per_seed": seeds_control, "median": float(np.median(seeds_control))}
            entry["policy_goal_every_seed"] = all(r["policy_passed"] for r in runs)
            entry["reward_goal_every_seed"] = all(r["reward_passed"] for r in runs)
            out[variant]["tasks"][name] = entry
    return out


def plot(summary: dict[str, Any], path: Path) -> None:
    """Per task: the policy figure, the ranking and the transfer, one bar group per variant (median; dots per seed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    variants = list(summary)
    keys = [("policy_metric", "policy\n(LBA, fraction or\nshare of expert return)", 0.95),
            ("expert_ranked_first", "expert ranked first\n(share of states)", RANK_GOAL),
            ("transfer_fraction", "fresh learner on g alone\n(fraction random -> expert)", TRANSFER_GOAL)]
    if any("transfer_fraction_f_maxent" in task for v in variants for task in summary[v]["tasks"].values()):
        keys.append(("transfer_fraction_f_maxent", "fresh learner on f alone\n(fraction random -> expert)",
                     TRANSFER_GOAL))
    fig, axes = plt.subplots(len(keys), 1, figsize=(14, 3.2 * len(keys)), sharex=True)
    names = [n for n in TASKS if any(n in summary[v]["tasks"] for v in variants)]
    width = 0.8 / max(len(variants), 1)
    for ax, (key, label, goal) in zip(axes, keys):
        for k, variant in enumerate(variants):
            xs = np.arange(len(names)) + (k - (len(variants) - 1) / 2) * width
            tasks = summary[variant]["tasks"]
            med = [tasks[n][key]["median"] if n in tasks and key in tasks[n] else np.nan for n in names]
            ax.bar(xs, np.clip(med, -0.2, 1.05), width, alpha=0.6, label=variant)
            for x, n in zip(xs, names):
                if n in tasks and key in tasks[n]:
                    vals = np.clip(tasks[n][key]["per_seed"], -0.2, 1.05)
                    ax.scatter([x] * len(vals), vals, color="black", s=10, zorder=3)
        if key.startswith("transfer_fraction"):
            for i, n in enumerate(names):
                ctrl = next((summary[v]["tasks"][n].get("control_fraction") for v in variants
                             if n in summary[v]["tasks"] and "control_fraction" in summary[v]["tasks"][n]), None)
                if ctrl is not None:
                    ax.plot([i - 0.4, i + 0.4], [ctrl["median"]] * 2, color="tab:green", lw=2,
                            label="control: the same learner on the env's reward" if i == 0 else None)
        ax.axhline(goal, color="black", ls="--", lw=1)
        ax.set_ylabel(label, fontsize=9)
        ax.set_ylim(-0.2, 1.08)
        if ax is axes[0] or key == "transfer_fraction":  # the variants once, the control once: beside the panels
            handles, labels = ax.get_legend_handles_labels()
            keep = [(h, lab) for h, lab in zip(handles, labels) if (ax is axes[0]) != lab.startswith("control")]
            ax.legend(*zip(*keep), fontsize=7, loc="upper left", bbox_to_anchor=(1.005, 1.0))
    axes[-1].set_xticks(np.arange(len(names)), names, fontsize=8)
    fig.suptitle("Dec-AIRL at the end of its budget: policies, learned reward, transfer to a fresh learner "
                 "(bars: median seed; dots: seeds; dashed: goals; values clipped to [-0.2, 1.05])", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)


def report() -> dict[str, Any]:
    rows = read_runs()
    summary = summarize(rows)
    result = {"what": __doc__.splitlines()[0], "runs": len(rows), "variants": summary}
    from sb3_decairl.common.files import write_json

    write_json(RESULTS / "reward_suite.json", result)
    if summary:
        plot(summary, RESULTS / "reward_suite.png")
    return result


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--variant", default="defaults")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=JSON")
    parser.add_argument("--transfer-rewards", nargs="+", choices=TRANSFER_REWARDS, default=["g_maxent"],
                        help="the learned rewards a fresh learner is trained on (the row's transfer figures are the "
                             "first's): g_maxent, g with the learner's own -log pi; f_maxent, the shaped f with it")
    parser.add_argument("--random-team-negatives", type=int, metavar="PAIRS", default=0,
                        help="train with reward_negatives: PAIRS transitions of a random team (0: the rollouts')")
    parser.add_argument("--report", action="store_true", help="only rewrite the summary and figure")
    args = parser.parse_args(argv)
    if not args.report:
        settings = {key: json.loads(value) for key, value in (item.split("=", 1) for item in args.set)}
        recorded_settings = settings if not args.random_team_negatives else {
            **settings, "reward_negatives": f"random team, {args.random_team_negatives} pairs"}
        rows = read_runs()
        done = {(r["task"], r["seed"], r["variant"]) for r in rows}
        have_control = {(r["task"], r["seed"]) for r in rows if "control_fraction" in r}
        for seed in args.seeds:
            for name in args.tasks:
                if (name, seed, args.variant) in done:
                    continue
                row = {"variant": args.variant,
                       **train_and_measure(name, seed, settings, control=(name, seed) not in have_control,
                                           transfer_rewards=tuple(args.transfer_rewards),
                                           random_team_pairs=args.random_team_negatives),
                       "settings": recorded_settings}
                with open(runs_path(), "a") as f:
                    f.write(json.dumps(row) + "\n")
                have_control.add((name, seed))
                print(describe(row), flush=True)
    report()


if __name__ == "__main__":
    main()
