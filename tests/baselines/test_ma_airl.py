"""MAAIRL: per-agent discriminators (own log pi_k), per-agent rewards, per-agent critics and their GAE, persistence."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.logger import configure

from sb3_decairl.dec_airl.airl import reward_net_inputs
from sb3_decairl.baselines import MAAIRL
from sb3_decairl.baselines.ma_airl import PerAgentCriticPolicy, PerAgentCriticPPO, PerAgentRewardNets, PerAgentRolloutBuffer
from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.dec_ppo.dec_ppo import dec_ppo_policy_loss
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

SMALL = {"n_steps": 32, "batch_size": 128, "n_epochs": 2, "demo_batch_size": 128, "reward_hid_sizes": (16,),
         "policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}}


@pytest.fixture(scope="module")
def demos(onion_demos):
    return onion_demos(1000)


def small(demos, seed=0, **kwargs) -> MAAIRL:
    return MAAIRL(OnionSortingVecEnv(4, seed=seed), demos, seed=seed, **{**SMALL, **kwargs})


def test_the_model_is_ma_airls(demos):
    trainer = small(demos)
    assert isinstance(trainer.gen_algo, PerAgentCriticPPO)
    assert isinstance(trainer.gen_algo.policy, PerAgentCriticPolicy)
    assert trainer.gen_algo.policy.actor_obs == "global"
    assert isinstance(trainer.reward_net, PerAgentRewardNets) and len(trainer.reward_net.nets) == 2
    obs = th.as_tensor(demos.obs[:5])
    assert trainer.gen_algo.policy.predict_values(obs).shape == (5, 2)
    with pytest.raises(ValueError, match="global state"):
        small(demos, policy_kwargs={"actor_obs": "local"})


def test_each_discriminator_uses_its_agents_own_log_prob(demos):
    """logit_k = f_k(s, a, s', d) - log pi_k(a_k | s), column by column, under the demonstrations' masks."""
    trainer = small(demos)
    rows = slice(0, 64)
    batch = reward_net_inputs(trainer.agent_layout, trainer.device, demos.obs[rows], demos.acts[rows], demos.next_obs[rows], demos.terminals[rows])
    masks = trainer._expert_masks[rows]
    trainer.reward_net.eval()
    logits = trainer.discriminator_logits(*batch, action_masks=masks)
    dists = trainer.gen_algo.policy.agent_distributions(batch[0], action_masks=masks)
    for k, net in enumerate(trainer.reward_net.nets):
        expected = net(*batch) - dists[k].log_prob(batch[1][:, k])
        assert th.allclose(logits[:, k], expected, atol=1e-5)
    assert not th.allclose(logits[:, 0], logits[:, 1])


def test_rewards_are_per_agent_f_minus_own_log_pi(demos):
    trainer = small(demos, n_disc_updates_per_round=0)
    trainer.set_logger(configure(None, []))
    obs, acts, next_obs = demos.obs[:40], demos.acts[:40], demos.next_obs[:40]
    terminated = demos.terminals[:40]
    log_probs = np.random.default_rng(0).normal(size=(40, 2)).astype(np.float32)
    rewards = trainer.gen_algo.reward_fn(obs, acts, next_obs, terminated, terminated=terminated, agent_log_probs=log_probs)
    assert rewards.shape == (40, 2)
    trainer.reward_net.eval()
    with th.no_grad():
        f = trainer.reward_net(*reward_net_inputs(trainer.agent_layout, trainer.device, obs, acts, next_obs, terminated)).numpy()
    np.testing.assert_allclose(rewards, f - log_probs, atol=1e-5)


def test_per_agent_gae_by_hand():
    """Each agent's GAE uses its own reward and value: gamma 0.9, lambda 0.5, one env, three steps, no ends."""
    agent_layout = AgentLayout(["a", "b"], [spaces.Box(0, 1, (1,))] * 2, [spaces.Discrete(2)] * 2)
    buffer = PerAgentRolloutBuffer(3, spaces.Box(0, 1, (2,)), spaces.MultiDiscrete([2, 2]), "cpu", gae_lambda=0.5,
                                   gamma=0.9, n_envs=1, agent_layout=agent_layout)
    values = np.array([[1.0, 0.0], [2.0, 1.0], [0.5, 3.0]], dtype=np.float32)
    for t in range(3):
        buffer.add(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(1), np.array([t == 0]), th.as_tensor(values[t:t + 1]),
                   th.zeros(1), agent_log_probs=th.zeros(1, 2), next_obs=np.zeros((1, 2)), dones=np.zeros(1))
    rewards = np.array([[1.0, -1.0], [0.0, 2.0], [3.0, 0.5]], dtype=np.float32)
    buffer.finalize_rewards(rewards)
    last = np.array([[4.0, -2.0]], dtype=np.float32)
    buffer.compute_returns_and_advantage(th.as_tensor(last), np.zeros(1))
    for k in range(2):
        v = list(values[:, k]) + [last[0, k]]
        deltas = [rewards[t, k] + 0.9 * v[t + 1] - v[t] for t in range(3)]
        adv = [0.0, 0.0, deltas[2]]
        adv[1] = deltas[1] + 0.45 * adv[2]
        adv[0] = deltas[0] + 0.45 * adv[1]
        np.testing.assert_allclose(buffer.advantages[:, 0, k], adv, rtol=1e-6)
        np.testing.assert_allclose(buffer.returns[:, 0, k], np.array(adv) + values[:, k], rtol=1e-6)


def test_policy_loss_weights_each_ratio_by_its_own_advantage():
    advantages = th.tensor([[1.0, -2.0], [3.0, 0.0]])
    zero = th.zeros(2, 2)
    loss, ratio = dec_ppo_policy_loss(advantages, zero, zero, 0.2)
    assert th.equal(ratio, th.ones(2, 2))
    assert loss.item() == pytest.approx(-((1.0 + 3.0) / 2 + (-2.0 + 0.0) / 2))
    # ratio 1.5 for agent 0 only: clipped at 1.2 where its advantage is positive
    loss, _ = dec_ppo_policy_loss(advantages, th.tensor([[np.log(1.5), 0.0]] * 2), zero, 0.2)
    assert loss.item() == pytest.approx(-((1.2 * 1.0 + 1.2 * 3.0) / 2 + (-2.0 + 0.0) / 2), rel=1e-6)


def test_learns_under_masks_and_repeats_with_a_seed(demos):
    a = small(demos).learn(512)
    b = small(demos).learn(512)
    for (name, x), y in zip(a.gen_algo.policy.state_dict().items(), b.gen_algo.policy.state_dict().values()):
        assert th.equal(x, y), name
    for x, y in zip(a.reward_net.state_dict().values(), b.reward_net.state_dict().values()):
        assert th.equal(x, y)
    buffer = a.gen_algo.rollout_buffer
    assert buffer.has_masks
    masks = buffer.action_masks.reshape(-1, 12).astype(bool)
    acts = buffer.actions.reshape(-1, 2).astype(int)
    assert a.agent_layout.actions_allowed(masks, acts).all()
    assert buffer.advantages.shape[-1] == 2 and buffer.returns.shape[-1] == 2


def test_save_load_round_trip(demos, tmp_path):
    trainer = small(demos).learn(256)
    trainer.save(tmp_path / "ma_airl.zip")
    loaded = MAAIRL.load(tmp_path / "ma_airl.zip", env=OnionSortingVecEnv(4, seed=0), demos=demos)
    assert type(loaded) is MAAIRL and isinstance(loaded.gen_algo, PerAgentCriticPPO)
    np.testing.assert_array_equal(loaded.reward(demos.obs[:20], demos.acts[:20]), trainer.reward(demos.obs[:20], demos.acts[:20]))
    np.testing.assert_array_equal(loaded.predict(demos.obs[:20], deterministic=True)[0],
                                  trainer.predict(demos.obs[:20], deterministic=True)[0])
    loaded.learn(128, reset_num_timesteps=False)
    assert loaded.num_timesteps > trainer.num_timesteps


def test_trains_on_the_continuous_domain():
    from sb3_decairl.demos import JointDemos
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.envs.feeding import FeedingEnv
    from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

    venv = make_joint_vec_env(FeedingEnv, n_envs=2, seed=0)
    feeding = JointDemos.record(venv, FeedingScriptedExpert(venv.envs), n_pairs=200, seed=0)
    trainer = MAAIRL(venv, feeding, seed=0, n_steps=16, batch_size=32, n_epochs=1, demo_batch_size=32,
                     reward_hid_sizes=(16,), policy_kwargs={"net_arch": {"pi": [16], "vf": [16]}})
    before = {k: v.clone() for k, v in trainer.gen_algo.policy.state_dict().items()}
    trainer.learn(64)
    venv.close()
    assert trainer.num_timesteps == 64
    assert trainer.reward(feeding.obs[:3], feeding.acts[:3]).shape == (3, 2)
    assert any(not th.equal(before[k], v) for k, v in trainer.gen_algo.policy.state_dict().items())
