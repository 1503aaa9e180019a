"""The trainers' typed configs: one dataclass per algorithm, the single source of each setting a trainer's file stores
(its default, its check, its schema entry, its value in files that predate it; the contract:
:mod:`sb3_decairl.configs.settings`).

- :class:`DecAIRLConfig`: DecAIRL's and MAAIRL's (``sb3_decairl.DecAIRL/2``), :class:`DecGAILConfig`: DecGAIL's;
  :class:`BCConfig`: BC's, :class:`CoGAILConfig`: Co-GAIL's, :class:`SuperSuitPPOConfig`: SuperSuitPPO's; also exported by :mod:`sb3_decairl.dec_airl` and the baselines' packages.

It sits between the ground floor (:mod:`sb3_decairl.persistence`, whose records hold each file's other fields) and the
algorithms: the registry takes the whole file schemas from here (:data:`DEC_AIRL_FILE`, ...), the trainers check their
arguments, write and read their settings through the configs.
"""

from sb3_decairl.configs.baselines import (BC_FILE, CO_GAIL_FILE, SUPERSUIT_PPO_FILE, BCConfig, CoGAILConfig,
                                           SuperSuitPPOConfig)
from sb3_decairl.configs.dec_airl import (DEC_AIRL_FILE, DEC_GAIL_FILE, DEFAULT_BC_STATE_WEIGHTS, DEFAULT_GRAD_PENALTY,
                                          DecAIRLConfig, DecGAILConfig)
from sb3_decairl.configs.settings import REQUIRED, Setting, TrainerConfig

__all__ = ["BC_FILE", "CO_GAIL_FILE", "BCConfig", "CoGAILConfig", "DEC_AIRL_FILE", "DEC_GAIL_FILE", "DEFAULT_BC_STATE_WEIGHTS", "DEFAULT_GRAD_PENALTY", "REQUIRED",
           "SUPERSUIT_PPO_FILE", "DecAIRLConfig", "DecGAILConfig", "Setting", "SuperSuitPPOConfig", "TrainerConfig"]
