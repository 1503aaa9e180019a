"""Asking a policy, or a dict of per-agent policies, for the team's joint actions.

A policy is anything with SB3's ``predict(obs, state=None, episode_start=None, deterministic=...) -> (joint_actions,
state)`` on batched global observations; wherever a policy is taken, a dict ``{agent: policy}`` may be given instead:
each of those policies is asked for a joint action and only its own agent's part is kept (e.g. the human follows the
expert and the robot the learned policy).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.joint_env import agent_layout_of
from sb3_decairl.common.predict_signature import accepts_action_masks

PolicyLike = Any


def _predict_one(
    policy: Any,
    obs: np.ndarray,
    agent_layout: AgentLayout,
    state: Any,
    episode_start: np.ndarray | None,
    deterministic: bool,
    action_masks: np.ndarray | None,
) -> tuple[np.ndarray, Any]:
    kwargs: dict[str, Any] = {"state": state, "episode_start": episode_start, "deterministic": deterministic}
    if action_masks is not None and accepts_action_masks(policy):
        kwargs["action_masks"] = action_masks
    actions, new_state = policy.predict(obs, **kwargs)
    arr = np.asarray(actions)
    try:
        arr = arr.reshape(obs.shape[0], agent_layout.joint_action_dim)
    except ValueError as exc:
        raise ValueError(
            f"policy.predict returned actions of shape {np.asarray(actions).shape}; expected "
            f"[{obs.shape[0]}, {agent_layout.joint_action_dim}] joint actions for agents {agent_layout.agents}"
        ) from exc
    return arr, new_state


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

    :param policy: a policy with SB3's ``predict``, or ``{agent: policy}`` with one entry per agent of
        the layout; each dict policy predicts a joint action and only its agent's part is used
    :param obs: global observations ``[B, global_obs_dim]``
    :param agent_layout: the agent layout
    :param state: recurrent state (a dict per agent for a dict of policies)
    :param episode_start: episode starts ``[B]``
    :param deterministic: most likely actions
    :param action_masks: optional joint masks ``[B, sum(n_i)]``, passed to policies whose ``predict``
        takes ``action_masks`` (sb3-contrib)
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
