"""The command line's reliability: quickstart sizes that cannot work are refused before recording, the plot is written
atomically, and a model whose output folder cannot be written goes to the current folder, then to the temporary
folder, the path written printed; an output is judged by every path on the way to its real path (``//dev/stdout``,
a symbolic link to ``/dev/stdout`` or ``/proc/self/fd/1`` are refused, ``/dev/shm/...`` is taken), and a FIFO or a
device given as an input is named as such."""

from __future__ import annotations

import errno
import os
import pathlib
import subprocess
import sys
import tempfile

import pytest

from sb3_decairl import cli
from sb3_decairl.cli import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


# ---------------------------------------------------------------------- sizes that cannot work
@pytest.mark.parametrize("option, value, words", [
    ("--held-out", "1", "must be in (0, 1)"),
    ("--held-out", "1.0", "must be in (0, 1)"),
    ("--held-out", "0", "must be in (0, 1)"),
    ("--pairs", "1", "needs at least 2 episodes, which takes 2 pairs"),
    ("--pairs", "0", "must be an integer in [2, 1e7]"),
])
def test_quickstart_sizes_that_cannot_work_are_refused_before_recording(option, value, words, capsys, tmp_path, monkeypatch):
    recorded = []
    monkeypatch.setattr("sb3_decairl.tasks.record_onion_demos", lambda *a, **k: recorded.append(1))
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_info:
        main(["quickstart", option, value, "--output-dir", str(out)])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err and option in err and "Traceback" not in err
    assert recorded == [] and not out.exists()


def test_the_smallest_quickstart_sizes_are_accepted_by_the_parser():
    args = cli.build_parser().parse_args(["quickstart", "--pairs", "2", "--held-out", "0.99"])
    assert args.pairs == 2 and args.held_out == 0.99


def test_the_refusal_is_one_line_from_the_console_command(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "sb3_decairl.cli", "quickstart", "--held-out", "1",
                           "--output-dir", str(tmp_path / "out")], capture_output=True, text=True, timeout=120,
                          check=False)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "--held-out" in lines[0] and "must be in (0, 1)" in lines[0], proc.stderr
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------- the plot
CURVES = {"held-out": [{"timesteps": 0, "robot": 0.1, "human": 0.2}, {"timesteps": 10, "robot": 0.5, "human": 0.6}]}


def test_the_plot_is_a_complete_png(tmp_path):
    path = tmp_path / "lba_curve.png"
    cli._plot_lba(CURVES, ["robot", "human"], path, selected=10)
    assert path.read_bytes().startswith(PNG_MAGIC) and path.stat().st_size > 1000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lba_curve.png"]  # no temporary file left


def test_a_plot_that_fails_midway_leaves_the_earlier_one_whole(tmp_path, monkeypatch):
    from matplotlib.figure import Figure

    path = tmp_path / "lba_curve.png"
    cli._plot_lba(CURVES, ["robot", "human"], path)
    earlier = path.read_bytes()

    def fails_midway(self, target, **kwargs):
        # what a full disk does to a write in place: some bytes, then the error
        if isinstance(target, (str, os.PathLike)):
            pathlib.Path(target).write_bytes(PNG_MAGIC)
        else:
            target.write(PNG_MAGIC)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", fails_midway)
    with pytest.raises(OSError):
        cli._plot_lba(CURVES, ["robot", "human"], path)
    assert path.read_bytes() == earlier
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lba_curve.png"]

    # the renaming write itself fails too: the earlier plot stays, no temporary file
    monkeypatch.undo()
    monkeypatch.setattr(os, "replace", lambda *a: (_ for _ in ()).throw(OSError(errno.EIO, "I/O error")))
    with pytest.raises(OSError):
        cli._plot_lba(CURVES, ["robot", "human"], path)
    assert path.read_bytes() == earlier and sorted(p.name for p in tmp_path.iterdir()) == ["lba_curve.png"]


# ---------------------------------------------------------------------- a model that cannot be written where asked
@pytest.fixture
def folders(tmp_path, monkeypatch):
    """An output folder, a working folder and a temporary folder, each its own."""
    made = {name: tmp_path / name for name in ("output", "work", "temp")}
    for folder in made.values():
        folder.mkdir()
    monkeypatch.chdir(made["work"])
    monkeypatch.setattr(tempfile, "tempdir", str(made["temp"]))
    return made


def _failing_in(*failing: pathlib.Path):
    """A fake trainer whose ``save`` fails with ENOSPC in the folders given and writes elsewhere."""

    class Trainer:
        num_timesteps = 7

        def __init__(self) -> None:
            self.saved: list[pathlib.Path] = []

        def save(self, path):
            path = pathlib.Path(path)
            if path.parent.resolve() in [f.resolve() for f in failing]:
                raise OSError(errno.ENOSPC, "No space left on device")
            path.write_bytes(b"model")
            self.saved.append(path)

    return Trainer()


@pytest.fixture
def demos_file(tmp_path):
    path = tmp_path / "demos.npz"
    path.write_bytes(b"checked only for existence before training")
    return path


