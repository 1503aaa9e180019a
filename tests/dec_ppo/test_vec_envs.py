"""DecPPO trains on every kind of VecEnv a user brings: subprocess workers and the batched onion env."""

import numpy as np
from stable_baselines3.common.vec_env import SubprocVecEnv

from sb3_decairl import DecPPO
from sb3_decairl.common.joint_env import make_joint_vec_env
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv


def test_dec_ppo_learns_on_subprocess_workers():
    venv = make_joint_vec_env("sb3_decairl/OnionSorting-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv,
                              vec_env_kwargs={"start_method": "spawn"})
    try:
        model = DecPPO("DecMlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, seed=0)
        before = [p.detach().clone() for p in model.policy.parameters()]
        model.learn(64)
        assert model.num_timesteps == 64
        assert any(not np.allclose(a.numpy(), b.detach().numpy()) for a, b in zip(before, model.policy.parameters()))
        buffer = model.rollout_buffer
        assert buffer.has_masks, "masks come through env_method from the workers"
        assert not buffer.action_masks.all(), "the workers' masks forbid some actions"
    finally:
        venv.close()


def test_masks_from_the_batched_onion_env_keep_actions_valid():
    venv = OnionSortingVecEnv(8, seed=0)
    model = DecPPO("DecMlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0)
    model.learn(512)
    assert not venv.last_invalid.any()
    masks = model.rollout_buffer.action_masks.reshape(-1, 12)
    actions = model.rollout_buffer.actions.reshape(-1, 2).astype(int)
    assert masks[np.arange(len(actions)), actions[:, 0]].all()
    assert masks[np.arange(len(actions)), 6 + actions[:, 1]].all()
