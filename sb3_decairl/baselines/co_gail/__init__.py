"""Co-GAIL (Wang et al., CoRL 2021) built from the package's parts, in the shape of ``ma_airl/``: the trainer
(``co_gail.py``), its generator (``policies.py``: the co-policy, its PPO, the deployment agent) and its networks and
losses (``nets.py``)."""

from sb3_decairl.baselines.co_gail.co_gail import DEFAULT_GEN_KWARGS, DEFAULT_POLICY_KWARGS, CoGAIL, LinearDecay
from sb3_decairl.baselines.co_gail.nets import (
    GAILDiscriminator,
    RecognitionNet,
    ReturnNormalizer,
    code_consistency_loss,
    gradient_penalty,
)
from sb3_decairl.baselines.co_gail.policies import CoGAILAgentPolicy, CoGAILPolicy, CoGAILPPO
from sb3_decairl.configs.baselines import CoGAILConfig

__all__ = [
    "DEFAULT_GEN_KWARGS",
    "DEFAULT_POLICY_KWARGS",
    "CoGAIL",
    "CoGAILAgentPolicy",
    "CoGAILConfig",
    "CoGAILPPO",
    "CoGAILPolicy",
    "GAILDiscriminator",
    "LinearDecay",
    "RecognitionNet",
    "ReturnNormalizer",
    "code_consistency_loss",
    "gradient_penalty",
]
