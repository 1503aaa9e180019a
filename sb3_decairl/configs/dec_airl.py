"""The settings of the DecAIRL family: :class:`DecAIRLConfig` (DecAIRL and MAAIRL, file format
``sb3_decairl.DecAIRL/2``) and :class:`DecGAILConfig` (``sb3_decairl.DecGAIL/1``), and the file schemas they make with
the files' other fields (:data:`DEC_AIRL_FILE`, :data:`DEC_GAIL_FILE`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from sb3_decairl.common.bc_row_weights import BC_STATE_WEIGHTS
from sb3_decairl.common.limits import MAX_BATCH_SIZE, MAX_EPOCHS, MAX_TIMESTEPS
from sb3_decairl.configs.settings import (REQUIRED, TrainerConfig, bool_setting, choice_setting, file_schema,
                                          float_setting, int_setting)
from sb3_decairl.persistence import records, schema

__all__ = ["DEC_AIRL_FILE", "DEC_GAIL_FILE", "DEFAULT_BC_STATE_WEIGHTS", "DEFAULT_GRAD_PENALTY", "DecAIRLConfig",
           "DecGAILConfig", "bc_batch_size_setting", "bc_lr_setting", "demo_batch_size_setting", "disc_lr_setting"]

#: How the behaviour-cloning term draws its rows by default (``bc_state_weights``).
DEFAULT_BC_STATE_WEIGHTS = "visited"
#: weight of DecGAIL's gradient penalty by default (WGAN-GP's and Co-GAIL's 10)
DEFAULT_GRAD_PENALTY = 10.0


# the settings several trainers share, each defined once
def demo_batch_size_setting(default: int = 1024, file_default: Any = REQUIRED) -> Any:
    """Expert transitions (and as many generator transitions) per discriminator update."""
    return int_setting(default, minimum=1, maximum=MAX_BATCH_SIZE, file_default=file_default)


def disc_lr_setting(default: float = 1e-3, file_default: Any = REQUIRED) -> Any:
    """Adam learning rate of the discriminator (``> 0``)."""
    return float_setting(default, minimum=0.0, strict_minimum=True, file_default=file_default)


def bc_batch_size_setting(default: int = 256, file_default: Any = REQUIRED) -> Any:
    """Demonstration rows per behaviour-cloning step."""
    return int_setting(default, minimum=1, maximum=MAX_BATCH_SIZE, file_default=file_default)


def bc_lr_setting(default: float = 1e-3, file_default: Any = REQUIRED) -> Any:
    """Adam learning rate of behaviour cloning (``> 0``)."""
    return float_setting(default, minimum=0.0, strict_minimum=True, file_default=file_default)


def _bc_state_weights_of(config: Mapping[str, Any]) -> str:
    """A file's ``bc_state_weights`` when it lacks the field: files of the option's earlier form say
    ``bc_balance_states``, files from before either drew uniformly."""
    return "balanced" if config.get("bc_balance_states", False) else "uniform"


@dataclasses.dataclass(frozen=True)
class DecAIRLConfig(TrainerConfig):
    """The settings of :class:`~sb3_decairl.DecAIRL` (and :class:`~sb3_decairl.baselines.MAAIRL`) that its file
    stores, each with its default, its check, its schema entry and its value in files that predate it (the contract:
    :mod:`sb3_decairl.configs.settings`). The constructor's arguments of the same names are documented at
    :class:`~sb3_decairl.DecAIRL`; ``DecAIRLConfig(...)`` checks values as the constructor does, and
    ``DecAIRL(env, demos, **config.to_dict())`` builds a trainer of a config's settings.

    :param demo_batch_size: expert transitions per discriminator update, in ``[1, MAX_BATCH_SIZE]``
    :param n_disc_updates_per_round: discriminator gradient steps per round, ``>= 0``
    :param disc_lr: the discriminator's Adam learning rate, ``> 0``
    :param gen_reward: ``"airl"``, ``"softplus"`` or ``"shaped"`` (kept by the discriminator)
    :param bc_epochs: behaviour-cloning warm-start epochs, ``>= 0`` (files before it: ``0``)
    :param bc_batch_size: rows per behaviour-cloning step (files before it: ``256``)
    :param bc_lr: behaviour cloning's Adam learning rate, ``> 0`` (files before it: ``1e-3``)
    :param bc_coef: weight of the behaviour-cloning term, ``>= 0`` (files from before the term trained without it:
        ``0.0``, while the constructor's default is ``1.0``)
    :param bc_state_weights: one of ``("uniform", "balanced", "visited")``; ``None`` is
        :data:`DEFAULT_BC_STATE_WEIGHTS` (files before it: ``"balanced"`` where they say ``bc_balance_states``,
        else ``"uniform"``)
    :param freeze_obs_stats: fix the observation statistics to the demonstration states (files before it: ``False``)
    :param normalize_gen_reward: standardize the generator's rewards (files before it: ``False``)
    :param actor_warmup_steps: env steps with the actors fixed, ``>= 0`` (files before it: ``0``)
    :param warmup_learning_rate: the generator's learning rate during the warm-up, ``>= 0`` or ``None`` (files
        before it: ``None``)
    :param uniform_negatives: share of rollout actions drawn uniformly, in ``[0, 1)`` (files before it: ``0.0``)
    """

    demo_batch_size: int = demo_batch_size_setting()
    n_disc_updates_per_round: int = int_setting(2, minimum=0, maximum=MAX_EPOCHS)  # BC has none
    disc_lr: float = disc_lr_setting()
    gen_reward: str = choice_setting("airl", records.GEN_REWARDS, attribute=False)
    bc_epochs: int = int_setting(0, minimum=0, maximum=MAX_EPOCHS, file_default=0)
    bc_batch_size: int = bc_batch_size_setting(file_default=256)
    bc_lr: float = bc_lr_setting(file_default=1e-3)
    bc_coef: float = float_setting(1.0, minimum=0.0, file_default=0.0)  # files from before the term trained without it
    bc_state_weights: str | None = choice_setting(None, BC_STATE_WEIGHTS, none_is=DEFAULT_BC_STATE_WEIGHTS,
                                                  file_default=_bc_state_weights_of)
    freeze_obs_stats: bool = bool_setting(False, file_default=False)
    normalize_gen_reward: bool = bool_setting(False, file_default=False)
    actor_warmup_steps: int = int_setting(0, minimum=0, maximum=MAX_TIMESTEPS, file_default=0)
    warmup_learning_rate: float | None = float_setting(None, minimum=0.0, nullable=True, file_default=None)
    uniform_negatives: float = float_setting(0.0, minimum=0.0, maximum=1.0, below_maximum="some rollout rows kept",
                                             file_default=0.0)


@dataclasses.dataclass(frozen=True)
class DecGAILConfig(DecAIRLConfig):
    """The settings of :class:`~sb3_decairl.baselines.DecGAIL`: DecAIRL's, with GAIL's generator reward only and the
    gradient penalty. Its format has no earlier files: every file holds every field.

    :param gen_reward: ``"softplus"`` only (GAIL's ``-log(1 - D)``)
    :param grad_penalty: weight of the gradient penalty, ``>= 0``
    """

    every_file_has_every_field = True

    gen_reward: str = choice_setting(
        "softplus", ("softplus",), attribute=False,
        refusal="DecGAIL's generator reward is GAIL's -log(1 - D), gen_reward='softplus'; got {value!r}")
    grad_penalty: float = float_setting(DEFAULT_GRAD_PENALTY, minimum=0.0)


#: the schema of ``sb3_decairl.DecAIRL/2`` files (DecAIRL's, MAAIRL's)
DEC_AIRL_FILE = file_schema(DecAIRLConfig, records.DEC_AIRL_FIELDS, schema.DEC_AIRL_CHECKS)
#: the schema of ``sb3_decairl.DecGAIL/1`` files
DEC_GAIL_FILE = file_schema(DecGAILConfig, records.DEC_GAIL_FIELDS, schema.DEC_GAIL_CHECKS)
