"""Joint actions drawn uniformly in each agent's action space (over its valid actions under masks), with their density.

The learned-reward checks draw them as alternatives to the expert's action; DecAIRL's ``uniform_negatives`` draws
them as extra negatives of the discriminator, where their log-density enters the logit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: a Box bound beyond this magnitude is clipped to it before drawing (an unbounded space has no uniform density)
BOX_BOUND = 1e3


def box_bounds(agent_layout: Any) -> tuple[np.ndarray, np.ndarray]:
    """The joint action box of Box agents, each bound clipped to ``+-BOX_BOUND``: ``(lows, highs)`` ``[joint_action_dim]``."""
    lows = np.concatenate([np.broadcast_to(s.low, s.shape).reshape(-1) for s in agent_layout.action_spaces])
    highs = np.concatenate([np.broadcast_to(s.high, s.shape).reshape(-1) for s in agent_layout.action_spaces])
    return np.clip(lows, -BOX_BOUND, BOX_BOUND).astype(np.float64), np.clip(highs, -BOX_BOUND, BOX_BOUND).astype(np.float64)


def valid_actions(agent_layout: Any, masks: np.ndarray | None, n: int) -> np.ndarray:
    """Which of each Discrete agent's actions are valid, ``[n, sum_i n_i]`` bool (all where ``masks`` is ``None``)."""
    width = int(sum(agent_layout.action_dims))
    return np.ones((n, width), dtype=bool) if masks is None else np.asarray(masks, dtype=bool).reshape(n, width)


def uniform_joint_actions(
    agent_layout: Any, masks: np.ndarray | None, n: int, n_draws: int, rng: np.random.Generator
) -> np.ndarray:
    """``n_draws`` joint actions per row, drawn independently per agent, uniformly: over the agent's valid actions
    (Discrete; an agent with none valid draws its last action) or in its action box (Box).

    :param masks: joint masks ``[n, sum_i n_i]`` of Discrete agents, or ``None``
    :return: ``[n, n_draws, joint_action_dim]`` (int64 for Discrete agents, float32 for Box ones)
    """
    if not agent_layout.is_discrete:
        lows, highs = box_bounds(agent_layout)
        return rng.uniform(lows, highs, size=(n, n_draws, len(lows))).astype(np.float32)
    dims = list(agent_layout.action_dims)
    offsets = np.cumsum([0, *dims[:-1]])
    valid = valid_actions(agent_layout, masks, n)
    out = np.empty((n, n_draws, len(dims)), dtype=np.int64)
    for j, (d, off) in enumerate(zip(dims, offsets)):
        p = valid[:, off : off + d].astype(np.float64)
        p /= np.maximum(p.sum(axis=1, keepdims=True), 1.0)
        cum = np.cumsum(p, axis=1)
        u = rng.random((n, n_draws, 1))
        out[:, :, j] = np.minimum((u > cum[:, None, :]).sum(axis=-1), d - 1)
    return out


def uniform_log_density(agent_layout: Any, masks: np.ndarray | None, n: int) -> np.ndarray:
    """The log-density of :func:`uniform_joint_actions`' draw at each of ``n`` rows, ``[n]``: minus the log of the number
    of valid joint actions (Discrete; an agent with no valid action counts one), or of the clipped box's volume (Box).
    """
    if not agent_layout.is_discrete:
        lows, highs = box_bounds(agent_layout)
        return np.full(n, -float(np.sum(np.log(np.maximum(highs - lows, 1e-12)))))
    dims = list(agent_layout.action_dims)
    offsets = np.cumsum([0, *dims[:-1]])
    valid = valid_actions(agent_layout, masks, n)
    counts = [np.maximum(valid[:, off : off + d].sum(axis=1), 1) for d, off in zip(dims, offsets)]
    return -np.sum(np.log(np.stack(counts, axis=1)), axis=1)
