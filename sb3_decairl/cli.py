"""The ``sb3-decairl`` command line: record demonstrations, train Dec-AIRL, evaluate, quickstart.

Run ``sb3-decairl COMMAND --help`` for the options of each command.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import pathlib
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any, NoReturn, TypeVar

import numpy as np

from sb3_decairl import registry
from sb3_decairl.common import signals as _signals
from sb3_decairl.common.files import special_file_kind, system_path_on_the_way
from sb3_decairl.envs import domains as _domains

def __getattr__(name: str) -> Any:
    """``DOMAINS``: the gymnasium id of each domain's short name, read from :data:`sb3_decairl.envs.domains.DOMAINS`
    (which has the domains themselves) when asked for, so that it includes the domains registered since."""
    if name == "DOMAINS":
        return {short: domain.env_id for short, domain in _domains.DOMAINS.items()}
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: what ``--env`` takes (the help of ``record``, ``train`` and ``evaluate``)
_ENV_HELP = ("a domain (onion, feeding, or one a --gym-packages package registers) or a registered gymnasium id of a "
             "joint env (default: %(default)s)")
#: exit status of a user error (bad option value, unusable path), as argparse uses for usage errors
USAGE_ERROR = 2
#: exit status of a run whose result could not be written where asked (it was written to a fallback path)
OUTPUT_ERROR = 1


class UsageError(Exception):
    """A user error found before any work: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (``sb3-decairl CMD: error: ...``), exit status 2."""

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {message} (see --help)", file=sys.stderr)
        raise SystemExit(USAGE_ERROR)


# ---------------------------------------------------------------------- option values
def _number(kind: Callable[[str], Any], low: float | None = None, high: float | None = None,
            low_open: bool = False, what: str = "", high_open: bool = False) -> Callable[[str], Any]:
    """An argparse ``type`` for a finite number within ``[low, high]`` (open at ``low`` with ``low_open``, at
    ``high`` with ``high_open``)."""

    def parse(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if kind is int else 'a number'}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
        too_low = low is not None and (value <= low if low_open else value < low)
        too_high = high is not None and (value >= high if high_open else value > high)
        if too_low or too_high:
            raise argparse.ArgumentTypeError(f"{text!r} is out of range: {what}")
        return value

    return parse


# upper bounds: beyond them a run cannot finish or does not fit in memory, so it is refused before any work
TIMESTEPS = _number(int, 1, 10**9, what="must be an integer in [1, 1e9] (1e9 env steps take weeks on 2 CPU cores)")
N_ENVS = _number(int, 1, 1024, what="must be an integer in [1, 1024] (each copy is an env; more do not fit in memory)")
PAIRS = _number(int, 1, 10**7, what="must be an integer in [1, 1e7] (1e7 pairs are gigabytes of demonstrations)")
EPISODES = _number(int, 1, 10**6, what="must be an integer in [1, 1e6]")
SEED = _number(int, 0, 2**32 - 1, what="must be an integer in [0, 2**32 - 1] (numpy's seed range)")
VERBOSE = _number(int, 0, 2, what="must be 0, 1 or 2")
#: exit status after Ctrl-C (128 + SIGINT), as a shell reports it
INTERRUPTED = 130
#: exit status after SIGTERM (128 + SIGTERM: ``timeout``, ``docker stop``, a batch scheduler), as a shell reports it
TERMINATED = 143
PROBABILITY = _number(float, 0.0, 1.0, what="must be in [0, 1]")
FRACTION = _number(float, 0.0, 1.0, low_open=True, what="must be in (0, 1]")
#: the quickstart's model selection holds out whole episodes and trains on the others (JointDemos.split_episodes):
#: at least one episode on each side, so the fraction lies strictly between 0 and 1, and the recording needs at
#: least 2 episodes, which 2 pairs give (the onion line records 8 copies at once, each pair of the first step its
#: own episode)
HELD_OUT = _number(float, 0.0, 1.0, low_open=True, high_open=True,
                   what="must be in (0, 1): some episodes are held out for model selection, the others trained on")
QUICKSTART_PAIRS = _number(int, 2, 10**7, what="must be an integer in [2, 1e7]: the quickstart holds out whole "
                                               "episodes for model selection and trains on the rest, so it needs at "
                                               "least 2 episodes, which takes 2 pairs")


def check_input_file(path: str, what: str) -> None:
    """Raise :class:`UsageError` unless ``path`` is an existing, readable file (a FIFO, device or socket is named as
    such, not as missing).

    :param path: the path given
    :param what: what the file is, for the message
    """
    if os.path.isdir(path):
        raise UsageError(f"{what} {path!r} is a directory, not a file")
    kind = special_file_kind(path)
    if kind is not None:
        raise UsageError(f"{what} {path!r} is {kind}, not a file")
    if not os.path.isfile(path):
        raise UsageError(f"{what} {path!r} does not exist")
    if not os.access(path, os.R_OK):
        raise UsageError(f"{what} {path!r} is not readable")


def _saved_model(path: str) -> str:
    """The file a trainer's ``load(path)`` opens: ``path``, or ``path.zip`` when only that exists (SB3's rule)."""
    return path + ".zip" if not os.path.exists(path) and os.path.isfile(path + ".zip") else path


#: the longest suffix the package adds to an output's name: the atomic write's ``.<name>.<random>.tmp`` and the
#: recovery file's ``<stem>.recovered.<n><suffix>``
_ADDED_TO_NAMES = 24


def _check_name_fits(target: pathlib.Path, what: str) -> None:
    """Refuse a file name too long for its folder's filesystem once the temporary or recovery suffix is added (the
    work would run and the result then be lost)."""
    try:
        limit = os.pathconf(target.parent if str(target.parent) else ".", "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        limit = 255
    length = len(os.fsencode(target.name))
    if length + _ADDED_TO_NAMES > limit:
        raise UsageError(f"{what} {target.name[:40]!r}... is {length} bytes long; this filesystem takes names of at most "
                         f"{limit} bytes and the temporary file adds {_ADDED_TO_NAMES} (use a name of at most "
                         f"{limit - _ADDED_TO_NAMES})")


def _check_not_a_system_file(path: str | os.PathLike[str], what: str) -> None:
    """Refuse a path that leads, as given or through any symbolic link, ``//`` or ``/proc/self/fd/N`` on the way to its
    real path, into ``/dev``, ``/proc`` or ``/sys`` (``/dev/shm``, shared memory, is an ordinary folder): a device or
    a process's file (``/dev/stdout`` is whatever the output is redirected to), never a file to write."""
    system_path = system_path_on_the_way(path)
    if system_path is not None:
        shown = "" if system_path == os.path.abspath(path) else f" (it leads to {system_path!r})"
        raise UsageError(f"{what} {str(path)!r} names a device or a process's file{shown}, not a file to write")


