"""Action distributions of the Dec-PPO actors: SB3's categorical with sb3-contrib's invalid-action masking.

One masking rule for every distribution and export: :func:`apply_action_mask` (invalid logits to
:data:`MASKED_LOGIT`, as sb3-contrib does). :class:`MaskedCategoricalDistribution` is one agent's SB3
distribution; :class:`GroupedMaskedCategorical` is the same distribution for several agents with equal action
counts at once, over ``[batch, agents, actions]`` (the grouped actors' single batched pass).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from sb3_contrib.common.maskable.distributions import MaskableCategorical
from stable_baselines3.common.distributions import CategoricalDistribution

#: the logit of an invalid action (sb3-contrib's value): probability 0 after normalization
MASKED_LOGIT = -1e8


def apply_action_mask(logits: th.Tensor, masks: th.Tensor) -> th.Tensor:
    """``logits`` with the entries where ``masks`` is False set to :data:`MASKED_LOGIT`."""
    return th.where(masks, logits, th.full_like(logits, MASKED_LOGIT))


def joint_masks_tensor(
    action_masks: th.Tensor | np.ndarray | None, action_dims: Sequence[int], device: th.device | str
) -> th.Tensor | None:
    """Joint masks (sb3-contrib format: the agents' masks concatenated) as a bool tensor ``[B, sum_i n_i]``.

    :raises ValueError: when the last dimension is not ``sum_i n_i``
    """
    if action_masks is None:
        return None
    masks = th.as_tensor(action_masks, device=device).to(th.bool)
    total = int(sum(action_dims))
    if masks.shape[-1] != total:
        raise ValueError(
            f"action_masks must have last dimension {total} (the agents' masks {list(action_dims)} concatenated), "
            f"got shape {tuple(masks.shape)}"
        )
    return masks.reshape(-1, total)


class _MaskedCategorical(MaskableCategorical):
    """sb3-contrib's ``MaskableCategorical`` built with one ``Categorical.__init__`` instead of two.

    ``MaskableCategorical(logits=l, masks=m)`` normalizes ``l``, masks it and re-initializes (normalizing again).
    This does the same arithmetic in the same order (same values bit for bit) but skips the first distribution
    construction and its argument validation: Dec-PPO builds one per agent per minibatch and rollout step.
    """

    def __init__(self, logits: th.Tensor, masks: th.Tensor) -> None:  # noqa: D107
        original = logits - logits.logsumexp(dim=-1, keepdim=True)
        self.masks = masks.to(dtype=th.bool, device=logits.device).reshape(original.shape)
        self._original_logits = original
        th.distributions.Categorical.__init__(self, logits=apply_action_mask(original, self.masks))


class MaskedCategoricalDistribution(CategoricalDistribution):
    """SB3's categorical distribution, with sb3-contrib's invalid-action masking when masks are given.

    Without masks it is exactly SB3's ``CategoricalDistribution``; with masks the underlying distribution is
    sb3-contrib's ``MaskableCategorical`` (masked logits set to -1e8, masked entries excluded from the entropy).
    """

    def proba_distribution(  # type: ignore[override]
        self, action_logits: th.Tensor, masks: th.Tensor | None = None
    ) -> MaskedCategoricalDistribution:
        if masks is None:
            super().proba_distribution(action_logits)
        else:
            self.distribution = _MaskedCategorical(logits=action_logits, masks=masks)
        return self


class GroupedMaskedCategorical:
    """Independent categoricals of several agents with equal action counts, optionally masked.

    The same arithmetic as :class:`MaskedCategoricalDistribution` per agent (normalize, mask, normalize), on
    logits ``[B, n_agents, n]`` at once.

    :param logits: unnormalized logits ``[B, n_agents, n]``
    :param masks: optional bool masks of the same shape (or ``[B, n_agents * n]``)
    """

    def __init__(self, logits: th.Tensor, masks: th.Tensor | None = None) -> None:
        self.masks = None if masks is None else masks.to(th.bool).reshape(logits.shape)
        log_pi = logits - logits.logsumexp(dim=-1, keepdim=True)
        if self.masks is not None:
            log_pi = apply_action_mask(log_pi, self.masks)
            log_pi = log_pi - log_pi.logsumexp(dim=-1, keepdim=True)
        #: normalized log-probabilities of every action ``[B, n_agents, n]`` (masked ones ~ -1e8)
        self.log_pi = log_pi

    def log_prob(self, actions: th.Tensor) -> th.Tensor:
        """Per-agent log-probabilities ``[B, n_agents]`` of joint actions ``[B, n_agents]``."""
        acts = actions.reshape(*self.log_pi.shape[:-1]).long().unsqueeze(-1)
        return self.log_pi.gather(-1, acts).squeeze(-1)

    def entropy(self) -> th.Tensor:
        """Per-agent entropies ``[B, n_agents]`` (masked actions excluded, as sb3-contrib does)."""
        p_log_p = self.log_pi * self.log_pi.exp()
        if self.masks is not None:
            p_log_p = th.where(self.masks, p_log_p, th.zeros_like(p_log_p))
        return -p_log_p.sum(-1)

    def mode(self) -> th.Tensor:
        """The most likely action of each agent ``[B, n_agents]``."""
        return self.log_pi.argmax(dim=-1)

    def sample(self) -> th.Tensor:
        """One action per agent ``[B, n_agents]`` (one ``torch.multinomial`` draw per row, as ``Categorical``)."""
        flat = self.log_pi.exp().reshape(-1, self.log_pi.shape[-1])
        return th.multinomial(flat, 1).reshape(self.log_pi.shape[:-1])

    def get_actions(self, deterministic: bool = False) -> th.Tensor:
        """``mode()`` or ``sample()``, as SB3's ``Distribution.get_actions``."""
        return self.mode() if deterministic else self.sample()


__all__: list[Any] = [
    "MASKED_LOGIT",
    "GroupedMaskedCategorical",
    "MaskedCategoricalDistribution",
    "apply_action_mask",
    "joint_masks_tensor",
]
