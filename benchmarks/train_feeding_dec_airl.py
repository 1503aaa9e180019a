"""Train DecAIRL (or its MMDP ablation, or a baseline: ``--algo ma_airl|co_gail``) on the cooperative feeding domain
from scripted-expert demonstrations.

Run::

    python -m benchmarks.train_feeding_dec_airl [--demos runs/feeding_demos.npz] [--demo-pairs 100000] \
        [--bc-epochs 0] [--timesteps 1000000] [--minutes 60] [--actor-obs local] \
        [--output runs/feeding_dec_airl] [--resume]

The recipe behind ``benchmarks/results/feeding_dec_airl.zip`` (see ``feeding_dec_airl_training.json``):
a behaviour-cloning warm start (``--bc-epochs 20``; the deterministic BC policy alone already feeds), then
``--warm-start <output>_bc.zip --actor-warmup-steps 60000 --warmup-learning-rate 3e-4 --learning-rate 3e-5
--target-kl 0.02 --gen-reward shaped --normalize-gen-reward --freeze-obs-stats``: the critic first fits the
(standardized) learned reward with the actors frozen, then small PPO steps. Without the warm-up and the
reward standardization the adversarial rounds wreck the narrow warm-started policies within a few rounds.

Stages, each skipped when its output exists:

1. demonstrations: ``--demo-pairs`` state-action pairs of :class:`FeedingScriptedExpert` recorded with
   ``JointDemos.record`` on a ``DummyVecEnv`` of the feeding env (``--record-envs`` copies), saved to
   ``--demos`` (``.npz``);
2. DecAIRL: optional behaviour-cloning warm start (``--bc-epochs``), then adversarial rounds until
   ``--timesteps`` env steps or ``--minutes`` of training wall-clock, whichever comes first. Every
   ``--checkpoint-freq`` env steps the trainer is saved (atomically) to ``<output>_checkpoint.zip``;
   ``--resume`` continues from it (the step count and the BC flag are in the file). The final trainer is
   ``<output>.zip`` (with a warm start, ``<output>_bc.zip`` holds the trainer right after it) and a small
   ``<output>.json`` records the budget reached, wall-clock and steps/s.

The generator's observations are normalized by ``VecNormalize`` (observations only; the warm start feeds
the demonstration states into its statistics first); the statistics are saved in every trainer's file, and a
trainer loaded from one (resume, warm start) wraps the env in them. The generator runs its envs in one process (``DummyVecEnv``): on 2 cores, subprocess workers cost more
in IPC and context switches than they gain (see ``benchmarks/feeding_throughput.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

from sb3_decairl.demos import JointDemos
from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.envs.feeding import FeedingEnv
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert
from sb3_decairl.envs.feeding.training import FEEDING_DEC_AIRL_CONFIG

ROOT = Path(__file__).resolve().parent.parent

#: DecAIRL settings of this script's first stage (the package's feeding settings, sb3_decairl.envs.feeding.training,
#: at the paper's learning rate 3e-4 and the AIRL reward; the fine-tuning flags below give the rest of the recipe)
FEEDING_DEC_AIRL_KWARGS: dict[str, Any] = {
    **{key: FEEDING_DEC_AIRL_CONFIG[key] for key in (
        "demo_batch_size", "n_disc_updates_per_round", "disc_lr", "reward_hid_sizes", "n_steps", "batch_size",
        "n_epochs", "gamma", "gae_lambda", "clip_range", "ent_coef", "max_grad_norm")},
    "learning_rate": 3e-4,
    "gen_reward": "airl",
}


def record_demos(path: Path, n_pairs: int, n_envs: int, seed: int) -> JointDemos:
    """Record ``n_pairs`` scripted-expert pairs on ``n_envs`` feeding envs and save them to ``path``.

    :param path: ``.npz`` output
    :param n_pairs: state-action pairs
    :param n_envs: envs of the recording ``DummyVecEnv``
    :param seed: seed of the first reset
    """
    venv = make_joint_vec_env(FeedingEnv, n_envs=n_envs, seed=seed)
    demos = JointDemos.record(venv, FeedingScriptedExpert(venv.envs), n_pairs=n_pairs, seed=seed)
    venv.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    demos.save(path)
    return demos


def save_trainer(trainer: Any, path: Path) -> None:
    """``trainer.save(path)``: the trainer's file holds its observation statistics (``normalize_obs``), nothing beside
    it (earlier runs pickled ``VecNormalize`` next to the model; the package reads no pickle)."""
    trainer.save(path)


def load_for_evaluation(path: str | os.PathLike) -> Any:
    """A saved feeding trainer ready to act on raw observations.

    :raises ValueError: for a DecAIRL-family file without its observation statistics (``feeding_dec_airl.zip``,
        ``feeding_dec_airl_bc.zip``, ``feeding_ma_airl.zip``: trained under ``VecNormalize`` whose statistics were
        pickled beside them, files the package no longer keeps): acting on raw observations it would be wrong silently
    """
    from sb3_decairl import DecAIRL
    from sb3_decairl.algorithms import load_trainer

    trainer = load_trainer(path)
    if isinstance(trainer, DecAIRL) and trainer.gen_algo.file_obs_normalization is None:
        raise ValueError(f"{os.fspath(path)!r} holds no observation statistics: the feeding runs of this version keep "
                         "them in the file (normalize_obs), earlier ones pickled them beside it, which the package "
                         "does not read; evaluate a model that holds them (benchmarks/results/*_seed<k>.zip)")
    return trainer


class SaveAndStopCallback(BaseCallback):
    """Save the trainer every ``save_freq`` env steps (and a numbered snapshot), stop after ``max_seconds``.

    :param trainer: the DecAIRL trainer to save
    :param path: checkpoint path (``.zip``, written atomically by ``DecAIRL.save``)
    :param save_freq: env steps between checkpoints
    :param max_seconds: wall-clock budget of this ``learn`` call (``None``: no limit)
    :param snapshots: also keep ``<path stem>_<steps>.zip`` at every checkpoint
    """

    def __init__(self, trainer: Any, path: Path, save_freq: int, max_seconds: float | None,
                 snapshots: bool = True) -> None:
        super().__init__()
        self.trainer = trainer
        self.path = path
        self.save_freq = int(save_freq)
        self.max_seconds = max_seconds
        self.snapshots = snapshots
        self._start = time.perf_counter()
        self._last_save = 0
        self.stopped_by_time = False

    def _on_training_start(self) -> None:
        self._last_save = self.num_timesteps

    def _on_step(self) -> bool:
        if self.num_timesteps - self._last_save >= self.save_freq:
            self._last_save = self.num_timesteps
            save_trainer(self.trainer, self.path)
            if self.snapshots:
                save_trainer(self.trainer, self.path.with_name(f"{self.path.stem}_{self.num_timesteps}.zip"))
        if self.max_seconds is not None and time.perf_counter() - self._start > self.max_seconds:
            self.stopped_by_time = True
            return False
        return True


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description="DecAIRL on cooperative feeding from scripted-expert demos")
    parser.add_argument("--demos", default=str(ROOT / "runs" / "feeding_demos.npz"))
    parser.add_argument("--demo-pairs", type=int, default=100_000)
    parser.add_argument("--record-envs", type=int, default=4)
    parser.add_argument("--record-only", action="store_true", help="record the demonstrations and stop")
    parser.add_argument("--bc-epochs", type=int, default=0, help="behaviour-cloning warm start epochs (0: off)")
    parser.add_argument("--bc-lr", type=float, default=1e-3)
    parser.add_argument("--timesteps", type=int, default=1_000_000)
    parser.add_argument("--minutes", type=float, default=60.0, help="training wall-clock budget (this call)")
    parser.add_argument("--n-envs", type=int, default=8)
    parser.add_argument("--actor-obs", choices=("local", "global"), default="local")
    parser.add_argument("--learning-rate", type=float, default=None, help="generator learning rate override")
    parser.add_argument("--checkpoint-freq", type=int, default=50_000)
    parser.add_argument("--no-normalize", action="store_true",
                        help="no VecNormalize of the generator's observations (default: normalized, rewards not)")
    parser.add_argument("--output", default=str(ROOT / "runs" / "feeding_dec_airl"))
    parser.add_argument("--resume", action="store_true", help="continue from <output>_checkpoint.zip")
    parser.add_argument("--warm-start", default=None,
                        help="start from this saved trainer (e.g. <other output>_bc.zip, after its BC) and its "
                             "VecNormalize statistics, with --learning-rate / --target-kl applied")
    parser.add_argument("--target-kl", type=float, default=None, help="generator target_kl (PPO early stopping)")
    parser.add_argument("--freeze-obs-stats", action="store_true",
                        help="keep the VecNormalize statistics fixed after the warm start (or as loaded)")
    parser.add_argument("--actor-warmup-steps", type=int, default=0,
                        help="env steps (from 0) during which only the critic and discriminator learn")
    parser.add_argument("--warmup-learning-rate", type=float, default=None,
                        help="generator learning rate during the actor warm-up (the critic's only)")
    parser.add_argument("--normalize-gen-reward", action="store_true",
                        help="standardize the generator's rewards with running statistics (as imitation does)")
    parser.add_argument("--gen-reward", choices=("airl", "softplus", "shaped"), default=None,
                        help="generator reward (default: the trainer's, 'airl' = f - log pi, paper eq. 2)")
    parser.add_argument("--perception-episode-offset", type=float, default=0.0,
                        help="train as deployed: the robot's perception model, per-episode offset size (0: off)")
    parser.add_argument("--perception-noise", type=float, default=0.0,
                        help="train as deployed: per-step perception noise (standard deviation; 0: off)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--algo", choices=("dec_airl", "ma_airl", "co_gail"), default="dec_airl",
                        help="the trainer: Dec-AIRL (default) or a baseline, built from its own defaults plus this "
                             "script's settings where it takes them (Co-GAIL: its own defaults only)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    demos_path = Path(args.demos)
    if demos_path.exists():
        demos = JointDemos.load(demos_path)
        print(f"loaded {len(demos)} pairs ({demos.n_episodes} episodes) from {demos_path}")
    else:
        t = time.perf_counter()
        demos = record_demos(demos_path, args.demo_pairs, args.record_envs, args.seed + 2)
        print(f"recorded {len(demos)} pairs ({demos.n_episodes} episodes) in {time.perf_counter() - t:.0f}s")
    if args.record_only:
        return {}

    from sb3_decairl.algorithms import algorithm_class

    trainer_class = algorithm_class(args.algo)
    output = Path(args.output)
    output.parent.mkdir(parents=True, exist_ok=True)
    checkpoint = output.with_name(output.name + "_checkpoint.zip")
    perception = {"perception_episode_offset": args.perception_episode_offset, "perception_noise": args.perception_noise}
    train_env = make_joint_vec_env(FeedingEnv, n_envs=args.n_envs, seed=args.seed + 10, env_kwargs=perception)
    resume = args.resume and checkpoint.exists()
    source = checkpoint if resume else (Path(args.warm_start) if args.warm_start else None)
    if not args.no_normalize and source is None:
        # observations only: DecAIRL relabels the rewards (the discriminator reads raw observations); a trainer loaded
        # from a file wraps the raw env in the statistics its file holds
        train_env = VecNormalize(train_env, norm_obs=True, norm_reward=False)
    overrides: dict[str, Any] = {}
    if args.learning_rate is not None:
        overrides["learning_rate"] = args.learning_rate
    if args.target_kl is not None:
        overrides["target_kl"] = args.target_kl
    if source is not None:
        trainer = trainer_class.load(source, env=train_env, demos=demos, custom_objects=overrides if not resume else None)
        print(f"{'resumed' if resume else 'warm start'} from {source} at {trainer.num_timesteps} steps")
    elif args.algo == "co_gail":  # its own defaults (the official code's): no settings of this script
        trainer = trainer_class(train_env, demos, seed=args.seed, verbose=1, **overrides)
    else:
        kwargs = {**FEEDING_DEC_AIRL_KWARGS, **overrides}
        policy_kwargs: dict[str, Any] = {"net_arch": {"pi": [256, 256], "vf": [256, 256]}}
        if args.algo == "dec_airl":  # MA-AIRL's actors read the global state by definition
            policy_kwargs["actor_obs"] = args.actor_obs
        trainer = trainer_class(
            train_env,
            demos,
            seed=args.seed,
            policy_kwargs=policy_kwargs,
            bc_epochs=args.bc_epochs,
            bc_lr=args.bc_lr,
            verbose=1,
            **kwargs,
        )
    if args.gen_reward is not None:
        trainer.gen_reward = args.gen_reward
    # the trainer's own fine-tuning options (saved in its file)
    trainer.normalize_gen_reward = trainer.normalize_gen_reward or args.normalize_gen_reward
    if args.actor_warmup_steps > 0:
        trainer.actor_warmup_steps = args.actor_warmup_steps
        trainer.warmup_learning_rate = args.warmup_learning_rate
    start_steps = trainer.num_timesteps
    t = time.perf_counter()
    if args.bc_epochs > 0 and not trainer.bc_done:
        losses = trainer.pretrain_bc()
        print(f"behaviour cloning: {len(losses)} epochs, loss {losses[0]:.3f} -> {losses[-1]:.3f} "
              f"in {time.perf_counter() - t:.0f}s")
        save_trainer(trainer, output.with_name(output.name + "_bc.zip"))  # the warm start alone, for comparison
        save_trainer(trainer, checkpoint)
    bc_s = time.perf_counter() - t
    if args.freeze_obs_stats and trainer.get_vec_normalize_env() is not None:
        trainer.get_vec_normalize_env().training = False  # the scaling the warm start was fitted under
    max_seconds = None if args.minutes <= 0 else args.minutes * 60 - bc_s
    callback = SaveAndStopCallback(trainer, checkpoint, args.checkpoint_freq, max_seconds)
    callbacks: list[BaseCallback] = [callback]
    t = time.perf_counter()
    remaining = max(args.timesteps - trainer.num_timesteps, 0)
    if remaining > 0:
        trainer.learn(remaining, callback=callbacks, reset_num_timesteps=False, log_interval=5)
    train_s = time.perf_counter() - t
    save_trainer(trainer, output.with_name(output.name + ".zip"))
    save_trainer(trainer, checkpoint)
    train_env.close()
    steps = trainer.num_timesteps - start_steps
    info = {
        "algo": args.algo,
        "actor_obs": trainer.policy.actor_obs,
        "bc_epochs": args.bc_epochs,
        "bc_losses": trainer.bc_losses,
        "timesteps_reached": trainer.num_timesteps,
        "timesteps_requested": args.timesteps,
        "stopped_by_time": callback.stopped_by_time,
        "minutes_budget": args.minutes,
        "bc_s": bc_s,
        "train_s_this_call": train_s,
        "train_steps_per_s": steps / train_s if train_s > 0 else float("nan"),
        "n_envs": args.n_envs,
        "vec_normalize_obs": not args.no_normalize,
        "learning_rate": (trainer.gen_algo.learning_rate if isinstance(trainer.gen_algo.learning_rate, (int, float))
                          else repr(trainer.gen_algo.learning_rate)),  # a schedule (Co-GAIL's linear decay)
        "target_kl": trainer.gen_algo.target_kl,
        "actor_warmup_steps": args.actor_warmup_steps,
        "freeze_obs_stats": args.freeze_obs_stats,
        "warmup_learning_rate": args.warmup_learning_rate,
        "gen_reward": getattr(trainer, "gen_reward", "gail (Co-GAIL's own)"),
        "normalize_gen_reward": args.normalize_gen_reward,
        "warm_start": args.warm_start and Path(args.warm_start).name,
        "demo_pairs": len(demos),
        "perception": perception,
        "seed": args.seed,
        "settings": {} if args.algo == "co_gail" else {k: list(v) if isinstance(v, tuple) else v
                                                        for k, v in FEEDING_DEC_AIRL_KWARGS.items()},
        "loadavg_at_end": list(os.getloadavg()),
    }
    with open(output.with_suffix(".json"), "w", encoding="utf-8") as f:
        json.dump(info, f, indent=2, default=float)
    print(json.dumps(info, indent=2, default=float))
    return info


if __name__ == "__main__":
    main()
