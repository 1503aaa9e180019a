"""Asking a policy, or a dict of per-agent policies, for the team's joint actions.

A (team) policy is any form an expert for :meth:`JointDemos.record <sb3_decairl.demos.joint_demos.JointDemos.record>`
may take (:mod:`sb3_decairl.common.expert_forms`, the one adapter both use): an object with SB3's ``predict(obs,
state=None, episode_start=None, deterministic=...)`` on batched global observations, or a plain callable ``obs ->
actions``; either answers with joint actions ``[B, joint_action_dim]`` or a dict ``{agent: actions}``.

Wherever a policy is taken, a dict ``{agent: policy}`` may be given instead (e.g. the human follows the expert and the
robot the learned policy). Each entry is one of those team policies, asked for a joint action of which only its own
agent's part is kept, or one agent's :class:`~sb3_decairl.dec_ppo.local_policy.LocalPolicy` (``DecPPO.agent_policy``,
a trainer's ``policies[agent]``, ``LocalPolicy.load``), which sees only that agent's local observation (the global
state for an actor trained with ``actor_obs="global"``) and that agent's part of the action masks.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.expert_forms import as_expert, batched_joint_actions
from sb3_decairl.common.joint_env import agent_layout_of
from sb3_decairl.common.predict_signature import accepts_action_masks

PolicyLike = Any


def _is_local_policy(policy: Any) -> bool:
    """Whether ``policy`` is one agent's :class:`~sb3_decairl.dec_ppo.local_policy.LocalPolicy`."""
    from sb3_decairl.dec_ppo.local_policy import LocalPolicy  # lazily: dec_ppo imports evaluation

    return isinstance(policy, LocalPolicy)


def _predict_one(
    policy: Any,
    obs: np.ndarray,
    agent_layout: AgentLayout,
    state: Any,
    episode_start: np.ndarray | None,
    deterministic: bool,
    action_masks: np.ndarray | None,
) -> tuple[np.ndarray, Any]:
    """Joint actions ``[B, joint_action_dim]`` of a team policy in any expert form, and its new state."""
    if _is_local_policy(policy):
        raise TypeError(
            f"a LocalPolicy acts for one agent ({policy.agent!r}) on its own observation; give the team as a dict "
            f"{{agent: policy}} with one entry per agent {agent_layout.agents} (e.g. {{{policy.agent!r}: local_policy, "
            "...}) or a trainer's policies"
        )
    expert = as_expert(policy)
    kwargs: dict[str, Any] = {"state": state, "episode_start": episode_start, "deterministic": deterministic}
    if action_masks is not None and accepts_action_masks(expert):
        kwargs["action_masks"] = action_masks
    actions, new_state = expert.predict(obs, **kwargs)
    return batched_joint_actions(actions, obs.shape[0], agent_layout), new_state


def _predict_local(
    policy: Any,
    agent: str,
    obs: np.ndarray,
    agent_layout: AgentLayout,
    deterministic: bool,
    action_masks: np.ndarray | None,
) -> np.ndarray:
    """Agent ``agent``'s actions ``[B, width]`` from its :class:`LocalPolicy` (its local observation, or the global
    state for a global actor; its part of the joint masks).

    :raises ValueError: when the policy is another agent's, or its action space is not the agent's
    """
    i = agent_layout.index(agent)
    if policy.agent != agent:
        raise ValueError(
            f"the policy given for agent {agent!r} is the LocalPolicy of agent {policy.agent!r}; each agent needs "
            "its own (a LocalPolicy's agent is config['agent'])"
        )
    space = agent_layout.action_spaces[i]
    if policy.is_discrete != agent_layout.is_discrete or policy.action_space.shape != space.shape or (
        agent_layout.is_discrete and int(policy.action_space.n) != int(space.n)
    ):
        raise ValueError(f"the LocalPolicy of agent {agent!r} has action space {policy.action_space}; the env's agent "
                         f"has {space}")
    seen = obs if policy.input_is_global else agent_layout.local_obs(obs, i)
    mask = None
    if action_masks is not None and agent_layout.is_discrete:
        start = int(sum(agent_layout.action_dims[:i]))
        joint_masks = np.asarray(action_masks, dtype=bool).reshape(obs.shape[0], -1)
        mask = joint_masks[:, start : start + agent_layout.action_dims[i]]
    actions, _ = policy.predict(seen, deterministic=deterministic, action_mask=mask)
    width = 1 if agent_layout.is_discrete else agent_layout.action_dims[i]
    return np.asarray(actions).reshape(obs.shape[0], width)


