"""Learned behaviour accuracy (LBA): how often each agent's most likely action is the expert's.

The evaluation states and the expert come in as arguments; a policy may be a dict ``{agent: policy}``
(see :mod:`sb3_decairl.evaluation.predictions`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.evaluation.predictions import PolicyLike, _resolve_layout, joint_predict


def lba(
    policy: PolicyLike | Mapping[str, PolicyLike],
    obs: np.ndarray,
    expert_actions: np.ndarray | None = None,
    agent_layout: AgentLayout | None = None,
    action_masks: np.ndarray | None = None,
    *,
    expert: PolicyLike | None = None,
    atol: float | None = None,
) -> dict[str, float]:
    """Learned behaviour accuracy per agent: the fraction of states where the policy's most likely action
    equals the expert's.

    :param policy: the learned policy (or ``{agent: policy}``); asked with ``deterministic=True``
    :param obs: evaluation states, global observations ``[B, global_obs_dim]`` (e.g. the demonstration
        states, or every valid state of a small domain)
    :param expert_actions: the expert's joint actions on ``obs`` ``[B, joint_action_dim]``
    :param agent_layout: the agent layout (taken from ``policy.agent_layout`` when not given)
    :param action_masks: optional joint action masks for the learned policy (and the expert)
    :param expert: instead of ``expert_actions``, an expert policy asked on ``obs`` (deterministic)
    :param atol: Box agents only: an action matches when every component is within ``atol`` of the
        expert's. LBA is defined for Discrete agents; Box agents need an explicit ``atol``.
    :return: ``{agent: accuracy in [0, 1]}``
    """
    agent_layout = _resolve_layout(policy, agent_layout)
    obs = np.asarray(obs, dtype=np.float32)
    if obs.ndim != 2 or obs.shape[0] == 0:
        raise ValueError(f"obs must be a non-empty batch [B, {agent_layout.global_obs_dim}], got shape {obs.shape}")
    agent_layout.check_obs(obs, "obs")
    if not agent_layout.is_discrete and atol is None:
        raise ValueError(
            "LBA compares discrete actions; for Box agents pass atol= (a match is every component within atol)"
        )
    if (expert_actions is None) == (expert is None):
        raise ValueError("give exactly one of expert_actions or expert")
    if expert is not None:
        expert_actions, _ = joint_predict(expert, obs, agent_layout, deterministic=True, action_masks=action_masks)
    expert_actions = np.asarray(expert_actions)
    if expert_actions.ndim == 1 and agent_layout.joint_action_dim == 1:
        expert_actions = expert_actions[:, None]
    if expert_actions.shape != (obs.shape[0], agent_layout.joint_action_dim):
        raise ValueError(
            f"expert_actions must have shape [{obs.shape[0]}, {agent_layout.joint_action_dim}], got {expert_actions.shape}"
        )
    actions, _ = joint_predict(policy, obs, agent_layout, deterministic=True, action_masks=action_masks)
    out = {}
    for agent, sl in zip(agent_layout.agents, agent_layout.action_slices):
        if agent_layout.is_discrete:
            match = actions[:, sl][:, 0] == expert_actions[:, sl][:, 0]
        else:
            match = np.all(np.abs(actions[:, sl] - expert_actions[:, sl]) <= atol, axis=1)
        out[agent] = float(np.mean(match))
    return out


__all__ = ["lba"]
