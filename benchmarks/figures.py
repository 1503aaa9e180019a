"""Writing the benchmarks' figures: a PNG is replaced whole or not at all (a cut run leaves the last one intact)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any


def save_figure(fig: Any, path: Path, dpi: int = 100) -> None:
    """Save the matplotlib figure ``fig`` to ``path`` through a temporary file beside it, then close it.

    :param fig: a ``matplotlib.figure.Figure``
    :param path: the PNG to write (replaced atomically)
    :param dpi: resolution
    """
    import matplotlib.pyplot as plt

    path = Path(path)
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    os.replace(tmp, path)


def finish_reward_curves(fig: Any, ax: Any, title: str, path: Path, legend_size: int = 8) -> None:
    """Label a plot of evaluation rewards against env steps (the zoo's objective), then save it with
    :func:`save_figure`.

    :param fig: the figure
    :param ax: its axes, curves drawn
    :param title: what was run (data, budget, seeds)
    :param path: the PNG to write
    :param legend_size: font size of the legend
    """
    ax.set_xlabel("env steps")
    ax.set_ylabel("mean evaluation episode reward")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=legend_size)
    fig.tight_layout()
    save_figure(fig, path)
