"""The pacing driver: mission time = speed x wall time, in a thread of its own.

:class:`Driver` calls :meth:`LiveMission.advance` every ``tick`` wall
seconds with the mission time that ``speed`` times the elapsed wall time
allows.  The wall clock and the sleep are injected, so tests drive it
faster than real time and deterministically (:meth:`Driver.tick` does one
step without any thread).  Time spent inside ``advance`` (a re-plan, a MILP
solve) is not counted: planning pauses the mission, as the runner treats it
as instantaneous in mission time.  One step never covers more than
``max_step`` wall seconds, so a stalled machine does not make the mission
jump.
"""

from __future__ import annotations

import math
import threading
import time as _time
from collections.abc import Callable
from typing import Protocol

__all__ = ["Driver", "Steppable"]


class Steppable(Protocol):
    """What the driver needs of a mission (``LiveMission`` fits)."""

    speed: float
    paused: bool

    @property
    def time(self) -> float:
        """Current mission time."""
        ...

    @property
    def finished(self) -> str | None:
        """Why the mission ended, or ``None``."""
        ...

    @property
    def stopped(self) -> bool:
        """Whether it was stopped."""
        ...

    def advance(self, until: float) -> float:
        """Run to mission time ``until``."""
        ...


def _speed(value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not (0 < value < math.inf):
        raise ValueError(f"speed: must be a finite number > 0, got {value!r}")
    return float(value)


class Driver:
    """Paces a mission against the wall clock.

    Parameters
    ----------
    mission : Steppable
        The mission (its ``speed`` and ``paused`` fields are set by the driver for the snapshot).
    speed : float
        Mission seconds per wall second (> 0).
    wall : callable
        Wall clock in seconds (default :func:`time.monotonic`).
    sleep : callable
        Sleep function (default :func:`time.sleep`); tests pass a fake.
    tick : float
        Wall seconds between steps.
    max_step : float
        Most wall seconds one step may cover.
    on_error : callable, optional
        Receives an exception that ended the thread (the CLI reports it).
    """

    def __init__(
        self,
        mission: Steppable,
        *,
        speed: float = 1.0,
        wall: Callable[[], float] = _time.monotonic,
        sleep: Callable[[float], None] = _time.sleep,
        tick: float = 0.05,
        max_step: float = 0.5,
        on_error: Callable[[BaseException], None] | None = None,
    ) -> None:
        self.mission = mission
        self._speed = _speed(speed)
        self.wall = wall
        self.sleep = sleep
        if not tick > 0 or not max_step > 0:
            raise ValueError("tick: tick and max_step must be > 0")
        self.tick_seconds = float(tick)
        self.max_step = float(max_step)
        self.on_error = on_error
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last: float | None = None
        self._paused = False
        self.error: BaseException | None = None
        mission.speed = self._speed
        mission.paused = False

    # ------------------------------------------------------------------ controls

    @property
    def speed(self) -> float:
        """Mission seconds per wall second."""
        return self._speed

    def set_speed(self, speed: float) -> None:
        """Change the speed (> 0); takes effect at the next step.

        Raises
        ------
        ValueError
            ``speed: ...`` if not a finite number > 0.
        """
        with self._lock:
            self._speed = _speed(speed)
            self.mission.speed = self._speed

    @property
    def paused(self) -> bool:
        """Whether mission time is held."""
        return self._paused

    def pause(self) -> None:
        """Hold mission time (commands and queries still work)."""
        with self._lock:
            self._paused = True
            self.mission.paused = True
            self._last = None

    def resume(self) -> None:
        """Let mission time run again from now."""
        with self._lock:
            self._paused = False
            self.mission.paused = False
            self._last = None

    # ------------------------------------------------------------------ stepping

    def tick(self) -> float:
        """One step: advance the mission by ``speed`` x the wall time since the last step.

        Returns the mission time reached.
        """
        with self._lock:
            now = self.wall()
            last = self._last
            paused = self._paused
            speed = self._speed
        if paused:
            target = self.mission.time  # still take in commands and events
        else:
            dt = 0.0 if last is None else min(max(0.0, now - last), self.max_step)
            target = self.mission.time + speed * dt
        reached = self.mission.advance(target)
        with self._lock:
            self._last = None if self._paused else self.wall()  # time spent planning is not mission time
        return reached

    def done(self) -> bool:
        """Whether the mission ended (or was stopped)."""
        return self.mission.finished is not None or self.mission.stopped

    def run(self) -> None:
        """Step until the mission ends or :meth:`stop` is called (the thread's body)."""
        try:
            while not self._stop.is_set():
                self.tick()
                if self.done():
                    # keep taking commands and queries (they are refused politely) but no busy loop
                    self._stop.wait(self.tick_seconds * 4)
                    continue
                self.sleep(self.tick_seconds)
        except BaseException as exc:  # reported, never lost
            self.error = exc
            if self.on_error is not None:
                self.on_error(exc)

    def start(self) -> None:
        """Run :meth:`run` in a daemon thread."""
        if self._thread is not None:
            raise RuntimeError("the driver runs already")
        self._thread = threading.Thread(target=self.run, name="mission-driver", daemon=True)
        self._thread.start()

    def stop(self, timeout: float | None = 10.0) -> None:
        """Ask the thread to stop and wait for it."""
        self._stop.set()
        if self._thread is not None and timeout != 0:
            self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        """Whether the thread runs."""
        return self._thread is not None and self._thread.is_alive()
