"""The settings of the baselines with files of their own: :class:`BCConfig` (``sb3_decairl.BC/1``),
:class:`CoGAILConfig` (``sb3_decairl.CoGAIL/1``), :class:`SuperSuitPPOConfig` (``sb3_decairl.SuperSuitPPO/1``), and the file schemas they make with the files' other fields."""

from __future__ import annotations

import dataclasses

from sb3_decairl.common.limits import MAX_EPOCHS
from sb3_decairl.configs.dec_airl import bc_batch_size_setting, bc_lr_setting, demo_batch_size_setting, disc_lr_setting
from sb3_decairl.configs.settings import TrainerConfig, choice_setting, file_schema, float_setting, int_setting
from sb3_decairl.persistence import records, schema

__all__ = ["BC_FILE", "CO_GAIL_FILE", "SUPERSUIT_PPO_FILE", "BCConfig", "CoGAILConfig", "SuperSuitPPOConfig"]


@dataclasses.dataclass(frozen=True)
class BCConfig(TrainerConfig):
    """The settings of :class:`~sb3_decairl.baselines.BC` that its file stores (the contract:
    :mod:`sb3_decairl.configs.settings`; the arguments are documented at :class:`~sb3_decairl.baselines.BC`).

    :param bc_batch_size: demonstration rows per gradient step, in ``[1, MAX_BATCH_SIZE]`` (files before it: ``256``)
    :param bc_lr: Adam learning rate, ``> 0`` (files before it: ``1e-3``)
    """

    bc_batch_size: int = bc_batch_size_setting(file_default=256)
    bc_lr: float = bc_lr_setting(file_default=1e-3)


@dataclasses.dataclass(frozen=True)
class CoGAILConfig(TrainerConfig):
    """The settings of :class:`~sb3_decairl.baselines.CoGAIL` that its file stores, every one in every file (the
    contract: :mod:`sb3_decairl.configs.settings`; the arguments are documented at
    :class:`~sb3_decairl.baselines.CoGAIL`). The code and inverse losses' weights are the generator's
    (``CoGAILPPO``'s arguments), the discriminator's widths its net's configuration.

    :param demo_batch_size: rows per discriminator step, in ``[1, MAX_BATCH_SIZE]``
    :param disc_epochs: discriminator passes over each rollout, ``>= 0``
    :param disc_warmup_rounds: the first rounds, ``>= 0``, that take ``disc_warmup_epochs`` passes
    :param disc_warmup_epochs: passes of those rounds, ``>= 0``
    :param disc_lr: the discriminator's Adam learning rate, ``> 0``
    :param grad_penalty: weight of the gradient penalty, ``>= 0``
    :param bc_epochs: behaviour-cloning epochs before the first round, ``>= 0``
    :param bc_batch_size: rows per behaviour-cloning step
    :param bc_lr: behaviour cloning's Adam learning rate, ``> 0``
    """

    demo_batch_size: int = demo_batch_size_setting(128)
    disc_epochs: int = int_setting(5, minimum=0, maximum=MAX_EPOCHS)
    disc_warmup_rounds: int = int_setting(1, minimum=0, maximum=MAX_EPOCHS)
    disc_warmup_epochs: int = int_setting(50, minimum=0, maximum=MAX_EPOCHS)
    disc_lr: float = disc_lr_setting()
    grad_penalty: float = float_setting(10.0, minimum=0.0)
    bc_epochs: int = int_setting(30, minimum=0, maximum=MAX_EPOCHS)
    bc_batch_size: int = bc_batch_size_setting(128)
    bc_lr: float = bc_lr_setting(3e-4)


@dataclasses.dataclass(frozen=True)
class SuperSuitPPOConfig(TrainerConfig):
    """The settings of :class:`~sb3_decairl.baselines.SuperSuitPPO` that its file stores, every one in every file (the
    contract: :mod:`sb3_decairl.configs.settings`; the arguments are documented at
    :class:`~sb3_decairl.baselines.SuperSuitPPO`). The env copies (``n_envs``, ``n_copies`` in earlier files) and the
    reward net's widths (``reward_hid_sizes``) are the file's other fields.

    :param demo_batch_size: expert transitions per discriminator update, in ``[1, MAX_BATCH_SIZE]``
    :param n_disc_updates_per_round: discriminator gradient steps per round, ``>= 0``
    :param disc_lr: the discriminator's Adam learning rate, ``>= 0`` (the bound its files always had: a file of a
        trainer built with ``0`` still loads)
    :param gen_reward: ``"airl"``, ``"softplus"`` or ``"shaped"`` (kept by the discriminator)
    """

    demo_batch_size: int = demo_batch_size_setting()
    n_disc_updates_per_round: int = int_setting(2, minimum=0, maximum=MAX_EPOCHS)
    disc_lr: float = float_setting(1e-3, minimum=0.0)
    gen_reward: str = choice_setting("airl", records.GEN_REWARDS, attribute=False)


#: the schema of ``sb3_decairl.BC/1`` files
BC_FILE = file_schema(BCConfig, records.BC_FIELDS, schema.BC_CHECKS)
#: the schema of ``sb3_decairl.CoGAIL/1`` files
CO_GAIL_FILE = file_schema(CoGAILConfig, records.CO_GAIL_FIELDS, schema.CO_GAIL_CHECKS)
#: the schema of ``sb3_decairl.SuperSuitPPO/1`` files
SUPERSUIT_PPO_FILE = file_schema(SuperSuitPPOConfig, records.SUPERSUIT_PPO_FIELDS, schema.SUPERSUIT_PPO_CHECKS)
