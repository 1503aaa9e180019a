"""Where feeding episodes fail in the paper's deployment condition: each episode's reward against its start pose.

Each model (``--model NAME=PATH``, loaded with ``load_for_evaluation`` and run on raw observations; global-state
actors act on the state as the robot perceives it, ``feeding.deployed_team``) and the scripted expert run
``--episodes`` episodes, one env, env seed ``--seed + i`` for episode ``i`` (the same start poses for every policy),
with the robot's view of the human offset by ``--offset`` (0.1, the paper's). An episode **fails** when no food is
delivered or its reward is below 0. Recorded per episode: reward, steps, adverse contacts, food eaten, and the start
pose (the head's three start angles, drawn in ``+-HEAD_START_RANGE``, and the spoon's start position).

Run::

    python -m benchmarks.feeding_failures --model dec_airl_seed0=runs/table1_bc/dec_airl_0.zip [--model ...] \
        [--episodes 100] [--offset 0.1] [--output-name feeding_failures]

Models named ``<method>_seed<k>`` are grouped into Table 1 rows (``table`` in the JSON): per method, each seed's
reward, steps, adverse contacts and failed episodes, median and worst seed, the goals checked in every seed against
the expert (reward >= 0.964x, steps <= 1.43x, adverse contacts <= expert + 3, failed <= 2%), and the Wilcoxon
rank-sum test of Dec-AIRL's episode rewards (seeds pooled) against each other method's.

``--include JSON`` adds the policies of an earlier run of this script (the same episodes, seed and offset, so the
same start poses) to the table and the figure without running them again.

Writes ``benchmarks/results/<output-name>.json`` and a figure ``<output-name>.png`` (reward against each start
coordinate; failed episodes in red).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import torch

from benchmarks.feeding import deployed_team
from benchmarks.figures import save_figure
from benchmarks.train_feeding_dec_airl import load_for_evaluation

from sb3_decairl.common.files import write_json
from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.envs.feeding import ROBOT_OBS_DIM, FeedingEnv
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert
from sb3_decairl.evaluation import count_adverse, wilcoxon_rank_sum

RESULTS = Path(__file__).resolve().parent / "results"
#: the human's joint angles in its observation (after the 10 shared entries); entries 1-3 are the head's start draw
HUMAN_Q = slice(ROBOT_OBS_DIM + 10, ROBOT_OBS_DIM + 14)
START_COORDINATES = ("head angle 1 (rad)", "head angle 2 (rad)", "head angle 3 (rad)", "spoon start x (m)",
                     "spoon start y (m)")


def start_pose(global_obs: np.ndarray) -> list[float]:
    """The episode's start draw read from its first joint observation: head angles 1-3, spoon x and y."""
    q = global_obs[HUMAN_Q]
    return [float(q[1]), float(q[2]), float(q[3]), float(global_obs[0]), float(global_obs[1])]


def run_episodes(policy_factory: Any, episodes: int, seed: int, offset: float) -> dict[str, Any]:
    """``episodes`` deployed episodes, episode ``i`` from env seed ``seed + i``; per-episode lists."""
    return run_seeded_episodes(policy_factory, range(seed, seed + episodes), offset)


