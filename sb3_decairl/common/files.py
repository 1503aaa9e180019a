"""Writing files so that a crash never leaves a half-written one: the package's one way to write a file.

Every file the package writes (models, policies, ONNX graphs, demonstrations, CSV, JSON results) goes through
:func:`atomic_write`: the content is written to a temporary file in the target's folder, named
``.<name>.<random>.tmp``, flushed and ``fsync``-ed, then renamed onto the target with ``os.replace`` (atomic on
POSIX and Windows). The target is therefore always either the previous complete file or the new complete one.
On any failure, ``KeyboardInterrupt`` and other ``BaseException`` included, the temporary file is removed. A
process killed with ``SIGKILL`` (``kill -9``, the out-of-memory killer, a power cut) runs no cleanup: it can leave
one ``.<name>.<random>.tmp`` beside the target, which is safe to delete, but it never damages the target.
"""

from __future__ import annotations

import json
import os
import pathlib
import stat
import tempfile
from collections.abc import Callable
from typing import IO, Any

#: suffix of the temporary files written by :func:`atomic_write`
TEMP_SUFFIX = ".tmp"


def temp_prefix(path: str | os.PathLike[str]) -> str:
    """The name prefix of the temporary files that :func:`atomic_write` writes for ``path`` (``.<name>.``).

    :param path: the target file
    """
    return "." + os.path.basename(os.fspath(path)) + "."


def atomic_write(
    path: str | os.PathLike[str], write: Callable[[IO[Any]], Any] | bytes, binary: bool = True
) -> None:
    """Write ``path`` atomically: into ``.<name>.<random>.tmp`` beside it, ``fsync``, then ``os.replace``.

    The temporary file is removed on any failure (``BaseException`` included); see the module docstring for
    what a ``SIGKILL`` can leave. The folder of ``path`` must exist.

    :param path: the target file (through a symlink: the file it points to; its permissions are kept)
    :param write: called with the open temporary file to write the content, or the content itself as bytes
    :param binary: open the temporary file in binary mode (text mode writes with ``newline=""``)
    """
    given = os.path.abspath(os.fspath(path))
    if given.startswith(("/dev/", "/proc/")):  # /dev/stdout would resolve to (and replace) whatever it is redirected to
        raise ValueError(f"{os.fspath(path)!r} names a device or a process's file, not a file to write; refused")
    # through a symlink the file it names is replaced (the link stays), as a plain write would
    target = os.path.realpath(os.fspath(path))
    directory = os.path.dirname(target)
    if os.path.isdir(target):
        raise IsADirectoryError(f"{os.fspath(path)!r} is a directory, not a file path")
    if os.path.exists(target) and not stat.S_ISREG(os.stat(target).st_mode):
        raise ValueError(f"{os.fspath(path)!r} is not a regular file (a FIFO, device or socket); it is never replaced")
    if os.path.exists(target) and not os.access(target, os.W_OK):
        raise PermissionError(f"{os.fspath(path)!r} cannot be written (a plain write could not open it); not replaced")
    if isinstance(write, (bytes, bytearray, memoryview)):
        content = bytes(write)
        binary = True

        def write(f: IO[Any]) -> None:
            f.write(content)

    fd, tmp = tempfile.mkstemp(dir=directory, prefix=temp_prefix(target), suffix=TEMP_SUFFIX)
    try:
        with os.fdopen(fd, "wb" if binary else "w", **({} if binary else {"newline": "", "encoding": "utf-8"})) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _mode_for(target))
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    _fsync_directory(directory)


def _mode_for(target: str) -> int:
    """The permissions of the file being replaced, or those a new file gets (``0o666`` less the umask)."""
    try:
        return os.stat(target).st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def _fsync_directory(directory: str) -> None:
    """Make the rename durable where the platform allows it (POSIX); a no-op elsewhere."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_json(path: str | os.PathLike[str], data: Any, default: Callable[[Any], Any] | None = float) -> None:
    """Write ``data`` as indented JSON to ``path`` atomically, creating its folder.

    :param path: the target file
    :param data: JSON-compatible data
    :param default: how values JSON cannot encode are converted (``float`` by default, for numpy scalars)
    """
    target = pathlib.Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(target, lambda f: json.dump(data, f, indent=2, default=default), binary=False)
