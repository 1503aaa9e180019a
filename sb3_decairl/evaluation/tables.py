"""Plain-text tables of results: one row per method, one column per metric."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np


def _is_scalar(value: Any) -> bool:
    return isinstance(value, (int, float, str, np.integer, np.floating, np.bool_)) or (
        isinstance(value, np.ndarray) and value.ndim == 0
    )


def _format_value(value: Any, precision: int) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    v = float(value)
    return "nan" if math.isnan(v) else f"{v:.{precision}f}"


def format_table(
    rows: Mapping[str, Mapping[str, Any]], columns: Sequence[str] | None = None, precision: int = 3
) -> str:
    """A plain-text table: one row per name (e.g. a method), one column per metric.

    Non-scalar values (per-episode arrays, nested dicts) are skipped; a missing value prints ``-``.

    :param rows: ``{row name: {metric: value}}``, e.g. ``{"DecAIRL": evaluate_team(...)}``
    :param columns: the metrics to show, in order (default: every scalar metric, in first-seen order)
    :param precision: decimals for floats
    """
    if columns is None:
        columns = []
        for metrics in rows.values():
            for key, value in metrics.items():
                if _is_scalar(value) and key not in columns:
                    columns.append(key)
    header = ["", *columns]
    body = [
        [str(name)]
        + [
            _format_value(metrics[c], precision) if c in metrics and _is_scalar(metrics[c]) else "-"
            for c in columns
        ]
        for name, metrics in rows.items()
    ]
    widths = [max(len(r[j]) for r in [header, *body]) for j in range(len(header))]

    def line(cells: list[str]) -> str:
        return "  ".join(
            cell.ljust(w) if j == 0 else cell.rjust(w) for j, (cell, w) in enumerate(zip(cells, widths))
        ).rstrip()

    sep = "  ".join("-" * w for w in widths)
    return "\n".join([line(header), sep, *(line(r) for r in body)])


__all__ = ["format_table"]
