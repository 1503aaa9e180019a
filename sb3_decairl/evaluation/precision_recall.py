"""Team sorting precision and recall from true/false positive/negative counts."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

#: Keys of the batch-mode counts read from the env's infos by :func:`evaluate_team`.
COUNT_KEYS = ("tp", "fp", "tn", "fn")


def team_precision_recall(
    tp: float | Sequence[Mapping[str, float]] = 0,
    fp: float = 0,
    tn: float = 0,
    fn: float = 0,
) -> dict[str, Any]:
    """Team sorting precision ``TP / (TP + FP)`` and recall ``TP / (TP + FN)``.

    :param tp: true positives (blemished onions in the bin), or a sequence of per-session count dicts
        with keys ``"tp", "fp", "tn", "fn"`` (missing keys count 0), summed over the sessions
    :param fp: false positives (good onions in the bin)
    :param tn: true negatives (good onions left on the conveyor)
    :param fn: false negatives (blemished onions left on the conveyor)
    :return: ``{"precision", "recall", "counts": {"tp", "fp", "tn", "fn"}}``; a ratio with a zero
        denominator (nothing binned, or nothing blemished) is ``nan``, not 0
    """
    if isinstance(tp, Sequence) and not isinstance(tp, str):
        sessions = list(tp)
        counts = {k: float(sum(float(s.get(k, 0)) for s in sessions)) for k in COUNT_KEYS}
    else:
        counts = {"tp": float(tp), "fp": float(fp), "tn": float(tn), "fn": float(fn)}
    for key, value in counts.items():
        if not math.isfinite(value) or value < 0:
            raise ValueError(f"count {key} must be a finite non-negative number, got {value}")
    precision = counts["tp"] / (counts["tp"] + counts["fp"]) if counts["tp"] + counts["fp"] > 0 else math.nan
    recall = counts["tp"] / (counts["tp"] + counts["fn"]) if counts["tp"] + counts["fn"] > 0 else math.nan
    return {"precision": precision, "recall": recall, "counts": counts}


__all__ = ["COUNT_KEYS", "team_precision_recall"]
