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
#: folders whose entries are devices or kernel / process state, never files to write: :func:`system_path_on_the_way`
SYSTEM_FOLDERS = ("/dev", "/proc", "/sys")
#: folders inside :data:`SYSTEM_FOLDERS` that hold ordinary files (``/dev/shm``: shared memory, a tmpfs)
ORDINARY_SYSTEM_FOLDERS = ("/dev/shm",)
#: symbolic links followed at most from a path to its real path (the kernel's own limit, ``ELOOP``)
_MAX_LINKS = 40
_KINDS = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


def special_file_kind(path: str | os.PathLike[str]) -> str | None:
    """What ``path`` is (symbolic links followed) when it exists and is neither a regular file nor a directory:
    ``"a FIFO"``, ``"a character device"``, ``"a block device"``, ``"a socket"`` (or ``"a special file"``); ``None``
    for a regular file, a directory, and a path that does not exist or cannot be examined.

    :param path: the path to look at
    """
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return None
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    return next((kind for test, kind in _KINDS if test(mode)), "a special file")


def _in_system_folder(path: str) -> bool:
    def under(folder: str) -> bool:
        return path == folder or path.startswith(folder + "/")

    return any(map(under, SYSTEM_FOLDERS)) and not any(map(under, ORDINARY_SYSTEM_FOLDERS))


def _without_double_slash(path: str) -> str:
    """POSIX keeps a leading ``//`` (``os.path.abspath("//dev/x") == "//dev/x"``); Linux reads it as ``/``."""
    return "/" + path.lstrip("/") if path.startswith("//") else path


def resolution_chain(path: str | os.PathLike[str]) -> list[str]:
    """The paths ``path`` leads through to the file it names: itself (absolute, a leading ``//`` read as ``/``), then,
    its folder resolved, each symbolic link's target in turn, and last its real path (``os.path.realpath``: every
    link, ``//``, ``..`` and ``/proc/self/fd/N`` followed). Without duplicates, in that order.

    :param path: the path given
    """
    given = os.fspath(path)
    current = _without_double_slash(os.path.abspath(given))
    chain = [current]
    for _ in range(_MAX_LINKS):
        folder = os.path.realpath(os.path.dirname(current))
        current = os.path.join(folder, os.path.basename(current))
        chain.append(current)
        try:
            if not os.path.islink(current):
                break
            current = _without_double_slash(os.path.normpath(os.path.join(folder, os.readlink(current))))
        except (OSError, ValueError):
            break
        chain.append(current)
    chain.append(os.path.realpath(given))
    return list(dict.fromkeys(chain))


def system_path_on_the_way(path: str | os.PathLike[str]) -> str | None:
    """The first path of :func:`resolution_chain` that lies in :data:`SYSTEM_FOLDERS` (``/dev``, ``/proc``, ``/sys``)
    but not in :data:`ORDINARY_SYSTEM_FOLDERS` (``/dev/shm``), or ``None``.

    So ``/dev/stdout``, ``//dev/stdout``, ``/proc/self/fd/1`` and a symbolic link to any of them are found even where
    the real path is an ordinary file (standard output redirected to a log), and ``/dev/shm/x`` is not.

    :param path: the path given
    """
    return next((hop for hop in resolution_chain(path) if _in_system_folder(hop)), None)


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

    :param path: the target file (through a symlink: the file it points to; its permissions are kept); refused with
        ``ValueError`` when it leads into ``/dev``, ``/proc`` or ``/sys`` (:func:`system_path_on_the_way`;
        ``/dev/shm`` is taken) or is a FIFO, device or socket
    :param write: called with the open temporary file to write the content, or the content itself as bytes
    :param binary: open the temporary file in binary mode (text mode writes with ``newline=""``)
    """
    # /dev/stdout would resolve to (and replace) whatever it is redirected to: every step on the way is looked at
    system_path = system_path_on_the_way(path)
    if system_path is not None:
        raise ValueError(f"{os.fspath(path)!r} names a device or a process's file ({system_path!r}), not a file to "
                         "write; refused")
    # through a symlink the file it names is replaced (the link stays), as a plain write would
    target = os.path.realpath(os.fspath(path))
    directory = os.path.dirname(target)
    if os.path.isdir(target):
        raise IsADirectoryError(f"{os.fspath(path)!r} is a directory, not a file path")
    kind = special_file_kind(target)
    if kind is not None:
        raise ValueError(f"{os.fspath(path)!r} is not a regular file (it is {kind}); it is never replaced")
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