def check_output_file(path: str | os.PathLike[str], what: str) -> None:
    """Raise :class:`UsageError` unless ``path`` can be written as a file: not a directory, in an existing
    writable folder, not leading into ``/dev``, ``/proc`` or ``/sys`` (``/dev/shm`` is taken) and not a FIFO, device
    or socket.

    :param path: the path given
    :param what: what the file is, for the message
    """
    target = pathlib.Path(path)
    if target.is_dir():
        raise UsageError(f"{what} {str(path)!r} is an existing directory; give a file path")
    parent = target.parent
    if not parent.is_dir():
        raise UsageError(f"the folder of {what} {str(path)!r} does not exist")
    _check_name_fits(target, what)
    _check_not_a_system_file(path, what)
    kind = special_file_kind(target)
    if kind is not None or (target.exists() and not target.is_file()):
        raise UsageError(f"{what} {str(path)!r} is not a regular file (it is {kind or 'a special file'}); it is never "
                         "replaced")
    if target.exists() and not os.access(target, os.W_OK):
        raise UsageError(f"{what} {str(path)!r} exists and cannot be written")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"the folder of {what} {str(path)!r} is not writable")


def check_not_an_input(path: str | os.PathLike[str], what: str, inputs: Sequence[tuple[str, str]]) -> None:
    """Raise :class:`UsageError` when the output ``path`` is one of the command's ``inputs`` (``(path, what)``
    pairs): the same real path (symbolic links and ``..`` resolved) or the same file under another name (a hard link).
    Writing there would replace the input."""
    target = pathlib.Path(path)
    for source, source_what in inputs:
        same = os.path.realpath(target) == os.path.realpath(source)
        if not same and target.exists() and pathlib.Path(source).exists():
            with contextlib.suppress(OSError):
                same = os.path.samefile(target, source)
        if same:
            raise UsageError(f"{what} {str(path)!r} is the {source_what} {str(source)!r}; writing it would replace "
                             "them: give another path")


def check_output_dir(path: str, what: str) -> None:
    """Raise :class:`UsageError` unless ``path`` is a directory or can be created as one (writable), not leading into
    ``/dev``, ``/proc`` or ``/sys`` (``/dev/shm`` is taken).

    :param path: the path given
    :param what: what the folder is, for the message
    """
    target = pathlib.Path(path)
    _check_not_a_system_file(path, what)
    if target.exists() and not target.is_dir():
        kind = special_file_kind(target)
        raise UsageError(f"{what} {path!r} exists and is not a directory{f' (it is {kind})' if kind else ''}")
    existing = target
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise UsageError(f"{what} {path!r} cannot be written ({str(existing)!r} is not a writable directory)")


def recovery_folders() -> list[pathlib.Path]:
    """Where a result that could not be written where asked goes, in turn: the current folder, then the system's
    temporary folder (once, when they are the same)."""
    folders = []
    try:
        folders.append(pathlib.Path.cwd().resolve())
    except OSError:  # the current folder was removed meanwhile
        pass
    temporary = pathlib.Path(tempfile.gettempdir()).resolve()
    return folders + ([temporary] if temporary not in folders else [])


def _recovery_path(path: pathlib.Path, folder: pathlib.Path) -> pathlib.Path:
    """A new file in ``folder`` for a result that could not be written to ``path``: ``<stem>.recovered<suffix>``,
    numbered when taken (an earlier recovery is never replaced)."""
    candidate = folder / f"{path.stem}.recovered{path.suffix}"
    number = 1
    while candidate.exists():
        candidate = folder / f"{path.stem}.recovered.{number}{path.suffix}"
        number += 1
    return candidate


