"""Cooperative feeding benchmark (the paper's Table 1): scripted expert, DecAIRL and its MMDP ablation.

Run ``python -m benchmarks.feeding`` (full: 100 evaluation episodes, 1e5 demonstration pairs) or
``python -m benchmarks.feeding --quick``; every budget has its own flag. Measured side by side in one run:

(a) env steps per second with random actions: one joint env, and a ``SubprocVecEnv`` of 2;
(b) the scripted expert's episode reward, steps, adverse contacts (steps with a robot/spoon contact on
    the human other than the spoon at the mouth, from ``info["agents"][...]["adverse"]``) and food
    eaten, with and without the 0.1 perception offset. The scripted expert reads the simulator (inverse
    kinematics on the true state), never its observation, so the offset cannot change its behaviour;
    the "with offset" row is a check of that. The offset matters for the learned policies, which act
    on the (offset) observations;
(c) demonstrations recorded from the scripted expert; DecAIRL (``actor_obs="local"``) and the MMDP
    ablation (``actor_obs="global"``) trained on them with the same budget (``--timesteps``); both
    evaluated with and without the offset; Wilcoxon rank-sum tests on episode rewards and adverse
    contacts (DecAIRL vs expert, DecAIRL vs ablation);
(d) ``benchmarks/results/feeding.json`` and, with ``--png PATH``, a strip of 6 frames of one episode of each
    policy (the committed ``feeding_episodes.png``, close camera, median episodes, is drawn from the committed
    models by ``feeding_pictures.py --offset 0``).

Goals (paper): DecAIRL reward >= 97% of the expert's, adverse contacts <= expert + 1, steps <= 1.2x
the expert's. A small budget does not reach them; the JSON records the budget used.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from sb3_decairl.common.files import write_json
from sb3_decairl.demos import JointDemos
from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.evaluation import evaluate_team, wilcoxon_rank_sum
from sb3_decairl.envs.feeding import FeedingEnv, make_joint_feeding_env
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

from benchmarks.figures import save_figure
from benchmarks.repo_paths import display_path
from benchmarks.train_feeding_dec_airl import load_for_evaluation

RESULTS = Path(__file__).parent / "results"
OFFSETS = {"no_offset": 0.0, "offset_0.1": 0.1}
SUMMARY_KEYS = ("mean_reward", "std_reward", "mean_steps", "std_steps", "mean_adverse", "std_adverse",
                "mean_food_eaten", "n_episodes")


# ---------------------------------------------------------------------- (a) throughput
def bench_throughput(n_steps: int, seed: int) -> dict[str, float]:
    """Env steps/s with random actions: one joint env, and a SubprocVecEnv of 2 (total steps/s)."""
    out: dict[str, float] = {}
    env = make_joint_feeding_env()
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(n_steps)]
    elapsed = 0.0
    for a in actions:
        t = time.perf_counter()
        _, _, term, trunc, _ = env.step(a)
        elapsed += time.perf_counter() - t
        if term or trunc:
            env.reset()
    env.close()
    out["single_env_steps_per_s"] = n_steps / elapsed

    venv = make_joint_vec_env(FeedingEnv, n_envs=2, seed=seed, vec_env_cls=SubprocVecEnv)
    venv.reset()
    rng = np.random.default_rng(seed)
    batches = [rng.uniform(-1, 1, size=(2, 11)).astype(np.float32) for _ in range(n_steps // 2)]
    t = time.perf_counter()
    for a in batches:
        venv.step(a)  # VecEnvs reset finished envs themselves
    elapsed = time.perf_counter() - t
    venv.close()
    out["subproc_vec_env_2_steps_per_s"] = 2 * len(batches) / elapsed
    out["subproc_2_over_single"] = out["subproc_vec_env_2_steps_per_s"] / out["single_env_steps_per_s"]
    return out


# ---------------------------------------------------------------------- (b, c) evaluation
def _eval_env(offset: float, n_envs: int, seed: int) -> DummyVecEnv:
    return make_joint_vec_env(FeedingEnv, n_envs=n_envs, seed=seed, env_kwargs={"perception_offset": offset})


def deployed_team(model: Any, venv: Any) -> Any:
    """The model as deployed beside a person: actors that read the global state (the MMDP ablation, MA-AIRL, Co-GAIL)
    act on the state as each agent perceives it (the robot's perceived head pose and spoon force in place of the
    human's own, :func:`~sb3_decairl.envs.feeding.feeding_robot_view`); Dec-AIRL's local actors already do."""
    from sb3_decairl.common.joint_env import agent_layout_of
    from sb3_decairl.evaluation.perceived_views import ActorsOnPerceivedStates, agent_view_rules

    policy = getattr(getattr(model, "trainer", model), "policy", None)
    if getattr(policy, "actor_obs", "local") != "global":
        return model
    return ActorsOnPerceivedStates(model, agent_view_rules(venv), layout=agent_layout_of(venv))


def evaluate(policy_factory, n_episodes: int, seed: int, n_envs: int) -> dict[str, dict[str, Any]]:
    """``evaluate_team`` with and without the offset; ``policy_factory(venv)`` gives the policy."""
    out = {}
    for name, offset in OFFSETS.items():
        venv = _eval_env(offset, n_envs, seed)
        res = evaluate_team(venv, policy_factory(venv), n_episodes=n_episodes, seed=seed, adverse_key="adverse",
                            count_keys=("food_eaten",), count_mode="last")
        venv.close()
        food = np.asarray(res.get("food_eaten", np.zeros(res["n_episodes"])))
        res["food_eaten"] = food
        res["mean_food_eaten"] = float(np.mean(food))
        out[name] = res
    return out


def summary(res: dict[str, Any]) -> dict[str, Any]:
    out = {k: res[k] for k in SUMMARY_KEYS}
    for key in ("rewards", "steps", "adverse", "food_eaten"):
        out[key] = np.asarray(res[key]).tolist()
    return out


def goals(method: dict[str, Any], expert: dict[str, Any]) -> dict[str, Any]:
    """The paper's targets: reward >= 97% of the expert's, adverse <= expert + 1, steps <= 1.2x."""
    er, mr = expert["mean_reward"], method["mean_reward"]
    # reward ratio in the sense "fraction of the expert's reward" (expert reward is positive here)
    ratio = mr / er if er > 0 else float("nan")
    return {
        "reward_ratio": ratio,
        "reward_goal_met": bool(mr >= 0.97 * er if er > 0 else mr >= er),
        "adverse_goal_met": bool(method["mean_adverse"] <= expert["mean_adverse"] + 1),
        "steps_ratio": method["mean_steps"] / expert["mean_steps"],
        "steps_goal_met": bool(method["mean_steps"] <= 1.2 * expert["mean_steps"]),
    }


def tests(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    return {key: wilcoxon_rank_sum(a[key], b[key]) for key in ("rewards", "adverse", "steps")}


# ---------------------------------------------------------------------- (d) frames
def _run_episode(policy_factory, seed: int, render_steps: set[int] | None) -> tuple[int, dict[int, np.ndarray]]:
    """One episode (no offset) from ``seed``; renders only the steps in ``render_steps``."""
    env = make_joint_feeding_env(render_mode="rgb_array")
    venv = DummyVecEnv([lambda: env])
    policy = policy_factory(venv)
    venv.seed(seed)
    obs = venv.reset()
    frames: dict[int, np.ndarray] = {}
    step, done = 0, False
    while not done:
        if render_steps is not None and step in render_steps:
            frames[step] = env.render()
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, dones, _ = venv.step(np.asarray(action, dtype=np.float32).reshape(1, -1))
        done = bool(dones[0])
        step += 1
    venv.close()
    return step, frames


def episode_frames(policy_factory, seed: int, n_frames: int) -> tuple[list[np.ndarray], list[int]]:
    """``n_frames`` evenly spaced rgb frames (states before each chosen step) of one episode.

    The episode is run twice from the same seed with deterministic actions: once to learn its length,
    once rendering only the chosen steps (rendering is the slow part).
    """
    length, _ = _run_episode(policy_factory, seed, None)
    idx = sorted(set(np.linspace(0, length - 1, n_frames).round().astype(int).tolist()))
    _, frames = _run_episode(policy_factory, seed, set(idx))
    return [frames[i] for i in idx if i in frames], [i for i in idx if i in frames]


def save_strip(strips: dict[str, tuple[list[np.ndarray], list[int]]], path: Path, title: str = "") -> None:
    """One row of frames per policy, each frame titled with its policy and step; ``title`` says what was run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n_cols = max(len(f) for f, _ in strips.values())
    fig, axes = plt.subplots(len(strips), n_cols, figsize=(2.2 * n_cols, 1.9 * len(strips)), squeeze=False)
    for row, (name, (frames, steps)) in enumerate(strips.items()):
        for col in range(n_cols):
            ax = axes[row][col]
            ax.axis("off")
            if col < len(frames):
                ax.imshow(frames[col])
                ax.set_title(f"{name}, step {steps[col]}", fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)


# ---------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description="cooperative feeding benchmark (paper Table 1)")
    parser.add_argument("--quick", action="store_true", help="small budgets (smoke run)")
    parser.add_argument("--episodes", type=int, default=None, help="evaluation episodes (full 100, quick 5)")
    parser.add_argument("--demo-pairs", type=int, default=None, help="expert state-action pairs (full 1e5, quick 2000)")
    parser.add_argument("--timesteps", type=int, default=None, help="DecAIRL env steps per method (full 2e6, quick 4096)")
    parser.add_argument("--throughput-steps", type=int, default=None, help="steps per throughput config (full 4000)")
    parser.add_argument("--n-envs", type=int, default=8, help="training envs (DummyVecEnv) of DecAIRL")
    parser.add_argument("--eval-envs", type=int, default=4, help="envs per evaluation VecEnv")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--frames", type=int, default=6)
    parser.add_argument("--dec-airl-model", default=None,
                        help="evaluate this trained DecAIRL (.zip, e.g. from train_feeding_dec_airl.py) instead of training")
    parser.add_argument("--ablation-model", default=None, help="the same for the MMDP ablation (actor_obs='global')")
    parser.add_argument("--skip-ablation", action="store_true", help="no MMDP ablation row (no model, no training)")
    parser.add_argument("--extra-model", action="append", default=[], metavar="NAME=PATH",
                        help="more trained models (any trainer: DecAIRL, MAAIRL, CoGAIL, ...) to evaluate as rows "
                             "(e.g. ma_airl=runs/feeding_ma_airl_adv.zip)")
    parser.add_argument("--train-info", action="append", default=[], metavar="NAME=PATH",
                        help="JSON written by train_feeding_dec_airl.py for a method, stored with its row")
    parser.add_argument("--skip-throughput", action="store_true", help="no env throughput measurement")
    parser.add_argument("--output", default=str(RESULTS / "feeding.json"))
    parser.add_argument("--png", default=None, help="also draw a frame strip of one episode per policy here")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    q = args.quick
    episodes = args.episodes or (5 if q else 100)
    demo_pairs = args.demo_pairs or (2000 if q else 100_000)
    timesteps = args.timesteps or (4096 if q else 2_000_000)
    tp_steps = args.throughput_steps or (500 if q else 4000)
    start = time.perf_counter()
    timings: dict[str, float] = {}
    result: dict[str, Any] = {
        "budget": {"episodes": episodes, "demo_pairs": demo_pairs, "timesteps_per_method": timesteps,
                   "throughput_steps": tp_steps, "n_envs": args.n_envs, "seed": args.seed, "quick": q},
        "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(), "torch_threads": 1,
                    "loadavg_at_start": list(os.getloadavg())},
        "notes": [
            "The scripted expert reads the simulator (IK on the true state), not its observation, so the "
            "0.1 perception offset cannot change its behaviour; only the learned policies act on offset "
            "observations (the robot's view of the head pose and forces).",
            "Adverse contacts: env steps with a robot or spoon contact on the human other than the spoon at "
            "the mouth, per episode.",
        ],
    }

    if not args.skip_throughput:
        t = time.perf_counter()
        result["throughput"] = bench_throughput(tp_steps, args.seed)
        timings["throughput_s"] = time.perf_counter() - t
        print("throughput", json.dumps(result["throughput"]))

    t = time.perf_counter()
    expert_factory = lambda venv: FeedingScriptedExpert(venv.envs)  # noqa: E731
    expert = evaluate(expert_factory, episodes, args.seed + 1, args.eval_envs)
    timings["expert_eval_s"] = time.perf_counter() - t
    result["expert"] = {k: summary(v) for k, v in expert.items()}
    print("expert", {k: {m: v[m] for m in SUMMARY_KEYS} for k, v in expert.items()})

    from sb3_decairl.dec_airl import DecAIRL

    pretrained = {"dec_airl": args.dec_airl_model, "mmdp_ablation": args.ablation_model}
    to_train = [("dec_airl", "local"), ("mmdp_ablation", "global")]
    if args.skip_ablation:
        to_train = to_train[:1]
    demos = None
    if any(pretrained[name] is None for name, _ in to_train):
        t = time.perf_counter()
        demo_env = make_joint_vec_env(FeedingEnv, n_envs=args.eval_envs, seed=args.seed + 2)
        demos = JointDemos.record(demo_env, FeedingScriptedExpert(demo_env.envs), n_pairs=demo_pairs,
                                  seed=args.seed + 2)
        demo_env.close()
        timings["demo_recording_s"] = time.perf_counter() - t
        result["demos"] = {"n_pairs": len(demos), "n_episodes": demos.n_episodes}
        print("demos", result["demos"], f"{timings['demo_recording_s']:.1f}s")

    methods: dict[str, Any] = {}
    train_infos = dict(item.split("=", 1) for item in args.train_info)
    for name, actor_obs in to_train:
        t = time.perf_counter()
        if pretrained[name] is not None:
            trainer = load_for_evaluation(pretrained[name])
            methods[name] = {"trainer": trainer, "model": display_path(Path(pretrained[name])),
                             "timesteps": int(trainer.num_timesteps)}
        else:
            train_env = make_joint_vec_env(FeedingEnv, n_envs=args.n_envs, seed=args.seed + 10)
            trainer = DecAIRL(
                train_env,
                demos,
                seed=args.seed,
                policy_kwargs={"net_arch": {"pi": [256, 256], "vf": [256, 256]}, "actor_obs": actor_obs},
                reward_hid_sizes=(256, 256),
            )
            trainer.learn(timesteps)
            train_env.close()
            timings[f"{name}_train_s"] = time.perf_counter() - t
            methods[name] = {"trainer": trainer, "timesteps": timesteps}
    for item in args.extra_model:
        name, path = item.split("=", 1)
        trainer = load_for_evaluation(path)
        methods[name] = {"trainer": trainer, "model": display_path(Path(path)), "timesteps": int(trainer.num_timesteps)}
    for name, m in methods.items():
        t = time.perf_counter()
        m["eval"] = evaluate(lambda venv, tr=m["trainer"]: tr, episodes, args.seed + 1, args.eval_envs)
        timings[f"{name}_eval_s"] = time.perf_counter() - t
        print(name, {k: {q: v[q] for q in SUMMARY_KEYS} for k, v in m["eval"].items()}, flush=True)

    for name, m in methods.items():
        result[name] = {k: summary(v) for k, v in m["eval"].items()}
        result[name]["timesteps"] = m["timesteps"]
        result[name]["actor_obs"] = m["trainer"].policy.actor_obs
        if "model" in m:
            result[name]["model"] = m["model"]
        if f"{name}_train_s" in timings:
            result[name]["train_steps_per_s"] = timesteps / timings[f"{name}_train_s"]
        if name in train_infos:
            with open(train_infos[name], encoding="utf-8") as f:
                result[name]["training"] = json.load(f)
        result[name]["goals"] = {k: goals(m["eval"][k], expert[k]) for k in OFFSETS}
    result["wilcoxon"] = {
        cond: {
            f"{name}_vs_expert": tests(m["eval"][cond], expert[cond]) for name, m in methods.items()
        }
        for cond in OFFSETS
    }
    if "dec_airl" in methods:  # Dec-AIRL against every other row: the ablation, the baselines, BC alone
        for cond in OFFSETS:
            for name, m in methods.items():
                if name != "dec_airl":
                    result["wilcoxon"][cond][f"dec_airl_vs_{name}"] = tests(methods["dec_airl"]["eval"][cond], m["eval"][cond])

    if args.png is not None:
        t = time.perf_counter()
        strips = {"expert": episode_frames(expert_factory, args.seed + 3, args.frames)}
        for name, m in methods.items():
            strips[name] = episode_frames(lambda venv, tr=m["trainer"]: tr, args.seed + 3, args.frames)
        png = Path(args.png)
        png.parent.mkdir(parents=True, exist_ok=True)
        save_strip(strips, png, f"Feeding without the perception offset: one episode per policy (env seed "
                                f"{args.seed + 3}, deterministic actions), {args.frames} evenly spaced frames; budgets "
                                f"and scores in {Path(args.output).name}")
        timings["frames_s"] = time.perf_counter() - t
        result["png"] = display_path(png)
    timings["total_s"] = time.perf_counter() - start
    result["timings"] = timings

    out = Path(args.output)
    write_json(out, result)
    print_table(result)
    print(f"wrote {out} in {timings['total_s']:.1f}s")
    return result


def print_table(result: dict[str, Any]) -> None:
    print(f"\n{'method':<16}{'cond':<12}{'reward':>16}{'steps':>14}{'adverse':>12}{'food':>8}")
    for method in [m for m in result if m != "wilcoxon" and isinstance(result[m], dict) and "no_offset" in result[m]]:
        for cond in OFFSETS:
            r = result[method][cond]
            print(f"{method:<16}{cond:<12}{r['mean_reward']:>9.1f}+-{r['std_reward']:<5.1f}"
                  f"{r['mean_steps']:>8.1f}+-{r['std_steps']:<4.0f}{r['mean_adverse']:>7.2f}+-{r['std_adverse']:<4.1f}"
                  f"{r['mean_food_eaten']:>6.2f}")
    for cond, pair in result["wilcoxon"].items():
        for name, t in pair.items():
            print(f"wilcoxon {cond} {name}: " + ", ".join(f"{k} p={v['pvalue']:.3g}" for k, v in t.items()))


if __name__ == "__main__":
    main()
