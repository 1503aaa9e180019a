"""Metrics: LBA, adverse interactions, precision/recall, evaluate_team, rank-sum test, tables."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.utils.env import ParallelEnv
from scipy import stats

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.joint_env import JointEnv, make_joint_vec_env
from sb3_decairl.evaluation import (
    adverse_interaction_mask,
    adverse_interactions,
    count_adverse,
    evaluate_team,
    format_table,
    joint_predict,
    lba,
    team_precision_recall,
    wilcoxon_rank_sum,
)


class CountingEnv(ParallelEnv):
    """Two Discrete agents; obs per agent = [t, 0]; reward per step = #agents playing 1; ``max_steps`` steps.

    Each agent's info has ``adverse`` (both agents act) and batch counts ``tp`` = #agents playing 1,
    ``fp`` = #agents playing 2. The true states seen by the env are logged in ``true_obs``.
    """

    metadata = {"name": "counting_v0"}

    def __init__(self, max_steps: int = 4) -> None:
        self.possible_agents = ["a", "b"]
        self.max_steps = max_steps
        self.true_obs: list[np.ndarray] = []

    def observation_space(self, agent):
        return spaces.Box(-1e6, 1e6, (2,), np.float32)

    def action_space(self, agent):
        return spaces.Discrete(3)

    def _obs(self):
        o = {a: np.array([self.t, 0.0], dtype=np.float32) for a in self.agents}
        self.true_obs.append(np.concatenate([o[a] for a in self.possible_agents]))
        return o

    def reset(self, seed=None, options=None):
        self.agents = list(self.possible_agents)
        self.t = 0
        return self._obs(), {a: {} for a in self.agents}

    def step(self, actions):
        self.t += 1
        acts = [int(actions[a]) for a in self.possible_agents]
        reward = float(sum(x == 1 for x in acts))
        done = self.t >= self.max_steps
        info = {"adverse": all(x != 0 for x in acts), "tp": sum(x == 1 for x in acts), "fp": sum(x == 2 for x in acts), "tn": 0, "fn": 1}
        obs = self._obs()
        out = obs, {a: reward for a in self.agents}, {a: False for a in self.agents}, {a: done for a in self.agents}, {a: dict(info) for a in self.agents}
        if done:
            self.agents = []
        return out


class FnPolicy:
    def __init__(self, fn):
        self.fn = fn
        self.seen: list[np.ndarray] = []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs)
        self.seen.append(obs.copy())
        return self.fn(obs), None


class MaskPolicy:
    """Picks the highest allowed action under the masks it is given."""

    def __init__(self):
        self.got_masks = False

    def predict(self, obs, state=None, episode_start=None, deterministic=True, action_masks=None):
        n = obs.shape[0]
        if action_masks is None:
            return np.full((n, 2), 2), None
        self.got_masks = True
        m = np.asarray(action_masks).reshape(n, 2, 3)
        return np.stack([np.flatnonzero(m[i, j]).max() for i in range(n) for j in range(2)]).reshape(n, 2), None


def always(action):
    return FnPolicy(lambda obs: np.tile(np.asarray(action), (obs.shape[0], 1)))


LAYOUT = AgentLayout(
    ["a", "b"], [spaces.Box(0, 1, (2,), np.float32), spaces.Box(0, 1, (2,), np.float32)], [spaces.Discrete(3), spaces.Discrete(3)]
)
BOX_LAYOUT = AgentLayout(
    ["a", "b"], [spaces.Box(0, 1, (2,), np.float32), spaces.Box(0, 1, (2,), np.float32)],
    [spaces.Box(-1, 1, (2,), np.float32), spaces.Box(-1, 1, (1,), np.float32)],
)
STATES = np.arange(16, dtype=np.float32).reshape(4, 4)


# ---------------------------------------------------------------------- LBA
def test_lba_three_of_four():
    expert_actions = np.array([[0, 1], [1, 1], [2, 0], [1, 2]])
    learned = expert_actions.copy()
    learned[2, 0] = 0  # agent a wrong on one state, agent b always right
    policy = FnPolicy(lambda obs: learned[(obs[:, 0] // 4).astype(int)])
    assert lba(policy, STATES, expert_actions, LAYOUT) == {"a": 0.75, "b": 1.0}
    expert = FnPolicy(lambda obs: expert_actions[(obs[:, 0] // 4).astype(int)])
    assert lba(policy, STATES, agent_layout=LAYOUT, expert=expert) == {"a": 0.75, "b": 1.0}
    assert lba(expert, STATES, expert=policy, agent_layout=LAYOUT)["a"] == 0.75


def test_lba_per_agent_policy_dict_and_masks():
    expert_actions = np.array([[0, 1], [1, 1], [2, 0], [1, 2]])
    right = FnPolicy(lambda obs: expert_actions[(obs[:, 0] // 4).astype(int)])
    wrong = always([0, 0])  # matches a on 1/4, b on 1/4
    assert lba({"a": wrong, "b": right}, STATES, expert_actions, LAYOUT) == {"a": 0.25, "b": 1.0}
    masks = np.ones((4, 6), dtype=bool)
    masks[:, 2] = False  # agent a may not play 2 -> MaskPolicy plays 1 for a, 2 for b
    pol = MaskPolicy()
    acc = lba(pol, STATES, expert_actions, LAYOUT, action_masks=masks)
    assert pol.got_masks and acc == {"a": 0.5, "b": 0.25}


def test_lba_errors():
    with pytest.raises(ValueError, match="exactly one of expert_actions or expert"):
        lba(always([0, 0]), STATES, agent_layout=LAYOUT)
    with pytest.raises(ValueError, match="expert_actions must have shape"):
        lba(always([0, 0]), STATES, np.zeros((3, 2)), LAYOUT)
    with pytest.raises(ValueError, match="obs must have last dimension 4"):
        lba(always([0, 0]), STATES[:, :3], np.zeros((4, 2)), LAYOUT)
    with pytest.raises(ValueError, match="atol"):
        lba(always([0.0, 0.0, 0.0]), STATES, np.zeros((4, 3)), BOX_LAYOUT)
    with pytest.raises(TypeError, match="layout"):
        lba(always([0, 0]), STATES, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="policy dict.*missing \\['b'\\]"):
        lba({"a": always([0, 0])}, STATES, np.zeros((4, 2)), LAYOUT)
    with pytest.raises(ValueError, match="predict returned actions of shape"):
        lba(always([0, 0, 0]), STATES, np.zeros((4, 2)), LAYOUT)


def test_lba_box_with_tolerance():
    expert_actions = np.zeros((4, 3), dtype=np.float32)
    policy = FnPolicy(lambda obs: np.where((obs[:, :1] == 0), 0.5, 0.01) * np.ones((1, 3)))
    assert lba(policy, STATES, expert_actions, BOX_LAYOUT, atol=0.05) == {"a": 0.75, "b": 0.75}


# ---------------------------------------------------------------------- adverse interactions
def test_adverse_interactions_counts_both_acting_in_interaction_states():
    actions = np.array([[1, 1], [0, 2], [2, 2], [1, 1]])
    policy = FnPolicy(lambda obs: actions[(obs[:, 0] // 4).astype(int)])
    is_inter = lambda obs: obs[:, 0] < 10  # states 0, 1, 2 are interaction states  # noqa: E731
    # state 0 both act (adverse), state 1 a waits, state 2 both act (adverse), state 3 not an interaction state
    assert adverse_interactions(policy, STATES, LAYOUT, is_inter) == 2
    np.testing.assert_array_equal(adverse_interaction_mask(policy, STATES, LAYOUT, is_inter), [True, False, True, False])
    assert adverse_interactions(policy, STATES, LAYOUT, np.array([False, True, False, True])) == 1
    assert adverse_interactions(policy, STATES, LAYOUT, is_inter, noop_action=2) == 1
    assert adverse_interactions(policy, STATES, LAYOUT, is_inter, noop_action={"a": 0, "b": 2}) == 1
    with pytest.raises(ValueError, match="is_interaction"):
        adverse_interactions(policy, STATES, LAYOUT, np.array([True, False]))
    with pytest.raises(ValueError, match="Discrete"):
        adverse_interactions(always([0.0, 0.0, 0.0]), STATES, BOX_LAYOUT, is_inter)


def test_count_adverse_from_infos():
    assert count_adverse({"agents": {"a": {"adverse": True}, "b": {"adverse": True}}}) == 1
    assert count_adverse({"agents": {"a": {"adverse": False}, "b": {}}}) == 0
    assert count_adverse({"agents": {"robot": {"adverse_contact": 3}}}, "adverse_contact") == 3
    assert count_adverse({"adverse": 1, "agents": {}}) == 1
    assert count_adverse({"agents": {"a": {"x": 5}}}, lambda info: info["agents"]["a"]["x"] > 2) == 1
    assert count_adverse({"adverse": True}, None) == 0


# ---------------------------------------------------------------------- precision / recall
def test_team_precision_recall():
    res = team_precision_recall(tp=6, fp=2, tn=5, fn=3)
    assert res["precision"] == pytest.approx(0.75) and res["recall"] == pytest.approx(6 / 9)
    assert res["counts"] == {"tp": 6.0, "fp": 2.0, "tn": 5.0, "fn": 3.0}
    sessions = [{"tp": 4, "fp": 1, "tn": 3, "fn": 2}, {"tp": 2, "fp": 1, "tn": 2, "fn": 1}]
    assert team_precision_recall(sessions) == res
    empty = team_precision_recall(tp=0, fp=0, tn=4, fn=0)
    assert math.isnan(empty["precision"]) and math.isnan(empty["recall"])
    with pytest.raises(ValueError, match="fp"):
        team_precision_recall(tp=1, fp=-1)


# ---------------------------------------------------------------------- evaluate_team
def test_evaluate_team_known_rewards_lengths_and_counts():
    env = JointEnv(CountingEnv(max_steps=4))
    res = evaluate_team(env, always([1, 2]), n_episodes=3, seed=0, count_mode="sum")
    np.testing.assert_array_equal(res["rewards"], [4.0, 4.0, 4.0])
    np.testing.assert_array_equal(res["steps"], [4, 4, 4])
    np.testing.assert_array_equal(res["adverse"], [4, 4, 4])
    np.testing.assert_array_equal(res["tp"], [4, 4, 4])
    np.testing.assert_array_equal(res["fp"], [4, 4, 4])
    np.testing.assert_array_equal(res["fn"], [4, 4, 4])
    assert res["mean_reward"] == 4.0 and res["std_reward"] == 0.0 and res["n_episodes"] == 3
    assert res["precision"] == pytest.approx(0.5) and res["recall"] == pytest.approx(0.5)
    waits = evaluate_team(env, always([0, 1]), n_episodes=2)
    np.testing.assert_array_equal(waits["adverse"], [0, 0])
    np.testing.assert_array_equal(waits["rewards"], [4.0, 4.0])
    none = evaluate_team(env, always([1, 1]), n_episodes=1, adverse_key=None)
    assert none["adverse"].tolist() == [0]
    last = evaluate_team(env, always([1, 1]), n_episodes=2, count_mode="last")  # running totals: last step's value
    np.testing.assert_array_equal(last["tp"], [2, 2])
    np.testing.assert_array_equal(last["fp"], [0, 0])
    assert last["precision"] == pytest.approx(1.0) and last["recall"] == pytest.approx(2 / 3)
    hooked = evaluate_team(env, always([0, 0]), n_episodes=2, vec_adverse=lambda venv: np.full(venv.num_envs, 2))
    np.testing.assert_array_equal(hooked["adverse"], [8, 8])
    with pytest.raises(ValueError, match="count_mode"):
        evaluate_team(env, always([0, 0]), n_episodes=1, count_mode="max")


def test_evaluate_team_per_agent_policies():
    env = JointEnv(CountingEnv(max_steps=3))
    res = evaluate_team(env, {"a": always([1, 1]), "b": always([0, 0])}, n_episodes=2)
    np.testing.assert_array_equal(res["rewards"], [3.0, 3.0])  # only a plays 1
    np.testing.assert_array_equal(res["adverse"], [0, 0])  # b waits
    joint, _ = joint_predict({"a": always([1, 1]), "b": always([0, 2])}, np.zeros((5, 4)), LAYOUT)
    np.testing.assert_array_equal(joint, np.tile([1, 2], (5, 1)))


def test_evaluate_team_vec_env_quota_does_not_favour_short_episodes():
    lengths = iter([2, 6])
    vec = make_joint_vec_env(lambda: CountingEnv(max_steps=next(lengths)), n_envs=2)
    res = evaluate_team(vec, always([1, 0]), n_episodes=4, seed=0)
    assert res["n_episodes"] == 4
    assert sorted(res["steps"].tolist()) == [2, 2, 6, 6]
    np.testing.assert_array_equal(res["rewards"], res["steps"].astype(float))
    assert res["mean_steps"] == 4.0


def test_perception_changes_what_the_policy_sees_not_the_env():
    base = CountingEnv(max_steps=3)
    policy = FnPolicy(lambda obs: np.where(obs[:, :1] > 500, 1, 0) * np.ones((1, 2), dtype=np.int64))

    def perceive(obs, rng):
        return obs + 1000.0 + rng.normal(0, 1, obs.shape)

    clean = evaluate_team(JointEnv(base), policy, n_episodes=2, seed=0)
    assert clean["mean_reward"] == 0.0
    assert all(np.all(s < 500) for s in policy.seen)
    policy.seen.clear()
    base.true_obs.clear()
    noisy = evaluate_team(JointEnv(base), policy, n_episodes=2, seed=0, perception=perceive)
    assert noisy["mean_reward"] == 6.0  # both agents play 1 on every step
    assert all(np.all(s > 900) for s in policy.seen)
    assert all(np.all(o < 10) for o in base.true_obs)  # the env's state never saw the noise
    first_seen = [s.copy() for s in policy.seen]
    policy.seen.clear()
    evaluate_team(JointEnv(base), policy, n_episodes=2, seed=0, perception=perceive)
    for a, b in zip(first_seen, policy.seen):
        np.testing.assert_array_equal(a, b)  # seeded perception rng
    with pytest.raises(ValueError, match="perception must keep the observation shape"):
        evaluate_team(JointEnv(base), policy, n_episodes=1, perception=lambda o, rng: o[:, :2])


def test_evaluate_team_passes_action_masks():
    class MaskedCounting(CountingEnv):
        def action_mask(self, agent):
            return np.array([True, True, False])

    pol = MaskPolicy()
    res = evaluate_team(JointEnv(MaskedCounting(max_steps=2)), pol, n_episodes=1, use_action_masks=True)
    assert pol.got_masks and res["rewards"].tolist() == [4.0]


def test_evaluate_team_argument_errors():
    with pytest.raises(ValueError, match="n_episodes"):
        evaluate_team(JointEnv(CountingEnv()), always([0, 0]), n_episodes=0)


# ---------------------------------------------------------------------- statistics and tables
def test_wilcoxon_rank_sum():
    a, b = [1.0, 2.0, 3.0, 4.0, 5.0], [6.0, 7.0, 8.0, 9.0, 10.0]
    res = wilcoxon_rank_sum(a, b)
    ref = stats.ranksums(a, b)
    assert res["statistic"] == pytest.approx(ref.statistic) and res["pvalue"] == pytest.approx(ref.pvalue)
    assert res["statistic"] < 0 and res["pvalue"] < 0.05 and (res["n_a"], res["n_b"]) == (5, 5)
    same = wilcoxon_rank_sum([3.0] * 4, [3.0] * 6)
    assert same["statistic"] == 0.0 and same["pvalue"] == 1.0
    assert wilcoxon_rank_sum(a, a)["pvalue"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="sample b is empty"):
        wilcoxon_rank_sum(a, [])
    with pytest.raises(ValueError, match="sample a contains NaN"):
        wilcoxon_rank_sum([1.0, np.nan], b)


def test_format_table():
    rows = {
        "DecAIRL": {"mean_reward": 12.3456, "lba": 0.9, "rewards": np.arange(3), "n": 100},
        "MA-AIRL": {"mean_reward": float("nan"), "lba": 0.5},
    }
    text = format_table(rows)
    lines = text.splitlines()
    assert lines[0].split() == ["mean_reward", "lba", "n"]
    assert lines[2].split() == ["DecAIRL", "12.346", "0.900", "100"]
    assert lines[3].split() == ["MA-AIRL", "nan", "0.500", "-"]
    assert len({len(line) for line in lines[:3]}) == 1  # aligned columns
    assert format_table(rows, columns=["lba"], precision=1).splitlines()[2].split() == ["DecAIRL", "0.9"]


# ---------------------------------------------------------------------- onion sorting
@pytest.fixture(scope="module")
def onion():
    from types import SimpleNamespace

    from sb3_decairl.envs.onion import env as onion_sorting, vec_env as onion_vec_env

    mod = SimpleNamespace(**vars(onion_sorting), OnionSortingVecEnv=onion_vec_env.OnionSortingVecEnv)
    return mod, mod.OnionSortingExpert()


class RobotAlways:
    """The expert, except the robot always plays ``action``."""

    def __init__(self, expert, action):
        self.expert, self.action = expert, action

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        acts = np.array(self.expert.predict(obs)[0])
        acts[:, 0] = self.action
        return acts, None


def test_onion_lba_and_adverse_interactions(onion):
    mod, expert = onion
    agent_layout = mod.make_joint_onion_sorting_env().agent_layout
    states = mod.valid_joint_states()
    assert lba(expert, states, agent_layout=agent_layout, expert=expert) == {"robot": 1.0, "human": 1.0}
    waiting = RobotAlways(expert, 0)
    expert_acts = expert.predict(states)[0]
    acc = lba(waiting, states, agent_layout=agent_layout, expert=expert)
    assert acc["human"] == 1.0 and acc["robot"] == pytest.approx(np.mean(expert_acts[:, 0] == 0))
    combos = mod.all_joint_combinations()
    assert combos.shape == (2304, 26)
    inter = combos[:, 12] == 1  # the robot's interaction flag (same for both agents)
    assert adverse_interactions(expert, combos, agent_layout, inter) == 0  # the expert's robot waits
    eager = RobotAlways(expert, 1)
    expected = int(np.sum(inter & (expert.predict(combos)[0][:, 1] != 0)))
    assert expected > 0 and adverse_interactions(eager, combos, agent_layout, inter) == expected
    assert adverse_interactions(waiting, combos, agent_layout, lambda s: s[:, 12] == 1) == 0


def test_onion_evaluate_team_batch_mode_precision_recall(onion):
    mod, expert = onion
    env = mod.make_joint_onion_sorting_env(mode="batch", n_onions=10)
    res = evaluate_team(env, {"robot": expert, "human": expert}, n_episodes=4, seed=0)
    totals = res["tp"] + res["fp"] + res["tn"] + res["fn"]
    np.testing.assert_array_equal(totals, np.full(4, 10.0))
    pr = team_precision_recall([{k: res[k][i] for k in ("tp", "fp", "tn", "fn")} for i in range(4)])
    assert res["precision"] == pr["precision"] and res["recall"] == pr["recall"]
    assert res["adverse"].sum() == 0
    again = evaluate_team(env, expert, n_episodes=4, seed=0)
    np.testing.assert_array_equal(again["rewards"], res["rewards"])


def test_onion_evaluate_team_vec_env_and_perception(onion):
    mod, expert = onion
    res = evaluate_team(mod.OnionSortingVecEnv(4, seed=0), expert, n_episodes=8, seed=0, vec_adverse=lambda venv: venv.last_adverse)
    assert res["n_episodes"] == 8 and res["adverse"].sum() == 0 and res["mean_reward"] > 0
    if hasattr(mod, "perceive_global_state"):
        noisy = evaluate_team(
            mod.make_joint_onion_sorting_env(), expert, n_episodes=3, seed=0,
            perception=lambda obs, rng: mod.perceive_global_state(obs, "robot", eps=1.0, rng=rng),
        )
        assert noisy["n_episodes"] == 3
