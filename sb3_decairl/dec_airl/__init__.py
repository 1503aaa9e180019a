"""Dec-AIRL: the adversarial trainer and its reward networks."""

from sb3_decairl.dec_airl.dec_airl import DecAIRL, DecAIRLConfig
from sb3_decairl.dec_airl.discriminator import AIRLDiscriminator
from sb3_decairl.dec_airl.reward_nets import ShapedRewardNet, StateActionRewardNet, build_reward_net

__all__ = [
    "AIRLDiscriminator",
    "DecAIRL",
    "DecAIRLConfig",
    "ShapedRewardNet",
    "StateActionRewardNet",
    "build_reward_net",
]
