"""JointDemos: recording, files, conversions, validation, subsampling and corruption."""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pettingzoo.utils.env import ParallelEnv

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common import compat
from sb3_decairl.demos.corruption import corrupt_demos
from sb3_decairl.demos.joint_demos import FORMAT_NAME, JointDemos, Trajectory
from sb3_decairl.common.joint_env import JointEnv, make_joint_vec_env


# ---------------------------------------------------------------------- toy Dec-MDPs
class ToyDiscreteEnv(ParallelEnv):
    """Two Discrete agents; obs = [u (random at reset), t, own last action]; reward = #agents playing 1.

    Truncated after ``max_steps``; terminated when both agents play 2.
    """

    metadata = {"name": "toy_discrete_v0"}

    def __init__(self, max_steps: int = 5, n_actions: int = 3) -> None:
        self.possible_agents = ["a", "b"]
        self.max_steps = max_steps
        self.n_actions = n_actions
        self._obs_space = spaces.Box(-100.0, 100.0, (3,), np.float32)
        self._act_space = spaces.Discrete(n_actions)

    def observation_space(self, agent: str) -> spaces.Space:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Space:
        return self._act_space

    def _obs(self) -> dict[str, np.ndarray]:
        return {a: np.array([self.u, self.t, self.last[a]], dtype=np.float32) for a in self.agents}

    def reset(self, seed=None, options=None):
        if seed is not None or not hasattr(self, "rng"):
            self.rng = np.random.default_rng(seed)
        self.agents = list(self.possible_agents)
        self.u = float(self.rng.uniform(0, 1))
        self.t = 0
        self.last = {a: 0.0 for a in self.agents}
        return self._obs(), {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        self.last = {a: float(actions[a]) for a in self.agents}
        reward = float(sum(int(actions[a]) == 1 for a in self.agents))
        term = all(int(actions[a]) == 2 for a in self.agents)
        trunc = self.t >= self.max_steps and not term
        obs = self._obs()
        infos = {a: {"adverse": all(int(actions[b]) != 0 for b in self.agents)} for a in self.agents}
        rewards = {a: reward for a in self.agents}
        terms = {a: term for a in self.agents}
        truncs = {a: trunc for a in self.agents}
        if term or trunc:
            self.agents = []
        return obs, rewards, terms, truncs, infos


class ToyBoxEnv(ParallelEnv):
    """Two Box agents (obs sizes 2 and 3, action sizes 2 and 1); reward = -|a|^2; 4 steps."""

    metadata = {"name": "toy_box_v0"}

    def __init__(self) -> None:
        self.possible_agents = ["a", "b"]
        self._obs = {"a": spaces.Box(-5.0, 5.0, (2,), np.float32), "b": spaces.Box(-5.0, 5.0, (3,), np.float32)}
        self._act = {"a": spaces.Box(-1.0, 1.0, (2,), np.float32), "b": spaces.Box(-2.0, 2.0, (1,), np.float32)}

    def observation_space(self, agent):
        return self._obs[agent]

    def action_space(self, agent):
        return self._act[agent]

    def reset(self, seed=None, options=None):
        if seed is not None or not hasattr(self, "rng"):
            self.rng = np.random.default_rng(seed)
        self.agents = list(self.possible_agents)
        self.t = 0
        self.state = {a: self.rng.uniform(-1, 1, self._obs[a].shape).astype(np.float32) for a in self.agents}
        return dict(self.state), {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        reward = -float(sum(np.sum(np.square(actions[a])) for a in self.agents))
        self.state = {a: np.clip(self.state[a] + 0.1 * self.t, -5, 5).astype(np.float32) for a in self.agents}
        done = self.t >= 4
        obs = dict(self.state)
        out = obs, {a: reward for a in self.agents}, {a: False for a in self.agents}, {a: done for a in self.agents}, {a: {} for a in self.agents}
        if done:
            self.agents = []
        return out


class FnPolicy:
    """SB3-style policy from a function of the batched global obs."""

    def __init__(self, fn):
        self.fn = fn

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self.fn(np.asarray(obs)), None


class RandomPolicy:
    """Seeded random joint actions (stochastic policy for recording; Discrete: the second agent avoids 2)."""

    def __init__(self, agent_layout: AgentLayout, seed: int) -> None:
        self.agent_layout = agent_layout
        self.rng = np.random.default_rng(seed)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        n = np.asarray(obs).shape[0]
        if self.agent_layout.is_discrete:
            # the second agent never plays 2, so toy episodes never terminate early
            highs = [k if i == 0 else min(k, 2) for i, k in enumerate(self.agent_layout.action_dims)]
            return np.stack([self.rng.integers(0, k, n) for k in highs], axis=1), None
        space = self.agent_layout.action_space
        return self.rng.uniform(space.low, space.high, (n, space.shape[0])).astype(np.float32), None


def discrete_layout(n_actions: int = 3) -> AgentLayout:
    return JointEnv(ToyDiscreteEnv(n_actions=n_actions)).agent_layout


def box_layout() -> AgentLayout:
    return JointEnv(ToyBoxEnv()).agent_layout


def record_discrete(n_episodes=None, n_pairs=None, seed=0, max_steps=5, policy_seed=1) -> JointDemos:
    env = JointEnv(ToyDiscreteEnv(max_steps=max_steps))
    return JointDemos.record(env, RandomPolicy(env.agent_layout, policy_seed), n_pairs=n_pairs, n_episodes=n_episodes, seed=seed)


def always(action):
    return FnPolicy(lambda obs: np.tile(np.asarray(action), (obs.shape[0], 1)))


# ---------------------------------------------------------------------- recording
def test_record_episodes_structure_and_rewards():
    env = JointEnv(ToyDiscreteEnv(max_steps=5))
    demos = JointDemos.record(env, always([1, 0]), n_episodes=3, seed=0)
    assert len(demos) == 15 and demos.n_episodes == 3
    assert demos.acts.dtype == np.int64 and demos.obs.dtype == np.float32
    np.testing.assert_array_equal(demos.rewards, np.ones(15))
    np.testing.assert_array_equal(np.flatnonzero(demos.dones), [4, 9, 14])
    assert demos.truncated[demos.dones].all()  # time limit
    assert not demos.terminals.any()
    for ep in range(3):
        rows = np.flatnonzero(demos.episode_index == ep)
        np.testing.assert_array_equal(demos.next_obs[rows[:-1]], demos.obs[rows[1:]])
        # the terminal observation is the state after the last step (t == max_steps)
        assert demos.next_obs[rows[-1], 1] == 5 and demos.next_obs[rows[-1], 4] == 5
        np.testing.assert_array_equal(demos.obs[rows, 1], np.arange(5))


def test_record_termination_is_not_truncation():
    demos = JointDemos.record(JointEnv(ToyDiscreteEnv()), always([2, 2]), n_episodes=4, seed=3)
    assert len(demos) == 4 and demos.dones.all() and not demos.truncated.any()
    assert demos.terminals.all()


def test_record_n_pairs_cuts_last_episode():
    demos = record_discrete(n_pairs=7)
    assert len(demos) == 7 and demos.n_episodes == 2
    np.testing.assert_array_equal(np.flatnonzero(demos.dones), [4, 6])
    assert demos.truncated[6]
    demos.validate()


def test_record_both_limits_stop_at_first():
    demos = record_discrete(n_pairs=100, n_episodes=2)
    assert len(demos) == 10 and demos.n_episodes == 2


def test_record_vec_env_both_limits():
    vec = make_joint_vec_env(lambda: ToyDiscreteEnv(max_steps=3), n_envs=2, seed=0)
    few_pairs = JointDemos.record(vec, always([1, 0]), n_pairs=4, n_episodes=10, seed=0)
    assert len(few_pairs) == 4 and few_pairs.dones[-1]
    few_episodes = JointDemos.record(vec, always([1, 0]), n_pairs=100, n_episodes=3, seed=0)
    assert few_episodes.n_episodes == 3 and len(few_episodes) == 9 and not few_episodes.terminals.any()


def test_record_is_reproducible_for_a_seed():
    a, b = record_discrete(n_episodes=3, seed=5), record_discrete(n_episodes=3, seed=5)
    assert a == b
    c = record_discrete(n_episodes=3, seed=6)
    assert not np.array_equal(a.obs, c.obs)


def test_record_needs_a_limit():
    with pytest.raises(ValueError, match="n_pairs or n_episodes"):
        JointDemos.record(JointEnv(ToyDiscreteEnv()), always([0, 0]))


def test_record_vec_env_uses_terminal_observation_and_quota():
    vec = make_joint_vec_env(lambda: ToyDiscreteEnv(max_steps=3), n_envs=2, seed=0)
    demos = JointDemos.record(vec, always([1, 1]), n_episodes=5, seed=11)
    assert demos.n_episodes == 5 and len(demos) == 15
    ends = np.flatnonzero(demos.dones)
    assert np.all(demos.next_obs[ends, 1] == 3)
    for ep in np.unique(demos.episode_index):
        rows = np.flatnonzero(demos.episode_index == ep)
        np.testing.assert_array_equal(demos.next_obs[rows[:-1]], demos.obs[rows[1:]])
    again = JointDemos.record(make_joint_vec_env(lambda: ToyDiscreteEnv(max_steps=3), n_envs=2), always([1, 1]), n_episodes=5, seed=11)
    assert again == demos


def test_record_vec_env_n_pairs_exact():
    vec = make_joint_vec_env(lambda: ToyDiscreteEnv(max_steps=4), n_envs=3, seed=0)
    demos = JointDemos.record(vec, always([0, 1]), n_pairs=10, seed=2)
    assert len(demos) == 10
    demos.validate()
    assert demos.dones[-1] and demos.truncated[-1]


def test_record_box_env_and_env_id():
    env = JointEnv(ToyBoxEnv())
    demos = JointDemos.record(env, RandomPolicy(env.agent_layout, 0), n_episodes=2, seed=0, progress_bar=True)
    assert demos.acts.shape == (8, 3) and demos.acts.dtype == np.float32
    np.testing.assert_allclose(demos.rewards, -np.sum(demos.acts**2, axis=1), rtol=1e-5)
    gym.register(id="ToyJointBoxDemos-v0", entry_point=lambda: JointEnv(ToyBoxEnv()), disable_env_checker=True)
    try:
        by_id = JointDemos.record("ToyJointBoxDemos-v0", always([0.5, -0.5, 1.0]), n_pairs=3, seed=0)
        assert len(by_id) == 3 and by_id.agent_layout == env.agent_layout
    finally:
        gym.registry.pop("ToyJointBoxDemos-v0", None)


def test_record_parallel_env_directly():
    demos = JointDemos.record(ToyDiscreteEnv(max_steps=2), always([1, 1]), n_episodes=1, seed=0)
    assert len(demos) == 2 and demos.agent_layout == discrete_layout()


# ---------------------------------------------------------------------- files
def test_save_load_round_trip(tmp_path):
    demos = record_discrete(n_pairs=13)
    path = tmp_path / "demos.npz"
    demos.save(path)
    loaded = JointDemos.load(path, agent_layout=demos.agent_layout)
    assert loaded == demos
    np.testing.assert_array_equal(loaded.truncated, demos.truncated)
    assert os.listdir(tmp_path) == ["demos.npz"]  # no temporary file left behind
    with np.load(path, allow_pickle=False) as data:
        assert str(data["format"]) == FORMAT_NAME and data["layout"].dtype.kind == "U"


def test_save_load_box_without_rewards(tmp_path):
    env = JointEnv(ToyBoxEnv())
    demos = JointDemos.record(env, RandomPolicy(env.agent_layout, 3), n_episodes=2, seed=1)
    bare = JointDemos(demos.obs, demos.acts, demos.next_obs, demos.dones, demos.episode_index, demos.agent_layout)
    bare.save(tmp_path / "box.npz")
    loaded = JointDemos.load(tmp_path / "box.npz")
    assert loaded == bare and loaded.rewards is None


def test_save_overwrites_atomically(tmp_path):
    path = tmp_path / "d.npz"
    record_discrete(n_pairs=5).save(path)
    second = record_discrete(n_pairs=8, seed=9)
    second.save(path)
    assert JointDemos.load(path) == second
    assert sorted(os.listdir(tmp_path)) == ["d.npz"]


def test_load_layout_mismatch(tmp_path):
    path = tmp_path / "d.npz"
    record_discrete(n_pairs=5).save(path)
    with pytest.raises(ValueError, match="layout"):
        JointDemos.load(path, agent_layout=discrete_layout(n_actions=4))


def _write_npz(path, **arrays):
    with open(path, "wb") as f:
        np.savez(f, **arrays)


def test_load_rejects_foreign_and_broken_files(tmp_path):
    demos = record_discrete(n_pairs=6)
    good = tmp_path / "good.npz"
    demos.save(good)
    with np.load(good) as data:
        content = {k: data[k] for k in data.files}

    foreign = tmp_path / "foreign.npz"
    _write_npz(foreign, x=np.zeros(3))
    with pytest.raises(ValueError, match="foreign.npz.*lacks the fields"):
        JointDemos.load(foreign)

    no_marker = tmp_path / "no_marker.npz"
    _write_npz(no_marker, **{k: v for k, v in content.items() if k != "format"})
    with pytest.raises(ValueError, match="format"):
        JointDemos.load(no_marker)

    wrong_marker = tmp_path / "wrong_marker.npz"
    _write_npz(wrong_marker, **{**content, "format": np.array("something.else")})
    with pytest.raises(ValueError, match="format marker"):
        JointDemos.load(wrong_marker)

    wrong_version = tmp_path / "wrong_version.npz"
    _write_npz(wrong_version, **{**content, "version": np.array(99)})
    with pytest.raises(ValueError, match="version"):
        JointDemos.load(wrong_version)

    text = tmp_path / "text.npz"
    text.write_text("hello, this is not an archive\n" * 10)
    with pytest.raises(ValueError, match="text.npz"):
        JointDemos.load(text)

    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[: len(good.read_bytes()) // 2])
    with pytest.raises(ValueError, match="truncated.npz"):
        JointDemos.load(truncated)

    npy = tmp_path / "single.npy"
    np.save(npy, np.zeros(4))
    with pytest.raises(ValueError, match="single.npy"):
        JointDemos.load(npy)

    objects = tmp_path / "objects.npz"
    _write_npz(objects, **{**content, "obs": np.array([{"a": 1}] * 6, dtype=object)})
    with pytest.raises(ValueError, match="objects.npz"):
        JointDemos.load(objects)

    bad_layout = tmp_path / "bad_layout.npz"
    _write_npz(bad_layout, **{**content, "layout": np.array("{not json")})
    with pytest.raises(ValueError, match="layout"):
        JointDemos.load(bad_layout)

    bad_acts = tmp_path / "bad_acts.npz"
    _write_npz(bad_acts, **{**content, "acts": content["acts"] + 10})
    with pytest.raises(ValueError, match="bad_acts.npz.*acts"):
        JointDemos.load(bad_acts)

    with pytest.raises(FileNotFoundError):
        JointDemos.load(tmp_path / "missing.npz")


def test_load_rejects_a_zip_with_a_corrupt_member(tmp_path):
    path = tmp_path / "d.npz"
    record_discrete(n_pairs=6).save(path)
    raw = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo("obs.npy")
    start = info.header_offset + 30 + len(info.filename) + 5
    raw[start : start + 20] = b"\xff" * 20
    path.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="d.npz"):
        JointDemos.load(path)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    lengths=st.lists(st.integers(1, 6), min_size=1, max_size=4),
    seed=st.integers(0, 2**16),
    with_rewards=st.booleans(),
    discrete=st.booleans(),
)
def test_random_valid_demos_round_trip(tmp_path, lengths, seed, with_rewards, discrete):
    rng = np.random.default_rng(seed)
    agent_layout = discrete_layout() if discrete else box_layout()
    n = sum(lengths)
    ep = np.repeat(np.arange(len(lengths)), lengths)
    dones = np.zeros(n, dtype=bool)
    dones[np.cumsum(lengths) - 1] = True
    truncated = dones & (rng.random(n) < 0.5)
    obs = rng.normal(size=(n, agent_layout.global_obs_dim)).astype(np.float32)
    if discrete:
        acts = rng.integers(0, 3, size=(n, 2))
    else:
        acts = rng.uniform(-1, 1, size=(n, 3)).astype(np.float32)
    demos = JointDemos(
        obs, acts, rng.normal(size=obs.shape), dones, ep, agent_layout,
        rewards=rng.normal(size=n) if with_rewards else None, truncated=truncated,
    )
    path = tmp_path / "h.npz"
    demos.save(path)
    assert JointDemos.load(path) == demos


# ---------------------------------------------------------------------- trajectories, arrays, CSV
@dataclass
class ImitationLikeTrajectory:
    obs: np.ndarray
    acts: np.ndarray
    infos: object
    terminal: bool
    rews: np.ndarray | None = None


def test_trajectories_round_trip():
    demos = record_discrete(n_pairs=12)
    trajs = demos.to_trajectories()
    assert [len(t) for t in trajs] == [5, 5, 2]
    # imitation's own types where imitation is installed (its algorithms take them), else the package's
    expected = compat.imitation_trajectory_types() or (Trajectory,)
    assert all(isinstance(t, expected) for t in trajs)
    assert all(t.obs.shape[0] == len(t.acts) + 1 for t in trajs)
    assert [t.terminal for t in trajs] == [False, False, False]
    assert demos.action_masks is not None and demos.action_masks.shape == (12, 6)
    assert JointDemos.from_trajectories(trajs, demos.agent_layout) == demos  # masks travel in the step infos
    duck = [ImitationLikeTrajectory(t.obs, t.acts, None, t.terminal, t.rews) for t in trajs]
    without_masks = JointDemos(demos.obs, demos.acts, demos.next_obs, demos.dones, demos.episode_index, demos.agent_layout,
                               rewards=demos.rewards, truncated=demos.truncated)
    assert JointDemos.from_trajectories(duck, demos.agent_layout) == without_masks
    assert without_masks != demos


def test_recorded_masks_are_the_env_masks_and_survive_a_file(tmp_path):
    from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv

    env = OnionSortingVecEnv(4, seed=3)
    demos = JointDemos.record(env, OnionSortingExpert(), n_pairs=300, seed=3)
    assert demos.action_masks is not None
    np.testing.assert_array_equal(demos.action_masks, OnionSortingVecEnv.action_mask_rule(demos.obs))
    demos.save(tmp_path / "d.npz")
    assert JointDemos.load(tmp_path / "d.npz") == demos
    bad = demos.action_masks.copy()
    bad[0, demos.acts[0, 0]] = False  # the robot's demonstrated action marked invalid
    with pytest.raises(ValueError, match="action_masks marks invalid"):
        JointDemos(demos.obs, demos.acts, demos.next_obs, demos.dones, demos.episode_index, demos.agent_layout, action_masks=bad)
    with pytest.raises(ValueError, match=r"action_masks must have shape \[N, 12\]"):
        JointDemos(demos.obs, demos.acts, demos.next_obs, demos.dones, demos.episode_index, demos.agent_layout,
                   action_masks=bad[:, :6])


def test_from_trajectories_terminal_flag_and_errors():
    agent_layout = discrete_layout()
    obs = np.zeros((4, 6), dtype=np.float32)
    demos = JointDemos.from_trajectories([ImitationLikeTrajectory(obs, np.zeros((3, 2), dtype=np.int64), None, True)], agent_layout)
    assert demos.terminals.tolist() == [False, False, True] and demos.rewards is None
    with pytest.raises(ValueError, match=r"trajectories\[0\].obs"):
        JointDemos.from_trajectories([ImitationLikeTrajectory(obs[:3], np.zeros((3, 2), dtype=np.int64), None, True)], agent_layout)
    with pytest.raises(ValueError, match="empty"):
        JointDemos.from_trajectories([], agent_layout)
    with pytest.raises(ValueError, match="acts"):
        JointDemos.from_trajectories([ImitationLikeTrajectory(obs, np.zeros((3, 3), dtype=np.int64), None, True)], agent_layout)


def test_to_trajectories_refuses_row_subsample():
    demos = record_discrete(n_episodes=2)
    with pytest.raises(ValueError, match="consecutive"):
        demos.subsample(5, seed=0).to_trajectories()


def _agent_arrays(agent_layout, n, rng):
    obs = {a: rng.normal(size=(n, d)).astype(np.float32) for a, d in zip(agent_layout.agents, agent_layout.obs_dims)}
    if agent_layout.is_discrete:
        acts = {a: rng.integers(0, k, size=n) for a, k in zip(agent_layout.agents, agent_layout.action_dims)}
    else:
        acts = {a: rng.uniform(-1, 1, size=(n, d)).astype(np.float32) for a, d in zip(agent_layout.agents, agent_layout.action_dims)}
    return obs, acts


def test_from_agent_arrays_builds_next_obs_and_episodes():
    agent_layout = discrete_layout()
    obs, acts = _agent_arrays(agent_layout, 6, np.random.default_rng(0))
    ep = np.array([0, 0, 0, 2, 2, 5])
    demos = JointDemos.from_agent_arrays(agent_layout, obs, acts, episode_index=ep)
    np.testing.assert_array_equal(demos.agent_obs("b"), obs["b"])
    np.testing.assert_array_equal(demos.agent_acts("a"), acts["a"])
    np.testing.assert_array_equal(demos.dones, [False, False, True, False, True, True])
    np.testing.assert_array_equal(demos.next_obs[0], demos.obs[1])
    np.testing.assert_array_equal(demos.next_obs[2], demos.obs[2])  # episode end: itself
    np.testing.assert_array_equal(demos.next_obs[3], demos.obs[4])
    from_dones = JointDemos.from_agent_arrays(agent_layout, obs, acts, dones=demos.dones)
    np.testing.assert_array_equal(from_dones.episode_index, [0, 0, 0, 1, 1, 2])
    np.testing.assert_array_equal(from_dones.next_obs, demos.next_obs)
    single = JointDemos.from_agent_arrays(agent_layout, obs, acts)
    assert single.n_episodes == 1 and single.dones.tolist() == [False] * 5 + [True]


def test_from_agent_arrays_errors():
    agent_layout = discrete_layout()
    obs, acts = _agent_arrays(agent_layout, 4, np.random.default_rng(0))
    with pytest.raises(ValueError, match="agent_obs.*missing \\['b'\\]"):
        JointDemos.from_agent_arrays(agent_layout, {"a": obs["a"]}, acts)
    with pytest.raises(ValueError, match="agent_acts.*unexpected \\['c'\\]"):
        JointDemos.from_agent_arrays(agent_layout, obs, {**acts, "c": acts["a"]})
    with pytest.raises(ValueError, match="agent_obs\\['a'\\]"):
        JointDemos.from_agent_arrays(agent_layout, {**obs, "a": obs["a"][:, :2]}, acts)
    with pytest.raises(ValueError, match="agent_acts\\['b'\\]"):
        JointDemos.from_agent_arrays(agent_layout, obs, {**acts, "b": acts["b"][:3]})
    with pytest.raises(ValueError, match="agent_acts\\['a'\\].*integer"):
        JointDemos.from_agent_arrays(agent_layout, obs, {**acts, "a": acts["a"] + 0.5})
    with pytest.raises(ValueError, match="dones disagrees"):
        JointDemos.from_agent_arrays(agent_layout, obs, acts, episode_index=[0, 0, 1, 1], dones=[True, False, False, True])
    with pytest.raises(ValueError, match="episode_index must be non-decreasing"):
        JointDemos.from_agent_arrays(agent_layout, obs, acts, episode_index=[0, 1, 0, 1])
    with pytest.raises(ValueError, match="acts of agent 'a'"):
        JointDemos.from_agent_arrays(agent_layout, obs, {**acts, "a": np.array([0, 1, 3, 0])})
    with pytest.raises(ValueError, match="empty"):
        JointDemos.from_agent_arrays(agent_layout, {a: o[:0] for a, o in obs.items()}, {a: x[:0] for a, x in acts.items()})


@pytest.mark.parametrize("make_layout", [discrete_layout, box_layout])
def test_agent_csv_round_trip(tmp_path, make_layout):
    agent_layout = make_layout()
    obs, acts = _agent_arrays(agent_layout, 7, np.random.default_rng(1))
    demos = JointDemos.from_agent_arrays(agent_layout, obs, acts, episode_index=[0, 0, 0, 1, 1, 1, 1], rewards=np.arange(7.0))
    path = tmp_path / "team.csv"
    demos.to_agent_csv(path)
    header = path.read_text().splitlines()[0].split(",")
    assert header[0] == "episode" and "a_obs_0" in header and header[-1] == "reward"
    assert JointDemos.from_agent_csv(agent_layout, path) == demos
    assert os.listdir(tmp_path) == ["team.csv"]
    both = JointDemos.from_agent_csv(agent_layout, [path, path])
    assert len(both) == 14 and both.n_episodes == 4
    np.testing.assert_array_equal(both.obs[7:], demos.obs)


def test_agent_csv_errors(tmp_path):
    agent_layout = discrete_layout()
    bad = tmp_path / "bad.csv"
    bad.write_text("episode,a_obs_0,a_obs_1,a_obs_2,a_act\n0,1,2,3,0\n")
    with pytest.raises(ValueError, match="missing \\['b_obs_0'"):
        JointDemos.from_agent_csv(agent_layout, bad)
    cols = JointDemos.csv_columns(agent_layout)
    extra = tmp_path / "extra.csv"
    extra.write_text(",".join(cols + ["c_obs_0"]) + "\n" + ",".join(["0"] * (len(cols) + 1)) + "\n")
    with pytest.raises(ValueError, match="unexpected \\['c_obs_0'\\]"):
        JointDemos.from_agent_csv(agent_layout, extra)
    short = tmp_path / "short.csv"
    short.write_text(",".join(cols) + "\n0,1\n")
    with pytest.raises(ValueError, match="short.csv' line 2"):
        JointDemos.from_agent_csv(agent_layout, short)
    nan = tmp_path / "nan.csv"
    nan.write_text(",".join(cols) + "\n" + ",".join(["0", "nan"] + ["0"] * (len(cols) - 2)) + "\n")
    with pytest.raises(ValueError, match="obs contains NaN"):
        JointDemos.from_agent_csv(agent_layout, nan)
    header_only = tmp_path / "header_only.csv"
    header_only.write_text(",".join(cols) + "\n")
    with pytest.raises(ValueError, match="empty"):
        JointDemos.from_agent_csv(agent_layout, header_only)


# ---------------------------------------------------------------------- validation
def _valid_arrays():
    demos = record_discrete(n_pairs=8)
    return demos, dict(
        obs=demos.obs, acts=demos.acts, next_obs=demos.next_obs, dones=demos.dones,
        episode_index=demos.episode_index, agent_layout=demos.agent_layout, rewards=demos.rewards, truncated=demos.truncated,
    )


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda d: {"obs": d["obs"][:, :5]}, r"obs must have shape \[N, 6\]"),
        (lambda d: {"obs": d["obs"][0]}, r"obs must have shape"),
        (lambda d: {"next_obs": d["next_obs"][:, :, None]}, r"next_obs must have shape"),
        (lambda d: {"acts": d["acts"][:, :1]}, r"acts must have shape \[N, 2\]"),
        (lambda d: {"acts": d["acts"].astype(np.float32)}, r"acts must have an integer dtype"),
        (lambda d: {"acts": np.where(np.arange(8)[:, None] == 3, 3, d["acts"])}, r"acts of agent 'a' must lie in \[0, 3\)"),
        (lambda d: {"acts": np.where(np.arange(8)[:, None] == 3, -1, d["acts"])}, r"acts of agent 'a'"),
        (lambda d: {"obs": np.where(np.arange(8)[:, None] == 2, np.nan, d["obs"])}, r"obs contains NaN"),
        (lambda d: {"next_obs": np.where(np.arange(8)[:, None] == 2, np.inf, d["next_obs"])}, r"next_obs contains NaN or inf"),
        (lambda d: {"rewards": np.where(np.arange(8) == 1, np.nan, d["rewards"])}, r"rewards contains NaN"),
        (lambda d: {"rewards": d["rewards"][:5]}, r"rewards has 5 rows"),
        (lambda d: {"next_obs": d["next_obs"][:7]}, r"next_obs has 7 rows"),
        (lambda d: {"dones": d["dones"][:7]}, r"dones has 7 rows"),
        (lambda d: {"episode_index": d["episode_index"][::-1].copy()}, r"episode_index must be non-decreasing"),
        (lambda d: {"episode_index": d["episode_index"].astype(np.float32)}, r"episode_index must have an integer dtype"),
        (lambda d: {"dones": np.ones(8, dtype=bool)}, r"dones is True at row 0"),
        (lambda d: {"dones": np.full(8, 2)}, r"dones must be boolean"),
        (lambda d: {"truncated": np.array([True] + [False] * 7)}, r"truncated implies dones"),
        (lambda d: {"obs": d["obs"][:0], "acts": d["acts"][:0], "next_obs": d["next_obs"][:0], "dones": d["dones"][:0],
                    "episode_index": d["episode_index"][:0], "rewards": None, "truncated": None}, r"empty"),
        (lambda d: {"obs": np.array(["x"] * 48).reshape(8, 6)}, r"obs must be a numeric array"),
        (lambda d: {"agent_layout": box_layout()}, r"obs must have shape \[N, 5\]"),
    ],
)
def test_validation_errors(change, match):
    _, arrays = _valid_arrays()
    arrays.update(change(arrays))
    with pytest.raises(ValueError, match=match):
        JointDemos(**arrays)


