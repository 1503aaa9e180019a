"""The behaviour-cloning term of the generator's loss, as an object the trainer hands to its generator.

DecPPO adds its ``aux_loss_fn()`` to every minibatch loss; the trainers that keep the demonstrated actions while the
learned reward shapes the rest (``bc_coef > 0``, BC-regularized adversarial imitation as in DAPG and GAIL+BC) hand it
a :class:`BCLoss`, which holds the weight and draws its own demonstration rows: the generator needs nothing of the
trainer but this object.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th

#: ``() -> (observations as the actors read them, demonstrated joint actions, joint masks or None)`` of a fresh batch
DemoDraw = Callable[[], tuple[th.Tensor, th.Tensor, np.ndarray | None]]


class BCLoss:
    """``coef * mean_rows(-sum_i log pi_i(a_i | s_i))`` over a fresh batch of demonstration rows at every call.

    :param coef: the term's weight (``bc_coef``)
    :param generator: the algorithm whose policy is cloned (its ``policy`` is read at every call, so a rebuilt policy
        is the one cloned)
    :param draw: the batch of demonstration rows of one call (the trainer's, from its demo-sampling stream)
    """

    def __init__(self, coef: float, generator: Any, draw: DemoDraw) -> None:
        self.coef = float(coef)
        self.generator = generator
        self.draw = draw

    def __call__(self) -> th.Tensor:
        """The term on a fresh batch (a scalar tensor with gradient to the actors)."""
        obs, acts, masks = self.draw()
        _, log_probs, _ = self.generator.policy.evaluate_actions_per_agent(obs, acts, masks)
        return -self.coef * log_probs.sum(dim=1).mean()

    def __repr__(self) -> str:
        return f"BCLoss(coef={self.coef})"
