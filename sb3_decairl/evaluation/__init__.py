"""The paper's metrics (learned behaviour accuracy, adverse interactions, team precision/recall, episode reward),
evaluation with action masks, and the callbacks that report them during training.

Each job has its module: asking a team for joint actions (:mod:`~sb3_decairl.evaluation.predictions`), LBA
(:mod:`~sb3_decairl.evaluation.behaviour_accuracy`), adverse interactions (:mod:`~sb3_decairl.evaluation.adverse`),
team precision/recall (:mod:`~sb3_decairl.evaluation.precision_recall`), episode rollouts
(:mod:`~sb3_decairl.evaluation.rollouts`), the random team and the fraction of the way from random to expert
(:mod:`~sb3_decairl.evaluation.random_team`), significance tests (:mod:`~sb3_decairl.evaluation.significance`) and
result tables (:mod:`~sb3_decairl.evaluation.tables`); their public functions are imported here. Evaluation with
the env's masks (:mod:`~sb3_decairl.evaluation.masks`), global-state actors on perceived states
(:mod:`~sb3_decairl.evaluation.perceived_views`) and the training callbacks (:mod:`~sb3_decairl.evaluation.callbacks`)
are imported from their modules.

Everything here is generic: facts of a domain (its evaluation states, which states are interaction states, its
expert, its perception noise) come in as arguments.
"""

from sb3_decairl.evaluation.adverse import adverse_interaction_mask, adverse_interactions, count_adverse
from sb3_decairl.evaluation.behaviour_accuracy import lba
from sb3_decairl.evaluation.learned_reward import expert_ranking, reward_quality
from sb3_decairl.evaluation.precision_recall import COUNT_KEYS, team_precision_recall
from sb3_decairl.evaluation.predictions import PolicyLike, accepts_action_masks, joint_predict
from sb3_decairl.evaluation.random_team import RandomTeam, fraction_of_expert
from sb3_decairl.evaluation.rollouts import evaluate_team
from sb3_decairl.evaluation.significance import wilcoxon_rank_sum
from sb3_decairl.evaluation.tables import format_table

__all__ = [
    "COUNT_KEYS",
    "PolicyLike",
    "RandomTeam",
    "accepts_action_masks",
    "adverse_interaction_mask",
    "adverse_interactions",
    "count_adverse",
    "evaluate_team",
    "expert_ranking",
    "format_table",
    "fraction_of_expert",
    "joint_predict",
    "lba",
    "reward_quality",
    "team_precision_recall",
    "wilcoxon_rank_sum",
]
