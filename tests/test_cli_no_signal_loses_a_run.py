"""No signal loses a run: Ctrl-C (once or twice) and SIGTERM at any moment of a real command-line run leave the
result on disk (the requested file when its write completed, else ``<name>.interrupted.zip``), exit 130 (143 for
SIGTERM) with one line on stderr, and a signal during start-up exits the same way without a traceback.

Each run is the real ``python -m sb3_decairl.cli`` at a tiny budget; the runs of a test go side by side. A write is
made slow where a test needs to hit it (a ``sitecustomize`` that sleeps in the ``fsync`` of that file's temporary
file and leaves a marker), so that the signal lands while the file is being written."""

from __future__ import annotations

import os
import pathlib
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import pytest

import sb3_decairl
from sb3_decairl.algorithms import load_trainer
from sb3_decairl.common import signals
from sb3_decairl.demos import JointDemos
from sb3_decairl.tasks import record_onion_demos

ROOT = pathlib.Path(sb3_decairl.__file__).resolve().parent.parent
SLOW_WRITE_HOOK = '''
import os, time
_name = os.environ.get("SLOW_WRITE")
if _name:
    _fsync = os.fsync

    def fsync(fd):
        try:
            written = os.path.basename(os.readlink(f"/proc/self/fd/{fd}"))
        except OSError:
            written = ""
        if written.startswith("." + _name + ".") and written.endswith(".tmp"):
            open(os.environ["SLOW_WRITE_MARKER"], "w").close()
            time.sleep(float(os.environ["SLOW_WRITE_S"]))
        _fsync(fd)

    os.fsync = fsync

_interrupt_in = os.environ.get("INTERRUPT_IN_EXEC")
if _interrupt_in:  # "module:Class.method": its first call is Ctrl-C'd inside code run by exec of a string
    import importlib

    _module, _, _qualname = _interrupt_in.partition(":")
    _class_name, _, _method_name = _qualname.partition(".")
    _owner = getattr(importlib.import_module(_module), _class_name)
    _method = getattr(_owner, _method_name)

    def _interrupted_first(*args, **kwargs):
        if os.environ.pop("INTERRUPT_IN_EXEC", None) is not None:
            exec("import os, signal\\nos.kill(os.getpid(), signal.SIGINT)\\nfor _ in range(10 ** 8): pass")
        return _method(*args, **kwargs)

    setattr(_owner, _method_name, _interrupted_first)
'''


Moment = Callable[["Run"], bool]


def after(seconds: float) -> Moment:
    """This long after the run started."""
    return lambda run: time.monotonic() - run.started >= seconds


def printed(text: str, then_s: float = 0.0) -> Moment:
    """``then_s`` after the run printed ``text`` on stdout."""

    def moment(run: Run) -> bool:
        if run.seen.get(text) is None and text in run.out:
            run.seen[text] = time.monotonic()
        return run.seen.get(text) is not None and time.monotonic() - run.seen[text] >= then_s

    return moment


def exists(pattern: str) -> Moment:
    """Once a file matching ``pattern`` (a glob in the run's folder, ``.f.zip.*.tmp``) is there."""
    return lambda run: any(run.folder.glob(pattern))


