"""DecAIRL's ``uniform_negatives``: a share of each discriminator batch's rollout actions drawn uniformly under the
masks, and the logit's ``log pi`` the log-density of that mixture on every row."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_decairl import DecAIRL
from sb3_decairl.baselines import MAAIRL
from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.uniform_actions import uniform_joint_actions, uniform_log_density
from sb3_decairl.dec_airl.airl import mixture_log_density
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(600)


def _trainer(demos, cls=DecAIRL, **kwargs):
    return cls(OnionSortingVecEnv(n_envs=2, seed=0), demos, seed=0, n_steps=32, batch_size=32, bc_coef=0.0,
               demo_batch_size=64, **kwargs)


def test_the_mixture_density_is_the_log_of_the_weighted_sum():
    log_pi, log_u = th.tensor([-1.0, -30.0, 0.0]), th.tensor([-2.0, -2.0, -5.0])
    expected = np.log(0.7 * np.exp(log_pi.numpy()) + 0.3 * np.exp(log_u.numpy()))
    np.testing.assert_allclose(mixture_log_density(log_pi, log_u, 0.3).numpy(), expected, rtol=1e-6)
    assert mixture_log_density(log_pi, log_u, 0.0) is log_pi


def test_uniform_draws_keep_to_the_masks_and_their_density_counts_the_valid_actions():
    layout = AgentLayout(["a", "b"], [spaces.Box(-1, 1, (1,))] * 2, [spaces.Discrete(3), spaces.Discrete(2)])
    masks = np.array([[1, 0, 1, 1, 1], [0, 0, 1, 0, 1]], dtype=bool)
    draws = uniform_joint_actions(layout, masks, 2, 500, np.random.default_rng(0))
    assert set(draws[0, :, 0]) == {0, 2} and set(draws[0, :, 1]) == {0, 1}
    assert set(draws[1, :, 0]) == {2} and set(draws[1, :, 1]) == {1}
    np.testing.assert_allclose(uniform_log_density(layout, masks, 2), [-math.log(4), 0.0])
    box = AgentLayout(["a", "b"], [spaces.Box(-1, 1, (1,))] * 2, [spaces.Box(-1, 1, (2,)), spaces.Box(0, 0.5, (1,))])
    np.testing.assert_allclose(uniform_log_density(box, None, 3), [-math.log(4 * 0.5)] * 3)


def test_a_share_of_the_rollout_rows_get_uniform_actions_under_their_masks_and_every_row_the_mixture(demos):
    trainer = _trainer(demos, uniform_negatives=0.5)
    seen = {}
    batches = trainer._discriminator_batches

    def spy(rollout):
        seen["rollout"] = rollout
        seen["pairs"] = batches(rollout)
        expert = seen["pairs"][0][0]  # the policy of this round, before the generator's update
        seen["policy_log_pi"] = trainer._log_policy(expert.inputs[0], expert.inputs[1], expert.masks)
        return seen["pairs"]

    trainer._discriminator_batches = spy
    trainer.learn(64)
    expert, generated = seen["pairs"][0]
    assert generated.masks is not None and expert.masks is not None
    acts = generated.inputs[1].cpu().numpy()
    dims = trainer.agent_layout.action_dims
    offsets = np.cumsum([0, *dims[:-1]])
    assert np.all(generated.masks[np.arange(len(acts))[:, None], offsets + acts])  # every action valid
    rollout_acts = seen["rollout"].inputs[1].cpu().numpy()
    changed = ~np.any(np.all(acts[:, None, :] == rollout_acts[None, :, :], axis=-1), axis=1)
    assert changed.any()  # some rows took actions the rollout never took
    # the expert rows' log pi is the mixture of the current policy's and the uniform density under their masks
    policy_log_pi = seen["policy_log_pi"]
    log_u = th.as_tensor(uniform_log_density(trainer.agent_layout, expert.masks, len(expert)), dtype=th.float32)
    np.testing.assert_allclose(expert.log_pi.numpy(), mixture_log_density(policy_log_pi, log_u, 0.5).numpy(), rtol=1e-5)


def test_the_option_is_saved_and_off_by_default(demos, tmp_path):
    trainer = _trainer(demos, uniform_negatives=0.25).learn(64)
    trainer.save(tmp_path / "m.zip")
    assert DecAIRL.load(tmp_path / "m.zip").uniform_negatives == 0.25
    assert _trainer(demos).uniform_negatives == 0.0


@pytest.mark.parametrize("value, error", [(1.0, ValueError), (-0.1, ValueError), ("0.5", TypeError)])
def test_a_share_outside_0_to_1_is_refused(demos, value, error):
    with pytest.raises(error, match="uniform_negatives"):
        _trainer(demos, uniform_negatives=value)


def test_ma_airl_refuses_it(demos):
    with pytest.raises(ValueError, match="MAAIRL takes no uniform_negatives"):
        _trainer(demos, cls=MAAIRL, uniform_negatives=0.5)
