"""Dec-PPO: decentralized actors, a centralized critic, per-agent PPO clipping."""

from sb3_decairl.dec_ppo.buffers import DecRolloutBuffer
from sb3_decairl.dec_ppo.dec_ppo import DecPPO
from sb3_decairl.dec_ppo.policies import DecActorCriticPolicy, LocalPolicy

__all__ = ["DecActorCriticPolicy", "DecPPO", "DecRolloutBuffer", "LocalPolicy"]
