"""Pictures a person can read: one feeding episode per method in the deployment condition (the 0.1 offset on the
robot's view of the human), seen by a close camera on the head and the spoon.

Run::

    python -m benchmarks.feeding_pictures --model NAME=PATH [--model NAME=PATH ...] [--seed 7] [--frames 6]

Writes ``benchmarks/results/feeding_deployed_strip.png`` (one row per method, titled with its method and episode
reward) and an MP4 of each episode, ``feeding_deployed_<name>.mp4`` (10 frames per second, the env's rate).
With ``--offset 0 --output feeding_episodes.png --no-video`` it draws the same strip without the offset (the
committed models' clean-perception episodes). Models saved with a separate ``_vecnormalize.pkl`` beside them act
on raw observations through it.
"""

from __future__ import annotations

import argparse
import io
import re
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_decairl.common.files import atomic_write
from sb3_decairl.envs.feeding import make_joint_feeding_env
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

RESULTS = Path(__file__).resolve().parent / "results"
DEPLOYMENT_OFFSET = 0.1


def episode(policy_of, seed: int, offset: float, render: bool = True) -> tuple[list[np.ndarray], float]:
    """Every frame of one episode (close camera; none without ``render``) and its reward."""
    render_kwargs = {"render_mode": "rgb_array", "render_camera": "close", "render_width": 320, "render_height": 240}
    env = make_joint_feeding_env(perception_offset=offset, **(render_kwargs if render else {}))
    venv = DummyVecEnv([lambda: env])
    policy = policy_of(venv)
    venv.seed(seed)
    obs = venv.reset()
    frames, total, done = [env.render()] if render else [], 0.0, False
    while not done:
        action, _ = policy.predict(obs, deterministic=True)
        obs, rewards, dones, _ = venv.step(np.asarray(action, dtype=np.float32).reshape(1, -1))
        total += float(rewards[0])
        done = bool(dones[0])
        if render and not done:
            frames.append(env.render())
    venv.close()
    return frames, total


def median_episode_seed(policy_of, seeds: range, offset: float) -> tuple[int, list[float]]:
    """The seed whose episode reward is the median of ``seeds``' (the lower middle one for an even count), and every
    reward, so that a strip shows a typical episode rather than whichever one a fixed seed gives."""
    rewards = [episode(policy_of, seed, offset, render=False)[1] for seed in seeds]
    middle = int(np.argsort(rewards, kind="stable")[(len(rewards) - 1) // 2])
    return seeds[middle], rewards


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", default=[], metavar="NAME=PATH")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--offset", type=float, default=DEPLOYMENT_OFFSET, help="offset of the robot's view of the human")
    parser.add_argument("--frames", type=int, default=6)
    parser.add_argument("--output", default="feeding_deployed_strip.png", help="PNG name under benchmarks/results/")
    parser.add_argument("--no-video", action="store_true", help="write the strip only (no MP4 per method)")
    parser.add_argument("--note", default="", help="a line under the title (what the models are)")
    parser.add_argument("--median-of", type=int, default=0, metavar="N",
                        help="per policy, show the median-reward episode of env seeds SEED..SEED+N-1 (0: seed SEED)")
    args = parser.parse_args(argv)
    if args.frames < 1:
        raise ValueError(f"--frames must be >= 1, got {args.frames}")
    if args.median_of < 0:
        raise ValueError(f"--median-of must be >= 0, got {args.median_of}")
    torch.set_num_threads(1)
    from benchmarks.train_feeding_dec_airl import load_for_evaluation
    import imageio_ffmpeg
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = {"scripted expert": lambda venv: FeedingScriptedExpert(venv.envs)}
    for item in args.model:
        name, path = item.split("=", 1)
        trainer = load_for_evaluation(path)
        methods[name] = lambda venv, t=trainer: t
    rows = {}
    for name, policy_of in methods.items():
        seed = args.seed
        if args.median_of:
            seed, rewards = median_episode_seed(policy_of, range(args.seed, args.seed + args.median_of), args.offset)
            print(f"{name}: episode rewards {[round(r, 1) for r in rewards]}, median at env seed {seed}", flush=True)
        frames, total = episode(policy_of, seed, args.offset)
        rows[name] = (frames, total, seed)
        if args.no_video:
            print(f"{name}: reward {total:.1f} over {len(frames)} steps", flush=True)
            continue
        slug = re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")
        target = RESULTS / f"feeding_deployed_{slug}.mp4"
        tmp = target.with_name(f".{target.name}.tmp.mp4")
        writer = imageio_ffmpeg.write_frames(str(tmp), (frames[0].shape[1], frames[0].shape[0]), fps=10, quality=7)
        writer.send(None)
        for frame in frames:
            writer.send(np.ascontiguousarray(frame))
        writer.close()
        tmp.replace(target)
        print(f"{name}: reward {total:.1f} over {len(frames)} steps -> {target.name}", flush=True)
    fig, axes = plt.subplots(len(rows), args.frames, figsize=(2.4 * args.frames, 2.2 * len(rows)), squeeze=False)
    for r, (name, (frames, total, seed)) in enumerate(rows.items()):
        picks = np.linspace(0, len(frames) - 1, args.frames).round().astype(int)
        for c, t in enumerate(picks):
            ax = axes[r][c]
            ax.imshow(frames[t])
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_xlabel(f"step {t}", fontsize=8)
        axes[r][0].set_title(f"{name}: episode reward {total:.1f}" + (f" (env seed {seed})" if args.median_of else ""),
                             fontsize=9, loc="left")
    condition = (f"Feeding with the robot's view of the human offset by {args.offset} (the paper's deployment test)"
                 if args.offset else "Feeding without perception offset (clean perception)")
    which = (f"the median-reward episode of env seeds {args.seed}-{args.seed + args.median_of - 1}" if args.median_of
             else f"env seed {args.seed}")
    title = f"{condition}, close camera: one episode per policy ({which}, deterministic actions)"
    fig.suptitle(title + (f"\n{args.note}" if args.note else ""), fontsize=10)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    atomic_write(RESULTS / args.output, buffer.getvalue())
    print(f"-> {RESULTS / args.output}")


if __name__ == "__main__":
    main()
