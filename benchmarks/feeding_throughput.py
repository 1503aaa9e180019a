"""Throughput on the cooperative feeding domain: env alone, DecPPO and DecAIRL, side by side in one run.

Run ``python -m benchmarks.feeding_throughput [--n-envs 8] [--steps 8192] [--repeats 2] [--workers 0,2]``.

Every measurement uses ``--n-envs`` joint feeding envs and ``torch.set_num_threads(1)``; the learners run once per
entry of ``--workers``: ``0`` is the envs in this process (a ``DummyVecEnv``, the names below), ``k >= 1`` the envs
in ``k`` worker processes (:class:`~sb3_decairl.common.worker_vec_env.WorkerVecEnv`, each stepping its block of
envs; the names get ``_workers<k>``):

- ``env_alone``: a ``DummyVecEnv`` in this process stepped with uniform random joint actions (no learning): the
  baseline every ratio is taken to, and ``env_alone_food_held`` with actions in ``[-0.1, 0.1]`` (the food stays in
  the spoon: about twice the physics per step, the regime a policy that carries the food runs in);
  ``env_alone_workers<k>`` the same random actions on ``k`` workers, and ``env_alone_sb3_subproc`` on SB3's
  ``SubprocVecEnv`` (one process per env, ``forkserver``), the other way to use several cores;
- ``dec_ppo``: ``DecPPO.learn`` with the feeding settings of ``zoo_configs/dec_ppo.yml`` (the env under
  ``VecNormalize`` as there), with ``n_envs`` replaced by ``--n-envs``; ``dec_ppo_zoo_original_update`` the
  same with rl-baselines3-zoo's original update (n_steps 512, batch 128, 20 epochs, lr 3e-5);
- ``dec_airl``: ``DecAIRL.learn`` with the package's feeding recipe (``sb3_decairl.envs.feeding.training``:
  discriminator updates and relabelling included, past the BC warm start and the actor warm-up), on a small set of
  scripted-expert demonstrations (their number does not change the cost of a round).

The measurements are interleaved (env, DecPPO, DecAIRL, repeated ``--repeats`` times) so that a change of
load on a shared machine hits all of them alike; each reports the median steps/s over its repeats and
the ratio to the env alone (in this process). The worker processes need free cores: on a machine where other work
holds a core the ``_workers`` figures say nothing about their speed-up. DecAIRL's round is split into rollout (env + inference), discriminator
(updates + relabelling) and policy update. Writes ``benchmarks/results/feeding_throughput.json``.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks.train_feeding_expert import load_config, model_kwargs

from sb3_decairl.common.files import write_json
from sb3_decairl.demos import JointDemos
from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.envs.feeding import FeedingEnv
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert
from sb3_decairl.envs.feeding.training import FEEDING_DEC_AIRL_CONFIG

RESULTS = Path(__file__).resolve().parent / "results"


def feeding_vec_env(n_envs: int, seed: int, workers: int | str = 0) -> Any:
    """``n_envs`` joint feeding envs: in this process (``workers=0``), in ``workers`` worker processes
    (``WorkerVecEnv``), or ``"sb3"``: SB3's ``SubprocVecEnv`` (one process per env)."""
    if workers == "sb3":
        from stable_baselines3.common.vec_env import SubprocVecEnv

        return make_joint_vec_env(FeedingEnv, n_envs=n_envs, seed=seed, vec_env_cls=SubprocVecEnv,
                                  vec_env_kwargs={"start_method": "forkserver"})
    if workers == 0:
        return make_joint_vec_env(FeedingEnv, n_envs=n_envs, seed=seed)
    return make_joint_vec_env(FeedingEnv, n_envs=n_envs, seed=seed, vec_env_cls="subproc", n_workers=int(workers))


