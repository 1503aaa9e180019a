"""A video of the learned onion-sorting team, slow enough to follow, with a legend of what is drawn.

The model is the README's headline run: 10,000 expert pairs recorded on ``OnionSortingVecEnv(n_envs=32, seed=0)``
(``JointDemos.record(env, OnionSortingExpert(), n_pairs=10_000, seed=0)``), then ``DecAIRL(env, demos,
seed=0).learn(300_000)``. It is loaded from ``benchmarks/results/onion_dec_airl_seed0.zip`` when that file exists
(committed), else trained (about 1 minute on 2 idle cores, 2-4 on a busy machine) and saved there.

The learned team then plays ``--episodes`` episodes of the single env ``OnionSortingEnv`` (seeded ``--seed`` at
the first reset), each agent's action the most likely one under the env's action masks (as the team is trained
and evaluated, ``evaluate_team(..., use_action_masks=True)``). Each state is drawn with
:func:`sb3_decairl.envs.onion.render.render_frame` (the env's 160x120 picture 3 times larger, 480x492, a caption
with the episode, step, reward and both actions, and a legend strip).

Frame rate: 2 frames per second, each step shown for 0.5 s (the env's ``render_fps`` of 4 is too fast to read).
The line moves in discrete steps and each step changes both sorters at once: in 0.5 s one sees where the two hands
went and reads the caption's action names; the first and last frame of every episode are held 1.5 s so the cut
between episodes is visible. Episodes last up to 100 steps; the video shows the first ``--steps`` of each
(default 30, 0 for all) and the last frame says how the whole episode ended (its length and return).

    python -m benchmarks.onion_video

Writes ``benchmarks/results/onion_episode.mp4`` (a ``.gif`` when no mp4 writer, imageio with imageio-ffmpeg, is
installed), ``onion_episode_strip.png`` (the first 8 frames of the first episode, titled with what was run) and
``onion_episode.json`` (the episodes' returns and lengths, the settings).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time
from typing import Any

import numpy as np

RESULTS = pathlib.Path(__file__).resolve().parent / "results"
MODEL = RESULTS / "onion_dec_airl_seed0.zip"
RUN = "Dec-AIRL, README headline run: 10,000 expert pairs (seed 0), 300,000 env steps, seed 0"
HOLD = 3  # frames the first and last picture of an episode are shown (1.5 s at 2 fps)


def load_or_train(path: pathlib.Path = MODEL) -> tuple[Any, str]:
    """The headline model: loaded from ``path`` if it exists, else trained as the README does and saved there."""
    import torch

    torch.set_num_threads(1)
    from sb3_decairl import DecAIRL

    if path.exists():
        return DecAIRL.load(path), f"loaded {path.name}"
    from sb3_decairl.demos import JointDemos
    from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv

    start = time.perf_counter()
    env = OnionSortingVecEnv(n_envs=32, seed=0)
    demos = JointDemos.record(env, OnionSortingExpert(), n_pairs=10_000, seed=0)
    trainer = DecAIRL(env, demos, seed=0).learn(300_000)
    path.parent.mkdir(parents=True, exist_ok=True)
    trainer.save(path)
    return trainer, f"trained in {time.perf_counter() - start:.0f} s, saved as {path.name}"


def play(trainer: Any, n_episodes: int, seed: int, max_shown: int) -> list[dict[str, Any]]:
    """Whole episodes of the team on ``OnionSortingEnv`` (masked, deterministic); the states of the shown steps."""
    from sb3_decairl.common.joint_env import layout_of_parallel_env
    from sb3_decairl.envs import OnionSortingEnv
    from sb3_decairl.envs.onion.model import AGENTS
    from sb3_decairl.evaluation.predictions import joint_predict

    env = OnionSortingEnv()
    agent_layout = layout_of_parallel_env(env)
    episodes = []
    for k in range(n_episodes):
        env.reset(seed=seed if k == 0 else None)  # one seeded stream; episode k is the env's k-th episode
        steps: list[dict[str, Any]] = [{"state": env.joint_state_index, "actions": None, "reward": None, "adverse": False}]
        total, adverse, done = 0.0, 0, False
        while not done:
            masks = np.concatenate([env.action_mask(a) for a in AGENTS]).astype(bool)[None]
            actions, _ = joint_predict(trainer, env.state()[None], agent_layout, deterministic=True, action_masks=masks)
            a = tuple(int(x) for x in actions[0])
            _, rewards, terms, truncs, infos = env.step(dict(zip(AGENTS, a)))
            reward = float(rewards[AGENTS[0]])
            total += reward
            adverse += bool(infos[AGENTS[0]]["adverse"])
            done = bool(terms[AGENTS[0]] or truncs[AGENTS[0]])
            if max_shown <= 0 or len(steps) <= max_shown:
                steps.append({"state": env.joint_state_index, "actions": a, "reward": reward,
                              "adverse": bool(infos[AGENTS[0]]["adverse"]), "invalid": bool(infos[AGENTS[0]]["invalid"])})
            length = int(infos[AGENTS[0]]["step"])
            end = "sink" if infos[AGENTS[0]]["invalid"] else ("penalty" if terms[AGENTS[0]] else "time limit")
        episodes.append({"steps": steps, "length": length, "return": total, "end": end, "adverse": adverse})
    return episodes


def frames_of(episodes: list[dict[str, Any]], scale: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Every frame of the video (holds included), and the first episode's frames without holds (for the strip)."""
    from sb3_decairl.envs.onion.render import render_frame, step_caption

    video, first = [], []
    for k, ep in enumerate(episodes):
        n = len(ep["steps"])
        for t, st in enumerate(ep["steps"]):
            prefix = f"ep {k + 1}/{len(episodes)} | "
            caption = step_caption(t, st["actions"], st["reward"], prefix=prefix)
            if st["adverse"]:
                caption = caption.replace("\n", " | ADVERSE\n", 1)
            if t == n - 1:  # the episode's end, or where the video leaves it
                first_line, second_line = caption.split("\n", 1)
                how = "end" if ep["length"] == t else f"cut: {ep['length']} steps"
                caption = f"{first_line} | {how} ({ep['end']}), return {ep['return']:+g}\n{second_line}"
            frame = render_frame(st["state"], caption, scale=scale)
            if k == 0:
                first.append(frame)
            video.extend([frame] * (HOLD if t in (0, n - 1) else 1))
    return video, first


