"""Checks of what an env returns during training, so that a faulty env stops the run at its first bad step.

Without them a NaN observation or reward surfaces rounds later as torch's ``probability tensor contains either inf,
nan or element < 0``, a short observation as numpy's ``could not broadcast input array from shape (3,) into shape
(4,)``, and a scalar or complex observation, a ``NaN`` or string ``terminated``, observations far outside their Box,
rewards that are not numbers or masks with ``NaN`` or that forbid every action of an agent pass silently.

Each error is one message naming the env copy, that copy's own step (its ``step()`` calls since training began; the
observation ``reset`` returns is step 0), the agent where the field is an agent's, the field and the value:
``env copy 2, its step 7: the observation of agent 'human' has shape (3,), its observation space's is (4,): [...]``.

Two layers: :class:`EnvStepChecker` checks the batch a VecEnv returns (a few microseconds a step, vectorized), and
:class:`EnvCopyChecks` wraps each copy of a ``DummyVecEnv`` (:func:`install_copy_checks`) to check what that copy
returns before the ``DummyVecEnv`` copies it into its buffers, where a wrong shape, kind or flag would be broadcast,
cast or fail without a name. :class:`~sb3_decairl.common.joint_env.JointEnv` checks each agent's part of a PettingZoo
step; its errors get the copy and step from the wrapper.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.deprecation import renamed_attribute

#: numpy's kinds of arrays an observation may be: floats, signed and unsigned integers, booleans
REAL_KINDS = "fiub"
_KIND_NAMES = {"c": "complex numbers", "O": "Python objects", "U": "strings", "S": "bytes", "V": "raw records",
               "M": "dates", "m": "time spans"}


class FaultyEnvError(ValueError):
    """The env returned something a training step cannot use."""


def where(copy: int, step: int) -> str:
    """How every message of the checks starts: ``env copy 2, its step 7``."""
    return f"env copy {copy}, its step {step}"


#: the largest float32: SB3's buffers keep rewards as float32
_FLOAT32_MAX = float(np.finfo(np.float32).max)


def shown(value: Any, limit: int = 8) -> str:
    """A value for a message: its repr, at most ``limit`` entries of an array, with the array's dtype."""
    if isinstance(value, np.generic):
        return f"{value.item()!r} ({value.dtype})"
    if isinstance(value, np.ndarray):
        flat = value.reshape(-1)
        entries = np.array2string(flat[:limit], separator=", ", threshold=limit)
        more = f" ... ({value.size} entries)" if value.size > limit else ""
        return f"{entries[:-1]}{more}] ({value.dtype})" if value.ndim else f"{value.item()!r} ({value.dtype})"
    text = repr(value)
    return f"{text[:80]}..." if len(text) > 80 else f"{text} ({type(value).__name__})"


def kind_name(dtype: np.dtype) -> str:
    """What an array of ``dtype`` holds, for a message (``complex numbers``, ``strings``, ...)."""
    return _KIND_NAMES.get(dtype.kind, str(dtype))


def is_flag(value: Any) -> bool:
    """Whether ``value`` is an episode-end flag SB3 can use: a bool (Python's or numpy's), or an integer 0 or 1."""
    if type(value) is bool or isinstance(value, np.bool_):
        return True
    if isinstance(value, np.ndarray):
        return value.size == 1 and value.dtype.kind in "biu" and value.reshape(-1)[0] in (0, 1)
    return isinstance(value, (int, np.integer)) and value in (0, 1)


def flag_error(value: Any, field: str) -> str:
    """The message part for a flag that is not one (:func:`is_flag`)."""
    return f"{field} is {shown(value)}, not a bool"


def mask_error(mask: Any, width: int, whose: str, agent_layout: AgentLayout | None = None) -> str | None:
    """Why ``mask`` is no action mask of ``width`` entries (``None`` when it is one): a wrong shape, or entries other
    than booleans or 0/1 (``NaN`` among them). ``whose`` names it (``"the action mask of agent 'human'"``); with
    ``agent_layout`` a bad entry of a joint mask is named by its agent."""
    arr = mask if isinstance(mask, np.ndarray) else np.asarray(mask)
    if arr.size != width:
        return f"{whose} has {arr.size} entries, not one for each of the {width} actions: {shown(arr)}"
    dtype = arr.dtype
    if dtype == bool:
        return None
    if dtype.itemsize == 1 and dtype.kind in "iu":  # int8 / uint8 masks (PettingZoo's): every byte 0 or 1
        if not arr.tobytes().strip(b"\x00\x01"):
            return None
    elif dtype.kind not in "iuf":
        return f"{whose} holds {kind_name(arr.dtype)}, not booleans: {shown(arr)}"
    flat = arr.reshape(-1)
    bad = (flat != 0) & (flat != 1)  # NaN too
    if not bad.any():
        return None
    column = int(np.flatnonzero(bad)[0])
    entry = f"entry {column}"
    if agent_layout is not None:
        start = 0
        for agent, n in zip(agent_layout.agents, agent_layout.action_dims):
            if start <= column < start + n:
                entry = f"agent {agent!r} entry {column - start}"
            start += n
    return f"{entry} of {whose} is {flat[column].item()!r}, not a boolean or 0/1: {shown(arr)}"


