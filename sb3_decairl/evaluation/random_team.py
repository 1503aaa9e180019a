"""The uniformly random team, the lower reference of a task, and the fraction of the way from it to the expert.

On a task without a behaviour to compare against state by state (a continuous team), a learned team's return is
read on the scale from a random team's return (0) to the expert's (1): :func:`fraction_of_expert`.
:class:`RandomTeam` is that random team, with SB3's ``predict`` so that :func:`~sb3_decairl.evaluation.evaluate_team`
(and everything else taking a policy) takes it.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.joint_env import action_mask_rule, agent_layout_of, make_joint_vec_env


class RandomTeam:
    """Every agent acts uniformly at random in its own action space, independently of the state.

    Box agents draw each component uniformly in ``[low, high]``; Discrete agents draw uniformly over their
    **valid** actions where masks are known: the ``action_masks`` passed to :meth:`predict` (``evaluate_team(...,
    use_action_masks=True)`` passes the env's), else the env's ``action_mask_rule`` (global obs -> joint masks) when
    the team was built from an env that has one, else over all actions.

    :param env_or_layout: an :class:`~sb3_decairl.common.agents.AgentLayout`, or what the team acts in: a joint env, a
        ``VecEnv`` of them, a PettingZoo ``ParallelEnv`` or a registered env id (built once to read its layout)
    :param seed: seeds the team's generator (``np.random.default_rng(seed)``): the same seed, the same actions for
        the same calls
    :raises ValueError: when a Box agent's action space has an infinite bound (no uniform distribution)
    """

    def __init__(self, env_or_layout: Any, seed: int | None = None) -> None:
        self.agent_layout, self.mask_rule = _layout_and_mask_rule(env_or_layout)
        if not self.agent_layout.is_discrete:
            for agent, space in zip(self.agent_layout.agents, self.agent_layout.action_spaces):
                if not (np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))):
                    raise ValueError(f"a uniformly random action needs finite bounds; the action space of agent "
                                     f"{agent!r} is {space}")
        self.rng = np.random.default_rng(seed)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
        action_masks: np.ndarray | None = None,
    ) -> tuple[np.ndarray, Any]:
        """Random joint actions for global observations (batched ``[B, global_obs_dim]`` or one ``[global_obs_dim]``).

        ``deterministic`` is taken for SB3's signature and changes nothing: the team is random either way.

        :param action_masks: joint masks ``[B, sum_i n_i]`` (Discrete agents); when ``None``, the env's mask rule
            when known
        :return: joint actions (int64 ``[B, n_agents]`` for Discrete agents, float32 ``[B, joint_action_dim]`` for
            Box; one joint action for one observation) and ``state`` unchanged
        :raises ValueError: for observations of the wrong width, masks of the wrong shape, or a mask that allows an
            agent no action
        """
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        obs = obs.reshape(1, -1) if single else obs
        self.agent_layout.check_obs(obs, "observation")
        n = obs.shape[0]
        if self.agent_layout.is_discrete:
            actions = self._discrete(n, self._masks(obs, action_masks))
        else:
            parts = [self.rng.uniform(s.low, s.high, size=(n,) + s.shape) for s in self.agent_layout.action_spaces]
            actions = np.concatenate(parts, axis=1).astype(np.float32)
        return (actions[0] if single else actions), state

    def _masks(self, obs: np.ndarray, action_masks: np.ndarray | None) -> np.ndarray | None:
        """The joint masks ``[B, sum_i n_i]`` to draw under: those given, else the env's rule's, else ``None``."""
        if action_masks is None and self.mask_rule is not None:
            action_masks = self.mask_rule(obs)
        if action_masks is None:
            return None
        width = int(sum(self.agent_layout.action_dims))
        masks = np.asarray(action_masks, dtype=bool)
        if masks.size != obs.shape[0] * width:
            raise ValueError(f"action_masks must have shape [{obs.shape[0]}, {width}] (the agents' masks "
                             f"concatenated), got {masks.shape}")
        return masks.reshape(obs.shape[0], width)

    def _discrete(self, n: int, masks: np.ndarray | None) -> np.ndarray:
        """Each agent's action uniform over the actions its mask allows (all when ``masks`` is ``None``)."""
        columns = []
        start = 0
        for agent, k in zip(self.agent_layout.agents, self.agent_layout.action_dims):
            if masks is None:
                columns.append(self.rng.integers(0, k, size=n))
                continue
            allowed = masks[:, start : start + k]
            start += k
            if not allowed.any(axis=1).all():
                row = int(np.argmin(allowed.any(axis=1)))
                raise ValueError(f"the action mask of agent {agent!r} allows no action in row {row}")
            # the largest of uniform keys over the allowed actions is a uniform choice among them
            keys = np.where(allowed, self.rng.random((n, k)), -1.0)
            columns.append(np.argmax(keys, axis=1))
        return np.stack(columns, axis=1).astype(np.int64)


def _layout_and_mask_rule(env_or_layout: Any) -> tuple[AgentLayout, Callable[[np.ndarray], np.ndarray] | None]:
    """The agent layout of what a :class:`RandomTeam` acts in, and its env's mask rule (``None`` for a layout)."""
    if isinstance(env_or_layout, AgentLayout):
        return env_or_layout, None
    if isinstance(env_or_layout, str):
        venv = make_joint_vec_env(env_or_layout, n_envs=1)
        try:
            return agent_layout_of(venv), action_mask_rule(venv)
        finally:
            venv.close()
    return agent_layout_of(env_or_layout), action_mask_rule(env_or_layout)


def fraction_of_expert(learned: float | Mapping[str, Any], random: float | Mapping[str, Any],
                       expert: float | Mapping[str, Any]) -> float:
    """How far the learned team's return lies from the random team's (0) to the expert's (1):
    ``(learned - random) / (expert - random)``.

    Measure the three on the same episodes (the same env, seed and ``n_episodes`` of ``evaluate_team``). The result
    is below 0 for a team worse than random and above 1 for one better than the expert.

    :param learned: the learned team's mean return, or its ``evaluate_team`` result (its ``"mean_reward"`` is read)
    :param random: the random team's (:class:`RandomTeam`), likewise
    :param expert: the expert's, likewise
    :raises ValueError: when the expert's return equals the random team's (the scale has no length), or a return is
        not a finite number
    :raises TypeError: for anything that is neither a number nor a result with ``"mean_reward"``
    """
    values = {name: _mean_return(name, value) for name, value in
              (("learned", learned), ("random", random), ("expert", expert))}
    span = values["expert"] - values["random"]
    if span == 0.0:
        raise ValueError(f"the expert's return equals the random team's ({values['expert']}): the fraction of the way "
                         "from random to expert is undefined on this task")
    return (values["learned"] - values["random"]) / span


def _mean_return(name: str, value: float | Mapping[str, Any]) -> float:
    """A mean return: the number itself, or a result's ``"mean_reward"``; finite."""
    if isinstance(value, Mapping):
        if "mean_reward" not in value:
            raise TypeError(f"{name} must be a mean return or an evaluate_team result with 'mean_reward'; got a "
                            f"mapping with keys {sorted(value)}")
        value = value["mean_reward"]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number (a mean return), got {value!r} ({type(value).__name__})")
    if not math.isfinite(float(value)):
        raise ValueError(f"{name}'s mean return must be finite, got {float(value)}")
    return float(value)


__all__ = ["RandomTeam", "fraction_of_expert"]
