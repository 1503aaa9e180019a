"""Fuzzing every input path with malformed data (issue 10): npz files, layout JSON, CSV, trajectories, the
JointDemos handed to DecAIRL, ``DecAIRL.reward`` and DecPPO's constructor.

Property of every case: it either succeeds with a valid result (only where the input really is valid: an
accepted archive equals what was saved, an accepted CSV round-trips), or raises ``ValueError`` / ``TypeError`` /
``FileNotFoundError`` whose message names the field or the path. Any other exception fails the test, and so does a
case running past :data:`CASE_SECONDS` (SIGALRM). Nothing in a file is ever executed: a pickled object whose
unpickling would create a marker file is planted, and the marker never appears.
"""

from __future__ import annotations

import builtins
import csv
import functools
import io
import json
import os
import pathlib
import struct
import zipfile
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sb3_decairl import DecAIRL
from sb3_decairl.common import limits
from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.demos import JointDemos, Trajectory
from sb3_decairl.dec_ppo import DecPPO
from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv
from time_limits import time_limit

#: seconds one case may take before it counts as a hang
CASE_SECONDS = 5
#: the smallest number of generated cases one run of this module must execute
MIN_CASES = 500
#: how many examples each fuzz test draws (each test checks that it ran them, see :func:`fuzz_settings`)
EXAMPLES = {
    "npz_fields": 160,
    "npz_layout": 90,
    "npz_bytes": 110,
    "csv": 90,
    "trajectories": 90,
    "dec_airl_demos": 50,
    "dec_airl_construct": 12,
    "dec_airl_reward": 40,
    "dec_ppo": 45,
    "trainer_sizes": 30,
    "layout_sizes": 30,
}
#: cases actually run, per fuzz test
_RAN: dict[str, int] = {}
ALLOWED = (ValueError, TypeError, FileNotFoundError)


def outcome(fn: Callable[[], Any], names: Sequence[str], must_fail: bool = False) -> Any:
    """Run one case under :func:`time_limit`: its result, or ``None`` after an allowed error naming one of ``names``.

    :param names: the field or path names of which the error message must contain one
    :param must_fail: the input is invalid by construction, so success is a bug
    """
    try:
        with time_limit(CASE_SECONDS):
            result = fn()
    except ALLOWED as exc:
        message = str(exc)
        assert any(n in message for n in names), f"{type(exc).__name__} names none of {list(names)}: {message}"
        return None
    assert not must_fail, f"accepted an invalid input, got {result!r}"
    return result


def count(test: str) -> None:
    _RAN[test] = _RAN.get(test, 0) + 1


