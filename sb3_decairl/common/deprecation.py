"""Earlier names of renamed attributes and arguments, still taken for a while with a ``DeprecationWarning`` (as SB3
does), so that user code written against them keeps working.

Renamed so far: ``layout`` -> ``agent_layout`` (trainers, ``JointDemos``, reward nets and discriminators, the LBA
callbacks, ``ActorsOnPerceivedStates``, ``EnvStepChecker``; ``ActorsOnPerceivedStates(layout=...)``) and
SuperSuitPPO's ``n_copies`` -> ``n_envs``.
"""

from __future__ import annotations

import warnings
from typing import Any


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


__all__ = ["renamed_argument", "renamed_attribute"]
