"""DecAIRL's options for adversarial fine-tuning after a BC warm start, part of the trainer and its file:
observation normalization (frozen to the demonstrations), standardized generator rewards, an actor warm-up."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.vec_env import VecNormalize

from sb3_decairl import DecAIRL
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(600)


def _trainer(demos, **kwargs):
    return DecAIRL(OnionSortingVecEnv(n_envs=2, seed=0), demos, seed=0, n_steps=32, batch_size=32, **kwargs)


def test_normalized_observations_frozen_to_the_demonstrations(demos, tmp_path):
    trainer = _trainer(demos, normalize_obs=True, freeze_obs_stats=True).learn(128)
    vec_normalize = trainer.gen_algo.get_vec_normalize_env()
    assert isinstance(vec_normalize, VecNormalize) and not vec_normalize.training
    np.testing.assert_allclose(vec_normalize.obs_rms.mean, demos.obs.mean(axis=0), atol=2e-3)  # demos, not rollouts
    trainer.save(tmp_path / "m.zip")
    resumed = DecAIRL.load(tmp_path / "m.zip", env=OnionSortingVecEnv(n_envs=2, seed=1), demos=demos)
    again = resumed.gen_algo.get_vec_normalize_env()
    assert not again.training and resumed.freeze_obs_stats
    np.testing.assert_array_equal(again.obs_rms.mean, vec_normalize.obs_rms.mean)
    with pytest.raises(TypeError, match="normalize_obs applies when DecAIRL builds the generator"):
        DecAIRL(None, demos, gen_algo=trainer.gen_algo, normalize_obs=True)


def test_standardized_generator_rewards_are_kept_in_the_file(demos, tmp_path):
    trainer = _trainer(demos, normalize_gen_reward=True)
    seen = []
    standardized = trainer._standardized

    def spy(rewards):
        out = standardized(rewards)
        seen.append(out.cpu().numpy())
        return out

    trainer._standardized = spy
    trainer.learn(256)
    rewards = np.concatenate(seen)
    assert abs(rewards.mean()) < 0.5 and 0.3 < rewards.std() < 2.0 and np.abs(rewards).max() <= 10.0
    trainer.save(tmp_path / "m.zip")
    loaded = DecAIRL.load(tmp_path / "m.zip")
    assert loaded.normalize_gen_reward and loaded._gen_reward_rms.count == trainer._gen_reward_rms.count


def test_the_actors_stay_fixed_during_the_warm_up_and_learn_after(demos, tmp_path):
    trainer = _trainer(demos, bc_epochs=1, actor_warmup_steps=128, warmup_learning_rate=1e-3)
    trainer.pretrain_bc()
    actors = [p.detach().clone() for p in trainer.actor_parameters()]
    critic = trainer.gen_algo.policy.value_net.weight.detach().clone()
    trainer.learn(128)
    assert all(th.equal(a, p) for a, p in zip(actors, trainer.actor_parameters()))
    assert not th.equal(critic, trainer.gen_algo.policy.value_net.weight)
    assert all(p.requires_grad for p in trainer.actor_parameters())  # released at the end of learn
    trainer.save(tmp_path / "m.zip")
    resumed = DecAIRL.load(tmp_path / "m.zip", env=OnionSortingVecEnv(n_envs=2, seed=1), demos=demos)
    assert resumed.actor_warmup_steps == 128 and resumed.warmup_learning_rate == 1e-3
    resumed.learn(128, reset_num_timesteps=False)  # past the warm-up: the actors learn
    assert not all(th.equal(a, p) for a, p in zip(actors, resumed.actor_parameters()))


def test_an_eval_callback_on_a_raw_env_evaluates_under_the_trainers_normalization(demos, tmp_path):
    from stable_baselines3.common.callbacks import EvalCallback

    trainer = _trainer(demos, normalize_obs=True)
    callback = EvalCallback(OnionSortingVecEnv(n_envs=2, seed=3), eval_freq=16, n_eval_episodes=2, verbose=0,
                            log_path=str(tmp_path))
    trainer.learn(96, callback=callback)  # SB3 stops on differing wrappers without the eval env's own VecNormalize
    assert isinstance(callback.eval_env, VecNormalize) and not callback.eval_env.training
    np.testing.assert_array_equal(callback.eval_env.obs_rms.mean, trainer.gen_algo.get_vec_normalize_env().obs_rms.mean)
    assert len(callback.evaluations_results) >= 2
