"""MA-AIRL's generator: DecPPO with one critic per agent, each learning the value of that agent's own reward.

In a Markov game every agent has its own reward ``r_k``, so each needs its own value ``V_k(s)`` and advantage
``A_k``. :class:`PerAgentCriticPolicy` replaces DecPPO's one centralized value head by ``n_agents`` critic
networks on the global state; :class:`PerAgentRolloutBuffer` keeps per-agent rewards, values, returns and
advantages; :class:`PerAgentCriticPPO` is DecPPO with both (its loss already multiplies each agent's clipped
ratio by that agent's advantage when advantages come per agent).
"""

from __future__ import annotations

from functools import partial
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import create_mlp
from stable_baselines3.common.type_aliases import Schedule
from torch import nn

from sb3_decairl.dec_ppo.buffers import DecRolloutBuffer, DecRolloutBufferSamples
from sb3_decairl.persistence.classes import register_model_class
from sb3_decairl.dec_ppo.dec_ppo import DecPPO
from sb3_decairl.dec_ppo.policies import DecActorCriticPolicy, _split_arch


class AgentCritics(nn.Module):
    """``n`` independent critic MLPs on the same input; ``forward`` gives their values side by side ``[B, n]``.

    :param n: number of critics (agents)
    :param input_dim: width of the global state
    :param vf_arch: hidden sizes of every critic
    :param activation_fn: activation after each hidden layer
    """

    def __init__(self, n: int, input_dim: int, vf_arch: list[int], activation_fn: type[nn.Module]) -> None:
        super().__init__()
        self.critics = nn.ModuleList([nn.Sequential(*create_mlp(input_dim, 1, vf_arch, activation_fn)) for _ in range(n)])

    def forward(self, features: th.Tensor) -> th.Tensor:
        return th.cat([critic(features) for critic in self.critics], dim=-1)


@register_model_class
class PerAgentCriticPolicy(DecActorCriticPolicy):
    """DecActorCriticPolicy with one critic network per agent (values ``[B, n_agents]``), as MA-AIRL's MACK has.

    The actors are DecPPO's (``actor_obs`` as given; MA-AIRL uses ``"global"``). Each critic reads the global
    state and has the hidden sizes of ``net_arch["vf"]``. All arguments are :class:`DecActorCriticPolicy`'s.
    """

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        _, vf_arch = _split_arch(self.net_arch)
        # the critics replace DecPPO's one value head; the shared critic trunk is no longer used
        self.mlp_extractor.value_net = nn.Identity()
        self.value_net = AgentCritics(self.n_agents, self._layout.global_obs_dim, vf_arch, self.activation_fn).to(self.device)
        if self.ortho_init:
            for critic in self.value_net.critics:  # SB3's gains: sqrt(2) in the hidden layers, 1 at the value head
                critic.apply(partial(self.init_weights, gain=np.sqrt(2)))
                critic[-1].apply(partial(self.init_weights, gain=1.0))
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)  # type: ignore[call-arg]

    @property
    def value_dim(self) -> int:  # type: ignore[override]
        """One value per agent."""
        return self.n_agents


