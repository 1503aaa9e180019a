"""WorkerVecEnv: envs spread over worker processes give the transitions of one process, whatever the number of
workers; the trainers reach the envs' attributes, methods, masks and rules through the workers; an exception in a
worker is a clear error in the parent, and closing ends every worker."""

from __future__ import annotations

import os
import signal
import time
from contextlib import contextmanager

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_decairl import DecAIRL, DecPPO
from sb3_decairl.common.env_checks import FaultyEnvError
from sb3_decairl.common.env_rules import ActionMaskRule
from sb3_decairl.common.joint_env import agent_layout_of, as_vec_env, env_rule, make_joint_vec_env
from sb3_decairl.common.worker_vec_env import EnvWorkerError, WorkerVecEnv, split_envs

ONION = "sb3_decairl/OnionSorting-v0"


@contextmanager
def time_limit(seconds: int):
    """Fail instead of hanging (a worker that never answers, a close that never returns)."""

    def fail(*_):
        raise TimeoutError(f"took more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, fail)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


class CountingEnv(gym.Env):
    """A small env: its observation counts its steps from a seeded start; ``raise_at`` makes ``step`` raise at that
    step (``crash_at``: the process dies there), ``short_at`` returns an observation of the wrong shape there."""

    observation_space = spaces.Box(-1e6, 1e6, (2,), np.float32)
    action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)

    def __init__(self, raise_at: int | None = None, crash_at: int | None = None, short_at: int | None = None,
                 raise_in_init: bool = False, raise_in_reset: bool = False, episode: int = 4) -> None:
        if raise_in_init:
            raise KeyError("no such scene")
        self.raise_in_reset = raise_in_reset
        self.raise_at, self.crash_at, self.short_at, self.episode = raise_at, crash_at, short_at, episode
        self.steps, self.t, self.start = 0, 0, 0.0
        self.render_mode = None

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if self.raise_in_reset:
            raise OSError("the scene file is gone")
        self.t = 0
        self.start = float(self.np_random.uniform())
        return np.array([self.start, 0.0], np.float32), {"start": self.start}

    def step(self, action):
        self.steps += 1
        self.t += 1
        if self.steps == self.raise_at:
            raise ValueError(f"the scene broke at step {self.steps}")
        if self.steps == self.crash_at:
            os._exit(3)
        obs = np.array([self.start, self.t + float(action[0])], np.float32)
        if self.steps == self.short_at:
            obs = obs[:1]
        return obs, float(self.t), self.t >= self.episode, False, {"t": self.t}

    def double(self, x):
        return 2 * x


def counting_vec_env(n_envs=4, n_workers=2, **bad_env):
    """``n_envs`` counting envs; env 3 (the second worker's second env of 4) with ``bad_env``'s faults. Started with
    ``fork`` (the test module need not be imported again in the workers); the other tests use the default start."""
    fns = [(lambda i=i: Monitor(CountingEnv(**(bad_env if i == 3 else {})))) for i in range(n_envs)]
    venv = WorkerVecEnv(fns, n_workers=n_workers, start_method="fork")
    venv.seed(7)
    return venv


def assert_all_ended(venv):
    for process in venv.processes:
        assert not process.is_alive()


def test_envs_are_split_in_contiguous_blocks():
    assert split_envs(8, 2) == [range(0, 4), range(4, 8)]
    assert split_envs(5, 2) == [range(0, 3), range(3, 5)]
    assert split_envs(3, 3) == [range(0, 1), range(1, 2), range(2, 3)]


def rollout(venv, n_steps=40, seed=0):
    rng = np.random.default_rng(seed)
    n = venv.num_envs
    frames = [(venv.reset(), None, None, None)]
    for _ in range(n_steps):
        actions = np.stack([rng.integers(0, 6, size=2) for _ in range(n)])
        obs, rewards, dones, infos = venv.step(actions)
        terminal = [info.get("terminal_observation") for info in infos]
        frames.append((obs, rewards, dones, terminal))
    venv.close()
    return frames


