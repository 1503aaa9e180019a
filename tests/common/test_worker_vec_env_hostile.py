"""WorkerVecEnv against envs and arguments a stranger would give it: an observation of the wrong shape (in one worker
or in all), an env that hangs in close() or raises there, factories that cannot be pickled, a garbage start method,
worker counts out of range, calls after close, step_wait without step_async. Each is a clear error naming the worker
and the env, or a warning, and none leaves a worker process behind or hangs."""

from __future__ import annotations

import functools
import multiprocessing as mp
import threading
import time
import warnings

import gymnasium as gym
import numpy as np
import pytest
from time_limits import Hang, time_limit
from gymnasium import spaces

import sb3_decairl.common.worker_vec_env as worker_vec_env
from sb3_decairl.common.worker_vec_env import EnvWorkerError, WorkerVecEnv



class OddEnv(gym.Env):
    """Observations of ``shape`` (the space says (2,)); ``hang_close`` / ``raise_close``: close() sleeps / raises;
    ``space_shape``: declare another observation space."""

    action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self, shape=(2,), hang_close=False, raise_close=False, space_shape=(2,)) -> None:
        self.observation_space = spaces.Box(-1e6, 1e6, space_shape, np.float32)
        self.shape, self.hang_close, self.raise_close = shape, hang_close, raise_close

    def reset(self, *, seed=None, options=None):
        return np.zeros(self.shape, np.float32), {}

    def step(self, action):
        return np.zeros(self.shape, np.float32), 0.0, False, False, {}

    def close(self):
        if self.hang_close:
            time.sleep(1000)
        if self.raise_close:
            raise OSError("the simulator's socket is gone")


def _fns(*kwargs):
    return [functools.partial(OddEnv, **k) for k in kwargs]


def _no_workers_left():
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        if not [p for p in mp.active_children() if p.name.startswith("env-worker")]:
            return True
        time.sleep(0.1)
    return False


def _actions(n):
    return np.zeros((n, 1), np.float32)


@pytest.mark.parametrize("shapes, n_workers", [(((3,), (2,)), 2), (((3,), (3,)), 2), (((2,), (3,)), 1)])
def test_an_observation_of_the_wrong_shape_names_the_env_and_both_shapes(shapes, n_workers):
    """Before: numpy's concatenate message in the parent, or, when every env was wrong, observations of shape (2, 3)
    for a space of (2,) accepted."""
    with time_limit(30):
        env = WorkerVecEnv(_fns(*({"shape": s} for s in shapes)), n_workers=n_workers, start_method="fork")
        bad = next(i for i, s in enumerate(shapes) if s != (2,))
        try:
            with pytest.raises(EnvWorkerError, match=rf"in reset\(\) of env {bad}: the env returned an observation of "
                                                     r"shape \(3,\), its observation space .* has shape \(2,\)"):
                env.reset()
        finally:
            env.close()
    assert _no_workers_left()


def test_a_wrong_shape_after_an_automatic_reset_or_a_step_is_refused_too():
    class ShortAfterReset(OddEnv):
        def step(self, action):
            return np.zeros(5, np.float32), 0.0, False, False, {}

    with time_limit(30):
        env = WorkerVecEnv([OddEnv, ShortAfterReset], n_workers=2, start_method="fork")
        try:
            env.reset()
            with pytest.raises(EnvWorkerError, match=r"in step\(\) of env 1: the env returned an observation of shape \(5,\)"):
                env.step(_actions(2))
        finally:
            env.close()


def test_workers_whose_envs_have_other_spaces_are_refused():
    with time_limit(30):
        with pytest.raises(ValueError, match=r"env worker 1 \(env 1\) has the spaces Box\(.*\(3,\).*the envs of one VecEnv "
                                             "share their spaces"):
            WorkerVecEnv(_fns({}, {"shape": (3,), "space_shape": (3,)}), n_workers=2, start_method="fork")
    assert _no_workers_left()


def test_an_env_that_raises_in_close_is_a_warning_and_one_that_hangs_there_is_killed(monkeypatch):
    monkeypatch.setattr(worker_vec_env, "CLOSE_TIMEOUT", 1.0)
    with time_limit(30):
        env = WorkerVecEnv(_fns({"raise_close": True}, {}), n_workers=2, start_method="fork")
        with pytest.warns(RuntimeWarning, match=r"env worker 0 \(env 0\) raised OSError in close\(\) of env 0"):
            env.close()
        env = WorkerVecEnv(_fns({"hang_close": True}, {}), n_workers=2, start_method="fork")
        started = time.monotonic()
        env.close()
        assert time.monotonic() - started < 10
    assert not any(p.is_alive() for p in env.processes)


def test_every_call_after_close_says_the_vec_env_is_closed():
    """Before: "ended with exit code 0 ... a crash of native code, a kill, or the machine's memory"."""
    env = WorkerVecEnv(_fns({}, {}), n_workers=2, start_method="fork")
    env.reset()
    env.close()
    env.close()  # twice is fine
    for call, pattern in ((lambda: env.step(_actions(2)), r"step\(\)"), (env.reset, r"reset\(\)"),
                          (lambda: env.get_attr("shape"), r"get_attr\('shape'\)"),
                          (lambda: env.env_method("close"), r"env_method\('close'\)")):
        with time_limit(10), pytest.raises(EnvWorkerError, match=rf"the WorkerVecEnv is closed .*; {pattern} cannot run"):
            call()


