"""The event-time engine that runs the operators (thesis 4.1.3).

The engine has an explicit clock: it only moves when an event is pushed
(to the event's time) or when :meth:`Engine.advance` is called. Events must
arrive in time order. Timeouts (a negation, a sequence whose second event
must be absent, the sign-of-life watchdog) are timers with a deadline; a
timer fires once the clock has moved *past* its deadline, i.e. when an event
with a later time arrives or :meth:`Engine.advance` goes beyond it, because
until then an event at exactly the deadline can still come. The output event
of a timer carries the deadline as its time. :meth:`Engine.finish` closes
the stream and fires the timers due at its end time inclusive.

Delivery is breadth-first: an event is given to every operator subscribed to
its type, in the order the operators were defined, and the events they raise
are queued and delivered afterwards, in the order they were raised. All of
this is deterministic, so the output does not depend on how the stream is
split into :meth:`Engine.push` and :meth:`Engine.advance` calls.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Protocol

from tasking.events.errors import EventError, check_number
from tasking.events.event import Event

if TYPE_CHECKING:
    from tasking.events.operators import OperatorSpec

__all__ = ["Engine", "Host"]

Handler = Callable[[Event], None]
TimerCallback = Callable[[float], None]


class Host(Protocol):
    """What a running operator uses of its engine."""

    @property
    def start(self) -> float:
        """Time from which the operator's timeouts are armed."""
        ...

    @property
    def clock(self) -> float:
        """Current event time."""
        ...

    def subscribe(self, event_type: str, handler: Handler) -> None:
        """Call ``handler`` with every event of ``event_type``."""
        ...

    def emit(self, event: Event) -> None:
        """Queue a raised event."""
        ...

    def schedule(self, deadline: float, callback: TimerCallback) -> None:
        """Call ``callback(deadline)`` once the clock passes ``deadline``."""
        ...


class _RobotHost:
    """The host of one robot's copy of a ``per_robot`` operator."""

    __slots__ = ("_engine", "_start", "subs")

    def __init__(self, engine: Engine) -> None:
        self._engine = engine
        self._start = engine.clock
        self.subs: dict[str, list[Handler]] = {}

    @property
    def start(self) -> float:
        return self._start

    @property
    def clock(self) -> float:
        return self._engine.clock

    def subscribe(self, event_type: str, handler: Handler) -> None:
        self.subs.setdefault(event_type, []).append(handler)

    def emit(self, event: Event) -> None:
        self._engine.emit(event)

    def schedule(self, deadline: float, callback: TimerCallback) -> None:
        self._engine.schedule(deadline, callback)


class _PerRobot:
    """Dispatches a ``per_robot`` operator's inputs to one copy of its state per robot.

    A robot's copy is created at its first event, with that time as its start.
    """

    __slots__ = ("_copies", "_engine", "_spec")

    def __init__(self, spec: OperatorSpec, engine: Engine) -> None:
        self._spec = spec
        self._engine = engine
        self._copies: dict[str, dict[str, list[Handler]]] = {}
        for t in spec.inputs():
            engine.subscribe(t, self._handler(t))

    def _handler(self, event_type: str) -> Handler:
        def dispatch(ev: Event) -> None:
            subs = self._copies.get(ev.robot)
            if subs is None:
                host = _RobotHost(self._engine)
                self._spec.build(host)
                subs = self._copies[ev.robot] = host.subs
            for h in subs.get(event_type, ()):
                h(ev)

        return dispatch