def _write_to_a_recovery_folder(
    write: Callable[[pathlib.Path], None], path: pathlib.Path
) -> tuple[pathlib.Path | None, list[str]]:
    """``write`` to the first of :func:`recovery_folders` where it succeeds.

    The folders are tried by writing, not by ``os.access`` alone: a full disk, a read-only mount or a root user
    (whom ``os.access`` always answers yes) make the answer of ``os.access`` wrong.

    :param write: writes the result to the path it is given
    :param path: the path that failed (the recovery file is named after it, see :func:`_recovery_path`)
    :return: the path written (``None`` when no folder took it) and, for the message, why each folder failed
    """
    failures = []
    for folder in recovery_folders():
        target = _recovery_path(path, folder)
        if not os.access(folder, os.W_OK | os.X_OK):
            failures.append(f"{str(folder)!r} is not writable")
            continue
        try:
            write(target)
            return target, failures
        except OSError as error:
            failures.append(f"{str(target)!r}: {error.strerror or error}")
    return None, failures


# ---------------------------------------------------------------------- signals
#: this run's SIGINT and SIGTERM: raised as KeyboardInterrupt during the work, held while a result is written
#: (:func:`main` installs a fresh one)
_SIGNALS = _signals.SignalGuard()
_T = TypeVar("_T")


def _exit_on_signal(signum: int) -> NoReturn:
    """Say in one line that the run was stopped by ``signum`` and what it saved so far; exit ``128 + signum``."""
    saved = [f"{what} to {path!r}" for what, path in _SIGNALS.saved]
    said = "; saved " + " and ".join([", ".join(saved[:-1]), saved[-1]] if len(saved) > 1 else saved) if saved else ""
    print(f"{_SIGNALS.name}: {_signals.stop_reason(signum)}{said}", file=sys.stderr)
    raise SystemExit(_signals.exit_status(signum))


def _then_hold_signals(work: Callable[[], _T]) -> _T:
    """``work()``; from the moment it returns, SIGINT and SIGTERM wait until its result is written (:func:`_writing`):
    a signal that arrives as the work ends does not lose it."""
    done = False
    try:
        result = work()
        done = True
        _SIGNALS.defer()
    except KeyboardInterrupt as error:
        if not done:
            raise
        _SIGNALS.keep(error)
    return result


@contextmanager
def _writing(what: str, path: str | os.PathLike[str]) -> Iterator[None]:
    """Write ``what`` to ``path`` in the block with SIGINT and SIGTERM held: a signal that arrives meanwhile (or since
    the work ended, :func:`_then_hold_signals`) is acted on once the file is complete, with one line and exit
    ``128 + signal``."""
    with _SIGNALS.deferred():
        yield
    _SIGNALS.saved.append((what, str(path)))
    signum = _SIGNALS.release()
    if signum is not None:
        _exit_on_signal(signum)


def _write_or_recover(write: Callable[[pathlib.Path], None], path: pathlib.Path, what: str) -> pathlib.Path:
    """``write(path)``; when that fails, ``write`` to a recovery path (the current folder, then the temporary
    folder), say on stderr in one line which path was written and raise ``SystemExit(1)``, the caller's work kept.
    SIGINT and SIGTERM wait for the write (:func:`_writing`).

    :param write: writes the result to the path it is given
    :param path: where the result is asked for
    :param what: the result, for the message
    :return: ``path``, when it was written
    """
    with _writing(what, path):
        try:
            write(path)
        except OSError as error:
            fallback, failures = _write_to_a_recovery_folder(write, path)
            reason = error.strerror or str(error)
            if fallback is None:
                print(f"sb3-decairl: error: could not write {what} to {str(path)!r} ({reason}), nor to the current or "
                      f"the temporary folder ({'; '.join(failures)}); it is lost", file=sys.stderr)
            else:
                print(f"sb3-decairl: error: could not write {what} to {str(path)!r} ({reason}); it was saved to "
                      f"{str(fallback)!r} instead", file=sys.stderr)
            raise SystemExit(OUTPUT_ERROR) from None
    return path


def _write_json(path: pathlib.Path, data: Any) -> None:
    """Write JSON atomically (temporary file, then rename), numpy values converted."""
    from sb3_decairl.common.files import write_json

    write_json(path, data, default=_json_default)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


# ---------------------------------------------------------------------- environments
def env_id(args: argparse.Namespace) -> str:
    """The gymnasium id ``--env`` names (:func:`env_and_domain`)."""
    return env_and_domain(args)[0]


def env_and_domain(args: argparse.Namespace) -> tuple[str, _domains.Domain | None]:
    """The gymnasium id ``--env`` names and its domain: a domain's short name (:data:`sb3_decairl.envs.domains.DOMAINS`:
    ``onion``, ``feeding``, those a user's package registers) or any registered id of a joint env (its domain, if one
    names it, else ``None``), once ``--gym-packages`` (the packages that register the user's envs and domains when
    imported) are imported."""
    import importlib

    import gymnasium as gym

    import sb3_decairl  # noqa: F401  (registers the package's ids)

    for package in getattr(args, "gym_packages", []) or []:
        try:
            importlib.import_module(package)
        except ImportError as error:
            raise UsageError(f"--gym-packages {package!r} cannot be imported ({error})") from None
        except Exception as error:  # a package's own code failed while it registered its envs or domains
            raise UsageError(f"--gym-packages {package!r} failed on import ({type(error).__name__}: {error})") from None
    given = getattr(args, "env", "onion")  # quickstart: the onion line
    domain = _domains.find_domain(given)
    name = given if domain is None else domain.env_id
    if name not in gym.registry:
        if domain is not None:
            raise UsageError(f"the {domain.name} domain's env {name!r} is not a registered gymnasium id; "
                             "gymnasium.register it in the package that registers the domain")
        raise UsageError(f"--env {name!r} is neither a domain ({', '.join(sorted(_domains.DOMAINS))}) nor a registered "
                         "gymnasium id; register your joint env with gymnasium.register in a package of yours and name "
                         "it with --gym-packages PACKAGE")
    return name, domain


