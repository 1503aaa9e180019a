"""Joint demonstrations of a Dec-MDP team: record, load, save, convert, validate, subsample, corrupt.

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

import csv
import json
import os
import tempfile
import zipfile
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from pettingzoo.utils.env import ParallelEnv
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from sb3_decairl.common import compat
from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.joint_env import JointEnv, vec_env_mask_getter

FORMAT_NAME = "sb3_decairl.JointDemos"
FORMAT_VERSION = 1
_REQUIRED_KEYS = ("format", "version", "layout", "obs", "acts", "next_obs", "dones", "episode_index")
_OPTIONAL_KEYS = ("rewards", "truncated", "action_masks")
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


# ---------------------------------------------------------------------- env helpers
def get_agent_layout(env: Any) -> AgentLayout:
    """The :class:`AgentLayout` of a joint gymnasium env (through wrappers) or of a ``VecEnv`` of them."""
    layout = getattr(env, "agent_layout", None)
    if isinstance(layout, AgentLayout):
        return layout
    if isinstance(env, VecEnv):
        try:
            layout = env.get_attr("agent_layout")[0]
        except (AttributeError, IndexError) as exc:
            raise ValueError(f"the VecEnv {type(env).__name__} does not expose an agent_layout") from exc
    elif isinstance(env, gym.Env):
        try:
            layout = env.get_wrapper_attr("agent_layout")
        except AttributeError as exc:
            raise ValueError(
                f"the env {env} has no agent_layout; wrap a PettingZoo ParallelEnv in JointEnv"
            ) from exc
    if not isinstance(layout, AgentLayout):
        raise ValueError(f"the env {type(env).__name__} has no AgentLayout (agent_layout={layout!r})")
    return layout


def as_joint_vec_env(env: Any) -> tuple[VecEnv, AgentLayout]:
    """A ``VecEnv`` view of ``env`` and its agent layout.

    :param env: a ``VecEnv`` of joint envs (returned as is), a joint gymnasium env (wrapped in a
        one-env ``DummyVecEnv``; the env itself is not copied), a PettingZoo ``ParallelEnv`` (wrapped in
        :class:`JointEnv` first) or a registered gymnasium id (``gymnasium.make``)
    :return: the VecEnv and the layout
    """
    if isinstance(env, str):
        env = gym.make(env)
    if isinstance(env, ParallelEnv):
        env = JointEnv(env)
    if isinstance(env, VecEnv):
        return env, get_agent_layout(env)
    if isinstance(env, gym.Env):
        layout = get_agent_layout(env)
        single = env
        return DummyVecEnv([lambda: single]), layout
    raise TypeError(f"expected a gymnasium env, a VecEnv, a ParallelEnv or an env id, got {type(env).__name__}")


def _batched_actions(actions: Any, n: int, layout: AgentLayout) -> np.ndarray:
    arr = np.asarray(actions)
    try:
        return arr.reshape(n, layout.joint_action_dim)
    except ValueError as exc:
        raise ValueError(
            f"policy.predict returned actions of shape {arr.shape}; expected {n} joint actions of size "
            f"{layout.joint_action_dim} for agents {layout.agents}"
        ) from exc


# ---------------------------------------------------------------------- coercion / validation
def _field_array(name: str, value: Any, kind: str) -> np.ndarray:
    """Convert ``value`` to the dtype of field ``name`` (kind: float, int, bool), refusing lossy conversions."""
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{name} could not be read as an array: {exc}") from exc
    if arr.dtype == object or arr.dtype.kind in "USVMmc":
        raise ValueError(f"{name} must be a numeric array, got dtype {arr.dtype}")
    if kind == "float":
        return arr.astype(np.float32)
    if kind == "int":
        if arr.dtype.kind not in "iu":
            raise ValueError(f"{name} must have an integer dtype, got {arr.dtype}")
        return arr.astype(np.int64)
    if arr.dtype.kind == "b":
        return arr.astype(bool)
    if arr.dtype.kind in "iu" and np.all((arr == 0) | (arr == 1)):
        return arr.astype(bool)
    raise ValueError(f"{name} must be boolean (or integers 0/1), got dtype {arr.dtype}")


def _check_finite(name: str, arr: np.ndarray) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        row = int(np.argwhere(bad)[0][0])
        raise ValueError(f"{name} contains NaN or inf ({int(bad.sum())} values, first in row {row})")


def _last_info_truncated(infos: Sequence[Any] | None) -> bool:
    """Whether the last step's info of a trajectory says the episode hit a time limit (SB3's VecEnv flag)."""
    if infos is None or len(infos) == 0 or not isinstance(infos[-1], Mapping):
        return False
    return bool(infos[-1].get("TimeLimit.truncated", False))


def _episode_ends(episode_index: np.ndarray) -> np.ndarray:
    ends = np.ones(len(episode_index), dtype=bool)
    ends[:-1] = episode_index[1:] != episode_index[:-1]
    return ends


class JointDemos:
    """Demonstrations of a team of agents: global states, joint actions, next states, episode structure.

    :param obs: global observations ``[N, global_obs_dim]``
    :param acts: joint actions, ``[N, n_agents]`` integers (Discrete) or ``[N, joint_action_dim]`` (Box)
    :param next_obs: next global observations ``[N, global_obs_dim]``
    :param dones: the episode ends after this row ``[N]``
    :param episode_index: episode id of each row ``[N]``, non-decreasing
    :param layout: the agent layout the arrays follow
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
        layout: AgentLayout,
        rewards: np.ndarray | None = None,
        truncated: np.ndarray | None = None,
        action_masks: np.ndarray | None = None,
        validate: bool = True,
    ) -> None:
        if not isinstance(layout, AgentLayout):
            raise TypeError(f"layout must be an AgentLayout, got {type(layout).__name__}")
        self.layout = layout
        self.obs = _field_array("obs", obs, "float")
        self.acts = _field_array("acts", acts, "int" if layout.is_discrete else "float")
        self.next_obs = _field_array("next_obs", next_obs, "float")
        self.dones = _field_array("dones", dones, "bool")
        self.episode_index = _field_array("episode_index", episode_index, "int")
        self.rewards = None if rewards is None else _field_array("rewards", rewards, "float")
        if truncated is None:
            truncated = np.zeros(self.dones.shape, dtype=bool)
        self.truncated = _field_array("truncated", truncated, "bool")
        self.action_masks = None if action_masks is None else _field_array("action_masks", action_masks, "bool")
        if validate:
            self.validate()

    # ------------------------------------------------------------------ basics
    def __len__(self) -> int:
        return int(self.obs.shape[0])

    def __repr__(self) -> str:
        return f"JointDemos({len(self)} pairs, {self.n_episodes} episodes, {self.layout})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, JointDemos) or self.layout != other.layout:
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
        return self.layout.local_obs(self.obs, agent)

    def agent_acts(self, agent: str | int) -> np.ndarray:
        """One agent's actions: ``[N]`` (Discrete) or ``[N, a_i]`` (Box)."""
        return self.layout.split_actions(self.acts)[self.layout.index(agent)]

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

    def _take(self, idx: np.ndarray) -> JointDemos:
        return JointDemos(
            self.obs[idx],
            self.acts[idx],
            self.next_obs[idx],
            self.dones[idx],
            self.episode_index[idx],
            self.layout,
            rewards=None if self.rewards is None else self.rewards[idx],
            truncated=self.truncated[idx],
            action_masks=None if self.action_masks is None else self.action_masks[idx],
        )

    # ------------------------------------------------------------------ validation
    def validate(self) -> None:
        """Check dtypes, shapes against the layout, finiteness, action ranges and episode structure.

        Box actions may exceed their bounds by :data:`BOX_BOUND_RTOL` ``* max(1, |bound|)``.

        :raises ValueError: naming the offending field, with the expected and actual shape or value
        """
        layout = self.layout
        n = self.obs.shape[0] if self.obs.ndim >= 1 else 0
        for name, dtype in (("obs", np.float32), ("next_obs", np.float32)):
            arr = getattr(self, name)
            if arr.dtype != dtype:
                raise ValueError(f"{name} must have dtype {np.dtype(dtype)}, got {arr.dtype}")
            if arr.ndim != 2 or arr.shape[1] != layout.global_obs_dim:
                raise ValueError(
                    f"{name} must have shape [N, {layout.global_obs_dim}] (global state of agents {layout.agents} "
                    f"with local sizes {layout.obs_dims}), got {arr.shape}"
                )
        if n == 0:
            raise ValueError("the demonstrations are empty: obs has 0 rows")
        acts_dtype = np.int64 if layout.is_discrete else np.float32
        if self.acts.dtype != acts_dtype:
            raise ValueError(f"acts must have dtype {np.dtype(acts_dtype)}, got {self.acts.dtype}")
        if self.acts.ndim != 2 or self.acts.shape[1] != layout.joint_action_dim:
            raise ValueError(
                f"acts must have shape [N, {layout.joint_action_dim}] (joint action of agents {layout.agents}), "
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
        for name in ("obs", "next_obs") + (("rewards",) if self.rewards is not None else ()):
            _check_finite(name, getattr(self, name))
        self._check_action_range()
        self._check_masks()
        self._check_episodes()

    def _check_masks(self) -> None:
        masks = self.action_masks
        if masks is None:
            return
        layout = self.layout
        if not layout.is_discrete:
            raise ValueError(f"action_masks exist only for Discrete agents; agents {layout.agents} have Box actions")
        width = int(sum(layout.action_dims))
        if masks.dtype != bool:
            raise ValueError(f"action_masks must have dtype bool, got {masks.dtype}")
        if masks.ndim != 2 or masks.shape != (len(self), width):
            raise ValueError(
                f"action_masks must have shape [N, {width}] = [{len(self)}, {width}] (agents' masks concatenated), "
                f"got {masks.shape}"
            )
        offsets = np.concatenate([[0], np.cumsum(layout.action_dims)[:-1]]).astype(np.int64)
        taken = np.take_along_axis(masks, self.acts + offsets, axis=1)
        if not taken.all():
            row, agent = (int(v) for v in np.argwhere(~taken)[0])
            raise ValueError(
                f"acts of agent {layout.agents[agent]!r} in row {row} is {int(self.acts[row, agent])}, which "
                "action_masks marks invalid"
            )

    def _check_action_range(self) -> None:
        layout = self.layout
        if layout.is_discrete:
            for i, (agent, n_act) in enumerate(zip(layout.agents, layout.action_dims)):
                col = self.acts[:, i]
                bad = (col < 0) | (col >= n_act)
                if bad.any():
                    row = int(np.argmax(bad))
                    raise ValueError(
                        f"acts of agent {agent!r} must lie in [0, {n_act}), got {int(col[row])} in row {row}"
                    )
            return
        _check_finite("acts", self.acts)
        for agent, space, sl in zip(layout.agents, layout.action_spaces, layout.action_slices):
            part = self.acts[:, sl].astype(np.float64)
            low, high = space.low.astype(np.float64), space.high.astype(np.float64)
            tol_low = BOX_BOUND_RTOL * np.maximum(1.0, np.abs(np.where(np.isfinite(low), low, 0.0)))
            tol_high = BOX_BOUND_RTOL * np.maximum(1.0, np.abs(np.where(np.isfinite(high), high, 0.0)))
            bad = (part < low - tol_low) | (part > high + tol_high)
            if bad.any():
                row, col = (int(v) for v in np.argwhere(bad)[0])
                raise ValueError(
                    f"acts of agent {agent!r} must lie in [{low[col]}, {high[col]}], got {part[row, col]} "
                    f"in row {row}, component {col}"
                )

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
        ends = _episode_ends(ep)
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

    def check_layout(self, layout: AgentLayout) -> None:
        """Raise ``ValueError`` unless these demonstrations follow ``layout``."""
        if layout != self.layout:
            raise ValueError(f"the demonstrations' layout {self.layout} does not match the expected layout {layout}")

    # ------------------------------------------------------------------ recording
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
        """Roll out ``policy`` on a joint env and record the team's transitions.

        Recording stops as soon as either limit is reached. With ``n_episodes``, only complete episodes
        are kept; a ``VecEnv`` with ``k`` envs records ``(n_episodes + i) // k`` episodes in env ``i``
        (as SB3's ``evaluate_policy``), so short episodes are not favoured. With ``n_pairs``, exactly
        ``n_pairs`` rows are kept: episodes in the order they end, then the running ones in env order;
        an episode cut short has its last row marked ``dones=True, truncated=True``.
        Rewards come from the env; where the env has invalid-action masks, each row's joint mask is kept in
        ``action_masks``. Episode ends of a ``VecEnv`` take ``next_obs`` from
        ``infos[i]["terminal_observation"]`` and ``truncated`` from ``infos[i]["TimeLimit.truncated"]``.

        :param env: a joint gymnasium env, a ``VecEnv`` of them, a PettingZoo ``ParallelEnv`` or a
            registered env id (see :func:`as_joint_vec_env`)
        :param policy: anything with SB3's ``predict(obs, state=None, episode_start=None, deterministic=...)``
            on batched global observations (an expert, a model, a policy)
        :param n_pairs: number of state-action pairs to record
        :param n_episodes: number of complete episodes to record
        :param seed: seeds the env's first reset (``VecEnv.seed``); the same seed, env and policy give the
            same demonstrations. A stochastic policy must be seeded by the caller.
        :param deterministic: passed to ``predict``
        :param progress_bar: show a tqdm progress bar
        """
        if n_pairs is None and n_episodes is None:
            raise ValueError("record needs n_pairs or n_episodes (or both)")
        if n_pairs is not None and n_pairs < 1:
            raise ValueError(f"n_pairs must be at least 1, got {n_pairs}")
        if n_episodes is not None and n_episodes < 1:
            raise ValueError(f"n_episodes must be at least 1, got {n_episodes}")
        vec_env, layout = as_joint_vec_env(env)
        n_envs = vec_env.num_envs
        quota = None if n_episodes is None else np.array([(n_episodes + i) // n_envs for i in range(n_envs)])
        done_counts = np.zeros(n_envs, dtype=int)
        running: list[list[tuple[Any, ...]]] = [[] for _ in range(n_envs)]
        finished: list[list[tuple[Any, ...]]] = []
        finished_rows = 0
        bar = None
        if progress_bar:
            from tqdm.auto import tqdm

            bar = tqdm(total=n_pairs if n_pairs is not None else n_episodes, unit="pairs" if n_pairs else "episodes")
        if seed is not None:
            vec_env.seed(seed)
        obs = vec_env.reset()
        state = None
        episode_start = np.ones(n_envs, dtype=bool)

        def enough() -> bool:
            if quota is not None and np.all(done_counts >= quota):
                return True
            if n_pairs is not None:
                active = sum(len(r) for i, r in enumerate(running) if quota is None or done_counts[i] < quota[i])
                return finished_rows + active >= n_pairs
            return False

        get_masks = vec_env_mask_getter(vec_env, layout)
        while not enough():
            masks = get_masks() if get_masks is not None else np.ones((n_envs, 0), dtype=bool)
            actions, state = policy.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)
            actions = _batched_actions(actions, n_envs, layout)
            step_actions = actions if layout.is_discrete else actions.astype(np.float32)
            new_obs, rewards, dones, infos = vec_env.step(step_actions)
            for i in range(n_envs):
                if quota is not None and done_counts[i] >= quota[i]:
                    continue
                nxt = new_obs[i]
                trunc = False
                if dones[i]:
                    nxt = infos[i].get("terminal_observation", nxt)
                    trunc = bool(infos[i].get("TimeLimit.truncated", False))
                running[i].append(
                    (obs[i].copy(), actions[i].copy(), np.asarray(nxt).copy(), float(rewards[i]), bool(dones[i]), trunc, masks[i].copy())
                )
                if bar is not None and n_pairs is not None:
                    bar.update(1)
                if dones[i]:
                    finished.append(running[i])
                    finished_rows += len(running[i])
                    running[i] = []
                    done_counts[i] += 1
                    if bar is not None and n_pairs is None:
                        bar.update(1)
            obs = new_obs
            episode_start = np.asarray(dones, dtype=bool)
        if bar is not None:
            bar.close()
        episodes = list(finished)
        if n_pairs is not None:
            episodes += [r for i, r in enumerate(running) if r and (quota is None or done_counts[i] < quota[i])]
        return cls._from_episode_rows(episodes, layout, n_pairs)

    @classmethod
    def _from_episode_rows(
        cls, episodes: list[list[tuple[Any, ...]]], layout: AgentLayout, n_pairs: int | None
    ) -> JointDemos:
        rows: list[tuple[Any, ...]] = []
        ep_ids: list[int] = []
        ends: list[bool] = []
        truncs: list[bool] = []
        for k, episode in enumerate(episodes):
            if n_pairs is not None and len(rows) >= n_pairs:
                break
            take = episode if n_pairs is None else episode[: n_pairs - len(rows)]
            cut = len(take) < len(episode) or not take[-1][4]
            rows.extend(take)
            ep_ids.extend([k] * len(take))
            ends.extend([False] * (len(take) - 1) + [True])
            truncs.extend([False] * (len(take) - 1) + [cut or bool(take[-1][5])])
        obs, acts, next_obs, rewards, _, _, masks = (np.asarray(col) for col in zip(*rows))
        return cls(
            obs,
            acts,
            next_obs,
            np.asarray(ends),
            np.asarray(ep_ids, dtype=np.int64),
            layout,
            rewards=rewards,
            truncated=np.asarray(truncs),
            action_masks=masks if masks.shape[1] > 0 else None,
        )

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the demonstrations to ``path`` (the exact name given) as a compressed ``.npz``.

        The archive holds a format marker and version, the layout as a JSON string and the arrays; no
        pickled objects. It is written to a temporary file in the same directory and renamed, so a crash
        never leaves a half-written file.
        """
        self.validate()
        path = os.fspath(path)
        arrays: dict[str, np.ndarray] = {
            "format": np.array(FORMAT_NAME),
            "version": np.array(FORMAT_VERSION, dtype=np.int64),
            "layout": np.array(json.dumps(self.layout.to_dict())),
            "obs": self.obs,
            "acts": self.acts,
            "next_obs": self.next_obs,
            "dones": self.dones,
            "episode_index": self.episode_index,
            "truncated": self.truncated,
        }
        for name in ("rewards", "action_masks"):
            if getattr(self, name) is not None:
                arrays[name] = getattr(self, name)
        _atomic_write(path, lambda f: np.savez_compressed(f, **arrays), binary=True)

    @classmethod
    def load(cls, path: str | os.PathLike[str], layout: AgentLayout | None = None) -> JointDemos:
        """Read demonstrations written by :meth:`save` and validate them.

        :param path: the ``.npz`` file
        :param layout: when given, the file's layout must equal it
        :raises FileNotFoundError: when ``path`` does not exist
        :raises ValueError: naming the file, for a foreign, truncated or malformed file, or invalid content
        """
        path = os.fspath(path)
        if not os.path.exists(path):
            raise FileNotFoundError(f"no demonstrations file at {path!r}")
        try:
            data = np.load(path, allow_pickle=False)
            if not isinstance(data, np.lib.npyio.NpzFile):
                raise ValueError("it is a single .npy array, not an .npz archive")
            try:
                keys = set(data.files)
                missing = [k for k in _REQUIRED_KEYS if k not in keys]
                if missing:
                    raise ValueError(f"not a JointDemos archive: it lacks the fields {missing}")
                content = {k: data[k] for k in _REQUIRED_KEYS + _OPTIONAL_KEYS if k in keys}
            finally:
                data.close()
        except ValueError as exc:
            raise ValueError(f"cannot read demonstrations from {path!r}: {exc}") from exc
        except (zipfile.BadZipFile, EOFError, OSError, zlib.error, KeyError) as exc:
            raise ValueError(f"cannot read demonstrations from {path!r}: truncated or not an .npz file ({exc})") from exc
        if content["format"].shape != () or str(content["format"]) != FORMAT_NAME:
            raise ValueError(f"{path!r} is not a JointDemos archive: format marker is {content['format']!r}")
        version = int(content["version"]) if content["version"].dtype.kind in "iu" and content["version"].shape == () else None
        if version != FORMAT_VERSION:
            raise ValueError(f"{path!r}: unsupported JointDemos format version {content['version']!r}, expected {FORMAT_VERSION}")
        try:
            file_layout = AgentLayout.from_dict(json.loads(str(content["layout"])))
        except (ValueError, TypeError, KeyError, json.JSONDecodeError) as exc:
            raise ValueError(f"{path!r}: the field layout is not a valid agent layout ({exc})") from exc
        if layout is not None and layout != file_layout:
            raise ValueError(f"{path!r}: the file's layout {file_layout} does not match the expected layout {layout}")
        try:
            return cls(
                content["obs"],
                content["acts"],
                content["next_obs"],
                content["dones"],
                content["episode_index"],
                file_layout,
                rewards=content.get("rewards"),
                truncated=content.get("truncated"),
                action_masks=content.get("action_masks"),
            )
        except ValueError as exc:
            raise ValueError(f"{path!r}: {exc}") from exc

    # ------------------------------------------------------------------ trajectories
    @classmethod
    def from_trajectories(cls, trajectories: Sequence[Any], layout: AgentLayout) -> JointDemos:
        """Build demonstrations from imitation-style trajectories (duck typed; imitation is not needed).

        Each trajectory has ``obs`` (``T + 1`` global observations), ``acts`` (``T`` joint actions),
        ``terminal`` (bool) and optionally ``rews`` (``T``). Its last row gets ``dones=True`` and
        ``truncated = not terminal or infos[-1]["TimeLimit.truncated"]`` (imitation's ``rollout`` marks every
        finished episode ``terminal``; the time-limit flag its VecEnv wrote, kept with ``exclude_infos=False``,
        tells a time limit apart). Where every step's info has an ``"action_mask"`` (as
        :meth:`to_trajectories` writes them), they become ``action_masks``.
        """
        if len(trajectories) == 0:
            raise ValueError("trajectories is empty: the demonstrations are empty")
        obs, acts, next_obs, dones, truncs, ep, rews = [], [], [], [], [], [], []
        has_rews = all(getattr(t, "rews", None) is not None for t in trajectories)
        has_masks = all(
            getattr(t, "infos", None) is not None
            and len(t.infos) == len(t.acts)
            and all(isinstance(i, dict) and "action_mask" in i for i in t.infos)
            for t in trajectories
        )
        for k, traj in enumerate(trajectories):
            t_obs = _field_array(f"trajectories[{k}].obs", traj.obs, "float")
            t_acts = np.asarray(traj.acts)
            n_t = len(t_acts)
            if n_t == 0:
                raise ValueError(f"trajectories[{k}].acts is empty: a trajectory needs at least one action")
            if t_obs.ndim != 2 or t_obs.shape[0] != n_t + 1:
                raise ValueError(
                    f"trajectories[{k}].obs must have shape [T + 1, {layout.global_obs_dim}] = [{n_t + 1}, "
                    f"{layout.global_obs_dim}] for T = {n_t} actions, got {t_obs.shape}"
                )
            obs.append(t_obs[:-1])
            next_obs.append(t_obs[1:])
            acts.append(t_acts.reshape(n_t, -1) if t_acts.ndim == 1 else t_acts)
            d = np.zeros(n_t, dtype=bool)
            d[-1] = True
            dones.append(d)
            tr = np.zeros(n_t, dtype=bool)
            tr[-1] = not bool(traj.terminal) or _last_info_truncated(getattr(traj, "infos", None))
            truncs.append(tr)
            ep.append(np.full(n_t, k, dtype=np.int64))
            if has_rews:
                r = np.asarray(traj.rews).reshape(-1)
                if r.shape[0] != n_t:
                    raise ValueError(f"trajectories[{k}].rews has {r.shape[0]} entries, expected T = {n_t}")
                rews.append(r)
        try:
            all_acts = np.concatenate(acts)
        except ValueError as exc:
            raise ValueError(f"acts of the trajectories have inconsistent shapes: {exc}") from exc
        masks = None
        if has_masks:
            try:
                masks = np.stack([np.asarray(i["action_mask"]) for t in trajectories for i in t.infos])
            except ValueError as exc:
                raise ValueError(f"the action_mask infos of the trajectories have inconsistent shapes: {exc}") from exc
        return cls(
            np.concatenate(obs),
            all_acts,
            np.concatenate(next_obs),
            np.concatenate(dones),
            np.concatenate(ep),
            layout,
            rewards=np.concatenate(rews) if has_rews else None,
            truncated=np.concatenate(truncs),
            action_masks=masks,
        )

    def to_trajectories(self) -> list[Any]:
        """One trajectory per episode (``terminal`` from the last row's ``dones & ~truncated``); with
        ``action_masks``, each step's info holds its ``"action_mask"``.

        Where imitation is installed these are imitation's ``types.TrajectoryWithRew`` (with rewards) or
        ``types.Trajectory`` (infos as an object array), which its algorithms take directly; otherwise this
        module's :class:`Trajectory`.

        :raises ValueError: when an episode's rows are not consecutive in time (``next_obs`` of a row
            differs from ``obs`` of the following row), as in a row subsample
        """
        out = []
        imitation_types = compat.imitation_trajectory_types()
        for ep in np.unique(self.episode_index):
            idx = np.flatnonzero(self.episode_index == ep)
            if not np.array_equal(self.next_obs[idx[:-1]], self.obs[idx[1:]]):
                raise ValueError(
                    f"episode {int(ep)} is not a consecutive sequence (next_obs differs from the following obs); "
                    "a row subsample cannot be turned into trajectories"
                )
            last = idx[-1]
            fields: dict[str, Any] = {
                "obs": np.concatenate([self.obs[idx], self.next_obs[last : last + 1]]),
                "acts": self.acts[idx].copy(),
                "infos": None if self.action_masks is None else [{"action_mask": m} for m in self.action_masks[idx]],
                "terminal": bool(self.dones[last] and not self.truncated[last]),
            }
            rews = None if self.rewards is None else self.rewards[idx].copy()
            if imitation_types is None:
                out.append(Trajectory(**fields, rews=rews))
                continue
            if fields["infos"] is not None:
                infos = np.empty(len(idx), dtype=object)
                infos[:] = fields["infos"]
                fields["infos"] = infos
            plain, with_rew = imitation_types
            out.append(plain(**fields) if rews is None else with_rew(**fields, rews=rews))
        return out

    # ------------------------------------------------------------------ per-agent arrays and CSV
    @classmethod
    def from_agent_arrays(
        cls,
        layout: AgentLayout,
        agent_obs: Mapping[str, np.ndarray],
        agent_acts: Mapping[str, np.ndarray],
        episode_index: np.ndarray | None = None,
        dones: np.ndarray | None = None,
        rewards: np.ndarray | None = None,
    ) -> JointDemos:
        """Build demonstrations from per-agent state and action columns (a state/action recogniser's output).

        Rows are time steps in order. ``next_obs`` of a row is the ``obs`` of the following row of the
        same episode; the final row of each episode is terminal (``dones=True``, ``truncated=False``)
        and its ``next_obs`` is its own ``obs``, since no later state was observed.

        :param layout: the agent layout
        :param agent_obs: ``{agent: [N, d_i]}`` local states, exactly one entry per agent of the layout
        :param agent_acts: ``{agent: [N]}`` (Discrete, integers) or ``{agent: [N, a_i]}`` (Box)
        :param episode_index: ``[N]`` episode ids (non-decreasing); derived from ``dones`` when not given
            (one episode when neither is given)
        :param dones: ``[N]`` episode ends; derived from ``episode_index`` when not given; when both are
            given they must agree
        :param rewards: optional ``[N]``
        """
        for name, mapping in (("agent_obs", agent_obs), ("agent_acts", agent_acts)):
            keys = list(mapping.keys())
            missing = [a for a in layout.agents if a not in mapping]
            extra = [a for a in keys if a not in layout.agents]
            if missing or extra:
                raise ValueError(
                    f"{name} must have one entry per agent {layout.agents}; missing {missing}, unexpected {extra}"
                )
        obs_parts = []
        for agent, dim in zip(layout.agents, layout.obs_dims):
            arr = _field_array(f"agent_obs[{agent!r}]", agent_obs[agent], "float")
            if arr.ndim != 2 or arr.shape[1] != dim:
                raise ValueError(f"agent_obs[{agent!r}] must have shape [N, {dim}], got {arr.shape}")
            obs_parts.append(arr)
        n = obs_parts[0].shape[0]
        act_parts = []
        for agent, dim in zip(layout.agents, layout.action_dims):
            name = f"agent_acts[{agent!r}]"
            arr = _field_array(name, agent_acts[agent], "int" if layout.is_discrete else "float")
            if layout.is_discrete:
                if arr.ndim == 2 and arr.shape[1] == 1:
                    arr = arr[:, 0]
                if arr.ndim != 1:
                    raise ValueError(f"{name} must have shape [N] (one Discrete action per row), got {arr.shape}")
                arr = arr[:, None]
            elif arr.ndim != 2 or arr.shape[1] != dim:
                raise ValueError(f"{name} must have shape [N, {dim}], got {arr.shape}")
            act_parts.append(arr)
        for agent, part in zip(layout.agents, obs_parts):
            if part.shape[0] != n:
                raise ValueError(f"agent_obs[{agent!r}] has {part.shape[0]} rows, agent_obs[{layout.agents[0]!r}] has {n}")
        for agent, part in zip(layout.agents, act_parts):
            if part.shape[0] != n:
                raise ValueError(f"agent_acts[{agent!r}] has {part.shape[0]} rows but agent_obs has {n}")
        if n == 0:
            raise ValueError("agent_obs has 0 rows: the demonstrations are empty")
        if episode_index is None and dones is None:
            episode_index = np.zeros(n, dtype=np.int64)
        if episode_index is None:
            d = _field_array("dones", dones, "bool")
            if d.shape != (n,):
                raise ValueError(f"dones must have shape [{n}], got {d.shape}")
            episode_index = np.concatenate([[0], np.cumsum(d[:-1])]).astype(np.int64)
        ep = _field_array("episode_index", episode_index, "int")
        if ep.shape != (n,):
            raise ValueError(f"episode_index must have shape [{n}], got {ep.shape}")
        if (np.diff(ep) < 0).any():
            row = int(np.argmax(np.diff(ep) < 0)) + 1
            raise ValueError(f"episode_index must be non-decreasing, got {int(ep[row - 1])} then {int(ep[row])} at row {row}")
        ends = _episode_ends(ep)
        if dones is not None:
            d = _field_array("dones", dones, "bool")
            if d.shape != (n,):
                raise ValueError(f"dones must have shape [{n}], got {d.shape}")
            if not np.array_equal(d, ends):
                row = int(np.argmax(d != ends))
                raise ValueError(
                    f"dones disagrees with the episode boundaries of episode_index at row {row} "
                    f"(dones={bool(d[row])}, episode ends={bool(ends[row])})"
                )
        obs = np.concatenate(obs_parts, axis=1)
        next_obs = obs.copy()
        next_obs[:-1][~ends[:-1]] = obs[1:][~ends[:-1]]
        return cls(obs, np.concatenate(act_parts, axis=1), next_obs, ends, ep, layout, rewards=rewards)

    @staticmethod
    def csv_columns(layout: AgentLayout) -> list[str]:
        """The column names of the per-agent CSV format (see :meth:`from_agent_csv`)."""
        cols = ["episode"]
        for agent, dim, adim in zip(layout.agents, layout.obs_dims, layout.action_dims):
            cols += [f"{agent}_obs_{k}" for k in range(dim)]
            cols += [f"{agent}_act"] if layout.is_discrete else [f"{agent}_act_{j}" for j in range(adim)]
        return cols

    @classmethod
    def from_agent_csv(cls, layout: AgentLayout, paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]]) -> JointDemos:
        """Read per-agent state/action columns from CSV files.

        Format: a header row, then one row per time step in order, with the columns (any order)

        - ``episode``: integer episode id, non-decreasing within a file;
        - ``<agent>_obs_<k>`` for ``k = 0 .. d_i - 1``: the agent's local state;
        - ``<agent>_act`` (Discrete, an integer) or ``<agent>_act_<j>`` for ``j = 0 .. a_i - 1`` (Box);
        - optional ``reward``.

        Any other column is an error. Several files are concatenated, each file's episodes after the
        previous file's (ids renumbered 0, 1, ...). Episode structure as in :meth:`from_agent_arrays`
        (the last row of an episode is terminal with ``next_obs = obs``). :meth:`to_agent_csv` writes it.

        :param layout: the agent layout
        :param paths: one CSV path or a sequence of them
        """
        if isinstance(paths, (str, os.PathLike)):
            paths = [paths]
        if len(paths) == 0:
            raise ValueError("from_agent_csv needs at least one CSV path")
        expected = cls.csv_columns(layout)
        all_rows: list[np.ndarray] = []
        all_eps: list[np.ndarray] = []
        rewards: list[np.ndarray] = []
        offset = 0
        has_reward: bool | None = None
        for path in paths:
            path = os.fspath(path)
            with open(path, newline="") as f:
                reader = csv.reader(f)
                try:
                    header = [h.strip() for h in next(reader)]
                except StopIteration:
                    raise ValueError(f"{path!r} is empty: the demonstrations are empty") from None
                missing = [c for c in expected if c not in header]
                extra = [c for c in header if c not in expected and c != "reward"]
                if missing or extra:
                    raise ValueError(
                        f"{path!r}: CSV columns do not match the layout's agents {layout.agents}: "
                        f"missing {missing}, unexpected {extra}"
                    )
                if len(set(header)) != len(header):
                    raise ValueError(f"{path!r}: duplicated CSV columns in {header}")
                file_reward = "reward" in header
                if has_reward is not None and has_reward != file_reward:
                    raise ValueError(f"{path!r}: the column reward must be in all CSV files or in none")
                has_reward = file_reward
                order = [header.index(c) for c in expected]
                values = []
                for line_no, row in enumerate(reader, start=2):
                    if not row:
                        continue
                    if len(row) != len(header):
                        raise ValueError(f"{path!r} line {line_no}: {len(row)} values, expected {len(header)}")
                    try:
                        values.append([float(v) for v in row])
                    except ValueError as exc:
                        raise ValueError(f"{path!r} line {line_no}: {exc}") from exc
            if not values:
                raise ValueError(f"{path!r} has no data rows: the demonstrations are empty")
            table = np.asarray(values, dtype=np.float64)
            eps = table[:, header.index("episode")]
            if not np.all(eps == np.round(eps)):
                raise ValueError(f"{path!r}: the column episode must hold integers")
            eps = eps.astype(np.int64)
            if (np.diff(eps) < 0).any():
                row = int(np.argmax(np.diff(eps) < 0)) + 1
                raise ValueError(f"{path!r}: the column episode must be non-decreasing (row {row + 1} goes back)")
            _, renumbered = np.unique(eps, return_inverse=True)
            all_eps.append(renumbered.astype(np.int64) + offset)
            offset += int(renumbered.max()) + 1
            all_rows.append(table[:, order])
            if file_reward:
                rewards.append(table[:, header.index("reward")])
        table = np.concatenate(all_rows)
        agent_obs: dict[str, np.ndarray] = {}
        agent_acts: dict[str, np.ndarray] = {}
        col = 1
        for agent, dim, adim in zip(layout.agents, layout.obs_dims, layout.action_dims):
            agent_obs[agent] = table[:, col : col + dim]
            col += dim
            if layout.is_discrete:
                a = table[:, col]
                if not np.all(a == np.round(a)):
                    raise ValueError(f"the column {agent}_act must hold integer actions")
                agent_acts[agent] = a.astype(np.int64)
                col += 1
            else:
                agent_acts[agent] = table[:, col : col + adim]
                col += adim
        return cls.from_agent_arrays(
            layout,
            agent_obs,
            agent_acts,
            episode_index=np.concatenate(all_eps),
            rewards=np.concatenate(rewards) if has_reward else None,
        )

    def to_agent_csv(self, path: str | os.PathLike[str]) -> None:
        """Write the per-agent CSV format read by :meth:`from_agent_csv` (atomically).

        ``next_obs`` and ``truncated`` are not stored: the reader rebuilds them from the row order.
        Floats are written with ``repr``, so float32 values read back exactly.
        """
        layout = self.layout
        header = self.csv_columns(layout) + (["reward"] if self.rewards is not None else [])
        obs_parts = layout.split_obs(self.obs)
        act_parts = layout.split_actions(self.acts)

        def write(f: Any) -> None:
            writer = csv.writer(f)
            writer.writerow(header)
            for i in range(len(self)):
                row: list[str] = [str(int(self.episode_index[i]))]
                for o, a in zip(obs_parts, act_parts):
                    row += [repr(float(v)) for v in o[i]]
                    row += [str(int(a[i]))] if layout.is_discrete else [repr(float(v)) for v in a[i]]
                if self.rewards is not None:
                    row.append(repr(float(self.rewards[i])))
                writer.writerow(row)

        _atomic_write(os.fspath(path), write, binary=False)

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

    # ------------------------------------------------------------------ label noise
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
        """Relabel a fraction of the state labels and of the action labels at random (recogniser errors).

        ``round(state_frac * N)`` distinct rows get a corrupted state and, independently,
        ``round(action_frac * N)`` distinct rows a corrupted action; each corrupted row changes one
        agent, drawn uniformly.

        - State: if the agent has ``onehot_blocks`` (sizes of the categorical one-hot blocks that make
          up its local observation, summing to its size), one block with at least two categories is
          drawn and set to a different category, drawn uniformly. Otherwise Gaussian noise of std
          ``state_noise_std`` is added to the agent's local observation, clipped to its observation
          bounds. The same state appears as ``next_obs`` of the previous row of its episode; that copy is
          changed too, so the sequence stays consistent.
        - Action: Discrete, a different valid action drawn uniformly (agents with a single action are
          never drawn); Box, Gaussian noise of std ``action_noise_std`` clipped to the bounds.

        :param state_frac: fraction of rows with a corrupted state, in [0, 1]
        :param action_frac: fraction of rows with a corrupted action, in [0, 1]
        :param seed: the same seed gives the same corruption
        :param onehot_blocks: ``{agent: [block sizes]}`` for one-hot encoded local observations
        :param state_noise_std: std of the state noise for agents without one-hot blocks
        :param action_noise_std: std of the action noise for Box agents
        :param return_indices: also return the corrupted state rows and action rows
        :return: new demonstrations (and, with ``return_indices``, the two sorted row index arrays)
        """
        for name, frac in (("state_frac", state_frac), ("action_frac", action_frac)):
            if not 0.0 <= frac <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {frac}")
        layout = self.layout
        blocks = dict(onehot_blocks or {})
        for agent, sizes in blocks.items():
            i = layout.index(agent)
            if sum(sizes) != layout.obs_dims[i] or any(int(s) < 1 for s in sizes):
                raise ValueError(
                    f"onehot_blocks[{agent!r}] = {list(sizes)} must be positive sizes summing to the agent's "
                    f"observation size {layout.obs_dims[i]}"
                )
        rng = np.random.default_rng(seed)
        n = len(self)
        obs, next_obs, acts = self.obs.copy(), self.next_obs.copy(), self.acts.copy()
        state_rows = np.sort(rng.choice(n, size=int(round(state_frac * n)), replace=False))
        for row in state_rows:
            agent_i = int(rng.integers(layout.n_agents))
            agent = layout.agents[agent_i]
            sl = layout.obs_slices[agent_i]
            local = obs[row, sl].copy()
            sizes = [int(s) for s in blocks.get(agent, [])]
            multi = [b for b, s in enumerate(sizes) if s > 1]
            if multi:
                b = multi[int(rng.integers(len(multi)))]
                start = sum(sizes[:b])
                current = int(np.argmax(local[start : start + sizes[b]]))
                others = [c for c in range(sizes[b]) if c != current]
                local[start : start + sizes[b]] = 0.0
                local[start + others[int(rng.integers(len(others)))]] = 1.0
            else:
                space = layout.obs_spaces[agent_i]
                local = np.clip(local + rng.normal(0.0, state_noise_std, size=local.shape), space.low, space.high)
            original = obs[row].copy()
            obs[row, sl] = local
            if row > 0 and self.episode_index[row - 1] == self.episode_index[row] and np.array_equal(next_obs[row - 1], original):
                next_obs[row - 1] = obs[row]
        discrete_agents = [i for i, d in enumerate(layout.action_dims) if not layout.is_discrete or d > 1]
        n_act = int(round(action_frac * n))
        if n_act and not discrete_agents:
            raise ValueError("action corruption needs an agent with at least two Discrete actions")
        action_rows = np.sort(rng.choice(n, size=n_act, replace=False))
        for row in action_rows:
            agent_i = discrete_agents[int(rng.integers(len(discrete_agents)))]
            if layout.is_discrete:
                current = int(acts[row, agent_i])
                others = [a for a in range(layout.action_dims[agent_i]) if a != current]
                acts[row, agent_i] = others[int(rng.integers(len(others)))]
            else:
                sl = layout.action_slices[agent_i]
                space = layout.action_spaces[agent_i]
                noisy = acts[row, sl] + rng.normal(0.0, action_noise_std, size=acts[row, sl].shape)
                acts[row, sl] = np.clip(noisy, space.low, space.high)
        out = JointDemos(
            obs, acts, next_obs, self.dones.copy(), self.episode_index.copy(), layout,
            rewards=None if self.rewards is None else self.rewards.copy(),
            truncated=self.truncated.copy(),
        )
        if return_indices:
            return out, state_rows, action_rows
        return out


def corrupt_demos(demos: JointDemos, state_frac: float, action_frac: float, seed: int | None = None, **kwargs: Any) -> JointDemos:
    """Function form of :meth:`JointDemos.corrupt` (returns only the corrupted demonstrations)."""
    out = demos.corrupt(state_frac, action_frac, seed=seed, return_indices=False, **kwargs)
    if not isinstance(out, JointDemos):
        raise TypeError("corrupt_demos does not accept return_indices")
    return out


def _atomic_write(path: str, write: Callable[[Any], None], binary: bool) -> None:
    """Write through ``write(file)`` into a temporary file beside ``path``, then rename it onto ``path``."""
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=".tmp-" + os.path.basename(path) + "-")
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"newline": ""})) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


__all__ = [
    "BOX_BOUND_RTOL",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "JointDemos",
    "Trajectory",
    "TransitionBatch",
    "as_joint_vec_env",
    "corrupt_demos",
    "get_agent_layout",
]
