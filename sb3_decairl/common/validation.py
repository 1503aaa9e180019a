"""Argument checks shared by every input path: scalars, names, JSON objects, bounds, arrays.

Every function here raises ``ValueError`` or ``TypeError`` with a message that names the field, what was expected
and what was found. Reading files safely is :mod:`sb3_decairl.persistence.reading`'s.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


# ---------------------------------------------------------------------- scalars
def check_int(name: str, value: Any, minimum: int | None = None, maximum: int | None = None) -> int:
    """``value`` as an ``int``, refusing bools, floats (even ``6.0``), strings and values below ``minimum``.

    :param name: the field, for the message
    :param value: a Python or numpy integer
    :param minimum: the smallest allowed value (``None``: no bound)
    :param maximum: the largest allowed value (``None``: no bound)
    :raises TypeError: when ``value`` is not an integer
    :raises ValueError: when it is outside ``[minimum, maximum]``
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    if minimum is not None and int(value) < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {int(value)}")
    if maximum is not None and int(value) > maximum:
        raise ValueError(f"{name} must be an integer <= {maximum}, got {int(value)}")
    return int(value)


def check_float(
    name: str,
    value: Any,
    minimum: float | None = None,
    maximum: float | None = None,
    strict_minimum: bool = False,
) -> float:
    """``value`` as a finite ``float`` in ``[minimum, maximum]`` (``(minimum, maximum]`` with ``strict_minimum``).

    :raises TypeError: for bools, strings and other non-numbers
    :raises ValueError: for NaN, infinities and values out of range
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {value!r} ({type(value).__name__})")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out}")
    if minimum is not None and (out <= minimum if strict_minimum else out < minimum):
        raise ValueError(f"{name} must be {'>' if strict_minimum else '>='} {minimum}, got {out}")
    if maximum is not None and out > maximum:
        raise ValueError(f"{name} must be <= {maximum}, got {out}")
    return out


def check_names(name: str, value: Any) -> list[str]:
    """A list (or tuple) of distinct non-empty strings; a bare string is refused, not split into characters.

    :raises TypeError: when ``value`` is not a list or tuple of strings
    :raises ValueError: when it is empty, or a name is empty or repeated
    """
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
        raise TypeError(f"{name} must be a list of agent names (strings), got {value!r} ({type(value).__name__})")
    if len(value) == 0:
        raise ValueError(f"{name} must name at least one agent, got []")
    for k, item in enumerate(value):
        if not isinstance(item, str):
            raise TypeError(f"{name}[{k}] must be a string, got {item!r} ({type(item).__name__})")
        if item == "":
            raise ValueError(f"{name}[{k}] is an empty name; agent names must be non-empty")
    if len(set(value)) != len(value):
        raise ValueError(f"{name} must be distinct, got {list(value)}")
    return list(value)


def check_keys(name: str, value: Any, required: Sequence[str], optional: Sequence[str] = ()) -> dict[str, Any]:
    """``value`` must be a dict with string keys, all of ``required`` and nothing outside ``required + optional``.

    :raises TypeError: when ``value`` is not a dict
    :raises ValueError: naming the missing or unexpected keys
    """
    if not isinstance(value, dict):
        raise TypeError(f"{name} must be a dict (JSON object), got {type(value).__name__}")
    missing = [k for k in required if k not in value]
    extra = [k for k in value if k not in required and k not in optional]
    if missing or extra:
        raise ValueError(f"{name} must have the keys {list(required)}; missing {missing}, unexpected {extra}")
    return value


def check_bounds(name: str, value: Any) -> np.ndarray:
    """A non-empty flat list of numbers (not bools; ``inf`` allowed, NaN not) as a float64 array.

    :raises TypeError: when ``value`` is not a list of numbers
    :raises ValueError: when it is empty or holds NaN
    """
    if not isinstance(value, (list, tuple)):
        raise TypeError(f"{name} must be a list of numbers, got {type(value).__name__}")
    if len(value) == 0:
        raise ValueError(f"{name} must not be empty")
    for k, item in enumerate(value):
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise TypeError(f"{name}[{k}] must be a number, got {item!r} ({type(item).__name__})")
        if isinstance(item, float) and math.isnan(item):
            raise ValueError(f"{name}[{k}] is NaN")
    try:
        return np.asarray(value, dtype=np.float64)
    except OverflowError as exc:
        raise ValueError(f"{name} holds a number too large for a float: {exc}") from exc


# ---------------------------------------------------------------------- arrays
def field_array(name: str, value: Any, kind: str) -> np.ndarray:
    """Convert ``value`` to the dtype of field ``name``, refusing every lossy or kind-changing conversion.

    :param kind: ``"float"`` (integers or floats -> float32; no bools), ``"int"`` (integers only -> int64; no
        floats, no bools), ``"bool"`` (bools, or integers that are all 0 or 1)
    :raises ValueError: naming the field, with the dtype found
    """
    if isinstance(value, (str, bytes, dict)):
        raise ValueError(f"{name} must be a numeric array, got {type(value).__name__}")
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError, OverflowError) as exc:
        raise ValueError(f"{name} could not be read as an array: {exc}") from exc
    if arr.dtype.hasobject or arr.dtype.kind not in "biuf" or arr.dtype.names is not None:
        raise ValueError(f"{name} must be a numeric array, got dtype {arr.dtype}")
    if kind == "float":
        if arr.dtype.kind == "b":
            raise ValueError(f"{name} must hold numbers, got dtype bool")
        with np.errstate(over="ignore"):
            return arr.astype(np.float32)
    if kind == "int":
        if arr.dtype.kind not in "iu":
            raise ValueError(f"{name} must have an integer dtype, got {arr.dtype}")
        if arr.dtype.kind == "u" and arr.size and int(arr.max()) > np.iinfo(np.int64).max:
            raise ValueError(f"{name} holds {int(arr.max())}, which does not fit an int64")
        return arr.astype(np.int64)
    if arr.dtype.kind == "b":
        return arr.astype(bool)
    if arr.dtype.kind in "iu" and np.all((arr == 0) | (arr == 1)):
        return arr.astype(bool)
    raise ValueError(f"{name} must be boolean (or integers 0/1), got dtype {arr.dtype}")


def check_finite(name: str, arr: np.ndarray) -> None:
    """Raise ``ValueError`` naming ``name`` and the first row when ``arr`` holds NaN or an infinity."""
    bad = ~np.isfinite(arr)
    if bad.any():
        row = int(np.argwhere(bad)[0][0]) if bad.ndim else 0
        raise ValueError(f"{name} contains NaN or inf ({int(bad.sum())} values, first in row {row})")


def nonfinite_rows(arr: np.ndarray) -> np.ndarray:
    """Which rows of ``arr`` (``[N]`` or ``[N, ...]``) hold NaN or an infinity: bool ``[N]``."""
    bad = ~np.isfinite(np.asarray(arr))
    if bad.ndim == 0:
        return bad.reshape(1)
    return bad.reshape(bad.shape[0], -1).any(axis=1)


def check_finite_fields(fields: Mapping[str, np.ndarray], hint: str = "") -> None:
    """Raise ``ValueError`` naming **every** field of ``fields`` (name -> array of ``N`` rows) that holds NaN or an
    infinity, each with its number of bad rows and its first bad row, and the number of bad rows over all fields.

    :param hint: a sentence appended to the message (what to do about it)
    """
    rows = {name: nonfinite_rows(arr) for name, arr in fields.items()}
    bad = {name: r for name, r in rows.items() if r.any()}
    if not bad:
        return
    parts = []
    for name, r in bad.items():
        count = int(r.sum())
        parts.append(f"{name} contains NaN or inf in {count} row{'' if count == 1 else 's'} "
                     f"(first row {int(np.argmax(r))})")
    n = max(len(r) for r in rows.values())
    union = np.zeros(n, dtype=bool)
    for r in bad.values():
        union[: len(r)] |= r
    message = (f"{'; '.join(parts)}: {int(union.sum())} of {n} rows hold NaN or inf"
               + (f". {hint}" if hint else ""))
    raise ValueError(message)


def check_in_bounds(name: str, arr: np.ndarray, low: np.ndarray, high: np.ndarray, rtol: float, what: str = "") -> None:
    """Raise ``ValueError`` when a value of ``arr [N, d]`` lies outside ``[low - tol, high + tol]`` (finite bounds
    only; ``tol = rtol * max(1, |bound|)``), naming the field, the row, the component and the bounds.

    :param what: who the columns belong to, for the message (e.g. ``"of agent 'r'"``)
    """
    part = np.asarray(arr, dtype=np.float64)
    low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    tol_low = rtol * np.maximum(1.0, np.abs(np.where(np.isfinite(low), low, 0.0)))
    tol_high = rtol * np.maximum(1.0, np.abs(np.where(np.isfinite(high), high, 0.0)))
    bad = (part < low - tol_low) | (part > high + tol_high)
    if bad.any():
        row, col = (int(v) for v in np.argwhere(bad)[0])
        raise ValueError(
            f"{name}{' ' + what if what else ''} must lie in [{low[col]}, {high[col]}], got {part[row, col]} "
            f"in row {row}, component {col}"
        )


__all__ = [
    "check_bounds",
    "check_finite",
    "check_finite_fields",
    "check_float",
    "check_in_bounds",
    "check_int",
    "check_keys",
    "check_names",
    "field_array",
    "nonfinite_rows",
]
