"""The forms an expert (or any team policy) may take, brought to one: SB3's ``predict`` returning joint actions.

Recording (:meth:`JointDemos.record <sb3_decairl.demos.joint_demos.JointDemos.record>`) and evaluation
(:func:`~sb3_decairl.evaluation.predictions.joint_predict`, so ``evaluate_team``, ``lba``...) take the same forms:

- an object with SB3's ``predict(obs, state=None, episode_start=None, deterministic=True)`` on batched global
  observations (an expert, a model, a policy);
- a plain callable ``obs -> actions`` on batched global observations;

and either may answer with the joint actions (``[B, joint_action_dim]``, the agents' actions side by side in the
layout's order) or with a PettingZoo-style dict ``{agent: actions}``. :func:`as_expert` gives the first a
``predict`` face, :func:`batched_joint_actions` turns either answer into joint actions ``[B, joint_action_dim]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sb3_decairl.common.agents import AgentLayout


class CallableExpert:
    """A plain callable ``global obs -> actions`` with SB3's ``predict`` face (``state`` is passed through as
    ``None``; ``deterministic`` is the callable's business)."""

    def __init__(self, fn: Any) -> None:
        self.fn = fn

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, None]:
        return self.fn(observation), None


def as_expert(policy: Any) -> Any:
    """``policy`` with SB3's ``predict``: as it is when it has one, a plain callable wrapped (:class:`CallableExpert`).

    :raises TypeError: for anything that has no ``predict`` and is not callable
    """
    if callable(getattr(policy, "predict", None)):
        return policy
    if callable(policy):
        return CallableExpert(policy)
    raise TypeError(
        f"the expert must have SB3's predict(obs, state=None, episode_start=None, deterministic=True) or be a "
        f"callable obs -> actions; got a {type(policy).__name__}"
    )


def batched_joint_actions(actions: Any, n: int, agent_layout: AgentLayout) -> np.ndarray:
    """Joint actions ``[n, joint_action_dim]`` from an expert's answer: joint actions (any shape with ``n *
    joint_action_dim`` entries) or a dict ``{agent: actions}`` (:func:`joint_from_agents`).

    :raises ValueError: naming the expected and the actual shape
    """
    if isinstance(actions, Mapping):
        actions = joint_from_agents(actions, n, agent_layout)
    arr = np.asarray(actions)
    try:
        return arr.reshape(n, agent_layout.joint_action_dim)
    except ValueError as exc:
        raise ValueError(
            f"policy.predict returned actions of shape {arr.shape}; expected {n} joint actions of size "
            f"{agent_layout.joint_action_dim} for agents {agent_layout.agents} (the agents' actions side by side in that order, or "
            f"a dict {{agent: actions}})"
        ) from exc


def joint_from_agents(actions: Mapping[str, Any], n: int, agent_layout: AgentLayout) -> np.ndarray:
    """Joint actions ``[n, joint_action_dim]`` from a PettingZoo-style dict of each agent's actions.

    :raises ValueError: naming the agents without an entry, or an agent whose actions have the wrong size
    """
    missing = [a for a in agent_layout.agents if a not in actions]
    if missing:
        raise ValueError(f"the expert's actions have no entry for agents {missing} (keys {sorted(actions)})")
    widths = [1] * len(agent_layout.agents) if agent_layout.is_discrete else list(agent_layout.action_dims)
    parts = []
    for agent, width in zip(agent_layout.agents, widths):
        value = np.asarray(actions[agent])
        if value.size != n * width:
            raise ValueError(f"the expert's actions of agent {agent!r} have shape {value.shape}; expected {n} actions "
                             f"of size {width}")
        parts.append(value.reshape(n, width))
    return np.concatenate(parts, axis=1)


__all__ = ["CallableExpert", "as_expert", "batched_joint_actions", "joint_from_agents"]
