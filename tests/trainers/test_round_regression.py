"""Regression guard of the adversarial round: the same seed gives bit-identical parameters to the ones recorded before
the round was written out in :mod:`sb3_decairl.trainers.adversarial`.

Each case trains a trainer for a few rounds on a tiny budget and hashes every parameter tensor of its generator policy
and its discriminator (names, dtypes, shapes and bytes, in name order; SHA-256). The hashes below were recorded by
running this file as a script (``PYTHONPATH=<dir> OMP_NUM_THREADS=1 python tests/trainers/test_round_regression.py``)
against the package of commit 128c312, before the refactoring (``git archive 128c312 sb3_decairl | tar -x -C <dir>``),
with torch 2.13.0+cpu and stable-baselines3 2.9.2, one torch thread, on CPU. They are expected to change only when
training itself is meant to change (a new default, a new draw); then record them again the same way and say why in the
commit. A different torch build may round differently: the test is skipped outside the recorded versions.
"""

from __future__ import annotations

import copy
import hashlib
import sys
from collections.abc import Callable
from typing import Any

import pytest
import stable_baselines3
import torch as th

#: the versions the hashes were recorded with (floating-point results may differ in others)
RECORDED_WITH = {"torch": "2.13.0+cpu", "stable_baselines3": "2.9.2"}

#: case -> SHA-256 of the trained parameters (see the module docstring for how they were produced)
RECORDED: dict[str, str] = {
    'co_gail': 'cd72b7c7889e5696d349d29e4a9368c2716b41d26c8a4bf9bee6fab031610a4d',
    'dec_airl_bc0': '0d3c409f119079b9a4699dea1879a5db331ebf2ff088b61dd928b0bcefa63269',
    'dec_airl_bc1': '850f2e3feaa6cd86ae9e827838171f6759aab1475011e0df5fb0b4ff5194867d',
    'dec_airl_options': 'ae12125a7eb15391d89b2b1fef0daac2b453cdb200e24b5321939b72f1ece68d',
    # recorded when the separate reward net was added: dec_airl_bc1's run (whose hash, of the generator and the
    # discriminator, that change left as it was) with the separate reward net hashed too
    'dec_airl_reward_net': 'c76fa945ef0dd173a6d0774823b1afeb90585c75c2e53b26e9bde0639ebf1fea',
    'dec_gail': '6381f2ea4f74ac7280401d281fbb0bf59fbfabe79f9fc2651df653630cfbfa93',
    'feeding_dec_airl': 'b857b4358fa705407e5eacdda574f09ba5a205f418bf26eca93d671cf10f10e7',
    'feeding_supersuit_ppo': '75403d4da0122c007172ec15bb140084f9d6344fcb67ae5a36b59ca4bddf5465',
    'ma_airl': '914b69b5deb06a8553d92ec21e5d88c4f61ff66e91c7c96dbabad7adf28c13ce',
    'supersuit_ppo': '267f2e98f1c0de0dfcff0520a0c9cd82188f17740056cb4d0f1ad5343fe5f744',
}

