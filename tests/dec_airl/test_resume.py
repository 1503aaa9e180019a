"""Resumable training: a saved DecAIRL continues bit-identically, however often and wherever it is loaded."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import torch as th

import sb3_decairl
from sb3_decairl.dec_airl import DecAIRL
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

SETTINGS = {"n_steps": 32, "batch_size": 64, "n_epochs": 2, "demo_batch_size": 128, "reward_hid_sizes": (16,),
            "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}}
ROUND = 4 * 32


def _everything(trainer: DecAIRL) -> dict[str, th.Tensor]:
    """All parameters and optimizer moments of generator, discriminator and (where there is one) the separate reward
    net, and the training counters."""
    out = {f"gen.{k}": v.clone() for k, v in trainer.gen_algo.policy.state_dict().items()}
    out.update({f"disc.{k}": v.clone() for k, v in trainer.discriminator.net.state_dict().items()})
    optimizers = [("gen_opt", trainer.gen_algo.policy.optimizer), ("disc_opt", trainer.disc_optimizer)]
    separate = getattr(trainer, "reward_discriminator", None)
    if separate is not None:
        out.update({f"reward_net.{k}": v.clone() for k, v in separate.net.state_dict().items()})
        optimizers.append(("reward_net_opt", separate.optimizer))
    for name, optimizer in optimizers:
        for index, state in optimizer.state_dict()["state"].items():
            out.update({f"{name}.{index}.{k}": th.as_tensor(v).clone() for k, v in state.items()})
    out["num_timesteps"] = th.tensor(trainer.num_timesteps)
    out["n_updates"] = th.tensor(trainer.gen_algo._n_updates)
    return out


def _assert_identical(a: dict[str, th.Tensor], b: dict[str, th.Tensor]) -> None:
    assert a.keys() == b.keys()
    different = [k for k in a if not th.equal(a[k], b[k])]
    assert not different, different


def _env_importing_this_package() -> dict[str, str]:
    """The environment for a child Python that imports the same ``sb3_decairl`` as this process."""
    root = str(pathlib.Path(sb3_decairl.__file__).resolve().parents[1])
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)}


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(1000)


def test_two_loads_continue_bit_identically_and_as_the_uninterrupted_run(demos, tmp_path):
    th.set_num_threads(1)
    trainer = DecAIRL(OnionSortingVecEnv(4, seed=0), demos, seed=0, **SETTINGS)
    trainer.learn(2 * ROUND)
    path = tmp_path / "trainer.zip"
    trainer.save(path)
    saved = _everything(trainer)

    # the uninterrupted run, on a fresh env seeded as load seeds it (the env is not part of the file)
    trainer.set_env(OnionSortingVecEnv(4, seed=0))
    trainer.gen_algo.env.seed(trainer.seed)
    trainer.learn(2 * ROUND, reset_num_timesteps=False)
    uninterrupted = _everything(trainer)

    continued = []
    for _ in range(2):
        loaded = DecAIRL.load(path, env=OnionSortingVecEnv(4, seed=0), demos=demos)
        _assert_identical(_everything(loaded), saved)
        loaded.learn(2 * ROUND, reset_num_timesteps=False)
        continued.append(_everything(loaded))
    _assert_identical(continued[0], continued[1])
    _assert_identical(continued[0], uninterrupted)
    assert int(continued[0]["num_timesteps"]) == 4 * ROUND
    assert not th.equal(continued[0]["gen.action_nets.0.weight"], saved["gen.action_nets.0.weight"])


def test_a_fresh_process_continues_as_this_one(demos, tmp_path):
    th.set_num_threads(1)
    demos_path = tmp_path / "demos.npz"
    demos.save(demos_path)
    trainer = DecAIRL(OnionSortingVecEnv(4, seed=3), demos, seed=3, **SETTINGS)
    trainer.learn(ROUND)
    trainer.save(tmp_path / "trainer.zip")
    script = textwrap.dedent(f"""
        import sys, torch as th
        th.set_num_threads(1)
        from sb3_decairl.dec_airl import DecAIRL
        from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
        trainer = DecAIRL.load(sys.argv[1], env=OnionSortingVecEnv(4, seed=3), demos=sys.argv[2])
        trainer.learn({ROUND}, reset_num_timesteps=False)
        th.save({{**{{"g." + k: v for k, v in trainer.gen_algo.policy.state_dict().items()}},
                  **{{"r." + k: v for k, v in trainer.reward_net.state_dict().items()}}}}, sys.argv[3])
    """)
    out = tmp_path / "fresh.pt"
    subprocess.run([sys.executable, "-c", script, str(tmp_path / "trainer.zip"), str(demos_path), str(out)],
                   check=True, timeout=120, env=_env_importing_this_package())
    fresh = th.load(out, weights_only=True)
    here = DecAIRL.load(tmp_path / "trainer.zip", env=OnionSortingVecEnv(4, seed=3), demos=demos)
    here.learn(ROUND, reset_num_timesteps=False)
    mine = {**{"g." + k: v for k, v in here.gen_algo.policy.state_dict().items()},
            **{"r." + k: v for k, v in here.reward_net.state_dict().items()}}
    _assert_identical(fresh, mine)
    before = trainer.gen_algo.policy.state_dict()
    assert not np.array_equal(fresh["g.action_nets.0.weight"].numpy(), before["action_nets.0.weight"].numpy())