class EnvStepChecker:
    """Checks of one joint VecEnv's observations, rewards, episode ends and action masks (vectorized: a few
    microseconds a step). It counts the steps (:attr:`steps`): every copy of a VecEnv steps together, so this is
    each copy's own step.

    :param agent_layout: the agents' layout (to name the agent of an observation entry)
    :param observation_space: the joint observation space (its shape and finite Box bounds are checked)
    """

    layout = renamed_attribute("layout", "agent_layout")

    def __init__(self, agent_layout: AgentLayout, observation_space: spaces.Space) -> None:
        self.agent_layout = agent_layout
        #: the steps each copy took since training began (:func:`install_copy_checks` starts it where they are)
        self.steps = 0
        self.low = self.high = None
        shape = getattr(observation_space, "shape", None)
        self.obs_size = int(np.prod(shape)) if shape else None
        self.mask_width = sum(agent_layout.action_dims) if agent_layout.is_discrete else None
        if isinstance(observation_space, spaces.Box):
            low = np.asarray(observation_space.low, dtype=np.float64).reshape(-1)
            high = np.asarray(observation_space.high, dtype=np.float64).reshape(-1)
            # float32 rounding of values on a bound is not a fault
            self.low = np.where(np.isfinite(low), low - 1e-5 * (1 + np.abs(low)), -np.inf)
            self.high = np.where(np.isfinite(high), high + 1e-5 * (1 + np.abs(high)), np.inf)

    def _entry(self, column: int) -> str:
        for agent, part in zip(self.agent_layout.agents, self.agent_layout.obs_slices):
            if part.start <= column < part.stop:
                return f"agent {agent!r} observation entry {column - part.start}"
        return f"observation entry {column}"

    def observations(self, obs: Any, step: int, what: str = "observation", copies: Any = None) -> None:
        """Raise :class:`FaultyEnvError` for observations of the wrong size or kind, a non-finite entry or one
        outside the observation space's bounds.

        :param obs: raw joint observations ``[n_envs, obs_dim]``
        :param step: each copy's step (for the message)
        :param what: which observations these are (for the message)
        :param copies: the env copy of each row (default: row ``i`` is copy ``i``)
        """
        arr = np.asarray(obs)

        def copy(row: int) -> int:
            return int(row if copies is None else np.asarray(copies)[row])

        if arr.dtype.kind not in REAL_KINDS:
            raise FaultyEnvError(f"{where(copy(0), step)}: the {what} holds {kind_name(arr.dtype)}, not real numbers: "
                                 f"{shown(arr[0] if arr.ndim else arr)}")
        if arr.ndim == 0 or self.obs_size is not None and arr[0].size != self.obs_size:
            raise FaultyEnvError(f"{where(copy(0), step)}: the {what} has {arr[0].size if arr.ndim else 0} entries, "
                                 f"the observation space's {self.obs_size}: {shown(arr[0] if arr.ndim else arr)}")
        arr = arr.reshape(len(arr), -1)
        bad = ~np.isfinite(arr)
        if bad.any():
            env, column = np.argwhere(bad)[0]
            raise FaultyEnvError(f"{where(copy(env), step)}: {self._entry(column)} of the {what} is {arr[env, column]}"
                                 " (non-finite)")
        if self.low is not None and arr.shape[1] == self.low.size:
            outside = (arr < self.low) | (arr > self.high)
            if outside.any():
                env, column = np.argwhere(outside)[0]
                raise FaultyEnvError(
                    f"{where(copy(env), step)}: {self._entry(column)} of the {what} is {arr[env, column]:g}, outside "
                    f"the observation space's [{self.low[column]:g}, {self.high[column]:g}]")

    def rewards(self, rewards: Any, step: int) -> None:
        """Raise :class:`FaultyEnvError` for rewards that are not finite numbers."""
        arr = np.asarray(rewards)
        if arr.dtype.kind not in REAL_KINDS:
            raise FaultyEnvError(f"{where(0, step)}: the team reward holds {kind_name(arr.dtype)}, not numbers: "
                                 f"{shown(arr)}")
        bad = ~np.isfinite(arr.astype(np.float64))
        if bad.any():
            env = int(np.flatnonzero(bad.reshape(-1))[0])
            raise FaultyEnvError(f"{where(env, step)}: the team reward is {arr.reshape(-1)[env]} (non-finite)")

    def dones(self, dones: Any, step: int) -> None:
        """Raise :class:`FaultyEnvError` for episode-end flags that are not booleans (or 0/1): ``NaN``, a string."""
        arr = np.asarray(dones)
        if arr.dtype == bool:
            return
        flat = arr.reshape(-1)
        bad = np.ones(flat.shape, dtype=bool) if arr.dtype.kind not in "iuf" else (flat != 0) & (flat != 1)
        if bad.any():
            env = int(np.flatnonzero(bad)[0])
            raise FaultyEnvError(f"{where(env, step)}: {flag_error(flat[env], 'the episode-end flag (done)')}")

    def action_masks(self, masks: np.ndarray | None, step: int) -> None:
        """Raise :class:`FaultyEnvError` for masks of the wrong width, with entries other than booleans or 0/1
        (``NaN``), or that forbid every action of an agent.

        :param masks: the VecEnv's raw joint masks ``[n_envs, sum_i n_i]``, before any conversion to bool
        :param step: each copy's step (for the message)
        """
        if masks is None:
            return
        arr = np.asarray(masks)
        width = self.mask_width
        if arr.dtype != bool or arr.ndim != 2 or arr.shape[1] != width:
            rows = arr.reshape(len(arr), -1) if arr.ndim else arr.reshape(1, -1)
            for env, row in enumerate(rows):
                error = mask_error(row, width, "the joint action mask", self.agent_layout)
                if error is not None:
                    raise FaultyEnvError(f"{where(env, step)}: {error}")
            arr = rows.astype(bool)
        start = 0
        for agent, n in zip(self.agent_layout.agents, self.agent_layout.action_dims):
            none = ~arr[:, start : start + n].any(axis=1)
            if none.any():
                raise FaultyEnvError(f"{where(int(np.flatnonzero(none)[0]), step)}: the action mask of agent "
                                     f"{agent!r} forbids every action")
            start += n