ROUNDS = 3
ONION_SMALL = {"n_steps": 32, "batch_size": 64, "n_epochs": 2, "demo_batch_size": 128, "reward_hid_sizes": (16,),
               "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}}


def _parameter_hash(modules: dict[str, th.nn.Module]) -> str:
    digest = hashlib.sha256()
    for prefix, module in modules.items():
        for name, tensor in sorted(module.state_dict().items()):
            tensor = tensor.detach().cpu().contiguous()
            digest.update(f"{prefix}.{name}:{tensor.dtype}:{list(tensor.shape)}".encode())
            digest.update(tensor.numpy().tobytes() if tensor.dtype != th.bfloat16 else tensor.float().numpy().tobytes())
    return digest.hexdigest()


def _onion_demos(n_pairs: int = 1000) -> Any:
    from sb3_decairl.tasks import record_onion_demos

    return record_onion_demos(n_pairs=n_pairs, seed=0)


def _dec_airl(demos: Any, **kwargs: Any) -> Any:
    from sb3_decairl.dec_airl import DecAIRL
    from sb3_decairl.envs import OnionSortingVecEnv

    return DecAIRL(OnionSortingVecEnv(4, seed=0), demos, seed=0, **{**ONION_SMALL, **kwargs})


def _ma_airl(demos: Any) -> Any:
    from sb3_decairl.baselines import MAAIRL
    from sb3_decairl.envs import OnionSortingVecEnv

    return MAAIRL(OnionSortingVecEnv(4, seed=0), demos, seed=0, **ONION_SMALL)


def _dec_gail(demos: Any) -> Any:
    from sb3_decairl.baselines import DecGAIL
    from sb3_decairl.envs import OnionSortingVecEnv

    return DecGAIL(OnionSortingVecEnv(4, seed=0), demos, seed=0, **ONION_SMALL)


def _supersuit_ppo(demos: Any) -> Any:
    from sb3_decairl.baselines import SuperSuitPPO

    small = {k: v for k, v in ONION_SMALL.items() if k not in ("n_epochs",)}
    return SuperSuitPPO("sb3_decairl/OnionSorting-v0", demos, seed=0, n_envs=4, n_epochs=1, **small)


def _co_gail(demos: Any) -> Any:
    from sb3_decairl.baselines import CoGAIL
    from sb3_decairl.envs import OnionSortingVecEnv

    return CoGAIL(OnionSortingVecEnv(4, seed=0), demos, seed=0, n_steps=32, batch_size=64, n_epochs=2,
                  demo_batch_size=64, disc_epochs=1, disc_warmup_epochs=2, bc_epochs=1, disc_hid_sizes=(16,),
                  policy_kwargs={"net_arch": {"pi": [16], "vf": [16]}})


def _feeding_demos(env_kwargs: dict[str, Any] | None = None) -> Any:
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.demos import JointDemos
    from sb3_decairl.envs.feeding import FeedingEnv
    from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

    venv = make_joint_vec_env(FeedingEnv, n_envs=2, seed=0, env_kwargs=env_kwargs)
    return JointDemos.record(venv, FeedingScriptedExpert(venv.envs), n_pairs=200, seed=0)


def _feeding(_: Any) -> Any:
    """Box agents, a perception model (true states judged, perceived ones behaviour-cloned) and ``VecNormalize``."""
    from stable_baselines3.common.vec_env import VecNormalize

    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.dec_airl import DecAIRL
    from sb3_decairl.envs.feeding import FeedingEnv

    env_kwargs = {"perception_episode_offset": 0.1, "perception_noise": 0.01}
    demos = _feeding_demos(env_kwargs)
    venv = VecNormalize(make_joint_vec_env(FeedingEnv, n_envs=2, seed=0, env_kwargs=env_kwargs), norm_reward=False)
    return DecAIRL(venv, demos, seed=0, n_steps=16, batch_size=32, n_epochs=1, demo_batch_size=32, bc_epochs=1,
                   bc_batch_size=32, normalize_gen_reward=True, reward_hid_sizes=(16,),
                   policy_kwargs={"net_arch": {"pi": [16], "vf": [16]}})


def _feeding_supersuit_ppo(_: Any) -> Any:
    """SB3's PPO over SuperSuit on Box agents of different widths (the joint log-prob recomputed for the rollout)."""
    from sb3_decairl.baselines import SuperSuitPPO
    from sb3_decairl.envs.feeding import FeedingEnv

    return SuperSuitPPO(FeedingEnv, _feeding_demos(), seed=0, n_envs=2, n_steps=16, batch_size=32, n_epochs=1,
                        demo_batch_size=32, reward_hid_sizes=(16,), policy_kwargs={"net_arch": {"pi": [16], "vf": [16]}})


#: case -> (build the trainer from the onion demonstrations, joint env steps of one round)
CASES: dict[str, tuple[Callable[[Any], Any], int]] = {
    "dec_airl_bc1": (lambda d: _dec_airl(d, bc_coef=1.0), 4 * 32),
    "dec_airl_bc0": (lambda d: _dec_airl(d, bc_coef=0.0), 4 * 32),
    "dec_airl_options": (lambda d: _dec_airl(d, bc_coef=0.5, bc_state_weights="balanced", gen_reward="softplus",
                                             normalize_obs=True, freeze_obs_stats=True, normalize_gen_reward=True,
                                             actor_warmup_steps=4 * 32, warmup_learning_rate=1e-4, bc_epochs=1),
                         4 * 32),
    # the same as dec_airl_bc1 (the defaults) with the separate reward net hashed too: the first two stay equal
    "dec_airl_reward_net": (lambda d: _dec_airl(d, bc_coef=1.0), 4 * 32),
    "ma_airl": (_ma_airl, 4 * 32),
    "dec_gail": (_dec_gail, 4 * 32),
    "supersuit_ppo": (_supersuit_ppo, 4 * 32),
    "co_gail": (_co_gail, 4 * 32),
    "feeding_dec_airl": (_feeding, 2 * 16),
    "feeding_supersuit_ppo": (_feeding_supersuit_ppo, 2 * 16),
}


def trained_hash(case: str, demos: Any) -> str:
    """Train ``case`` for :data:`ROUNDS` rounds (learn called twice, as a resumed run calls it) and hash it."""
    th.set_num_threads(1)
    build, round_steps = CASES[case]
    trainer = build(copy.deepcopy(demos))
    trainer.learn(2 * round_steps)
    trainer.learn((ROUNDS - 2) * round_steps, reset_num_timesteps=False)
    # the generator's discriminator (DecAIRL's learned reward is a separate net, hashed in its own case)
    separate = getattr(trainer, "reward_discriminator", None) is not None
    disc = trainer.discriminator.net if separate else getattr(trainer, "reward_net", None) or getattr(trainer, "discriminator")
    modules = {"generator": trainer.gen_algo.policy, "discriminator": disc}
    if case.endswith("_reward_net"):
        modules["reward_net"] = trainer.reward_net
    return _parameter_hash(modules)


def _versions_match() -> bool:
    return th.__version__ == RECORDED_WITH["torch"] and stable_baselines3.__version__ == RECORDED_WITH["stable_baselines3"]


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(1000)


@pytest.mark.skipif(not _versions_match(), reason=f"hashes recorded with {RECORDED_WITH}")
@pytest.mark.parametrize("case", sorted(CASES))
def test_the_round_trains_bit_identically_to_the_recorded_parameters(case, demos):
    assert trained_hash(case, demos) == RECORDED[case]


if __name__ == "__main__":  # record the hashes: print the RECORDED dict for the cases named (default: all)
    th.set_num_threads(1)
    onion = _onion_demos()
    for name in sys.argv[1:] or sorted(CASES):
        print(f"    {name!r}: {trained_hash(name, onion)!r},", flush=True)
