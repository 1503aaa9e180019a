"""Behaviour cloning per agent on local observations."""

from sb3_decairl.baselines.bc.bc import BC

__all__ = ["BC"]
