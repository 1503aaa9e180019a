"""SIGINT (Ctrl-C), SIGTERM (``timeout``, ``docker stop``, batch schedulers) and SIGHUP (the terminal closed) in the
``sb3-decairl`` command line.

No signal loses a run: during the work a signal raises ``KeyboardInterrupt`` (SIGTERM and SIGHUP its
subclass :class:`Terminated`), so that whatever saves on Ctrl-C saves on SIGTERM too; while a result is written, signals are
only recorded (:meth:`SignalGuard.deferred`) and acted on once the file is complete. The exit status is
``128 + signal`` (130, 143), as a shell reports it.

Before the command line's ``main`` runs, importing the package (torch, Stable-Baselines3) takes a second or two;
:func:`install_start_up_handlers`, called first thing by ``sb3_decairl/__init__.py`` and acting only when the
process was started as the command line, makes a signal then end the process with one line instead of a traceback.
"""

from __future__ import annotations

import math
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from types import FrameType

#: the signals a command-line run stops on (SIGHUP: the terminal closed; not on Windows, which has none)
SIGNALS = tuple(s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None)
#: seconds after a signal raised ``KeyboardInterrupt`` during which further ones are only recorded: the run is on
#: its way to saving (or leaving), and a second Ctrl-C must not cut that short
GRACE_S = 2.0
#: the command line's names: the console script, and the module run with ``python -m``
_SCRIPT_NAMES = ("sb3-decairl", "sb3-decairl.exe", "sb3-decairl-script.py")
_MODULE = "sb3_decairl.cli"
#: the interpreter's options that take the next argument as their value
_OPTIONS_WITH_VALUES = ("-X", "-W", "--check-hash-based-pycs")


class Terminated(KeyboardInterrupt):
    """SIGTERM (or SIGHUP: :attr:`signum`), raised where Ctrl-C raises ``KeyboardInterrupt``: everything that saves the
    work on Ctrl-C saves it on SIGTERM too."""

    def __init__(self, signum: int = signal.SIGTERM) -> None:
        super().__init__()
        #: the signal raised
        self.signum = int(signum)


def exit_status(signum: int) -> int:
    """The exit status of a run ended by ``signum``: ``128 + signum`` (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + int(signum)


def signal_of(error: BaseException) -> int:
    """The signal a ``KeyboardInterrupt`` stands for: a :class:`Terminated`'s, else SIGINT."""
    return error.signum if isinstance(error, Terminated) else signal.SIGINT


def stop_reason(signum: int) -> str:
    """How a message names a stop by ``signum``: ``"interrupted"`` (Ctrl-C) or ``"terminated (SIGTERM)"``."""
    if signum == signal.SIGINT:
        return "interrupted"
    try:
        name = signal.Signals(signum).name
    except ValueError:
        name = f"signal {signum}"
    return f"terminated ({name})"


def started_as_command_line(argv: Sequence[str] | None = None) -> bool:
    """Whether this process is the ``sb3-decairl`` command (its console script, or ``python -m sb3_decairl.cli``),
    read from the interpreter's own command line (``sys.orig_argv``; a ``multiprocessing`` worker, which inherits
    ``sys.argv``, is not).

    :param argv: the interpreter's command line (default: ``sys.orig_argv``)
    """
    args = list(getattr(sys, "orig_argv", sys.argv) if argv is None else argv)
    index = 1
    while index < len(args):
        arg = args[index]
        if arg == "-m":
            return index + 1 < len(args) and args[index + 1] == _MODULE
        if arg.startswith("-m"):
            return arg[2:] == _MODULE
        if arg == "-" or arg.startswith("-c"):
            return False
        if not arg.startswith("-"):
            return os.path.basename(arg) in _SCRIPT_NAMES
        index += 2 if arg in _OPTIONS_WITH_VALUES else 1
    return False


def _leave_during_start_up(signum: int, frame: FrameType | None) -> None:
    os.write(2, f"sb3-decairl: {stop_reason(signum)} during start-up; nothing was done\n".encode())
    os._exit(exit_status(signum))  # nothing to save or clean up yet; no traceback from the middle of an import


def install_start_up_handlers() -> None:
    """When this process is the command line, make SIGINT and SIGTERM end it with one line (exit 130, 143) until the
    command line's ``main`` installs its own handlers. A signal its parent ignores (``nohup``, a background job of a
    shell without job control) stays ignored. Anything else importing the package is left alone."""
    if not started_as_command_line() or threading.current_thread() is not threading.main_thread():
        return
    for signum in SIGNALS:
        if signal.getsignal(signum) is not signal.SIG_IGN:
            signal.signal(signum, _leave_during_start_up)


