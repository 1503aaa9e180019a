"""The optional env rules as Protocols (sb3_decairl/common/env_rules.py, docs/design.md, 4.1): both domains declare
theirs, a user env's rules are picked up (declared or only implemented), and a rule of the wrong shape is refused
with a message naming the env, the rule, the expected call and what was found."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.utils.env import ParallelEnv

from sb3_decairl import DecAIRL
from sb3_decairl.common.env_rules import (
    ActionMaskRule,
    AgentViewRules,
    PerceptionRule,
    TrueStateRule,
    check_rule,
    rule_attribute,
)
from sb3_decairl.common.joint_env import JointEnv, action_mask_rule, env_rule, make_joint_vec_env
from sb3_decairl.demos import JointDemos
from sb3_decairl.envs.onion import OnionSortingEnv, OnionSortingVecEnv
from sb3_decairl.envs.onion.model import joint_action_masks
from sb3_decairl.evaluation.perceived_views import agent_view_rules


class Reach(ParallelEnv):
    """Two agents move a point each towards the origin (Box actions); the reward is the team's negative distance."""

    metadata = {"name": "reach_rules_test"}
    possible_agents = ["robot", "human"]

    def __init__(self):
        self.agents = []
        self.rng = np.random.default_rng(0)

    def observation_space(self, agent):
        return spaces.Box(-5.0, 5.0, (2,), np.float32)

    def action_space(self, agent):
        return spaces.Box(-1.0, 1.0, (2,), np.float32)

    def reset(self, seed=None, options=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.agents, self.t = list(self.possible_agents), 0
        self.pos = {a: self.rng.uniform(-1, 1, 2).astype(np.float32) for a in self.agents}
        return dict(self.pos), {a: {} for a in self.agents}

    def step(self, actions):
        for a in self.agents:
            self.pos[a] = np.clip(self.pos[a] + 0.1 * np.asarray(actions[a]), -5, 5).astype(np.float32)
        self.t += 1
        reward = -float(sum(np.linalg.norm(p) for p in self.pos.values()))
        done = self.t >= 10
        agents, self.agents = self.agents, [] if done else self.agents
        return dict(self.pos), {a: reward for a in agents}, {a: False for a in agents}, {a: done for a in agents}, \
            {a: {} for a in agents}


def expert(obs):
    return {"robot": -obs[:, :2], "human": -obs[:, 2:]}


class PerceivingReach(Reach, TrueStateRule, PerceptionRule):
    """A user env declaring two rules (the robot perceives the human's point shifted by 0.5); it counts their calls."""

    calls: dict[str, int] = {}

    def true_state_rule(self, global_obs):
        PerceivingReach.calls["true_state_rule"] = PerceivingReach.calls.get("true_state_rule", 0) + 1
        return np.array(global_obs, dtype=np.float32, copy=True)

    def perception_rule(self, global_states, rng):
        PerceivingReach.calls["perception_rule"] = PerceivingReach.calls.get("perception_rule", 0) + 1
        return np.array(global_states, dtype=np.float32, copy=True) + rng.normal(0, 0.01, np.shape(global_states))


class ViewingReach(Reach):
    """A user env with agent views, not declaring the Protocol (the Protocols are structural)."""

    agent_view_rules = {"robot": lambda obs: obs + 0.5}


def test_the_domains_envs_declare_their_rules():
    assert issubclass(OnionSortingEnv, ActionMaskRule) and ActionMaskRule in OnionSortingVecEnv.__mro__
    assert OnionSortingEnv.action_mask_rule is joint_action_masks
    assert isinstance(OnionSortingVecEnv(1, seed=0), ActionMaskRule)
    assert action_mask_rule(OnionSortingVecEnv(1, seed=0)) is joint_action_masks
    assert env_rule(make_joint_vec_env(OnionSortingEnv, n_envs=1, seed=0), ActionMaskRule) is joint_action_masks
    pytest.importorskip("pybullet")
    from sb3_decairl.envs.feeding import FeedingEnv, feeding_robot_view, feeding_true_state

    assert {TrueStateRule, PerceptionRule, AgentViewRules} <= set(FeedingEnv.__mro__)
    venv = make_joint_vec_env(FeedingEnv, n_envs=1, seed=0, env_kwargs={"perception_noise": 0.01})
    assert env_rule(venv, TrueStateRule) is feeding_true_state
    assert env_rule(venv, PerceptionRule).__func__ is FeedingEnv.perceive
    assert agent_view_rules(venv) == {"robot": feeding_robot_view}
    clean = make_joint_vec_env(FeedingEnv, n_envs=1, seed=0)  # no perception model: the rules are None / {}
    assert env_rule(clean, TrueStateRule) is None and env_rule(clean, PerceptionRule) is None
    assert agent_view_rules(clean) == {}


def test_a_user_env_implementing_the_protocols_is_picked_up_by_a_trainer():
    env = PerceivingReach()
    assert isinstance(env, TrueStateRule) and isinstance(env, PerceptionRule) and not isinstance(env, ActionMaskRule)
    demos = JointDemos.record(Reach(), expert, n_pairs=256, seed=0)
    venv = make_joint_vec_env(PerceivingReach, n_envs=2, seed=1)
    assert env_rule(venv, "true_state_rule").__func__ is PerceivingReach.true_state_rule
    PerceivingReach.calls.clear()
    trainer = DecAIRL(venv, demos, seed=0, n_steps=32, batch_size=32, demo_batch_size=32, bc_epochs=1)
    trainer.learn(64)
    # the BC warm start fits the actors on perceived states, the discriminator judges the true ones
    assert PerceivingReach.calls.get("perception_rule", 0) >= 1 and PerceivingReach.calls.get("true_state_rule", 0) >= 1


def test_a_user_env_with_the_rule_but_not_the_base_is_picked_up_too():
    env = ViewingReach()
    assert isinstance(env, AgentViewRules)
    rules = agent_view_rules(make_joint_vec_env(ViewingReach, n_envs=1, seed=0))
    assert list(rules) == ["robot"] and rules["robot"](np.zeros((1, 4), np.float32)).tolist() == [[0.5] * 4]


def _env_with(name, value):
    return type(f"Bad{name.title().replace('_', '')}", (Reach,), {name: value})()


@pytest.mark.parametrize(
    ("name", "value", "match"),
    [
        ("true_state_rule", lambda self, obs, extra: obs, r"cannot be called with 1 argument .*'extra'"),
        ("true_state_rule", lambda self: None, r"cannot be called with 1 argument"),
        ("perception_rule", lambda self, obs: obs, r"perception_rule\(global_states, rng\).*cannot be called with 2"),
        ("action_mask_rule", np.ones((1, 4), bool), r"not callable \(a ndarray\)"),
        ("agent_view_rules", [lambda obs: obs], r"a mapping agent -> rule, but it is a list"),
        ("agent_view_rules", {"robot": lambda obs, rng: obs}, r"the rule of agent 'robot': .*cannot be called"),
    ],
)
def test_a_rule_of_the_wrong_shape_is_refused_with_a_clear_message(name, value, match):
    env = _env_with(name, value)
    protocol = {"true_state_rule": "TrueStateRule", "perception_rule": "PerceptionRule",
                "action_mask_rule": "ActionMaskRule", "agent_view_rules": "AgentViewRules"}[name]
    with pytest.raises(TypeError, match=match) as refused:
        JointEnv(env)
    message = str(refused.value)
    assert message.startswith(f"{name} of {type(env).__name__} must be {name}")
    assert f"sb3_decairl.common.env_rules.{protocol}" in message


def test_a_declared_protocol_without_its_method_is_refused():
    class Forgot(Reach, TrueStateRule):
        pass

    with pytest.raises(TypeError, match="Forgot declares TrueStateRule but does not implement true_state_rule"):
        JointEnv(Forgot())


def test_a_vec_env_with_a_wrong_rule_is_refused_by_the_trainer(onion_demos):
    class ShiftedMasks(OnionSortingVecEnv):
        def action_mask_rule(self, global_obs, agent):  # one argument too many
            return joint_action_masks(global_obs)

    with pytest.raises(TypeError, match="action_mask_rule of ShiftedMasks must be action_mask_rule"):
        DecAIRL(ShiftedMasks(2, seed=0), onion_demos(100), seed=0, n_steps=16, batch_size=16)


def test_rules_are_named_by_protocol_or_attribute():
    assert rule_attribute(TrueStateRule) == rule_attribute("true_state_rule") == "true_state_rule"
    with pytest.raises(ValueError, match="unknown env rule 'reward_rule'"):
        rule_attribute("reward_rule")
    assert check_rule(None, PerceptionRule, "Env") is None and check_rule({}, AgentViewRules, "Env") is None
