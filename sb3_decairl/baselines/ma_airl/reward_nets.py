"""MA-AIRL's discriminators: one AIRL reward net per agent, ``f_k = g_k(s, a) + gamma (1 - d) h_k(s') - h_k(s)``.

Each ``f_k`` is a :class:`~sb3_decairl.dec_airl.reward_nets.ShapedRewardNet` on the global state and the joint
action (the MA-AIRL code's ``decentralized-all`` inputs); agent k's discriminator logit is ``f_k - log pi_k(a_k | s)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch as th
from torch import nn

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.deprecation import renamed_attribute
from sb3_decairl.dec_airl.reward_nets import ShapedRewardNet, build_reward_net


class PerAgentRewardNets(nn.Module):
    """The agents' shaped reward nets side by side: every output is ``[B, n_agents]``, column k agent k's.

    :param nets: one :class:`ShapedRewardNet` per agent, in the layout's order, all of the same layout
    """

    def __init__(self, nets: Sequence[ShapedRewardNet]) -> None:
        super().__init__()
        if not nets or any(not isinstance(n, ShapedRewardNet) for n in nets):
            raise TypeError("PerAgentRewardNets needs one ShapedRewardNet per agent")
        if any(n.agent_layout != nets[0].agent_layout for n in nets) or len(nets) != nets[0].agent_layout.n_agents:
            raise ValueError(f"PerAgentRewardNets needs {nets[0].agent_layout.n_agents} nets of the same layout, got {len(nets)}")
        self.nets = nn.ModuleList(nets)

    @property
    def agent_layout(self) -> AgentLayout:
        """The agent layout of the nets."""
        return self.nets[0].agent_layout

    layout = renamed_attribute("layout", "agent_layout")

    def forward(self, obs: th.Tensor, acts: th.Tensor, next_obs: th.Tensor, terminated: th.Tensor) -> th.Tensor:
        """``f_k`` for every agent, ``[B, n_agents]``."""
        return self.forward_parts(obs, acts, next_obs, terminated)[0]

    def forward_parts(
        self, obs: th.Tensor, acts: th.Tensor, next_obs: th.Tensor, terminated: th.Tensor
    ) -> tuple[th.Tensor, th.Tensor]:
        """``(f, g)``, each ``[B, n_agents]``."""
        parts = [net.forward_parts(obs, acts, next_obs, terminated) for net in self.nets]
        return th.stack([f for f, _ in parts], dim=1), th.stack([g for _, g in parts], dim=1)

    def base(self, obs: th.Tensor, acts: th.Tensor) -> th.Tensor:
        """Each agent's learned reward ``g_k(s, a)``, ``[B, n_agents]``."""
        return th.stack([net.base(obs, acts) for net in self.nets], dim=1)

    def config(self) -> dict[str, Any]:
        """Constructor arguments of every agent's net (they are built alike; see :func:`build_per_agent_reward_nets`)."""
        return self.nets[0].config()


def build_per_agent_reward_nets(agent_layout: AgentLayout, **config: Any) -> PerAgentRewardNets:
    """One :func:`~sb3_decairl.dec_airl.reward_nets.build_reward_net` per agent, with the same ``config``."""
    return PerAgentRewardNets([build_reward_net(agent_layout, **config) for _ in range(agent_layout.n_agents)])
