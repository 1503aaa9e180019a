"""Action distributions of the Dec-PPO actors: SB3's categorical with sb3-contrib's invalid-action masking."""

from __future__ import annotations

import torch as th
from sb3_contrib.common.maskable.distributions import MaskableCategorical
from stable_baselines3.common.distributions import CategoricalDistribution


class _MaskedCategorical(MaskableCategorical):
    """sb3-contrib's ``MaskableCategorical`` built with one ``Categorical.__init__`` instead of two.

    ``MaskableCategorical(logits=l, masks=m)`` normalizes ``l``, replaces the masked entries by -1e8 and
    re-initializes (normalizing again). This does the same arithmetic in the same order (same values bit for
    bit) but skips the first distribution construction and its argument validation: the masked update of
    Dec-PPO builds one such distribution per agent per minibatch and per rollout step.
    """

    def __init__(self, logits: th.Tensor, masks: th.Tensor) -> None:  # noqa: D107
        original = logits - logits.logsumexp(dim=-1, keepdim=True)
        self.masks = masks.to(dtype=th.bool, device=logits.device).reshape(original.shape)
        self._original_logits = original
        th.distributions.Categorical.__init__(self, logits=th.where(self.masks, original, -1e8))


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
