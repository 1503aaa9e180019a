"""Decentralized GAIL: DecAIRL's round, local actors and DecPPO generator with a GAIL discriminator in place of AIRL's.

The one difference from :class:`~sb3_decairl.DecAIRL` is the discriminator (docs/design.md, 7):

- ``D(s, a) = sigmoid(d(s, a))``, with ``d`` a state-action net on the joint (global) state and the joint action
  (:class:`DecGAILDiscriminator`, a :class:`~sb3_decairl.dec_airl.reward_nets.StateActionRewardNet` inside): no
  shaping potential and no ``log pi`` term in the logit;
- its loss is the binary cross-entropy (expert rows 1, rollout rows 0) plus a gradient penalty
  ``grad_penalty * mean((||grad_x d(x_mix)||_2 - 1)^2)`` at interpolates of expert and rollout inputs
  (:func:`~sb3_decairl.baselines.gail.gail_discriminator_step`, with the :func:`~sb3_decairl.baselines.gail.gradient_penalty`
  Co-GAIL uses too);
- the generator's reward is GAIL's ``-log(1 - D(s, a)) = softplus(d(s, a))``.

In DecAIRL's round (:meth:`~sb3_decairl.trainers.adversarial.AdversarialTrainer._round`) the discriminator part is
GAIL's, :class:`~sb3_decairl.baselines.gail.PenalizedGAILDiscriminator`, in place of AIRL's.

The actors (each on its agent's local observation), the centralized critic, the behaviour-cloning options, the round
(discriminator steps on each rollout, then the relabelled rewards) and the file (DecAIRL's member ``dec_airl.json``,
format ``sb3_decairl.DecGAIL/1``, checked against its schema on load, nothing unpickled) are DecAIRL's.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from torch import nn

from sb3_decairl.baselines.gail import (  # noqa: F401  (gail_discriminator_step: exported here, where it was)
    GAILDiscriminator,
    PenalizedGAILDiscriminator,
    gail_discriminator_step,
)
from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.configs.dec_airl import DEFAULT_GRAD_PENALTY, DecGAILConfig
from sb3_decairl.dec_airl.dec_airl import DecAIRL
from sb3_decairl.dec_airl.reward_nets import DEFAULT_REWARD_HID_SIZES, StateActionRewardNet

_FORMAT = "sb3_decairl.DecGAIL/1"


class DecGAILDiscriminator(GAILDiscriminator):
    """GAIL's ``d(s, a)`` on the raw global state and the joint action, with the face of DecAIRL's reward nets: it takes
    ``(obs, acts, next_obs, terminated)`` and reads ``(obs, acts)`` only.

    :param agent_layout: the agent layout
    :param hid_sizes: hidden sizes of the state-action net
    :param activation: its activation
    :param normalize_input: normalize the state with running statistics
    """

    def __init__(
        self,
        agent_layout: AgentLayout,
        hid_sizes: Sequence[int] = DEFAULT_REWARD_HID_SIZES,
        activation: str = "relu",
        normalize_input: bool = True,
    ) -> None:
        super().__init__(agent_layout, hid_sizes=hid_sizes, activation=activation, normalize_input=normalize_input)

    @property
    def base(self) -> StateActionRewardNet:
        """The state-action score ``d(s, a)`` (what :meth:`DecGAIL.reward` reports)."""
        return self.net

    def forward(self, obs: th.Tensor, acts: th.Tensor, next_obs: th.Tensor | None = None,
                terminated: th.Tensor | None = None) -> th.Tensor:
        """The logit ``d(s, a)`` ``[B]`` (the next state and the end flag are not read)."""
        return self.net(obs, acts)


class DecGAIL(DecAIRL):
    """Decentralized GAIL: DecAIRL with GAIL's discriminator ``D(s, a)`` on the joint state and action.

    Same arguments and face as :class:`~sb3_decairl.DecAIRL` (``DecGAIL(env, demos).learn(T)``, ``predict``,
    ``save``/``load``, ``agent_policy``, callbacks, the behaviour-cloning options), except:

    :param grad_penalty: weight of the gradient penalty on expert/rollout interpolates (>= 0; 0: none)
    :param gen_reward: ``"softplus"`` only: GAIL's ``-log(1 - D)``
    :param reward_hid_sizes: hidden sizes of ``d(s, a)`` (DecAIRL's argument)
    :param reward_activation: its activation (DecAIRL's argument)

    ``potential_hid_sizes`` and ``disc_gamma`` (AIRL's shaping) do not apply. :meth:`reward` returns the learned
    state-action score, the logit ``d(s, a)``.
    """

    file_layout = ("dec_airl.json", _FORMAT, ("generator.pth", "reward_net.pth"))
    config_class = DecGAILConfig

    def __init__(
        self,
        env: Any,
        demos: Any,
        policy: str | type = "DecMlpPolicy",
        *,
        grad_penalty: float = DEFAULT_GRAD_PENALTY,
        gen_reward: str = "softplus",
        potential_hid_sizes: Sequence[int] | None = None,
        disc_gamma: float | None = None,
        **kwargs: Any,
    ) -> None:
        own = DecGAILConfig.check_settings(gen_reward=gen_reward, grad_penalty=grad_penalty)  # DecAIRL checks the rest
        if potential_hid_sizes is not None or disc_gamma is not None:
            raise TypeError("DecGAIL's discriminator D(s, a) has no shaping potential: potential_hid_sizes and "
                            "disc_gamma do not apply")
        self.grad_penalty = own["grad_penalty"]
        super().__init__(env, demos, policy, gen_reward="softplus", **kwargs)

    @classmethod
    def _build_reward_net(cls, agent_layout: AgentLayout, **config: Any) -> DecGAILDiscriminator:
        config.pop("gamma", None)  # DecAIRL's shaping discount: no shaping here
        if config.pop("potential_hid_sizes", None) is not None:
            raise TypeError("DecGAIL's discriminator has no shaping potential (potential_hid_sizes)")
        return DecGAILDiscriminator(agent_layout, **config)

    def _check_reward_net(self, reward_net: Any) -> None:
        if not isinstance(reward_net, DecGAILDiscriminator):
            raise TypeError(f"DecGAIL's reward_net must be a DecGAILDiscriminator, got {type(reward_net).__name__}")

    # ------------------------------------------------------------------ the round: no log pi, GAIL's loss and reward
    def _build_discriminator(self, reward_net: nn.Module, optimizer: th.optim.Optimizer,
                             gen_reward: str) -> PenalizedGAILDiscriminator:
        """GAIL's discriminator part: no ``log pi`` in the logit, the gradient penalty (its mixing weights drawn from the
        trainer's demo-sampling stream, saved with it), the generator reward ``softplus(d(s, a))``."""
        return PenalizedGAILDiscriminator(reward_net, optimizer, self.grad_penalty, self._rng)

    def reward(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        """The learned state-action score ``d(s, a)`` (the discriminator's logit) for raw global observations and joint
        actions, ``[B]`` (a scalar for one state); the checks are :meth:`DecAIRL.reward`'s."""
        return super().reward(obs, acts)

    def imitation_reward_net(self, shaped: bool = False) -> Any:
        """Not for DecGAIL: imitation's bridge takes AIRL's shaped reward nets; :meth:`reward` is its score."""
        raise TypeError("DecGAIL's discriminator is GAIL's D(s, a), not a shaped reward net; use DecGAIL.reward")
