"""Demonstrations from whatever a user hands a trainer: :class:`JointDemos`, a ``.npz`` path, or imitation's types."""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from typing import Any

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.demos import JointDemos
from sb3_decairl.interop.imitation import joint_demos_from_imitation


def as_joint_demos(demos: JointDemos | str | os.PathLike | Iterable[Any] | Any, agent_layout: AgentLayout,
                   source: str = "demos") -> JointDemos:
    """Accept demonstrations as :class:`JointDemos`, a path to a ``.npz``, imitation's ``Transitions`` /
    ``TransitionsWithRew``, or a sequence or iterable (generator) of imitation-style trajectories (``Trajectory`` /
    ``TrajectoryWithRew``); the conversion rules are in :mod:`sb3_decairl.interop.imitation`.

    A :class:`JointDemos` handed over is checked as a loaded file is (:meth:`JointDemos.check_layout`): the env's
    agents in the same order, the same spaces, and every field valid now (arrays changed after construction too).

    :param source: what the messages call them (the argument's name)
    :raises ValueError: naming the field, for demonstrations that do not fit the env
    :raises TypeError: for anything that is not demonstrations
    """
    if isinstance(demos, JointDemos):
        demos.check_layout(agent_layout, source=source)
        return demos
    if isinstance(demos, (str, os.PathLike)):
        return JointDemos.load(demos, agent_layout=agent_layout)
    if isinstance(demos, Sequence) and len(demos) == 0:
        raise TypeError("demos must be non-empty demonstrations, got an empty sequence")
    try:
        return joint_demos_from_imitation(demos, agent_layout)
    except TypeError as exc:
        raise TypeError(
            f"{source} must be JointDemos, a path to a .npz written by JointDemos.save, imitation Transitions, or a "
            f"non-empty sequence or iterable of imitation-style trajectories (with obs, acts, terminal), got "
            f"{type(demos).__name__} ({exc})"
        ) from exc
