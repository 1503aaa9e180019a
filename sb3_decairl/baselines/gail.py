"""GAIL's discriminator, shared by decentralized GAIL and Co-GAIL: ``D(s, a) = sigmoid(d(s, a))`` on the joint state and
action (:class:`GAILDiscriminator`), the WGAN-style gradient penalty at expert/rollout interpolates
(:func:`gradient_penalty`), one discriminator step (:func:`gail_discriminator_step`) and the round's part
(:class:`PenalizedGAILDiscriminator`, docs/design.md, 3.1) with GAIL's generator reward ``-log(1 - D)`` (DecGAIL) or
the logit ``log D - log(1 - D)`` (Co-GAIL, which also sums its two cross-entropy terms, as its official code does).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F
from torch import nn

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.deprecation import renamed_attribute
from sb3_decairl.dec_airl.reward_nets import StateActionRewardNet, activation_name
from sb3_decairl.trainers.adversarial import Batch, Discriminator

__all__ = ["BCE_REDUCTIONS", "GAIL_GEN_REWARDS", "GAILDiscriminator", "PenalizedGAILDiscriminator",
           "gail_discriminator_step", "gradient_penalty"]

#: how :func:`gail_discriminator_step` combines the cross-entropy of the expert rows (label 1) and of the rollout rows
#: (label 0): ``"mean"`` over all the rows of both (GAIL's, DecGAIL's); ``"sum"`` of the two means (the official
#: Co-GAIL code's ``BCE(expert, 1) + BCE(gen, 0)``, twice ``"mean"`` on batches of equal size)
BCE_REDUCTIONS = ("mean", "sum")
#: the generator's rewards of :class:`PenalizedGAILDiscriminator`, from the logit ``d(s, a)``: ``"softplus"``, GAIL's
#: ``-log(1 - D)`` (DecGAIL's); ``"logit"``, ``log D - log(1 - D) = d(s, a)`` itself (Co-GAIL's, which it then scales)
GAIL_GEN_REWARDS = ("softplus", "logit")
_GEN_REWARD_NAMES = {"softplus": "-log(1 - D)", "logit": "the logit log D - log(1 - D)"}


def gradient_penalty(
    logit_fn: Callable[[th.Tensor], th.Tensor],
    expert_inputs: th.Tensor,
    gen_inputs: th.Tensor,
    alpha: th.Tensor,
    lam: float = 10.0,
) -> th.Tensor:
    """WGAN-style penalty ``lam * mean((||grad_x D(x_mix)||_2 - 1)^2)`` at ``x_mix = alpha x_E + (1 - alpha) x_G``.

    As the official ``compute_grad_pen``, on the discriminator's input vectors (state and action concatenated;
    discrete actions one-hot, so their interpolates lie between one-hot vectors).

    :param logit_fn: the discriminator on input vectors ``[B, d] -> [B]``
    :param expert_inputs: expert input vectors ``[B, d]``
    :param gen_inputs: generator input vectors ``[B, d]``
    :param alpha: mixing weights ``[B]`` or ``[B, 1]`` in ``[0, 1]``
    :param lam: the penalty weight lambda
    """
    alpha = alpha.reshape(-1, 1).to(expert_inputs)
    mix = (alpha * expert_inputs.detach() + (1.0 - alpha) * gen_inputs.detach()).requires_grad_(True)
    out = logit_fn(mix)
    (grad,) = th.autograd.grad(out.sum(), mix, create_graph=True)
    return lam * (th.linalg.vector_norm(grad, dim=1) - 1.0).pow(2).mean()


class GAILDiscriminator(nn.Module):
    """``D(s, a) = sigmoid(logit(s, a))`` on the raw global state and the joint action.

    The logit net is a :class:`~sb3_decairl.dec_airl.reward_nets.StateActionRewardNet` (discrete actions one-hot per
    agent, its own running input normalization of ``s``).

    :param agent_layout: the raw agent layout (no ``z``)
    :param hid_sizes: hidden sizes (the official 2x64)
    :param activation: activation (the official Tanh)
    :param normalize_input: normalize ``s`` with running statistics
    """

    def __init__(
        self,
        agent_layout: AgentLayout,
        hid_sizes: Sequence[int] = (64, 64),
        activation: str | type[nn.Module] = "tanh",
        normalize_input: bool = True,
    ) -> None:
        super().__init__()
        self.net = StateActionRewardNet(agent_layout, hid_sizes=hid_sizes, activation=activation, normalize_input=normalize_input)

    @property
    def agent_layout(self) -> AgentLayout:
        """The raw agent layout."""
        return self.net.agent_layout

    layout = renamed_attribute("layout", "agent_layout")

    def forward(self, obs: th.Tensor, acts: th.Tensor) -> th.Tensor:
        """The logit ``log D - log(1 - D)`` ``[B]`` (in training mode the input statistics are updated)."""
        return self.net(obs, acts)

    def input_vectors(self, obs: th.Tensor, acts: th.Tensor) -> th.Tensor:
        """The logit MLP's inputs: normalized state and joint action (one-hot per discrete agent)."""
        return th.cat([self.net.obs_norm(obs.float()), self.agent_layout.one_hot_actions(acts)], dim=-1)

    def logits_from_inputs(self, inputs: th.Tensor) -> th.Tensor:
        """The logit of input vectors (see :meth:`input_vectors`)."""
        return self.net.mlp(inputs).squeeze(-1)

    def forward_parts(self, obs: th.Tensor, acts: th.Tensor, next_obs: th.Tensor | None = None,
                      terminated: th.Tensor | None = None) -> tuple[th.Tensor, th.Tensor]:
        """``(d, d)``: the logit in the places of AIRL's shaped ``f`` and learned ``g``, as the round's
        :meth:`~sb3_decairl.trainers.adversarial.Discriminator.relabel` reads them (the next state and the end flag,
        where given, are not read)."""
        logits = self.net(obs, acts)
        return logits, logits

    def config(self) -> dict[str, Any]:
        """Constructor arguments (JSON-compatible)."""
        return {
            "hid_sizes": list(self.net.hid_sizes),
            "activation": activation_name(self.net.activation),
            "normalize_input": self.net.normalize_input,
        }


