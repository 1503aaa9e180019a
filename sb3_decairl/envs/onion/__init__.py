"""The human-robot onion-sorting line (paper section 4.2, docs/design.md, 5.1), discrete.

- :mod:`~sb3_decairl.envs.onion.model`: the tabular model (states, rule tables, value iteration) and the optimal
  joint expert :class:`OnionSortingExpert`
- :mod:`~sb3_decairl.envs.onion.env`: :class:`OnionSortingEnv` (the PettingZoo parallel env) and its joint env
  (:func:`make_joint_onion_sorting_env`, registered as ``sb3_decairl/OnionSorting-v0``)
- :mod:`~sb3_decairl.envs.onion.vec_env`: :class:`OnionSortingVecEnv`, the batched SB3 ``VecEnv`` of the joint env
- :mod:`~sb3_decairl.envs.onion.render`: the RGB pictures of a joint state
- :mod:`~sb3_decairl.envs.onion.tasks`: the line's experiments (demonstrations, the paper's measures); it imports
  ``demos`` and ``evaluation``, so it is not imported here (:mod:`sb3_decairl.tasks` gives its names)
"""

from sb3_decairl.envs.onion.env import OnionSortingEnv, make_joint_onion_sorting_env, perceive_global_state
from sb3_decairl.envs.onion.model import OnionSortingExpert
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

__all__ = [
    "OnionSortingEnv",
    "OnionSortingExpert",
    "OnionSortingVecEnv",
    "make_joint_onion_sorting_env",
    "perceive_global_state",
]
