"""Behaviour cloning per agent on local observations."""

from sb3_decairl.baselines.bc.bc import BC
from sb3_decairl.configs.baselines import BCConfig

__all__ = ["BC", "BCConfig"]
