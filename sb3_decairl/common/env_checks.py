"""Checks of what an env returns during training, so that a faulty env stops the run at its first bad step.

Without them a NaN observation or reward surfaces rounds later as torch's ``probability tensor contains either inf,
nan or element < 0``, and observations far outside their Box, rewards that are not numbers or masks that forbid every
action of an agent pass silently. Each error names the agent, the field, the env step and the value.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.deprecation import renamed_attribute


class FaultyEnvError(ValueError):
    """The env returned something a training step cannot use."""


class EnvStepChecker:
    """Checks of one joint VecEnv's observations, rewards and action masks (vectorized: a few microseconds a step).

    :param agent_layout: the agents' layout (to name the agent of an observation entry)
    :param observation_space: the joint observation space (its finite Box bounds are checked)
    """

    layout = renamed_attribute("layout", "agent_layout")

    def __init__(self, agent_layout: AgentLayout, observation_space: spaces.Space) -> None:
        self.agent_layout = agent_layout
        self.low = self.high = None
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

    def observations(self, obs: Any, step: int, what: str = "observation") -> None:
        """Raise :class:`FaultyEnvError` for a non-finite entry or one outside the observation space's bounds.

        :param obs: raw joint observations ``[n_envs, obs_dim]``
        :param step: the env step (for the message)
        :param what: which observations these are (for the message)
        """
        arr = np.asarray(obs)
        if arr.dtype.kind not in "fiub":
            raise FaultyEnvError(f"env step {step}: the {what} has dtype {arr.dtype}, not numbers")
        arr = arr.reshape(len(arr), -1)
        bad = ~np.isfinite(arr)
        if bad.any():
            env, column = np.argwhere(bad)[0]
            raise FaultyEnvError(f"env step {step}, env {env}: {self._entry(column)} of the {what} is {arr[env, column]}"
                                 " (non-finite)")
        if self.low is not None and arr.shape[1] == self.low.size:
            outside = (arr < self.low) | (arr > self.high)
            if outside.any():
                env, column = np.argwhere(outside)[0]
                raise FaultyEnvError(
                    f"env step {step}, env {env}: {self._entry(column)} of the {what} is {arr[env, column]:g}, outside "
                    f"the observation space's [{self.low[column]:g}, {self.high[column]:g}]")

    def rewards(self, rewards: Any, step: int) -> None:
        """Raise :class:`FaultyEnvError` for rewards that are not finite numbers."""
        arr = np.asarray(rewards)
        if arr.dtype.kind not in "fiub":
            raise FaultyEnvError(f"env step {step}: the reward has dtype {arr.dtype}, not numbers ({arr.reshape(-1)[:3]})")
        bad = ~np.isfinite(arr.astype(np.float64))
        if bad.any():
            env = int(np.flatnonzero(bad.reshape(-1))[0])
            raise FaultyEnvError(f"env step {step}, env {env}: the team reward is {arr.reshape(-1)[env]} (non-finite)")

    def action_masks(self, masks: np.ndarray | None, step: int) -> None:
        """Raise :class:`FaultyEnvError` where a mask forbids every action of an agent."""
        if masks is None:
            return
        arr = np.asarray(masks, dtype=bool).reshape(-1, sum(self.agent_layout.action_dims))
        start = 0
        for agent, n in zip(self.agent_layout.agents, self.agent_layout.action_dims):
            none = ~arr[:, start : start + n].any(axis=1)
            if none.any():
                raise FaultyEnvError(f"env step {step}, env {int(np.flatnonzero(none)[0])}: the action mask of agent "
                                     f"{agent!r} forbids every action")
            start += n
