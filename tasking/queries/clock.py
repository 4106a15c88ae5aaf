"""Clocks for the query manager: the real monotonic clock and a fake one for tests.

All timing of :mod:`tasking.queries` (t_veto deadlines, answer times, the
timeouts of :meth:`~tasking.queries.manager.QueryHandle.wait`) goes through
a :class:`Clock`.  A clock may declare ``real_time = True``; only then does
``wait`` block the calling thread.  Any other clock (notably
:class:`FakeClock`) is treated as simulated: ``wait`` polls once and returns
at once, and time moves only when the test calls :meth:`FakeClock.advance`.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Protocol, runtime_checkable

from tasking.queries.errors import QueryError

__all__ = ["Clock", "FakeClock", "SystemClock", "is_real_time"]


@runtime_checkable
class Clock(Protocol):
    """Anything with ``now() -> float`` (seconds; only differences matter)."""

    def now(self) -> float:
        """The current time in seconds."""
        ...


class SystemClock:
    """The process's monotonic clock (:func:`time.monotonic`); ``wait`` really blocks."""

    real_time = True

    def now(self) -> float:
        """Seconds of :func:`time.monotonic`."""
        return time.monotonic()

    def __repr__(self) -> str:
        return "SystemClock()"


class FakeClock:
    """A manually driven clock for deterministic tests.

    Parameters
    ----------
    start : float
        The initial time.

    Notes
    -----
    Thread-safe: one thread may advance it while others read it.  It never
    moves by itself, so nothing ever sleeps on it.
    """

    real_time = False

    def __init__(self, start: float = 0.0) -> None:
        self._t = _finite(start, "start")
        self._lock = threading.Lock()

    def now(self) -> float:
        """The current fake time."""
        with self._lock:
            return self._t

    def advance(self, dt: float) -> float:
        """Move the clock forward by ``dt >= 0`` seconds; returns the new time.

        Raises
        ------
        QueryError
            ``dt`` if it is negative, not finite or not a number.
        """
        step = _finite(dt, "dt")
        if step < 0:
            raise QueryError("dt", f"must be >= 0 (a clock does not run backwards), got {step:g}")
        with self._lock:
            self._t += step
            return self._t

    def __repr__(self) -> str:
        return f"FakeClock({self.now()!r})"


def is_real_time(clock: Clock) -> bool:
    """Whether ``clock`` declares ``real_time = True`` (then ``wait`` may block)."""
    return getattr(clock, "real_time", False) is True


def _finite(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise QueryError(name, f"must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise QueryError(name, f"must be finite, got {v!r}")
    return v
