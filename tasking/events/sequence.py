"""Sequence (:class:`FollowedBy`) and negation (thesis 4.1.3): the operators with timeouts.

``FollowedBy(first=E1, second=E2, within=T)`` raises when E2 occurs at most T
after E1; ``second="!E2"`` raises when E2 does *not* occur within T after E1
(the "sequence E1, ¬E2" of the stuck and kick examples), at the deadline.
``interrupt`` events cancel every open sequence. Longer sequences are
sequences of sequences: ``FollowedBy(first="run2", second="goal")`` with
``run2 = FollowedBy(first="goal", second="goal")``.

Matching is "chronicle": each ``first`` occurrence opens a match (unless
``max_pending`` are already open, then it is ignored); a ``second`` closes
the oldest open match still within its timespan and raises the event;
expired matches are dropped. An event whose type is both ``first`` and
``second`` first closes a match, then opens a new one, so ``(E, E)``
raises on every E after the first and ``((E, E), E)`` on every E that
completes three in a row.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from tasking.events.errors import (
    EventError,
    check_bool,
    check_int,
    check_name,
    check_non_negative,
    check_positive,
)
from tasking.events.event import Event, ParamValue, check_event_type
from tasking.events.expr import Expression
from tasking.events.operators import OperatorSpec, Runtime, event_types, expression

if TYPE_CHECKING:
    from tasking.events.engine import Host

__all__ = ["FollowedBy", "Negation"]

_PRUNE_AT = 32  # open matches beyond which expired ones are dropped when a new one opens


@dataclass(frozen=True, kw_only=True)
class FollowedBy(OperatorSpec):
    """The sequence operator (kind ``sequence``): ``first`` then ``second`` within a timespan.

    An ``interrupt`` event between them cancels the match.

    Parameters
    ----------
    first, second : str
        Event types; prefix ``second`` with ``!`` for "``second`` does not occur".
    within : float or Expression or str, optional
        Timespan after ``first``; a number, or an expression over the first
        event's parameters (``"0.75 / max(velocity, 0.05)"``). Required for
        a negated second; ``None`` means unbounded.
    interrupt : tuple of str
        Types that cancel every open match.
    max_pending : int, optional
        At most this many open matches; a ``first`` beyond them is ignored
        (``1`` for periodic first events, as the stuck detection).

    Notes
    -----
    Output parameters: ``within`` (the timespan of the match, when bounded)
    and, for a positive sequence, ``elapsed`` (time from first to second).
    A negated sequence raises at ``first.time + within`` with ``first`` as
    its only sub-event.
    """

    kind: ClassVar[str] = "sequence"

    first: str
    second: str
    within: float | Expression | None = None
    interrupt: tuple[str, ...] = ()
    max_pending: int | None = None

    @property
    def negated(self) -> bool:
        """Whether the second event must be absent."""
        return self.second.startswith("!")

    @property
    def second_type(self) -> str:
        """The second type without the ``!``."""
        return self.second[1:] if self.negated else self.second

    def _check(self) -> None:
        check_event_type(self.first, "first")
        if not isinstance(self.second, str):
            raise EventError("second", f"must be an event type, got {self.second!r}")
        check_event_type(self.second_type, "second")
        w = self.within
        if isinstance(w, str | Expression):
            self._set("within", expression(w, "within"))
        elif w is not None:
            self._set("within", check_non_negative(w, "within"))
        elif self.negated:
            raise EventError("within", "is required when the second event is negated")
        self._set("interrupt", event_types(self.interrupt, "interrupt", minimum=0))
        for t in self.interrupt:
            if t in (self.first, self.second_type):
                raise EventError("interrupt", f"{t!r} is also the first or second event")
        if self.max_pending is not None:
            check_int(self.max_pending, "max_pending", minimum=1)

    def inputs(self) -> tuple[str, ...]:
        """First, second and interrupting types."""
        return tuple(dict.fromkeys((self.first, self.second_type, *self.interrupt)))

    def build(self, engine: Host) -> None:
        """Subscribe a fresh state: closing handlers before opening ones."""
        rt: _SequenceRuntime = (
            _AbsenceRuntime(self, engine) if self.negated else _SequenceRuntime(self, engine)
        )
        engine.subscribe(self.second_type, rt.on_second)
        for t in self.interrupt:
            engine.subscribe(t, rt.on_interrupt)
        engine.subscribe(self.first, rt.on_first)


class _SequenceRuntime(Runtime):
    __slots__ = ("_const", "_expr", "_max", "_pending")

    def __init__(self, spec: FollowedBy, engine: Host) -> None:
        super().__init__(spec, engine)
        w = spec.within
        self._expr = w if isinstance(w, Expression) else None
        self._const: float | None = None if isinstance(w, Expression) else w
        self._max = spec.max_pending
        self._pending: list[tuple[float, Event, float | None]] = []

    def _timespan(self, first: Event) -> float | None:
        if self._expr is None:
            return self._const
        where = f"{self.where}.within"
        w = self._expr.number(first.params, where)
        if w < 0:
            raise EventError(where, f"{self._expr.source!r} gave {w:g} for the event at {first.time:g}")
        return w

    def on_first(self, ev: Event) -> None:
        pending = self._pending
        if len(pending) >= _PRUNE_AT and pending[0][0] < ev.time:
            pending[:] = [p for p in pending if p[0] >= ev.time]  # drop expired matches
        if self._max is not None and len(pending) >= self._max:
            return
        w = self._timespan(ev)
        pending.append((math.inf if w is None else ev.time + w, ev, w))

    def on_interrupt(self, ev: Event) -> None:
        self._pending.clear()

    def on_second(self, ev: Event) -> None:
        pending = self._pending
        if not pending:
            return
        t = ev.time
        if any(d < t for d, _, _ in pending):
            pending[:] = [p for p in pending if p[0] >= t]
            if not pending:
                return
        _, first, w = pending.pop(0)
        params: dict[str, ParamValue] = {"elapsed": t - first.time}
        if w is not None:
            params["within"] = w
        loc = ev.location if ev.location is not None else first.location
        self.raise_event(t, ev.robot, loc, (first, ev), params)


class _Window:
    __slots__ = ("alive", "first", "within")

    def __init__(self, first: Event, within: float) -> None:
        self.first = first
        self.within = within
        self.alive = True


class _AbsenceRuntime(_SequenceRuntime):
    __slots__ = ("_open",)

    def __init__(self, spec: FollowedBy, engine: Host) -> None:
        super().__init__(spec, engine)
        self._open: list[_Window] = []

    def on_first(self, ev: Event) -> None:
        if self._max is not None and len(self._open) >= self._max:
            return
        w = self._timespan(ev)
        assert w is not None  # checked by FollowedBy: a negated second needs a timespan
        win = _Window(ev, w)
        self._open.append(win)
        self._engine.schedule(ev.time + w, lambda deadline: self._timeout(win, deadline))

    def on_interrupt(self, ev: Event) -> None:
        for win in self._open:
            win.alive = False
        self._open.clear()

    on_second = on_interrupt  # the absent event occurred: every open window fails

    def _timeout(self, win: _Window, deadline: float) -> None:
        if not win.alive:
            return
        win.alive = False
        self._open.remove(win)
        f = win.first
        self.raise_event(deadline, f.robot, f.location, (f,), {"within": win.within})


# --------------------------------------------------------------------------- negation
@dataclass(frozen=True, kw_only=True)
class Negation(OperatorSpec):
    """Negation: raise ``¬E`` when ``event`` has not occurred for ``within``.

    The window starts at the engine's start and restarts at every
    occurrence; the event is raised at the end of the window (once per
    silence, or every ``within`` while the silence lasts with ``repeat``).
    Its robot is the robot of the last occurrence (``robot`` before the
    first); parameters ``within`` and ``since`` (time of the last occurrence
    or the start).
    """

    kind: ClassVar[str] = "not"

    event: str
    within: float
    repeat: bool = False
    robot: str = "unknown"

    def _check(self) -> None:
        check_event_type(self.event, "event")
        self._set("within", check_positive(self.within, "within"))
        check_bool(self.repeat, "repeat")
        check_name(self.robot, "robot")

    def inputs(self) -> tuple[str, ...]:
        """The watched type."""
        return (self.event,)

    def build(self, engine: Host) -> None:
        """Arm the first window at the engine's start and subscribe."""
        rt = _NegationRuntime(self, engine)
        engine.subscribe(self.event, rt.on_event)