def _part(spec: str, what: str) -> Callable[..., Any]:
    """The function or class ``"module:attribute"`` names (an expert factory, an evaluator), for ``what``'s messages."""
    try:
        return _domains.import_attribute(spec)
    except ValueError:
        raise UsageError(f"{what} {spec!r} is not MODULE:ATTRIBUTE") from None
    except Exception as error:  # ImportError, or the module's own code failing on import
        if _SIGNALS.raised is not None:  # Ctrl-C or SIGTERM inside the import (an extension's init then fails)
            raise (KeyboardInterrupt() if _SIGNALS.raised == _signals.signal.SIGINT
                   else _signals.Terminated(_SIGNALS.raised)) from None
        raise UsageError(f"{what} {spec!r} cannot be found ({error})") from None


def _expert_factory(name: str, domain: _domains.Domain | None, spec: str | None) -> tuple[Callable[..., Any], str]:
    """The expert factory of ``record`` and what names it: ``--expert module:factory``, else the domain's expert;
    found before anything is built."""
    if spec is not None:
        return _part(spec, "--expert"), f"--expert {spec!r}"
    if domain is not None and domain.expert is not None:
        what = f"the {domain.name} domain's expert"
        return _part(domain.expert, what), f"{what} {domain.expert!r}"
    raise UsageError(f"recording on {name} needs --expert MODULE:FACTORY, a function that takes the VecEnv and "
                     "returns the expert (or a domain of yours that names its expert: "
                     "sb3_decairl.envs.domains.register_domain)")


# ---------------------------------------------------------------------- commands
def cmd_record(args: argparse.Namespace) -> dict[str, Any]:
    """Record expert demonstrations to ``.npz`` (the domain's expert, or ``--expert``), after the domain recipe's step
    on them where it has one (the feeding domain's weighs up a rare start; ``--as-recorded`` skips it), and print the
    expert's mean return over the recorded episodes that ended (not those ``--pairs`` cut short)."""
    from sb3_decairl.common.expert_forms import as_expert
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.demos import JointDemos

    check_output_file(args.output, "--output")
    name, domain = env_and_domain(args)
    factory, what = _expert_factory(name, domain, args.expert)
    step = None if args.as_recorded else _demos_step(domain)
    start = time.perf_counter()
    venv = make_joint_vec_env(name, n_envs=1 if domain is None else domain.record_envs, seed=args.seed)
    try:
        try:
            expert = as_expert(factory(venv))
        except Exception as error:
            raise UsageError(f"{what} failed: {type(error).__name__}: {error}") from None
        demos = _then_hold_signals(lambda: JointDemos.record(
            venv, expert, n_pairs=args.pairs, n_episodes=None if args.pairs else args.episodes, seed=args.seed))
    finally:
        venv.close()
    returns, cut = _ended_episode_returns(demos, venv.num_envs if args.pairs else 0)
    recorded = len(demos)
    written = demos if step is None else _recipe_demos(domain, step, demos)
    _write_or_recover(lambda p: written.save(p), pathlib.Path(args.output), "the demonstrations")
    cut_note = f", {cut} cut short by --pairs left out" if cut else ""
    summary = (f"the expert's mean return {np.mean(returns):.2f} over the {len(returns)} episodes that ended{cut_note}"
               if returns else "no recorded episode ended (raise --pairs, or record --episodes)")
    step_note = "" if step is None else (
        f"; the {domain.name} recipe's step on them ({domain.demos_step}) makes {len(written)} pairs in "
        f"{written.n_episodes} episodes, written (--as-recorded writes them as recorded)")
    print(f"recorded {recorded} joint state-action pairs in {demos.n_episodes} episodes of {name} -> {args.output} "
          f"({summary}{step_note}; {time.perf_counter() - start:.1f} s)")
    return {"pairs": recorded, "episodes": demos.n_episodes, "written_pairs": len(written),
            "expert_mean_return": float(np.mean(returns)) if returns else None}


def _demos_step(domain: _domains.Domain | None) -> Callable[..., Any] | None:
    """The domain recipe's step on recorded demonstrations (``None`` where it has none), found before any work."""
    if domain is None or domain.demos_step is None:
        return None
    return _part(domain.demos_step, f"the {domain.name} domain's demos_step")


def _recipe_demos(domain: _domains.Domain, step: Callable[..., Any], demos: Any) -> Any:
    """``demos`` after the domain's ``demos_step``; a step that fails or gives anything but demonstrations of the same
    layout is a usage error."""
    from sb3_decairl.demos import JointDemos

    what = f"the {domain.name} domain's demos_step {domain.demos_step!r}"
    try:
        out = step(demos)
    except Exception as error:
        raise UsageError(f"{what} failed: {type(error).__name__}: {error}") from None
    if not isinstance(out, JointDemos) or out.agent_layout != demos.agent_layout:
        raise UsageError(f"{what} returned {type(out).__name__}, not JointDemos of the recorded layout")
    return out


