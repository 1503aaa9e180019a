"""Cooperative feeding (paper section 4.1, docs/design.md, 5.2): a KUKA iiwa feeds a seated human, on stock pybullet.

- :mod:`~sb3_decairl.envs.feeding.env`: :class:`FeedingEnv` (the PettingZoo parallel env), the joint env
  (:func:`make_joint_feeding_env`, registered as ``sb3_decairl/Feeding-v0``), the observation layout and the robot's
  perception rules (:func:`feeding_true_state`, :func:`feeding_robot_view`)
- :mod:`~sb3_decairl.envs.feeding.scene`: the pybullet scene (robot, spoon, food, human body)
- :mod:`~sb3_decairl.envs.feeding.expert`: the scripted joint expert (:class:`FeedingScriptedExpert`)
- :mod:`~sb3_decairl.envs.feeding.training`: the package's feeding run (``FEEDING_TRAINING_ENV_KWARGS``,
  ``FEEDING_DEC_AIRL_CONFIG``); it imports neither pybullet nor the env

This package replaces the module ``sb3_decairl.envs.feeding``: every public name of that module is still importable
from here (``from sb3_decairl.envs.feeding import FeedingEnv``). They are loaded from
:mod:`~sb3_decairl.envs.feeding.env` on first use, so that importing :mod:`~sb3_decairl.envs.feeding.training`
does not start pybullet. The module's other names (its private helpers and imports) still resolve here for a
release, with a ``DeprecationWarning`` naming :mod:`sb3_decairl.envs.feeding.env`.
"""

from __future__ import annotations

import importlib
import warnings
from typing import Any

#: the public names of the earlier module ``sb3_decairl.envs.feeding``, now defined in ``sb3_decairl.envs.feeding.env``
__all__ = [
    "ACTIVE",
    "AGENTS",
    "CAMERAS",
    "EATEN",
    "FOOD_EATEN_REWARD",
    "FOOD_HIT_PENALTY",
    "FOOD_MOUTH_RADIUS",
    "FOOD_SPILLED_PENALTY",
    "HEAD_START_RANGE",
    "HIGH_PRESSURE",
    "HIT",
    "HUMAN_FORCE",
    "HUMAN_GAIN",
    "HUMAN_OWN_HEAD",
    "HUMAN_OWN_SPOON_FORCE",
    "MAX_DELTA",
    "MOUTH_CONTACT_RADIUS",
    "NOMINAL_MOUTH",
    "N_SUBSTEPS",
    "ROBOT_FORCE",
    "ROBOT_GAIN",
    "ROBOT_OBS_DIM",
    "ROBOT_PERCEIVED_HUMAN",
    "SETTLE_SUBSTEPS",
    "SPILLED",
    "SPILL_DISTANCE",
    "SPOON_START_JITTER",
    "SPOON_START_OFFSET",
    "SPOON_START_YAW_JITTER",
    "W_ACTION",
    "W_DISTANCE",
    "W_EE_SPEED",
    "W_FORCE",
    "W_HIGH_PRESSURE",
    "ContactSummary",
    "FeedingEnv",
    "available_render_modes",
    "feeding_robot_view",
    "feeding_true_state",
    "has_display",
    "make_joint_feeding_env",
]

_SUBMODULES = ("env", "expert", "scene", "training")


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    if name.startswith("__"):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    env = importlib.import_module(f"{__name__}.env")
    if name not in __all__:
        if not hasattr(env, name):
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        warnings.warn(f"{__name__}.{name} is now {__name__}.env.{name}; import it from there "
                      f"({__name__} keeps only the public names of the earlier module)", DeprecationWarning,
                      stacklevel=2)
    value = getattr(env, name)
    if name in __all__:
        globals()[name] = value  # looked up once
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__) | set(_SUBMODULES))
