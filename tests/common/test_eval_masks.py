"""Evaluation with the env's action masks on the Python path (docs/guides/masks_and_evaluation.md): the package's
``evaluate_team``, sb3-contrib's ``evaluate_policy(..., use_masking=True)`` and ``MaskableEvalCallback``, and SB3's own
``EvalCallback`` passed to ``learn``, which evaluates with the masks where the env has them."""

from __future__ import annotations

import numpy as np
import pytest
from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback
from sb3_contrib.common.maskable.evaluation import evaluate_policy as maskable_evaluate_policy
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_decairl import DecAIRL, DecPPO
from sb3_decairl.baselines import BC
from sb3_decairl.evaluation import evaluate_team
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(3000)


@pytest.fixture(scope="module")
def cloned_team(demos):
    """A team that acts as the expert on the line (behaviour cloning of 3,000 expert pairs)."""
    return BC(OnionSortingVecEnv(n_envs=4, seed=0), demos, seed=0).learn(30_000)


def test_masked_evaluation_tools_score_the_team_as_the_env_does(cloned_team):
    expert_like, _ = maskable_evaluate_policy(cloned_team, OnionSortingVecEnv(n_envs=4, seed=1), n_eval_episodes=8,
                                              use_masking=True)
    team = evaluate_team(OnionSortingVecEnv(n_envs=4, seed=1), cloned_team, n_episodes=8, seed=1, use_action_masks=True)
    assert expert_like > 80 and team["mean_reward"] > 80
    # without the masks an action the state forbids ends the episode: SB3's evaluate_policy cannot score the team
    unmasked, _ = evaluate_policy(cloned_team, OnionSortingVecEnv(n_envs=4, seed=1), n_eval_episodes=8)
    assert unmasked < 10


@pytest.mark.parametrize("kind", ["dec_airl", "dec_ppo"])
def test_sb3s_eval_callback_in_learn_evaluates_with_the_masks(kind, demos, tmp_path):
    if kind == "dec_airl":
        model = DecAIRL(OnionSortingVecEnv(n_envs=4, seed=0), demos, seed=0, n_steps=64)
    else:
        model = DecPPO("DecMlpPolicy", OnionSortingVecEnv(n_envs=4, seed=0), n_steps=64, batch_size=64, seed=0)
    plain = EvalCallback(OnionSortingVecEnv(n_envs=4, seed=2), eval_freq=64, n_eval_episodes=4, verbose=0,
                         log_path=str(tmp_path / "plain"))
    maskable = MaskableEvalCallback(OnionSortingVecEnv(n_envs=4, seed=2), eval_freq=64, n_eval_episodes=4, verbose=0,
                                    log_path=str(tmp_path / "maskable"))
    model.learn(256, callback=[plain, maskable])
    # an untrained team without masks ends its episodes in 1-2 steps; with them it runs on the line
    assert np.mean(plain.evaluations_length[-1]) > 20
    np.testing.assert_array_equal(plain.evaluations_length, maskable.evaluations_length)
    np.testing.assert_array_equal(plain.evaluations_results, maskable.evaluations_results)


def test_eval_callback_on_an_env_without_masks_is_left_alone(tmp_path):
    pytest.importorskip("pybullet")
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.envs.feeding import FeedingEnv

    env = make_joint_vec_env(FeedingEnv, n_envs=1, seed=0)
    model = DecPPO("DecMlpPolicy", env, n_steps=16, batch_size=16, seed=0)
    callback = EvalCallback(make_joint_vec_env(FeedingEnv, n_envs=1, seed=1), eval_freq=16, n_eval_episodes=1)
    model.learn(16, callback=callback)
    assert callback.model is model
