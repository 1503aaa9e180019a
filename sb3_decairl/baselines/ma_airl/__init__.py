"""MA-AIRL: per-agent AIRL discriminators, rewards and critics, actors on the global state."""

from sb3_decairl.baselines.ma_airl.ma_airl import MAAIRL
from sb3_decairl.baselines.ma_airl.policies import PerAgentCriticPolicy, PerAgentCriticPPO, PerAgentRolloutBuffer
from sb3_decairl.baselines.ma_airl.reward_nets import PerAgentRewardNets, build_per_agent_reward_nets

__all__ = [
    "MAAIRL",
    "PerAgentCriticPPO",
    "PerAgentCriticPolicy",
    "PerAgentRewardNets",
    "PerAgentRolloutBuffer",
    "build_per_agent_reward_nets",
]