class EnvCopyChecks(gym.Wrapper):
    """One env copy of a ``DummyVecEnv``, checked before the ``DummyVecEnv`` copies what it returns into its buffers:
    the observation's shape and kind (complex, object or string observations are refused; a scalar where the space
    has a shape is not broadcast), the reward (a finite number), ``terminated`` and ``truncated`` (booleans, not
    ``NaN`` or strings) and the action mask (its width, booleans or 0/1). It counts the copy's steps; a
    :class:`FaultyEnvError` of the env inside (a :class:`~sb3_decairl.common.joint_env.JointEnv`'s check of an
    agent's part) gets the copy and step too.

    Made by :func:`install_copy_checks` (with the ``action_masks`` method only where the env has one).

    :param env: the copy
    :param index: its index in the VecEnv
    :param agent_layout: the agents' layout (to name an agent's entry of a joint mask)
    """

    def __init__(self, env: gym.Env, index: int, agent_layout: AgentLayout) -> None:
        super().__init__(env)
        self.index = index
        self.agent_layout = agent_layout
        #: this copy's step() calls since it was wrapped
        self.steps = 0
        space = env.observation_space
        self._obs_shape = space.shape if isinstance(space, spaces.Box) else None
        self._mask_width = sum(agent_layout.action_dims) if agent_layout.is_discrete else 0

    def __getattr__(self, name: str) -> Any:
        # the copy's own attributes read through the wrapper, as they were before it was put around the copy (and
        # without the warning of gymnasium 0.29's forwarding)
        env = self.__dict__.get("env")
        if env is None or name.startswith("_"):
            raise AttributeError(f"{type(self).__name__} has no attribute {name!r}")
        return getattr(env, name)

    def _fault(self, message: str) -> FaultyEnvError:
        return FaultyEnvError(f"{where(self.index, self.steps)}: {message}")

    def _check_obs(self, obs: Any, what: str) -> None:
        if self._obs_shape is None:
            return
        arr = obs if isinstance(obs, np.ndarray) else np.asarray(obs)
        if arr.dtype.kind not in REAL_KINDS:
            raise self._fault(f"the {what} holds {kind_name(arr.dtype)}, not real numbers: {shown(obs)}")
        if arr.shape != self._obs_shape:
            raise self._fault(f"the {what} has shape {arr.shape}, the observation space's is {self._obs_shape}: "
                              f"{shown(arr)}")

    def _check_reward(self, reward: Any) -> None:
        arr = reward if isinstance(reward, np.ndarray) else None
        if arr is not None and arr.size == 1 and arr.dtype.kind in "fiu":  # a one-entry array, as some envs return
            reward = arr.reshape(-1)[0]
        number = isinstance(reward, (int, float, np.integer, np.floating)) and not isinstance(reward, (bool, np.bool_))
        if not number or not math.isfinite(reward):
            raise self._fault(f"the team reward is {shown(reward if arr is None else arr)}, not a finite number")
        if abs(float(reward)) > _FLOAT32_MAX:
            raise self._fault(f"the team reward is {float(reward):g}, beyond float32's range (SB3 keeps rewards as "
                              "float32, where it would be inf)")

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        try:
            obs, info = self.env.reset(**kwargs)
        except FaultyEnvError as error:
            raise self._fault(f"at reset, {error}") from None
        self._check_obs(obs, "observation reset returned")
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, Any, Any, dict[str, Any]]:
        self.steps += 1
        try:
            obs, reward, terminated, truncated, info = self.env.step(action)
        except FaultyEnvError as error:
            raise self._fault(str(error)) from None
        self._check_obs(obs, "observation")
        if type(reward) is not float or not -_FLOAT32_MAX <= reward <= _FLOAT32_MAX:  # (False for NaN too)
            self._check_reward(reward)
        if not (type(terminated) is bool or is_flag(terminated)):
            raise self._fault(flag_error(terminated, "the terminated flag"))
        if not (type(truncated) is bool or is_flag(truncated)):
            raise self._fault(flag_error(truncated, "the truncated flag"))
        return obs, reward, terminated, truncated, info


