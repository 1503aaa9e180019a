"""VecEnv wrappers shared by the algorithms."""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecNormalize
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

RAW_TERMINAL_KEY = "raw_terminal_observation"


class KeepRawTerminalObservation(VecEnvWrapper):
    """Copy each ``info["terminal_observation"]`` to ``info["raw_terminal_observation"]``.

    ``VecNormalize`` normalizes (and clips) the terminal observations in the infos in place, so the
    raw terminal state is lost above it; placed beneath it, this wrapper keeps a raw copy for reward
    functions that need raw next states (docs/design.md, 4.3).
    """

    def reset(self) -> np.ndarray:
        return self.venv.reset()

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        for info in infos:
            if "terminal_observation" in info:
                info[RAW_TERMINAL_KEY] = np.array(info["terminal_observation"], copy=True)
        return obs, rewards, dones, infos


def keep_raw_terminal_observations(vec_normalize: VecNormalize) -> None:
    """Insert :class:`KeepRawTerminalObservation` right beneath ``vec_normalize`` (once)."""
    inner: VecEnv = vec_normalize.venv
    if not isinstance(inner, KeepRawTerminalObservation):
        vec_normalize.venv = KeepRawTerminalObservation(inner)
