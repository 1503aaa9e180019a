"""Pictures a person can read: one feeding episode per method in the deployment condition (the 0.1 offset on the
robot's view of the human), seen by a close camera on the head and the spoon.

Run::

    python benchmarks/feeding_pictures.py --model NAME=PATH [--model NAME=PATH ...] [--seed 7] [--frames 6]

Writes ``benchmarks/results/feeding_deployed_strip.png`` (one row per method, titled with its method and episode
reward) and an MP4 of each episode, ``feeding_deployed_<name>.mp4`` (10 frames per second, the env's rate).
"""

from __future__ import annotations

import argparse
import io
import re
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_decairl.algorithms import load_trainer
from sb3_decairl.common.files import atomic_write
from sb3_decairl.envs.feeding import make_joint_feeding_env
from sb3_decairl.envs.feeding_expert import FeedingScriptedExpert

RESULTS = Path(__file__).resolve().parent / "results"


def episode(policy_of, seed: int, offset: float) -> tuple[list[np.ndarray], float]:
    """Every frame of one episode (close camera) and its reward."""
    env = make_joint_feeding_env(render_mode="rgb_array", render_camera="close", perception_offset=offset,
                                 render_width=320, render_height=240)
    venv = DummyVecEnv([lambda: env])
    policy = policy_of(venv)
    venv.seed(seed)
    obs = venv.reset()
    frames, total, done = [env.render()], 0.0, False
    while not done:
        action, _ = policy.predict(obs, deterministic=True)
        obs, rewards, dones, _ = venv.step(np.asarray(action, dtype=np.float32).reshape(1, -1))
        total += float(rewards[0])
        done = bool(dones[0])
        if not done:
            frames.append(env.render())
    venv.close()
    return frames, total


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", default=[], metavar="NAME=PATH")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--offset", type=float, default=0.1)
    parser.add_argument("--frames", type=int, default=6)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    import imageio_ffmpeg
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = {"scripted expert": lambda venv: FeedingScriptedExpert(venv.envs)}
    for item in args.model:
        name, path = item.split("=", 1)
        trainer = load_trainer(path)
        methods[name] = lambda venv, t=trainer: t
    rows = {}
    for name, policy_of in methods.items():
        frames, total = episode(policy_of, args.seed, args.offset)
        rows[name] = (frames, total)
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
    for r, (name, (frames, total)) in enumerate(rows.items()):
        picks = np.linspace(0, len(frames) - 1, args.frames).round().astype(int)
        for c, t in enumerate(picks):
            ax = axes[r][c]
            ax.imshow(frames[t])
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_xlabel(f"step {t}", fontsize=8)
        axes[r][0].set_title(f"{name}: episode reward {total:.1f}", fontsize=9, loc="left")
    fig.suptitle(f"Feeding with the robot's view of the human offset by {args.offset} (the paper's deployment test), "
                 f"close camera: one episode per policy (env seed {args.seed}, deterministic actions)", fontsize=10)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    atomic_write(RESULTS / "feeding_deployed_strip.png", buffer.getvalue())
    print(f"-> {RESULTS / 'feeding_deployed_strip.png'}")


if __name__ == "__main__":
    main()
