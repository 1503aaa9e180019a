"""A ``VecEnv`` whose envs are spread over a few worker processes, each stepping its share in turn.

SB3's ``SubprocVecEnv`` runs one env per process: 8 feeding envs on a 2-core machine are 8 processes taking turns
on 2 cores, each step a round trip through a pipe per env. :class:`WorkerVecEnv` runs ``n_workers`` processes (one
per core), each holding a contiguous block of the envs and stepping them one after the other as a ``DummyVecEnv``
does, so a step is one round trip per worker. The transitions are the ones a ``DummyVecEnv`` of the same env
factories gives (same seeds, same automatic resets, same ``terminal_observation`` and ``TimeLimit.truncated`` infos,
rewards as ``float32``), whatever the number of workers.

An exception inside a worker (in the env's constructor, ``step``, ``reset``, ``env_method``, ...) is caught there,
and the parent raises :class:`EnvWorkerError` (a ``RuntimeError``) naming the worker, the env, the call and the
exception's type and message, with the worker's traceback in the message and the exception itself, where it can be
sent between processes, as ``__cause__``; a worker that dies without a word (a crash of the physics engine, a
kill) is an :class:`EnvWorkerError` too, with its exit code, instead of SB3's bare ``EOFError`` or
``BrokenPipeError``. :meth:`WorkerVecEnv.close` ends every worker, killing one that does not end in time.

Build one with :func:`~sb3_decairl.common.joint_env.make_joint_vec_env` (``vec_env_cls="subproc"``,
``n_workers=2``) or directly from env factories (``WorkerVecEnv([make_env] * 8, n_workers=2)``).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import time
import traceback
import warnings
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import (
    CloudpickleWrapper,
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from sb3_decairl.common.env_checks import FaultyEnvError

#: seconds :meth:`WorkerVecEnv.close` waits for a worker to end before it kills it
CLOSE_TIMEOUT = 10.0
#: how often (seconds) a wait for a worker's answer checks that the worker is still alive
_POLL_INTERVAL = 1.0


class EnvWorkerError(RuntimeError):
    """An env of a :class:`WorkerVecEnv` raised an exception in its worker process, or a worker ended.

    :ivar worker: the worker's index
    :ivar env_index: the env's index in the VecEnv (``None`` where no one env was at work)
    :ivar call: the call that raised (``"step()"``, ``"reset()"``, ``"env_method('render')"``, ...)
    :ivar exc_type: the name of the exception's type in the worker (``None`` when the worker ended without one)
    :ivar worker_traceback: the worker's traceback, as text
    """

    def __init__(self, message: str, worker: int, env_index: int | None = None, call: str = "",
                 exc_type: str | None = None, worker_traceback: str = "") -> None:
        super().__init__(message)
        self.worker = worker
        self.env_index = env_index
        self.call = call
        self.exc_type = exc_type
        self.worker_traceback = worker_traceback


class FaultyEnvWorkerError(EnvWorkerError, FaultyEnvError):
    """:class:`EnvWorkerError` of a :class:`~sb3_decairl.common.env_checks.FaultyEnvError` in a worker (the checks of
    what an env returns): it is a ``FaultyEnvError`` too, as it is with in-process envs."""


# ---------------------------------------------------------------------------------------------------- the worker
def _stack(items: Sequence[Any], space: spaces.Space) -> VecEnvObs:
    """Observations of several envs as one batch, as a ``DummyVecEnv`` stores them (in the space's dtype)."""
    if isinstance(space, spaces.Dict):
        return {key: _stack([item[key] for item in items], sub) for key, sub in space.spaces.items()}
    if isinstance(space, spaces.Tuple):
        return tuple(_stack([item[i] for item in items], sub) for i, sub in enumerate(space.spaces))
    stacked = np.stack([np.asarray(item) for item in items])
    return stacked.astype(space.dtype, copy=False) if space.dtype is not None else stacked


def _concat(parts: Sequence[VecEnvObs], space: spaces.Space) -> VecEnvObs:
    """The workers' observation batches as the VecEnv's one."""
    if isinstance(space, spaces.Dict):
        return {key: _concat([part[key] for part in parts], sub) for key, sub in space.spaces.items()}
    if isinstance(space, spaces.Tuple):
        return tuple(_concat([part[i] for part in parts], sub) for i, sub in enumerate(space.spaces))
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _check_obs(obs: Any, space: spaces.Space) -> None:
    """Refuse an observation whose shape is not its ``Box`` space's (``DummyVecEnv`` fails on it when it copies it
    into its buffer; stacked here, it would fail with numpy's message, or pass with the wrong shape)."""
    if isinstance(space, spaces.Box):
        shape = np.shape(obs)
        if shape != space.shape:
            raise ValueError(f"the env returned an observation of shape {shape}, its observation space {space} has "
                             f"shape {space.shape}")
    elif isinstance(space, spaces.Dict) and isinstance(obs, dict):
        for key, sub in space.spaces.items():
            if key in obs:
                _check_obs(obs[key], sub)
    elif isinstance(space, spaces.Tuple) and isinstance(obs, tuple) and len(obs) == len(space.spaces):
        for item, sub in zip(obs, space.spaces):
            _check_obs(item, sub)


def _same_shape(a: spaces.Space, b: spaces.Space) -> bool:
    """Whether two spaces give batches of one layout: of one type, ``Box`` of one shape and dtype (their bounds may
    differ, as in a ``DummyVecEnv``, which takes the first env's), others equal."""
    if type(a) is not type(b):
        return False
    if isinstance(a, spaces.Box):
        return a.shape == b.shape and a.dtype == b.dtype
    if isinstance(a, spaces.Dict):
        return list(a.spaces) == list(b.spaces) and all(_same_shape(a[k], b[k]) for k in a.spaces)
    if isinstance(a, spaces.Tuple):
        return len(a.spaces) == len(b.spaces) and all(_same_shape(x, y) for x, y in zip(a.spaces, b.spaces))
    return a == b


def _error_report(error: BaseException, call: str, env_index: int | None) -> dict[str, Any]:
    """What a worker sends of an exception: its type, message, the call and env, the traceback and, where it can be
    sent, the exception itself."""
    try:
        exception = pickle.dumps(error)
        pickle.loads(exception)
    except Exception:  # noqa: BLE001 - an exception that cannot cross processes goes as text only
        exception = None
    return {"type": type(error).__name__, "message": str(error), "call": call, "env": env_index,
            "traceback": "".join(traceback.format_exception(type(error), error, error.__traceback__)),
            "exception": exception, "faulty": isinstance(error, FaultyEnvError)}


class _WorkerEnvs:
    """The worker side: its block of envs, stepped as a ``DummyVecEnv`` steps them."""

    def __init__(self, first_index: int) -> None:
        self.first_index = first_index
        self.envs: list[gym.Env] = []
        #: (the call, the env's index in the VecEnv) at work, for an error report
        self.at: tuple[str, int | None] = ("the env's constructor", first_index)

    def build(self, env_fns: Sequence[Callable[[], gym.Env]]) -> None:
        from stable_baselines3.common.vec_env.patch_gym import _patch_env

        for i, fn in enumerate(env_fns):
            self.at = ("the env's constructor", self.first_index + i)
            self.envs.append(_patch_env(fn()))
        env = self.envs[0]
        self.observation_space = env.observation_space

    def _each(self, indices: Sequence[int] | None) -> list[tuple[int, gym.Env]]:
        chosen = range(len(self.envs)) if indices is None else indices
        return [(i, self.envs[i]) for i in chosen]

    def _start(self, call: str, i: int) -> None:
        self.at = (call, self.first_index + i)

    def step(self, actions: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray, list[dict], list[dict]]:
        obs_list, rewards, dones, infos, reset_infos = [], [], [], [], []
        for i, env in enumerate(self.envs):
            self._start("step()", i)
            obs, reward, terminated, truncated, info = env.step(actions[i])
            done = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated
            reset_info: dict[str, Any] = {}
            if done:
                info["terminal_observation"] = obs
                self._start("reset() after the episode's end", i)
                obs, reset_info = env.reset()
            _check_obs(obs, self.observation_space)
            obs_list.append(obs)
            rewards.append(reward)
            dones.append(done)
            infos.append(info)
            reset_infos.append(reset_info)
        return (_stack(obs_list, self.observation_space), np.asarray(rewards, dtype=np.float32),
                np.asarray(dones, dtype=bool), infos, reset_infos)

    def reset(self, seeds: Sequence[int | None], options: Sequence[dict[str, Any]]) -> tuple[Any, list[dict]]:
        obs_list, reset_infos = [], []
        for i, env in enumerate(self.envs):
            self._start("reset()", i)
            maybe_options = {"options": options[i]} if options[i] else {}
            obs, info = env.reset(seed=seeds[i], **maybe_options)
            _check_obs(obs, self.observation_space)
            obs_list.append(obs)
            reset_infos.append(info)
        return _stack(obs_list, self.observation_space), reset_infos

    def handle(self, cmd: str, data: Any) -> Any:
        if cmd == "step":
            return self.step(data)
        if cmd == "reset":
            return self.reset(*data)
        if cmd == "render":
            out = []
            for i, env in self._each(None):
                self._start("render()", i)
                out.append(env.render())
            return out
        if cmd == "get_attr":
            name, indices = data
            out = []
            for i, env in self._each(indices):
                self._start(f"get_attr({name!r})", i)
                out.append(env.get_wrapper_attr(name))
            return out
        if cmd == "has_attr":
            try:
                for _, env in self._each(None):
                    env.get_wrapper_attr(data)
            except AttributeError:
                return False
            return True
        if cmd == "set_attr":
            name, value, indices = data
            out = []
            for i, env in self._each(indices):
                self._start(f"set_attr({name!r})", i)
                out.append(setattr(env, name, value))
            return out
        if cmd == "env_method":
            name, args, kwargs, indices = data
            out = []
            for i, env in self._each(indices):
                self._start(f"env_method({name!r})", i)
                out.append(env.get_wrapper_attr(name)(*args, **kwargs))
            return out
        if cmd == "is_wrapped":
            from stable_baselines3.common.env_util import is_wrapped

            wrapper_class, indices = data
            return [is_wrapped(env, wrapper_class) for _, env in self._each(indices)]
        if cmd == "install_copy_checks":
            from sb3_decairl.common.env_checks import wrap_env_copies

            self.at = ("install_copy_checks", None)
            return wrap_env_copies(self.envs, data, first_index=self.first_index)
        raise NotImplementedError(f"{cmd!r} is not a command of the env worker")

    def close(self) -> None:
        for i, env in enumerate(self.envs):
            self._start("close()", i)
            env.close()


def _worker(remote: Any, parent_remote: Any, env_fns: CloudpickleWrapper, first_index: int) -> None:
    """A worker process: builds its envs, reports its spaces (or the error), then answers commands until ``close``.

    Every answer is ``("ok", result)`` or ``("error", report)``; an exception does not end the worker, so the parent
    can go on talking to it (to close it)."""
    parent_remote.close()
    worker = _WorkerEnvs(first_index)
    try:
        worker.build(env_fns.var)
    except BaseException as error:  # noqa: BLE001 - reported to the parent
        try:
            remote.send(("error", _error_report(error, *worker.at)))
            for env in worker.envs:  # those built before
                env.close()
        except BaseException:  # noqa: BLE001 - the first error is the one to report
            pass
        finally:
            remote.close()
        return
    remote.send(("ok", (worker.observation_space, worker.envs[0].action_space)))
    while True:
        try:
            cmd, data = remote.recv()
        except (EOFError, KeyboardInterrupt, OSError):
            break
        if cmd == "close":
            try:
                worker.close()
                remote.send(("ok", None))
            except BaseException as error:  # noqa: BLE001
                call, env_index = worker.at
                remote.send(("error", _error_report(error, call, env_index)))
            break
        try:
            result = worker.handle(cmd, data)
        except KeyboardInterrupt:
            break
        except BaseException as error:  # noqa: BLE001 - reported to the parent
            call, env_index = worker.at
            remote.send(("error", _error_report(error, call, env_index)))
            continue
        try:
            remote.send(("ok", result))
        except Exception as error:  # noqa: BLE001 - a result that cannot be pickled: nothing was written yet
            remote.send(("error", _error_report(error, f"sending the result of {cmd}", None)))
    remote.close()


# ---------------------------------------------------------------------------------------------------- the parent
def split_envs(n_envs: int, n_workers: int) -> list[range]:
    """The contiguous blocks of env indices the workers hold: as even as possible, the first ones one larger."""
    base, extra = divmod(n_envs, n_workers)
    blocks, start = [], 0
    for w in range(n_workers):
        size = base + (1 if w < extra else 0)
        blocks.append(range(start, start + size))
        start += size
    return blocks


class WorkerVecEnv(VecEnv):
    """``n_envs`` envs in ``n_workers`` worker processes, each stepping a contiguous block of them in turn.

    :param env_fns: the env factories (one per env, as for ``DummyVecEnv``); they are sent to the workers with
        cloudpickle, so they must be importable functions or classes, or closures of picklable values
    :param n_workers: worker processes (at most ``len(env_fns)``; default: the machine's cores, at most the envs).
        Worker ``w`` holds envs ``split_envs(n_envs, n_workers)[w]`` (8 envs on 2 workers: 0-3 and 4-7).
    :param start_method: ``multiprocessing`` start method: ``"forkserver"`` (default where available, else
        ``"spawn"``), ``"spawn"`` or ``"fork"``. ``"fork"`` starts fastest, but copies a parent whose threads
        (torch's) may hold locks; the workers of ``forkserver`` and ``spawn`` start from a fresh interpreter (as with
        SB3's ``SubprocVecEnv``, a script that builds one needs an ``if __name__ == "__main__":`` guard).
    :param timeout_s: seconds a worker may take to answer one call (building its envs, a step of its block, a reset,
        an attribute) before it is stopped (killed) and the call raises :class:`EnvWorkerError` naming the worker, the
        call and the limit; the VecEnv is then unusable but still closes. ``None`` (default): wait as long as the
        envs take, as ``DummyVecEnv`` does (an env that hangs in ``step`` then hangs the VecEnv; Ctrl-C and
        ``close()`` still end every worker)

    The envs' attributes and methods are reached as with any ``VecEnv`` (``get_attr``, ``set_attr``, ``env_method``,
    ``has_attr``, ``env_is_wrapped``): the values cross the pipe, so they must be picklable (a bound method arrives
    as a method of a copy of its object). Errors in a worker are :class:`EnvWorkerError`.
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], n_workers: int | None = None,
                 start_method: str | None = None, timeout_s: float | None = None) -> None:
        env_fns = list(env_fns)
        if not env_fns:
            raise ValueError("WorkerVecEnv needs at least one env factory")
        if timeout_s is not None and (isinstance(timeout_s, bool) or not isinstance(timeout_s, (int, float, np.number))
                                      or not np.isfinite(timeout_s) or timeout_s <= 0):
            raise ValueError(f"timeout_s must be a finite number of seconds > 0, or None; got {timeout_s!r}")
        #: seconds a worker may take to answer one call (``None``: no limit)
        self.timeout_s = None if timeout_s is None else float(timeout_s)
        if n_workers is None:
            n_workers = min(len(env_fns), os.cpu_count() or 1)
        if isinstance(n_workers, bool) or not isinstance(n_workers, (int, np.integer)) or n_workers < 1:
            raise ValueError(f"n_workers must be an integer >= 1, got {n_workers!r}")
        n_workers = min(int(n_workers), len(env_fns))
        if start_method is None:
            start_method = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
        if start_method not in mp.get_all_start_methods():
            raise ValueError(f"start_method must be one of {mp.get_all_start_methods()} (or None), got {start_method!r}")
        ctx = mp.get_context(start_method)
        self.start_method = start_method
        self.n_workers = n_workers
        #: the env indices of each worker
        self.blocks = split_envs(len(env_fns), n_workers)
        self.waiting = False
        self.closed = False
        self.remotes: list[Any] = []
        self.processes: list[Any] = []
        self._ended: set[int] = set()
        self._actions_sent: list[int] = []
        for w, block in enumerate(self.blocks):
            remote, work_remote = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in block])
            # daemon: a parent that crashes does not leave its workers behind
            process = ctx.Process(target=_worker, args=(work_remote, remote, fns, block.start), daemon=True,
                                  name=f"env-worker-{w}")
            try:
                process.start()  # "spawn" and "forkserver" pickle the factories here
            except BaseException as error:
                work_remote.close()
                remote.close()
                self.close()  # the workers started before
                if isinstance(error, Exception):
                    envs = f"env {block.start}" if len(block) == 1 else f"envs {block.start}-{block.stop - 1}"
                    raise TypeError(f"the env factories of {envs} cannot be sent to worker {w} (start_method "
                                    f"{start_method!r} pickles them with cloudpickle): {type(error).__name__}: {error}; "
                                    "make them importable functions or closures of picklable values, or use "
                                    "start_method='fork'") from error
                raise
            work_remote.close()
            self.remotes.append(remote)
            self.processes.append(process)
        try:
            answers = self._gather(range(n_workers), "start")
            observation_space, action_space = answers[0]
            for w, (obs_space, act_space) in enumerate(answers[1:], start=1):
                if not (_same_shape(obs_space, observation_space) and _same_shape(act_space, action_space)):
                    raise ValueError(f"{self._describe(w)} has the spaces {obs_space} and {act_space}, {self._describe(0)} "
                                     f"{observation_space} and {action_space}; the envs of one VecEnv share their spaces")
        except BaseException:
            self.close()
            raise
        super().__init__(len(env_fns), observation_space, action_space)

    # ------------------------------------------------------------------ talking to the workers
    def _describe(self, w: int) -> str:
        block = self.blocks[w]
        envs = f"env {block.start}" if len(block) == 1 else f"envs {block.start}-{block.stop - 1}"
        return f"env worker {w} ({envs})"

    def _ended_error(self, w: int, call: str) -> EnvWorkerError:
        process = self.processes[w]
        process.join(1.0)
        self._ended.add(w)
        code = process.exitcode
        how = "is still running" if code is None else f"ended with exit code {code}"
        return EnvWorkerError(f"{self._describe(w)} {how} and no longer answers, during {call}; it reported no "
                              "Python exception (a crash of native code, a kill, or the machine's memory)", w,
                              call=call)

    def _send(self, w: int, cmd: str, data: Any, call: str) -> None:
        if self.closed:
            raise EnvWorkerError(f"the WorkerVecEnv is closed (its workers have ended); {call} cannot run", w, call=call)
        if w in self._ended:
            raise EnvWorkerError(f"{self._describe(w)} has ended; {call} cannot run (close the VecEnv)", w, call=call)
        try:
            self.remotes[w].send((cmd, data))
        except (BrokenPipeError, ConnectionResetError, EOFError, OSError):
            raise self._ended_error(w, call) from None

    def _recv(self, w: int, call: str) -> tuple[str, Any]:
        remote, process = self.remotes[w], self.processes[w]
        deadline = None if self.timeout_s is None else time.monotonic() + self.timeout_s
        try:
            while not remote.poll(_POLL_INTERVAL if deadline is None else
                                  min(_POLL_INTERVAL, max(0.0, deadline - time.monotonic()))):
                if not process.is_alive():
                    if remote.poll(0):  # it answered just before it ended
                        break
                    raise EOFError
                if deadline is not None and time.monotonic() >= deadline:
                    raise self._timed_out_error(w, call)
            return remote.recv()
        except (EOFError, ConnectionResetError, BrokenPipeError, OSError):
            raise self._ended_error(w, call) from None

    def _timed_out_error(self, w: int, call: str) -> EnvWorkerError:
        """Stop worker ``w``, which has not answered ``call`` within ``timeout_s``, and say so."""
        process = self.processes[w]
        process.kill()
        process.join(CLOSE_TIMEOUT)
        self._ended.add(w)
        return EnvWorkerError(f"{self._describe(w)} did not answer {call} within timeout_s={self.timeout_s:g} s and was "
                              "stopped (an env that hangs, or one slower than the limit allows); close the VecEnv",
                              w, call=call)

    def _worker_error(self, w: int, report: dict[str, Any]) -> EnvWorkerError:
        env = report["env"]
        at = f" of env {env}" if env is not None else ""
        message = (f"{self._describe(w)} raised {report['type']} in {report['call']}{at}: {report['message']}\n\n"
                   f"the worker's traceback:\n{report['traceback'].rstrip()}")
        cls = FaultyEnvWorkerError if report.get("faulty") else EnvWorkerError
        error = cls(message, w, env_index=env, call=report["call"], exc_type=report["type"],
                    worker_traceback=report["traceback"])
        if report.get("exception") is not None:
            try:
                error.__cause__ = pickle.loads(report["exception"])
            except Exception:  # noqa: BLE001 - the text says it all
                pass
        return error

    def _gather(self, workers: Sequence[int], call: str) -> list[Any]:
        """The answers of ``workers`` (each sent a command already), all of them read, then the first error
        raised."""
        results, first_error = [], None
        for w in workers:
            try:
                kind, payload = self._recv(w, call)
            except EnvWorkerError as error:
                first_error = first_error or error
                results.append(None)
                continue
            if kind == "error":
                first_error = first_error or self._worker_error(w, payload)
                results.append(None)
            else:
                results.append(payload)
        if first_error is not None:
            raise first_error
        return results

    def _request(self, cmd: str, per_worker: dict[int, Any], call: str) -> list[Any]:
        """Send ``cmd`` with each worker's data, gather the answers (in the order of ``per_worker``)."""
        sent = []
        first_error = None
        for w, data in per_worker.items():
            try:
                self._send(w, cmd, data, call)
                sent.append(w)
            except EnvWorkerError as error:
                first_error = first_error or error
        results = self._gather(sent, call) if sent else []
        if first_error is not None:
            raise first_error
        return results

    def _by_worker(self, indices: VecEnvIndices) -> tuple[list[int], dict[int, list[int]]]:
        """The env indices asked for, and for each worker holding some of them their local indices (in that order)."""
        wanted = list(self._get_indices(indices))
        local: dict[int, list[int]] = {}
        for i in wanted:
            w = self._worker_of(i)
            local.setdefault(w, []).append(i - self.blocks[w].start)
        return wanted, local

    def _worker_of(self, index: int) -> int:
        for w, block in enumerate(self.blocks):
            if index in block:
                return w
        raise IndexError(f"env index {index} out of range for {self.num_envs} envs")

    def _per_env(self, cmd: str, make_data: Callable[[list[int]], Any], indices: VecEnvIndices, call: str) -> list[Any]:
        """Run a per-env command on the envs ``indices`` and return one result per env, in the order asked."""
        wanted, local = self._by_worker(indices)
        results = self._request(cmd, {w: make_data(ids) for w, ids in local.items()}, call)
        answers = {w: iter(r) for w, r in zip(local, results)}
        return [next(answers[self._worker_of(i)]) for i in wanted]

    # ------------------------------------------------------------------ VecEnv API
    def step_async(self, actions: np.ndarray) -> None:
        self._actions_sent = []
        first_error = None
        for w, block in enumerate(self.blocks):
            try:
                self._send(w, "step", actions[block.start:block.stop], "step()")
                self._actions_sent.append(w)
            except EnvWorkerError as error:
                first_error = first_error or error
        self.waiting = True
        if first_error is not None:
            self._drain()
            raise first_error

    def _drain(self) -> None:
        """Read the answers of the steps sent (after an error), so that the pipes stay in step."""
        try:
            self._gather(getattr(self, "_actions_sent", []), "step()")
        except EnvWorkerError:
            pass
        self.waiting = False

    def step_wait(self) -> VecEnvStepReturn:
        if not self.waiting:
            raise RuntimeError("step_wait() without step_async(): no step is under way")
        try:
            results = self._gather(self._actions_sent, "step()")
        finally:
            self.waiting = False
        obs = _concat([r[0] for r in results], self.observation_space)
        rewards = np.concatenate([r[1] for r in results])
        dones = np.concatenate([r[2] for r in results])
        infos = [info for r in results for info in r[3]]
        self.reset_infos = [info for r in results for info in r[4]]
        return obs, rewards, dones, infos

    def reset(self) -> VecEnvObs:
        per_worker = {w: ([self._seeds[i] for i in block], [self._options[i] for i in block])
                      for w, block in enumerate(self.blocks)}
        results = self._request("reset", per_worker, "reset()")
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [info for r in results for info in r[1]]
        return _concat([r[0] for r in results], self.observation_space)

    def close(self) -> None:
        if self.closed:
            return
        if self.waiting:
            self._drain()
        for w, remote in enumerate(self.remotes):
            if w in self._ended:
                continue
            try:
                remote.send(("close", None))
            except (BrokenPipeError, ConnectionResetError, EOFError, OSError):
                self._ended.add(w)
        error = None
        for w, (remote, process) in enumerate(zip(self.remotes, self.processes)):
            if w not in self._ended:
                try:
                    if remote.poll(CLOSE_TIMEOUT):
                        kind, payload = remote.recv()
                        if kind == "error" and error is None:
                            error = self._worker_error(w, payload)
                except (EOFError, ConnectionResetError, BrokenPipeError, OSError):
                    pass
            process.join(CLOSE_TIMEOUT if w not in self._ended else 1.0)
            if process.is_alive():
                process.terminate()
                process.join(1.0)
            if process.is_alive():
                process.kill()
                process.join(1.0)
            remote.close()
        self.closed = True
        if error is not None:
            warnings.warn(f"closing the envs: {error}", RuntimeWarning, stacklevel=2)

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            warnings.warn(f"The render mode is {self.render_mode}, but this method assumes it is `rgb_array` to "
                          "obtain images.")
            return [None] * self.num_envs
        results = self._request("render", {w: None for w in range(self.n_workers)}, "render()")
        return [image for r in results for image in r]

    def has_attr(self, attr_name: str) -> bool:
        return all(self._request("has_attr", {w: attr_name for w in range(self.n_workers)}, "has_attr"))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        try:
            return self._per_env("get_attr", lambda ids: (attr_name, ids), indices, f"get_attr({attr_name!r})")
        except EnvWorkerError as error:
            # an attribute an env does not have is an AttributeError, as with the other VecEnvs
            if error.exc_type == "AttributeError":
                raise AttributeError(str(error)) from error
            raise

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._per_env("set_attr", lambda ids: (attr_name, value, ids), indices, f"set_attr({attr_name!r})")

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        return self._per_env("env_method", lambda ids: (method_name, method_args, method_kwargs, ids), indices,
                             f"env_method({method_name!r})")

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return self._per_env("is_wrapped", lambda ids: (wrapper_class, ids), indices, "env_is_wrapped")

    def install_copy_checks(self, agent_layout: Any) -> int:
        """Wrap each env in its worker in :class:`~sb3_decairl.common.env_checks.EnvCopyChecks` (numbered by its
        index in this VecEnv), once, as :func:`~sb3_decairl.common.env_checks.install_copy_checks` does for a
        ``DummyVecEnv``; returns the envs' step count."""
        steps = self._request("install_copy_checks", {w: agent_layout for w in range(self.n_workers)},
                              "install_copy_checks")
        return max(steps)