def test_box_action_bounds():
    env = JointEnv(ToyBoxEnv())
    demos = JointDemos.record(env, RandomPolicy(env.agent_layout, 0), n_episodes=1, seed=0)
    acts = demos.acts.copy()
    acts[1, 2] = 2.0 + 1e-7  # agent b's bound is 2: within tolerance
    JointDemos(demos.obs, acts, demos.next_obs, demos.dones, demos.episode_index, demos.agent_layout)
    acts[1, 2] = 2.1
    with pytest.raises(ValueError, match=r"acts of agent 'b' must lie in \[-2.0, 2.0\]"):
        JointDemos(demos.obs, acts, demos.next_obs, demos.dones, demos.episode_index, demos.agent_layout)
    acts[1, 2] = np.nan
    with pytest.raises(ValueError, match="acts contains NaN"):
        JointDemos(demos.obs, acts, demos.next_obs, demos.dones, demos.episode_index, demos.agent_layout)


def test_validate_catches_later_mutation():
    demos = record_discrete(n_pairs=6)
    demos.validate()
    demos.obs[2, 0] = np.nan
    with pytest.raises(ValueError, match="obs contains NaN"):
        demos.validate()


# ---------------------------------------------------------------------- subsampling and batches
def test_subsample_sizes_determinism_and_content():
    demos = record_discrete(n_episodes=6)
    sub = demos.subsample(11, seed=4)
    assert len(sub) == 11
    assert sub == demos.subsample(11, seed=4)
    assert sub != demos.subsample(11, seed=5)
    sub.validate()
    rows = {tuple(np.concatenate([o, a, n])) for o, a, n in zip(demos.obs, demos.acts, demos.next_obs)}
    assert all(tuple(np.concatenate([o, a, n])) in rows for o, a, n in zip(sub.obs, sub.acts, sub.next_obs))
    assert (np.diff(sub.episode_index) >= 0).all()
    assert len(demos.subsample(len(demos), seed=0)) == len(demos)
    with pytest.raises(ValueError, match="n_pairs"):
        demos.subsample(len(demos) + 1)


