"""Baselines built from the package's parts (DESIGN section 7): Co-GAIL (the MMDP with a latent strategy code)."""

from sb3_decairl.baselines.co_gail import CoGAIL

__all__ = ["CoGAIL"]