@pytest.mark.parametrize("failing, lands_in", [(("output",), "work"), (("output", "work"), "temp")])
def test_a_model_that_cannot_be_written_goes_to_the_working_then_the_temporary_folder(
        failing, lands_in, folders, demos_file, capsys, monkeypatch):
    trainer = _failing_in(*(folders[name] for name in failing))
    monkeypatch.setattr(cli, "_train", lambda *args, **kwargs: trainer)
    with pytest.raises(SystemExit) as exit_info:
        main(["train", str(demos_file), "--output", str(folders["output"] / "model.zip")])
    assert exit_info.value.code == 1
    written = folders[lands_in].resolve() / "model.recovered.zip"
    assert trainer.saved == [written] and written.read_bytes() == b"model"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"saved to {str(written)!r}" in err and "No space left on device" in err


def test_a_model_no_folder_takes_is_reported_lost(folders, demos_file, capsys, monkeypatch):
    trainer = _failing_in(*folders.values())
    monkeypatch.setattr(cli, "_train", lambda *args, **kwargs: trainer)
    with pytest.raises(SystemExit) as exit_info:
        main(["train", str(demos_file), "--output", str(folders["output"] / "model.zip")])
    assert exit_info.value.code == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "it is lost" in err and str(folders["temp"].resolve()) in err
    assert trainer.saved == []


def test_an_interrupted_run_whose_folder_fails_saves_to_the_working_folder(folders, capsys):
    trainer = _failing_in(folders["output"])
    with pytest.raises(SystemExit) as exit_info:
        cli._save_interrupted(trainer, folders["output"] / "m.zip", "train")
    assert exit_info.value.code == cli.INTERRUPTED
    written = folders["work"].resolve() / "m.interrupted.recovered.zip"
    assert trainer.saved == [written]
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"saved to {str(written)!r}" in err


def test_a_real_model_lands_in_the_temporary_folder_when_the_others_are_full(folders, tmp_path, capsys, monkeypatch):
    """A real run: training, then ``DecAIRL.save`` through ``atomic_write``, which fails (a full disk) in the
    output and the working folder; the file in the temporary folder loads."""
    from sb3_decairl.algorithms import load_trainer
    from sb3_decairl.common import files
    from sb3_decairl.tasks import record_onion_demos

    demos = tmp_path / "demos.npz"
    record_onion_demos(n_pairs=200, seed=0).save(demos)
    real_write = files.atomic_write
    full = [folders["output"].resolve(), folders["work"].resolve()]

    def write(path, *args, **kwargs):
        if pathlib.Path(path).parent.resolve() in full:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(path, *args, **kwargs)

    monkeypatch.setattr(files, "atomic_write", write)
    with pytest.raises(SystemExit) as exit_info:
        main(["train", str(demos), "--timesteps", "256", "--n-envs", "2", "--no-progress",
              "--output", str(folders["output"] / "model.zip")])
    assert exit_info.value.code == 1
    written = folders["temp"].resolve() / "model.recovered.zip"
    assert f"saved to {str(written)!r}" in capsys.readouterr().err
    assert load_trainer(written).num_timesteps >= 256
    assert list(folders["output"].iterdir()) == [] and list(folders["work"].iterdir()) == []


def test_a_read_only_output_folder_sends_the_model_to_the_working_folder(folders, demos_file, capsys, monkeypatch):
    """chmod 0555 on the output folder after the checks (as if it became read-only during training); skipped where
    the permission bits do not stop writes (root)."""
    trainer = _failing_in()  # writes wherever the permissions let it

    def train_then_lock(*args, **kwargs):
        folders["output"].chmod(0o555)
        return trainer

    real_save = trainer.save

    def save(path):
        with open(pathlib.Path(path), "ab"):  # a real open, which the permission bits refuse
            pass
        real_save(path)

    trainer.save = save
    monkeypatch.setattr(cli, "_train", train_then_lock)
    try:
        folders["output"].chmod(0o555)
        if os.access(folders["output"], os.W_OK):
            pytest.skip("the permission bits do not stop this user's writes (root)")
        folders["output"].chmod(0o755)
        with pytest.raises(SystemExit) as exit_info:
            main(["train", str(demos_file), "--output", str(folders["output"] / "model.zip")])
    finally:
        folders["output"].chmod(0o755)
    assert exit_info.value.code == 1
    written = folders["work"].resolve() / "model.recovered.zip"
    assert written.read_bytes() == b"model" and f"saved to {str(written)!r}" in capsys.readouterr().err


# ---------------------------------------------------------------------- outputs resolved to their real path
class _Worked(Exception):
    """Raised by the stubbed recording: the command got past its checks."""


@pytest.fixture()
def stub_work(monkeypatch):
    """Recording and training stubbed: a command that passes its checks raises _Worked."""
    def stub(*args, **kwargs):
        raise _Worked

    monkeypatch.setattr("sb3_decairl.tasks.record_onion_demos", stub)  # the quickstart's recording
    monkeypatch.setattr("sb3_decairl.demos.JointDemos.record", stub)  # record's
    monkeypatch.setattr(cli, "_train", stub)


