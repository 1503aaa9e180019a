"""Paths as the committed results keep them: relative to the repository, never a path of the machine that ran."""

from __future__ import annotations

from pathlib import Path

#: the repository's root (the folder above ``benchmarks/``)
ROOT = Path(__file__).resolve().parent.parent


def display_path(path: Path | str) -> str:
    """``path`` relative to the repository when it lies inside it, else its file name alone.

    :param path: a file or folder, absolute or relative to the working directory
    """
    resolved = Path(path).resolve()
    return str(resolved.relative_to(ROOT)) if resolved.is_relative_to(ROOT) else resolved.name
