"""Demonstrations with NaN or inf values: which rows hold them, and the demonstrations without those rows or without
their episodes.

:class:`~sb3_decairl.demos.joint_demos.JointDemos` refuses NaN and infinities in ``obs``, ``next_obs``, Box ``acts``
and ``rewards`` (naming each such field with its number of bad rows); build the container with ``validate=False``
and call :meth:`JointDemos.drop_nonfinite <sb3_decairl.demos.joint_demos.JointDemos.drop_nonfinite>` to keep the rest.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from sb3_decairl.common.validation import nonfinite_rows

if TYPE_CHECKING:
    from sb3_decairl.demos import JointDemos

#: what :meth:`JointDemos.validate` says about NaN or inf, after naming the fields
DROP_HINT = ("JointDemos(..., validate=False).drop_nonfinite(by='row') drops those rows, by='episode' the episodes "
             "that hold them")


def finite_fields(demos: JointDemos) -> dict[str, np.ndarray]:
    """The fields that must be finite, by name: ``obs``, ``next_obs``, ``acts`` (Box agents; integer actions always
    are) and ``rewards`` (when present)."""
    fields = {"obs": demos.obs, "next_obs": demos.next_obs}
    if not demos.agent_layout.is_discrete:
        fields["acts"] = demos.acts
    if demos.rewards is not None:
        fields["rewards"] = demos.rewards
    return fields


def nonfinite_row_mask(demos: JointDemos) -> np.ndarray:
    """Bool ``[N]``: the rows holding NaN or an infinity in any of :func:`finite_fields`.

    :raises ValueError: when the fields do not all have ``len(obs)`` rows
    """
    n = len(demos.obs)
    bad = np.zeros(n, dtype=bool)
    for name, arr in finite_fields(demos).items():
        rows = nonfinite_rows(arr)
        if rows.shape != (n,):
            raise ValueError(f"{name} has {rows.shape[0]} rows but obs has {n}")
        bad |= rows
    return bad


def drop_nonfinite(demos: JointDemos, by: str = "row") -> JointDemos:
    """The demonstrations without the rows holding NaN or inf (``by="row"``) or without the whole episodes holding
    such a row (``by="episode"``), validated.

    ``by="episode"`` keeps the other episodes as they are (their ids too). ``by="row"`` keeps episode boundaries
    consistent: an episode a dropped row cuts is split there, so each episode stays a run of consecutive steps; the
    row before a dropped row ends its part (``dones=True``, ``truncated=True``: cut short, not terminal, so no row is
    taken for a terminal one), the row after it starts a new episode (mid-way through the original one), and the
    episodes are numbered ``0, 1, ...`` in order. Each kept row keeps its own fields (``next_obs``, ``action_masks``,
    ``rewards``).

    :param demos: demonstrations, typically built with ``validate=False``
    :param by: ``"row"`` or ``"episode"``
    :raises ValueError: for another ``by``, when nothing is left, or when what is left is invalid for another reason
    """
    if by not in ("row", "episode"):
        raise ValueError(f"by must be 'row' or 'episode', got {by!r}")
    bad = nonfinite_row_mask(demos)
    ep = np.asarray(demos.episode_index)
    if by == "episode":
        keep = ~np.isin(ep, ep[bad])
        if not keep.any():
            raise ValueError(f"every episode holds a row with NaN or inf ({int(bad.sum())} of {len(bad)} rows); "
                             "nothing is left")
        return _rows(demos, np.flatnonzero(keep), demos.dones, demos.truncated)
    if bad.all():
        raise ValueError(f"every one of the {len(bad)} rows holds NaN or inf; nothing is left")
    same_episode_next = np.zeros(len(bad), dtype=bool)
    same_episode_next[:-1] = ep[1:] == ep[:-1]
    cut_before_drop = ~bad & np.append(bad[1:], False) & same_episode_next  # the row before a dropped one
    dones = np.asarray(demos.dones, dtype=bool) | cut_before_drop
    truncated = np.asarray(demos.truncated, dtype=bool) | cut_before_drop
    starts = np.ones(len(bad), dtype=bool)
    starts[1:] = (ep[1:] != ep[:-1]) | bad[:-1]  # an episode, or the part of one after a dropped row, starts here
    keep = np.flatnonzero(~bad)
    pieces = np.cumsum(starts)[keep]
    _, renumbered = np.unique(pieces, return_inverse=True)
    return _rows(demos, keep, dones, truncated, episode_index=renumbered.astype(np.int64))


def _rows(demos: JointDemos, idx: np.ndarray, dones: np.ndarray, truncated: np.ndarray,
          episode_index: np.ndarray | None = None) -> JointDemos:
    """The demonstrations' rows ``idx`` with ``dones`` and ``truncated`` as given (full length) and the kept rows'
    ``episode_index`` (``None``: their own), validated."""
    return type(demos)(
        demos.obs[idx],
        demos.acts[idx],
        demos.next_obs[idx],
        np.asarray(dones)[idx],
        np.asarray(demos.episode_index)[idx] if episode_index is None else episode_index,
        demos.agent_layout,
        rewards=None if demos.rewards is None else demos.rewards[idx],
        truncated=np.asarray(truncated)[idx],
        action_masks=None if demos.action_masks is None else demos.action_masks[idx],
    )


__all__ = ["DROP_HINT", "drop_nonfinite", "finite_fields", "nonfinite_row_mask"]
