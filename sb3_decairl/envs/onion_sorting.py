"""Earlier home of :mod:`sb3_decairl.envs.onion.env`: importing it still works for a release, with a
``DeprecationWarning`` naming the new path (:func:`sb3_decairl.common.deprecation.moved_module`). It also gives
:class:`~sb3_decairl.envs.onion.vec_env.OnionSortingVecEnv`, which this module held before it had a module of its own
(an earlier README imported it from here).
"""

from sb3_decairl.common.deprecation import moved_module

moved_module(
    globals(),
    extra={
        "OnionSortingVecEnv": "sb3_decairl.envs.onion.vec_env:OnionSortingVecEnv",
    },
)
