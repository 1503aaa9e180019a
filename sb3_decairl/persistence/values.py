"""Hyperparameter values as JSON and back: plain values, tuples, non-finite floats, classes (by their name in the class
table), agent layouts, spaces and schedules (by their values)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.persistence.classes import CLASS_NAME_ALIASES, _class_name, _class_tables, allowed_class_names


def space_to_json(space: spaces.Space) -> dict[str, Any]:
    """A ``Box``, ``Discrete`` or ``MultiDiscrete`` space as JSON.

    :param space: the space
    """
    if isinstance(space, spaces.Box):
        return {
            "type": "Box",
            "low": space.low.astype(np.float64).tolist(),
            "high": space.high.astype(np.float64).tolist(),
            "shape": list(space.shape),
            "dtype": str(space.dtype),
        }
    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, spaces.MultiDiscrete):
        return {"type": "MultiDiscrete", "nvec": space.nvec.astype(np.int64).tolist()}
    raise ValueError(f"cannot describe a {type(space).__name__} space as JSON (Box, Discrete, MultiDiscrete only)")


def space_from_json(data: dict[str, Any]) -> spaces.Space:
    """The space described by :func:`space_to_json`.

    :param data: the JSON description
    """
    kind = data.get("type") if isinstance(data, dict) else None
    if kind == "Box":
        dtype = np.dtype(data["dtype"])
        if dtype.kind not in "fiu":
            raise ValueError(f"a Box space must have a numeric dtype, got {dtype}")
        shape = tuple(int(n) for n in data["shape"])
        low = np.asarray(data["low"], dtype=np.float64).reshape(shape).astype(dtype)
        high = np.asarray(data["high"], dtype=np.float64).reshape(shape).astype(dtype)
        return spaces.Box(low=low, high=high, shape=shape, dtype=dtype)
    if kind == "Discrete":
        return spaces.Discrete(int(data["n"]), start=int(data.get("start", 0)))
    if kind == "MultiDiscrete":
        return spaces.MultiDiscrete(np.asarray(data["nvec"], dtype=np.int64))
    raise ValueError(f"unknown space description {data!r}")


def value_to_json(value: Any, name: str) -> Any:
    """A hyperparameter value as JSON: plain values, lists, dicts with string keys, known classes (by name),
    :class:`AgentLayout` and spaces; anything else is a ``ValueError`` naming ``name``.

    :param value: the value
    :param name: its name, for the message
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        number = float(value)
        return number if math.isfinite(number) else {"__float__": repr(number)}
    if isinstance(value, (list, tuple)):
        items = [value_to_json(v, f"{name}[{i}]") for i, v in enumerate(value)]
        return items if isinstance(value, list) else {"__tuple__": items}
    if isinstance(value, dict):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str) or key.startswith("__"):
                raise ValueError(f"{name}: key {key!r} cannot be saved as JSON (string keys not starting with '__')")
            out[key] = value_to_json(item, f"{name}[{key!r}]")
        return out
    if isinstance(value, AgentLayout):
        return {"__agent_layout__": value.to_dict()}
    if isinstance(value, spaces.Space):
        return {"__space__": space_to_json(value)}
    if isinstance(value, type):
        known = _class_name(value)
        if known is None:
            raise ValueError(
                f"{name}: the class {value.__module__}.{value.__qualname__} cannot be saved by name; a model file "
                f"of this package may name only {allowed_class_names()}"
            )
        return {"__class__": known}
    raise ValueError(f"{name}: a {type(value).__name__} cannot be saved as JSON")


def value_from_json(data: Any, name: str) -> Any:
    """The value written by :func:`value_to_json` (classes looked up by name in a fixed table).

    :param data: the JSON value
    :param name: its name, for the message
    """
    if isinstance(data, list):
        return [value_from_json(v, f"{name}[{i}]") for i, v in enumerate(data)]
    if not isinstance(data, dict):
        return data
    if "__class__" in data:
        table = _class_tables()
        saved = data["__class__"]
        saved = CLASS_NAME_ALIASES.get(saved, saved) if isinstance(saved, str) else saved
        if not isinstance(saved, str) or saved not in table:
            raise ValueError(f"{name}: unknown class {data['__class__']!r}; a model file of this package may name "
                             f"only {sorted(table)}")
        return table[saved]
    if "__float__" in data:
        return float(data["__float__"])
    if "__schedule__" in data:
        return SampledSchedule(data["__schedule__"])
    if "__tuple__" in data:
        return tuple(value_from_json(data["__tuple__"], name))
    if "__agent_layout__" in data:
        return AgentLayout.from_dict(data["__agent_layout__"])
    if "__space__" in data:
        return space_from_json(data["__space__"])
    return {key: value_from_json(item, f"{name}[{key!r}]") for key, item in data.items()}


#: how many evenly spaced points of ``progress_remaining`` (1 -> 0) a saved schedule keeps
SCHEDULE_POINTS = 101


class SampledSchedule:
    """A learning-rate or clip-range schedule ``progress_remaining -> value`` read from a file: linear between
    values sampled at :data:`SCHEDULE_POINTS` evenly spaced points from the start (1) to the end (0) of training.

    JSON cannot hold code, so :func:`schedule_to_json` stores a schedule's values instead; constant and linear
    schedules (SB3's ``LinearSchedule``, rl-zoo3's ``linear_schedule``) come back exactly.

    :param values: the values at ``progress_remaining = 1, ..., 0``
    """

    def __init__(self, values: Sequence[float]) -> None:
        self.values = np.asarray(values, dtype=np.float64)
        if self.values.ndim != 1 or len(self.values) < 2 or not np.all(np.isfinite(self.values)):
            raise ValueError(f"a sampled schedule needs at least 2 finite values, got {values!r}")

    def __call__(self, progress_remaining: float) -> float:
        grid = np.linspace(1.0, 0.0, len(self.values))
        return float(np.interp(float(progress_remaining), grid[::-1], self.values[::-1]))

    def __repr__(self) -> str:
        return f"SampledSchedule({self.values[0]:g} -> {self.values[-1]:g}, {len(self.values)} points)"


def schedule_to_json(value: float | Callable[[float], float], name: str) -> tuple[Any, bool]:
    """A learning-rate or clip-range value for a file: a number as itself, a schedule as its values at
    :data:`SCHEDULE_POINTS` points of ``progress_remaining`` (a float when they are all equal), which
    :func:`value_from_json` turns back into a :class:`SampledSchedule`.

    :param value: a number or a schedule ``progress_remaining -> value``
    :param name: its name, for the message
    :return: the JSON value and whether the samples miss some of the schedule (a curve that is not linear
        between them), in which case the restored schedule is an approximation
    """
    if not callable(value):
        return value_to_json(value, name), False
    grid = np.linspace(1.0, 0.0, SCHEDULE_POINTS)
    values = [float(value(p)) for p in grid]
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name}: the schedule has non-finite values {values[:3]}...; cannot save it")
    if all(v == values[0] for v in values):
        return values[0], False
    restored = SampledSchedule(values)
    middles = (grid[:-1] + grid[1:]) / 2
    approximate = any(not math.isclose(restored(p), float(value(p)), rel_tol=1e-6, abs_tol=1e-12) for p in middles)
    return {"__schedule__": values}, approximate