def env_alone(n_envs: int, steps: int, seed: int, scale: float = 1.0, workers: int | str = 0) -> float:
    """Steps/s of ``n_envs`` feeding envs (:func:`feeding_vec_env`) under uniform random joint actions in
    ``[-scale, scale]`` (the processes' start is not timed).

    With ``scale=1`` the food spills within a few steps and the rest of the episode simulates an empty spoon;
    with ``scale=0.1`` the spoon barely moves and the 8 food spheres stay in it (their contacts cost about
    twice the physics per step), as under a policy that carries the food (an expert, a warm-started or a
    small-noise gSDE policy).
    """
    venv = feeding_vec_env(n_envs, seed, workers)
    venv.reset()
    rng = np.random.default_rng(seed)
    n_batches = max(steps // n_envs, 1)
    actions = rng.uniform(-scale, scale, size=(n_batches, n_envs, 11)).astype(np.float32)
    start = time.perf_counter()
    for a in actions:
        venv.step(a)
    elapsed = time.perf_counter() - start
    venv.close()
    return n_batches * n_envs / elapsed


class _Timer:
    """Accumulates the time spent in wrapped callables."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    def wrap(self, name: str, fn: Any) -> Any:
        @functools.wraps(fn)  # keeps the signature: DecPPO passes reward_fn only the keywords it names
        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - start

        return timed


#: rl-baselines3-zoo's gSDE PyBullet PPO update (before ``zoo_configs/dec_ppo.yml`` was sized for 2 cores)
ZOO_ORIGINAL_UPDATE = {"n_steps": 512, "batch_size": 128, "n_epochs": 20, "learning_rate": 3e-5}


def dec_ppo(n_envs: int, steps: int, seed: int, workers: int = 0, **overrides: Any) -> tuple[float, dict[str, float]]:
    """Steps/s of ``DecPPO.learn`` with the ``zoo_configs/dec_ppo.yml`` feeding settings (after one warm-up round).

    :param workers: worker processes of the envs (0: in this process)
    :param overrides: replace settings of the YAML (e.g. :data:`ZOO_ORIGINAL_UPDATE`)
    """
    from stable_baselines3.common.vec_env import VecNormalize

    from sb3_decairl.dec_ppo import DecPPO

    config = load_config()
    kwargs = model_kwargs(config, **overrides)
    venv = feeding_vec_env(n_envs, seed, workers)
    if config.get("normalize", False):
        venv = VecNormalize(venv, gamma=float(config.get("gamma", 0.99)))
    kwargs["batch_size"] = min(int(kwargs["batch_size"]), int(kwargs["n_steps"]) * n_envs)
    model = DecPPO(config.get("policy", "DecMlpPolicy"), venv, seed=seed, **kwargs)
    return _timed_learn(model, model, steps)


#: the recipe's settings that say where the envs run or that only the first rounds have (this script sets the former
#: itself; the BC warm start and the actor warm-up are not the steady round measured here)
_NOT_A_ROUND_SETTING = ("n_envs", "vec_env", "n_workers", "bc_epochs", "actor_warmup_steps", "warmup_learning_rate")


def dec_airl(n_envs: int, steps: int, seed: int, demos: JointDemos, workers: int = 0) -> tuple[float, dict[str, float]]:
    """Steps/s of ``DecAIRL.learn`` with the package's feeding recipe (``FEEDING_DEC_AIRL_CONFIG``, after one warm-up
    round, past its actor warm-up) on envs in ``workers`` worker processes (0: in this process)."""
    from sb3_decairl.dec_airl import DecAIRL

    venv = feeding_vec_env(n_envs, seed, workers)
    config = {k: v for k, v in FEEDING_DEC_AIRL_CONFIG.items() if k not in _NOT_A_ROUND_SETTING}
    trainer = DecAIRL(venv, demos, seed=seed, **config)
    return _timed_learn(trainer, trainer.gen_algo, steps)


def _timed_learn(learner: Any, gen: Any, steps: int) -> tuple[float, dict[str, float]]:
    round_size = gen.n_steps * gen.n_envs
    learner.learn(round_size)  # warm-up round (allocations, first resets)
    timer = _Timer()
    gen.collect_rollouts = timer.wrap("rollout", gen.collect_rollouts)
    gen.train = timer.wrap("policy_update", gen.train)
    if gen.reward_fn is not None:
        gen.reward_fn = timer.wrap("discriminator_and_relabel", gen.reward_fn)
    n_rounds = max(-(-steps // round_size), 1)
    start_steps = gen.num_timesteps
    start = time.perf_counter()
    learner.learn(n_rounds * round_size, reset_num_timesteps=False)
    elapsed = time.perf_counter() - start
    gen.get_env().close()
    split = dict(timer.seconds)
    if "discriminator_and_relabel" in split:  # it runs inside the rollout call
        split["rollout"] -= split["discriminator_and_relabel"]
    split = {k: v / elapsed for k, v in split.items()}
    return (gen.num_timesteps - start_steps) / elapsed, split


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description="feeding throughput: env alone, DecPPO, DecAIRL")
    parser.add_argument("--n-envs", type=int, default=8)
    parser.add_argument("--steps", type=int, default=8192, help="env steps per measurement")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-original", action="store_true", help="skip DecPPO with the zoo's original update")
    parser.add_argument("--workers", default="0,2",
                        help="comma-separated worker-process counts of the learners' envs (0: in this process)")
    parser.add_argument("--no-sb3-subproc", action="store_true", help="skip the env alone on SB3's SubprocVecEnv")
    parser.add_argument("--output", default=str(RESULTS / "feeding_throughput.json"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    venv = make_joint_vec_env(FeedingEnv, n_envs=2, seed=args.seed + 1)
    demos = JointDemos.record(venv, FeedingScriptedExpert(venv.envs), n_pairs=2048, seed=args.seed + 1)
    venv.close()
    workers = [int(w) for w in args.workers.split(",")]
    if any(w < 0 for w in workers):
        parser.error("--workers takes counts >= 0")
    load_start = list(os.getloadavg())

    def named(name: str, w: int) -> str:
        return name if w == 0 else f"{name}_workers{w}"

    runs: dict[str, list[float]] = {"env_alone": [], "env_alone_food_held": []}
    runs.update({named("env_alone", w): [] for w in workers if w})
    if not args.no_sb3_subproc:
        runs["env_alone_sb3_subproc"] = []
    learners = [("dec_ppo", {}), *([] if args.no_original else [("dec_ppo_zoo_original_update", ZOO_ORIGINAL_UPDATE)]),
                ("dec_airl", None)]
    splits: dict[str, list[dict[str, float]]] = {}
    for w in workers:
        for name, _ in learners:
            runs[named(name, w)] = []
            splits[named(name, w)] = []
    for r in range(args.repeats):
        seed = args.seed + r
        runs["env_alone"].append(env_alone(args.n_envs, args.steps, seed))
        runs["env_alone_food_held"].append(env_alone(args.n_envs, args.steps, seed, scale=0.1))
        for w in workers:
            if w:
                runs[named("env_alone", w)].append(env_alone(args.n_envs, args.steps, seed, workers=w))
        if not args.no_sb3_subproc:
            runs["env_alone_sb3_subproc"].append(env_alone(args.n_envs, args.steps, seed, workers="sb3"))
        for w in workers:
            for name, overrides in learners:
                if overrides is None:
                    sps, split = dec_airl(args.n_envs, args.steps, seed, demos, workers=w)
                else:
                    sps, split = dec_ppo(args.n_envs, args.steps, seed, workers=w, **overrides)
                runs[named(name, w)].append(sps)
                splits[named(name, w)].append(split)
        print({k: round(v[-1], 1) for k, v in runs.items()}, flush=True)
    median = {k: float(np.median(v)) for k, v in runs.items()}
    measured = [k for k in runs if k not in ("env_alone", "env_alone_food_held")]
    learner_names = [k for k in runs if not k.startswith("env_alone")]
    result: dict[str, Any] = {
        "n_envs": args.n_envs,
        "workers": workers,
        "steps_per_measurement": args.steps,
        "repeats": args.repeats,
        "steps_per_s": median,
        "steps_per_s_all": runs,
        "ratio_to_env_alone": {k: median[k] / median["env_alone"] for k in measured},
        "ratio_to_env_alone_food_held": {k: median[k] / median["env_alone_food_held"] for k in learner_names},
        "goals": {k: g for k, g in {"dec_ppo": 0.5, "dec_airl": 0.4}.items() if k in median},
        "time_fractions": {k: {n: float(np.mean([s[n] for s in v])) for n in v[0]} for k, v in splits.items()},
        "dec_ppo_settings": {k: (str(v) if not isinstance(v, (int, float, str, bool, list, dict)) else v)
                             for k, v in model_kwargs(load_config()).items() if k != "policy_kwargs"},
        "dec_ppo_zoo_original_update": ZOO_ORIGINAL_UPDATE,
        "dec_airl_settings": {k: (list(v) if isinstance(v, tuple) else v) for k, v in FEEDING_DEC_AIRL_CONFIG.items()
                              if k not in _NOT_A_ROUND_SETTING and k != "policy_kwargs"},
        "notes": [
            "env_alone: uniform random actions in [-1, 1] (the food spills within a few steps, later steps simulate "
            "an empty spoon); env_alone_food_held: actions in [-0.1, 0.1], the 8 food spheres stay in the spoon, "
            "which doubles the physics per step. DecPPO's gSDE policy (log_std_init -2) and DecAIRL's generator keep "
            "the food in the spoon for much longer than random actions, so their rollouts run mostly in the second "
            "regime: the ratio to env_alone mixes the learner's overhead with this difference in physics.",
            "names ending in _workers<k>: the envs in k worker processes (WorkerVecEnv, each stepping its block of "
            "envs), the learner in this process; env_alone_sb3_subproc: SB3's SubprocVecEnv, one process per env. "
            "Their ratios to env_alone (one process) are the speed-up the extra cores give, and mean nothing where "
            "other work held a core during the run (see loadavg).",
        ],
        "machine": {"python": platform.python_version(), "cpu_count": os.cpu_count(), "torch_threads": 1,
                    "torch": torch.__version__, "loadavg_at_start": load_start, "loadavg_at_end": list(os.getloadavg())},
    }
    result["goals_met"] = {k: result["ratio_to_env_alone"][k] >= g for k, g in result["goals"].items()}
    out = Path(args.output)
    write_json(out, result)
    print(json.dumps({k: result[k] for k in ("steps_per_s", "ratio_to_env_alone", "ratio_to_env_alone_food_held",
                                             "time_fractions")}, indent=1))
    return result


if __name__ == "__main__":
    main()
