"""Sign-of-life watchdog (thesis 4.2.1).

Robots send a minimalistic sign-of-life event at a known period. When a
robot's sign has been missing for longer than ``factor`` times its period,
the watchdog raises a warning (by default ``signOfLife.missing``) for that
robot, once per silence; optionally an information event when the sign
comes back. Robots listed in ``periods`` are expected from the engine's
start; others are watched from their first sign.
"""

from __future__ import annotations

from collections.abc import Mapping
from collections.abc import Sequence as Seq
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from tasking.events.errors import EventError, check_name, check_number, check_positive
from tasking.events.event import Criticality, Event, Params, check_event_type, make_event
from tasking.events.operators import OperatorSpec, Runtime, _jsonable

if TYPE_CHECKING:
    from tasking.events.engine import Host

__all__ = ["SignOfLife"]


@dataclass(frozen=True, kw_only=True)
class SignOfLife(OperatorSpec):
    """Watchdog on the sign-of-life events of each robot.

    Parameters
    ----------
    event : str
        The sign-of-life type (``signOfLife``).
    period : float
        Default period of the signs, > 0.
    factor : float
        The warning is raised after ``factor * period`` without a sign (>= 1).
    periods : tuple of (robot, period)
        Per-robot periods (an object ``{robot: period}`` in files); these
        robots are expected from the start.
    restored : str, optional
        Type of the information event raised when a missing robot's sign
        returns; none by default.

    Notes
    -----
    The warning's robot is the silent robot, its time the deadline; its
    parameters are ``last_seen`` (``None`` if never seen), ``period``,
    ``factor`` and ``silence`` (deadline minus last sign, or minus the start).
    """

    kind: ClassVar[str] = "watchdog"

    output: str = "signOfLife.missing"
    criticality: Criticality = Criticality.WARNING
    event: str = "signOfLife"
    period: float = 1.0
    factor: float = 3.0
    periods: tuple[tuple[str, float], ...] = ()
    restored: str | None = None

    def _check(self) -> None:
        check_event_type(self.event, "event")
        self._set("period", check_positive(self.period, "period"))
        f = check_number(self.factor, "factor")
        if f < 1:
            raise EventError("factor", f"must be >= 1 (a multiple of the period), got {f:g}")
        self._set("factor", f)
        per = self.periods
        items: list[Any]
        if isinstance(per, Mapping):
            items = list(per.items())
        elif isinstance(per, Seq) and not isinstance(per, str):
            items = list(per)
        else:
            raise EventError("periods", "must be an object {robot: period}")
        out: list[tuple[str, float]] = []
        for item in items:
            if not isinstance(item, Seq) or isinstance(item, str) or len(item) != 2:
                raise EventError("periods", f"entries must be robot: period, got {item!r}")
            robot = check_name(item[0], "periods")
            out.append((robot, check_positive(item[1], f"periods.{robot}")))
        self._set("periods", tuple(out))
        if self.restored is not None:
            check_event_type(self.restored, "restored")
            if self.restored == self.event:
                raise EventError("restored", "must differ from the sign-of-life type")

    def _field_json(self, name: str, value: Any) -> Any:
        if name == "periods":
            return dict(value)
        return _jsonable(value)

    def inputs(self) -> tuple[str, ...]:
        """The sign-of-life type."""
        return (self.event,)

    def outputs(self) -> tuple[str, ...]:
        """The warning type and the restored type, if any."""
        return (self.output,) if self.restored is None else (self.output, self.restored)

    def build(self, engine: Host) -> None:
        """Arm the expected robots at the engine's start and subscribe."""
        rt = _WatchdogRuntime(self, engine)
        engine.subscribe(self.event, rt.on_event)


class _WatchdogRuntime(Runtime):
    __slots__ = ("_default", "_factor", "_gen", "_last", "_missing", "_periods", "_restored")

    def __init__(self, spec: SignOfLife, engine: Host) -> None:
        super().__init__(spec, engine)
        self._default = spec.period
        self._factor = spec.factor
        self._periods = dict(spec.periods)
        self._restored = spec.restored
        self._last: dict[str, float] = {}
        self._gen: dict[str, int] = {}
        self._missing: set[str] = set()
        for robot in self._periods:
            self._arm(robot, engine.start)

    def _arm(self, robot: str, since: float) -> None:
        gen = self._gen.get(robot, 0) + 1
        self._gen[robot] = gen
        deadline = since + self._factor * self._periods.get(robot, self._default)
        self._engine.schedule(deadline, lambda d: self._timeout(robot, gen, d))

    def on_event(self, ev: Event) -> None:
        r = ev.robot
        if r in self._missing:
            self._missing.discard(r)
            if self._restored is not None:
                self._engine.emit(_restored_event(self._restored, ev, self._last.get(r)))
        self._last[r] = ev.time
        self._arm(r, ev.time)

    def _timeout(self, robot: str, gen: int, deadline: float) -> None:
        if self._gen.get(robot) != gen or robot in self._missing:
            return
        self._missing.add(robot)
        last = self._last.get(robot)
        since = self._engine.start if last is None else last
        self.raise_event(
            deadline,
            robot,
            None,
            (),
            {
                "last_seen": last,
                "period": self._periods.get(robot, self._default),
                "factor": self._factor,
                "silence": deadline - since,
            },
        )


def _restored_event(kind: str, ev: Event, last: float | None) -> Event:
    params = Params._trusted({"last_seen": last, "silence": None if last is None else ev.time - last})
    return make_event(kind, ev.time, ev.robot, Criticality.INFORMATION, (), None, (ev,), None, params)
