"""Rollout buffer of Dec-PPO: SB3's ``RolloutBuffer`` plus what a decentralized update and reward relabelling need."""

from __future__ import annotations

from collections.abc import Generator
from typing import NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.vec_env import VecNormalize

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.persistence.classes import register_model_class


class DecRolloutBufferSamples(NamedTuple):
    observations: th.Tensor
    actions: th.Tensor
    old_values: th.Tensor
    old_log_prob: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    old_agent_log_prob: th.Tensor
    action_masks: th.Tensor | None


@register_model_class
class DecRolloutBuffer(RolloutBuffer):
    """Rollout buffer that also keeps, per step and env:

    - ``agent_log_probs`` ``[n_steps, n_envs, n_agents]``: each agent's log-prob of its action (old policy),
    - ``action_masks`` ``[n_steps, n_envs, sum_i n_i]`` when the env gives invalid-action masks,
    - ``next_observations``: the observation after the step (the true terminal one at episode ends),
    - ``raw_observations`` / ``raw_next_observations``: the same before ``VecNormalize`` (equal to the
      above without it),
    - ``env_actions``: the actions sent to the env (clipped or unsquashed for Box),
    - ``dones`` (episode ended at this step), ``truncations`` (it ended by a time limit, not in a terminal
      state; from ``infos[i]["TimeLimit.truncated"]``), ``env_rewards`` (the reward the algorithm would learn from
      without a hook: the env's, normalized by ``VecNormalize`` if it normalizes rewards), ``true_rewards``
      (the env's original reward) and ``bootstraps`` (``gamma * V(terminal_obs)`` on truncation, else 0).

    ``rewards`` is filled by :meth:`finalize_rewards` once the rollout is complete.

    :param buffer_size: steps per env
    :param observation_space: global observation space
    :param action_space: joint action space
    :param device: PyTorch device
    :param gae_lambda: GAE lambda
    :param gamma: discount factor
    :param n_envs: number of parallel envs
    :param agent_layout: the agents' layout (gives the number of agents and the mask width)
    """

    agent_log_probs: np.ndarray
    action_masks: np.ndarray
    next_observations: np.ndarray
    raw_observations: np.ndarray
    raw_next_observations: np.ndarray
    env_actions: np.ndarray
    dones: np.ndarray
    truncations: np.ndarray
    env_rewards: np.ndarray
    true_rewards: np.ndarray
    bootstraps: np.ndarray

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        gae_lambda: float = 1,
        gamma: float = 0.99,
        n_envs: int = 1,
        agent_layout: AgentLayout | None = None,
    ) -> None:
        if agent_layout is None:
            raise ValueError("DecRolloutBuffer needs the agent_layout")
        self.agent_layout = agent_layout
        self.mask_dims = int(sum(agent_layout.action_dims)) if agent_layout.is_discrete else 0
        super().__init__(buffer_size, observation_space, action_space, device, gae_lambda, gamma, n_envs)

    def reset(self) -> None:
        shape = (self.buffer_size, self.n_envs)
        obs_shape = (*shape, *self.obs_shape)
        self.agent_log_probs = np.zeros((*shape, self.agent_layout.n_agents), dtype=np.float32)
        self.action_masks = np.ones((*shape, self.mask_dims), dtype=np.float32)
        self.has_masks = False
        self.next_observations = np.zeros(obs_shape, dtype=np.float32)
        self.raw_observations = np.zeros(obs_shape, dtype=np.float32)
        self.raw_next_observations = np.zeros(obs_shape, dtype=np.float32)
        self.env_actions = np.zeros((*shape, self.agent_layout.joint_action_dim), dtype=self.action_space.dtype)
        self.dones = np.zeros(shape, dtype=bool)
        self.truncations = np.zeros(shape, dtype=bool)
        self.env_rewards = np.zeros(shape, dtype=np.float32)
        self.true_rewards = np.zeros(shape, dtype=np.float32)
        self.bootstraps = np.zeros(shape, dtype=np.float32)
        super().reset()

    def add(  # type: ignore[override]
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        episode_start: np.ndarray,
        value: th.Tensor,
        log_prob: th.Tensor,
        *,
        agent_log_probs: th.Tensor,
        next_obs: np.ndarray,
        dones: np.ndarray,
        truncations: np.ndarray | None = None,
        env_actions: np.ndarray | None = None,
        raw_obs: np.ndarray | None = None,
        raw_next_obs: np.ndarray | None = None,
        true_rewards: np.ndarray | None = None,
        bootstraps: np.ndarray | None = None,
        action_masks: np.ndarray | None = None,
    ) -> None:
        """Add one step of all envs (SB3's arguments, then the Dec-PPO extras by keyword).

        ``reward`` is the env's (possibly ``VecNormalize``-normalized) reward *without* the timeout bootstrap,
        which goes in ``bootstraps``.
        """
        pos = self.pos
        self.agent_log_probs[pos] = agent_log_probs.clone().cpu().numpy().reshape(self.n_envs, -1)
        if action_masks is not None:
            self.action_masks[pos] = np.asarray(action_masks).reshape(self.n_envs, self.mask_dims)
            self.has_masks = True
        self.next_observations[pos] = np.asarray(next_obs).reshape(self.n_envs, *self.obs_shape)
        self.raw_observations[pos] = np.asarray(obs if raw_obs is None else raw_obs).reshape(self.n_envs, *self.obs_shape)
        self.raw_next_observations[pos] = np.asarray(next_obs if raw_next_obs is None else raw_next_obs).reshape(
            self.n_envs, *self.obs_shape
        )
        self.env_actions[pos] = np.asarray(action if env_actions is None else env_actions).reshape(self.n_envs, -1)
        self.dones[pos] = np.asarray(dones, dtype=bool).reshape(self.n_envs)
        self.truncations[pos] = False if truncations is None else np.asarray(truncations, dtype=bool).reshape(self.n_envs)
        self.env_rewards[pos] = np.asarray(reward, dtype=np.float32).reshape(self.n_envs)
        self.true_rewards[pos] = np.asarray(reward if true_rewards is None else true_rewards, dtype=np.float32).reshape(
            self.n_envs
        )
        if bootstraps is not None:
            self.bootstraps[pos] = np.asarray(bootstraps, dtype=np.float32).reshape(self.n_envs)
        super().add(obs, action, reward, episode_start, value, log_prob)

    def transitions(self) -> dict[str, np.ndarray]:
        """The rollout flattened over ``n_steps * n_envs`` in step-major order (row = ``step * n_envs + env``).

        Keys: ``obs`` and ``next_obs`` (raw, float32 ``[N, obs_dim]``), ``actions`` (sent to the env; int64
        ``[N, n_agents]`` for Discrete agents), ``dones``, ``terminated`` (ended in a terminal state) and
        ``truncated`` (ended by a time limit) (bool ``[N]``, ``dones = terminated | truncated``), ``true_rewards``, ``env_rewards``,
        ``bootstraps`` (float32 ``[N]``), ``agent_log_probs`` (``[N, n_agents]``) and, with masks, ``action_masks``.
        Call before :meth:`get` (which reorders the arrays).
        """
        if self.generator_ready:
            raise RuntimeError("transitions() must be read before get() flattens the buffer")
        n = self.buffer_size * self.n_envs
        out = {
            "obs": self.raw_observations.reshape(n, -1),
            "actions": self.env_actions.reshape(n, -1),
            "next_obs": self.raw_next_observations.reshape(n, -1),
            "dones": self.dones.reshape(n),
            "terminated": (self.dones & ~self.truncations).reshape(n),
            "truncated": self.truncations.reshape(n),
            "true_rewards": self.true_rewards.reshape(n),
            "env_rewards": self.env_rewards.reshape(n),
            "bootstraps": self.bootstraps.reshape(n),
            "agent_log_probs": self.agent_log_probs.reshape(n, -1),
        }
        if self.has_masks:
            out["action_masks"] = self.action_masks.reshape(n, -1).astype(bool)
        return out

    def finalize_rewards(self, rewards: np.ndarray | None = None) -> None:
        """Set the learning rewards: ``rewards`` (relabelled, ``[n_steps * n_envs]`` step-major) or the env's,
        then add the timeout bootstrap ``gamma * V(terminal_obs)``.
        """
        if rewards is None:
            base = self.env_rewards
        else:
            rewards = np.asarray(rewards, dtype=np.float32)
            expected = self.buffer_size * self.n_envs
            if rewards.shape not in ((expected,), (self.buffer_size, self.n_envs)):
                raise ValueError(f"relabelled rewards must have shape ({expected},), got {rewards.shape}")
            if not np.all(np.isfinite(rewards)):
                raise ValueError("relabelled rewards contain NaN or inf")
            base = rewards.reshape(self.buffer_size, self.n_envs)
        self.rewards = (base + self.bootstraps).astype(np.float32)

    def get(self, batch_size: int | None = None) -> Generator[DecRolloutBufferSamples, None, None]:  # type: ignore[override]
        assert self.full, ""
        indices = np.random.permutation(self.buffer_size * self.n_envs)
        if not self.generator_ready:
            for name in ("observations", "actions", "values", "log_probs", "advantages", "returns", "agent_log_probs", "action_masks"):
                self.__dict__[name] = self.swap_and_flatten(self.__dict__[name])
            self.generator_ready = True
        if batch_size is None:
            batch_size = self.buffer_size * self.n_envs
        start_idx = 0
        while start_idx < self.buffer_size * self.n_envs:
            yield self._get_samples(indices[start_idx : start_idx + batch_size])
            start_idx += batch_size

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> DecRolloutBufferSamples:  # type: ignore[override]
        base = super()._get_samples(batch_inds, env)
        return DecRolloutBufferSamples(
            *base,
            old_agent_log_prob=self.to_torch(self.agent_log_probs[batch_inds]),
            action_masks=self.to_torch(self.action_masks[batch_inds]) if self.has_masks else None,
        )