def write_video(frames: list[np.ndarray], path: pathlib.Path, fps: float) -> pathlib.Path:
    """An H.264 mp4 through imageio-ffmpeg when installed, else a GIF through Pillow (matplotlib's dependency)."""
    try:
        import imageio.v2 as imageio
        import imageio_ffmpeg  # noqa: F401  (the mp4 writer)
    except ImportError:
        from PIL import Image

        path = path.with_suffix(".gif")
        pictures = [Image.fromarray(f) for f in frames]
        pictures[0].save(path, save_all=True, append_images=pictures[1:], duration=int(1000 / fps), loop=0, optimize=True)
        return path
    with imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=2, quality=None,
                            ffmpeg_params=["-crf", "20", "-preset", "veryslow"], ffmpeg_log_level="error") as writer:
        for f in frames:
            writer.append_data(f)
    return path


def write_strip(frames: list[np.ndarray], path: pathlib.Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frames = frames[:8]
    cols = min(4, len(frames))
    rows = -(-len(frames) // cols)
    h, w = frames[0].shape[:2]
    fig, axes = plt.subplots(rows, cols, figsize=(cols * w / 100, rows * h / 100 + 0.6), dpi=100, squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, f in zip(axes.ravel(), frames):
        ax.imshow(f, interpolation="nearest")
    fig.suptitle(title, fontsize=12)
    fig.subplots_adjust(left=0.005, right=0.995, bottom=0.005, top=1 - 0.6 / (rows * h / 100 + 0.6), wspace=0.02, hspace=0.02)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--steps", type=int, default=30, help="steps shown per episode (0: the whole episode)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the env's first reset")
    parser.add_argument("--fps", type=float, default=2.0)
    parser.add_argument("--scale", type=int, default=3)
    parser.add_argument("--output-dir", type=pathlib.Path, default=RESULTS)
    args = parser.parse_args(argv)

    trainer, how = load_or_train()
    episodes = play(trainer, args.episodes, args.seed, args.steps)
    video, first = frames_of(episodes, args.scale)
    args.output_dir.mkdir(parents=True, exist_ok=True)
    path = write_video(video, args.output_dir / "onion_episode.mp4", args.fps)
    shown = "whole episodes" if args.steps <= 0 else f"first {args.steps} steps of each"
    title = (f"{RUN}\nlearned team, most likely masked actions, OnionSortingEnv seed {args.seed}: "
             f"episode 1 of {args.episodes}, its first {min(8, len(first))} frames")
    write_strip(first, args.output_dir / "onion_episode_strip.png", title)
    facts = {
        "run": RUN, "model": how, "video": path.name, "fps": args.fps, "frame_shape": list(video[0].shape),
        "n_frames": len(video), "seconds": len(video) / args.fps, "shown": shown, "env_seed": args.seed,
        "episodes": [{"length": ep["length"], "return": ep["return"], "end": ep["end"],
                      "adverse": ep["adverse"]} for ep in episodes],
        "video_bytes": path.stat().st_size,
    }
    (args.output_dir / "onion_episode.json").write_text(json.dumps(facts, indent=2) + "\n")
    print(json.dumps(facts, indent=2))


if __name__ == "__main__":
    main()