def run_seeded_episodes(policy_factory: Any, env_seeds: Sequence[int], offset: float) -> dict[str, Any]:
    """One deployed episode per env seed of ``env_seeds``, in order; per-episode lists and their means."""
    env_seeds = list(env_seeds)
    episodes = len(env_seeds)
    venv = make_joint_vec_env(FeedingEnv, n_envs=1, seed=env_seeds[0] if env_seeds else 0,
                              env_kwargs={"perception_offset": offset})
    policy = policy_factory(venv)
    out: dict[str, list] = {"rewards": [], "steps": [], "adverse": [], "food_eaten": [], "start_pose": []}
    for env_seed in env_seeds:
        venv.seed(env_seed)
        obs = venv.reset()
        out["start_pose"].append(start_pose(np.asarray(obs[0])))
        total, steps, adverse, done, info = 0.0, 0, 0, False, {}
        while not done:
            action, _ = policy.predict(obs, deterministic=True)
            obs, reward, dones, infos = venv.step(np.asarray(action, dtype=np.float32).reshape(1, -1))
            total += float(reward[0])
            steps += 1
            info = infos[0]
            adverse += count_adverse(info, "adverse")
            done = bool(dones[0])
        out["rewards"].append(total)
        out["steps"].append(steps)
        out["adverse"].append(adverse)
        out["food_eaten"].append(int(info.get("food_eaten", info.get("agents", {}).get("robot", {}).get("food_eaten", 0))))
    venv.close()
    failed = (np.asarray(out["food_eaten"]) <= 0) | (np.asarray(out["rewards"]) < 0)
    out["failed"] = failed.tolist()
    out.update(mean_reward=float(np.mean(out["rewards"])), median_reward=float(np.median(out["rewards"])),
               mean_steps=float(np.mean(out["steps"])), mean_adverse=float(np.mean(out["adverse"])),
               failed_episodes=int(failed.sum()), n_episodes=episodes)
    return out


#: the issue's goals in every seed, against the scripted expert in the same condition
GOALS = {"reward_ratio": 0.964, "steps_ratio": 1.43, "adverse_over_expert": 3.0, "failed_share": 0.02}


def method_of(name: str) -> str:
    """``dec_airl_seed0`` -> ``dec_airl``: a policy's method, its name without the seed suffix."""
    head, _, tail = name.rpartition("_seed")
    return head if head and tail.isdigit() else name


def table(policies: dict[str, Any], reference: str = "dec_airl") -> dict[str, Any]:
    """Table 1 rows: per method, each seed's reward, steps, adverse contacts and failed episodes, their median and
    worst seed, the goals checked in every seed against the expert, and the Wilcoxon rank-sum test of the episode
    rewards (all seeds pooled) of ``reference`` against each other method."""
    expert = policies["scripted expert"]
    methods: dict[str, list[str]] = {}
    for name in policies:
        if name != "scripted expert":
            methods.setdefault(method_of(name), []).append(name)
    rows: dict[str, Any] = {}
    for method, names in methods.items():
        per_seed = {n: {k: policies[n][k] for k in ("mean_reward", "mean_steps", "mean_adverse", "failed_episodes")}
                    for n in names}
        rewards = [v["mean_reward"] for v in per_seed.values()]
        row: dict[str, Any] = {"seeds": per_seed,
                               "median": {k: float(np.median([v[k] for v in per_seed.values()]))
                                          for k in ("mean_reward", "mean_steps", "mean_adverse", "failed_episodes")},
                               "worst_seed_reward": float(np.min(rewards)),
                               "worst_seed_failed": int(max(v["failed_episodes"] for v in per_seed.values()))}
        row["goals_every_seed"] = {
            "reward_ratio": all(v["mean_reward"] >= GOALS["reward_ratio"] * expert["mean_reward"] for v in per_seed.values()),
            "steps_ratio": all(v["mean_steps"] <= GOALS["steps_ratio"] * expert["mean_steps"] for v in per_seed.values()),
            "adverse": all(v["mean_adverse"] <= expert["mean_adverse"] + GOALS["adverse_over_expert"]
                           for v in per_seed.values()),
            "failed": all(v["failed_episodes"] <= GOALS["failed_share"] * policies[n]["n_episodes"]
                          for n, v in per_seed.items()),
        }
        rows[method] = row
    if reference in methods:
        pooled = np.concatenate([policies[n]["rewards"] for n in methods[reference]])
        for method, names in methods.items():
            if method != reference:
                other = np.concatenate([policies[n]["rewards"] for n in names])
                rows[method]["wilcoxon_rewards_vs_" + reference] = wilcoxon_rank_sum(pooled, other)
    return {"expert": {k: expert[k] for k in ("mean_reward", "mean_steps", "mean_adverse", "failed_episodes")},
            "goals": GOALS, "methods": rows}


