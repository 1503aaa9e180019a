"""Observation statistics as part of a model's own file: ``VecNormalize``'s running mean and variance, without its
pickle.

A trainer that acted under ``VecNormalize(norm_obs=True)`` saves them in its JSON (:meth:`ObsNormalization.to_json`);
loaded without an env it normalizes raw observations with them in ``predict`` and hands them to ``agent_policy``, and
loaded with a raw env it wraps that env in a ``VecNormalize`` holding them, so training goes on in the same scaling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecNormalize


@dataclass(frozen=True)
class ObsNormalization:
    """``VecNormalize``'s observation scaling: ``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)``.

    :param mean: running mean of the (flat) observation
    :param var: running variance, same shape
    :param count: samples the statistics have seen
    :param clip_obs: the clipping bound
    :param epsilon: added to the variance
    :param training: whether the statistics were still being updated (restored on a ``VecNormalize`` it wraps)
    """

    mean: np.ndarray
    var: np.ndarray
    count: float
    clip_obs: float
    epsilon: float
    training: bool

    @classmethod
    def of(cls, vec_normalize: VecNormalize) -> ObsNormalization | None:
        """The statistics of ``vec_normalize`` (``None`` when it does not normalize observations)."""
        if not vec_normalize.norm_obs:
            return None
        rms = vec_normalize.obs_rms
        if isinstance(rms, dict):
            raise ValueError("only VecNormalize of a flat (Box) observation can be saved in the model's file")
        return cls(np.array(rms.mean, dtype=np.float64), np.array(rms.var, dtype=np.float64), float(rms.count),
                   float(vec_normalize.clip_obs), float(vec_normalize.epsilon), bool(vec_normalize.training))

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        """Raw observations scaled as the policy saw them in training."""
        scaled = (np.asarray(obs, dtype=np.float64) - self.mean) / np.sqrt(self.var + self.epsilon)
        return np.clip(scaled, -self.clip_obs, self.clip_obs).astype(np.float32)

    def wrap(self, venv: VecEnv) -> VecNormalize:
        """``venv`` under a ``VecNormalize`` (observations only: DecAIRL relabels the rewards) holding these statistics."""
        wrapped = VecNormalize(venv, norm_obs=True, norm_reward=False, clip_obs=self.clip_obs, epsilon=self.epsilon)
        wrapped.obs_rms.mean = self.mean.copy()
        wrapped.obs_rms.var = self.var.copy()
        wrapped.obs_rms.count = self.count
        wrapped.training = self.training
        return wrapped

    def to_json(self) -> dict[str, Any]:
        return {"mean": self.mean.tolist(), "var": self.var.tolist(), "count": self.count, "clip_obs": self.clip_obs,
                "epsilon": self.epsilon, "training": self.training}

    @classmethod
    def from_json(cls, data: Any, obs_dim: int, where: str) -> ObsNormalization:
        """The statistics of :meth:`to_json`, every field checked (a ``ValueError`` naming ``where`` and the field).

        :param data: the JSON object
        :param obs_dim: the width the model's observations have
        :param where: the file and member, for the messages
        """
        if not isinstance(data, dict) or set(data) != {"mean", "var", "count", "clip_obs", "epsilon", "training"}:
            raise ValueError(f"{where}: obs_normalization must have the fields mean, var, count, clip_obs, epsilon, "
                             f"training; got {sorted(data) if isinstance(data, dict) else type(data).__name__}")
        arrays = {}
        for name in ("mean", "var"):
            values = data[name]
            if not (isinstance(values, list) and len(values) == obs_dim
                    and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values)):
                raise ValueError(f"{where}: obs_normalization.{name} must be {obs_dim} finite numbers")
            arrays[name] = np.asarray(values, dtype=np.float64)
        if np.any(arrays["var"] < 0):
            raise ValueError(f"{where}: obs_normalization.var must be >= 0")
        numbers = {}
        for name, strictly_positive in (("count", False), ("clip_obs", True), ("epsilon", True)):
            value = data[name]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or value < 0 or (strictly_positive and value == 0):
                raise ValueError(f"{where}: obs_normalization.{name} must be a finite number "
                                 f"{'> 0' if strictly_positive else '>= 0'}, got {value!r}")
            numbers[name] = float(value)
        if not isinstance(data["training"], bool):
            raise ValueError(f"{where}: obs_normalization.training must be true or false, got {data['training']!r}")
        return cls(arrays["mean"], arrays["var"], numbers["count"], numbers["clip_obs"], numbers["epsilon"],
                   data["training"])
