"""Dec-MDP domains, one subpackage each, and the gymnasium registration of their joint envs.

- :mod:`sb3_decairl.envs.onion`: the onion-sorting line (discrete; ``model``, ``env``, ``vec_env``, ``render``,
  ``tasks``)
- :mod:`sb3_decairl.envs.feeding`: cooperative feeding on pybullet (continuous; ``env``, ``scene``, ``expert``,
  ``training``)

``gymnasium.make("sb3_decairl/OnionSorting-v0")`` and ``gymnasium.make("sb3_decairl/Feeding-v0")``
give the joint (single-agent view) envs; the PettingZoo parallel envs are importable classes.
``make_joint_vec_env("sb3_decairl/OnionSorting-v0", n_envs)`` builds the batched
:class:`~sb3_decairl.envs.onion.vec_env.OnionSortingVecEnv` (same transitions as copies of the id). The onion line's
classes are importable from here (``from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv``); the
feeding env's from :mod:`sb3_decairl.envs.feeding` (it imports pybullet when they are first used).

The modules the domains lived in before (``sb3_decairl.envs.onion_sorting``, ``sb3_decairl.envs.feeding_expert``,
...; :data:`sb3_decairl.common.deprecation.MOVED_MODULES`) still import for a release, with a ``DeprecationWarning``
naming the new module.
"""

from typing import Any

from gymnasium.envs.registration import register, registry
from stable_baselines3.common.vec_env import VecEnv

from sb3_decairl.common.joint_env import register_batched_vec_env
from sb3_decairl.envs.onion.env import OnionSortingEnv, OnionSortingExpert
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

#: the gymnasium id of the onion-sorting joint env (registered by ``import sb3_decairl``)
ONION_SORTING_ID = "sb3_decairl/OnionSorting-v0"
#: the gymnasium id of the feeding joint env (registered by ``import sb3_decairl``)
FEEDING_ID = "sb3_decairl/Feeding-v0"

_JOINT_ENVS = {
    ONION_SORTING_ID: "sb3_decairl.envs.onion.env:make_joint_onion_sorting_env",
    FEEDING_ID: "sb3_decairl.envs.feeding.env:make_joint_feeding_env",
}

for _env_id, _entry_point in _JOINT_ENVS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, disable_env_checker=True)


def _onion_sorting_vec_env(n_envs: int, seed: int | None = None, **env_kwargs: Any) -> VecEnv:
    return OnionSortingVecEnv(n_envs, seed=seed, **env_kwargs)


register_batched_vec_env(ONION_SORTING_ID, _onion_sorting_vec_env)

__all__ = ["FEEDING_ID", "ONION_SORTING_ID", "OnionSortingEnv", "OnionSortingExpert", "OnionSortingVecEnv"]
