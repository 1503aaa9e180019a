"""The one place for the differences between the two SB3 stacks this package supports and tests.

- The **current stack**: stable-baselines3 / sb3-contrib >= 2.4 (tested: the latest 2.x), gymnasium 1.x,
  PettingZoo 1.25+, rl-zoo3 2.x.
- **imitation's stack** (``pip install "sb3-decairl[imitation]"``): imitation 1.0.1 pins
  ``stable-baselines3~=2.2.1`` and ``gymnasium~=0.29``, which brings SB3 / sb3-contrib 2.2.1, gymnasium 0.29.1,
  PettingZoo 1.24.3, SuperSuit 3.9.3 and rl-zoo3 2.2.1 (whose ``ExperimentManager`` the rl-zoo3 hook-up drives
  unchanged: the zoo tests pass there too).

Everything else in the package is written once, against the functions here; a difference between the stacks
that shows up elsewhere belongs here.
"""

from __future__ import annotations

import importlib.util
from importlib import metadata
from typing import Any

import gymnasium as gym
import stable_baselines3 as sb3
from stable_baselines3.common.vec_env import VecEnv


def _version_tuple(version: str) -> tuple[int, ...]:
    """``"2.2.1"`` -> ``(2, 2, 1)``; pre-release and local parts are dropped (``"2.9.0a4"`` -> ``(2, 9, 0)``)."""
    parts = []
    for piece in version.split("+")[0].split("."):
        digits = ""
        for char in piece:
            if not char.isdigit():
                break
            digits += char
        if not digits:
            break
        parts.append(int(digits))
    return tuple(parts)


SB3_VERSION: tuple[int, ...] = _version_tuple(sb3.__version__)
GYMNASIUM_VERSION: tuple[int, ...] = _version_tuple(gym.__version__)
#: whether this is imitation's (older) stack: SB3 before 2.4 / gymnasium before 1.0
OLD_STACK: bool = SB3_VERSION < (2, 4) or GYMNASIUM_VERSION < (1, 0)
#: whether imitation can be imported (its types are then what :meth:`JointDemos.to_trajectories` returns)
IMITATION_AVAILABLE: bool = importlib.util.find_spec("imitation") is not None


def installed_version(distribution: str) -> tuple[int, ...] | None:
    """The installed version of a distribution (``"rl-zoo3"``), or ``None`` when it is not installed.

    :param distribution: the name pip installs it under
    """
    try:
        return _version_tuple(metadata.version(distribution))
    except metadata.PackageNotFoundError:
        return None


def stack_description() -> str:
    """One line naming the versions of the stack in use (printed by the tests and the benchmarks)."""
    names = ("stable-baselines3", "sb3-contrib", "gymnasium", "pettingzoo", "supersuit", "rl-zoo3", "imitation", "torch",
             "numpy", "pybullet", "onnx", "onnxscript", "optuna")
    found = []
    for name in names:
        version = installed_version(name)
        if version is not None:
            found.append(f"{name} {'.'.join(map(str, version))}")
    return ", ".join(found)


def imitation_trajectory_types() -> tuple[type, type] | None:
    """imitation's ``(Trajectory, TrajectoryWithRew)`` classes, or ``None`` where imitation is not installed."""
    if not IMITATION_AVAILABLE:
        return None
    from imitation.data import types

    return types.Trajectory, types.TrajectoryWithRew


# ---------------------------------------------------------------------- VecEnv attributes
def vec_env_has_attr(env: VecEnv, attr_name: str) -> bool:
    """Whether the envs of ``env`` have ``attr_name`` (SB3's ``VecEnv.has_attr``, added in SB3 2.3).

    On SB3 2.2 it asks the first env through ``get_attr`` and treats an ``AttributeError`` as absent.

    :param env: an SB3 ``VecEnv``
    :param attr_name: the attribute
    """
    has_attr = getattr(env, "has_attr", None)
    if callable(has_attr):
        return bool(has_attr(attr_name))
    try:
        env.get_attr(attr_name, indices=[0])
    except AttributeError:
        return False
    return True


# ---------------------------------------------------------------------- torch.load of SB3 files
#: ``BasePolicy.load`` of SB3 < 2.3 calls ``th.load(path)`` without ``weights_only=False``; torch >= 2.6 then
#: refuses the pickled constructor arguments it stores. :func:`sb3_policy_load` passes the flag itself.
POLICY_LOAD_NEEDS_WEIGHTS_ONLY_FALSE: bool = SB3_VERSION < (2, 3)


def sb3_policy_load(policy_class: type, path: Any, device: Any = "auto") -> Any:
    """What SB3 >= 2.3's ``BasePolicy.load`` does, for SB3 2.2 (whose ``th.load`` torch >= 2.6 refuses).

    The file (written by ``policy.save``) holds the policy's constructor arguments (classes, spaces) as pickles,
    so it is read with ``weights_only=False``, as SB3 >= 2.3 does: load only files you trust. Policies call it from
    their ``load`` where :data:`POLICY_LOAD_NEEDS_WEIGHTS_ONLY_FALSE`.

    :param policy_class: the ``BasePolicy`` subclass to build
    :param path: the file written by ``policy.save``
    :param device: torch device
    """
    import torch as th
    from stable_baselines3.common.utils import get_device

    device = get_device(device)
    saved = th.load(path, map_location=device, weights_only=False)
    model = policy_class(**saved["data"])
    model.load_state_dict(saved["state_dict"])
    model.to(device)
    return model


# ---------------------------------------------------------------------- gymnasium's env checker
def gymnasium_check_env_kwargs(**kwargs: bool) -> dict[str, bool]:
    """The keyword arguments of ``gymnasium.utils.env_checker.check_env`` that this gymnasium knows.

    gymnasium 0.29 has no ``skip_close_check`` (added in 1.0); a check it lacks is not run.

    :param kwargs: ``skip_render_check=...``, ``skip_close_check=...``
    """
    import inspect

    from gymnasium.utils.env_checker import check_env

    known = inspect.signature(check_env).parameters
    return {key: value for key, value in kwargs.items() if key in known}


__all__ = [
    "GYMNASIUM_VERSION",
    "IMITATION_AVAILABLE",
    "OLD_STACK",
    "POLICY_LOAD_NEEDS_WEIGHTS_ONLY_FALSE",
    "SB3_VERSION",
    "gymnasium_check_env_kwargs",
    "imitation_trajectory_types",
    "installed_version",
    "sb3_policy_load",
    "stack_description",
    "vec_env_has_attr",
]


def zoo_hyperparameter_tables(module: Any) -> list[dict[str, Any]]:
    """The hyperparameter tables of one rl-zoo3 module: ``HYPERPARAMS_SAMPLER`` and, from rl-zoo3 2.3 on (where
    ``--trial-id`` converts stored trial parameters back), ``HYPERPARAMS_CONVERTER``; rl-zoo3 2.2.1 has no
    converters. Returned in that order, those the module holds."""
    return [getattr(module, name) for name in ("HYPERPARAMS_SAMPLER", "HYPERPARAMS_CONVERTER") if hasattr(module, name)]


#: rl-zoo3 before 2.3 (the imitation lane's 2.2.1) has no ``--trial-id`` and passes ``n_actions = 0`` to on-policy
#: samplers, so ``-optimize`` cannot tell Box actions apart there and searches no gSDE settings
ZOO_BEFORE_2_3 = (installed_version("rl-zoo3") or (0,)) < (2, 3)