def fuzz_settings(test: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Hypothesis settings of fuzz test ``test``, and a check after its last example that it ran (nearly) all of its
    :data:`EXAMPLES` (a strategy that rejects most of its draws would otherwise pass on a handful)."""

    def decorate(fn: Callable[..., Any]) -> Callable[..., Any]:
        configured = settings(max_examples=EXAMPLES[test], deadline=None, derandomize=True, database=None)(fn)

        @functools.wraps(configured)
        def checked(*args: Any, **kwargs: Any) -> None:
            before = _RAN.get(test, 0)
            configured(*args, **kwargs)
            ran = _RAN.get(test, 0) - before
            assert ran >= 0.9 * EXAMPLES[test], f"{test}: {ran} of its {EXAMPLES[test]} cases ran"

        return checked

    return decorate


# ---------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def onion() -> dict[str, Any]:
    """Tiny onion demonstrations (50 pairs, with masks), their env, a saved file and its arrays."""
    env = OnionSortingVecEnv(2, seed=0)
    demos = JointDemos.record(env, OnionSortingExpert(), n_pairs=50, seed=0)
    return {"env": env, "demos": demos, "layout": demos.agent_layout}


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module")
def saved(onion: dict[str, Any], workdir: pathlib.Path) -> dict[str, Any]:
    path = workdir / "good.npz"
    onion["demos"].save(path)
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return {"path": path, "bytes": path.read_bytes(), "arrays": arrays}


@pytest.fixture(scope="module")
def trainer(onion: dict[str, Any]) -> DecAIRL:
    return DecAIRL(onion["env"], onion["demos"], seed=0, demo_batch_size=16, n_steps=8, batch_size=16, n_epochs=1)


def write_npz(path: pathlib.Path, arrays: dict[str, np.ndarray]) -> None:
    """An uncompressed ``.npz`` of ``arrays`` (object arrays pickled, as a hostile writer would)."""
    with zipfile.ZipFile(path, "w") as zf:
        for name, arr in arrays.items():
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.asanyarray(arr), allow_pickle=True)
            zf.writestr(name + ".npy", buffer.getvalue())


class Planted:
    """Unpickling this object creates the marker file (it must never happen)."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return builtins.open, (self.marker, "w")


# ---------------------------------------------------------------------- npz: the fields
FIELDS = ("obs", "acts", "next_obs", "dones", "episode_index", "truncated", "rewards", "action_masks")
#: mutations that keep the content valid (same values, another lossless dtype): the load must succeed and equal
BENIGN = {"same", "float64", "int32", "as_int01", "extra_member"}
FIELD_MUTATIONS = (
    "same", "float64", "int32", "as_int01", "extra_member", "object", "planted", "bool", "float16_nonint",
    "complex", "string", "uint64_huge", "drop_row", "add_dim", "scalar", "empty", "transpose", "nan", "inf",
    "big", "above", "below", "value_50", "negative", "decreasing", "missing", "structured", "fortran_wide",
)


def mutate_field(arrays: dict[str, np.ndarray], field: str, how: str, row: int, marker: str) -> tuple[dict[str, np.ndarray], bool]:
    """``arrays`` with one field mutated; also whether the result is invalid by construction."""
    out = dict(arrays)
    arr = np.array(arrays[field])
    row = row % arr.shape[0]
    invalid = how not in BENIGN
    if how == "same":
        pass
    elif how == "float64":
        if arr.dtype.kind == "f":
            out[field] = arr.astype(np.float64)
        else:
            invalid = False
    elif how == "int32":
        if arr.dtype.kind in "iu":
            out[field] = arr.astype(np.int32)
    elif how == "as_int01":
        if arr.dtype == bool:
            out[field] = arr.astype(np.int8)
    elif how == "extra_member":
        out["unrelated"] = np.arange(3)
    elif how == "object":
        out[field] = arr.astype(object)
    elif how == "planted":
        planted = np.empty(arr.shape[0], dtype=object)
        planted[:] = [Planted(marker)] * arr.shape[0]
        out[field] = planted
    elif how == "bool":
        out[field] = arr.astype(bool)
        invalid = field in ("obs", "next_obs", "acts", "rewards", "episode_index")
    elif how == "float16_nonint":
        out[field] = (arr.astype(np.float64) + 0.25).astype(np.float16)
        invalid = True if field in ("acts", "episode_index", "dones", "truncated", "action_masks") else None
    elif how == "complex":
        out[field] = arr.astype(np.complex64)
    elif how == "string":
        out[field] = arr.astype(str)
    elif how == "uint64_huge":
        huge = arr.astype(np.uint64)
        huge.reshape(-1)[row % huge.size] = np.uint64(2**63 + 5)
        out[field] = huge
        invalid = field != "rewards"
    elif how == "drop_row":
        out[field] = arr[:-1]
    elif how == "add_dim":
        out[field] = arr[..., None]
    elif how == "scalar":
        out[field] = arr.reshape(-1)[0]
    elif how == "empty":
        out[field] = arr[:0]
    elif how == "transpose":
        out[field] = arr.T if arr.ndim == 2 else arr[None]
    elif how in ("nan", "inf", "big", "above", "below"):
        value = {"nan": np.nan, "inf": np.inf, "big": 1e30, "above": 5.0, "below": -3.0}[how]
        bad = arr.astype(np.float64)
        bad.reshape(bad.shape[0], -1)[row, 0] = value
        out[field] = bad.astype(np.float32) if arr.dtype.kind == "f" else bad
        invalid = field != "rewards" or how in ("nan", "inf")
    elif how == "value_50":
        bad = arr.astype(np.int64)
        bad.reshape(bad.shape[0], -1)[row, 0] = 50
        out[field] = bad
        invalid = True if field in ("acts", "dones", "truncated", "action_masks", "obs", "next_obs") else None
    elif how == "negative":
        bad = arr.astype(np.int64)
        bad.reshape(bad.shape[0], -1)[row, 0] = -1
        out[field] = bad
        invalid = field != "rewards"
    elif how == "decreasing":
        out[field] = arr[::-1].copy()
        invalid = field == "episode_index" and bool((np.diff(arr) != 0).any())
        invalid = invalid or (field in ("dones", "truncated") and not np.array_equal(arr[::-1], arr))
        if field in ("obs", "acts", "next_obs", "rewards", "action_masks"):
            invalid = None
    elif how == "missing":
        del out[field]
        invalid = field not in ("rewards", "action_masks", "truncated")
    elif how == "structured":
        out[field] = np.zeros(arr.shape[0], dtype=[("a", "<f4"), ("b", "<i8")])
    elif how == "fortran_wide":
        out[field] = np.asfortranarray(np.repeat(arr.reshape(arr.shape[0], -1), 2, axis=1))
    return out, invalid


@fuzz_settings("npz_fields")
@given(
    field=st.sampled_from(FIELDS),
    how=st.sampled_from(FIELD_MUTATIONS),
    row=st.integers(0, 10**6),
    with_layout=st.booleans(),
)
def test_fuzz_npz_fields(onion, saved, workdir, field, how, row, with_layout):
    count("npz_fields")
    marker = workdir / "marker_fields"
    arrays, invalid = mutate_field(saved["arrays"], field, how, row, str(marker))
    path = workdir / "fields.npz"
    write_npz(path, arrays)
    agent_layout = onion["layout"] if with_layout else None
    result = outcome(lambda: JointDemos.load(path, agent_layout=agent_layout), [str(path)], must_fail=bool(invalid))
    assert not marker.exists(), "a pickled object from the file was executed"
    if result is not None:
        result.check_layout(onion["layout"])
        if how in BENIGN:
            assert result == onion["demos"]
        round_trip = workdir / "fields_rt.npz"
        result.save(round_trip)
        assert JointDemos.load(round_trip) == result


# ---------------------------------------------------------------------- npz: the layout JSON and metadata
def layout_mutations(base: dict[str, Any]) -> st.SearchStrategy[tuple[str, Any, bool]]:
    """(label, new layout value or raw string, valid) for the archive's layout field (valid ``None``: either way)."""

    def with_n(n: Any) -> dict[str, Any]:
        return {**base, "action_spaces": [{"n": n}] + base["action_spaces"][1:]}

    def with_agents(agents: Any) -> dict[str, Any]:
        return {**base, "agents": agents}

    box = base["obs_spaces"][0]
    odd_values = st.one_of(
        st.sampled_from([6.7, 6.0, True, False, "6", None, [6], -1, 0, 10**30, float("inf"), float("-inf"), float("nan")]),
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=5),
    )
    name_values = st.one_of(
        st.sampled_from(["rh", "", [], ["robot", "robot"], [""], [1, 2], ["robot"], ["robot", "human", "x"], None, {"robot": 1}]),
    )
    bound_values = st.one_of(
        st.sampled_from([["0"] * len(box["low"]), [True] * len(box["low"]), box["low"][:-1], [], None, 3, [float("nan")] * len(box["low"]),
                         [2.0] * len(box["low"]), [1e300] * len(box["low"])]),
    )
    any_bounds = st.lists(st.floats(allow_nan=False), min_size=len(box["low"]), max_size=len(box["low"]))
    any_names = st.lists(st.text(max_size=3), min_size=2, max_size=2)
    return st.one_of(
        odd_values.map(lambda n: ("n", with_n(n), isinstance(n, int) and not isinstance(n, bool) and n == 6)),
        name_values.map(lambda a: ("agents", with_agents(a), False)),
        any_names.map(lambda a: ("agents", with_agents(a), None)),
        any_bounds.map(lambda b: ("low", {**base, "obs_spaces": [{**box, "low": b}] + base["obs_spaces"][1:]}, None)),
        bound_values.map(lambda b: ("low", {**base, "obs_spaces": [{**box, "low": b}] + base["obs_spaces"][1:]}, False)),
        st.sampled_from(["agents", "obs_spaces", "action_spaces"]).map(lambda k: ("missing", {x: v for x, v in base.items() if x != k}, False)),
        st.just(("extra_key", {**base, "extra": 1}, False)),
        st.just(("swapped", {**base, "agents": base["agents"][::-1]}, True)),
        st.just(("extra_action_key", {**base, "action_spaces": [{"n": 6, "low": [0]}] + base["action_spaces"][1:]}, False)),
        st.sampled_from(["{not json", "[]", "null", "6", '"text"', "[" * 5000 + "]" * 5000, "{" * 3, "\ud800", ""]).map(lambda s: ("raw", s, False)),
        st.text(max_size=30).map(lambda s: ("raw", s, False)),
    )


