"""Throughput on the cooperative feeding domain: env alone, DecPPO and DecAIRL, side by side in one run.

Run ``python benchmarks/feeding_throughput.py [--n-envs 8] [--steps 8192] [--repeats 2]``.

All three run in this one process on the same ``DummyVecEnv`` of ``--n-envs`` joint feeding envs, with
``torch.set_num_threads(1)``:

- ``env_alone``: the VecEnv stepped with uniform random joint actions (no learning), and
  ``env_alone_food_held`` with actions in ``[-0.1, 0.1]`` (the food stays in the spoon: about twice the
  physics per step, the regime a policy that carries the food runs in);
- ``dec_ppo``: ``DecPPO.learn`` with the feeding settings of ``zoo_configs/dec_ppo.yml`` (the env under
  ``VecNormalize`` as there), with ``n_envs`` replaced by ``--n-envs``; ``dec_ppo_zoo_original_update`` the
  same with rl-baselines3-zoo's original update (n_steps 512, batch 128, 20 epochs, lr 3e-5);
- ``dec_airl``: ``DecAIRL.learn`` with the settings of ``benchmarks/train_feeding_dec_airl.py``
  (discriminator updates and relabelling included), on a small set of scripted-expert demonstrations
  (their number does not change the cost of a round).

The measurements are interleaved (env, DecPPO, DecAIRL, repeated ``--repeats`` times) so that a change of
load on a shared machine hits all of them alike; each reports the median steps/s over its repeats and
the ratio to the env alone. DecAIRL's round is split into rollout (env + inference), discriminator
(updates + relabelling) and policy update. Writes ``benchmarks/results/feeding_throughput.json``.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))

from train_feeding_dec_airl import FEEDING_DEC_AIRL_KWARGS  # noqa: E402
from train_feeding_expert import load_config, model_kwargs  # noqa: E402

from sb3_decairl.common.files import write_json
from sb3_decairl.demos import JointDemos  # noqa: E402
from sb3_decairl.common.joint_env import make_joint_vec_env  # noqa: E402
from sb3_decairl.envs.feeding import FeedingEnv  # noqa: E402
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def env_alone(n_envs: int, steps: int, seed: int, scale: float = 1.0) -> float:
    """Steps/s of a ``DummyVecEnv`` of ``n_envs`` feeding envs under uniform random joint actions in ``[-scale, scale]``.

    With ``scale=1`` the food spills within a few steps and the rest of the episode simulates an empty spoon;
    with ``scale=0.1`` the spoon barely moves and the 8 food spheres stay in it (their contacts cost about
    twice the physics per step), as under a policy that carries the food (an expert, a warm-started or a
    small-noise gSDE policy).
    """
    venv = make_joint_vec_env(FeedingEnv, n_envs=n_envs, seed=seed)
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


def dec_ppo(n_envs: int, steps: int, seed: int, **overrides: Any) -> tuple[float, dict[str, float]]:
    """Steps/s of ``DecPPO.learn`` with the ``zoo_configs/dec_ppo.yml`` feeding settings (after one warm-up round).

    :param overrides: replace settings of the YAML (e.g. :data:`ZOO_ORIGINAL_UPDATE`)
    """
    from stable_baselines3.common.vec_env import VecNormalize

    from sb3_decairl.dec_ppo import DecPPO

    config = load_config()
    kwargs = model_kwargs(config, **overrides)
    venv = make_joint_vec_env(FeedingEnv, n_envs=n_envs, seed=seed)
    if config.get("normalize", False):
        venv = VecNormalize(venv, gamma=float(config.get("gamma", 0.99)))
    kwargs["batch_size"] = min(int(kwargs["batch_size"]), int(kwargs["n_steps"]) * n_envs)
    model = DecPPO(config.get("policy", "DecMlpPolicy"), venv, seed=seed, **kwargs)
    return _timed_learn(model, model, steps)


def dec_airl(n_envs: int, steps: int, seed: int, demos: JointDemos) -> tuple[float, dict[str, float]]:
    """Steps/s of ``DecAIRL.learn`` with the settings of ``train_feeding_dec_airl.py`` (after one warm-up round)."""
    from sb3_decairl.dec_airl import DecAIRL

    venv = make_joint_vec_env(FeedingEnv, n_envs=n_envs, seed=seed)
    trainer = DecAIRL(venv, demos, seed=seed, policy_kwargs={"net_arch": {"pi": [256, 256], "vf": [256, 256]}},
                      **FEEDING_DEC_AIRL_KWARGS)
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
    parser.add_argument("--output", default=str(RESULTS / "feeding_throughput.json"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    venv = make_joint_vec_env(FeedingEnv, n_envs=2, seed=args.seed + 1)
    demos = JointDemos.record(venv, FeedingScriptedExpert(venv.envs), n_pairs=2048, seed=args.seed + 1)
    venv.close()
    load_start = list(os.getloadavg())
    runs: dict[str, list[float]] = {"env_alone": [], "env_alone_food_held": [], "dec_ppo": [], "dec_airl": []}
    splits: dict[str, list[dict[str, float]]] = {"dec_ppo": [], "dec_airl": []}
    if not args.no_original:
        runs["dec_ppo_zoo_original_update"] = []
        splits["dec_ppo_zoo_original_update"] = []
    for r in range(args.repeats):
        runs["env_alone"].append(env_alone(args.n_envs, args.steps, args.seed + r))
        runs["env_alone_food_held"].append(env_alone(args.n_envs, args.steps, args.seed + r, scale=0.1))
        for name, overrides in (("dec_ppo", {}), ("dec_ppo_zoo_original_update", ZOO_ORIGINAL_UPDATE)):
            if name in runs:
                sps, split = dec_ppo(args.n_envs, args.steps, args.seed + r, **overrides)
                runs[name].append(sps)
                splits[name].append(split)
        sps, split = dec_airl(args.n_envs, args.steps, args.seed + r, demos)
        runs["dec_airl"].append(sps)
        splits["dec_airl"].append(split)
        print({k: round(v[-1], 1) for k, v in runs.items()}, flush=True)
    median = {k: float(np.median(v)) for k, v in runs.items()}
    learners = [k for k in runs if not k.startswith("env_alone")]
    result: dict[str, Any] = {
        "n_envs": args.n_envs,
        "steps_per_measurement": args.steps,
        "repeats": args.repeats,
        "steps_per_s": median,
        "steps_per_s_all": runs,
        "ratio_to_env_alone": {k: median[k] / median["env_alone"] for k in learners},
        "ratio_to_env_alone_food_held": {k: median[k] / median["env_alone_food_held"] for k in learners},
        "goals": {"dec_ppo": 0.5, "dec_airl": 0.4},
        "time_fractions": {k: {n: float(np.mean([s[n] for s in v])) for n in v[0]} for k, v in splits.items()},
        "dec_ppo_settings": {k: (str(v) if not isinstance(v, (int, float, str, bool, list, dict)) else v)
                             for k, v in model_kwargs(load_config()).items() if k != "policy_kwargs"},
        "dec_ppo_zoo_original_update": ZOO_ORIGINAL_UPDATE,
        "dec_airl_settings": {k: list(v) if isinstance(v, tuple) else v for k, v in FEEDING_DEC_AIRL_KWARGS.items()},
        "notes": [
            "env_alone: uniform random actions in [-1, 1] (the food spills within a few steps, later steps simulate "
            "an empty spoon); env_alone_food_held: actions in [-0.1, 0.1], the 8 food spheres stay in the spoon, "
            "which doubles the physics per step. DecPPO's gSDE policy (log_std_init -2) and DecAIRL's generator keep "
            "the food in the spoon for much longer than random actions, so their rollouts run mostly in the second "
            "regime: the ratio to env_alone mixes the learner's overhead with this difference in physics.",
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
