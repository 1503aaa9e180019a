"""AIRL's discriminator as the round's part: ``D = sigmoid(f - log pi)``, its step and the generator's reward
(docs/design.md, 3.1). DecAIRL and SuperSuitPPO take it with the joint ``log pi``, MA-AIRL with each agent's own."""

from __future__ import annotations

import torch as th
from torch import nn

from sb3_decairl.dec_airl.airl import GEN_REWARDS, airl_discriminator_step, airl_generator_reward
from sb3_decairl.trainers.adversarial import Batch, Discriminator


class AIRLDiscriminator(Discriminator):
    """``D = sigmoid(f(s, a, s', terminated) - log pi(a | s))``: binary cross-entropy on the logits, expert rows 1,
    rollout rows 0 (:func:`~sb3_decairl.dec_airl.airl.airl_discriminator_step`); the generator's reward per
    ``gen_reward`` (:func:`~sb3_decairl.dec_airl.airl.airl_generator_reward`).

    :param net: the shaped reward net ``f`` (a :class:`~sb3_decairl.dec_airl.reward_nets.ShapedRewardNet`, or MA-AIRL's
        per-agent nets)
    :param optimizer: its optimizer
    :param gen_reward: one of :data:`~sb3_decairl.dec_airl.airl.GEN_REWARDS`
    :param per_agent: ``log pi`` per agent (MA-AIRL: agent k's discriminator subtracts its own ``log pi_k``), not the
        joint one
    """

    def __init__(self, net: nn.Module, optimizer: th.optim.Optimizer, gen_reward: str = "airl", per_agent: bool = False) -> None:
        super().__init__(net, optimizer)
        self.gen_reward = gen_reward
        self.per_agent = bool(per_agent)

    @property
    def gen_reward(self) -> str:
        """The generator's reward: ``"airl"`` (``f - log pi``), ``"softplus"`` (``-log(1 - D)``) or ``"shaped"`` (``f``)."""
        return self._gen_reward

    @gen_reward.setter
    def gen_reward(self, kind: str) -> None:
        if kind not in GEN_REWARDS:
            raise ValueError(f"gen_reward must be one of {GEN_REWARDS}, got {kind!r}")
        self._gen_reward = kind

    def log_pi(self, agent_log_probs: th.Tensor) -> th.Tensor:
        """The joint ``log pi`` (the agents' sum), or with ``per_agent`` the agents' own, ``[B, n_agents]``."""
        return agent_log_probs if self.per_agent else agent_log_probs.sum(dim=1)

    def update(self, expert: Batch, generated: Batch) -> dict[str, float]:
        self.stats = airl_discriminator_step(self.net, self.optimizer, list(expert.inputs), expert.log_pi,
                                             list(generated.inputs), generated.log_pi)
        return self.stats

    def generator_reward(self, f: th.Tensor, log_pi: th.Tensor) -> th.Tensor:
        return airl_generator_reward(self.gen_reward, f, log_pi)
