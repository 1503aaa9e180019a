"""User errors of the command line: exit status 2, one line on stderr, no traceback, and no work done.

The commands are replaced by stubs that record whether they started working, so every case runs in
milliseconds: a user error must be refused before any recording, training or evaluation.
"""

from __future__ import annotations

import math
import os
import pathlib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sb3_decairl import cli
from sb3_decairl.cli import main


class Worked(Exception):
    """Raised by the stubs: the command got past its checks and started working."""


@pytest.fixture()
def no_work(monkeypatch):
    """Replace the expensive steps (recording, training, loading, evaluating) by stubs that raise Worked."""
    import sb3_decairl.tasks as tasks

    def stub(*args, **kwargs):
        raise Worked

    monkeypatch.setattr(tasks, "record_onion_demos", stub)  # the quickstart's recording
    monkeypatch.setattr("sb3_decairl.demos.JointDemos.record", stub)  # record's
    monkeypatch.setattr(cli, "_train", stub)
    monkeypatch.setattr("sb3_decairl.algorithms.load_trainer", stub)


@pytest.fixture()
def paths(tmp_path):
    (tmp_path / "demos.npz").write_bytes(b"demos")
    (tmp_path / "model.zip").write_bytes(b"model")
    (tmp_path / "folder").mkdir()
    return {
        "file": str(tmp_path / "demos.npz"),
        "model": str(tmp_path / "model.zip"),
        "dir": str(tmp_path / "folder"),
        "missing": str(tmp_path / "missing.npz"),
        "missing_parent": str(tmp_path / "nowhere" / "out.zip"),
        "new": str(tmp_path / "new.zip"),
        "new_dir": str(tmp_path / "quickstart_out"),
        "missing_parent_dir": str(tmp_path / "quickstart_parent" / "out"),
    }


