"""The paper's baselines, built from the package's parts (docs/design.md, 7): MA-AIRL, Co-GAIL, behaviour cloning, and SB3
PPO over SuperSuit (the comparator SB3 users run today); and decentralized GAIL (DecAIRL with GAIL's discriminator)."""

from sb3_decairl.baselines.bc import BC
from sb3_decairl.baselines.co_gail import CoGAIL
from sb3_decairl.baselines.dec_gail import DecGAIL
from sb3_decairl.baselines.ma_airl import MAAIRL
from sb3_decairl.baselines.supersuit_ppo import SuperSuitPPO

__all__ = ["BC", "CoGAIL", "DecGAIL", "MAAIRL", "SuperSuitPPO"]
