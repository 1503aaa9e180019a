"""Every save is atomic: a save killed at a random point, or failing mid-write, leaves the previous file intact.

Kill test: the objects are built once in this process; for each kind of file a forked child saves onto the same
target in a loop and is sent ``SIGKILL`` after a seeded random delay, several times. After every kill the target
must be the previous file byte for byte or a new complete file that loads to the same content; a ``kill -9``
runs no cleanup, so at most one ``.<name>.<random>.tmp`` may be left beside it (documented in
:mod:`sb3_decairl.common.files`), and nothing else.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import pathlib
import signal
import sys
import time

import numpy as np
import pytest
import torch as th

from sb3_decairl.common import files
from sb3_decairl.demos import JointDemos
from sb3_decairl.common.files import atomic_write, temp_prefix, write_json
from sb3_decairl.dec_airl import DecAIRL
from sb3_decairl.dec_ppo import DecPPO
from sb3_decairl.dec_ppo.policies import LocalPolicy
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
from sb3_decairl.tasks import record_onion_demos

KILLS_PER_KIND = 4
SMALL_NET = {"net_arch": {"pi": [256, 256], "vf": [256, 256]}}


def _demos_equal(a: JointDemos, b: JointDemos) -> bool:
    return a == b


def _same_rows(a: JointDemos, b: JointDemos) -> bool:
    return np.array_equal(a.obs, b.obs) and np.array_equal(a.acts, b.acts) and np.array_equal(a.episode_index, b.episode_index)


def _state_equal(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(th.equal(a[k], b[k]) for k in a)


@pytest.fixture(scope="module")
def objects():
    """One of each kind of saved object, large enough that a save takes a noticeable time."""
    th.set_num_threads(1)
    demos = record_onion_demos(n_pairs=6000, seed=0)
    small = demos.split_episodes(0.9, seed=0)[1]
    trainer = DecAIRL(OnionSortingVecEnv(2, seed=0), small, seed=0, n_steps=16, batch_size=32,
                      policy_kwargs=SMALL_NET, reward_hid_sizes=(256, 256))
    ppo = DecPPO("DecMlpPolicy", OnionSortingVecEnv(2, seed=0), n_steps=16, batch_size=32, policy_kwargs=SMALL_NET)
    local = trainer.agent_policy("robot")
    results = {"rows": [{"step": i, "value": float(i) / 7} for i in range(20000)]}
    obs = small.obs[:64]
    return {
        "npz": (lambda p: demos.save(p), lambda p: _demos_equal(JointDemos.load(p), demos)),
        "csv": (lambda p: demos.to_agent_csv(p), lambda p: _same_rows(JointDemos.from_agent_csv(demos.agent_layout, p), demos)),
        "json": (lambda p: write_json(p, results), lambda p: json.loads(pathlib.Path(p).read_text()) == results),
        "dec_ppo": (lambda p: ppo.save(p), lambda p: _state_equal(DecPPO.load(p).policy.state_dict(), ppo.policy.state_dict())),
        "local_policy": (lambda p: local.save(p), lambda p: _state_equal(LocalPolicy.load(p).state_dict(), local.state_dict())),
        "onnx": (lambda p: local.export_onnx(p), lambda p: _onnx_loads(p)),
        "dec_airl": (lambda p: trainer.save(p),
                     lambda p: np.array_equal(DecAIRL.load(p).reward(obs, small.acts[:64]), trainer.reward(obs, small.acts[:64]))),
    }


def _onnx_loads(path: str) -> bool:
    onnx = pytest.importorskip("onnx")
    onnx.checker.check_model(onnx.load(path))
    return True


SUFFIX = {"npz": ".npz", "csv": ".csv", "json": ".json", "dec_ppo": ".zip", "local_policy": ".pt", "onnx": ".onnx",
          "dec_airl": ".zip"}


def _save_forever(save, path: str, started) -> None:
    th.set_num_threads(1)
    started.set()
    while True:
        save(path)


def _leftovers(folder: pathlib.Path, target: pathlib.Path) -> list[pathlib.Path]:
    return [p for p in folder.iterdir() if p != target]


@pytest.mark.skipif(sys.platform == "win32" or "fork" not in multiprocessing.get_all_start_methods(),
                    reason="needs fork and SIGKILL")
@pytest.mark.parametrize("kind", sorted(SUFFIX))
def test_save_killed_at_random_points_leaves_a_complete_file(kind, objects, tmp_path):
    save, check = objects[kind]
    target = tmp_path / f"model{SUFFIX[kind]}"
    save(str(target))
    previous = target.read_bytes()
    assert check(str(target))
    rng = np.random.default_rng(sorted(SUFFIX).index(kind))
    context = multiprocessing.get_context("fork")
    for _ in range(KILLS_PER_KIND):
        started = context.Event()
        child = context.Process(target=_save_forever, args=(save, str(target), started), daemon=True)
        child.start()
        assert started.wait(30)
        time.sleep(float(rng.uniform(0.0, 0.4)))
        os.kill(child.pid, signal.SIGKILL)
        child.join(10)
        assert child.exitcode == -signal.SIGKILL
        current = target.read_bytes()
        assert current == previous or check(str(target)), kind
        leftovers = _leftovers(tmp_path, target)
        assert len(leftovers) <= 1, leftovers
        for leftover in leftovers:
            assert leftover.name.startswith(temp_prefix(target)) and leftover.name.endswith(".tmp"), leftover
            leftover.unlink()
        previous = current
    assert check(str(target))


# ---------------------------------------------------------------------- failures inside the process
class Boom(Exception):
    pass


@pytest.mark.parametrize("failure", [Boom, KeyboardInterrupt])
@pytest.mark.parametrize("kind", sorted(SUFFIX))
def test_failure_mid_write_keeps_the_previous_file_and_no_temp(kind, failure, objects, tmp_path, monkeypatch):
    save, check = objects[kind]
    target = tmp_path / f"model{SUFFIX[kind]}"
    save(str(target))
    previous = target.read_bytes()
    real_fsync = os.fsync
    calls = []

    def failing_fsync(fd: int) -> None:
        calls.append(fd)
        raise failure("disk went away")

    monkeypatch.setattr(files.os, "fsync", failing_fsync)
    with pytest.raises(failure):
        save(str(target))
    monkeypatch.setattr(files.os, "fsync", real_fsync)
    assert calls, "the save did not go through atomic_write"
    assert target.read_bytes() == previous
    assert _leftovers(tmp_path, target) == []
    assert check(str(target))


def test_a_writer_failing_half_way_leaves_nothing(tmp_path):
    target = tmp_path / "data.bin"
    target.write_bytes(b"previous")

    def half(f) -> None:
        f.write(b"x" * 1000)
        raise OSError("no space left on device")

    with pytest.raises(OSError, match="no space"):
        atomic_write(target, half)
    assert target.read_bytes() == b"previous"
    assert list(tmp_path.iterdir()) == [target]
    atomic_write(target, b"new")
    assert target.read_bytes() == b"new" and list(tmp_path.iterdir()) == [target]


def test_a_directory_is_not_overwritten(tmp_path):
    with pytest.raises(IsADirectoryError, match="directory"):
        atomic_write(tmp_path, b"x")
    assert list(tmp_path.iterdir()) == []


def test_a_save_through_a_symlink_replaces_the_file_it_names_and_keeps_its_permissions(tmp_path):
    from sb3_decairl.common.files import atomic_write

    real = tmp_path / "real.bin"
    real.write_bytes(b"old")
    os.chmod(real, 0o600)
    link = tmp_path / "link.bin"
    link.symlink_to(real)
    atomic_write(link, b"new")
    assert link.is_symlink() and real.read_bytes() == b"new"
    assert (real.stat().st_mode & 0o777) == 0o600
    fresh = tmp_path / "fresh.bin"
    atomic_write(fresh, b"x")
    umask = os.umask(0)
    os.umask(umask)
    assert (fresh.stat().st_mode & 0o777) == 0o666 & ~umask


def test_special_files_are_refused_never_replaced(tmp_path, capsys):
    import os
    import stat

    from sb3_decairl.cli import main
    from sb3_decairl.common.files import atomic_write

    fifo = tmp_path / "out.npz"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="not a regular file"):
        atomic_write(fifo, b"data")
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still the FIFO
    with pytest.raises(SystemExit) as info:
        main(["record", "--pairs", "50", "--output", str(fifo)])
    assert info.value.code == 2 and "not a regular file" in capsys.readouterr().err
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_dev_stdout_is_refused_so_a_redirected_log_is_never_replaced(tmp_path, capsys):
    from sb3_decairl.cli import main
    from sb3_decairl.common.files import atomic_write

    with pytest.raises(ValueError, match="device or a process's file"):
        atomic_write("/dev/stdout", b"data")
    with pytest.raises(SystemExit) as info:
        main(["record", "--pairs", "50", "--output", "/dev/stdout"])
    assert info.value.code == 2 and "device" in capsys.readouterr().err
