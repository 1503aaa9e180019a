"""The paper's Table 1 on cooperative feeding, through the package's public path only.

For each method and seed: ``DecAIRL("sb3_decairl/Feeding-v0", demos, env_kwargs=FEEDING_TRAINING_ENV_KWARGS,
**FEEDING_DEC_AIRL_CONFIG, seed=s).learn(budget)`` (the MMDP ablation with ``actor_obs="global"``; MA-AIRL with the same
settings; Co-GAIL with its own defaults and the same perception model), a checkpoint every ``--checkpoint-freq`` env
steps (``runs/table1/<method>_<seed>_checkpoint.zip``; a restarted run resumes from it), at most ``--minutes`` of
training per run. Then ``benchmarks/feeding_deployed.py`` evaluates every model, 100 episodes with and without the
0.1 perception offset.

``--demos`` is the file every method trains on: the recipe's demonstrations, as ``sb3-decairl record --env feeding
--pairs 100000 --seed 0 --output runs/feeding_demos.npz`` writes them (after the feeding domain's step on them,
``weigh_swing_starts``); ``feeding_table1.json`` was trained on the pairs as recorded (``--as-recorded``), the
``feeding_table1_swing_x10*`` results on the recipe's.

Run::

    python -m benchmarks.feeding_table1 --methods dec_airl --seeds 0 [--timesteps 746672] [--minutes 40] \
        [--set bc_coef=1.0] [--random-team-negatives 50000] [--out runs/table1]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

from sb3_decairl.algorithms import algorithm_class
from sb3_decairl.demos import JointDemos
from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.evaluation import RandomTeam
from sb3_decairl.envs.feeding.training import FEEDING_DEC_AIRL_CONFIG, FEEDING_TIMESTEPS, FEEDING_TRAINING_ENV_KWARGS

ROOT = Path(__file__).resolve().parent.parent

FEEDING = "sb3_decairl/Feeding-v0"
#: method -> trainer (the MMDP ablation is DecAIRL with actors on the global state)
ALGO_OF = {"ablation": "dec_airl"}


class TimeLimit(BaseCallback):
    """Stop ``learn`` after ``seconds`` of wall-clock."""

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = seconds
        self.start = time.perf_counter()

    def _on_step(self) -> bool:
        return time.perf_counter() - self.start < self.seconds


def random_team_transitions(n_pairs: int, seed: int) -> JointDemos:
    """``n_pairs`` transitions of a random team on 8 copies of the feeding env as trained (env seed ``7000 + seed``)."""
    env = make_joint_vec_env(FEEDING, n_envs=8, seed=7_000 + seed, env_kwargs=FEEDING_TRAINING_ENV_KWARGS)
    try:
        return JointDemos.record(env, RandomTeam(env, seed=7_000 + seed), n_pairs=n_pairs, seed=7_000 + seed)
    finally:
        env.close()


def trainer_for(method: str, demos: JointDemos, seed: int, overrides: dict | None = None):
    """A fresh trainer of ``method`` on the feeding env trained as deployed (``overrides`` over the recipe's
    settings, for a DecAIRL-based method)."""
    if method == "co_gail":
        env = make_joint_vec_env(FEEDING, n_envs=8, seed=seed + 10, env_kwargs=FEEDING_TRAINING_ENV_KWARGS)
        return algorithm_class("co_gail")(env, demos, seed=seed)
    config = {**FEEDING_DEC_AIRL_CONFIG, **(overrides or {})}
    if method == "ablation":
        config["policy_kwargs"] = {**config["policy_kwargs"], "actor_obs": "global"}
    cls = algorithm_class(ALGO_OF.get(method, method))
    return cls(FEEDING, demos, env_kwargs=FEEDING_TRAINING_ENV_KWARGS, seed=seed, **config)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", default=str(ROOT / "runs" / "feeding_demos.npz"))
    parser.add_argument("--methods", nargs="+", default=["dec_airl", "ablation", "ma_airl", "co_gail"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--timesteps", type=int, default=FEEDING_TIMESTEPS)
    parser.add_argument("--minutes", type=float, default=60.0, help="training wall-clock per run (this call)")
    parser.add_argument("--checkpoint-freq", type=int, default=50_000)
    parser.add_argument("--out", default=str(ROOT / "runs" / "table1"))
    parser.add_argument("--set", action="append", default=[], metavar="KEY=JSON",
                        help="a recipe setting to change for this run, e.g. --set bc_coef=1.0")
    parser.add_argument("--random-team-negatives", type=int, default=0, metavar="PAIRS",
                        help="DecAIRL's reward_negatives: PAIRS transitions of a random team (0: none)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    overrides = {key: json.loads(value) for key, value in (item.split("=", 1) for item in args.set)}
    demos = JointDemos.load(args.demos)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for method in args.methods:
        for seed in args.seeds:
            final = out / f"{method}_{seed}.zip"
            if final.exists():
                continue
            checkpoint = out / f"{method}_{seed}_checkpoint.zip"
            saved = sorted(out.glob(f"{method}_{seed}_ckpt_*_steps.zip"), key=lambda p: int(p.stem.split("_")[-2]))
            latest = max([p for p in (checkpoint, *saved[-1:]) if p.exists()], key=lambda p: p.stat().st_mtime,
                         default=None)
            if latest is not None:
                env = make_joint_vec_env(FEEDING, n_envs=8, seed=seed + 20, env_kwargs=FEEDING_TRAINING_ENV_KWARGS)
                trainer = algorithm_class(ALGO_OF.get(method, method)).load(latest, env=env, demos=demos)
                print(f"{method} seed {seed}: resumed at {trainer.num_timesteps} steps", flush=True)
            else:
                trainer = trainer_for(method, demos, seed, overrides)
            if args.random_team_negatives:
                trainer.reward_negatives = random_team_transitions(args.random_team_negatives, seed)
            saver = CheckpointCallback(args.checkpoint_freq // 8, str(out), name_prefix=f"{method}_{seed}_ckpt")
            start = time.perf_counter()
            trainer.learn(max(args.timesteps - trainer.num_timesteps, 0),
                          callback=[saver, TimeLimit(args.minutes * 60)], reset_num_timesteps=False)
            trainer.save(checkpoint)
            if trainer.num_timesteps >= args.timesteps:
                trainer.save(final)
            print(f"{method} seed {seed}: {trainer.num_timesteps} steps, {time.perf_counter() - start:.0f} s", flush=True)


if __name__ == "__main__":
    main()