def forget_caught_interrupts() -> None:
    """Clear CPython's record that a ``KeyboardInterrupt`` left code run by ``exec`` or ``eval`` of a string.

    CPython up to 3.13 notes such an interrupt as unhandled even when code further up caught it (3.14 notes only one
    that reaches the top level, and this is harmless there), and an interpreter started as
    ``python -m`` or as a script then ends by killing itself with SIGINT once it has finalized, whatever exit status
    ``SystemExit`` gave: a parent sees "killed by SIGINT" (-2 in :mod:`subprocess`) instead of 130 or 143. Dataclasses
    and named tuples build their methods with ``exec``, and torch imports modules lazily, so a Ctrl-C while a trainer is
    made lands in such code now and then. Each run of a string resets the record and sets it only when an interrupt
    leaves it: running an empty one clears it. Call it once every interrupt was handled and no more can be raised
    (:meth:`SignalGuard.ignore_from_now`).
    """
    exec("")  # noqa: S102 - a constant empty string: the run itself is the point


class SignalGuard:
    """SIGINT and SIGTERM of one command-line run: raised as ``KeyboardInterrupt`` / :class:`Terminated` during the
    work, recorded while a result is written (:meth:`deferred`) or while the run stops (:data:`GRACE_S` after a
    raise).

    Attributes: ``received`` (every signal, in order), ``raised`` (the signal last raised, or ``None``), ``pending``
    (the first signal recorded and not acted on yet), ``deferring``, ``saved`` (``(what, path)`` of each result
    written, for the last message), ``name`` (how the run's messages start).
    """

    def __init__(self) -> None:
        self.received: list[int] = []
        self.raised: int | None = None
        self.pending: int | None = None
        self.deferring = False
        self.saved: list[tuple[str, str]] = []
        #: how the run's messages start (``"sb3-decairl train"``)
        self.name = "sb3-decairl"
        self._raised_at = -math.inf
        self._previous: dict[int, object] = {}

    # ------------------------------------------------------------------ handlers
    def install(self) -> None:
        """Take over SIGINT and SIGTERM (from the main thread only; a signal the parent ignores stays ignored)."""
        if threading.current_thread() is not threading.main_thread():
            return
        for signum in SIGNALS:
            previous = signal.getsignal(signum)
            if previous is signal.SIG_IGN:
                continue
            self._previous[signum] = previous
            signal.signal(signum, self._handle)

    def restore(self) -> None:
        """Give SIGINT and SIGTERM back their handlers from before :meth:`install`."""
        for signum, previous in self._previous.items():
            signal.signal(signum, previous if previous is not None else signal.SIG_DFL)  # type: ignore[arg-type]
        self._previous.clear()

    def ignore_from_now(self) -> None:
        """The run is over (its results written, its last line said): ignore SIGINT and SIGTERM while the process
        ends. Python gives handlers of its own back their default action as it finalizes (a signal then would kill the
        process with another exit status), but keeps an ignored signal ignored."""
        self.deferring = True
        if threading.current_thread() is not threading.main_thread():
            return
        for signum in self._previous:
            signal.signal(signum, signal.SIG_IGN)
        forget_caught_interrupts()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.received.append(signum)
        if self.deferring or time.monotonic() - self._raised_at < GRACE_S:
            if self.pending is None:
                self.pending = signum
            return
        self._raised_at = time.monotonic()
        self.raised = signum
        raise KeyboardInterrupt() if signum == signal.SIGINT else Terminated(signum)

    # ------------------------------------------------------------------ deferring
    def defer(self) -> None:
        """Record signals from now on instead of raising them (until :meth:`release`)."""
        self.deferring = True

    def keep(self, error: BaseException | None = None) -> None:
        """A ``KeyboardInterrupt`` (``error``) caught after the work it would have stopped was done: defer signals, and
        act on this one once the result is written."""
        self.deferring = True
        if self.pending is None:
            self.pending = self.raised if self.raised is not None else (
                signal.SIGINT if error is None else signal_of(error))

    def release(self) -> int | None:
        """Stop deferring; the signal recorded meanwhile (``None`` when none), which the caller acts on."""
        self.deferring = False
        pending, self.pending = self.pending, None
        return pending

    @contextmanager
    def deferred(self) -> Iterator[None]:
        """Signals recorded, not raised, inside the block; it does not :meth:`release` them (the caller does, once it
        has said what was written), except when the block raises."""
        self.deferring = True
        try:
            yield
        except BaseException:
            self.deferring = False
            raise

    def stopping_signal(self) -> int:
        """The signal that stopped the work: the one raised, else the first received, else SIGINT."""
        if self.raised is not None:
            return self.raised
        return self.received[0] if self.received else signal.SIGINT
