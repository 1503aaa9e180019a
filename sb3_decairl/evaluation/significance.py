"""Significance tests between the per-episode results of two methods."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import stats


def wilcoxon_rank_sum(a: Sequence[float] | np.ndarray, b: Sequence[float] | np.ndarray) -> dict[str, float]:
    """Wilcoxon rank-sum test between two samples (``scipy.stats.ranksums``, two-sided).

    Identical or constant samples give statistic 0 and p-value 1 (no evidence of a difference).

    :return: ``{"statistic", "pvalue", "n_a", "n_b"}``
    """
    x = np.asarray(a, dtype=np.float64).reshape(-1)
    y = np.asarray(b, dtype=np.float64).reshape(-1)
    for name, arr in (("a", x), ("b", y)):
        if arr.size == 0:
            raise ValueError(f"sample {name} is empty")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"sample {name} contains NaN or inf")
    pooled = np.concatenate([x, y])
    if np.all(pooled == pooled[0]):
        statistic, pvalue = 0.0, 1.0
    else:
        res = stats.ranksums(x, y)
        statistic, pvalue = float(res.statistic), float(res.pvalue)
    return {"statistic": statistic, "pvalue": pvalue, "n_a": int(x.size), "n_b": int(y.size)}


__all__ = ["wilcoxon_rank_sum"]
