"""``DecAIRL(..., reward_negatives=...)``: the separate reward net takes its negatives from given transitions (a
random team's) in place of the rollouts'; the policies do not read that net, so they stay as they were."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th

from sb3_decairl import DecAIRL
from sb3_decairl.demos import JointDemos
from sb3_decairl.envs import OnionSortingVecEnv
from sb3_decairl.evaluation import RandomTeam
from sb3_decairl.tasks import record_onion_demos


@pytest.fixture(scope="module")
def demos() -> JointDemos:
    return record_onion_demos(n_pairs=600, seed=0)


@pytest.fixture(scope="module")
def random_team_transitions() -> JointDemos:
    env = OnionSortingVecEnv(4, seed=70)
    return JointDemos.record(env, RandomTeam(env, seed=70), n_pairs=400, seed=70)


def _trained(demos: JointDemos, negatives: JointDemos | None, **kwargs) -> DecAIRL:
    trainer = DecAIRL(OnionSortingVecEnv(4, seed=1), demos, seed=3, n_steps=64, batch_size=128, demo_batch_size=128,
                      reward_negatives=negatives, **kwargs)
    trainer.learn(512)
    return trainer


def test_the_negatives_change_the_learned_reward_and_not_the_policies(demos, random_team_transitions):
    plain, with_negatives = _trained(demos, None), _trained(demos, random_team_transitions)
    for a, b in zip(plain.gen_algo.policy.state_dict().values(), with_negatives.gen_algo.policy.state_dict().values()):
        assert th.equal(a, b)
    assert not all(th.equal(a, b) for a, b in zip(plain.reward_net.state_dict().values(),
                                                  with_negatives.reward_net.state_dict().values()))
    assert with_negatives.reward_negatives is random_team_transitions


def test_the_draws_from_the_negatives_are_reproducible(demos, random_team_transitions):
    first, second = _trained(demos, random_team_transitions), _trained(demos, random_team_transitions)
    np.testing.assert_array_equal(first.reward(demos.obs[:50], demos.acts[:50]),
                                  second.reward(demos.obs[:50], demos.acts[:50]))


def test_a_resumed_run_with_the_negatives_set_again_is_the_uninterrupted_one(demos, random_team_transitions, tmp_path):
    whole = DecAIRL(OnionSortingVecEnv(4, seed=1), demos, seed=3, n_steps=64, batch_size=128, demo_batch_size=128,
                    reward_negatives=random_team_transitions)
    whole.learn(256)
    whole.save(tmp_path / "half.zip")
    whole.learn(256, reset_num_timesteps=False)
    resumed = DecAIRL.load(tmp_path / "half.zip", env=OnionSortingVecEnv(4, seed=1), demos=demos)
    assert resumed.reward_negatives is None  # not saved
    resumed.reward_negatives = random_team_transitions
    resumed.learn(256, reset_num_timesteps=False)
    np.testing.assert_array_equal(whole.reward(demos.obs[:50], demos.acts[:50]),
                                  resumed.reward(demos.obs[:50], demos.acts[:50]))


def test_negatives_need_the_separate_reward_net_and_the_env_layout(demos, random_team_transitions):
    with pytest.raises(ValueError, match="separate_reward_net=False has none"):
        DecAIRL(OnionSortingVecEnv(2, seed=1), demos, separate_reward_net=False, reward_negatives=random_team_transitions)
    trainer = DecAIRL(OnionSortingVecEnv(2, seed=1), demos)
    other = JointDemos(random_team_transitions.obs[:, :-1], random_team_transitions.acts, random_team_transitions.obs[:, :-1],
                       random_team_transitions.dones, random_team_transitions.episode_index,
                       random_team_transitions.agent_layout.__class__(
                           ["a", "b"], random_team_transitions.agent_layout.obs_spaces,
                           random_team_transitions.agent_layout.action_spaces), validate=False)
    with pytest.raises(ValueError, match="reward_negatives do not match the env's agent layout"):
        trainer.reward_negatives = other
    with pytest.raises(TypeError, match="reward_negatives must be JointDemos"):
        trainer.reward_negatives = [1, 2]