class Engine:
    """Runs operator definitions on an event stream.

    Parameters
    ----------
    operators : iterable of OperatorSpec
        The definitions; each gets fresh state in this engine.
    start : float
        Initial clock; timeouts that need no first event (a negation, the
        watchdog's expected robots) are armed from here.
    sink : callable, optional
        Receives every event in processing order, the pushed ones and the
        raised ones. By default they are collected in :attr:`events`.

    Attributes
    ----------
    events : list of Event
        Every event processed, when no ``sink`` is given.
    """

    def __init__(
        self,
        operators: Iterable[OperatorSpec] = (),
        *,
        start: float = 0.0,
        sink: Handler | None = None,
    ) -> None:
        self._start = check_number(start, "start")
        self._clock = self._start
        self._subs: dict[str, list[Handler]] = {}
        self._timers: list[tuple[float, int, TimerCallback]] = []
        self._seq = 0
        self._queue: list[Event] = []
        self._closed = False
        self.events: list[Event] = []
        self._sink: Handler = self.events.append if sink is None else sink
        self.operators: tuple[OperatorSpec, ...] = tuple(operators)
        for spec in self.operators:
            if spec.per_robot:
                _PerRobot(spec, self)
            else:
                spec.build(self)

    @property
    def clock(self) -> float:
        """Current event time."""
        return self._clock

    @property
    def start(self) -> float:
        """The initial clock."""
        return self._start

    # -- used by the operators -------------------------------------------------
    def subscribe(self, event_type: str, handler: Handler) -> None:
        """Call ``handler`` with every event of ``event_type`` (in subscription order)."""
        self._subs.setdefault(event_type, []).append(handler)

    def emit(self, event: Event) -> None:
        """Queue an event raised by an operator; it is delivered after the current one."""
        self._queue.append(event)

    def schedule(self, deadline: float, callback: TimerCallback) -> None:
        """Call ``callback(deadline)`` once the clock passes ``deadline``."""
        self._seq += 1
        heapq.heappush(self._timers, (deadline, self._seq, callback))

    # -- driving the clock -----------------------------------------------------
    def push(self, event: Event) -> None:
        """Process one event; its time must not be before the clock.

        Raises
        ------
        EventError
            ``time`` if the event is older than the clock or the engine is finished.
        """
        t = event.time
        if t < self._clock or self._closed:
            self._refuse(event)
        timers = self._timers
        if timers and timers[0][0] < t:
            self._fire(t, inclusive=False)
        self._clock = t
        self._sink(event)
        handlers = self._subs.get(event.type)
        if handlers is not None:
            try:
                for h in handlers:
                    h(event)
            except BaseException:
                self._queue.clear()
                raise
            if self._queue:
                self._drain()

    def run(self, events: Iterable[Event]) -> None:
        """Push every event of ``events`` in order."""
        push = self.push
        for ev in events:
            push(ev)

    def advance(self, until: float) -> None:
        """Move the clock to ``until``, firing the timers with a deadline before it."""
        until = check_number(until, "until")
        if until < self._clock or self._closed:
            raise EventError(
                "until",
                f"{until:g} is before the clock {self._clock:g}"
                if not self._closed
                else "the engine is finished",
            )
        if self._timers and self._timers[0][0] < until:
            self._fire(until, inclusive=False)
        self._clock = until

    def finish(self, until: float | None = None) -> None:
        """End the stream at ``until`` (default: the clock) and fire the timers due by then.

        Timers with a deadline equal to the end time fire too, as no further
        event can arrive. Afterwards the engine accepts no more events.
        """
        end = self._clock if until is None else check_number(until, "until")
        if end < self._clock:
            raise EventError("until", f"{end:g} is before the clock {self._clock:g}")
        self._fire(end, inclusive=True)
        self._clock = end
        self._closed = True

    @property
    def pending_timers(self) -> int:
        """Number of scheduled timers (including ones already cancelled by their operator)."""
        return len(self._timers)

    # -- internals -------------------------------------------------------------
    def _refuse(self, event: Event) -> None:
        if self._closed:
            raise EventError("time", "the engine is finished; no more events")
        raise EventError(
            "time",
            f"event {event.type} at {event.time:g} is before the clock {self._clock:g} "
            "(events must come in time order)",
        )

    def _fire(self, t: float, *, inclusive: bool) -> None:
        timers = self._timers
        pop = heapq.heappop
        while timers and (timers[0][0] < t or (inclusive and timers[0][0] <= t)):
            deadline, _, callback = pop(timers)
            self._clock = deadline
            try:
                callback(deadline)
            except BaseException:
                self._queue.clear()
                raise
            if self._queue:
                self._drain()

    def _drain(self) -> None:
        queue = self._queue
        subs = self._subs
        sink = self._sink
        i = 0
        try:
            while i < len(queue):
                ev = queue[i]
                i += 1
                sink(ev)
                handlers = subs.get(ev.type)
                if handlers is not None:
                    for h in handlers:
                        h(ev)
        finally:
            queue.clear()
