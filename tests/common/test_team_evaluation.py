"""evaluate_team on every team form JointDemos.record takes, teams mixing an agent's LocalPolicy with experts, the
public random team and the fraction of the way from random to expert; on a 3-agent env of unequal sizes."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.utils.env import ParallelEnv

from sb3_decairl.common.joint_env import JointEnv, make_joint_vec_env
from sb3_decairl.dec_ppo.local_policy import LocalPolicy
from sb3_decairl.evaluation import RandomTeam, evaluate_team, fraction_of_expert, joint_predict

AGENTS = ["a", "b", "c"]
OBS_DIMS = {"a": 2, "b": 3, "c": 1}
BOX_DIMS = {"a": 1, "b": 2, "c": 3}
BOX_BOUNDS = {"a": (-1.0, 1.0), "b": (0.0, 2.0), "c": (-3.0, -1.0)}
N_ACTIONS = {"a": 2, "b": 4, "c": 3}
#: the Box expert's joint action (reward 0 per step); each agent's part inside its bounds
TARGET = np.array([0.1, 0.2, 1.5, -1.2, -2.0, -2.5], dtype=np.float32)


class UnequalTeamEnv(ParallelEnv):
    """Three agents with unequal observation and action sizes; ``max_steps`` steps.

    Agent ``i``'s observation ``k`` is ``0.1 t + 0.01 (10 i + k)``. Box: the common reward is ``-|joint - TARGET|^2``.
    Discrete: at even ``t`` agent b may not play 0 or 1, at odd ``t`` not 2 or 3; agent c may never play 0 (the
    masks: ``action_mask(agent)``, and ``action_mask_rule`` on global observations when ``with_rule``); each step's
    info ``adverse`` counts the agents that played a forbidden action, and the reward is the number of agents
    playing their highest action.
    """

    metadata = {"name": "unequal_team_v0"}

    def __init__(self, discrete: bool = False, max_steps: int = 4, with_rule: bool = True) -> None:
        self.possible_agents = list(AGENTS)
        self.discrete = discrete
        self.max_steps = max_steps
        if discrete and with_rule:
            self.action_mask_rule = rule_masks

    def observation_space(self, agent):
        return spaces.Box(-10.0, 10.0, (OBS_DIMS[agent],), np.float32)

    def action_space(self, agent):
        if self.discrete:
            return spaces.Discrete(N_ACTIONS[agent])
        low, high = BOX_BOUNDS[agent]
        return spaces.Box(low, high, (BOX_DIMS[agent],), np.float32)

    def action_mask(self, agent):
        return step_masks(self.t)[agent]

    def _obs(self):
        return {a: (0.1 * self.t + 0.01 * (10 * i + np.arange(OBS_DIMS[a]))).astype(np.float32)
                for i, a in enumerate(self.possible_agents)}

    def reset(self, seed=None, options=None):
        self.agents = list(self.possible_agents)
        self.t = 0
        return self._obs(), {a: {} for a in self.agents}

    def step(self, actions):
        if self.discrete:
            masks = step_masks(self.t)
            adverse = sum(not masks[a][int(actions[a])] for a in AGENTS)
            reward = float(sum(int(actions[a]) == N_ACTIONS[a] - 1 for a in AGENTS))
        else:
            joint = np.concatenate([np.asarray(actions[a], dtype=np.float32).reshape(-1) for a in AGENTS])
            adverse, reward = 0, -float(np.sum((joint - TARGET) ** 2))
        self.t += 1
        done = self.t >= self.max_steps
        out = (self._obs(), {a: reward for a in self.agents}, {a: False for a in self.agents},
               {a: done for a in self.agents}, {a: {"adverse": adverse} for a in self.agents})
        if done:
            self.agents = []
        return out


def step_masks(t: int) -> dict[str, np.ndarray]:
    b = np.array([False, False, True, True]) if t % 2 == 0 else np.array([True, True, False, False])
    return {"a": np.ones(2, dtype=bool), "b": b, "c": np.array([False, True, True])}


def rule_masks(obs: np.ndarray) -> np.ndarray:
    """The joint masks ``[B, 9]`` of global observations (``t`` read from agent a's first observation)."""
    steps = np.rint(np.asarray(obs)[:, 0] * 10).astype(int)
    return np.stack([np.concatenate([step_masks(t)[a] for a in AGENTS]) for t in steps])


def box_env(**kwargs) -> JointEnv:
    return JointEnv(UnequalTeamEnv(discrete=False, **kwargs))


def discrete_env(**kwargs) -> JointEnv:
    return JointEnv(UnequalTeamEnv(discrete=True, **kwargs))


def global_obs(t: np.ndarray) -> np.ndarray:
    """Global observations at steps ``t`` (what the env shows)."""
    env = UnequalTeamEnv()
    rows = []
    for step in np.atleast_1d(t):
        env.t = int(step)
        rows.append(np.concatenate([env._obs()[a] for a in AGENTS]))
    return np.stack(rows).astype(np.float32)


def local_policy(agent: str, action_space: dict, weight: np.ndarray, bias: np.ndarray) -> LocalPolicy:
    """A linear LocalPolicy (no hidden layer) of ``agent``: logits or mean ``weight @ local_obs + bias``."""
    policy = LocalPolicy({"agent": agent, "input_dim": OBS_DIMS[agent], "actor_obs": "local", "agent_id": None,
                          "pi_arch": [], "activation_fn": "Tanh", "action_space": action_space, "use_sde": False,
                          "dist_kwargs": {}})
    import torch as th

    with th.no_grad():
        policy.action_net.weight.copy_(th.as_tensor(weight, dtype=th.float32))
        policy.action_net.bias.copy_(th.as_tensor(bias, dtype=th.float32))
    return policy


def b_copies_its_observation() -> LocalPolicy:
    """Agent b's Box LocalPolicy acting ``(obs_b[1], obs_b[2])``: its own local observation, not another slice."""
    return local_policy("b", {"low": [0.0, 0.0], "high": [2.0, 2.0]}, np.array([[0, 1, 0], [0, 0, 1]]), np.zeros(2))


# ---------------------------------------------------------------------- every expert form
def _joint_target(obs):
    return np.tile(TARGET, (len(obs), 1))


def _dict_target(obs):
    joint = _joint_target(obs)
    return {"c": joint[:, 3:], "a": joint[:, 0], "b": joint[:, 1:3]}  # keys in any order, a's actions flat


class _Predicts:
    def __init__(self, fn):
        self.fn = fn

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self.fn(np.asarray(obs)), state


@pytest.mark.parametrize("form", ["joint callable", "dict callable", "predict joint", "predict dict"])
def test_every_expert_form_is_evaluated_as_the_same_team(form):
    team = {"joint callable": _joint_target, "dict callable": _dict_target, "predict joint": _Predicts(_joint_target),
            "predict dict": _Predicts(_dict_target)}[form]
    result = evaluate_team(box_env(), team, n_episodes=3, seed=0)
    # the expert's actions reach the right agents: any slip (order, a missing agent) costs reward
    np.testing.assert_allclose(result["rewards"], 0.0, atol=1e-10)
    assert result["n_episodes"] == 3 and result["mean_steps"] == 4


def test_a_malformed_expert_is_named():
    with pytest.raises(TypeError, match="callable obs -> actions"):
        evaluate_team(box_env(), 42, n_episodes=1)
    with pytest.raises(ValueError, match=r"no entry for agents \['c'\]"):
        evaluate_team(box_env(), lambda obs: {"a": np.zeros(len(obs)), "b": np.zeros((len(obs), 2))}, n_episodes=1)


# ---------------------------------------------------------------------- LocalPolicy beside experts
def test_a_local_policy_mixed_with_experts_acts_on_its_own_observation():
    team = {"a": _dict_target, "b": b_copies_its_observation(), "c": _Predicts(_joint_target)}
    obs = global_obs(np.arange(4))
    joint, _ = joint_predict(team, obs, box_env().agent_layout)
    np.testing.assert_allclose(joint[:, 0], TARGET[0])
    np.testing.assert_allclose(joint[:, 1:3], obs[:, 3:5])  # b's observations 1 and 2 (global columns 3, 4)
    np.testing.assert_allclose(joint[:, 3:], np.tile(TARGET[3:], (4, 1)))

    result = evaluate_team(box_env(), team, n_episodes=2, seed=0)
    expected = -float(np.sum((obs[:, 3:5] - TARGET[1:3]) ** 2))  # only b differs from the expert
    np.testing.assert_allclose(result["rewards"], [expected, expected], rtol=1e-5)


def test_a_discrete_local_policy_gets_its_part_of_the_masks():
    # b prefers 0, then 1, 2, 3: under its masks it plays 2 at even steps and 0 at odd ones
    b = local_policy("b", {"n": 4}, np.zeros((4, 3)), np.array([3.0, 2.0, 1.0, 0.0]))
    team = {"a": lambda obs: np.ones((len(obs), 3), dtype=np.int64), "b": b, "c": RandomTeam(discrete_env(), 0)}
    obs = global_obs(np.arange(4))
    layout = discrete_env().agent_layout
    joint, _ = joint_predict(team, obs, layout, action_masks=rule_masks(obs))
    np.testing.assert_array_equal(joint[:, 1], [2, 0, 2, 0])
    unmasked, _ = joint_predict(team, obs, layout)
    np.testing.assert_array_equal(unmasked[:, 1], [0, 0, 0, 0])

    assert evaluate_team(discrete_env(), team, n_episodes=3, seed=0, use_action_masks=True)["mean_adverse"] == 0
    assert evaluate_team(discrete_env(), team, n_episodes=3, seed=0)["mean_adverse"] == 2  # b at steps 0 and 2


def test_a_team_of_local_policies_alone():
    a = local_policy("a", {"low": [-1.0], "high": [1.0]}, np.zeros((1, 2)), TARGET[:1])
    c = local_policy("c", {"low": [-3.0] * 3, "high": [-1.0] * 3}, np.zeros((3, 1)), TARGET[3:])
    b = local_policy("b", {"low": [0.0, 0.0], "high": [2.0, 2.0]}, np.zeros((2, 3)), TARGET[1:3])
    result = evaluate_team(make_joint_vec_env(lambda: UnequalTeamEnv(), n_envs=2), {"a": a, "b": b, "c": c},
                           n_episodes=4, seed=0)
    np.testing.assert_allclose(result["rewards"], 0.0, atol=1e-10)


def test_local_policy_misuse_is_named():
    env, b = box_env(), b_copies_its_observation()
    with pytest.raises(TypeError, match=r"LocalPolicy acts for one agent \('b'\).*\{agent: policy\}"):
        evaluate_team(env, b, n_episodes=1)
    with pytest.raises(ValueError, match=r"given for agent 'c' is the LocalPolicy of agent 'b'"):
        evaluate_team(env, {"a": _joint_target, "b": _joint_target, "c": b}, n_episodes=1)
    three = local_policy("b", {"low": [0.0] * 3, "high": [1.0] * 3}, np.zeros((3, 3)), np.zeros(3))
    with pytest.raises(ValueError, match=r"LocalPolicy of agent 'b' has action space Box"):
        evaluate_team(env, {"a": _joint_target, "b": three, "c": _joint_target}, n_episodes=1)


# ---------------------------------------------------------------------- the random team
def test_random_box_team_is_uniform_in_each_agents_bounds_and_seeded():
    team = RandomTeam(box_env(), seed=3)
    obs = global_obs(np.zeros(4000, dtype=int))
    actions, state = team.predict(obs, state="kept")
    assert actions.shape == (4000, 6) and actions.dtype == np.float32 and state == "kept"
    low = np.concatenate([[BOX_BOUNDS[a][0]] * BOX_DIMS[a] for a in AGENTS])
    high = np.concatenate([[BOX_BOUNDS[a][1]] * BOX_DIMS[a] for a in AGENTS])
    assert np.all(actions >= low) and np.all(actions <= high)
    np.testing.assert_allclose(actions.mean(axis=0), (low + high) / 2, atol=0.05)
    np.testing.assert_allclose(actions.min(axis=0), low, atol=0.01)
    np.testing.assert_allclose(actions.max(axis=0), high, atol=0.01)
    np.testing.assert_array_equal(RandomTeam(box_env().agent_layout, seed=3).predict(obs)[0], actions)
    assert not np.array_equal(RandomTeam(box_env(), seed=4).predict(obs)[0], actions)
    assert team.predict(obs[0])[0].shape == (6,)


def test_random_discrete_team_draws_uniformly_over_valid_actions():
    layout = discrete_env().agent_layout
    n = 6000
    obs = global_obs(np.zeros(n, dtype=int))  # step 0: b may play 2 or 3, c 1 or 2
    masked, _ = RandomTeam(layout, seed=0).predict(obs, action_masks=rule_masks(obs))
    free, _ = RandomTeam(layout, seed=0).predict(obs)
    assert masked.dtype == np.int64 and masked.shape == (n, 3)
    for column, allowed in ((0, [0, 1]), (1, [2, 3]), (2, [1, 2])):
        values, counts = np.unique(masked[:, column], return_counts=True)
        assert values.tolist() == allowed
        np.testing.assert_allclose(counts / n, 1 / len(allowed), atol=0.03)
    values, counts = np.unique(free[:, 1], return_counts=True)
    assert values.tolist() == [0, 1, 2, 3]
    np.testing.assert_allclose(counts / n, 0.25, atol=0.03)


def test_random_team_keeps_to_the_envs_masks():
    env = discrete_env()
    # masks passed by evaluate_team, or read from the env's action_mask_rule: never a forbidden action
    assert evaluate_team(env, RandomTeam(env.agent_layout, 0), n_episodes=20, seed=0,
                         use_action_masks=True)["mean_adverse"] == 0
    assert evaluate_team(env, RandomTeam(env, 0), n_episodes=20, seed=0)["mean_adverse"] == 0
    assert evaluate_team(env, RandomTeam(env.agent_layout, 0), n_episodes=20, seed=0)["mean_adverse"] > 0
    ruleless = discrete_env(with_rule=False)
    assert RandomTeam(ruleless, 0).mask_rule is None and RandomTeam(env.parallel_env, 0).mask_rule is not None


def test_random_team_from_an_env_id_reads_its_mask_rule():
    team = RandomTeam("sb3_decairl/OnionSorting-v0", seed=0)
    assert team.agent_layout.agents == ["robot", "human"] and team.mask_rule is not None
    result = evaluate_team(make_joint_vec_env("sb3_decairl/OnionSorting-v0", n_envs=2, seed=0), team, n_episodes=4,
                           seed=0)
    assert result["n_episodes"] == 4


def test_random_team_refusals():
    unbounded = JointEnv(UnequalTeamEnv())
    unbounded.parallel_env.action_space = lambda agent: spaces.Box(-np.inf, np.inf, (BOX_DIMS[agent],), np.float32)
    from sb3_decairl.common.joint_env import layout_of_parallel_env

    with pytest.raises(ValueError, match="finite bounds; the action space of agent 'a'"):
        RandomTeam(layout_of_parallel_env(unbounded.parallel_env), 0)
    team = RandomTeam(discrete_env().agent_layout, 0)
    obs = global_obs(np.zeros(2, dtype=int))
    none_for_c = np.ones((2, 9), dtype=bool)
    none_for_c[1, 6:] = False
    with pytest.raises(ValueError, match="agent 'c' allows no action in row 1"):
        team.predict(obs, action_masks=none_for_c)
    with pytest.raises(ValueError, match=r"action_masks must have shape \[2, 9\]"):
        team.predict(obs, action_masks=np.ones((2, 8), dtype=bool))
    with pytest.raises(ValueError, match="last dimension 6"):
        team.predict(obs[:, :5])


# ---------------------------------------------------------------------- fraction of the way from random to expert
def test_fraction_of_expert():
    assert fraction_of_expert(5.0, 1.0, 9.0) == 0.5
    assert fraction_of_expert(-3.0, 1.0, 9.0) == -0.5 and fraction_of_expert(13.0, 1.0, 9.0) == 1.5
    assert fraction_of_expert({"mean_reward": 2.0}, 0.0, {"mean_reward": 8.0}) == 0.25
    with pytest.raises(ValueError, match="expert's return equals the random team's"):
        fraction_of_expert(1.0, 2.0, 2.0)
    with pytest.raises(ValueError, match="learned's mean return must be finite"):
        fraction_of_expert(float("nan"), 0.0, 1.0)
    with pytest.raises(TypeError, match="'mean_reward'"):
        fraction_of_expert({"rewards": [1.0]}, 0.0, 1.0)
    with pytest.raises(TypeError, match="expert must be a number"):
        fraction_of_expert(1.0, 0.0, "9")


def test_fraction_of_expert_on_the_three_agent_team():
    def run(team):
        return evaluate_team(box_env(), team, n_episodes=10, seed=0)

    expert, random = run(_joint_target), run(RandomTeam(box_env(), 0))
    mixed = run({"a": _joint_target, "b": b_copies_its_observation(), "c": _joint_target})
    assert random["mean_reward"] < mixed["mean_reward"] < expert["mean_reward"]
    assert fraction_of_expert(expert, random, expert) == 1.0 and fraction_of_expert(random, random, expert) == 0.0
    assert 0.0 < fraction_of_expert(mixed, random, expert) < 1.0


@pytest.mark.parametrize("discrete", [False, True])
def test_dec_airl_trains_saves_and_hands_out_local_policies_for_three_agents_of_unequal_sizes(discrete, tmp_path):
    """More than two agents with unequal observation and action sizes: DecAIRL trains (the BC term on), its file
    loads, each agent's policy reads only its own slice, and the learned reward scores joint actions."""
    from sb3_decairl import DecAIRL
    from sb3_decairl.demos import JointDemos

    def expert(obs):
        n = len(obs)
        if not discrete:
            return np.repeat(TARGET[None], n, axis=0)
        t = np.rint(obs[:, 0] * 10).astype(int)
        b = np.where(t % 2 == 0, 3, 1)
        return np.stack([np.full(n, 1), b, np.full(n, 2)], axis=1)

    demos = JointDemos.record(UnequalTeamEnv(discrete=discrete), expert, n_episodes=16, seed=0)
    small = {"n_steps": 16, "batch_size": 32, "n_epochs": 1, "demo_batch_size": 32, "reward_hid_sizes": (8,),
             "policy_kwargs": {"net_arch": {"pi": [8], "vf": [8]}}}
    trainer = DecAIRL(make_joint_vec_env(UnequalTeamEnv, n_envs=2, seed=0, env_kwargs={"discrete": discrete}),
                      demos, seed=0, **small)
    trainer.learn(64)
    trainer.save(tmp_path / "team.zip")
    loaded = DecAIRL.load(tmp_path / "team.zip")
    np.testing.assert_allclose(loaded.reward(demos.obs[:5], demos.acts[:5]), trainer.reward(demos.obs[:5], demos.acts[:5]),
                               atol=1e-6)
    start = 0
    for agent in AGENTS:
        policy = loaded.agent_policy(agent)
        local = demos.obs[:5, start:start + OBS_DIMS[agent]]
        action, _ = policy.predict(local, deterministic=True)
        assert np.asarray(action).shape[0] == 5
        start += OBS_DIMS[agent]
    assert start == demos.obs.shape[1]