def test_one_or_two_workers_give_the_transitions_of_one_process():
    with time_limit(120):
        runs = [rollout(make_joint_vec_env(ONION, n_envs=5, seed=3, vec_env_cls="dummy"))]
        for n_workers in (1, 2):
            venv = make_joint_vec_env(ONION, n_envs=5, seed=3, vec_env_cls="subproc", n_workers=n_workers)
            assert isinstance(venv, WorkerVecEnv) and venv.n_workers == n_workers
            runs.append(rollout(venv))
    reference = runs[0]
    assert sum(int(frame[2].sum()) for frame in reference[1:]) > 0, "episodes end in the rollout (automatic resets)"
    for run in runs[1:]:
        np.testing.assert_array_equal(run[0][0], reference[0][0])
        for (obs, rewards, dones, terminal), (obs0, rewards0, dones0, terminal0) in zip(run[1:], reference[1:]):
            np.testing.assert_array_equal(obs, obs0)
            assert rewards.dtype == rewards0.dtype and dones.dtype == dones0.dtype
            np.testing.assert_array_equal(rewards, rewards0)
            np.testing.assert_array_equal(dones, dones0)
            for a, b in zip(terminal, terminal0):
                assert (a is None) == (b is None)
                if a is not None:
                    np.testing.assert_array_equal(a, b)


def test_attributes_methods_masks_and_rules_come_through_the_workers():
    with time_limit(60):
        venv = make_joint_vec_env(ONION, n_envs=5, seed=0, vec_env_cls="subproc", n_workers=2)
        try:
            dummy = make_joint_vec_env(ONION, n_envs=5, seed=0, vec_env_cls="dummy")
            venv.reset(), dummy.reset()
            assert agent_layout_of(venv) == agent_layout_of(dummy)
            assert venv.has_attr("action_masks") and not venv.has_attr("no_such_attribute")
            np.testing.assert_array_equal(np.stack(venv.env_method("action_masks")),
                                          np.stack(dummy.env_method("action_masks")))
            # indices across both workers, in the order asked
            venv.set_attr("tag", "x", indices=[4, 0])
            assert venv.get_attr("tag", indices=[4, 0]) == ["x", "x"]
            with pytest.raises(AttributeError, match="tag"):
                venv.get_attr("tag", indices=[1])
            assert venv.env_is_wrapped(Monitor) == [True] * 5
            rule = env_rule(venv, ActionMaskRule)
            obs = venv.reset()
            np.testing.assert_array_equal(rule(obs), np.stack(venv.env_method("action_masks")))
        finally:
            venv.close()
            dummy.close()
        assert_all_ended(venv)


def test_dec_airl_learns_the_same_in_one_process_and_in_two_workers(onion_demos):
    demos = onion_demos(256)
    settings = dict(n_envs=4, n_steps=16, batch_size=32, n_epochs=1, demo_batch_size=32, seed=5)
    params = []
    with time_limit(180):
        for vec_env in ({"vec_env": "dummy"}, {"vec_env": "subproc", "n_workers": 2}):
            trainer = DecAIRL(ONION, demos, **settings, **vec_env)
            assert isinstance(trainer.env.unwrapped, WorkerVecEnv) == (vec_env["vec_env"] == "subproc")
            trainer.learn(128)
            params.append([p.detach().clone() for p in trainer.gen_algo.policy.parameters()]
                          + [p.detach().clone() for p in trainer.reward_net.parameters()])
            trainer.env.close()
    for a, b in zip(*params):
        np.testing.assert_array_equal(a.numpy(), b.numpy())


def test_an_exception_in_a_worker_names_the_worker_env_call_and_type_and_closing_ends_the_workers():
    with time_limit(60):
        venv = counting_vec_env(raise_at=3)
        venv.reset()
        venv.step(np.zeros((4, 1), np.float32))
        venv.step(np.zeros((4, 1), np.float32))
        with pytest.raises(EnvWorkerError, match=r"env worker 1 \(envs 2-3\) raised ValueError in step\(\) of env 3: "
                                                 r"the scene broke at step 3") as caught:
            venv.step(np.zeros((4, 1), np.float32))
        error = caught.value
        assert isinstance(error, RuntimeError) and error.worker == 1 and error.env_index == 3
        assert error.call == "step()" and error.exc_type == "ValueError"
        assert isinstance(error.__cause__, ValueError)
        assert "the worker's traceback" in str(error) and "in step" in error.worker_traceback
        # the workers still answer (the other worker's step was read, the pipes are in step)
        assert venv.env_method("double", 21, indices=[0, 3]) == [42, 42]
        venv.close()
    assert_all_ended(venv)


def test_errors_of_reset_of_env_method_and_of_the_constructor():
    with time_limit(60):
        venv = counting_vec_env()
        venv.reset()
        with pytest.raises(EnvWorkerError, match=r"raised TypeError in env_method\('double'\) of env 1"):
            venv.env_method("double", indices=[1])
        venv.close()
        assert_all_ended(venv)
        venv = counting_vec_env(raise_in_reset=True)
        with pytest.raises(EnvWorkerError, match=r"env worker 1 \(envs 2-3\) raised OSError in reset\(\) of env 3: "
                                                 r"the scene file is gone"):
            venv.reset()
        venv.close()
        assert_all_ended(venv)
        fns = [(lambda i=i: CountingEnv(raise_in_init=i == 2)) for i in range(3)]
        with pytest.raises(EnvWorkerError, match=r"env worker 2 \(env 2\) raised KeyError in the env's constructor of "
                                                 r"env 2: 'no such scene'"):
            WorkerVecEnv(fns, n_workers=3, start_method="fork")


