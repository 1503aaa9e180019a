"""How the behaviour-cloning term draws its demonstration rows (``bc_state_weights``; docs/design.md, "The
behaviour-cloning term").

- ``"uniform"``: every usable row equally likely.
- ``"balanced"``: every distinct demonstrated state equally likely (a row's weight is one over the copies of its
  state), so a state the expert passes through rarely (an interaction between the agents) weighs as much as one it
  repeats at every step. A recording error makes a rare state too, so this also weighs up every mislabelled state.
- ``"visited"``: balanced over the demonstrated states the learner itself has reached in its rollouts (the states it
  must act right in), while a row whose state it has never reached keeps the weight of an average row of the
  reached ones. A corrupted state the env never produces is then not weighed up; a rare state the team does reach
  is. Before the first rollout the draws are uniform.

Where no demonstrated state repeats, or where the weights move less than :data:`NEGLIGIBLE_REWEIGHTING` of the
draw mass away from uniform (a continuous task whose learner reaches a handful of demonstrated states exactly, say),
every mode draws uniformly, with the same draws as ``"uniform"``: drawing by weights reads the random stream
differently (``rng.random`` rather than ``rng.integers``), so a reweighting too small to matter would otherwise still
make the run another run, as a change of seed does.
"""

from __future__ import annotations

import numpy as np

#: the ways :meth:`~sb3_decairl.trainers.base.DemoTrainer.bc_term` can draw its rows
BC_STATE_WEIGHTS = ("uniform", "balanced", "visited")
#: total variation distance from uniform below which the draws stay uniform (the same draws as ``"uniform"``)
NEGLIGIBLE_REWEIGHTING = 0.01


def _as_rows(states: np.ndarray) -> np.ndarray:
    """One float32 row per state, with -0.0 made 0.0 (the rows are compared by their bytes, as ``np.unique`` compares
    values)."""
    states = np.asarray(states, dtype=np.float32)
    return np.ascontiguousarray(states.reshape(len(states), -1) + np.float32(0.0))


class BCRowWeights:
    """The draw probabilities of the usable demonstration rows under one ``bc_state_weights`` mode.

    :param mode: one of :data:`BC_STATE_WEIGHTS`
    :param states: the states of the usable rows, one row each (any shape after the first axis)
    """

    def __init__(self, mode: str, states: np.ndarray) -> None:
        if mode not in BC_STATE_WEIGHTS:
            raise ValueError(f"bc_state_weights must be one of {BC_STATE_WEIGHTS}, got {mode!r}")
        self.mode = mode
        self._n_rows = len(states)
        self._repeats = False
        self._keys: dict[bytes, int] = {}
        if mode != "uniform" and self._n_rows:
            distinct, inverse, counts = np.unique(_as_rows(states), axis=0, return_inverse=True, return_counts=True)
            self._repeats = bool(counts.max() > 1)
            self._inverse, self._counts = inverse.reshape(-1), counts
            if self._repeats and mode == "visited":
                self._keys = {row.tobytes(): i for i, row in enumerate(distinct)}
        self._visited = np.zeros(len(self._keys), dtype=bool)
        self._probabilities: np.ndarray | None | bool = False  # False: not computed since the last change
        self._cdf: np.ndarray | None = None

    @property
    def tracks_visits(self) -> bool:
        """Whether rollouts change the draws (``"visited"`` with repeated demonstrated states)."""
        return bool(self._keys)

    def note_visited(self, states: np.ndarray) -> None:
        """Mark the demonstrated states among ``states`` (a rollout's true joint states) as reached by the learner.

        :param states: states, one row each (any shape after the first axis)
        """
        if not self.tracks_visits or len(states) == 0:
            return
        rows = _as_rows(states)
        # one opaque item per row: np.unique over those is several times faster than over rows (axis=0)
        for row in np.unique(rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel()):
            index = self._keys.get(row.tobytes())
            if index is not None and not self._visited[index]:
                self._visited[index] = True
                self._probabilities, self._cdf = False, None

    def visited_states(self) -> np.ndarray:
        """The demonstrated states marked as reached (float32, one row each), for a file to keep."""
        rows = [np.frombuffer(key, dtype=np.float32) for key, i in self._keys.items() if self._visited[i]]
        width = len(next(iter(self._keys), b"")) // 4
        return np.stack(rows) if rows else np.zeros((0, width), dtype=np.float32)

    def probabilities(self) -> np.ndarray | None:
        """The probability of each usable row in a draw (``None``: uniform, also where the weights are within
        :data:`NEGLIGIBLE_REWEIGHTING` of it)."""
        if self._probabilities is False:
            self._probabilities = self._compute()
        return self._probabilities

    def draw(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """``size`` row positions drawn with :meth:`probabilities`: the same numbers as ``rng.integers(n_rows, size)``
        when uniform and as ``rng.choice(n_rows, size, p=probabilities)`` otherwise, whose cumulative sum is kept
        between draws (``choice`` recomputes it at each call, about ten times the cost of the draw itself).

        :param rng: the stream to draw from
        :param size: rows per draw
        """
        probabilities = self.probabilities()
        if probabilities is None:
            return rng.integers(self._n_rows, size=size)
        if self._cdf is None:
            cdf = probabilities.cumsum()
            self._cdf = cdf / cdf[-1]
        return self._cdf.searchsorted(rng.random(size), side="right")

    def _compute(self) -> np.ndarray | None:
        if self.mode == "uniform" or not self._repeats:
            return None
        per_copy = 1.0 / self._counts[self._inverse]
        if self.mode == "balanced":
            weights = per_copy
        else:
            reached = self._visited[self._inverse]
            if not reached.any():
                return None
            # each reached state weighs 1 in all; a row elsewhere weighs as an average row of the reached states
            weights = np.where(reached, per_copy, self._visited.sum() / reached.sum())
        probabilities = weights / weights.sum()
        if 0.5 * np.abs(probabilities - 1.0 / self._n_rows).sum() < NEGLIGIBLE_REWEIGHTING:
            return None
        return probabilities


__all__ = ["BC_STATE_WEIGHTS", "BCRowWeights", "NEGLIGIBLE_REWEIGHTING"]