class _NegationRuntime(Runtime):
    __slots__ = ("_gen", "_last", "_repeat", "_robot", "_within")

    def __init__(self, spec: Negation, engine: Host) -> None:
        super().__init__(spec, engine)
        self._within = spec.within
        self._repeat = spec.repeat
        self._robot = spec.robot
        self._last: Event | None = None
        self._gen = 0
        self._arm(engine.start)

    def _arm(self, since: float) -> None:
        gen = self._gen
        self._engine.schedule(since + self._within, lambda d: self._timeout(gen, d))

    def on_event(self, ev: Event) -> None:
        self._last = ev
        self._gen += 1
        self._arm(ev.time)

    def _timeout(self, gen: int, deadline: float) -> None:
        if gen != self._gen:
            return
        last = self._last
        since = last.time if last is not None else self._engine.start
        robot = last.robot if last is not None else self._robot
        self.raise_event(deadline, robot, None, (), {"within": self._within, "since": since})
        if self._repeat:
            self._engine.schedule(deadline + self._within, lambda d: self._timeout(gen, d))


def __getattr__(name: str) -> Any:
    """``Sequence``: the deprecated name of :class:`FollowedBy` (it shadowed ``collections.abc.Sequence``)."""
    if name == "Sequence":
        warnings.warn(
            f"{__name__}.Sequence is deprecated: use FollowedBy (the name shadows collections.abc.Sequence)",
            DeprecationWarning,
            stacklevel=2,
        )
        return FollowedBy
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
