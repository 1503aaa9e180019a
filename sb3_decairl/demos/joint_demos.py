"""Joint demonstrations of a Dec-MDP team: the container, its validation and sampling.

Recording lives in :mod:`~sb3_decairl.demos.recording`, file formats and converters in
:mod:`~sb3_decairl.demos.formats`, the label noise used by experiments in
:mod:`~sb3_decairl.demos.corruption`, dropping NaN or inf rows in :mod:`~sb3_decairl.demos.nonfinite`;
:class:`JointDemos` offers each as a method.

A :class:`JointDemos` holds ``N`` transitions of the team, row by row, in episode order:

- ``obs`` float32 ``[N, global_obs_dim]``: the global state (the agents' local states concatenated,
  see :class:`~sb3_decairl.common.agents.AgentLayout`);
- ``acts``: the joint action, int64 ``[N, n_agents]`` for Discrete agents, float32
  ``[N, joint_action_dim]`` for Box agents;
- ``next_obs`` float32 ``[N, global_obs_dim]``: the state after the step (at an episode end, the true
  final state, e.g. a VecEnv's ``terminal_observation``);
- ``dones`` bool ``[N]``: the episode ends after this row (terminated *or* truncated, the SB3 ``VecEnv``
  convention); ``truncated`` bool ``[N]``: the episode ended here without reaching a terminal state
  (time limit, or cut short by the recording); ``truncated`` implies ``dones``. ``terminals`` =
  ``dones & ~truncated`` is imitation's ``dones`` (no bootstrap from ``next_obs``);
- ``episode_index`` int64 ``[N]``: the episode each row belongs to, non-decreasing;
- optional ``rewards`` float32 ``[N]`` (the env reward, when known).

Episode structure: rows of one episode are consecutive; a ``done`` row is the last row of its
episode. The last row of an episode may lack a ``done`` flag only in a row subsample
(:meth:`JointDemos.subsample`), where rows of an episode need not be consecutive in time.

Files are ``.npz`` archives (no pickled objects) written atomically; the agent layout is stored as
JSON.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.deprecation import renamed_attribute
from sb3_decairl.common.validation import check_finite_fields, check_in_bounds, field_array
from sb3_decairl.demos import corruption, formats, nonfinite, recording
from sb3_decairl.demos.arrays import BOX_BOUND_RTOL, FORMAT_NAME, FORMAT_VERSION, Trajectory, TransitionBatch, episode_ends

class JointDemos:
    """Demonstrations of a team of agents: global states, joint actions, next states, episode structure.

    :param obs: global observations ``[N, global_obs_dim]``
    :param acts: joint actions, ``[N, n_agents]`` integers (Discrete) or ``[N, joint_action_dim]`` (Box)
    :param next_obs: next global observations ``[N, global_obs_dim]``
    :param dones: the episode ends after this row ``[N]``
    :param episode_index: episode id of each row ``[N]``, non-decreasing
    :param agent_layout: the agent layout the arrays follow
    :param rewards: optional env rewards ``[N]``
    :param truncated: optional ``[N]``: the episode ended here without a terminal state (implies
        ``dones``, e.g. a time limit); all ``False`` when not given, i.e. every episode end is terminal (the
        rule for files written before this field existed)
    :param action_masks: optional bool ``[N, sum_i n_i]`` (Discrete agents): the joint invalid-action mask of
        each row's state, as the demonstrator acted under it (:meth:`record` stores it when the env has masks);
        the discriminator's ``log pi`` of expert rows uses it
    :param validate: check everything on construction (:meth:`validate`)
    """

    def __init__(
        self,
        obs: np.ndarray,
        acts: np.ndarray,
        next_obs: np.ndarray,
        dones: np.ndarray,
        episode_index: np.ndarray,
        agent_layout: AgentLayout,
        rewards: np.ndarray | None = None,
        truncated: np.ndarray | None = None,
        action_masks: np.ndarray | None = None,
        validate: bool = True,
    ) -> None:
        if not isinstance(agent_layout, AgentLayout):
            raise TypeError(f"agent_layout must be an AgentLayout, got {type(agent_layout).__name__}")
        self.agent_layout = agent_layout
        self.obs = field_array("obs", obs, "float")
        self.acts = field_array("acts", acts, "int" if agent_layout.is_discrete else "float")
        self.next_obs = field_array("next_obs", next_obs, "float")
        self.dones = field_array("dones", dones, "bool")
        self.episode_index = field_array("episode_index", episode_index, "int")
        self.rewards = None if rewards is None else field_array("rewards", rewards, "float")
        if truncated is None:
            truncated = np.zeros(self.dones.shape, dtype=bool)
        self.truncated = field_array("truncated", truncated, "bool")
        self.action_masks = None if action_masks is None else field_array("action_masks", action_masks, "bool")
        if validate:
            self.validate()

    #: the earlier name of :attr:`agent_layout` (deprecated, read-only)
    layout = renamed_attribute("layout", "agent_layout")

    # ------------------------------------------------------------------ basics
    def __len__(self) -> int:
        return int(self.obs.shape[0])

    def __repr__(self) -> str:
        return f"JointDemos({len(self)} pairs, {self.n_episodes} episodes, {self.agent_layout})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, JointDemos) or self.agent_layout != other.agent_layout:
            return False
        if (self.rewards is None) != (other.rewards is None):
            return False
        if (self.action_masks is None) != (other.action_masks is None):
            return False
        fields = ["obs", "acts", "next_obs", "dones", "episode_index", "truncated"]
        fields += [f for f in ("rewards", "action_masks") if getattr(self, f) is not None]
        return all(
            getattr(self, f).shape == getattr(other, f).shape and np.array_equal(getattr(self, f), getattr(other, f))
            for f in fields
        )

    __hash__ = None  # type: ignore[assignment]

    @property
    def n_episodes(self) -> int:
        """Number of distinct episodes."""
        return int(len(np.unique(self.episode_index)))

    @property
    def terminals(self) -> np.ndarray:
        """Rows after which the episode reached a terminal state (``dones & ~truncated``)."""
        return self.dones & ~self.truncated

    def agent_obs(self, agent: str | int) -> np.ndarray:
        """One agent's local observations ``[N, d_i]``."""
        return self.agent_layout.local_obs(self.obs, agent)

    def agent_acts(self, agent: str | int) -> np.ndarray:
        """One agent's actions: ``[N]`` (Discrete) or ``[N, a_i]`` (Box)."""
        return self.agent_layout.split_actions(self.acts)[self.agent_layout.index(agent)]

    def as_transitions(self) -> dict[str, np.ndarray]:
        """All fields as a dict of numpy arrays (``rewards`` only when present)."""
        out = {
            "obs": self.obs,
            "acts": self.acts,
            "next_obs": self.next_obs,
            "dones": self.dones,
            "terminals": self.terminals,
            "truncated": self.truncated,
            "episode_index": self.episode_index,
        }
        if self.rewards is not None:
            out["rewards"] = self.rewards
        if self.action_masks is not None:
            out["action_masks"] = self.action_masks
        return out

    def _take(self, idx: np.ndarray, episode_index: np.ndarray | None = None) -> JointDemos:
        """Rows ``idx`` (their episode ids, or ``episode_index``)."""
        return JointDemos(
            self.obs[idx],
            self.acts[idx],
            self.next_obs[idx],
            self.dones[idx],
            self.episode_index[idx] if episode_index is None else episode_index,
            self.agent_layout,
            rewards=None if self.rewards is None else self.rewards[idx],
            truncated=self.truncated[idx],
            action_masks=None if self.action_masks is None else self.action_masks[idx],
        )

    # ------------------------------------------------------------------ validation
    def validate(self) -> None:
        """Check dtypes, shapes against the layout, finiteness, action ranges and episode structure.

        Box actions may exceed their bounds by :data:`BOX_BOUND_RTOL` ``* max(1, |bound|)``. NaN and infinities in
        ``obs``, ``next_obs``, Box ``acts`` and ``rewards`` are refused in one message naming every such field with
        its number of bad rows (:meth:`drop_nonfinite` removes them).

        :raises ValueError: naming the offending field, with the expected and actual shape or value
        """
        agent_layout = self.agent_layout
        n = self.obs.shape[0] if self.obs.ndim >= 1 else 0
        for name, dtype in (("obs", np.float32), ("next_obs", np.float32)):
            arr = getattr(self, name)
            if arr.dtype != dtype:
                raise ValueError(f"{name} must have dtype {np.dtype(dtype)}, got {arr.dtype}")
            if arr.ndim != 2 or arr.shape[1] != agent_layout.global_obs_dim:
                raise ValueError(
                    f"{name} must have shape [N, {agent_layout.global_obs_dim}] (global state of agents {agent_layout.agents} "
                    f"with local sizes {agent_layout.obs_dims}), got {arr.shape}"
                )
        if n == 0:
            raise ValueError("the demonstrations are empty: obs has 0 rows")
        acts_dtype = np.int64 if agent_layout.is_discrete else np.float32
        if self.acts.dtype != acts_dtype:
            raise ValueError(f"acts must have dtype {np.dtype(acts_dtype)}, got {self.acts.dtype}")
        if self.acts.ndim != 2 or self.acts.shape[1] != agent_layout.joint_action_dim:
            raise ValueError(
                f"acts must have shape [N, {agent_layout.joint_action_dim}] (joint action of agents {agent_layout.agents}), "
                f"got {self.acts.shape}"
            )
        one_d = [("dones", bool), ("episode_index", np.int64), ("truncated", bool)]
        if self.rewards is not None:
            one_d.append(("rewards", np.float32))
        for name, dtype in one_d:
            arr = getattr(self, name)
            if arr.dtype != dtype:
                raise ValueError(f"{name} must have dtype {np.dtype(dtype)}, got {arr.dtype}")
            if arr.ndim != 1:
                raise ValueError(f"{name} must be 1-D [N], got shape {arr.shape}")
        for name in ("acts", "next_obs", "dones", "episode_index", "truncated") + (
            ("rewards",) if self.rewards is not None else ()
        ):
            if getattr(self, name).shape[0] != n:
                raise ValueError(f"{name} has {getattr(self, name).shape[0]} rows but obs has {n}")
        check_finite_fields(nonfinite.finite_fields(self), hint=nonfinite.DROP_HINT)
        self._check_obs_range()
        self._check_action_range()
        self._check_masks()
        self._check_episodes()

    def _check_masks(self) -> None:
        masks = self.action_masks
        if masks is None:
            return
        agent_layout = self.agent_layout
        if not agent_layout.is_discrete:
            raise ValueError(f"action_masks exist only for Discrete agents; agents {agent_layout.agents} have Box actions")
        width = int(sum(agent_layout.action_dims))
        if masks.dtype != bool:
            raise ValueError(f"action_masks must have dtype bool, got {masks.dtype}")
        if masks.ndim != 2 or masks.shape != (len(self), width):
            raise ValueError(
                f"action_masks must have shape [N, {width}] = [{len(self)}, {width}] (agents' masks concatenated), "
                f"got {masks.shape}"
            )
        taken = agent_layout.actions_allowed(masks, self.acts)
        if not taken.all():
            row, agent = (int(v) for v in np.argwhere(~taken)[0])
            raise ValueError(
                f"acts of agent {agent_layout.agents[agent]!r} in row {row} is {int(self.acts[row, agent])}, which "
                "action_masks marks invalid"
            )

    def _check_obs_range(self) -> None:
        """``obs`` and ``next_obs`` inside each agent's (finite) observation bounds, up to :data:`BOX_BOUND_RTOL`."""
        agent_layout = self.agent_layout
        for name in ("obs", "next_obs"):
            arr = getattr(self, name)
            for agent, space, sl in zip(agent_layout.agents, agent_layout.obs_spaces, agent_layout.obs_slices):
                check_in_bounds(name, arr[:, sl], space.low, space.high, BOX_BOUND_RTOL, what=f"of agent {agent!r}")

    def _check_action_range(self) -> None:
        agent_layout = self.agent_layout
        if agent_layout.is_discrete:
            for i, (agent, n_act) in enumerate(zip(agent_layout.agents, agent_layout.action_dims)):
                col = self.acts[:, i]
                bad = (col < 0) | (col >= n_act)
                if bad.any():
                    row = int(np.argmax(bad))
                    raise ValueError(
                        f"acts of agent {agent!r} must lie in [0, {n_act}), got {int(col[row])} in row {row}"
                    )
            return
        for agent, space, sl in zip(agent_layout.agents, agent_layout.action_spaces, agent_layout.action_slices):
            check_in_bounds("acts", self.acts[:, sl], space.low, space.high, BOX_BOUND_RTOL, what=f"of agent {agent!r}")

    def _check_episodes(self) -> None:
        ep = self.episode_index
        if (ep < 0).any():
            raise ValueError(f"episode_index must be non-negative, got {int(ep.min())}")
        dec = np.diff(ep) < 0
        if dec.any():
            row = int(np.argmax(dec)) + 1
            raise ValueError(
                f"episode_index must be non-decreasing, got {int(ep[row - 1])} then {int(ep[row])} at row {row}"
            )
        ends = episode_ends(ep)
        mid_done = self.dones & ~ends
        if mid_done.any():
            row = int(np.argmax(mid_done))
            raise ValueError(
                f"dones is True at row {row} but the next row belongs to the same episode {int(ep[row])}; "
                "a done row must end its episode"
            )
        bad_trunc = self.truncated & ~self.dones
        if bad_trunc.any():
            row = int(np.argmax(bad_trunc))
            raise ValueError(f"truncated is True at row {row} where dones is False; truncated implies dones")

    def check_layout(self, agent_layout: AgentLayout, source: str = "the demonstrations") -> None:
        """Raise ``ValueError`` unless these demonstrations follow ``agent_layout`` (same agents in the same order, same
        observation and action spaces), then :meth:`validate` them: an object changed after construction (acts
        set out of range, say) is caught here as a loaded file would be.

        :param source: what the demonstrations are, for the message (a path, ``"demos"``)
        """
        if not isinstance(agent_layout, AgentLayout):
            raise TypeError(f"agent_layout must be an AgentLayout, got {type(agent_layout).__name__}")
        diff = agent_layout.difference(self.agent_layout)
        if diff is not None:
            raise ValueError(f"{source} do not match the env's agent layout: they have {diff}")
        try:
            self.validate()
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from exc

    # ------------------------------------------------------------------ recording (recording.py)
    @classmethod
    def record(
        cls,
        env: Any,
        policy: Any,
        n_pairs: int | None = None,
        n_episodes: int | None = None,
        seed: int | None = None,
        deterministic: bool = True,
        progress_bar: bool = False,
    ) -> JointDemos:
        """Roll out ``policy`` on a joint env and record the team's transitions (with the env's action masks).

        See :func:`~sb3_decairl.demos.recording.record_demos` for the arguments.
        """
        return recording.record_demos(cls, env, policy, n_pairs=n_pairs, n_episodes=n_episodes, seed=seed,
                                      deterministic=deterministic, progress_bar=progress_bar)

    # ------------------------------------------------------------------ files and converters (formats.py)
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write a compressed ``.npz`` without pickled objects, atomically (:func:`~sb3_decairl.demos.formats.save_npz`)."""
        formats.save_npz(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str], agent_layout: AgentLayout | None = None) -> JointDemos:
        """Read and validate a file written by :meth:`save` (:func:`~sb3_decairl.demos.formats.load_npz`)."""
        return formats.load_npz(cls, path, agent_layout=agent_layout)

    @classmethod
    def from_trajectories(cls, trajectories: Sequence[Any], agent_layout: AgentLayout) -> JointDemos:
        """From imitation-style trajectories (:func:`~sb3_decairl.demos.formats.from_trajectories`)."""
        return formats.from_trajectories(cls, trajectories, agent_layout)

    def to_trajectories(self) -> list[Any]:
        """One trajectory per episode, imitation's types where installed (:func:`~sb3_decairl.demos.formats.to_trajectories`)."""
        return formats.to_trajectories(self)

    @classmethod
    def from_agent_arrays(
        cls,
        agent_layout: AgentLayout,
        agent_obs: Mapping[str, np.ndarray],
        agent_acts: Mapping[str, np.ndarray],
        episode_index: np.ndarray | None = None,
        dones: np.ndarray | None = None,
        rewards: np.ndarray | None = None,
    ) -> JointDemos:
        """From per-agent state and action columns (:func:`~sb3_decairl.demos.formats.from_agent_arrays`)."""
        return formats.from_agent_arrays(cls, agent_layout, agent_obs, agent_acts, episode_index=episode_index, dones=dones, rewards=rewards)

    @staticmethod
    def csv_columns(agent_layout: AgentLayout) -> list[str]:
        """The column names of the per-agent CSV format (:func:`~sb3_decairl.demos.formats.csv_columns`)."""
        return formats.csv_columns(agent_layout)

    @classmethod
    def from_agent_csv(cls, agent_layout: AgentLayout, paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]]) -> JointDemos:
        """Read per-agent CSV files (:func:`~sb3_decairl.demos.formats.from_agent_csv`)."""
        return formats.from_agent_csv(cls, agent_layout, paths)

    def to_agent_csv(self, path: str | os.PathLike[str]) -> None:
        """Write the per-agent CSV format, atomically (:func:`~sb3_decairl.demos.formats.to_agent_csv`)."""
        formats.to_agent_csv(self, path)

    # ------------------------------------------------------------------ NaN and inf (nonfinite.py)
    def nonfinite_rows(self) -> np.ndarray:
        """Bool ``[N]``: the rows holding NaN or an infinity in ``obs``, ``next_obs``, Box ``acts`` or ``rewards``
        (:func:`~sb3_decairl.demos.nonfinite.nonfinite_row_mask`); useful on demonstrations built with
        ``validate=False``."""
        return nonfinite.nonfinite_row_mask(self)

    def drop_nonfinite(self, by: str = "row") -> JointDemos:
        """These demonstrations without the rows holding NaN or inf (``by="row"``: an episode they cut is split
        there, the part before ending truncated) or without the whole episodes holding one (``by="episode"``),
        validated (:func:`~sb3_decairl.demos.nonfinite.drop_nonfinite`).

        For demonstrations that :meth:`validate` refuses for NaN or inf: build them with ``validate=False`` first,
        e.g. ``JointDemos(obs, acts, next_obs, dones, episode_index, agent_layout, validate=False).drop_nonfinite()``.
        """
        return nonfinite.drop_nonfinite(self, by=by)

    # ------------------------------------------------------------------ data-size studies
    def subsample(self, n_pairs: int, seed: int | None = None) -> JointDemos:
        """A random subset of ``n_pairs`` rows (without replacement, kept in their original order).

        Each row keeps its ``next_obs``, ``dones``, ``truncated`` and episode id, so the result is a valid
        set of transitions; episodes may have gaps. The same seed gives the same subset.
        """
        if not 1 <= n_pairs <= len(self):
            raise ValueError(f"n_pairs must be in [1, {len(self)}], got {n_pairs}")
        rng = np.random.default_rng(seed)
        idx = np.sort(rng.choice(len(self), size=n_pairs, replace=False))
        return self._take(idx)

    def episodes(self, k: int, seed: int | None = None) -> JointDemos:
        """``k`` whole episodes: the first ``k`` when ``seed`` is ``None``, else ``k`` drawn at random."""
        ids = np.unique(self.episode_index)
        if not 1 <= k <= len(ids):
            raise ValueError(f"k must be in [1, {len(ids)}] (number of episodes), got {k}")
        chosen = ids[:k] if seed is None else np.sort(np.random.default_rng(seed).choice(ids, size=k, replace=False))
        return self._take(np.flatnonzero(np.isin(self.episode_index, chosen)))

    def repeat_episodes(self, episodes: Sequence[int] | np.ndarray, times: int) -> JointDemos:
        """These demonstrations with each of ``episodes`` held ``times`` times: the rows as they are, then ``times - 1``
        rounds of copies of those episodes (in the order of their ids), each copy an episode of its own with a new id
        after the largest. A way to weigh up a mode the demonstrations hold rarely (a start the expert seldom takes),
        for every consumer of the rows (the behaviour-cloning warm start and term, the discriminator) alike. An id
        given twice counts once; no ids give a copy of the demonstrations. Split by episodes (:meth:`split_episodes`)
        before, not after: a copy is an episode of its own.

        :param episodes: ids of ``episode_index`` (integers, each an episode of these demonstrations)
        :param times: how many times each is held, >= 1 (1: the demonstrations as they are)
        :raises ValueError: for ids that are not integers or not episodes of these demonstrations, or ``times < 1``
        """
        if isinstance(times, bool) or not isinstance(times, (int, np.integer)) or times < 1:
            raise ValueError(f"times must be an integer >= 1, got {times!r}")
        given = np.asarray(episodes)
        if given.ndim != 1 or (len(given) and (given.dtype == bool or not np.issubdtype(given.dtype, np.integer))):
            raise ValueError(f"episodes must be a flat sequence of integer episode ids, got {episodes!r}"[:200])
        ids = np.unique(given.astype(np.int64))
        unknown = np.setdiff1d(ids, self.episode_index)
        if len(unknown):
            raise ValueError(f"episodes {unknown[:5].tolist()} are not episodes of these demonstrations")
        copies = [np.flatnonzero(self.episode_index == episode) for episode in ids]
        rows, index, next_id = [np.arange(len(self))], [np.asarray(self.episode_index)], int(self.episode_index.max()) + 1
        for _ in range(int(times) - 1):
            for copy in copies:
                rows.append(copy)
                index.append(np.full(len(copy), next_id, dtype=np.asarray(self.episode_index).dtype))
                next_id += 1
        return self._take(np.concatenate(rows), np.concatenate(index))

    def split_episodes(self, held_out_fraction: float, seed: int | None = None) -> tuple[JointDemos, JointDemos]:
        """Split by whole episodes into ``(train, held_out)``, ``held_out`` holding about ``held_out_fraction``
        of the episodes (at least one, and at least one left to train on).

        :param held_out_fraction: in ``(0, 1)``
        :param seed: which episodes are held out (``None``: the last ones)
        """
        if not 0.0 < float(held_out_fraction) < 1.0:
            raise ValueError(f"held_out_fraction must lie in (0, 1), got {held_out_fraction}")
        ids = np.unique(self.episode_index)
        if len(ids) < 2:
            raise ValueError(f"splitting by episodes needs at least 2 episodes, the demonstrations have {len(ids)}")
        k = int(min(len(ids) - 1, max(1, round(held_out_fraction * len(ids)))))
        chosen = ids[-k:] if seed is None else np.random.default_rng(seed).choice(ids, size=k, replace=False)
        held = np.isin(self.episode_index, chosen)
        return self._take(np.flatnonzero(~held)), self._take(np.flatnonzero(held))

    def sample(
        self, batch_size: int, rng: np.random.Generator | int | None = None, replace: bool = False
    ) -> TransitionBatch:
        """Draw a batch of transitions (e.g. expert batches for the discriminator).

        :param batch_size: number of rows
        :param rng: a numpy ``Generator`` or a seed
        :param replace: draw with replacement (required when ``batch_size > len(self)``)
        """
        if batch_size < 1:
            raise ValueError(f"batch_size must be at least 1, got {batch_size}")
        if not replace and batch_size > len(self):
            raise ValueError(f"batch_size {batch_size} exceeds the {len(self)} demonstration pairs; pass replace=True")
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        idx = gen.choice(len(self), size=batch_size, replace=replace)
        return TransitionBatch(
            obs=self.obs[idx],
            acts=self.acts[idx],
            next_obs=self.next_obs[idx],
            dones=self.dones[idx],
            terminals=self.terminals[idx],
            indices=idx,
            action_masks=None if self.action_masks is None else self.action_masks[idx],
        )

    # ------------------------------------------------------------------ label noise (demo_corruption.py, experiments)
    def corrupt(
        self,
        state_frac: float = 0.0,
        action_frac: float = 0.0,
        seed: int | None = None,
        onehot_blocks: Mapping[str, Sequence[int]] | None = None,
        state_noise_std: float = 0.1,
        action_noise_std: float = 0.1,
        return_indices: bool = False,
    ) -> JointDemos | tuple[JointDemos, np.ndarray, np.ndarray]:
        """Relabel a fraction of the states and actions at random (:func:`~sb3_decairl.demos.corruption.corrupt_demos`)."""
        return corruption.corrupt_demos(self, state_frac, action_frac, seed=seed, onehot_blocks=onehot_blocks,
                                        state_noise_std=state_noise_std, action_noise_std=action_noise_std,
                                        return_indices=return_indices)


__all__ = ["BOX_BOUND_RTOL", "FORMAT_NAME", "FORMAT_VERSION", "JointDemos", "Trajectory", "TransitionBatch"]
