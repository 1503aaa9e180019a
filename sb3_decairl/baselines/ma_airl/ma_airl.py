"""MA-AIRL (Yu, Song and Ermon, 2019) in the package's framework: the paper's Markov-game baseline.

Differences from :class:`~sb3_decairl.DecAIRL`, all of them the model's (docs/design.md, 7):

- every actor reads the global state (``actor_obs="global"``), so no learned policy can run on a robot that
  sees only its own local state;
- one discriminator per agent, ``D_k = sigmoid(f_k - log pi_k(a_k | s))`` with the agent's own log-prob
  (:class:`PerAgentRewardNets`);
- one reward per agent, ``r_k = f_k - log pi_k`` (``gen_reward="airl"``; ``"softplus"`` and ``"shaped"`` as in
  DecAIRL, per agent), learned by one critic per agent (:class:`PerAgentCriticPPO`).

The generator is DecPPO with per-agent critics rather than the MA-AIRL code's MACK (ACKTR with K-FAC), so that
the baseline differs from Dec-AIRL in the model only, not in the optimizer.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from torch import nn

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.baselines.ma_airl.policies import PerAgentCriticPPO
from sb3_decairl.baselines.ma_airl.reward_nets import PerAgentRewardNets, build_per_agent_reward_nets
from sb3_decairl.dec_airl.dec_airl import DecAIRL
from sb3_decairl.dec_airl.discriminator import AIRLDiscriminator
from sb3_decairl.dec_ppo import DecPPO


class MAAIRL(DecAIRL):
    """Multi-agent AIRL: per-agent discriminators, rewards and critics, actors on the global state.

    Same arguments and face as :class:`~sb3_decairl.DecAIRL` (``MAAIRL(env, demos).learn(T)``, ``predict``,
    ``save``/``load``, ``agent_policy``, callbacks, progress bar, tensorboard). ``policy_kwargs["actor_obs"]``
    is ``"global"`` (the model's); ``reward_net`` is a :class:`PerAgentRewardNets`; :meth:`reward` returns
    ``[B, n_agents]``, agent k's reward ``g_k`` in column k. The discriminator loss is the mean of the agents'
    binary cross-entropies.
    """

    generator_class: ClassVar[type[DecPPO]] = PerAgentCriticPPO

    def __init__(self, env: Any, demos: Any, *args: Any, policy_kwargs: dict[str, Any] | None = None, **kwargs: Any) -> None:
        policy_kwargs = dict(policy_kwargs or {})
        if policy_kwargs.setdefault("actor_obs", "global") != "global":
            raise ValueError(f"MA-AIRL's actors read the global state; got policy_kwargs['actor_obs']={policy_kwargs['actor_obs']!r}")
        super().__init__(env, demos, *args, policy_kwargs=policy_kwargs, **kwargs)
        if self.gen_algo.policy.actor_obs != "global":
            raise ValueError("MA-AIRL's actors read the global state; the given gen_algo's policy has actor_obs='local'")

    @classmethod
    def _build_reward_net(cls, agent_layout: AgentLayout, **config: Any) -> PerAgentRewardNets:
        return build_per_agent_reward_nets(agent_layout, **config)

    def _check_reward_net(self, reward_net: Any) -> None:
        if not isinstance(reward_net, PerAgentRewardNets):
            raise TypeError(f"MA-AIRL's reward_net must be a PerAgentRewardNets, got {type(reward_net).__name__}")

    def _build_discriminator(self, reward_net: nn.Module, optimizer: th.optim.Optimizer, gen_reward: str) -> AIRLDiscriminator:
        """AIRL's discriminator with each agent's own ``log pi_k``: agent k's logit is ``f_k - log pi_k``."""
        return AIRLDiscriminator(reward_net, optimizer, gen_reward, per_agent=True)

    def reward(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        """The agents' learned rewards ``g_k(s, a)``, ``[B, n_agents]`` (``[n_agents]`` for one state)."""
        return super().reward(obs, acts)
