"""DecPPO: the per-agent loss, the reward hook, equivalence with SB3 PPO for one agent, save/load, Box agents."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from pettingzoo.utils.env import ParallelEnv
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from sb3_decairl.common.joint_env import JointEnv, make_joint_vec_env
from sb3_decairl.dec_ppo import DecPPO, LocalPolicy
from sb3_decairl.dec_ppo.dec_ppo import dec_ppo_policy_loss

SMALL = dict(n_steps=32, batch_size=32, n_epochs=2, policy_kwargs=dict(net_arch=dict(pi=[16], vf=[16])))


class OneAgentCartPole(ParallelEnv):
    """CartPole as a one-agent Dec-MDP."""

    metadata = {"name": "one_agent_cartpole"}
    possible_agents = ["pole"]

    def __init__(self) -> None:
        self.env = gym.make("CartPole-v1")
        self.agents: list[str] = []

    def observation_space(self, agent):
        return self.env.observation_space

    def action_space(self, agent):
        return self.env.action_space

    def reset(self, seed=None, options=None):
        obs, info = self.env.reset(seed=seed)
        self.agents = ["pole"]
        return {"pole": obs}, {"pole": info}

    def step(self, actions):
        obs, reward, terminated, truncated, info = self.env.step(int(actions["pole"]))
        if terminated or truncated:
            self.agents = []
        return {"pole": obs}, {"pole": reward}, {"pole": terminated}, {"pole": truncated}, {"pole": info}


class CounterEnv(ParallelEnv):
    """Deterministic two-agent env: obs a = [t], obs b = [10 + t], reward 1, truncated after ``horizon`` steps.

    Agent ``a`` may not take action 1 (its mask forbids it).
    """

    metadata = {"name": "counter"}
    possible_agents = ["a", "b"]

    def __init__(self, horizon: int = 3) -> None:
        self.horizon = horizon
        self.t = 0
        self.agents: list[str] = []

    def observation_space(self, agent):
        return spaces.Box(-100, 100, (1,), dtype=np.float32)

    def action_space(self, agent):
        return spaces.Discrete(2)

    def action_mask(self, agent):
        return np.array([True, agent != "a"])

    def _obs(self):
        return {"a": np.array([self.t], dtype=np.float32), "b": np.array([10 + self.t], dtype=np.float32)}

    def reset(self, seed=None, options=None):
        self.t = 0
        self.agents = list(self.possible_agents)
        return self._obs(), {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        truncated = self.t >= self.horizon
        if truncated:
            self.agents = []
        done = {a: truncated for a in self.possible_agents}
        return self._obs(), {a: 1.0 for a in self.possible_agents}, {a: False for a in done}, done, {a: {} for a in done}


class ReachEnv(ParallelEnv):
    """Continuous toy: each agent moves its point towards 0; common reward -|x|^2."""

    metadata = {"name": "reach"}
    possible_agents = ["arm", "head"]
    dims = {"arm": 2, "head": 1}

    def __init__(self) -> None:
        self.rng = np.random.default_rng(0)
        self.agents: list[str] = []
        self.t = 0

    def observation_space(self, agent):
        return spaces.Box(-5, 5, (self.dims[agent],), dtype=np.float32)

    def action_space(self, agent):
        return spaces.Box(-1, 1, (self.dims[agent],), dtype=np.float32)

    def reset(self, seed=None, options=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.x = {a: self.rng.uniform(-2, 2, self.dims[a]).astype(np.float32) for a in self.possible_agents}
        self.agents = list(self.possible_agents)
        self.t = 0
        return dict(self.x), {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        for a in self.possible_agents:
            self.x[a] = np.clip(self.x[a] + 0.2 * actions[a], -5, 5).astype(np.float32)
        reward = -float(sum(np.sum(x**2) for x in self.x.values()))
        done = self.t >= 20
        if done:
            self.agents = []
        return (
            dict(self.x),
            {a: reward for a in self.possible_agents},
            {a: False for a in self.possible_agents},
            {a: done for a in self.possible_agents},
            {a: {} for a in self.possible_agents},
        )


def params(model) -> list[th.Tensor]:
    return [p.detach().clone() for p in model.policy.parameters()]


# ---------------------------------------------------------------------- loss
def test_per_agent_clipping_differs_from_joint_clipping():
    advantages = th.tensor([1.0, -1.0, 2.0])
    old = th.zeros(3, 2)
    # agent 0's ratio rises beyond 1 + eps while agent 1's falls: the joint ratio stays inside the clip range
    log_probs = th.log(th.tensor([[1.5, 0.7], [0.6, 1.6], [1.1, 0.95]])).requires_grad_(True)
    eps = 0.2
    loss, ratio = dec_ppo_policy_loss(advantages, log_probs, old, eps)
    r = ratio.detach()
    expected = 0.0
    for i in range(2):
        expected -= th.min(advantages * r[:, i], advantages * r[:, i].clamp(1 - eps, 1 + eps)).mean()
    assert th.allclose(loss, expected)
    joint = th.exp(log_probs.sum(1) - old.sum(1))
    joint_loss = -th.min(advantages * joint, advantages * joint.clamp(1 - eps, 1 + eps)).mean()
    assert not th.allclose(loss, joint_loss)
    (grad,) = th.autograd.grad(loss, log_probs, retain_graph=True)
    (joint_grad,) = th.autograd.grad(joint_loss, log_probs)
    # sample 0: agent 0 is clipped (ratio 1.5, A > 0) so it gets no gradient, agent 1 does
    assert grad[0, 0] == 0 and grad[0, 1] != 0
    assert not th.allclose(grad, joint_grad)


# ---------------------------------------------------------------------- equivalence with SB3 PPO
def _one_agent(cls, policy):
    env = make_joint_vec_env(OneAgentCartPole, n_envs=2, seed=0)
    model = cls(policy, env, n_steps=64, batch_size=32, n_epochs=2, seed=3, policy_kwargs=dict(net_arch=[32, 32]))
    model.learn(256)
    return model


def test_one_agent_dec_ppo_equals_sb3_ppo():
    dec = _one_agent(DecPPO, "DecMlpPolicy")
    sb3 = _one_agent(PPO, "MlpPolicy")
    for a, b in zip(params(dec), params(sb3), strict=True):
        assert a.shape == b.shape
        assert th.equal(a, b)


def test_seeded_runs_repeat():
    def run():
        env = make_joint_vec_env(CounterEnv, n_envs=2, seed=1)
        model = DecPPO("DecMlpPolicy", env, seed=5, **SMALL)
        model.learn(128)
        return params(model)

    for a, b in zip(run(), run()):
        assert th.equal(a, b)


# ---------------------------------------------------------------------- reward hook
def _collect(model, n_steps):
    _, callback = model._setup_learn(n_steps * model.n_envs, callback=None)
    assert model.collect_rollouts(model.env, callback, model.rollout_buffer, n_steps)
    return model.rollout_buffer


def test_reward_hook_relabels_before_bootstrap_and_gae():
    calls = []

    def reward_fn(obs, actions, next_obs, dones):
        calls.append((obs.copy(), actions.copy(), next_obs.copy(), dones.copy()))
        return np.array([0.5, -1.0, 2.0, 3.0])

    env = DummyVecEnv([lambda: JointEnv(CounterEnv(horizon=3))])
    model = DecPPO("DecMlpPolicy", env, n_steps=4, batch_size=4, gamma=0.9, gae_lambda=0.8, seed=0, reward_fn=reward_fn)
    buf = _collect(model, 4)
    assert len(calls) == 1
    obs, actions, next_obs, dones = calls[0]
    assert obs.dtype == np.float32 and actions.dtype == np.int64 and dones.dtype == bool
    np.testing.assert_array_equal(obs, [[0, 10], [1, 11], [2, 12], [0, 10]])
    np.testing.assert_array_equal(next_obs, [[1, 11], [2, 12], [3, 13], [1, 11]])  # true terminal obs at step 2
    np.testing.assert_array_equal(dones, [False, False, True, False])
    assert actions.shape == (4, 2) and np.all(actions[:, 0] == 0)  # agent a's action 1 is masked
    assert buf.has_masks

    policy = model.policy
    with th.no_grad():
        v_terminal = policy.predict_values(th.tensor([[3.0, 13.0]])).item()
        v_last = policy.predict_values(th.tensor([[1.0, 11.0]])).item()
        values = policy.predict_values(th.tensor(obs)).flatten().numpy()
    rewards = np.array([0.5, -1.0, 2.0 + 0.9 * v_terminal, 3.0], dtype=np.float32)
    np.testing.assert_allclose(buf.rewards.flatten(), rewards, rtol=1e-6)
    np.testing.assert_allclose(buf.bootstraps.flatten(), [0, 0, 0.9 * v_terminal, 0], rtol=1e-6)
    np.testing.assert_allclose(buf.true_rewards.flatten(), np.ones(4))
    np.testing.assert_allclose(model.last_rollout_true_rewards, np.ones(4))

    # GAE by hand: episode ends after step 2 (no bootstrap through it), last step bootstraps on V(s_4)
    gamma, lam = 0.9, 0.8
    next_values = [values[1], values[2], 0.0, v_last]
    nonterminal = [1, 1, 0, 1]
    adv = np.zeros(4)
    last = 0.0
    for t in reversed(range(4)):
        delta = rewards[t] + gamma * next_values[t] * nonterminal[t] - values[t]
        last = delta + gamma * lam * nonterminal[t] * last
        adv[t] = last
    np.testing.assert_allclose(buf.advantages.flatten(), adv, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(buf.returns.flatten(), adv + values, rtol=1e-5, atol=1e-6)


def test_without_hook_rewards_are_env_rewards_plus_bootstrap():
    env = DummyVecEnv([lambda: JointEnv(CounterEnv(horizon=3))])
    model = DecPPO("DecMlpPolicy", env, n_steps=4, batch_size=4, gamma=0.9, seed=0)
    buf = _collect(model, 4)
    np.testing.assert_allclose(buf.rewards, buf.env_rewards + buf.bootstraps)
    assert buf.bootstraps[2, 0] != 0 and np.count_nonzero(buf.bootstraps) == 1


def test_reward_hook_sees_raw_obs_under_vec_normalize():
    seen = {}

    def reward_fn(obs, actions, next_obs, dones):
        seen.update(obs=obs.copy(), next_obs=next_obs.copy())
        return np.zeros(len(obs))

    env = VecNormalize(DummyVecEnv([lambda: JointEnv(CounterEnv(horizon=3))] * 2), norm_reward=True)
    model = DecPPO("DecMlpPolicy", env, n_steps=4, batch_size=8, seed=0, reward_fn=reward_fn)
    buf = _collect(model, 4)
    raw = np.array([[0, 10], [1, 11], [2, 12], [0, 10]], dtype=np.float32)
    np.testing.assert_allclose(seen["obs"], np.repeat(raw, 2, axis=0), atol=1e-4)
    raw_next = np.array([[1, 11], [2, 12], [3, 13], [1, 11]], dtype=np.float32)
    np.testing.assert_allclose(seen["next_obs"], np.repeat(raw_next, 2, axis=0), atol=1e-4)
    assert not np.allclose(buf.observations, buf.raw_observations)  # the policy learns on normalized obs
    np.testing.assert_allclose(buf.true_rewards, 1.0)  # the true env reward, not VecNormalize's
    np.testing.assert_allclose(buf.rewards, buf.bootstraps)  # the hook's zeros replaced the env reward


def test_reward_hook_attribute_and_bad_output():
    env = DummyVecEnv([lambda: JointEnv(CounterEnv())])
    model = DecPPO("DecMlpPolicy", env, n_steps=4, batch_size=4, seed=0)
    model.reward_fn = lambda obs, acts, next_obs, dones: np.zeros(3)
    with pytest.raises(ValueError, match="reward_fn must return 4 rewards"):
        model.learn(4)
    model.reward_fn = lambda obs, acts, next_obs, dones: th.full((len(obs),), 2.0)
    model.learn(8)


# ---------------------------------------------------------------------- save / load, deployment
def test_save_load_keeps_layout_and_predictions(tmp_path):
    env = make_joint_vec_env(CounterEnv, n_envs=2, seed=0)
    model = DecPPO("DecMlpPolicy", env, seed=0, policy_kwargs=dict(net_arch=[8], actor_obs="local"), n_steps=16, batch_size=16)
    model.learn(32)
    model.reward_fn = lambda *args: np.zeros(len(args[0]))
    model.save(tmp_path / "model.zip")
    loaded = DecPPO.load(tmp_path / "model.zip")
    assert loaded.agent_layout == model.agent_layout and loaded.reward_fn is None
    obs = np.random.default_rng(0).uniform(0, 5, (10, 2)).astype(np.float32)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    local = loaded.agent_policy("b")
    assert isinstance(local, LocalPolicy)
    joint, _ = loaded.predict(obs, deterministic=True)
    np.testing.assert_array_equal(local.predict(obs[:, 1:], deterministic=True)[0], joint[:, 1])
    assert list(loaded.policies) == ["a", "b"] and [p.agent for p in loaded.policies.values()] == ["a", "b"]
    masks = np.tile([True, False, True, True], (10, 1))
    assert np.all(loaded.predict(obs, deterministic=True, action_masks=masks)[0][:, 0] == 0)
    loaded.set_env(env)
    loaded.learn(32)


def test_model_with_per_agent_actors_loads(tmp_path):
    """A model saved with per-agent actor weights (group_actors=False, or saved before grouped actors existed)
    loads with its layout and optimizer state, whatever the default."""
    env = make_joint_vec_env(CounterEnv, n_envs=2, seed=0)
    model = DecPPO("DecMlpPolicy", env, seed=0, policy_kwargs=dict(net_arch=[8], group_actors=False), n_steps=16, batch_size=16)
    model.learn(32)
    del model.policy_kwargs["group_actors"]  # as saved by a version without the option
    model.save(tmp_path / "model.zip")
    loaded = DecPPO.load(tmp_path / "model.zip", env=env)
    assert not loaded.policy.group_actors
    obs = np.random.default_rng(0).uniform(0, 5, (10, 2)).astype(np.float32)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    loaded.learn(32)
    grouped = DecPPO("DecMlpPolicy", env, seed=0, policy_kwargs=dict(net_arch=[8]), n_steps=16, batch_size=16)
    assert grouped.policy.group_actors


def test_env_without_layout_raises():
    env = DummyVecEnv([lambda: gym.make("CartPole-v1")])
    with pytest.raises(ValueError, match="agent_layout"):
        DecPPO("DecMlpPolicy", env)


# ---------------------------------------------------------------------- Box agents, callbacks
@pytest.mark.parametrize("kwargs", [{}, {"use_sde": True, "sde_sample_freq": 4}, {"use_sde": True, "policy_kwargs": dict(squash_output=True)}])
def test_box_agents_run(kwargs, tmp_path):
    env = make_joint_vec_env(ReachEnv, n_envs=2, seed=0)
    options = {**SMALL, **kwargs}
    model = DecPPO("DecMlpPolicy", env, seed=0, tensorboard_log=None, **options)
    model.learn(96)
    buf = model.rollout_buffer
    low, high = env.action_space.low, env.action_space.high
    assert np.all(buf.env_actions >= low) and np.all(buf.env_actions <= high)
    assert model.logger.name_to_value["train/std"] > 0
    assert "train/arm/approx_kl" in model.logger.name_to_value
    acts, _ = model.predict(env.reset(), deterministic=True)
    assert acts.shape == (2, 3) and acts.dtype == np.float32


def test_eval_and_checkpoint_callbacks_with_progress_bar(tmp_path):
    pytest.importorskip("tqdm")
    pytest.importorskip("rich")
    env = make_joint_vec_env(CounterEnv, n_envs=2, seed=0)
    eval_env = make_joint_vec_env(CounterEnv, n_envs=1, seed=10)
    callbacks = [
        EvalCallback(eval_env, eval_freq=16, n_eval_episodes=2, verbose=0),
        CheckpointCallback(save_freq=16, save_path=str(tmp_path), name_prefix="dec"),
    ]
    model = DecPPO("DecMlpPolicy", env, seed=0, **SMALL)
    model.learn(64, callback=callbacks, progress_bar=True)
    assert list(tmp_path.glob("dec_*_steps.zip"))
    mean, _ = evaluate_policy(model, eval_env, n_eval_episodes=2)
    assert mean == pytest.approx(3.0)


def test_tensorboard_logging(tmp_path):
    pytest.importorskip("tensorboard")
    env = make_joint_vec_env(CounterEnv, n_envs=2, seed=0)
    model = DecPPO("DecMlpPolicy", env, seed=0, tensorboard_log=str(tmp_path), **SMALL)
    model.learn(64)
    assert list(tmp_path.rglob("events.out.tfevents.*"))


# ---------------------------------------------------------------------- learning (slow)
@pytest.mark.slow
def test_one_agent_cartpole_learns_like_ppo():
    results = {}
    for cls, policy in ((DecPPO, "DecMlpPolicy"), (PPO, "MlpPolicy")):
        env = make_joint_vec_env(OneAgentCartPole, n_envs=8, seed=0)
        model = cls(policy, env, n_steps=32, batch_size=256, n_epochs=20, gae_lambda=0.8, gamma=0.98,
                    ent_coef=0.0, learning_rate=1e-3, clip_range=0.2, seed=0)
        model.learn(100_000)
        eval_env = make_joint_vec_env(OneAgentCartPole, n_envs=1, seed=100)
        results[cls.__name__], _ = evaluate_policy(model, eval_env, n_eval_episodes=10)
    assert results["DecPPO"] > 400 and results["PPO"] > 400


def test_save_is_atomic_and_keeps_the_previous_file_on_failure(tmp_path, monkeypatch):
    env = make_joint_vec_env(CounterEnv, n_envs=2, seed=1)
    model = DecPPO("DecMlpPolicy", env, seed=5, **SMALL)
    model.save(tmp_path / "model")
    path = tmp_path / "model.zip"
    assert path.exists(), "a path without suffix gets .zip, as in SB3"
    before = path.read_bytes()
    model.learn(128)

    def broken_write(*args, **kwargs):
        raise OSError("disk full")

    import stable_baselines3.common.save_util as save_util

    monkeypatch.setattr(save_util.zipfile.ZipFile, "writestr", broken_write)
    with pytest.raises(OSError, match="disk full"):
        model.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before, "the previous model is untouched"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model.zip"], "no temporary file is left behind"
    DecPPO.load(path)
    model.save(path)
    assert path.read_bytes() != before