def test_a_worker_that_dies_is_an_error_with_its_exit_code_not_an_eof_error():
    with time_limit(60):
        venv = counting_vec_env(crash_at=2)
        venv.reset()
        venv.step(np.zeros((4, 1), np.float32))
        with pytest.raises(EnvWorkerError, match=r"env worker 1 \(envs 2-3\) ended with exit code 3 .* during step\(\)"):
            venv.step(np.zeros((4, 1), np.float32))
        with pytest.raises(EnvWorkerError, match="has ended"):
            venv.step(np.zeros((4, 1), np.float32))
        venv.close()
    assert_all_ended(venv)


def test_a_killed_worker_is_reported_and_close_returns():
    with time_limit(60):
        venv = counting_vec_env()
        venv.reset()
        os.kill(venv.processes[0].pid, signal.SIGKILL)
        time.sleep(0.2)
        with pytest.raises(EnvWorkerError, match=r"env worker 0 \(envs 0-1\) ended with exit code -9"):
            venv.step(np.zeros((4, 1), np.float32))
        venv.close()
    assert_all_ended(venv)


def test_the_copy_checks_run_in_the_workers_and_their_errors_stay_faulty_env_errors():
    with time_limit(120):
        venv = counting_vec_env(short_at=3)
        model = DecPPO("DecMlpPolicy", venv, n_steps=8, batch_size=8, n_epochs=1, seed=0,
                       policy_kwargs={"agent_layout": _one_agent_layout()})
        with pytest.raises(FaultyEnvError, match=r"env worker 1 .* raised FaultyEnvError in step\(\) of env 3: "
                                                 r"env copy 3, its step 3") as caught:
            model.learn(64)
        assert isinstance(caught.value, EnvWorkerError)
        venv.close()
    assert_all_ended(venv)


def _one_agent_layout():
    from sb3_decairl.common.agents import AgentLayout

    return AgentLayout(["a"], [CountingEnv.observation_space], [CountingEnv.action_space])


def test_where_the_copies_run_is_checked():
    with pytest.raises(ValueError, match="vec_env_cls must be one of"):
        make_joint_vec_env(ONION, n_envs=2, vec_env_cls="threads")
    with pytest.raises(ValueError, match='n_workers applies to vec_env_cls="subproc"'):
        make_joint_vec_env(ONION, n_envs=2, vec_env_cls=DummyVecEnv, n_workers=2)
    with pytest.raises(ValueError, match='n_workers applies to vec_env="subproc"'):
        as_vec_env(ONION, 2, vec_env="dummy", n_workers=2)
    with pytest.raises(ValueError, match="n_workers must be an integer"):
        WorkerVecEnv([CountingEnv], n_workers=0)


def test_the_feeding_rules_come_through_the_workers():
    pytest.importorskip("pybullet")
    from sb3_decairl.common.env_rules import PerceptionRule, TrueStateRule
    from sb3_decairl.envs.feeding import feeding_true_state
    from sb3_decairl.envs.feeding.training import FEEDING_TRAINING_ENV_KWARGS

    with time_limit(120):
        venv = make_joint_vec_env("sb3_decairl/Feeding-v0", n_envs=3, seed=0, env_kwargs=FEEDING_TRAINING_ENV_KWARGS,
                                  vec_env_cls="subproc", n_workers=2)
        dummy = make_joint_vec_env("sb3_decairl/Feeding-v0", n_envs=3, seed=0, env_kwargs=FEEDING_TRAINING_ENV_KWARGS,
                                   vec_env_cls="dummy")
        try:
            assert env_rule(venv, TrueStateRule) is feeding_true_state
            perceive = env_rule(venv, PerceptionRule)  # a method of the worker's env, arrived on a copy of it
            obs = venv.reset()
            np.testing.assert_array_equal(obs, dummy.reset())
            np.testing.assert_array_equal(perceive(obs, np.random.default_rng(1)),
                                          env_rule(dummy, PerceptionRule)(obs, np.random.default_rng(1)))
            actions = np.random.default_rng(0).uniform(-0.1, 0.1, (3, 11)).astype(np.float32)
            np.testing.assert_array_equal(venv.step(actions)[0], dummy.step(actions)[0])
        finally:
            venv.close()
            dummy.close()
    assert_all_ended(venv)
