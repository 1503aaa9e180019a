"""Dec-MDP domains, and the gymnasium registration of their joint envs.

``gymnasium.make("sb3_decairl/OnionSorting-v0")`` and ``gymnasium.make("sb3_decairl/Feeding-v0")``
give the joint (single-agent view) envs; the PettingZoo parallel envs are importable classes.
"""

from gymnasium.envs.registration import register, registry

_JOINT_ENVS = {
    "sb3_decairl/OnionSorting-v0": "sb3_decairl.envs.onion_sorting:make_joint_onion_sorting_env",
    "sb3_decairl/Feeding-v0": "sb3_decairl.envs.feeding:make_joint_feeding_env",
}

for _env_id, _entry_point in _JOINT_ENVS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, disable_env_checker=True)