def test_episodes_takes_whole_episodes():
    demos = record_discrete(n_episodes=5)
    first = demos.episodes(2)
    assert first.n_episodes == 2 and len(first) == 10
    np.testing.assert_array_equal(first.obs, demos.obs[:10])
    rand = demos.episodes(3, seed=1)
    assert rand.n_episodes == 3 and rand == demos.episodes(3, seed=1)
    assert len(rand.to_trajectories()) == 3


def test_sample_batches():
    demos = record_discrete(n_episodes=4)
    batch = demos.sample(8, rng=np.random.default_rng(0))
    assert batch.obs.shape == (8, 6) and batch.acts.shape == (8, 2) and len(set(batch.indices.tolist())) == 8
    np.testing.assert_array_equal(batch.next_obs, demos.next_obs[batch.indices])
    np.testing.assert_array_equal(batch.dones, demos.dones[batch.indices])
    np.testing.assert_array_equal(demos.sample(8, rng=3).indices, demos.sample(8, rng=3).indices)
    with pytest.raises(ValueError, match="replace=True"):
        demos.sample(100)
    assert demos.sample(100, rng=0, replace=True).obs.shape == (100, 6)
    tr = demos.as_transitions()
    assert set(tr) >= {"obs", "acts", "next_obs", "dones", "episode_index", "rewards"}


