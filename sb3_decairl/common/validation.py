"""Checks shared by every input path: files, ``.npz`` archives, scalars, arrays.

Every function here raises ``ValueError``, ``TypeError`` or ``FileNotFoundError`` with a message that names the
path or the field, what was expected and what was found. Files are checked before they are opened (only regular
files: a FIFO, a device or a directory never blocks or is read), ``.npz`` archives before any array is
materialized (member names, compression methods, the ``.npy`` header of each member: dtype, shape and declared
size against the archive's size), and nothing is ever unpickled.
"""

from __future__ import annotations

import math
import numbers
import os
import stat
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


# ---------------------------------------------------------------------- files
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


__all__ = [
    "CORRUPT_ARCHIVE_ERRORS",
    "NPZ_DTYPE_KINDS",
    "NPZ_MAX_EXPANSION",
    "NPZ_MIN_BUDGET",
    "check_bounds",
    "check_finite",
    "check_float",
    "check_in_bounds",
    "check_int",
    "check_keys",
    "check_names",
    "check_regular_file",
    "field_array",
    "open_regular_file",
    "read_npz",
]
