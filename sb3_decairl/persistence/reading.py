"""Reading files safely: regular files only, and ``.npz`` archives checked before any array is materialized.

Every function here raises ``ValueError``, ``TypeError`` or ``FileNotFoundError`` with a message that names the
path (and the archive member), what was expected and what was found. Files are checked before they are opened (only
regular files: a FIFO, a device or a directory never blocks or is read), ``.npz`` archives before any array is
materialized (member names, compression methods, the ``.npy`` header of each member: dtype, shape and declared
size against the archive's size), and nothing is ever unpickled. Writing is :mod:`sb3_decairl.common.files`'s.
"""

from __future__ import annotations

import math
import os
import stat
import struct
import zipfile
import zlib
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import IO, Any

import numpy as np

#: An ``.npz`` archive may declare at most ``NPZ_MAX_EXPANSION`` times its own size in uncompressed array bytes
#: (plus :data:`NPZ_MIN_BUDGET`): deflate can reach about 1000:1 on constant data, real demonstrations stay far
#: below (20,000 onion expert pairs, one-hot states: 37:1), so a larger claim is a decompression bomb or forged.
NPZ_MAX_EXPANSION = 200
#: Uncompressed bytes any ``.npz`` may declare whatever its size (small files of constant arrays).
NPZ_MIN_BUDGET = 64 * 2**20
#: dtype kinds an ``.npz`` member may have: booleans, integers, floats and (for metadata) unicode strings.
NPZ_DTYPE_KINDS = "biufU"
#: Errors that the ``zipfile``/``zlib``/``numpy`` readers raise on corrupted archives.
CORRUPT_ARCHIVE_ERRORS: tuple[type[BaseException], ...] = (
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    NotImplementedError,
    RuntimeError,
    zlib.error,
    EOFError,
    OverflowError,
    KeyError,
    IndexError,
    UnicodeDecodeError,
    SyntaxError,
    OSError,
    ValueError,
    TypeError,
)