def gail_discriminator_step(
    disc: GAILDiscriminator,
    optimizer: th.optim.Optimizer,
    expert: Sequence[th.Tensor],
    gen: Sequence[th.Tensor],
    alpha: th.Tensor,
    grad_penalty: float,
    bce: str = "mean",
) -> dict[str, float]:
    """One GAIL discriminator step: binary cross-entropy on the logits ``d(s, a)`` of expert rows (label 1) and as many
    rollout rows (label 0), plus ``grad_penalty`` times the penalty at ``alpha x_E + (1 - alpha) x_G`` of their input
    vectors (normalized state, one-hot discrete actions).

    :param disc: the discriminator
    :param optimizer: its optimizer
    :param expert: expert ``(obs, acts, ...)`` tensors (only the first two are read)
    :param gen: rollout ``(obs, acts, ...)`` tensors, as many rows
    :param alpha: mixing weights ``[B]`` in ``[0, 1]``
    :param grad_penalty: the penalty's weight (0: none)
    :param bce: how the two cross-entropy terms are combined, one of :data:`BCE_REDUCTIONS` (``"mean"`` over all rows;
        ``"sum"`` of the expert rows' mean and the rollout rows' mean)
    :return: the cross-entropy (``loss``), the penalty and the accuracies (overall, expert rows, rollout rows)
    """
    if bce not in BCE_REDUCTIONS:
        raise ValueError(f"bce must be one of {BCE_REDUCTIONS}, got {bce!r}")
    n = expert[0].shape[0]
    logits = disc(th.cat([expert[0], gen[0]]), th.cat([expert[1], gen[1]]))  # in training mode: input statistics updated
    labels = th.cat([th.ones(n, device=logits.device), th.zeros(gen[0].shape[0], device=logits.device)])
    if bce == "mean":
        cross_entropy = F.binary_cross_entropy_with_logits(logits, labels)
    else:
        cross_entropy = (F.binary_cross_entropy_with_logits(logits[:n], labels[:n])
                         + F.binary_cross_entropy_with_logits(logits[n:], labels[n:]))
    if grad_penalty > 0:
        penalty = gradient_penalty(disc.logits_from_inputs, disc.input_vectors(expert[0], expert[1]),
                                   disc.input_vectors(gen[0], gen[1]), alpha, grad_penalty)
    else:
        penalty = th.zeros((), device=logits.device)
    optimizer.zero_grad()
    (cross_entropy + penalty).backward()
    optimizer.step()
    with th.no_grad():
        correct = (logits > 0).float() == labels
        return {
            "loss": float(cross_entropy),
            "grad_penalty": float(penalty),
            "acc": float(correct.float().mean()),
            "acc_expert": float(correct[:n].float().mean()),
            "acc_gen": float(correct[n:].float().mean()),
        }