# ---------------------------------------------------------------------- corruption
ONEHOT_BLOCKS = {"a": [4, 3], "b": [2, 2, 3]}


def _onehot_demos(n=200, seed=0):
    rng = np.random.default_rng(seed)
    agent_layout = AgentLayout(
        ["a", "b"],
        [spaces.Box(0, 1, (7,), np.float32), spaces.Box(0, 1, (7,), np.float32)],
        [spaces.Discrete(4), spaces.Discrete(5)],
    )
    obs = {}
    for agent, blocks in ONEHOT_BLOCKS.items():
        parts = [np.eye(k, dtype=np.float32)[rng.integers(0, k, n)] for k in blocks]
        obs[agent] = np.concatenate(parts, axis=1)
    acts = {"a": rng.integers(0, 4, n), "b": rng.integers(0, 5, n)}
    ep = np.repeat(np.arange(n // 10), 10)
    return JointDemos.from_agent_arrays(agent_layout, obs, acts, episode_index=ep)


def test_corrupt_one_hot_states_and_actions():
    demos = _onehot_demos()
    out, state_rows, action_rows = demos.corrupt(0.05, 0.1, seed=0, onehot_blocks=ONEHOT_BLOCKS, return_indices=True)
    changed_states = np.flatnonzero(np.any(out.obs != demos.obs, axis=1))
    changed_acts = np.flatnonzero(np.any(out.acts != demos.acts, axis=1))
    assert len(changed_states) == 10 and len(changed_acts) == 20
    np.testing.assert_array_equal(changed_states, state_rows)
    np.testing.assert_array_equal(changed_acts, action_rows)
    for row in changed_states:
        diff = out.obs[row] != demos.obs[row]
        agent_cols = [np.any(diff[s]) for s in demos.agent_layout.obs_slices]
        assert sum(agent_cols) == 1  # one agent changed
        assert diff.sum() == 2  # one categorical variable moved to another category
        for agent, sl in zip(demos.agent_layout.agents, demos.agent_layout.obs_slices):
            start = 0
            for k in ONEHOT_BLOCKS[agent]:
                block = out.obs[row, sl][start : start + k]
                assert block.sum() == 1 and set(np.unique(block)) <= {0.0, 1.0}
                start += k
        # the previous row's next_obs (same episode) follows the corrupted state
        if row % 10 != 0:
            np.testing.assert_array_equal(out.next_obs[row - 1], out.obs[row])
    assert np.all(np.sum(out.acts != demos.acts, axis=1)[changed_acts] == 1)
    assert out == demos.corrupt(0.05, 0.1, seed=0, onehot_blocks=ONEHOT_BLOCKS)
    assert out != demos.corrupt(0.05, 0.1, seed=1, onehot_blocks=ONEHOT_BLOCKS)
    out.validate()
    assert demos.corrupt(0.0, 0.0, seed=0) == demos
    assert corrupt_demos(demos, 0.05, 0.1, seed=0, onehot_blocks=ONEHOT_BLOCKS) == out


def test_corrupt_box_adds_clipped_noise():
    env = JointEnv(ToyBoxEnv())
    demos = JointDemos.record(env, RandomPolicy(env.agent_layout, 0), n_episodes=10, seed=0)
    out = demos.corrupt(0.25, 0.5, seed=2, action_noise_std=5.0)
    assert np.sum(np.any(out.obs != demos.obs, axis=1)) == 10
    assert np.sum(np.any(out.acts != demos.acts, axis=1)) == 20
    assert out.acts.min() >= -2.0 and out.acts.max() <= 2.0
    assert np.all(np.abs(out.acts[:, :2]) <= 1.0)
    out.validate()


def test_corrupt_argument_errors():
    demos = _onehot_demos(20)
    with pytest.raises(ValueError, match="state_frac"):
        demos.corrupt(1.5, 0.0)
    with pytest.raises(ValueError, match="onehot_blocks\\['a'\\]"):
        demos.corrupt(0.1, 0.0, onehot_blocks={"a": [4, 4]})
    with pytest.raises(ValueError, match="unknown agent"):
        demos.corrupt(0.1, 0.0, onehot_blocks={"z": [7]})


# ---------------------------------------------------------------------- onion sorting (when available)
@pytest.fixture(scope="module")
def onion():
    mod = pytest.importorskip("sb3_decairl.envs.onion.env")
    for name in ("OnionSortingExpert", "OnionSortingVecEnv", "make_joint_onion_sorting_env"):
        if not hasattr(mod, name):
            pytest.skip(f"onion_sorting has no {name}")
    return mod, mod.OnionSortingExpert()


def test_onion_expert_demos_round_trip(onion, tmp_path):
    mod, expert = onion
    demos = JointDemos.record(mod.make_joint_onion_sorting_env(), expert, n_episodes=3, seed=0)
    assert demos.n_episodes == 3 and demos.agent_layout.agents == ["robot", "human"] and demos.obs.shape[1] == 26
    np.testing.assert_array_equal(demos.acts, expert.predict(demos.obs)[0])
    demos.save(tmp_path / "onion.npz")
    assert JointDemos.load(tmp_path / "onion.npz", agent_layout=demos.agent_layout) == demos
    again = JointDemos.record(mod.make_joint_onion_sorting_env(), expert, n_episodes=3, seed=0)
    assert again == demos


def test_onion_vec_env_recording_and_one_hot_corruption(onion):
    mod, expert = onion
    demos = JointDemos.record(mod.OnionSortingVecEnv(4, seed=1), expert, n_pairs=300, seed=1)
    assert len(demos) == 300
    for ep in np.unique(demos.episode_index):
        rows = np.flatnonzero(demos.episode_index == ep)
        np.testing.assert_array_equal(demos.next_obs[rows[:-1]], demos.obs[rows[1:]])
    blocks = {"robot": [4, 4, 3, 2], "human": [4, 4, 3, 2]}
    out = demos.corrupt(0.05, 0.05, seed=0, onehot_blocks=blocks)
    changed = np.flatnonzero(np.any(out.obs != demos.obs, axis=1))
    assert len(changed) == 15
    valid_rows = np.all((demos.obs == 0) | (demos.obs == 1), axis=1) & (demos.obs.sum(axis=1) == 8)
    for row in changed[valid_rows[changed]]:
        assert out.obs[row].sum() == 8 and np.sum(out.obs[row] != demos.obs[row]) == 2


def test_repeat_episodes_holds_the_chosen_episodes_that_many_times(tmp_path):
    from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv

    demos = JointDemos.record(OnionSortingVecEnv(2, seed=0), OnionSortingExpert(), n_episodes=4, seed=0)
    ids = np.unique(demos.episode_index)
    chosen = ids[[1, 3]]
    out = demos.repeat_episodes(chosen, 3)
    sizes = {k: int((demos.episode_index == k).sum()) for k in chosen}
    assert len(out) == len(demos) + 2 * sum(sizes.values())
    assert out.n_episodes == demos.n_episodes + 2 * len(chosen)
    assert np.array_equal(out.obs[: len(demos)], demos.obs)  # the rows as they were, then the copies
    copy = out.episode_index == out.episode_index.max()  # the last copy: the second round's copy of ids[3]
    assert np.array_equal(out.obs[copy], demos.obs[demos.episode_index == chosen[1]])
    assert np.array_equal(out.acts[copy], demos.acts[demos.episode_index == chosen[1]])
    new_ids = np.unique(out.episode_index)[len(ids):]
    assert new_ids.tolist() == list(range(ids.max() + 1, ids.max() + 5)) and out.episode_index.dtype == demos.episode_index.dtype
    for field in ("next_obs", "dones", "truncated", "rewards", "action_masks"):
        original = getattr(demos, field)
        assert np.array_equal(getattr(out, field)[copy], original[demos.episode_index == chosen[1]]), field
    assert demos.repeat_episodes(chosen, 1) == demos == demos.repeat_episodes([], 3)
    assert demos.repeat_episodes(np.asarray([chosen[0], chosen[0]], dtype=np.int32), 2) == demos.repeat_episodes(chosen[:1], 2)
    saved = tmp_path / "repeated.npz"
    out.save(saved)
    assert JointDemos.load(saved) == out
    with pytest.raises(ValueError, match="not episodes"):
        demos.repeat_episodes([ids.max() + 1], 2)
    for bad in ([1.7], [True], ["1"], [[int(ids[0])]]):
        with pytest.raises(ValueError, match="integer episode ids"):
            demos.repeat_episodes(bad, 2)
    for times in (0, 1.5, True):
        with pytest.raises(ValueError, match="times"):
            demos.repeat_episodes(chosen, times)
