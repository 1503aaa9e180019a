"""The command line never loses a run: Ctrl-C during training saves the model so far and exits 130 with one line;
sizes have upper bounds that say why; names too long for the filesystem are refused before any work."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from sb3_decairl.algorithms import load_trainer
from sb3_decairl.cli import main
from sb3_decairl.tasks import record_onion_demos


@pytest.mark.parametrize(("argv", "match"), [
    (["train", "d.npz", "--timesteps", "100000000000000000000"], "1e9 env steps take weeks"),
    (["train", "d.npz", "--n-envs", "1000000000"], "do not fit in memory"),
    (["record", "--pairs", "1000000000000"], "gigabytes of demonstrations"),
    (["evaluate", "m.zip", "--seed", str(2**40)], "numpy's seed range"),
])
def test_sizes_have_upper_bounds_that_say_why(argv, match, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2 and match in capsys.readouterr().err


def test_a_name_too_long_for_the_filesystem_is_refused_before_work(tmp_path, capsys):
    record_onion_demos(n_pairs=200, seed=0).save(tmp_path / "d.npz")
    for length in (246, 250, 255):
        with pytest.raises(SystemExit) as info:
            main(["train", str(tmp_path / "d.npz"), "--output", str(tmp_path / ("m" * (length - 4) + ".zip")),
                  "--timesteps", "64", "--no-progress"])
        assert info.value.code == 2 and "bytes long" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.npz"]  # nothing was trained or written


def test_ctrl_c_during_training_saves_the_model_and_exits_130(tmp_path):
    record_onion_demos(n_pairs=300, seed=0).save(tmp_path / "d.npz")
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
    # a shell without job control starts background jobs with SIGINT ignored (CI may run so): a terminal's Ctrl-C
    # reaches a process that has the default handler, so the child gets it back
    proc = subprocess.Popen([sys.executable, "-m", "sb3_decairl.cli", "train", str(tmp_path / "d.npz"), "--output",
                             str(tmp_path / "m.zip"), "--timesteps", "100000000", "--n-envs", "4", "--no-progress",
                             "--verbose", "1"],
                            cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    for line in proc.stdout:  # SB3's logger table after the first rounds: the trainer is training
        if "total_timesteps" in line:
            break
    time.sleep(1)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-2000:]
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "interrupted after" in lines[0] and "Traceback" not in err
    saved = tmp_path / "m.interrupted.zip"
    trainer = load_trainer(saved)
    assert 0 < trainer.num_timesteps < 100_000_000
