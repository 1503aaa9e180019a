"""Writing files so that a crash never leaves a half-written one."""

from __future__ import annotations

import json
import os
import pathlib
import tempfile
from collections.abc import Callable
from typing import Any


def atomic_write(path: str, write: Callable[[Any], None], binary: bool) -> None:
    """Write through ``write(file)`` into a temporary file beside ``path``, then rename it onto ``path``."""
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=".tmp-" + os.path.basename(path) + "-")
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"newline": ""})) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def write_json(path: str | os.PathLike[str], data: Any, default: Callable[[Any], Any] | None = float) -> None:
    """Write ``data`` as indented JSON to ``path`` atomically, creating its folder.

    :param default: how values JSON cannot encode are converted (``float`` by default, for numpy scalars)
    """
    target = pathlib.Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(str(target), lambda f: json.dump(data, f, indent=2, default=default), binary=False)
