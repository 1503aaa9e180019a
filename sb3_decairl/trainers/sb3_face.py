"""The part of an SB3 model's face that a trainer wrapping an SB3 algorithm forwards to it.

DecAIRL (and its baselines) wrap a DecPPO generator, SuperSuitPPO wraps SB3's PPO: users, callbacks and rl-zoo3
reach the logger and the env through the trainer as they would through the algorithm.
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.logger import Logger
from stable_baselines3.common.vec_env import VecEnv


class WrapsSB3Algorithm:
    """Forwards ``logger``, ``set_logger``, ``env`` (get and delete), ``get_env`` and ``get_vec_normalize_env`` to
    the SB3 algorithm the subclass names in :attr:`sb3_algorithm`."""

    @property
    def sb3_algorithm(self) -> Any:
        """The wrapped SB3 algorithm."""
        raise NotImplementedError

    @property
    def logger(self) -> Logger:
        """The algorithm's logger (the trainers write their discriminator metrics to it under ``disc/``)."""
        return self.sb3_algorithm.logger

    def set_logger(self, logger: Logger) -> None:
        """Use ``logger`` for the algorithm and the trainer's own records."""
        self.sb3_algorithm.set_logger(logger)

    @property
    def env(self) -> VecEnv | None:
        """The algorithm's VecEnv (rl-zoo3 closes it after training)."""
        return self.sb3_algorithm.env

    @env.deleter
    def env(self) -> None:
        """Drop the env reference (rl-zoo3's ``-optimize`` does ``del model.env`` after a trial)."""
        self.sb3_algorithm.env = None

    def get_env(self) -> VecEnv | None:
        """The algorithm's VecEnv."""
        return self.sb3_algorithm.get_env()

    def get_vec_normalize_env(self) -> Any:
        """The algorithm's ``VecNormalize`` wrapper, if any (rl-zoo3 saves its statistics)."""
        return self.sb3_algorithm.get_vec_normalize_env()