def plot(result: dict[str, Any], path: Path) -> None:
    """One row per policy, one column per start coordinate: episode reward against it, failed episodes in red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(result["policies"])
    fig, axes = plt.subplots(len(names), len(START_COORDINATES), figsize=(15, 2.4 * len(names)), squeeze=False,
                             sharey=True)
    for row, name in enumerate(names):
        res = result["policies"][name]
        poses = np.asarray(res["start_pose"])
        rewards = np.asarray(res["rewards"])
        failed = np.asarray(res["failed"])
        for col, label in enumerate(START_COORDINATES):
            ax = axes[row][col]
            ax.scatter(poses[~failed, col], rewards[~failed], s=8, color="tab:blue", label="delivered")
            ax.scatter(poses[failed, col], rewards[failed], s=12, color="tab:red", label="failed")
            if row == len(names) - 1:
                ax.set_xlabel(label, fontsize=8)
            if col == 0:
                ax.set_ylabel(f"{name}\nfailed {res['failed_episodes']}/{res['n_episodes']}\nepisode reward", fontsize=8)
            if row == 0 and col == 0:
                ax.legend(fontsize=7)
    fig.suptitle(f"Feeding, deployed (robot's view of the human offset by {result['offset']}): episode reward against "
                 f"the episode's start pose; episode i from env seed {result['seed']} + i, the same for every policy",
                 fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    save_figure(fig, path)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", default=[], metavar="NAME=PATH")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--offset", type=float, default=0.1)
    parser.add_argument("--output-name", default="feeding_failures")
    parser.add_argument("--include", action="append", default=[], metavar="JSON",
                        help="an earlier output of this script (same episodes, seed and offset): its policies join the "
                             "table and the figure without being run again")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    t = time.perf_counter()
    policies = {"scripted expert": run_episodes(lambda venv: FeedingScriptedExpert(venv.envs), args.episodes,
                                                args.seed, args.offset)}
    models: dict[str, str] = {}
    for earlier in args.include:
        data = json.loads(Path(earlier).read_text())
        if (data["episodes"], data["seed"], data["offset"]) != (args.episodes, args.seed, args.offset):
            parser.error(f"{earlier} ran {data['episodes']} episodes from seed {data['seed']} with offset "
                         f"{data['offset']}, not {args.episodes} from {args.seed} with {args.offset}")
        policies.update({k: v for k, v in data["policies"].items() if k != "scripted expert"})
        models.update(data.get("models", {}))
    for item in args.model:
        name, model_path = item.split("=", 1)
        models[name] = model_path
        model = load_for_evaluation(model_path)
        policies[name] = run_episodes(lambda venv, m=model: deployed_team(m, venv), args.episodes, args.seed,
                                      args.offset)
    for name, res in policies.items():
        print(f"{name:>28s}: reward {res['mean_reward']:7.1f} (median {res['median_reward']:6.1f}), failed "
              f"{res['failed_episodes']:3d}/{res['n_episodes']}, steps {res['mean_steps']:5.1f}, adverse "
              f"{res['mean_adverse']:4.1f}", flush=True)
    result = {"what": __doc__.splitlines()[0], "episodes": args.episodes, "seed": args.seed, "offset": args.offset,
              "models": models, "table": table(policies),
              "policies": policies, "seconds": time.perf_counter() - t}
    for method, row in result["table"]["methods"].items():
        med = row["median"]
        print(f"{method:>20s}: median seed reward {med['mean_reward']:7.1f} (worst {row['worst_seed_reward']:7.1f}), "
              f"steps {med['mean_steps']:5.1f}, adverse {med['mean_adverse']:4.1f}, failed {med['failed_episodes']:4.1f} "
              f"(worst {row['worst_seed_failed']}); goals in every seed {row['goals_every_seed']}")
    write_json(RESULTS / f"{args.output_name}.json", result)
    plot(result, RESULTS / f"{args.output_name}.png")
    return result


if __name__ == "__main__":
    main()
