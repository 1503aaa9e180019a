"""The paper's experiments as reusable pieces, by domain (the onion line's live in
:mod:`sb3_decairl.envs.onion.tasks`; the generic perception wrapper in :mod:`sb3_decairl.common.perception`).

The command line, the quickstart and the benchmarks import them from here.
"""

from sb3_decairl.common.perception import PerceivingPolicy
from sb3_decairl.envs.onion.tasks import (
    ONION_AGENTS,
    evaluate_onion,
    onion_action_masks,
    onion_batch_vec_env,
    onion_perceiving_team,
    onion_reachable_states,
    onion_static_metrics,
    record_onion_demos,
)

__all__ = [
    "ONION_AGENTS",
    "PerceivingPolicy",
    "evaluate_onion",
    "onion_action_masks",
    "onion_batch_vec_env",
    "onion_perceiving_team",
    "onion_reachable_states",
    "onion_static_metrics",
    "record_onion_demos",
]