def _refused(argv: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2, argv
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert "Traceback" not in err and "error" in err
    return err


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["train", "{file}", "--output", "{dir}"], "directory"),
        (["train", "{file}", "--output", "{missing_parent}"], "does not exist"),
        (["train", "{missing}", "--output", "{new}"], "does not exist"),
        (["train", "{dir}", "--output", "{new}"], "directory"),
        (["train", "{file}", "--timesteps", "-5"], "out of range"),
        (["train", "{file}", "--timesteps", "0"], "out of range"),
        (["train", "{file}", "--n-envs", "0"], "out of range"),
        (["train", "{file}", "--seed", "-1"], "out of range"),
        (["record", "--output", "{dir}"], "directory"),
        (["record", "--output", "{missing_parent}"], "does not exist"),
        (["record", "--seed", "-1"], "out of range"),
        (["record", "--pairs", "0"], "out of range"),
        (["record", "--episodes", "x"], "not an integer"),
        (["evaluate", "{dir}"], "directory"),
        (["evaluate", "{missing}"], "does not exist"),
        (["evaluate", "{model}", "--json", "{dir}"], "directory"),
        (["evaluate", "{model}", "--demos", "{dir}"], "directory"),
        (["evaluate", "{model}", "--eps", "-0.1"], "out of range"),
        (["evaluate", "{model}", "--eps", "nan"], "finite"),
        (["evaluate", "{model}", "--eps", "1.5"], "out of range"),
        (["evaluate", "{model}", "--episodes", "0"], "out of range"),
        (["quickstart", "--output-dir", "{file}"], "not a directory"),
        (["quickstart", "--held-out", "0"], "out of range"),
        (["quickstart", "--eps", "inf"], "finite"),
        (["quickstart", "--timesteps", "-1"], "out of range"),
    ],
)
def test_user_errors_exit_2_with_one_line_before_any_work(argv, expected, paths, no_work, capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    err = _refused([a.format(**paths) for a in argv], capsys)
    assert expected in err, err


@pytest.mark.parametrize("link", ["same", "symlink", "hardlink", "dotdot"])
def test_an_output_onto_the_commands_own_input_is_refused_and_the_input_kept(link, paths, no_work, capsys, tmp_path):
    def onto(source: str) -> str:
        target = tmp_path / f"other_{pathlib.Path(source).name}"
        if link == "symlink":
            target.symlink_to(source)
        elif link == "hardlink":
            os.link(source, target)
        else:
            return source if link == "same" else str(tmp_path / "folder" / ".." / pathlib.Path(source).name)
        return str(target)

    err = _refused(["train", paths["file"], "--output", onto(paths["file"])], capsys)
    assert "is the demonstrations" in err and "replace" in err
    err = _refused(["evaluate", paths["model"], "--json", onto(paths["model"])], capsys)
    assert "is the model" in err
    assert pathlib.Path(paths["file"]).read_bytes() == b"demos" and pathlib.Path(paths["model"]).read_bytes() == b"model"


def test_unwritable_output_folder_is_refused_before_training(paths, no_work, capsys, tmp_path, monkeypatch):
    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access
    # a folder this user cannot write (simulated: the tests may run as root, who can write anywhere)
    monkeypatch.setattr(cli.os, "access", lambda p, mode: False if pathlib.Path(p) == locked else real_access(p, mode))
    err = _refused(["train", paths["file"], "--output", str(locked / "m.zip")], capsys)
    assert "not writable" in err
    err = _refused(["quickstart", "--output-dir", str(locked / "out")], capsys)
    assert "cannot be written" in err


def test_training_whose_output_fails_saves_to_a_printed_fallback(paths, capsys, monkeypatch, tmp_path):
    """The output is checked first, but can still fail after training (the folder removed meanwhile):
    the trained model is then saved beside the current folder as ``<stem>.recovered.zip``."""
    monkeypatch.chdir(tmp_path)
    saved = []

    class Trainer:
        num_timesteps = 7

        def save(self, path):
            if "recovered" not in str(path):
                raise PermissionError(13, "Permission denied")
            pathlib.Path(path).write_bytes(b"model")
            saved.append(pathlib.Path(path))

    monkeypatch.setattr(cli, "_train", lambda *args, **kwargs: Trainer())
    (tmp_path / "model.recovered.zip").write_bytes(b"an earlier recovery")
    with pytest.raises(SystemExit) as exit_info:
        main(["train", paths["file"], "--output", str(tmp_path / "model.zip")])
    assert exit_info.value.code == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert saved == [tmp_path / "model.recovered.1.zip"] and str(saved[0]) in err
    assert (tmp_path / "model.recovered.zip").read_bytes() == b"an earlier recovery"


# ---------------------------------------------------------------------- property: any values
def _is_valid(kind: str, text: str) -> bool:
    """The documented ranges, written independently of the CLI's checks."""
    try:
        value = int(text) if kind in ("positive", "non_negative") else float(text)
    except ValueError:
        return False
    if not math.isfinite(value):
        return False
    return {"positive": value >= 1, "non_negative": value >= 0, "probability": 0 <= value <= 1,
            "fraction": 0 < value <= 1}[kind]


OPTIONS = {
    "record": {"--episodes": "positive", "--pairs": "positive", "--seed": "non_negative"},
    "train": {"--timesteps": "positive", "--n-envs": "positive", "--seed": "non_negative", "--verbose": "non_negative"},
    "evaluate": {"--episodes": "positive", "--eps": "probability", "--seed": "non_negative"},
    "quickstart": {"--pairs": "positive", "--episodes": "positive", "--eps": "probability", "--held-out": "fraction",
                   "--timesteps": "positive", "--seed": "non_negative"},
}
POSITIONAL = {"train": ("demos", "file"), "evaluate": ("model", "model")}
OUTPUT = {"record": "--output", "train": "--output", "evaluate": "--json", "quickstart": "--output-dir"}

numbers = st.one_of(
    st.integers(-10**6, 10**6).map(str),
    st.floats(allow_nan=True, allow_infinity=True, width=32).map(repr),
    st.sampled_from(["", "x", "1e3", "0x10", "-0", "nan", "-inf", "1_000"]),
)


@settings(max_examples=150, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    command=st.sampled_from(sorted(OPTIONS)),
    data=st.data(),
)
def test_any_option_values_are_refused_cleanly_or_accepted_by_the_ranges(command, data, paths, no_work, capsys, tmp_path):
    argv = [command]
    valid = True
    if command in POSITIONAL:
        choice = data.draw(st.sampled_from([POSITIONAL[command][1], "dir", "missing"]), label="input")
        argv.append(paths[choice])
        valid &= choice == POSITIONAL[command][1]
    for option, kind in OPTIONS[command].items():
        if data.draw(st.booleans(), label=f"give {option}"):
            text = data.draw(numbers, label=option)
            argv += [f"{option}={text}"]
            valid &= _is_valid(kind, text)
    output = data.draw(st.sampled_from(["new", "dir", "file", "missing_parent"]), label="output")
    if command == "quickstart":
        # folders the command may create get their own paths, so that file outputs stay unaffected
        output = {"new": "new_dir", "missing_parent": "missing_parent_dir"}.get(output, output)
        valid &= output != "file"
    else:
        valid &= output in ("new", "file")
    argv += [OUTPUT[command], paths[output]]
    capsys.readouterr()
    if valid:
        with pytest.raises(Worked):
            main(argv)
        assert capsys.readouterr().err == ""
    else:
        _refused(argv, capsys)
