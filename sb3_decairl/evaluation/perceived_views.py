"""A team whose actors read the global state, evaluated as it would be deployed: each agent acts on the global state
as that agent perceives it.

Dec-AIRL's actors read their own local observation, which already holds what the robot perceives of the human. The
global-state methods (the MMDP ablation, MA-AIRL, Co-GAIL) read the human's slice too, which holds the human's true
state: deployed beside a person, the robot has only its perception of it. An env with a perception model offers
``agent_view_rules`` (:class:`~sb3_decairl.common.env_rules.AgentViewRules`: agent -> global state as that agent
perceives it; the feeding env's robot: :func:`~sb3_decairl.envs.feeding.env.feeding_robot_view`), and :class:`ActorsOnPerceivedStates` gives each agent with a
rule its action on its view.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.deprecation import renamed_argument, renamed_attribute
from sb3_decairl.common.env_rules import AgentViewRules, ViewRule
from sb3_decairl.common.joint_env import agent_layout_of, env_rule


def agent_view_rules(env: Any) -> dict[str, ViewRule]:
    """The :class:`~sb3_decairl.common.env_rules.AgentViewRules` a joint env (through wrappers) or a VecEnv of them
    offers, checked; empty when it has none.

    :raises TypeError: when the env's ``agent_view_rules`` is not a mapping agent -> one-argument rule
    """
    return env_rule(env, AgentViewRules) or {}


class ActorsOnPerceivedStates:
    """``predict`` of a joint policy whose actors read the global state, each agent with a view rule acting on the
    state it perceives: the joint action is the policy's on the true state, with those agents' actions replaced by
    the policy's on their views (the policy's other agents never see the views).

    :param policy: anything with SB3's ``predict`` on global observations (a trainer, DecPPO)
    :param view_rules: agent -> global observation as that agent perceives it
    :param agent_layout: the agent layout (default: the policy's); ``layout=``, its earlier name, is still taken with a
        ``DeprecationWarning``
    """

    layout = renamed_attribute("layout", "agent_layout")

    def __init__(
        self,
        policy: Any,
        view_rules: Mapping[str, ViewRule],
        agent_layout: AgentLayout | None = None,
        *,
        layout: AgentLayout | None = None,
    ) -> None:
        agent_layout = renamed_argument("ActorsOnPerceivedStates", "layout", "agent_layout", layout, agent_layout)
        self.policy = policy
        self.agent_layout = agent_layout_of(policy) if agent_layout is None else agent_layout
        unknown = sorted(set(view_rules) - set(self.agent_layout.agents))
        if unknown:
            raise ValueError(f"view rules for agents {unknown} not in the layout's {list(self.agent_layout.agents)}")
        self.view_rules = dict(view_rules)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        **kwargs: Any,
    ) -> tuple[np.ndarray, Any]:
        """Joint actions (see the class docstring); ``kwargs`` (``action_masks``) go to every call."""
        actions, next_state = self.policy.predict(observation, state, episode_start, deterministic, **kwargs)
        if not self.view_rules:
            return actions, next_state
        parts = list(self.agent_layout.split_actions(np.asarray(actions)))
        for agent, rule in self.view_rules.items():
            viewed, _ = self.policy.predict(rule(np.asarray(observation)), state, episode_start, deterministic, **kwargs)
            parts[self.agent_layout.index(agent)] = self.agent_layout.split_actions(np.asarray(viewed))[self.agent_layout.index(agent)]
        return self.agent_layout.join_actions(parts), next_state
