"""The pieces of a team's demonstrations that its file formats and converters share: the file format's marker,
one episode and a batch of transitions, and the episode ends of an episode index (see :mod:`sb3_decairl.demos.joint_demos`
for the container itself)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

FORMAT_NAME = "sb3_decairl.JointDemos"
FORMAT_VERSION = 1
REQUIRED_KEYS = ("format", "version", "layout", "obs", "acts", "next_obs", "dones", "episode_index")
#: Tolerance on Box action bounds: ``low - tol <= a <= high + tol`` with ``tol = 1e-5 * max(1, |bound|)``.
BOX_BOUND_RTOL = 1e-5


@dataclass(frozen=True)
class Trajectory:
    """One episode in imitation's ``Trajectory`` shape (without depending on imitation).

    :param obs: observations, length ``T + 1`` (the last one is the state after the final action)
    :param acts: actions, length ``T``
    :param infos: optional per-step info dicts, length ``T``
    :param terminal: whether the episode reached a terminal state (``False``: truncated)
    :param rews: optional rewards, length ``T``
    """

    obs: np.ndarray
    acts: np.ndarray
    infos: Sequence[dict[str, Any]] | None = None
    terminal: bool = True
    rews: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.acts)


@dataclass(frozen=True)
class TransitionBatch:
    """A batch of demonstration transitions drawn by :meth:`JointDemos.sample` (numpy arrays).

    :param obs: global observations ``[B, global_obs_dim]``
    :param acts: joint actions ``[B, joint_action_dim]``
    :param next_obs: next global observations ``[B, global_obs_dim]``
    :param dones: episode ended after this row ``[B]``
    :param terminals: episode reached a terminal state after this row (``dones & ~truncated``) ``[B]``
    :param indices: the rows drawn ``[B]``
    :param action_masks: the joint action masks the demonstrator acted under ``[B, sum_i n_i]``, if recorded
    """

    obs: np.ndarray
    acts: np.ndarray
    next_obs: np.ndarray
    dones: np.ndarray
    terminals: np.ndarray
    indices: np.ndarray
    action_masks: np.ndarray | None = None


def episode_ends(episode_index: np.ndarray) -> np.ndarray:
    """Whether each row is the last of its episode (the next row has another index, or there is none)."""
    ends = np.ones(len(episode_index), dtype=bool)
    ends[:-1] = episode_index[1:] != episode_index[:-1]
    return ends