def joint_predict(
    policy: PolicyLike | Mapping[str, PolicyLike],
    obs: np.ndarray,
    agent_layout: AgentLayout,
    state: Any = None,
    episode_start: np.ndarray | None = None,
    deterministic: bool = True,
    action_masks: np.ndarray | None = None,
) -> tuple[np.ndarray, Any]:
    """Joint actions ``[B, joint_action_dim]`` of a joint policy or of a per-agent dict of policies.

    :param policy: a team policy in any expert form (SB3's ``predict`` or a plain callable, answering joint
        actions or ``{agent: actions}``), or ``{agent: policy}`` with one entry per agent of the layout: each entry
        a team policy (only its agent's part of its joint action is used) or that agent's ``LocalPolicy`` (on the
        agent's own observation; recurrent state ``None``)
    :param obs: global observations ``[B, global_obs_dim]``
    :param agent_layout: the agent layout
    :param state: recurrent state (a dict per agent for a dict of policies)
    :param episode_start: episode starts ``[B]``
    :param deterministic: most likely actions
    :param action_masks: optional joint masks ``[B, sum(n_i)]``, passed to policies whose ``predict``
        takes ``action_masks`` (sb3-contrib); a ``LocalPolicy`` gets its agent's part
    :raises TypeError: for a ``LocalPolicy`` given as the whole team, or a policy in no expert form
    :raises ValueError: for a dict without one entry per agent, a ``LocalPolicy`` under another agent's name, or
        actions of the wrong shape
    :return: joint actions and the new state
    """
    obs = np.asarray(obs, dtype=np.float32)
    if obs.ndim == 1:
        obs = obs[None]
    agent_layout.check_obs(obs)
    if not isinstance(policy, Mapping):
        return _predict_one(policy, obs, agent_layout, state, episode_start, deterministic, action_masks)
    missing = [a for a in agent_layout.agents if a not in policy]
    extra = [a for a in policy if a not in agent_layout.agents]
    if missing or extra:
        raise ValueError(f"the policy dict must have one policy per agent {agent_layout.agents}; missing {missing}, unexpected {extra}")
    states = dict(state) if isinstance(state, Mapping) else {}
    out = np.zeros((obs.shape[0], agent_layout.joint_action_dim), dtype=np.int64 if agent_layout.is_discrete else np.float32)
    cache: dict[int, tuple[np.ndarray, Any]] = {}
    for agent, sl in zip(agent_layout.agents, agent_layout.action_slices):
        pol = policy[agent]
        if _is_local_policy(pol):
            out[:, sl] = _predict_local(pol, agent, obs, agent_layout, deterministic, action_masks)
            states[agent] = None
            continue
        if id(pol) not in cache:
            cache[id(pol)] = _predict_one(
                pol, obs, agent_layout, states.get(agent), episode_start, deterministic, action_masks
            )
        actions, new_state = cache[id(pol)]
        out[:, sl] = actions[:, sl]
        states[agent] = new_state
    return out, states


def _resolve_layout(policy: Any, agent_layout: AgentLayout | None) -> AgentLayout:
    if agent_layout is not None:
        return agent_layout
    try:
        return agent_layout_of(policy)
    except ValueError as error:
        raise TypeError("pass agent_layout= (the policy does not expose an agent_layout)") from error


__all__ = ["PolicyLike", "accepts_action_masks", "joint_predict"]