def test_step_wait_without_step_async_is_a_clear_error():
    env = WorkerVecEnv(_fns({}), n_workers=1, start_method="fork")
    try:
        with pytest.raises(RuntimeError, match=r"step_wait\(\) without step_async\(\)"):
            env.step_wait()
    finally:
        env.close()


@pytest.mark.parametrize("bad_position", [0, 1])
def test_factories_that_cannot_be_pickled_are_named_and_no_worker_is_left_behind(bad_position, monkeypatch):
    """Before: ``TypeError: cannot pickle '_thread.lock' object``, and the workers started before it kept running."""
    monkeypatch.setattr(worker_vec_env, "CLOSE_TIMEOUT", 1.0)  # a spawned worker still starting is killed
    lock = threading.Lock()

    def unpicklable():
        assert lock is not None
        return OddEnv()

    fns = [OddEnv, OddEnv]
    fns[bad_position] = unpicklable
    with time_limit(30), pytest.raises(TypeError, match=rf"the env factories of env {bad_position} cannot be sent to "
                                                        rf"worker {bad_position} \(start_method 'spawn'.*cannot pickle"):
        WorkerVecEnv(fns, n_workers=2, start_method="spawn")
    assert _no_workers_left()


@pytest.mark.parametrize("start_method", ["garbage", 5, ""])
def test_a_start_method_that_does_not_exist_names_the_choices(start_method):
    with pytest.raises(ValueError, match=r"start_method must be one of \[.*'spawn'.*\] \(or None\), got"):
        WorkerVecEnv(_fns({}), start_method=start_method)


@pytest.mark.parametrize("n_workers", [0, -1, 2.5, "2", True])
def test_a_worker_count_out_of_range_is_refused(n_workers):
    with pytest.raises(ValueError, match="n_workers must be an integer >= 1"):
        WorkerVecEnv(_fns({}, {}), n_workers=n_workers, start_method="fork")


def test_more_workers_than_envs_start_one_per_env():
    env = WorkerVecEnv(_fns({}, {}), n_workers=5, start_method="fork")
    try:
        assert env.n_workers == 2 and env.reset().shape == (2, 2)
    finally:
        env.close()


def test_a_factory_that_raises_or_returns_no_env_names_the_env_and_leaves_no_worker():
    with time_limit(30):
        with pytest.raises(EnvWorkerError, match=r"env worker 1 \(env 1\) raised TypeError in the env's constructor of env 1"):
            WorkerVecEnv([OddEnv, 5], n_workers=2, start_method="fork")
        with pytest.raises(EnvWorkerError, match=r"env worker 1 \(env 1\) raised .* in the env's constructor of env 1"):
            WorkerVecEnv([OddEnv, lambda: 5], n_workers=2, start_method="fork")
    assert _no_workers_left()


def test_a_hanging_step_interrupted_by_the_user_still_closes(monkeypatch):
    """A step that never returns is the env's (a DummyVecEnv hangs as long); Ctrl-C leaves a VecEnv close can end."""

    class Stuck(OddEnv):
        def step(self, action):
            time.sleep(1000)

    monkeypatch.setattr(worker_vec_env, "CLOSE_TIMEOUT", 1.0)
    env = WorkerVecEnv([Stuck, OddEnv], n_workers=2, start_method="fork")
    env.reset()
    with pytest.raises(Hang), time_limit(1.5):
        env.step(_actions(2))
    with time_limit(15):
        env.close()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert not any(p.is_alive() for p in env.processes)


@pytest.mark.parametrize("stuck_in", ["step", "reset"])
def test_a_worker_that_does_not_answer_within_timeout_s_is_stopped_and_named(stuck_in):
    class Stuck(OddEnv):
        calls = 0

        def step(self, action):
            time.sleep(1000)

        def reset(self, *, seed=None, options=None):
            Stuck.calls += 1
            if stuck_in == "reset" and Stuck.calls > 1:  # the first reset (at the start) answers
                time.sleep(1000)
            return super().reset(seed=seed, options=options)

    env = WorkerVecEnv([OddEnv, Stuck], n_workers=2, start_method="fork", timeout_s=0.5)
    with time_limit(10):
        if stuck_in == "reset":
            env.reset()
            with pytest.raises(EnvWorkerError, match=r"env worker 1 \(env 1\) did not answer reset\(\) within "
                                                     r"timeout_s=0.5 s and was stopped"):
                env.reset()
        else:
            env.reset()
            with pytest.raises(EnvWorkerError, match=r"env worker 1 \(env 1\) did not answer .* within timeout_s=0.5 s"):
                env.step(_actions(2))
    assert not env.processes[1].is_alive()
    with time_limit(15):
        env.close()
    assert _no_workers_left()


@pytest.mark.parametrize("timeout_s", [0, -1.0, float("nan"), float("inf"), True, "10"])
def test_a_timeout_that_is_not_a_positive_number_of_seconds_is_refused(timeout_s):
    with pytest.raises(ValueError, match="timeout_s must be a finite number of seconds > 0"):
        WorkerVecEnv(_fns({}), n_workers=1, start_method="fork", timeout_s=timeout_s)
    assert _no_workers_left()


def test_a_generous_timeout_changes_nothing():
    env = WorkerVecEnv(_fns({}, {}), n_workers=2, start_method="fork", timeout_s=30)
    env.reset()
    obs, rewards, dones, infos = env.step(_actions(2))
    assert obs.shape == (2, 2) and len(infos) == 2
    env.close()