class PenalizedGAILDiscriminator(Discriminator):
    """GAIL's discriminator as the round's part: :func:`gail_discriminator_step` (binary cross-entropy on ``d(s, a)``
    plus ``grad_penalty`` times the gradient penalty), no ``log pi`` in the logit, and the generator reward
    ``gen_reward``: GAIL's ``-log(1 - D(s, a)) = softplus(d(s, a))`` by default.

    DecGAIL takes the defaults; Co-GAIL its official loss and reward, ``bce="sum"`` and ``gen_reward="logit"``, with the
    mixing weights drawn with its batches (:attr:`~sb3_decairl.trainers.adversarial.Batch.mix_weights`).

    :param net: the discriminator (a :class:`GAILDiscriminator`, whose ``forward_parts`` gives ``(d, d)``)
    :param optimizer: its optimizer
    :param grad_penalty: the penalty's weight (0: none)
    :param rng: the stream the mixing weights of the interpolates are drawn from at each update, where the expert batch
        carries none (the trainer's demo-sampling one, saved with it)
    :param bce: how the step combines its two cross-entropy terms, one of :data:`BCE_REDUCTIONS`
    :param gen_reward: the generator's reward, one of :data:`GAIL_GEN_REWARDS` (fixed for the part's life)
    """

    reads_log_pi = False

    def __init__(self, net: GAILDiscriminator, optimizer: th.optim.Optimizer, grad_penalty: float,
                 rng: np.random.Generator, *, bce: str = "mean", gen_reward: str = "softplus") -> None:
        super().__init__(net, optimizer)
        if bce not in BCE_REDUCTIONS:
            raise ValueError(f"bce must be one of {BCE_REDUCTIONS}, got {bce!r}")
        if gen_reward not in GAIL_GEN_REWARDS:
            raise ValueError(f"gen_reward must be one of {GAIL_GEN_REWARDS}, got {gen_reward!r}")
        self.grad_penalty = float(grad_penalty)
        self.rng = rng
        self.bce = bce
        self._gen_reward = gen_reward

    @property
    def gen_reward(self) -> str:
        """The generator's reward: ``"softplus"`` (GAIL's ``-log(1 - D)``, as DecAIRL's ``gen_reward`` names it) or
        ``"logit"`` (``log D - log(1 - D)``)."""
        return self._gen_reward

    @gen_reward.setter
    def gen_reward(self, kind: str) -> None:
        if kind != self._gen_reward:
            raise ValueError(f"this GAIL discriminator's generator reward is {_GEN_REWARD_NAMES[self._gen_reward]}, "
                             f"gen_reward={self._gen_reward!r}; got {kind!r}")

    def log_pi(self, agent_log_probs: th.Tensor) -> th.Tensor:
        """No ``log pi`` term: zeros."""
        return th.zeros(agent_log_probs.shape[0], device=agent_log_probs.device)

    def update(self, expert: Batch, generated: Batch) -> dict[str, float]:
        """One :func:`gail_discriminator_step`, its mixing weights ``expert.mix_weights`` where the batch carries them,
        else drawn from :attr:`rng`."""
        expert_obs = expert.inputs[0]
        alpha = expert.mix_weights
        if alpha is None:
            alpha = th.as_tensor(self.rng.uniform(size=expert_obs.shape[0]), dtype=th.float32, device=expert_obs.device)
        self.stats = gail_discriminator_step(self.net, self.optimizer, expert.inputs, generated.inputs, alpha,
                                             self.grad_penalty, self.bce)
        return self.stats

    def generator_reward(self, f: th.Tensor, log_pi: th.Tensor) -> th.Tensor:
        """From the logit ``f = d(s, a)``: GAIL's ``-log(1 - D(s, a)) = softplus(d(s, a))``, or with
        ``gen_reward="logit"`` the logit itself."""
        return F.softplus(f) if self._gen_reward == "softplus" else f