def loading(then_s: float = 0.0) -> Moment:
    """``then_s`` after the process began to catch SIGTERM: the package's first line installed its start-up handlers
    and is loading (torch, Stable-Baselines3). Before that the interpreter itself starts (a few tens of milliseconds,
    longer on a loaded machine), and a signal then has Python's own effect: nothing of the package runs yet."""

    def moment(run: Run) -> bool:
        if run.seen.get("loading") is None:
            try:
                status = pathlib.Path(f"/proc/{run.proc.pid}/status").read_text()
            except OSError:
                return False
            caught = int(next(line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:")), 16)
            if caught >> (signal.SIGTERM - 1) & 1:
                run.seen["loading"] = time.monotonic()
        return run.seen.get("loading") is not None and time.monotonic() - run.seen["loading"] >= then_s

    return moment


def writing(run: Run) -> bool:
    """While the file of ``Run.slow_write`` is being written (its write is made slow)."""
    return run.marker.exists()


def writing_later(run: Run) -> bool:
    """While that file is being written, 0.3 s after the previous signal: two signals that reach a process busy in
    one C call (or waiting for a core) are handled in the order of their numbers, whatever order they came in."""
    return writing(run) and time.monotonic() - run.last_sent >= 0.3


@dataclass
class Run:
    """One command-line run, and the signals a test sends it, each at its moment, in turn."""

    folder: pathlib.Path
    args: list[str]
    schedule: list[tuple[int, Moment]] = field(default_factory=list)
    slow_write: str | None = None  # the name of a file whose write takes 1.5 s more (see SLOW_WRITE_HOOK)
    interrupt_in_exec: str | None = None  # "module:Class.method" whose first call is Ctrl-C'd inside exec'd code
    proc: subprocess.Popen | None = None
    returncode: int | None = None
    out: str = ""
    err: str = ""
    seen: dict[str, float] = field(default_factory=dict)
    last_sent: float = 0.0

    @property
    def signals(self) -> list[int]:
        return [signum for signum, _ in self.schedule]

    @property
    def marker(self) -> pathlib.Path:
        return self.folder / "writing.marker"

    def start(self, hooks: pathlib.Path) -> None:
        env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1",
               "PYTHONPATH": os.pathsep.join([str(hooks), str(ROOT), os.environ.get("PYTHONPATH", "")])}
        if self.interrupt_in_exec:
            env["INTERRUPT_IN_EXEC"] = self.interrupt_in_exec
        if self.slow_write:
            env.update(SLOW_WRITE=self.slow_write, SLOW_WRITE_MARKER=str(self.marker), SLOW_WRITE_S="1.5")
        # a shell without job control starts background jobs with SIGINT ignored (CI may run so): a terminal's
        # Ctrl-C reaches a process that has the default handler, so the child gets it back
        self.proc = subprocess.Popen([sys.executable, "-m", "sb3_decairl.cli", *self.args], cwd=self.folder, env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                     preexec_fn=lambda: [signal.signal(s, signal.SIG_DFL) for s in (signal.SIGINT, signal.SIGHUP)])
        self.started = time.monotonic()
        self._readers = [threading.Thread(target=self._read, args=(stream, name), daemon=True)
                         for stream, name in ((self.proc.stdout, "out"), (self.proc.stderr, "err"))]
        for reader in self._readers:
            reader.start()

    def _read(self, stream: Any, name: str) -> None:
        for line in stream:
            setattr(self, name, getattr(self, name) + line)

    def finish(self, deadline: float) -> None:
        try:
            self.proc.wait(timeout=max(1.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for reader in self._readers:
            reader.join(timeout=10)
        self.returncode = self.proc.returncode


def run_side_by_side(runs: list[Run], tmp_path: pathlib.Path, timeout_s: float = 240) -> None:
    """Start every run, send each its signals at their moments, wait for all."""
    hooks = tmp_path / "hooks"
    hooks.mkdir(exist_ok=True)
    (hooks / "sitecustomize.py").write_text(SLOW_WRITE_HOOK)
    for run in runs:
        run.start(hooks)
    todo = {id(run): list(run.schedule) for run in runs}
    deadline = time.monotonic() + timeout_s
    while any(todo.values()) and time.monotonic() < deadline:
        for run in runs:
            left = todo[id(run)]
            if not left:
                continue
            if run.proc.poll() is not None:
                left.clear()
            elif left[0][1](run):
                run.proc.send_signal(left.pop(0)[0])
                run.last_sent = time.monotonic()
        time.sleep(0.002)
    for run in runs:
        run.finish(deadline)


def lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


def assert_one_line(run: Run, *words: str) -> str:
    got = lines(run.err)
    assert len(got) == 1 and "Traceback" not in run.err, run.err[-3000:]
    assert all(word in got[0] for word in words), got[0]
    return got[0]


def files(folder: pathlib.Path) -> set[str]:
    return {p.name for p in folder.iterdir() if p.is_file() and p.name not in ("writing.marker", "d.npz")}


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> pathlib.Path:
    path = tmp_path_factory.mktemp("demos") / "d.npz"
    record_onion_demos(n_pairs=300, seed=0).save(path)
    return path


def _folder(tmp_path: pathlib.Path, name: str, demos: pathlib.Path | None = None) -> pathlib.Path:
    folder = tmp_path / name
    folder.mkdir()
    if demos is not None:
        (folder / "d.npz").write_bytes(demos.read_bytes())
    return folder


TRAIN = ["train", "d.npz", "--timesteps", "256", "--n-envs", "4", "--output", "f.zip", "--no-progress", "--verbose", "1"]
#: a budget no test reaches: training runs until a signal stops it
ENDLESS = ["--timesteps", "100000000"]
#: SB3's log table after a round: the trainer is training
TRAINING = "total_timesteps"
INT, TERM = signal.SIGINT, signal.SIGTERM


def test_a_signal_during_start_up_exits_with_one_line_and_no_traceback(tmp_path, demos):
    runs = [Run(_folder(tmp_path, f"{signum}-{delay}", demos), TRAIN, [(signum, loading(delay))])
            for signum in (INT, TERM) for delay in (0.0, 0.4)]
    run_side_by_side(runs, tmp_path)
    for run in runs:
        assert run.returncode == signals.exit_status(run.signals[0]), run.err[-3000:]
        assert_one_line(run, "sb3-decairl", "interrupted" if run.signals[0] == INT else "terminated (SIGTERM)")
        assert files(run.folder) == set()  # nothing trained, nothing written


def test_a_signal_during_the_final_write_keeps_the_requested_file(tmp_path, demos):
    cases = [[INT], [INT, INT], [TERM], [TERM, INT]]
    runs = [Run(_folder(tmp_path, "-".join(map(str, signums)), demos), TRAIN,
                [(signums[0], writing)] + [(s, writing_later) for s in signums[1:]], slow_write="f.zip")
            for signums in cases]
    run_side_by_side(runs, tmp_path)
    for run in runs:
        assert run.returncode == signals.exit_status(run.signals[0]), run.err[-3000:]
        line = assert_one_line(run, "saved the trained model to 'f.zip'")
        assert ("interrupted" if run.signals[0] == INT else "terminated (SIGTERM)") in line
        assert files(run.folder) == {"f.zip"}  # complete (no temporary file left), and no interrupted copy
        assert load_trainer(run.folder / "f.zip").num_timesteps >= 256


def test_a_signal_during_training_saves_the_model_so_far_and_a_second_one_waits_for_the_save(tmp_path, demos):
    """The first signal stops training, a second lands while the model so far is written (made slow)."""
    args = [*TRAIN, *ENDLESS]
    cases = {"int": [INT], "term": [TERM], "int-int": [INT, INT], "term-int": [TERM, INT], "hup": [signal.SIGHUP]}
    runs = [Run(_folder(tmp_path, name, demos), args, [(signums[0], printed(TRAINING))] +
                [(signum, writing) for signum in signums[1:]], slow_write="f.interrupted.zip")
            for name, signums in cases.items()]
    run_side_by_side(runs, tmp_path)
    for run in runs:
        assert run.returncode == signals.exit_status(run.signals[0]), run.err[-3000:]
        line = assert_one_line(run, "after", "steps; the model so far was saved to 'f.interrupted.zip'")
        assert line.startswith("sb3-decairl train: interrupted after" if run.signals[0] == INT else
                               f"sb3-decairl train: terminated ({signal.Signals(run.signals[0]).name}) after")
        assert files(run.folder) == {"f.interrupted.zip"}
        assert 0 < load_trainer(run.folder / "f.interrupted.zip").num_timesteps < 100_000_000


def test_a_signal_at_any_moment_of_a_run_loses_nothing(tmp_path, demos):
    """Signals at the moments of a whole run (start-up, the trainer made, training, the model's write, its end): the
    run either completed (exit 0, the model) or stopped with one line naming what it saved, which is on disk and
    complete; once training has logged its round, something is always saved."""
    moments = {
        "start-up": loading(0.1),
        "trainer made": printed("Using cpu device"),
        "trainer made + 0.3 s": printed("Using cpu device", 0.3),
        "round logged": printed(TRAINING),
        "round logged + 0.05 s": printed(TRAINING, 0.05),
        "writing": exists(".f.zip.*.tmp"),
        "written": exists("f.zip"),
        "done": printed("trained for"),
    }
    runs = [Run(_folder(tmp_path, f"run{i}", demos), TRAIN,
                [(signum, moment)] + ([(INT, after(0.0))] if i % 3 == 0 else []))
            for i, (moment, signum) in enumerate(zip(moments.values(), [INT, TERM] * 4))]
    run_side_by_side(runs, tmp_path)
    outcomes = {}
    for name, run in zip(moments, runs):
        left = files(run.folder)
        assert not any(file.endswith(".tmp") for file in left), left
        if run.returncode == 0:
            assert left == {"f.zip"} and lines(run.err) == [], run.err[-3000:]
            load_trainer(run.folder / "f.zip")
            outcomes[name] = "completed"
            continue
        # two signals that come while Python is in one long C call (loading torch) are handled in the order of
        # their numbers, whatever order they came in
        assert run.returncode in {signals.exit_status(s) for s in run.signals}, run.err[-3000:]
        line = assert_one_line(run)
        saved = {file for file in ("f.zip", "f.interrupted.zip") if f" to '{file}'" in line}
        assert left == saved, (line, left)
        for file in saved:
            assert load_trainer(run.folder / file).num_timesteps > 0
        if TRAINING in run.out:  # training had run a round: its work is on disk
            assert saved, line
        outcomes[name] = ", ".join(sorted(saved)) or "nothing"
    print(outcomes)
    assert outcomes["start-up"] == "nothing"
    assert outcomes["writing"] in ("f.zip", "completed")


@pytest.mark.parametrize("where", ["argparse:ArgumentParser.parse_args",
                                   "sb3_decairl.dec_ppo.dec_ppo:DecPPO.collect_rollouts"])
def test_a_ctrl_c_inside_code_run_by_exec_still_exits_130(tmp_path, demos, where):
    """CPython records a KeyboardInterrupt that left an ``exec`` of a string (dataclasses and named tuples build their
    methods so, as torch's lazy imports do while a trainer is made) as unhandled, and a ``python -m`` run then kills
    itself with SIGINT at exit whatever the status it exits with: the command line clears that record."""
    run = Run(_folder(tmp_path, "run", demos), TRAIN, interrupt_in_exec=where)
    run_side_by_side([run], tmp_path)
    assert run.returncode == 130, (run.returncode, run.err[-3000:])
    line = assert_one_line(run, "interrupted")
    assert not any(file.endswith(".tmp") for file in files(run.folder)), files(run.folder)
    saved = {file for file in ("f.zip", "f.interrupted.zip") if f" to '{file}'" in line}
    assert files(run.folder) == saved, (line, files(run.folder))


def test_record_keeps_its_demonstrations_through_a_signal(tmp_path):
    record = ["record", "--pairs", "400", "--output", "d.npz"]
    during_write = Run(_folder(tmp_path, "write"), record, [(INT, writing), (INT, writing)], slow_write="d.npz")
    # after the write the expert's evaluation runs: a signal then stops it, the demonstrations stay
    after_write = Run(_folder(tmp_path, "after"), record, [(TERM, exists("d.npz"))])
    run_side_by_side([during_write, after_write], tmp_path)
    assert during_write.returncode == 130, during_write.err[-3000:]
    assert_one_line(during_write, "sb3-decairl record: interrupted; saved the demonstrations to 'd.npz'")
    if after_write.returncode == 0:  # the run ended on its own before the signal came
        assert lines(after_write.err) == []
    else:
        assert after_write.returncode == 143, after_write.err[-3000:]
        assert_one_line(after_write, "sb3-decairl record: terminated (SIGTERM); saved the demonstrations to 'd.npz'")
    for run in (during_write, after_write):
        assert {p.name for p in run.folder.iterdir()} - {"writing.marker"} == {"d.npz"}
        assert len(JointDemos.load(run.folder / "d.npz")) >= 400


def test_quickstart_keeps_its_files_through_a_signal(tmp_path):
    quickstart = ["quickstart", "--pairs", "200", "--timesteps", "256", "--n-envs", "4", "--episodes", "2",
                  "--no-progress", "--verbose", "1", "--output-dir", "out"]
    endless = [*quickstart, *ENDLESS]
    runs = {
        "model written": Run(_folder(tmp_path, "write"), quickstart, [(INT, writing), (TERM, writing_later)],
                             slow_write="dec_airl_onion.zip"),
        "demonstrations written": Run(_folder(tmp_path, "demos"), endless, [(TERM, writing)],
                                      slow_write="onion_demos_train.npz"),
        "training": Run(_folder(tmp_path, "train"), endless, [(TERM, printed(TRAINING))]),
    }
    run_side_by_side(list(runs.values()), tmp_path)

    def made(run: Run) -> set[str]:
        return {p.name for p in (run.folder / "out").iterdir()}

    run = runs["model written"]
    assert run.returncode == 130, run.err[-3000:]
    assert_one_line(run, "sb3-decairl quickstart: interrupted; saved the demonstrations to 'out/onion_demos.npz' and "
                         "the trained model to 'out/dec_airl_onion.zip'")
    assert made(run) == {"onion_demos.npz", "onion_demos_train.npz", "dec_airl_onion.zip"}
    load_trainer(run.folder / "out" / "dec_airl_onion.zip")
    # SIGTERM while the training demonstrations are written: they are, then the run stops before training
    run = runs["demonstrations written"]
    assert run.returncode == 143, run.err[-3000:]
    assert_one_line(run, "sb3-decairl quickstart: terminated (SIGTERM); saved the demonstrations to")
    assert made(run) == {"onion_demos.npz", "onion_demos_train.npz"}
    assert len(JointDemos.load(run.folder / "out" / "onion_demos_train.npz")) > 0
    run = runs["training"]
    assert run.returncode == 143, run.err[-3000:]
    assert_one_line(run, "sb3-decairl quickstart: terminated (SIGTERM) after", "dec_airl_onion.interrupted.zip")
    assert 0 < load_trainer(run.folder / "out" / "dec_airl_onion.interrupted.zip").num_timesteps < 100_000_000


@pytest.mark.parametrize(("argv", "expected"), [
    (["python", "/venv/bin/sb3-decairl", "train", "d.npz"], True),
    (["python", "-m", "sb3_decairl.cli", "train"], True),
    (["python", "-X", "dev", "-msb3_decairl.cli"], True),
    (["python", "-m", "pytest", "tests"], False),
    (["python", "-c", "from multiprocessing.spawn import spawn_main; spawn_main()"], False),
    (["/venv/bin/pytest", "tests"], False),
])
def test_only_the_command_line_gets_the_start_up_handlers(argv, expected):
    assert signals.started_as_command_line(argv) is expected


def test_main_in_process_gives_the_handlers_back(tmp_path, capsys):
    from sb3_decairl.cli import main

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with pytest.raises(SystemExit):
        main(["train", str(tmp_path / "missing.npz")])
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
