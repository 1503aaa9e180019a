"""How an agent perceives the global state at deployment: generic perception-noise helpers.

A policy that reads the global state sees the other agent's variables through a sensor (the paper's
YOLO view from the opposite camera), which makes mistakes. The helpers here corrupt one-hot coded
categorical features of batched observations; each domain decides which features are noisy (e.g.
:func:`sb3_decairl.envs.onion.env.perceive_global_state`). Decentralized policies read only their
own slice and are untouched by such noise.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sb3_decairl.common.joint_env import agent_layout_of
from sb3_decairl.common.predict_signature import accepts_action_masks


def as_generator(rng: np.random.Generator | int | None) -> np.random.Generator:
    """A numpy ``Generator`` from a generator (returned as is), a seed, or ``None`` (fresh entropy)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, (int, np.integer)):
        return np.random.default_rng(rng)
    raise TypeError(f"rng must be a numpy Generator, an int seed or None, got {type(rng).__name__}")


def check_probability(value: float, name: str) -> float:
    """``value`` as a float, or ``ValueError`` naming ``name`` unless it lies in ``[0, 1]``."""
    value = float(value)
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must be a probability in [0, 1], got {value}")
    return value


def mislabel_one_hot(
    obs: np.ndarray,
    start: int,
    size: int,
    eps: float,
    rng: np.random.Generator | int | None = None,
    among: Sequence[int] | None = None,
) -> np.ndarray:
    """Mislabel a one-hot categorical feature with probability ``eps``, row by row.

    In each row whose hot index of ``obs[..., start:start + size]`` is one of ``among`` (default: all
    categories), with probability ``eps`` the category is replaced by a different one drawn uniformly
    from ``among``. Rows that are not one-hot in that group, or whose category is outside ``among``, are
    left as they are.

    :param obs: observations ``[..., dim]``; not modified
    :param start: first column of the one-hot group
    :param size: number of categories of the group
    :param eps: mislabelling probability
    :param rng: random generator, seed or ``None``
    :param among: the categories that can be confused with each other (at least two)
    :return: a float32 copy of ``obs`` with the noisy group
    """
    eps = check_probability(eps, "eps")
    obs = np.array(obs, dtype=np.float32, copy=True)
    if start < 0 or size < 2 or start + size > obs.shape[-1]:
        raise ValueError(f"one-hot group start={start}, size={size} does not fit observations of shape {obs.shape}")
    choices = np.arange(size) if among is None else np.asarray(sorted(set(int(c) for c in among)))
    if choices.size < 2 or choices.min() < 0 or choices.max() >= size:
        raise ValueError(f"among must name at least two categories in [0, {size}), got {among}")
    rng = as_generator(rng)
    flat = obs.reshape(-1, obs.shape[-1])
    group = flat[:, start : start + size]
    hot = group.argmax(axis=1)
    one_hot = np.all((group == 0) | (group == 1), axis=1) & (group.sum(axis=1) == 1)
    position = np.searchsorted(choices, hot)
    eligible = one_hot & (position < choices.size) & (choices[np.minimum(position, choices.size - 1)] == hot)
    flip = eligible & (rng.random(flat.shape[0]) < eps)
    shift = rng.integers(1, choices.size, size=flat.shape[0])
    new = choices[(position + shift) % choices.size]
    rows = np.flatnonzero(flip)
    group[rows] = 0.0
    group[rows, new[rows]] = 1.0
    flat[:, start : start + size] = group
    return flat.reshape(obs.shape)


class PerceivingPolicy:
    """A policy that sees the global state through an agent's imperfect perception.

    At deployment each agent perceives the global state itself; the true state stays with the env.
    A decentralized actor reads only its own (exactly known) slice and is untouched; an actor that
    reads the global state (the MMDP ablation) acts on the noisy view of the other agent.

    :param policy: anything with SB3's ``predict``
    :param perceive: ``(obs, rng) -> perceived obs``
    :param seed: seed of the perception noise
    """

    def __init__(self, policy: Any, perceive: Callable[[np.ndarray, np.random.Generator], np.ndarray], seed: int | None = None) -> None:
        self.policy = policy
        self.perceive = perceive
        self.rng = np.random.default_rng(seed)
        try:
            self.agent_layout = agent_layout_of(policy)
        except ValueError:
            self.agent_layout = None

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, Any]:
        """The wrapped policy's ``predict`` on the perceived observation (masks passed on where it takes them).

        Masks stay those of the true state: each agent's valid actions follow from its own local state.
        """
        seen = self.perceive(np.asarray(observation, dtype=np.float32), self.rng)
        kwargs: dict[str, Any] = {"state": state, "episode_start": episode_start, "deterministic": deterministic}
        if action_masks is not None and accepts_action_masks(self.policy):
            kwargs["action_masks"] = action_masks
        return self.policy.predict(seen, **kwargs)
