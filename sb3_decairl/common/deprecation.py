"""Earlier names of renamed attributes and arguments, still taken for a while with a ``DeprecationWarning`` (as SB3
does), so that user code written against them keeps working.

Renamed so far: ``layout`` -> ``agent_layout`` (trainers, ``JointDemos``, reward nets and discriminators, the LBA
callbacks, ``ActorsOnPerceivedStates``, ``EnvStepChecker``; ``ActorsOnPerceivedStates(layout=...)``) and
SuperSuitPPO's ``n_copies`` -> ``n_envs``.

Moved modules (:func:`moved_module`): the domains' flat modules ``sb3_decairl.envs.onion_*`` and
``sb3_decairl.envs.feeding_*`` (now ``sb3_decairl.envs.onion.*`` and ``sb3_decairl.envs.feeding.*``, see
:data:`MOVED_MODULES`), ``sb3_decairl.common.demos`` (now :mod:`sb3_decairl.demos`) and the model files' modules
``sb3_decairl.common.model_io``, ``model_schema`` and ``file_reading`` (now :mod:`sb3_decairl.persistence`).
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Mapping, MutableMapping, Sequence
from typing import Any

#: earlier module path -> the module that holds its names now (each earlier path is a module of its own that
#: warns when imported, :func:`moved_module`)
MOVED_MODULES: dict[str, str] = {
    "sb3_decairl.common.demos": "sb3_decairl.demos",
    "sb3_decairl.envs.onion_model": "sb3_decairl.envs.onion.model",
    "sb3_decairl.envs.onion_render": "sb3_decairl.envs.onion.render",
    "sb3_decairl.envs.onion_sorting": "sb3_decairl.envs.onion.env",
    "sb3_decairl.envs.onion_tasks": "sb3_decairl.envs.onion.tasks",
    "sb3_decairl.envs.onion_vec_env": "sb3_decairl.envs.onion.vec_env",
    "sb3_decairl.envs.feeding_expert": "sb3_decairl.envs.feeding.expert",
    "sb3_decairl.envs.feeding_scene": "sb3_decairl.envs.feeding.scene",
    "sb3_decairl.envs.feeding_training": "sb3_decairl.envs.feeding.training",
    "sb3_decairl.common.model_io": "sb3_decairl.persistence.archive",
    "sb3_decairl.common.model_schema": "sb3_decairl.persistence.schema",
    "sb3_decairl.common.file_reading": "sb3_decairl.persistence.reading",
}


def renamed_attribute(old: str, new: str) -> property:
    """A read-only property ``old`` that warns and returns the attribute ``new`` (set it as the class attribute
    ``old``).

    :param old: the earlier name
    :param new: the current name
    """

    def get(self: Any) -> Any:
        warnings.warn(f"{type(self).__name__}.{old} is now called {new}; {old} will be removed", DeprecationWarning,
                      stacklevel=2)
        return getattr(self, new)

    return property(get, doc=f"Deprecated (read-only): the earlier name of :attr:`{new}`.")


def renamed_argument(owner: str, old: str, new: str, old_value: Any, new_value: Any, missing: Any = None) -> Any:
    """The value of an argument renamed from ``old`` to ``new``: ``new_value``, or ``old_value`` (with a
    ``DeprecationWarning``) when only the earlier name was given.

    :param owner: the function or class, for the messages
    :param old_value: what was passed under the earlier name (``missing`` when nothing was)
    :param new_value: what was passed under the current name (``missing`` when nothing was)
    :param missing: the value that stands for "not given"
    :raises TypeError: when both names were given
    """
    if old_value is missing:
        return new_value
    warnings.warn(f"{owner}'s {old} is now called {new}; {old} will be removed", DeprecationWarning, stacklevel=3)
    if new_value is not missing:
        raise TypeError(f"give {owner} {new} only ({old} is its earlier name)")
    return old_value


def moved_module(namespace: MutableMapping[str, Any], extra: Mapping[str, str] | None = None,
                 also: Sequence[str] = ()) -> None:
    """Fill the module left at an earlier path with the names of the module that replaced it, with a
    ``DeprecationWarning`` naming the new path (call it as the module's only statement: ``moved_module(globals())``).

    Every name of the new module is copied (its private ones too, and its ``__all__``), so that what was importable
    from the earlier path still is; the warning is raised once, when the earlier path is first imported, and is
    attributed to the importing code (shown by default in a script). The new module is imported here, at the call,
    so ``common`` imports nothing above it (docs/design.md, 3).

    :param namespace: the earlier module's ``globals()``; its ``__name__`` must be a key of :data:`MOVED_MODULES`
    :param extra: further names the earlier module gave, ``name -> "module:attribute"`` of where each lives now
    :param also: further modules that hold the earlier module's other names now (all their names are copied too)
    """
    old = namespace["__name__"]
    new = MOVED_MODULES[old]
    elsewhere: dict[str, list[str]] = {}
    for name, where in (extra or {}).items():
        elsewhere.setdefault(where.split(":")[0], []).append(name)
    where = "".join(f" ({', '.join(names)}: {module_name})" for module_name, names in elsewhere.items())
    where += f" (and {', '.join(also)})" if also else ""
    warnings.warn(f"{old} moved to {new}{where}; import from there ({old} will be removed in a later release)",
                  DeprecationWarning, stacklevel=3)
    names: list[str] = []
    for module in [importlib.import_module(name) for name in (*reversed(also), new)]:  # new's names last: they win
        namespace.update({k: v for k, v in vars(module).items() if not (k.startswith("__") and k.endswith("__"))})
        names += getattr(module, "__all__", [k for k in vars(module) if not k.startswith("_")])
    for name, where in (extra or {}).items():
        module_name, attribute = where.split(":")
        namespace[name] = getattr(importlib.import_module(module_name), attribute)
        names.append(name)
    namespace["__all__"] = list(dict.fromkeys(names))


__all__ = ["MOVED_MODULES", "moved_module", "renamed_argument", "renamed_attribute"]