def _refused_line(argv, capsys) -> str:
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2, argv
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def _shm_folder(tmp_path) -> pathlib.Path:
    if not os.path.isdir("/dev/shm") or not os.access("/dev/shm", os.W_OK | os.X_OK):
        pytest.skip("no writable /dev/shm here")
    return pathlib.Path("/dev/shm") / f"sb3_decairl_test_{os.getpid()}_{tmp_path.name}"


@pytest.mark.parametrize("target", [
    "/dev/stdout", "//dev/stdout", "///dev/stdout", "//proc/self/fd/1", "/proc/self/fd/1", "/dev/fd/1", "/dev/null",
    "/dev/shm/../null", "{tmp}/link_to_stdout", "{tmp}/link_to_fd", "{tmp}/link_to_link", "{tmp}/dev_link/stdout",
    "{tmp}/shm_link_to_null",
])
def test_an_output_leading_into_dev_or_proc_is_refused_before_any_work(target, tmp_path, capsys, stub_work):
    # under pytest standard output is captured to a regular temporary file: os.path.realpath("/dev/stdout") is that
    # file, so only the steps on the way tell that these paths name a process's file
    (tmp_path / "link_to_stdout").symlink_to("/dev/stdout")
    (tmp_path / "link_to_fd").symlink_to("/proc/self/fd/1")
    (tmp_path / "link_to_link").symlink_to(tmp_path / "link_to_stdout")
    (tmp_path / "dev_link").symlink_to("/dev")
    if "shm_link" in target:
        shm = _shm_folder(tmp_path)
        shm.mkdir()
        (shm / "null").symlink_to("/dev/null")
        (tmp_path / "shm_link_to_null").symlink_to(shm / "null")
    try:
        err = _refused_line(["record", "--pairs", "50", "--output", target.format(tmp=tmp_path)], capsys)
    finally:
        if "shm_link" in target:
            (shm / "null").unlink()
            shm.rmdir()
    assert "names a device or a process's file" in err, err


@pytest.mark.parametrize("target", ["/dev", "//dev/x", "/proc/self/out", "/sys/out", "{tmp}/dev_link/out"])
def test_an_output_folder_leading_into_dev_proc_or_sys_is_refused(target, tmp_path, capsys, stub_work):
    (tmp_path / "dev_link").symlink_to("/dev")
    err = _refused_line(["quickstart", "--output-dir", target.format(tmp=tmp_path)], capsys)
    assert "names a device or a process's file" in err, err


def test_an_output_in_dev_shm_is_taken_and_written(tmp_path, stub_work):
    from sb3_decairl.common.files import atomic_write, system_path_on_the_way

    shm = _shm_folder(tmp_path)
    try:
        with pytest.raises(_Worked):
            main(["quickstart", "--output-dir", str(shm / "out")])  # checked, then the recording (stubbed) starts
        with pytest.raises(_Worked):
            main(["record", "--pairs", "50", "--output", str(shm / "demos.npz")])
        atomic_write(shm / "out" / "f.bin", b"data")
        assert (shm / "out" / "f.bin").read_bytes() == b"data"
        assert system_path_on_the_way("//dev/shm/x") is None and system_path_on_the_way("//dev/x") == "/dev/x"
    finally:
        for path in sorted(shm.rglob("*"), reverse=True):
            path.rmdir() if path.is_dir() else path.unlink()
        if shm.exists():
            shm.rmdir()


def test_atomic_write_refuses_the_same_paths(tmp_path):
    from sb3_decairl.common.files import atomic_write

    (tmp_path / "link").symlink_to("/dev/stdout")
    for target in ("//dev/stdout", "/proc/self/fd/1", tmp_path / "link"):
        with pytest.raises(ValueError, match="names a device or a process's file"):
            atomic_write(target, b"data")
    assert (tmp_path / "link").is_symlink() and os.readlink(tmp_path / "link") == "/dev/stdout"


def test_a_fifo_or_a_device_given_as_an_input_is_named_as_such(tmp_path, capsys, stub_work):
    fifo = tmp_path / "demos.npz"
    os.mkfifo(fifo)
    err = _refused_line(["train", str(fifo), "--output", str(tmp_path / "m.zip")], capsys)
    assert f"demonstrations {str(fifo)!r} is a FIFO, not a file" in err, err
    err = _refused_line(["evaluate", "/dev/null", "--json", str(tmp_path / "e.json")], capsys)
    assert "model '/dev/null' is a character device, not a file" in err, err
    (tmp_path / "model.zip").write_bytes(b"model")
    err = _refused_line(["evaluate", str(tmp_path / "model.zip"), "--demos", str(fifo), "--json",
                         str(tmp_path / "e.json")], capsys)
    assert "is a FIFO, not a file" in err and "does not exist" not in err, err


def test_a_fifo_output_says_what_it_is(tmp_path, capsys, stub_work):
    fifo = tmp_path / "out.npz"
    os.mkfifo(fifo)
    err = _refused_line(["record", "--pairs", "50", "--output", str(fifo)], capsys)
    assert "is not a regular file (it is a FIFO)" in err, err
    err = _refused_line(["quickstart", "--output-dir", str(fifo)], capsys)
    assert "exists and is not a directory (it is a FIFO)" in err, err
