"""Adverse interactions: interaction states in which no agent waits, over joint states or read from an env step.

Which states are interaction states and which action is the noop come in as arguments; a policy may be a dict
``{agent: policy}`` (see :mod:`sb3_decairl.evaluation.predictions`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.evaluation.predictions import PolicyLike, joint_predict


def _noop_per_agent(agent_layout: AgentLayout, noop_action: int | Mapping[str, int]) -> list[int]:
    if isinstance(noop_action, Mapping):
        missing = [a for a in agent_layout.agents if a not in noop_action]
        if missing:
            raise ValueError(f"noop_action has no entry for agents {missing}")
        return [int(noop_action[a]) for a in agent_layout.agents]
    return [int(noop_action)] * agent_layout.n_agents


def adverse_interaction_mask(
    policy: PolicyLike | Mapping[str, PolicyLike],
    joint_states: np.ndarray,
    agent_layout: AgentLayout,
    is_interaction: Callable[[np.ndarray], np.ndarray] | np.ndarray,
    noop_action: int | Mapping[str, int] = 0,
    action_masks: np.ndarray | None = None,
    deterministic: bool = True,
) -> np.ndarray:
    """Per joint state, whether it is an adverse interaction: an interaction state in which no agent
    waits (every agent's action differs from its noop; for two agents: both act).

    See :func:`adverse_interactions` for the parameters. :return: bool ``[B]``
    """
    if not agent_layout.is_discrete:
        raise ValueError("adverse interactions over joint states need Discrete agents (a noop action)")
    states = np.asarray(joint_states, dtype=np.float32)
    if states.ndim != 2:
        raise ValueError(f"joint_states must have shape [B, {agent_layout.global_obs_dim}], got {states.shape}")
    agent_layout.check_obs(states, "joint_states")
    flags = np.asarray(is_interaction(states) if callable(is_interaction) else is_interaction)
    if flags.shape != (states.shape[0],):
        raise ValueError(f"is_interaction must give one bool per state, shape [{states.shape[0]}], got {flags.shape}")
    actions, _ = joint_predict(policy, states, agent_layout, deterministic=deterministic, action_masks=action_masks)
    noops = np.asarray(_noop_per_agent(agent_layout, noop_action))
    all_act = np.all(actions != noops[None, :], axis=1)
    return flags.astype(bool) & all_act


def adverse_interactions(
    policy: PolicyLike | Mapping[str, PolicyLike],
    joint_states: np.ndarray,
    agent_layout: AgentLayout,
    is_interaction: Callable[[np.ndarray], np.ndarray] | np.ndarray,
    noop_action: int | Mapping[str, int] = 0,
    action_masks: np.ndarray | None = None,
    deterministic: bool = True,
) -> int:
    """Count the joint states that are interaction states in which both agents act (neither waits).

    Onion sorting: over its 2,304 joint combinations of (onion, eef, prediction) per agent.

    :param policy: the team policy (or ``{agent: policy}``)
    :param joint_states: global observations ``[B, global_obs_dim]``
    :param agent_layout: the agent layout (Discrete agents)
    :param is_interaction: a callable on the batch of states returning bool ``[B]``, or that array
    :param noop_action: the waiting action, one for all agents or ``{agent: action}``
    :param action_masks: optional joint action masks passed to the policy
    :param deterministic: use the policy's most likely actions
    """
    return int(
        adverse_interaction_mask(
            policy, joint_states, agent_layout, is_interaction, noop_action, action_masks, deterministic
        ).sum()
    )


def count_adverse(info: Mapping[str, Any], adverse_key: str | Callable[[Mapping[str, Any]], Any] | None = "adverse") -> int:
    """Adverse interactions of one env step, read from the joint env's ``info``.

    With a string key, the step counts the largest value found under that key in ``info`` itself and in
    each agent's ``info["agents"][agent]`` (``True`` counts 1; a flag that both agents report counts
    once; an integer count, e.g. contacts, counts as is). With a callable, its result ``info -> bool/int``.
    ``None`` counts nothing.
    """
    if adverse_key is None:
        return 0
    if callable(adverse_key):
        return int(adverse_key(info))
    values = []
    if adverse_key in info:
        values.append(info[adverse_key])
    agents = info.get("agents")
    if isinstance(agents, Mapping):
        for agent_info in agents.values():
            if isinstance(agent_info, Mapping) and adverse_key in agent_info:
                values.append(agent_info[adverse_key])
    return int(max((int(np.sum(v)) for v in values), default=0))


__all__ = ["adverse_interaction_mask", "adverse_interactions", "count_adverse"]