def check_regular_file(path: str | os.PathLike[str], what: str = "file") -> str:
    """``path`` as a string, after checking with ``os.stat`` (before anything opens it) that it is a regular file.

    A symlink is followed. A FIFO, socket, device or directory is refused, so reading never blocks.

    :param what: what the file should hold, for the messages
    :raises TypeError: when ``path`` is not a str or path-like
    :raises FileNotFoundError: when nothing is at ``path``
    :raises ValueError: naming the path, for a directory, a special file or an unreadable path
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"the path of the {what} must be a str or os.PathLike, got {type(path).__name__}")
    path = os.fspath(path)
    if not isinstance(path, str):
        raise TypeError(f"the path of the {what} must be a str path, got {type(path).__name__}")
    if path == "" or "\0" in path:
        raise ValueError(f"{path!r} is not a valid path for the {what}")
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise FileNotFoundError(f"no {what} at {path!r}") from None
    except OSError as exc:
        raise ValueError(f"cannot read the {what} {path!r}: {exc.strerror or exc}") from exc
    if stat.S_ISDIR(st.st_mode):
        raise ValueError(f"{path!r} is a directory, expected a regular {what}")
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{path!r} is not a regular file (a FIFO, socket or device), expected a {what}")
    return path


@contextmanager
def open_regular_file(path: str | os.PathLike[str], what: str = "file", text: bool = False) -> Iterator[IO[Any]]:
    """Open ``path`` for reading after :func:`check_regular_file`; the open itself never blocks (``O_NONBLOCK``)
    and the opened file is checked again, so a FIFO swapped in after the check is refused too.

    :param text: open as UTF-8 text with universal newlines off (for ``csv``)
    :raises FileNotFoundError, ValueError: as :func:`check_regular_file`
    """
    path = check_regular_file(path, what)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except FileNotFoundError:
        raise FileNotFoundError(f"no {what} at {path!r}") from None
    except OSError as exc:
        raise ValueError(f"cannot open the {what} {path!r}: {exc.strerror or exc}") from exc
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise ValueError(f"{path!r} is not a regular file, expected a {what}")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        f = os.fdopen(fd, "r", encoding="utf-8", newline="") if text else os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with f:
        yield f


#: the end-of-central-directory record of a zip (its last 22 bytes before a comment of at most 65535)
_ZIP_END = struct.Struct("<4s4H2LH")
#: the zip64 end-of-central-directory locator (20 bytes just before the record) and the zip64 record it points to
_ZIP64_LOCATOR = struct.Struct("<4sLQL")
_ZIP64_END = struct.Struct("<4sQ2H2L4Q")


def zip_entries_declared(stream: IO[bytes]) -> int | None:
    """How many members the zip in ``stream`` says it holds (its end-of-central-directory record, zip64's when
    there is one), read from the file's last bytes before ``zipfile`` reads its directory: a count to compare with a
    bound before any member's entry is built. ``None`` when no such record is found (not a zip: ``zipfile`` says
    so). The stream is left at its start.

    The record can lie (``zipfile`` reads the directory's entries, whatever their declared number), so the entries
    read are counted again after opening.

    :param stream: a seekable binary file
    """
    size = stream.seek(0, os.SEEK_END)
    tail_len = min(size, _ZIP_END.size + 0xFFFF)
    stream.seek(size - tail_len)
    tail = stream.read(tail_len)
    stream.seek(0)
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or len(tail) - at < _ZIP_END.size:
        return None
    count = int(_ZIP_END.unpack_from(tail, at)[4])
    locator_at = at - _ZIP64_LOCATOR.size
    if locator_at >= 0 and tail[locator_at:locator_at + 4] == b"PK\x06\x07":
        offset = int(_ZIP64_LOCATOR.unpack_from(tail, locator_at)[2])
        if offset + _ZIP64_END.size <= size:
            stream.seek(offset)
            record = stream.read(_ZIP64_END.size)
            stream.seek(0)
            if len(record) == _ZIP64_END.size and record[:4] == b"PK\x06\x06":
                count = max(count, int(_ZIP64_END.unpack(record)[7]))
    return count


def _read_npy_header(stream: IO[bytes], label: str) -> tuple[tuple[int, ...], bool, np.dtype]:
    """Shape, Fortran order and dtype from the ``.npy`` header at the start of ``stream``, nothing more."""
    version = np.lib.format.read_magic(stream)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream)
    elif version == (2, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream)
    else:
        raise ValueError(f"{label}: unsupported .npy format version {version}")
    if dtype.hasobject:
        raise ValueError(f"{label} holds Python objects (dtype {dtype}); object arrays are never unpickled")
    if dtype.names is not None or dtype.subdtype is not None or dtype.kind not in NPZ_DTYPE_KINDS:
        raise ValueError(f"{label} has dtype {dtype}, expected a plain bool, integer, float or string array")
    return tuple(int(s) for s in shape), bool(fortran), dtype


def read_npz(
    path: str | os.PathLike[str],
    names: Sequence[str],
    what: str = "archive",
    check: Callable[[str, tuple[int, ...], np.dtype], None] | None = None,
) -> dict[str, np.ndarray]:
    """The arrays ``names`` (those present) of the ``.npz`` archive at ``path``, read safely.

    Before any array is materialized: the path must be a regular file (:func:`open_regular_file`) holding a zip
    archive; every member must be a ``<name>.npy`` stored or deflated, unencrypted and not duplicated; every
    member's ``.npy`` header must declare a plain dtype (no objects: nothing is unpickled) and a shape whose size
    agrees with the member's size in the zip directory, and the archive may not declare more than
    ``NPZ_MIN_BUDGET + NPZ_MAX_EXPANSION * file size`` uncompressed bytes. ``check(name, shape, dtype)`` is called
    with each wanted member's header, to refuse a wrong shape or dtype before it is read.

    :raises FileNotFoundError: when nothing is at ``path``
    :raises ValueError: naming the path (and the member), for anything else: not a zip, corrupted, forged
    """
    with open_regular_file(path, what) as f:
        label = repr(os.fspath(path))
        size = os.fstat(f.fileno()).st_size
        try:
            is_zip = zipfile.is_zipfile(f)
            f.seek(0)
        except CORRUPT_ARCHIVE_ERRORS as exc:
            raise ValueError(f"cannot read {label}: {exc}") from exc
        if not is_zip:
            head = f.read(6)
            hint = " (it is a single .npy array)" if head == b"\x93NUMPY" else ""
            raise ValueError(f"{label} is not an .npz archive{hint}: expected a zip file of .npy arrays")
        f.seek(0)
        try:
            return _read_npz_members(f, size, label, names, check)
        except ValueError as exc:
            if label in str(exc):
                raise
            raise ValueError(f"cannot read {label}: {exc}") from exc
        except CORRUPT_ARCHIVE_ERRORS as exc:
            raise ValueError(f"cannot read {label}: corrupted or not an .npz archive ({type(exc).__name__}: {exc})") from exc


def _read_npz_members(
    f: IO[bytes],
    size: int,
    label: str,
    names: Sequence[str],
    check: Callable[[str, tuple[int, ...], np.dtype], None] | None,
) -> dict[str, np.ndarray]:
    with zipfile.ZipFile(f) as zf:
        infos = zf.infolist()
        members: dict[str, zipfile.ZipInfo] = {}
        declared = 0
        for info in infos:
            if not info.filename.endswith(".npy"):
                raise ValueError(f"{label} holds {info.filename!r}, expected only .npy members")
            name = info.filename[: -len(".npy")]
            if name in members:
                raise ValueError(f"{label} holds the member {info.filename!r} twice")
            if info.flag_bits & 0x1:
                raise ValueError(f"{label}: the member {info.filename!r} is encrypted")
            if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
                raise ValueError(
                    f"{label}: the member {info.filename!r} uses compression method {info.compress_type}, expected "
                    "stored or deflated"
                )
            members[name] = info
            declared += int(info.file_size)
        budget = NPZ_MIN_BUDGET + NPZ_MAX_EXPANSION * size
        if declared > budget:
            raise ValueError(
                f"{label} declares {declared} uncompressed bytes for a {size}-byte file (at most {budget}: "
                f"{NPZ_MAX_EXPANSION}x its size plus {NPZ_MIN_BUDGET}); a decompression bomb or a forged archive"
            )
        headers: dict[str, tuple[tuple[int, ...], bool, np.dtype]] = {}
        for name in names:
            if name not in members:
                continue
            info = members[name]
            member = f"the member {info.filename!r} of {label}"
            with zf.open(info) as stream:
                shape, fortran, dtype = _read_npy_header(stream, member)
                header_len = stream.tell()
            n_bytes = math.prod(shape) * dtype.itemsize
            if header_len + n_bytes != info.file_size:
                raise ValueError(
                    f"{member} declares shape {shape} of {dtype} ({n_bytes} bytes) but holds "
                    f"{info.file_size - header_len} bytes of data; a truncated or forged archive"
                )
            if check is not None:
                check(name, shape, dtype)
            headers[name] = (shape, fortran, dtype)
        out: dict[str, np.ndarray] = {}
        for name in headers:
            with zf.open(members[name]) as stream:
                arr = np.lib.format.read_array(stream, allow_pickle=False)
                if stream.read(1):
                    raise ValueError(f"the member {members[name].filename!r} of {label} has data after its array")
            out[name] = arr
        return out
