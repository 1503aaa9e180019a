"""The settings of the baselines with files of their own: :class:`BCConfig` (``sb3_decairl.BC/1``),
:class:`CoGAILConfig` (``sb3_decairl.CoGAIL/1``), and the file schemas they make with the files' other fields."""

from __future__ import annotations

import dataclasses

from sb3_decairl.configs.dec_airl import (bc_batch_size_setting, bc_lr_setting, demo_batch_size_setting,
                                          disc_lr_setting, file_schema)
from sb3_decairl.configs.settings import TrainerConfig
from sb3_decairl.persistence import records, schema

__all__ = ["BC_FILE", "BCConfig"]


@dataclasses.dataclass(frozen=True)
class BCConfig(TrainerConfig):
    """The settings of :class:`~sb3_decairl.baselines.BC` that its file stores (the contract:
    :mod:`sb3_decairl.configs.settings`; the arguments are documented at :class:`~sb3_decairl.baselines.BC`).

    :param bc_batch_size: demonstration rows per gradient step, in ``[1, MAX_BATCH_SIZE]`` (files before it: ``256``)
    :param bc_lr: Adam learning rate, ``> 0`` (files before it: ``1e-3``)
    """

    bc_batch_size: int = bc_batch_size_setting(file_default=256)
    bc_lr: float = bc_lr_setting(file_default=1e-3)


#: the schema of ``sb3_decairl.BC/1`` files
BC_FILE = file_schema(BCConfig, records.BC_FIELDS, schema.BC_CHECKS)