@register_model_class
class PerAgentRolloutBuffer(DecRolloutBuffer):
    """DecRolloutBuffer with per-agent rewards, values, returns and advantages (``[n_steps, n_envs, n_agents]``).

    While the rollout is collected, SB3's scalar arrays hold the agents' mean (SB3's ``add`` writes them) and the
    per-agent values and timeout bootstraps are kept beside them; :meth:`compute_returns_and_advantage` runs SB3's
    GAE once per agent, after which ``values``, ``returns`` and ``advantages`` are per agent and
    :meth:`get` yields them as ``[batch, n_agents]``.
    """

    def reset(self) -> None:
        super().reset()
        k = self.agent_layout.n_agents
        self.agent_values = np.zeros((self.buffer_size, self.n_envs, k), dtype=np.float32)
        self.agent_bootstraps = np.zeros((self.buffer_size, self.n_envs, k), dtype=np.float32)
        self.agent_rewards = np.zeros((self.buffer_size, self.n_envs, k), dtype=np.float32)

    def add(self, obs: np.ndarray, action: np.ndarray, reward: np.ndarray, episode_start: np.ndarray,  # type: ignore[override]
            value: th.Tensor, log_prob: th.Tensor, *, bootstraps: np.ndarray | None = None, **extras: Any) -> None:
        """As :meth:`DecRolloutBuffer.add`, with ``value`` ``[n_envs, n_agents]`` and ``bootstraps`` ``[n_envs, n_agents]``."""
        k = self.agent_layout.n_agents
        self.agent_values[self.pos] = value.detach().cpu().numpy().reshape(self.n_envs, k)
        if bootstraps is not None:
            self.agent_bootstraps[self.pos] = np.asarray(bootstraps, dtype=np.float32).reshape(self.n_envs, k)
        mean_boot = None if bootstraps is None else self.agent_bootstraps[self.pos].mean(axis=1)
        super().add(obs, action, reward, episode_start, value.mean(dim=-1), log_prob, bootstraps=mean_boot, **extras)

    def finalize_rewards(self, rewards: np.ndarray | None = None) -> None:
        """Per-agent learning rewards: ``rewards`` ``[n_steps * n_envs, n_agents]`` (step-major), or the env's team
        reward for every agent, plus each agent's timeout bootstrap ``gamma * V_k(terminal_obs)``."""
        k = self.agent_layout.n_agents
        if rewards is None:
            base = np.repeat(self.env_rewards[..., None], k, axis=2)
        else:
            rewards = np.asarray(rewards, dtype=np.float32)
            if rewards.shape != (self.buffer_size * self.n_envs, k):
                raise ValueError(f"per-agent rewards must have shape {(self.buffer_size * self.n_envs, k)}, got {rewards.shape}")
            if not np.all(np.isfinite(rewards)):
                raise ValueError("relabelled rewards contain NaN or inf")
            base = rewards.reshape(self.buffer_size, self.n_envs, k)
        self.agent_rewards = (base + self.agent_bootstraps).astype(np.float32)
        self.rewards = self.agent_rewards.mean(axis=2)

    def compute_returns_and_advantage(self, last_values: th.Tensor, dones: np.ndarray) -> None:
        """SB3's GAE, once per agent on that agent's rewards and values; leaves per-agent arrays."""
        last = last_values.detach().cpu().numpy().reshape(self.n_envs, -1)
        advantages, returns = [], []
        for k in range(last.shape[1]):
            self.values, self.rewards = self.agent_values[..., k], self.agent_rewards[..., k]
            self.advantages = np.zeros((self.buffer_size, self.n_envs), dtype=np.float32)
            super().compute_returns_and_advantage(th.as_tensor(last[:, k]), dones)
            advantages.append(self.advantages)
            returns.append(self.returns)
        self.values, self.rewards = self.agent_values, self.agent_rewards
        self.advantages = np.stack(advantages, axis=2)
        self.returns = np.stack(returns, axis=2)

    def _get_samples(self, batch_inds: np.ndarray, env: Any = None) -> DecRolloutBufferSamples:  # type: ignore[override]
        base = super()._get_samples(batch_inds, env)
        return base._replace(
            old_values=self.to_torch(self.values[batch_inds]),
            advantages=self.to_torch(self.advantages[batch_inds]),
            returns=self.to_torch(self.returns[batch_inds]),
        )


class PerAgentCriticPPO(DecPPO):
    """DecPPO with per-agent critics: ``reward_fn`` returns ``[N, n_agents]`` rewards, agent k's clipped ratio is
    weighted by its own advantage ``A_k`` and the value loss is the mean over agents. Arguments as :class:`DecPPO`."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "DecMlpPolicy": PerAgentCriticPolicy,
        "MlpPolicy": PerAgentCriticPolicy,
    }

    def _setup_model(self) -> None:
        if self.rollout_buffer_class is None:
            self.rollout_buffer_class = PerAgentRolloutBuffer
        elif not issubclass(self.rollout_buffer_class, PerAgentRolloutBuffer):
            raise TypeError(f"rollout_buffer_class must subclass PerAgentRolloutBuffer, got {self.rollout_buffer_class.__name__}")
        super()._setup_model()
        if not isinstance(self.policy, PerAgentCriticPolicy):
            raise TypeError(f"PerAgentCriticPPO needs a PerAgentCriticPolicy, got {type(self.policy).__name__}")
