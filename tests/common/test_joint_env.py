"""JointEnv and make_joint_vec_env (docs/design.md, 4.1)."""

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.utils.env import ParallelEnv
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.joint_env import JointEnv, make_joint_vec_env
from sb3_decairl.envs.onion.env import OnionSortingEnv


class TwoAgentEnv(ParallelEnv):
    """A tiny two-agent env with configurable action spaces and per-agent rewards."""

    metadata = {"name": "two_agent_test"}

    def __init__(self, action_spaces=None, rewards=(1.0, 1.0), episode_length=3):
        self.possible_agents = ["a", "b"]
        self.agents = []
        self._action_spaces = action_spaces or {"a": spaces.Discrete(2), "b": spaces.Discrete(3)}
        self._rewards = rewards
        self._length = episode_length
        self._t = 0

    def observation_space(self, agent):
        return spaces.Box(-1.0, 1.0, (2,) if agent == "a" else (3,), np.float32)

    def action_space(self, agent):
        return self._action_spaces[agent]

    def _obs(self):
        return {a: np.full(self.observation_space(a).shape, self._t / 10, np.float32) for a in self.possible_agents}

    def reset(self, seed=None, options=None):
        self.agents = list(self.possible_agents)
        self._t = 0
        return self._obs(), {a: {"t": 0} for a in self.agents}

    def step(self, actions):
        self._t += 1
        done = self._t >= self._length
        infos = {a: {"t": self._t, "action": actions[a]} for a in self.agents}
        out = (
            self._obs(),
            dict(zip(self.possible_agents, self._rewards)),
            {a: done for a in self.possible_agents},
            {a: False for a in self.possible_agents},
            infos,
        )
        if done:
            self.agents = []
        return out


def test_layout_and_spaces():
    env = JointEnv(TwoAgentEnv())
    agent_layout = env.agent_layout
    assert isinstance(agent_layout, AgentLayout) and agent_layout.agents == ["a", "b"]
    assert agent_layout.obs_dims == [2, 3] and env.observation_space.shape == (5,)
    assert isinstance(env.action_space, spaces.MultiDiscrete) and list(env.action_space.nvec) == [2, 3]
    box = JointEnv(TwoAgentEnv({"a": spaces.Box(-1, 1, (2,)), "b": spaces.Box(-1, 1, (1,))}))
    assert isinstance(box.action_space, spaces.Box) and box.action_space.shape == (3,)


def test_step_infos_and_end():
    env = JointEnv(TwoAgentEnv())
    obs, info = env.reset(seed=0)
    assert obs.shape == (5,) and obs.dtype == np.float32 and info["agents"]["b"]["t"] == 0
    for t in range(3):
        obs, reward, terminated, truncated, info = env.step(np.array([1, 2]))
    assert terminated and not truncated and reward == 1.0
    assert info["agents"]["a"] == {"t": 3, "action": 1} and info["agents"]["b"]["action"] == 2
    with pytest.raises(ValueError, match="shape"):
        env.step(np.array([1, 2, 0]))


def test_mixed_action_spaces_raise():
    with pytest.raises(TypeError, match=r"'a': 'Discrete', 'b': 'Box'.*not supported.*one-hot"):
        JointEnv(TwoAgentEnv({"a": spaces.Discrete(2), "b": spaces.Box(-1, 1, (1,))}))
    with pytest.raises(TypeError, match="ParallelEnv"):
        JointEnv(object())


def test_differing_rewards_need_a_reduction():
    env = JointEnv(TwoAgentEnv(rewards=(1.0, 3.0)))
    env.reset()
    with pytest.raises(ValueError, match="reward_reduction"):
        env.step(np.array([0, 0]))
    for reduction, expected in [("mean", 2.0), ("sum", 4.0), ("first", 1.0), (lambda r: r["b"] * 10, 30.0)]:
        env = JointEnv(TwoAgentEnv(rewards=(1.0, 3.0)), reward_reduction=reduction)
        env.reset()
        assert env.step(np.array([0, 0]))[1] == expected
    with pytest.raises(ValueError, match="reward_reduction"):
        JointEnv(TwoAgentEnv(), reward_reduction="max")


def test_action_masks():
    env = JointEnv(OnionSortingEnv())
    env.reset(seed=0)
    masks = env.action_masks()
    assert masks.shape == (12,) and masks.dtype == bool and masks[0] and masks[6]
    assert np.array_equal(masks[:6], env.parallel_env.action_mask("robot"))
    plain = JointEnv(TwoAgentEnv())
    plain.reset()
    assert plain.action_masks().all() and plain.action_masks().shape == (5,)
    with pytest.raises(AttributeError):
        JointEnv(TwoAgentEnv({"a": spaces.Box(-1, 1, (2,)), "b": spaces.Box(-1, 1, (1,))})).action_masks()


@pytest.mark.parametrize("vec_env_cls", [DummyVecEnv, SubprocVecEnv])
def test_make_joint_vec_env(vec_env_cls):
    kwargs = {"start_method": "fork"} if vec_env_cls is SubprocVecEnv else None
    venv = make_joint_vec_env(OnionSortingEnv, n_envs=2, seed=0, vec_env_cls=vec_env_cls, vec_env_kwargs=kwargs)
    try:
        obs = venv.reset()
        assert obs.shape == (2, 26)
        masks = np.stack(venv.env_method("action_masks"))
        assert masks.shape == (2, 12)
        obs, rewards, dones, infos = venv.step(np.zeros((2, 2), dtype=np.int64))
        assert rewards.shape == (2,) and "agents" in infos[0]
        assert venv.get_attr("agent_layout")[0].agents == ["robot", "human"]
    finally:
        venv.close()


def test_make_joint_vec_env_from_id_and_errors():
    venv = make_joint_vec_env("sb3_decairl/OnionSorting-v0", n_envs=2, seed=1, env_kwargs={"max_steps": 3})
    venv.reset()
    for _ in range(3):
        _, _, dones, infos = venv.step(np.zeros((2, 2), dtype=np.int64))
    assert dones.all() and all("episode" in info for info in infos)
    with pytest.raises(ValueError, match="n_envs"):
        make_joint_vec_env(OnionSortingEnv, n_envs=0)


@pytest.mark.parametrize("render_mode", ["ansi", "rgb_array"])
def test_render_modes(render_mode):
    env = JointEnv(OnionSortingEnv(render_mode=render_mode))
    assert env.render_mode == render_mode
    env.reset(seed=0)
    out = env.render()
    if render_mode == "ansi":
        assert isinstance(out, str)
    else:
        assert out.dtype == np.uint8 and out.shape[-1] == 3


def test_registered_id_works_in_subprocess_workers():
    """Workers started by forkserver/spawn must know the package's ids (they import sb3_decairl)."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from sb3_decairl.common.joint_env import make_joint_vec_env

    venv = make_joint_vec_env(
        "sb3_decairl/OnionSorting-v0", n_envs=2, seed=0, vec_env_cls=SubprocVecEnv,
        vec_env_kwargs={"start_method": "spawn"},
    )
    try:
        obs = venv.reset()
        assert obs.shape == (2, 26)
        assert venv.get_attr("agent_layout")[0].agents == ["robot", "human"]
    finally:
        venv.close()