@st.composite
def metadata_case(draw: Any, base: dict[str, Any]) -> tuple[str, dict[str, Any], bool]:
    kind = draw(st.sampled_from(["layout", "layout", "layout", "format", "version"]))
    if kind == "layout":
        label, value, valid = draw(layout_mutations(base))
        text = value if label == "raw" else json.dumps(value)
        return label, {"layout": np.array(text)}, valid
    if kind == "format":
        value = draw(st.sampled_from([np.array("something.else"), np.array(["sb3_decairl.JointDemos"]), np.array(1), np.array(b"sb3_decairl.JointDemos")]))
        return "format", {"format": value}, False
    value = draw(st.sampled_from([np.array(2), np.array(1.0), np.array("1"), np.array([1]), np.array(True), np.array(-1), np.array(2**40)]))
    return "version", {"version": value}, False


@pytest.fixture(scope="module")
def base_layout(onion: dict[str, Any]) -> dict[str, Any]:
    return onion["layout"].to_dict()


@fuzz_settings("npz_layout")
@given(data=st.data(), with_layout=st.booleans())
def test_fuzz_npz_layout_and_metadata(onion, saved, workdir, base_layout, data, with_layout):
    count("npz_layout")
    label, change, valid = data.draw(metadata_case(base_layout))
    path = workdir / "layout.npz"
    write_npz(path, {**saved["arrays"], **change})
    agent_layout = onion["layout"] if with_layout else None
    must_fail = valid is False or (label == "swapped" and with_layout)
    result = outcome(lambda: JointDemos.load(path, agent_layout=agent_layout), [str(path)], must_fail=must_fail)
    if result is not None:
        result.validate()
        assert result.agent_layout == AgentLayout.from_dict(json.loads(str(change["layout"])))


# ---------------------------------------------------------------------- npz: bytes
def _patch_zip_field(raw: bytes, member: str, local_offset: int, central_offset: int, fmt: str, value: int) -> bytes:
    """``raw`` with a field of ``member``'s local and central zip headers set to ``value``."""
    out = bytearray(raw)
    with zipfile.ZipFile(io.BytesIO(raw)) as zf:
        info = zf.getinfo(member)
    struct.pack_into(fmt, out, info.header_offset + local_offset, value)
    name = member.encode()
    central = raw.find(b"PK\x01\x02")
    while central != -1:
        name_len = struct.unpack_from("<H", raw, central + 28)[0]
        if raw[central + 46 : central + 46 + name_len] == name:
            struct.pack_into(fmt, out, central + central_offset, value)
            break
        central = raw.find(b"PK\x01\x02", central + 4)
    return bytes(out)


