"""The user's SB3 callbacks of a trainer's ``learn`` see the trainer, not the SB3 algorithm it drives.

DecAIRL and the baselines run their rounds inside an SB3 algorithm's ``learn`` (DecPPO, SB3's PPO). Handed to that
``learn`` as they are, callbacks would get the algorithm as their ``model``: SB3's ``CheckpointCallback`` and
``EvalCallback(best_model_save_path=...)`` would save the generator alone (in SB3's pickled format, without the
discriminator), and ``EvalCallback`` would evaluate SuperSuit's per-agent network on joint observations. Wrapped
by :func:`for_trainer`, they get the trainer: ``model.save`` saves the whole trainer (its own format),
``model.predict`` takes joint observations, ``model.num_timesteps`` counts joint env steps. SB3's ``EvalCallback``
on an env with action masks evaluates with them (:func:`~sb3_decairl.evaluation.masks.evaluate_callbacks_with_masks`).
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ConvertCallback
from stable_baselines3.common.type_aliases import MaybeCallback

from sb3_decairl.evaluation.masks import evaluate_callbacks_with_masks, match_eval_normalization


class TrainerCallbacks(CallbackList):
    """Callbacks initialized with ``trainer`` as their model; the SB3 algorithm calls them as usual.

    :param trainer: the trainer (it must answer ``get_env``, ``logger``, ``num_timesteps``, ``predict``, ``save``)
    :param callbacks: the user's callbacks
    """

    def __init__(self, trainer: Any, callbacks: list[BaseCallback]) -> None:
        super().__init__(callbacks)
        self.trainer = trainer

    def _init_callback(self) -> None:
        for callback in self.callbacks:
            callback.init_callback(self.trainer)
            evaluate_callbacks_with_masks(callback)  # SB3's EvalCallback on a masked env: evaluate with the masks
            match_eval_normalization(callback)


def for_trainer(trainer: Any, callback: MaybeCallback) -> BaseCallback | None:
    """``callback`` (one, a list, or a function ``(locals, globals) -> bool`` as SB3 takes them) for ``trainer``."""
    if callback is None:
        return None
    callbacks = list(callback) if isinstance(callback, list) else [callback]
    return TrainerCallbacks(trainer, [c if isinstance(c, BaseCallback) else ConvertCallback(c) for c in callbacks])