class _MaskedEnvCopyChecks(EnvCopyChecks):
    """:class:`EnvCopyChecks` of a copy with ``action_masks()`` (sb3-contrib's name), checked too."""

    _masks = None  # the env's own action_masks, looked up once

    def action_masks(self) -> np.ndarray:
        if self._masks is None:
            self._masks = self.env.get_wrapper_attr("action_masks")
        try:
            masks = self._masks()
        except FaultyEnvError as error:
            raise self._fault(str(error)) from None
        error = mask_error(masks, self._mask_width, "the joint action mask", self.agent_layout)
        if error is not None:
            raise self._fault(error)
        return masks


def _has_action_masks(env: gym.Env) -> bool:
    try:
        return callable(env.get_wrapper_attr("action_masks"))
    except AttributeError:
        return False


def wrap_env_copies(envs: list[gym.Env], agent_layout: AgentLayout, first_index: int = 0) -> int:
    """Wrap each env of the list ``envs`` in :class:`EnvCopyChecks` in place (those not wrapped yet), copy ``i`` of
    the list numbered ``first_index + i``.

    :return: the copies' step count (0, or where copies wrapped earlier are)
    """
    for index, env in enumerate(envs):
        if not isinstance(env, EnvCopyChecks):
            cls = _MaskedEnvCopyChecks if agent_layout.is_discrete and _has_action_masks(env) else EnvCopyChecks
            envs[index] = cls(env, first_index + index, agent_layout)
    return max(env.steps for env in envs) if envs else 0


def install_copy_checks(venv: VecEnv, agent_layout: AgentLayout) -> int:
    """Wrap each copy of ``venv`` (a ``DummyVecEnv``, through any ``VecEnvWrapper``) in :class:`EnvCopyChecks`, once;
    a :class:`~sb3_decairl.common.worker_vec_env.WorkerVecEnv` wraps its copies in its workers (its
    ``install_copy_checks``); other VecEnvs (a batched one, ``SubprocVecEnv``) are left as they are and checked by
    :class:`EnvStepChecker` alone.

    :param venv: the training VecEnv
    :param agent_layout: the agents' layout
    :return: the copies' step count (0, or where copies wrapped earlier are)
    """
    base = venv
    while isinstance(base, VecEnvWrapper):
        base = base.venv
    own = getattr(type(base), "install_copy_checks", None)
    if callable(own):
        return int(own(base, agent_layout))
    if not isinstance(base, DummyVecEnv):
        return 0
    return wrap_env_copies(base.envs, agent_layout)