def _ended_episode_returns(demos: Any, copies: int) -> tuple[list[float], int]:
    """The summed rewards of the recorded episodes that ended, and how many were cut short: with ``--pairs`` the
    recording keeps the episodes in the order they end and then those still running, at most one per env copy
    (``copies``), each with its last row marked truncated; those are left out."""
    episodes = [demos.episode_index == k for k in np.unique(demos.episode_index)]
    if demos.rewards is None:
        return [], 0
    cut = 0
    for rows in reversed(episodes[-copies:] if copies else []):
        if not demos.truncated[rows][-1]:
            break
        cut += 1
    kept = episodes[: len(episodes) - cut]
    return [float(demos.rewards[rows].sum()) for rows in kept], cut


#: the options of ``train`` each algorithm takes (the others are refused before any work): the registry's
_ALGO_OPTIONS: dict[str, set[str]] = {a.key: set(a.cli_options or ()) for a in registry.cli_algorithms()}


def _check_algo_options(args: argparse.Namespace) -> None:
    """Refuse options the chosen algorithm has no use for (MA-AIRL's and Co-GAIL's actors read the global state,
    Co-GAIL's and DecGAIL's reward is GAIL's, BC has none)."""
    algo = getattr(args, "algo", "dec_airl")
    for option in registry.CLI_OPTIONS:
        if getattr(args, option) is not None and option not in _ALGO_OPTIONS[algo]:
            raise UsageError(f"--{option.replace('_', '-')} does not apply to --algo {algo}")


def _one_torch_thread() -> None:
    """Run torch on one thread: the package's nets are small, so one thread is fastest (docs/design.md, 8), and two
    runs side by side don't thrash. ``train``, ``evaluate`` and ``quickstart`` call it before their work."""
    import torch

    torch.set_num_threads(1)


def _train(demos_path: str, args: argparse.Namespace, callback: Any = None) -> Any:
    from sb3_decairl.algorithms import algorithm_class

    _one_torch_thread()
    algo = getattr(args, "algo", "dec_airl")
    kwargs: dict[str, Any] = {"seed": args.seed, "verbose": args.verbose}
    kwargs["n_envs"] = args.n_envs
    if "actor_obs" in _ALGO_OPTIONS[algo]:
        kwargs["policy_kwargs"] = {"actor_obs": args.actor_obs or "local"}
    if "gen_reward" in _ALGO_OPTIONS[algo]:
        kwargs["gen_reward"] = args.gen_reward or "airl"
    trainer = algorithm_class(algo)(env_id(args), demos_path, **kwargs)
    done = False
    try:
        trainer.learn(args.timesteps, callback=callback, progress_bar=not args.no_progress)
        done = True
        _SIGNALS.defer()  # until the model is written (_write_or_recover), a signal waits for the write
    except KeyboardInterrupt as error:  # Ctrl-C, or SIGTERM (signals.Terminated)
        if not done:
            _SIGNALS.defer()
            raise TrainingInterrupted(trainer) from None
        _SIGNALS.keep(error)  # training had ended: the model is written where asked, then the run stops
    return trainer


class TrainingInterrupted(Exception):
    """Ctrl-C or SIGTERM during training; holds the trainer so that the work so far is saved."""

    def __init__(self, trainer: Any) -> None:
        super().__init__("interrupted")
        self.trainer = trainer


def _save_interrupted(trainer: Any, path: pathlib.Path, command: str) -> NoReturn:
    """Save an interrupted run's trainer beside ``path`` (``<stem>.interrupted<suffix>``, or the recovery folders when
    that cannot be written), say where in one line and exit with status 130 (143 after SIGTERM). Further signals
    wait for the save."""
    _SIGNALS.defer()
    signum = _SIGNALS.stopping_signal()
    stopped = f"sb3-decairl {command}: {_signals.stop_reason(signum)} after {trainer.num_timesteps} steps"
    target: pathlib.Path | None = path.with_name(f"{path.stem}.interrupted{path.suffix}")
    try:
        trainer.save(target)
    except OSError:
        target, failures = _write_to_a_recovery_folder(trainer.save, target)
        if target is None:
            print(f"{stopped}; the model so far could not be saved beside {str(path)!r} nor in the current or the "
                  f"temporary folder ({'; '.join(failures)})", file=sys.stderr)
            raise SystemExit(_signals.exit_status(signum)) from None
    print(f"{stopped}; the model so far was saved to {str(target)!r}", file=sys.stderr)
    raise SystemExit(_signals.exit_status(signum))


def cmd_train(args: argparse.Namespace) -> dict[str, Any]:
    """Train Dec-AIRL (or a baseline, ``--algo``) on a demonstrations file and save the trainer."""
    _check_algo_options(args)
    check_input_file(args.demos, "demonstrations")
    check_output_file(args.output, "--output")
    from sb3_decairl.persistence.archive import model_save_path

    output = model_save_path(args.output)
    check_output_file(output, "--output")
    check_not_an_input(output, "--output", [(args.demos, "demonstrations")])
    start = time.perf_counter()
    try:
        trainer = _train(args.demos, args)
    except TrainingInterrupted as stop:
        _save_interrupted(stop.trainer, output, "train")
    _write_or_recover(trainer.save, output, "the trained model")
    unit = "demonstration rows" if args.algo == "bc" else "env steps"  # BC takes no env steps
    print(f"trained for {trainer.num_timesteps} {unit} in {time.perf_counter() - start:.1f} s -> {output}")
    return {"timesteps": trainer.num_timesteps}


