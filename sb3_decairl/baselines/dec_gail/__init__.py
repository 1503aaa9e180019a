"""Decentralized GAIL: DecAIRL's local actors, centralized critic and round with GAIL's discriminator D(s, a) on the
joint state and action (gradient penalty, generator reward -log(1 - D))."""

from sb3_decairl.baselines.dec_gail.dec_gail import (
    DEFAULT_GRAD_PENALTY,
    DecGAIL,
    DecGAILConfig,
    DecGAILDiscriminator,
    gail_discriminator_step,
)

__all__ = ["DEFAULT_GRAD_PENALTY", "DecGAIL", "DecGAILConfig", "DecGAILDiscriminator", "gail_discriminator_step"]
