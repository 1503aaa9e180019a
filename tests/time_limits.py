"""A SIGALRM guard for the hostile-input tests: a case that hangs or allocates for minutes fails at once instead."""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


class Hang(BaseException):
    """Raised by :func:`time_limit` (a ``BaseException``, so the code under test cannot catch it as an error)."""


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Fail the block with :class:`Hang` when it runs longer than ``seconds`` (also interrupts a blocking open)."""

    def on_alarm(signum: int, frame: Any) -> None:
        raise Hang(f"the case ran longer than {seconds} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