def _evaluate_on_env(name: str, trainer: Any, args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    """Episode reward, steps and adverse interactions (an info's ``"adverse"``, where the env reports it) of the
    learned team on any env, with its action masks where it has them: what a domain without an evaluator gets."""
    from sb3_decairl.evaluation.masks import env_has_masks
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.evaluation import evaluate_team

    venv = make_joint_vec_env(name, n_envs=4, seed=args.seed)
    try:
        row = evaluate_team(venv, trainer, n_episodes=args.episodes, seed=args.seed, use_action_masks=env_has_masks(venv))
    finally:
        venv.close()
    return {"clean": {k: row[k] for k in ("mean_reward", "mean_steps", "mean_adverse") if k in row}}


#: the onion line's metrics (and any env's reward, steps, adverse interactions), in the order the tables print them
_EVALUATION_COLUMNS = (
    "lba_demo_robot", "lba_demo_human", "lba_reachable_robot", "lba_reachable_human",
    "adverse_combinations", "adverse_reachable", "mean_reward", "mean_steps", "mean_adverse",
    "team_precision", "team_recall",
)


def _print_evaluation(results: dict[str, dict[str, Any]]) -> None:
    """The metrics table: the onion line's columns where the results have them, else every scalar metric (a user
    domain's evaluator's own)."""
    from sb3_decairl.evaluation import format_table

    present = [c for c in _EVALUATION_COLUMNS if any(c in row for row in results.values())]
    print(format_table(results, columns=present or None))


def _checked_evaluation(results: Any, what: str) -> dict[str, dict[str, Any]]:
    """A domain evaluator's result, checked: ``{row name: {metric: value}}``."""
    if not (isinstance(results, dict) and results
            and all(isinstance(k, str) and isinstance(v, dict) for k, v in results.items())):
        raise UsageError(f"{what} returned {type(results).__name__} {str(results)[:80]!r}, not "
                         "{row name: {metric: value}}")
    return results


def cmd_evaluate(args: argparse.Namespace) -> dict[str, Any]:
    """Evaluate a trained model (of any algorithm: the file says which), on one torch thread as ``train``: with the
    domain's evaluator where it has one (the onion line's: the docs/design.md, 6 metrics, with and without perception
    noise ``--eps``, LBA on ``--demos``), else the episode reward, steps and adverse interactions of any env (which
    take no ``--demos`` nor ``--eps``)."""
    from sb3_decairl.algorithms import load_trainer
    from sb3_decairl.demos import JointDemos

    check_input_file(_saved_model(args.model), "model")
    if args.demos:
        check_input_file(args.demos, "--demos")
    if args.json:
        check_output_file(args.json, "--json")
        check_not_an_input(args.json, "--json", [(_saved_model(args.model), "model"),
                                                 *([(args.demos, "--demos")] if args.demos else [])])
    name, domain = env_and_domain(args)
    evaluator = None
    if domain is not None and domain.evaluator is not None:
        what = f"the {domain.name} domain's evaluator {domain.evaluator!r}"
        evaluator = _part(domain.evaluator, f"the {domain.name} domain's evaluator")
    elif args.demos:
        raise UsageError(f"--demos is for a domain's own evaluator (the onion line's LBA); {name} has none")
    _one_torch_thread()
    trainer = load_trainer(args.model)
    if evaluator is None:
        results = _evaluate_on_env(name, trainer, args)
    else:
        demos = JointDemos.load(args.demos) if args.demos else None
        try:
            results = evaluator(trainer, demos, n_episodes=args.episodes, eps=args.eps, seed=args.seed)
        except (UsageError, KeyboardInterrupt):
            raise
        except Exception as error:
            raise UsageError(f"{what} failed: {type(error).__name__}: {error}") from None
        results = _checked_evaluation(results, what)
    _print_evaluation(results)
    if args.json:
        written = _write_or_recover(lambda p: _write_json(p, results), pathlib.Path(args.json), "the metrics")
        print(f"metrics -> {written}")
    return results


def cmd_quickstart(args: argparse.Namespace) -> dict[str, Any]:
    """Record demonstrations on the onion line, train Dec-AIRL, evaluate, print the table, save a plot.

    Training runs for the whole budget; the policies kept are those that scored best on demonstration
    episodes held out from training (what a user without the optimal policy can do). LBA against the optimal
    policy on every expert-reachable state is tracked and reported, never used to stop or select.
    """
    from sb3_decairl.evaluation.callbacks import HeldOutDemoCallback, LBACallback
    from sb3_decairl.tasks import evaluate_onion, onion_action_masks, onion_reachable_states, record_onion_demos

    check_output_dir(args.output_dir, "--output-dir")
    _one_torch_thread()
    out = pathlib.Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    demos = _then_hold_signals(lambda: record_onion_demos(n_pairs=args.pairs, seed=args.seed))
    demos_path = out / "onion_demos.npz"
    train_path = out / "onion_demos_train.npz"
    with _writing("the demonstrations", demos_path):
        demos.save(demos_path)
        train_demos, selection_demos = demos.split_episodes(args.held_out, seed=args.seed)
        train_demos.save(train_path)
    print(f"[1/3] recorded {len(demos)} expert pairs ({demos.n_episodes} episodes) -> {demos_path}; "
          f"{selection_demos.n_episodes} episodes held out for model selection")
    selector = HeldOutDemoCallback(selection_demos)
    reachable, expert_actions = onion_reachable_states()
    reachable_tracker = LBACallback(reachable, expert_actions, demos.agent_layout, onion_action_masks(reachable))
    print(f"[2/3] training Dec-AIRL for {args.timesteps} env steps, keeping the policies best on the held-out episodes")
    try:
        trainer = _train(str(train_path), args, callback=[selector, reachable_tracker])
    except TrainingInterrupted as stop:
        _save_interrupted(stop.trainer, out / "dec_airl_onion.zip", "quickstart")
    _write_or_recover(trainer.save, out / "dec_airl_onion.zip", "the trained model")
    train_time = time.perf_counter() - start
    print(f"[3/3] evaluating the policies of step {selector.best_timesteps} (held-out LBA {selector.best_score:.3f}; "
          f"training took {train_time:.1f} s, {trainer.num_timesteps} env steps)")
    # demonstrations of other episodes than the training ones (those reset from seed, seed + 1, ... per env copy)
    evaluation_demos = record_onion_demos(n_pairs=2000, seed=args.seed + 1000)
    results = evaluate_onion(trainer, evaluation_demos, n_episodes=args.episodes, eps=args.eps, seed=args.seed)
    _print_evaluation(results)
    summary = {"results": results, "selected_timesteps": selector.best_timesteps, "held_out_lba_history": selector.history,
               "reachable_lba_history": reachable_tracker.history, "train_seconds": train_time}
    with _writing("the table", out / "quickstart.json"):
        _write_json(out / "quickstart.json", summary)
    curves = {"held-out demonstration episodes (selection)": selector.history,
              "expert-reachable states (reported only)": reachable_tracker.history}
    with _writing("the plot", out / "lba_curve.png"):
        _plot_lba(curves, demos.agent_layout.agents, out / "lba_curve.png", selected=selector.best_timesteps)
    print(f"table -> {out / 'quickstart.json'}, plot -> {out / 'lba_curve.png'} "
          f"(total {time.perf_counter() - start:.1f} s)")
    return summary


def _plot_lba(
    curves: dict[str, list[dict[str, Any]]], agents: Sequence[str], path: pathlib.Path, selected: int | None = None
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    for (label, history), style in zip(curves.items(), ("-", "--")):
        steps = [h["timesteps"] for h in history]
        for agent in agents:
            ax.plot(steps, [h[agent] for h in history], style, marker=".", label=f"{agent}, {label}")
    if selected is not None:
        ax.axvline(selected, color="gray", lw=0.8, ls=":", label="kept policies")
    ax.set_xlabel("env steps")
    ax.set_ylabel("LBA")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("Dec-AIRL on the onion line")
    fig.tight_layout()
    from sb3_decairl.common.files import atomic_write

    # rendered in memory, then written atomically: a crash or a full disk never leaves a truncated plot where an
    # earlier run's complete one was
    image = io.BytesIO()
    try:
        fig.savefig(image, format="png", dpi=120)
    finally:
        plt.close(fig)
    atomic_write(path, image.getvalue())


# ---------------------------------------------------------------------- parser
def _add_train_options(parser: argparse.ArgumentParser, timesteps: int) -> None:
    parser.add_argument("--timesteps", type=TIMESTEPS, default=timesteps, help="env steps of training (default: %(default)s)")
    parser.add_argument("--n-envs", type=N_ENVS, default=32, help="parallel env copies (default: %(default)s)")
    parser.add_argument("--actor-obs", choices=("local", "global"), default=None,
                        help="local: Dec-AIRL (default); global: the MMDP ablation ("
                             + ", ".join(k for k, options in _ALGO_OPTIONS.items() if "actor_obs" in options) + ")")
    parser.add_argument("--gen-reward", choices=("airl", "softplus", "shaped"), default=None,
                        help="generator reward of the AIRL algorithms ("
                             + ", ".join(k for k, options in _ALGO_OPTIONS.items() if "gen_reward" in options)
                             + "; default: airl)")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument("--verbose", type=VERBOSE, default=0, help="SB3 verbosity (default: %(default)s)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sb3-decairl``."""
    parser = _Parser(prog="sb3-decairl", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    rec = sub.add_parser("record", help="record expert demonstrations to .npz", description=cmd_record.__doc__)
    rec.add_argument("--env", default="onion", help=_ENV_HELP)
    rec.add_argument("--gym-packages", nargs="+", default=[], help="packages to import first (they register your envs)")
    rec.add_argument("--expert", default=None, help="MODULE:FACTORY, factory(vec_env) -> the expert (default: the domain's own)")
    rec.add_argument("--episodes", type=EPISODES, default=40, help="episodes to record (default: %(default)s)")
    rec.add_argument("--pairs", type=PAIRS, default=None, help="record this many state-action pairs instead")
    rec.add_argument("--seed", type=SEED, default=0, help="seed (default: %(default)s)")
    rec.add_argument("--output", default="onion_demos.npz", help="output file (default: %(default)s)")
    rec.add_argument("--as-recorded", action="store_true",
                     help="write the demonstrations as recorded, without the domain recipe's step on them (feeding: "
                          "each swing-start episode held 10 times)")
    rec.set_defaults(func=cmd_record)

    tr = sub.add_parser("train", help="train Dec-AIRL (or a baseline) from a demonstrations file", description=cmd_train.__doc__)
    tr.add_argument("demos", help="demonstrations .npz (from `sb3-decairl record`)")
    tr.add_argument("--algo", choices=sorted(_ALGO_OPTIONS), default="dec_airl",
                    help="dec_airl (default) or a baseline: " + ", ".join(k for k in _ALGO_OPTIONS if k != "dec_airl"))
    tr.add_argument("--env", default="onion", help=_ENV_HELP[:-len(" (default: %(default)s)")] + "; train uses the "
                    "package defaults on every env (the feeding recipe is sb3_decairl.envs.feeding.training's, in "
                    "Python and the zoo) (default: %(default)s)")
    tr.add_argument("--gym-packages", nargs="+", default=[], help="packages to import first (they register your envs)")
    tr.add_argument("--seed", type=SEED, default=0, help="seed (default: %(default)s)")
    tr.add_argument("--output", default="dec_airl_onion.zip", help="model file (default: %(default)s)")
    _add_train_options(tr, 300_000)
    tr.set_defaults(func=cmd_train)

    ev = sub.add_parser("evaluate", help="evaluate a trained model (table + JSON)", description=cmd_evaluate.__doc__)
    ev.add_argument("model", help="model .zip (from `sb3-decairl train`)")
    ev.add_argument("--env", default="onion", help=_ENV_HELP)
    ev.add_argument("--gym-packages", nargs="+", default=[], help="packages to import first (they register your envs)")
    ev.add_argument("--demos", default=None, help="demonstrations .npz for LBA on demonstration states")
    ev.add_argument("--episodes", type=EPISODES, default=100, help="rollout episodes (default: %(default)s)")
    ev.add_argument("--eps", type=PROBABILITY, default=0.3, help="perception noise of the noisy evaluation (default: %(default)s)")
    ev.add_argument("--seed", type=SEED, default=0, help="seed (default: %(default)s)")
    ev.add_argument("--json", default="evaluation.json", help="JSON output (default: %(default)s)")
    ev.set_defaults(func=cmd_evaluate)

    qs = sub.add_parser("quickstart", help="record, train, evaluate and plot on the onion line",
                        description=cmd_quickstart.__doc__)
    qs.add_argument("--pairs", type=QUICKSTART_PAIRS, default=10_000,
                    help="expert pairs to record, at least 2 (default: %(default)s)")
    qs.add_argument("--seed", type=SEED, default=0, help="seed (default: %(default)s)")
    qs.add_argument("--episodes", type=EPISODES, default=100, help="evaluation episodes (default: %(default)s)")
    qs.add_argument("--eps", type=PROBABILITY, default=0.3, help="perception noise (default: %(default)s)")
    qs.add_argument("--held-out", type=HELD_OUT, default=0.1,
                    help="fraction of the demonstration episodes held out for model selection, in (0, 1) "
                         "(default: %(default)s)")
    qs.add_argument("--output-dir", default="quickstart_output", help="where files go (default: %(default)s)")
    _add_train_options(qs, 300_000)
    qs.set_defaults(func=cmd_quickstart)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sb3-decairl`` console script.

    User errors (an option out of range, an input that is missing or a directory, an output that is a directory
    or in a missing or read-only folder) are found before any work and end the run with one line on stderr and
    ``SystemExit(2)``, as argparse's own usage errors do; so do errors in the files read (not a model, not
    demonstrations). A result that cannot be written after the work (training, evaluation) is written to a
    fallback path printed on stderr, with ``SystemExit(1)``.

    Ctrl-C (SIGINT) and SIGTERM end the run with one line on stderr and ``SystemExit(130)`` (``143``), the work kept:
    during training the model so far is saved to ``<name>.interrupted<suffix>``; while a result is written the
    signal waits for the write to complete. A second signal while the run saves waits too.

    :param argv: the arguments (default: ``sys.argv[1:]``; the process is the command line then, and a signal after
        the work is only recorded)
    :return: 0 on success
    """
    global _SIGNALS
    _SIGNALS = _signals.SignalGuard()
    _SIGNALS.install()
    try:
        args = build_parser().parse_args(argv)
        _SIGNALS.name = f"sb3-decairl {args.command}"
        args.func(args)
    except KeyboardInterrupt as error:  # outside training (start-up, recording, evaluating): the line says what was saved
        _SIGNALS.defer()
        _exit_on_signal(_signals.signal_of(error))
    except (UsageError, ValueError, OSError) as error:
        message = " ".join(str(error).split())
        print(f"{_SIGNALS.name}: error: {message}", file=sys.stderr)
        raise SystemExit(USAGE_ERROR) from None
    finally:
        if argv is None:
            _SIGNALS.ignore_from_now()  # the process ends: a signal now changes nothing (nor its exit status)
        else:
            _SIGNALS.restore()
    return 0


if __name__ == "__main__":
    sys.exit(main())