def forged_header(arrays: dict[str, np.ndarray], field: str, shape: tuple[int, ...]) -> bytes:
    """A zip whose member ``field`` declares ``shape`` in its .npy header but keeps the original data."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        for name, arr in arrays.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, arr)
            data = member.getvalue()
            if name == field:
                header = np.lib.format.header_data_from_array_1_0(arr)
                header["shape"] = shape
                forged = io.BytesIO()
                np.lib.format.write_array_header_2_0(forged, header)
                old = io.BytesIO()
                np.lib.format.write_array_header_1_0(old, np.lib.format.header_data_from_array_1_0(arr))
                data = forged.getvalue() + data[len(old.getvalue()) :]
            zf.writestr(name + ".npy", data)
    return buffer.getvalue()


FOREIGN_PREFIXES = {
    "gzip": b"\x1f\x8b\x08\x00" + b"\x00" * 60,
    "tar": b"demo.npz" + b"\x00" * 92 + b"0000644\x00" + b"\x00" * 300 + b"ustar\x0000",
    "json": b'{"obs": [[0, 1]], "acts": [[1, 2]]}',
    "text": b"hello, this is not an archive\n" * 5,
    "npy": b"\x93NUMPY\x01\x00v\x00{'descr': '<f4', 'fortran_order': False, 'shape': (3,), }" + b" " * 40 + b"\n" + b"\x00" * 12,
    "zeros": b"\x00" * 4096,
    "empty": b"",
    "zip_magic_only": b"PK\x03\x04" + b"\x00" * 26,
    "empty_zip": b"PK\x05\x06" + b"\x00" * 18,
}


@st.composite
def byte_case(draw: Any, raw: bytes, arrays: dict[str, np.ndarray]) -> tuple[str, bytes, bool]:
    """(label, file content, invalid by construction); label ``flip`` content may still be valid (an unused field)."""
    kind = draw(st.sampled_from(["truncate", "flip", "flip", "foreign", "random", "forged", "method", "size", "append"]))
    if kind == "truncate":
        cut = draw(st.integers(0, len(raw) - 1))
        return "truncate", raw[:cut], True
    if kind == "flip":
        out = bytearray(raw)
        for pos, bit in draw(st.lists(st.tuples(st.integers(0, len(raw) - 1), st.integers(0, 7)), min_size=1, max_size=8)):
            out[pos] ^= 1 << bit
        return "flip", bytes(out), False
    if kind == "foreign":
        name = draw(st.sampled_from(sorted(FOREIGN_PREFIXES)))
        return name, FOREIGN_PREFIXES[name], True
    if kind == "random":
        return "random", draw(st.binary(max_size=2048)), True
    if kind == "forged":
        field = draw(st.sampled_from(["obs", "acts", "dones", "layout"]))
        shape = draw(st.sampled_from([(10**9, 26), (2**40,), (50, 2**50), (-1, 26), (0,), (51, 26), (2**62, 2**62)]))
        return "forged", forged_header(arrays, field, shape), True
    if kind == "method":
        member = draw(st.sampled_from(["obs.npy", "acts.npy", "layout.npy"]))
        method = draw(st.sampled_from([1, 9, 12, 14, 93, 99, 0xFFFF]))
        return "method", _patch_zip_field(raw, member, 8, 10, "<H", method), True
    if kind == "size":
        member = draw(st.sampled_from(["obs.npy", "acts.npy", "episode_index.npy"]))
        size = draw(st.sampled_from([0, 1, 0x7FFFFFFF, 0xFFFFFFF0]))
        return "size", _patch_zip_field(raw, member, 22, 24, "<I", size), True
    junk = draw(st.binary(min_size=1, max_size=64))
    return "append", raw + junk, False


@fuzz_settings("npz_bytes")
@given(data=st.data())
def test_fuzz_npz_bytes(onion, saved, workdir, data):
    count("npz_bytes")
    label, content, invalid = data.draw(byte_case(saved["bytes"], saved["arrays"]))
    path = workdir / "bytes.npz"
    path.write_bytes(content)
    result = outcome(lambda: JointDemos.load(path), [str(path)], must_fail=invalid)
    if result is not None:
        assert result == onion["demos"], f"a {label} archive was accepted with other content"


def test_decompression_bomb_is_refused_before_decompressing(saved, workdir):
    """An archive declaring far more uncompressed bytes than its size allows is refused from its directory alone."""
    bomb = workdir / "bomb.npz"
    arrays = {**saved["arrays"], "obs": np.zeros((2_000_000, 26), dtype=np.float32)}
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    bomb.write_bytes(buffer.getvalue())
    with pytest.raises(ValueError, match="bomb.npz.*uncompressed bytes"):
        with time_limit(CASE_SECONDS):
            JointDemos.load(bomb)


# ---------------------------------------------------------------------- special files and planted pickles
@pytest.fixture
def special_paths(tmp_path: pathlib.Path) -> dict[str, pathlib.Path]:
    fifo = tmp_path / "fifo.npz"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.npz"
    folder.mkdir()
    link_dir = tmp_path / "link_to_dir.npz"
    link_dir.symlink_to(folder)
    link_fifo = tmp_path / "link_to_fifo.npz"
    link_fifo.symlink_to(fifo)
    dangling = tmp_path / "dangling.npz"
    dangling.symlink_to(tmp_path / "nothing_here")
    paths = {"fifo": fifo, "dir": folder, "link_dir": link_dir, "link_fifo": link_fifo, "dangling": dangling}
    if os.path.exists("/dev/zero"):
        paths["dev_zero"] = pathlib.Path("/dev/zero")
    return paths


LOADERS: dict[str, Callable[[pathlib.Path, dict[str, Any]], Any]] = {
    "load": lambda p, o: JointDemos.load(p),
    "load_layout": lambda p, o: JointDemos.load(p, agent_layout=o["layout"]),
    "csv": lambda p, o: JointDemos.from_agent_csv(o["layout"], p),
    "dec_airl": lambda p, o: DecAIRL(o["env"], p, n_steps=8, batch_size=16, n_epochs=1),
}


@pytest.mark.parametrize("loader", sorted(LOADERS))
@pytest.mark.parametrize("kind", ["fifo", "dir", "link_dir", "link_fifo", "dangling", "dev_zero"])
def test_special_files_are_refused_without_blocking(onion, special_paths, loader, kind):
    if kind not in special_paths:
        pytest.skip("no /dev/zero on this system")
    path = special_paths[kind]
    # DecAIRL builds its generator before it reads the demonstrations (seconds on a loaded machine, the first time
    # torch builds a policy); a FIFO left to block would never return, so a longer limit still catches the hang
    with pytest.raises(ALLOWED, match=str(path.name)) as info:
        with time_limit(4 * CASE_SECONDS if loader == "dec_airl" else CASE_SECONDS):
            LOADERS[loader](path, onion)
    assert isinstance(info.value, FileNotFoundError) == (kind == "dangling")


def test_planted_pickle_is_never_executed(saved, tmp_path):
    marker = tmp_path / "marker"
    planted = np.empty(50, dtype=object)
    planted[:] = [Planted(str(marker))] * 50
    for field in ("obs", "acts", "layout", "format"):
        path = tmp_path / f"planted_{field}.npz"
        write_npz(path, {**saved["arrays"], field: planted})
        with pytest.raises(ValueError, match=f"planted_{field}.npz.*objects"):
            JointDemos.load(path)
    assert not marker.exists()
    with np.load(tmp_path / "planted_obs.npz", allow_pickle=True) as data:
        data["obs"]
    assert marker.exists(), "the planted payload is live: unpickling it does create the marker"


# ---------------------------------------------------------------------- CSV
CSV_TOKENS = ["nan", "inf", "-inf", "1e400", "abc", "", "1.5", "-1", "50", "True", "0x10", "1_0", " ", "1e30",
              "0", "1", "0.0", "2", "-0", "\x00", "１", "1,5"]
#: tokens no column of a valid CSV may hold
CSV_ALWAYS_INVALID = {"nan", "inf", "-inf", "1e400", "abc", "", "True", "0x10", " ", "\x00"}


@st.composite
def csv_case(draw: Any, text: str) -> tuple[str, bytes, bool]:
    lines = text.splitlines()
    rows = [r for r in csv.reader(lines)]
    kind = draw(st.sampled_from(["cell", "cell", "cell", "header", "row_length", "truncate", "binary", "empty", "bom", "same"]))
    if kind == "cell":
        r = draw(st.integers(1, len(rows) - 1))
        c = draw(st.integers(0, len(rows[0]) - 1))
        token = draw(st.one_of(st.sampled_from(CSV_TOKENS), st.text(max_size=4)))
        rows[r][c] = token
        out = io.StringIO()
        csv.writer(out).writerows(rows)
        return "cell", out.getvalue().encode("utf-8", "surrogatepass"), token in CSV_ALWAYS_INVALID
    if kind == "header":
        c = draw(st.integers(0, len(rows[0]) - 1))
        change = draw(st.sampled_from(["drop", "duplicate", "rename", "extra"]))
        header = list(rows[0])
        if change == "drop":
            header.pop(c)
        elif change == "duplicate":
            header.append(header[c])
        elif change == "rename":
            header[c] = header[c] + "_x"
        else:
            header.append("c_obs_0")
        lines[0] = ",".join(header)
        return "header", "\n".join(lines).encode(), True
    if kind == "row_length":
        r = draw(st.integers(1, len(lines) - 1))
        lines[r] = lines[r] + ",0" if draw(st.booleans()) else lines[r].rsplit(",", 1)[0]
        return "row_length", "\n".join(lines).encode(), True
    if kind == "truncate":
        cut = draw(st.integers(0, len(text) - 1))
        return "truncate", text[:cut].encode(), False
    if kind == "binary":
        return "binary", draw(st.binary(min_size=1, max_size=512)) + b"\xff\xfe\x00", True
    if kind == "empty":
        return "empty", b"" if draw(st.booleans()) else (lines[0] + "\n").encode(), True
    if kind == "bom":
        return "bom", b"\xef\xbb\xbf" + text.encode(), True
    return "same", text.encode(), False


@fuzz_settings("csv")
@given(data=st.data())
def test_fuzz_agent_csv(onion, workdir, data):
    count("csv")
    source = workdir / "source.csv"
    if not source.exists():
        onion["demos"].to_agent_csv(source)
    label, content, invalid = data.draw(csv_case(source.read_text()))
    path = workdir / "fuzzed.csv"
    path.write_bytes(content)
    result = outcome(lambda: JointDemos.from_agent_csv(onion["layout"], path), [str(path), "column", "obs", "acts"], must_fail=invalid)
    if result is not None:
        result.check_layout(onion["layout"])
        again = workdir / "again.csv"
        result.to_agent_csv(again)
        assert JointDemos.from_agent_csv(onion["layout"], again) == result
        if label == "same":
            np.testing.assert_array_equal(result.obs, onion["demos"].obs)


# ---------------------------------------------------------------------- trajectories
@st.composite
def trajectories_case(draw: Any, demos: JointDemos) -> tuple[Any, bool, list[str]]:
    trajs = [
        Trajectory(obs=t.obs, acts=t.acts, infos=t.infos, terminal=t.terminal, rews=t.rews)
        for t in demos.to_trajectories()
    ]
    k = draw(st.integers(0, len(trajs) - 1))
    t = trajs[k]
    name = f"trajectories[{k}]"
    kind = draw(st.sampled_from([
        "same", "obs_nan", "obs_above", "obs_shape", "obs_bool", "acts_bool", "acts_float", "acts_int_float", "acts_50",
        "acts_negative", "acts_shape", "acts_object", "terminal_str", "terminal_int", "terminal_none", "rews_short",
        "rews_nan", "rews_str", "mask_shape", "mask_float", "mask_forbids", "not_a_list", "empty", "item_none",
        "item_int", "acts_empty",
    ]))
    fields = {"obs": t.obs, "acts": t.acts, "infos": t.infos, "terminal": t.terminal, "rews": t.rews}
    invalid = kind not in ("same",)
    row = draw(st.integers(0, len(t.acts) - 1))
    if kind == "obs_nan":
        fields["obs"] = np.where(np.arange(len(t.obs))[:, None] == row, np.nan, t.obs)
    elif kind == "obs_above":
        fields["obs"] = np.where(np.arange(len(t.obs))[:, None] == row, 5.0, t.obs)
    elif kind == "obs_shape":
        fields["obs"] = t.obs[:, :-1] if draw(st.booleans()) else t.obs[:-1]
    elif kind == "obs_bool":
        fields["obs"] = t.obs.astype(bool)
    elif kind == "acts_bool":
        fields["acts"] = t.acts.astype(bool)
    elif kind == "acts_float":
        fields["acts"] = t.acts + 0.7
    elif kind == "acts_int_float":
        fields["acts"] = t.acts.astype(np.float64)
    elif kind == "acts_50":
        fields["acts"] = np.where(np.arange(len(t.acts))[:, None] == row, 50, t.acts)
    elif kind == "acts_negative":
        fields["acts"] = np.where(np.arange(len(t.acts))[:, None] == row, -1, t.acts)
    elif kind == "acts_shape":
        fields["acts"] = t.acts[:, :1]
    elif kind == "acts_object":
        fields["acts"] = t.acts.astype(object)
    elif kind == "acts_empty":
        fields["acts"] = t.acts[:0]
    elif kind == "terminal_str":
        fields["terminal"] = "False"
    elif kind == "terminal_int":
        fields["terminal"] = 1
    elif kind == "terminal_none":
        fields["terminal"] = None
    elif kind == "rews_short":
        fields["rews"] = np.zeros(len(t.acts) + 1, dtype=np.float32)
    elif kind == "rews_nan":
        fields["rews"] = np.full(len(t.acts), np.nan)
    elif kind == "rews_str":
        fields["rews"] = ["a"] * len(t.acts)
    elif kind in ("mask_shape", "mask_float", "mask_forbids"):
        masks = np.stack([i["action_mask"] for i in t.infos])
        if kind == "mask_shape":
            masks = masks[:, :-1]
        elif kind == "mask_float":
            masks = masks.astype(np.float32) * 0.5
        else:
            masks = masks.copy()
            masks[row, int(t.acts[row, 0])] = False
        fields["infos"] = [{"action_mask": m} for m in masks]
    if kind in ("not_a_list", "empty", "item_none", "item_int"):
        value: Any = {"not_a_list": {"obs": t.obs}, "empty": [], "item_none": [None], "item_int": [3]}[kind]
        return value, True, ["trajectories", "trajectory"]
    trajs[k] = Trajectory(**fields)
    return trajs, invalid, [name, "trajectories", "acts", "obs", "action_mask", "rewards"]


@fuzz_settings("trajectories")
@given(data=st.data())
def test_fuzz_from_trajectories(onion, data):
    count("trajectories")
    trajs, invalid, names = data.draw(trajectories_case(onion["demos"]))
    result = outcome(lambda: JointDemos.from_trajectories(trajs, onion["layout"]), names, must_fail=invalid)
    if result is not None:
        assert result == onion["demos"]


# ---------------------------------------------------------------------- JointDemos handed to DecAIRL
def copy_demos(demos: JointDemos) -> JointDemos:
    return JointDemos(
        demos.obs.copy(), demos.acts.copy(), demos.next_obs.copy(), demos.dones.copy(), demos.episode_index.copy(),
        demos.agent_layout, rewards=demos.rewards.copy(), truncated=demos.truncated.copy(), action_masks=demos.action_masks.copy(),
    )


DEMO_MUTATIONS = ("same", "acts_50", "acts_negative", "acts_float", "obs_nan", "obs_above", "obs_below", "obs_big",
                  "next_obs_shape", "episode_decreasing", "dones_int", "truncated_not_done", "layout_swapped",
                  "layout_other_n", "mask_forbids", "mask_shape", "rewards_nan", "acts_shape")


def mutate_demos(demos: JointDemos, how: str, row: int) -> JointDemos:
    """A copy of ``demos`` changed in place after construction (as a user could)."""
    d = copy_demos(demos)
    row = row % len(d)
    agent_layout = d.agent_layout
    if how == "acts_50":
        d.acts[row, 0] = 50
    elif how == "acts_negative":
        d.acts[row, 1] = -1
    elif how == "acts_float":
        d.acts = d.acts.astype(np.float32) + 0.5
    elif how in ("obs_nan", "obs_above", "obs_below", "obs_big"):
        d.obs[row, 0] = {"obs_nan": np.nan, "obs_above": 5.0, "obs_below": -3.0, "obs_big": 1e30}[how]
    elif how == "next_obs_shape":
        d.next_obs = d.next_obs[:, :-1]
    elif how == "episode_decreasing":
        d.episode_index = d.episode_index[::-1].copy() + 1
    elif how == "dones_int":
        d.dones = d.dones.astype(np.int64) * 2
    elif how == "truncated_not_done":
        d.truncated[np.flatnonzero(~d.dones)[row % int((~d.dones).sum())]] = True
    elif how == "layout_swapped":
        d.agent_layout = AgentLayout(agent_layout.agents[::-1], agent_layout.obs_spaces[::-1], agent_layout.action_spaces[::-1])
    elif how == "layout_other_n":
        d.agent_layout = AgentLayout.from_dict({**agent_layout.to_dict(), "action_spaces": [{"n": 7}, {"n": 6}]})
    elif how == "mask_forbids":
        d.action_masks[row, int(d.acts[row, 0])] = False
    elif how == "mask_shape":
        d.action_masks = d.action_masks[:, :-1]
    elif how == "rewards_nan":
        d.rewards[row] = np.nan
    elif how == "acts_shape":
        d.acts = d.acts[:, :1]
    return d


@fuzz_settings("dec_airl_demos")
@given(how=st.sampled_from(DEMO_MUTATIONS), row=st.integers(0, 10**6))
def test_fuzz_dec_airl_demos_setter(onion, trainer, how, row):
    count("dec_airl_demos")
    demos = mutate_demos(onion["demos"], how, row)

    def assign() -> JointDemos:
        trainer.demos = demos
        return trainer.demos

    result = outcome(assign, ["demos"], must_fail=how != "same")
    if result is not None:
        assert result == onion["demos"]
    trainer.demos = onion["demos"]


@fuzz_settings("dec_airl_construct")
@given(how=st.sampled_from(DEMO_MUTATIONS), row=st.integers(0, 10**6))
def test_fuzz_dec_airl_construction(onion, how, row):
    count("dec_airl_construct")
    demos = mutate_demos(onion["demos"], how, row)
    result = outcome(lambda: DecAIRL(onion["env"], demos, n_steps=8, batch_size=16, n_epochs=1), ["demos"], must_fail=how != "same")
    if result is not None:
        assert result.demos == onion["demos"]


@fuzz_settings("dec_airl_reward")
@given(
    kind=st.sampled_from(["valid", "float", "bool", "range", "negative", "shape", "obs_shape", "nan", "object", "batch"]),
    n=st.integers(1, 5),
    value=st.floats(0.01, 0.99),
)
def test_fuzz_dec_airl_reward(onion, trainer, kind, n, value):
    count("dec_airl_reward")
    obs = onion["demos"].obs[:n]
    acts: Any = onion["demos"].acts[:n]
    if kind == "float":
        acts = acts + value
    elif kind == "bool":
        acts = acts.astype(bool)
    elif kind == "range":
        acts = np.full_like(acts, 6)
    elif kind == "negative":
        acts = -np.ones_like(acts)
    elif kind == "shape":
        acts = acts[:, :1]
    elif kind == "obs_shape":
        obs = obs[:, :-1]
    elif kind == "nan":
        obs = np.where(obs == obs, np.nan, obs)
    elif kind == "object":
        acts = acts.astype(object)
    elif kind == "batch":
        acts = acts[:-1]
    result = outcome(lambda: trainer.reward(obs, acts), ["acts", "obs"], must_fail=kind != "valid")
    if result is not None:
        assert result.shape == (n,) and np.isfinite(result).all()


# ---------------------------------------------------------------------- DecPPO constructor
INT_VALUES = st.sampled_from([-1, 0, 1, 2, 8, 16, 1.0, 8.0, 1.7, True, False, "8", None, float("nan"), np.int64(8)])
FLOAT_VALUES = st.sampled_from([-0.5, 0.0, 1e-3, 0.2, 0.99, 1.0, 1.5, float("nan"), float("inf"), True, "0.1", None, np.float32(0.5)])
PPO_INT_ARGS = ("n_steps", "batch_size", "n_epochs")
PPO_FLOAT_ARGS = ("learning_rate", "gamma", "gae_lambda", "clip_range", "ent_coef", "vf_coef", "max_grad_norm", "target_kl")


def valid_ppo_value(name: str, value: Any) -> bool:
    """Whether ``value`` is a sensible value of PPO argument ``name`` (the oracle of the constructor fuzz)."""
    if name in PPO_INT_ARGS:
        return isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= (2 if name == "batch_size" else 1)
    if value is None:
        return name == "target_kl"
    if isinstance(value, (bool, str)) or not np.isfinite(value):
        return False
    if name in ("gamma", "gae_lambda"):
        return 0.0 <= value <= 1.0
    if name in ("learning_rate", "clip_range", "max_grad_norm", "target_kl"):
        return value > 0
    if name == "vf_coef":
        return value >= 0
    return True


@fuzz_settings("dec_ppo")
@given(
    ints=st.dictionaries(st.sampled_from(PPO_INT_ARGS), INT_VALUES, max_size=2),
    floats=st.dictionaries(st.sampled_from(PPO_FLOAT_ARGS), FLOAT_VALUES, max_size=2),
    layout_kind=st.sampled_from([None, None, "same", "swapped", "other_n", "other_bounds", "dict_bad", "string"]),
)
def test_fuzz_dec_ppo_constructor(onion, ints, floats, layout_kind):
    count("dec_ppo")
    agent_layout = onion["layout"]
    policy_kwargs: dict[str, Any] = {"net_arch": [8]}
    if layout_kind == "same":
        policy_kwargs["agent_layout"] = agent_layout
    elif layout_kind == "swapped":
        policy_kwargs["agent_layout"] = AgentLayout(agent_layout.agents[::-1], agent_layout.obs_spaces[::-1], agent_layout.action_spaces[::-1])
    elif layout_kind == "other_n":
        policy_kwargs["agent_layout"] = AgentLayout.from_dict({**agent_layout.to_dict(), "action_spaces": [{"n": 7}, {"n": 6}]})
    elif layout_kind == "other_bounds":
        wider = agent_layout.to_dict()
        wider["obs_spaces"][0] = {"low": [-1.0] * agent_layout.obs_dims[0], "high": [2.0] * agent_layout.obs_dims[0]}
        policy_kwargs["agent_layout"] = AgentLayout.from_dict(wider)
    elif layout_kind == "dict_bad":
        policy_kwargs["agent_layout"] = {**agent_layout.to_dict(), "agents": "rh"}
    elif layout_kind == "string":
        policy_kwargs["agent_layout"] = "robot,human"
    kwargs = {"n_steps": 8, "batch_size": 16, "n_epochs": 1, **ints, **floats}
    valid = all(valid_ppo_value(k, v) for k, v in kwargs.items()) and layout_kind in (None, "same")
    names = [*kwargs, "agent_layout", "layout"]
    result = outcome(lambda: DecPPO("DecMlpPolicy", onion["env"], policy_kwargs=policy_kwargs, **kwargs), names, must_fail=not valid)
    assert (result is not None) == valid
    if result is not None:
        assert result.agent_layout == agent_layout
        assert (result.n_steps, result.batch_size, result.n_epochs) == (kwargs["n_steps"], kwargs["batch_size"], kwargs["n_epochs"])


# ---------------------------------------------------------------------- sizes: huge counts, products, floats
#: a size argument as a hostile caller gives it: beyond its bound, a float (integral or not), a bool, a string
HOSTILE_SIZES = st.one_of(st.integers(limits.MAX_ROLLOUT_STEPS + 1, 10**18), st.floats(1.0, 1e6), st.booleans(),
                          st.integers(1, 64).map(str))


@fuzz_settings("trainer_sizes")
@given(name=st.sampled_from(["n_steps", "batch_size"]), value=HOSTILE_SIZES, trainer=st.sampled_from(["DecAIRL", "DecPPO"]),
       rollout=st.integers(limits.MAX_ROLLOUT_STEPS // 8 + 1, limits.MAX_N_STEPS))
def test_fuzz_trainer_sizes(onion, name, value, trainer, rollout):
    """A trainer refuses a size that is not an int within its bound, and a rollout (``n_steps * n_envs``) beyond
    its bound though ``n_steps`` is within its own, before allocating anything."""
    count("trainer_sizes")
    env8 = onion.setdefault("env8", OnionSortingVecEnv(8, seed=0))
    kwargs = {"n_steps": 8, "batch_size": 16, "n_epochs": 1, name: value}
    if trainer == "DecAIRL":
        # a batch larger than the rollout is cut to the rollout (SB3 would warn), so a huge int batch is no harm
        clipped = name == "batch_size" and isinstance(value, int) and not isinstance(value, bool)
        result = outcome(lambda: DecAIRL(onion["env"], onion["demos"], **kwargs), [name], must_fail=not clipped)
        assert (result is not None) == clipped
        if result is not None:
            assert result.gen_algo.batch_size == 16  # 8 steps of 2 envs
    else:
        outcome(lambda: DecPPO("DecMlpPolicy", onion["env"], policy_kwargs={"net_arch": [8]}, **kwargs), [name],
                must_fail=True)
        # n_steps within its bound, times 8 envs beyond the rollout's
        outcome(lambda: DecPPO("DecMlpPolicy", env8, n_steps=rollout, batch_size=16), ["n_steps * n_envs"], must_fail=True)


@fuzz_settings("layout_sizes")
@given(n_agents=st.integers(1, 2 * limits.MAX_AGENTS), obs=st.integers(1, 2 * limits.MAX_OBS_DIM),
       n=st.integers(1, 10**15), big=st.sampled_from(["agents", "obs", "n", "none"]))
def test_fuzz_layout_sizes(n_agents, obs, n, big):
    """A layout description (a file's, a demonstrations archive's) within the bounds is built, one beyond them
    (too many agents, too wide an observation or joint action) is refused naming the field, before any array of
    that size exists."""
    count("layout_sizes")
    agents = n_agents if big == "agents" else min(n_agents, 3)
    width = obs if big == "obs" else min(obs, 16)
    actions = n if big == "n" else min(n, 6)
    data = {"agents": [f"a{i}" for i in range(agents)],
            "obs_spaces": [{"low": [0.0] * width, "high": [1.0] * width}] * agents,
            "action_spaces": [{"n": actions}] * agents}
    too_big = (agents > limits.MAX_AGENTS or width > limits.MAX_OBS_DIM or agents * width > limits.MAX_OBS_DIM
               or actions > limits.MAX_ACTIONS or agents * actions > limits.MAX_ACTIONS)
    result = outcome(lambda: AgentLayout.from_dict(data), ["agent layout"], must_fail=too_big)
    if result is not None:
        assert result.n_agents == agents and result.global_obs_dim == agents * width


# ---------------------------------------------------------------------- the budget
def test_the_fuzz_budget_is_at_least_the_minimum():
    """The fuzz tests together draw at least :data:`MIN_CASES` cases (each checks its own count as it ends)."""
    assert sum(EXAMPLES.values()) >= MIN_CASES
