"""Operator definitions: the common base, the variable change and the stateless operators.

Every operator is declared by an immutable *definition* (a frozen
dataclass, a "spec") that can be written in code or loaded from a rules
file (:mod:`tasking.events.config`); :meth:`OperatorSpec.build` gives it
fresh state inside an :class:`~tasking.events.engine.Engine`. The output
event of every operator has the definition's ``output`` type,
``criticality``, ``tags`` and ``text``, the time and robot of the event
that completed it (the deadline for timeouts), and its constituents as
``sub_events``.

This module holds the base class, :class:`Change` (variable change; it
keeps the last value of each variable, per robot or shared) and the
stateless :class:`Or` and :class:`Filter`; the windowed operators are in
:mod:`tasking.events.windows`, the sequences and negation in
:mod:`tasking.events.sequence`, the sign-of-life watchdog in
:mod:`tasking.events.watchdog`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from collections.abc import Sequence as Seq
from dataclasses import MISSING, dataclass, fields
from typing import TYPE_CHECKING, Any, ClassVar

from tasking.events.errors import EventError, check_bool, check_non_negative, check_number
from tasking.events.event import (
    Criticality,
    Event,
    Params,
    ParamValue,
    check_event_type,
    check_tag,
    freeze_value,
)
from tasking.events.expr import Expression

if TYPE_CHECKING:
    from tasking.events.engine import Host

__all__ = ["Change", "Filter", "OperatorSpec", "Or"]


def event_types(value: Any, name: str, *, minimum: int = 1) -> tuple[str, ...]:
    """One type or a list of types, as a tuple of checked types."""
    if isinstance(value, str):
        value = (value,)
    if not isinstance(value, Seq) or isinstance(value, str):
        raise EventError(name, f"must be an event type or a list of them, got {value!r}")
    out = tuple(check_event_type(v, f"{name}[{i}]", leaf=f"{name}[{i}]") for i, v in enumerate(value))
    if len(out) < minimum:
        raise EventError(name, f"needs at least {minimum} event type(s), got {len(out)}")
    return out


def expression(value: Any, name: str) -> Expression:
    """An :class:`Expression` from its source (errors named ``name``)."""
    if isinstance(value, Expression):
        return value
    try:
        return Expression(value)
    except EventError as exc:
        raise EventError(name, exc.problem) from None


def _jsonable(value: Any) -> Any:
    if isinstance(value, Criticality):
        return value.label
    if isinstance(value, Expression):
        return value.source
    if isinstance(value, tuple):
        return [_jsonable(v) for v in value]
    return value


@dataclass(frozen=True, kw_only=True)
class OperatorSpec:
    """Base of the operator definitions.

    Parameters
    ----------
    output : str
        Type of the raised events.
    criticality : Criticality
        Criticality of the raised events (``information`` by default).
    tags : tuple of str
        Tags attached to every raised event.
    text : str, optional
        Parameterised text of the raised events; ``{name}`` placeholders refer
        to the parameters the operator sets.
    per_robot : bool
        Keep separate state for each robot: only events of the same robot
        are combined (the stuck detection of one robot must not be
        cancelled by another robot moving).
    """

    kind: ClassVar[str] = ""

    output: str
    criticality: Criticality = Criticality.INFORMATION
    tags: tuple[str, ...] = ()
    text: str | None = None
    per_robot: bool = False

    def __post_init__(self) -> None:
        owner = f"{self.kind} {self.output!r}"
        try:
            check_event_type(self.output, "output")
            self._set("criticality", Criticality.parse(self.criticality))
            tags = self.tags
            if isinstance(tags, str) or not isinstance(tags, Seq):
                raise EventError("tags", f"must be a list of tags, got {tags!r}")
            self._set("tags", tuple(check_tag(t, f"tags[{i}]") for i, t in enumerate(tags)))
            if len(set(self.tags)) != len(self.tags):
                raise EventError("tags", "lists a tag twice")
            if self.text is not None and not isinstance(self.text, str):
                raise EventError("text", f"must be a string, got {self.text!r}")
            check_bool(self.per_robot, "per_robot")
            self._check()
            if self.output in self.inputs():
                raise EventError("output", f"{self.output!r} is also an input of this operator")
        except EventError as exc:
            raise EventError(f"{owner}.{exc.leaf}", exc.problem, leaf=exc.leaf) from None

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)

    def _check(self) -> None:
        """Validate and normalise the operator's own fields (raise with the bare field name)."""

    def inputs(self) -> tuple[str, ...]:
        """The event types this operator listens to."""
        raise NotImplementedError

    def outputs(self) -> tuple[str, ...]:
        """The event types this operator raises."""
        return (self.output,)

    def build(self, engine: Host) -> None:
        """Create the operator's state in ``engine`` and subscribe it to its inputs."""
        raise NotImplementedError

    # -- JSON ------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The definition as a rules-file object (``op`` first, defaults left out)."""
        d: dict[str, Any] = {"op": self.kind, "output": self.output}
        common = {f.name for f in fields(OperatorSpec)}
        own = [f for f in fields(self) if f.name not in common]
        rest = [f for f in fields(self) if f.name in common and f.name != "output"]
        for f in own + rest:
            v = getattr(self, f.name)
            if f.default is not MISSING and v == f.default:
                continue
            d[f.name] = self._field_json(f.name, v)
        return d

    def _field_json(self, name: str, value: Any) -> Any:
        return _jsonable(value)

    @classmethod
    def from_dict(cls, obj: Mapping[str, Any], where: str) -> OperatorSpec:
        """Build the definition from a rules-file object (``op`` already checked)."""
        names = {f.name for f in fields(cls)}
        extra = sorted(k for k in obj if k != "op" and k not in names)
        if extra:
            raise EventError(f"{where}.{extra[0]}", f"unknown field for op {cls.kind!r}")
        for f in fields(cls):
            if f.default is MISSING and f.name not in obj:
                raise EventError(f"{where}.{f.name}", "is required")
        kwargs = {k: v for k, v in obj.items() if k != "op"}
        try:
            return cls(**kwargs)
        except EventError as exc:
            raise exc.reprefixed(where) from None


_new = object.__new__
_set = object.__setattr__


class Runtime:
    """Common state of a running operator: how to raise its output events."""

    __slots__ = ("_crit", "_emit", "_engine", "_out", "_tags", "_text", "where")

    def __init__(self, spec: OperatorSpec, engine: Host) -> None:
        self._engine = engine
        self._emit = engine.emit
        self._out = spec.output
        self._crit = spec.criticality
        self._tags = spec.tags
        self._text = spec.text
        self.where = f"{spec.kind} {spec.output!r}"

    def raise_event(
        self,
        time: float,
        robot: str,
        location: tuple[float, ...] | None,
        sub_events: tuple[Event, ...],
        params: Mapping[str, ParamValue],
    ) -> None:
        """Emit an output event (``params`` must hold frozen JSON values)."""
        if type(params) is dict:
            p: Params = Params._trusted(params)
        elif isinstance(params, Params):
            p = params
        else:
            p = Params(params)
        e = _new(Event)
        _set(e, "type", self._out)
        _set(e, "time", time)
        _set(e, "robot", robot)
        _set(e, "criticality", self._crit)
        _set(e, "tags", self._tags)
        _set(e, "location", location)
        _set(e, "image", None)
        _set(e, "map", None)
        _set(e, "sub_events", sub_events)
        _set(e, "text", self._text)
        _set(e, "params", p)
        self._emit(e)


# --------------------------------------------------------------------------- change
_DIRECTIONS = ("any", "increase", "decrease")
_NORMS = ("euclidean", "manhattan", "max")


def _norm(v: tuple[float, ...], kind: str) -> float:
    if kind == "euclidean":
        return math.sqrt(sum(x * x for x in v))
    if kind == "manhattan":
        return sum(abs(x) for x in v)
    return max((abs(x) for x in v), default=0.0)


@dataclass(frozen=True, kw_only=True)
class Change(OperatorSpec):
    """Variable change: raise an event when a value leaves its bounds.

    The value is a parameter of the input events (``value`` names it) or
    their ``location``; it is a number or a vector (a list of numbers).

    - ``delta`` mode: compared with a reference, the given ``reference`` or
      else the first value seen; an event is raised when the value differs
      by more than ``delta`` (for vectors: the ``norm`` of the difference),
      and the value becomes the new reference. With ``delta=0`` and
      ``direction="increase"`` every raise of the value is an event (a goal
      on the referee box's score).
    - ``threshold`` mode: an event is raised when the value (for vectors:
      its norm) crosses ``threshold``, from ``<=`` to ``>`` ("increased") or
      back ("decreased"); the side starts from ``reference`` if given, else
      from the first value.

    ``direction`` restricts scalar changes to ``increase`` or ``decrease``;
    a move the other way then just moves the reference, so an increase is
    measured from the lowest value since the last event (and a decrease
    from the highest). Vectors in delta mode are not ordered and only allow
    ``any``.
    Parameters of the output: ``value``, ``reference`` (the compared value)
    or ``threshold``, ``change`` (difference, or norm of the difference) and,
    for ordered values, ``direction`` (``increased``/``decreased``).
    """

    kind: ClassVar[str] = "change"

    input: str
    value: str = "value"
    delta: float | None = None
    threshold: float | None = None
    direction: str = "any"
    reference: float | tuple[float, ...] | None = None
    norm: str = "euclidean"

    def _check(self) -> None:
        check_event_type(self.input, "input")
        if not isinstance(self.value, str) or not self.value:
            raise EventError("value", f"must name a parameter or 'location', got {self.value!r}")
        if (self.delta is None) == (self.threshold is None):
            raise EventError("delta", "give exactly one of delta and threshold")
        if self.delta is not None:
            self._set("delta", check_non_negative(self.delta, "delta"))
        if self.threshold is not None:
            self._set("threshold", check_number(self.threshold, "threshold"))
        if self.direction not in _DIRECTIONS:
            raise EventError("direction", f"must be one of {', '.join(_DIRECTIONS)}, got {self.direction!r}")
        if self.norm not in _NORMS:
            raise EventError("norm", f"must be one of {', '.join(_NORMS)}, got {self.norm!r}")
        ref = self.reference
        if ref is not None:
            if isinstance(ref, Seq) and not isinstance(ref, str):
                if len(ref) == 0:
                    raise EventError("reference", "must be a number or a non-empty list of numbers")
                self._set("reference", tuple(check_number(x, f"reference[{i}]") for i, x in enumerate(ref)))
            else:
                self._set("reference", check_number(ref, "reference"))

    def inputs(self) -> tuple[str, ...]:
        """The input type."""
        return (self.input,)

    def build(self, engine: Host) -> None:
        """Subscribe a fresh state to the input type."""
        engine.subscribe(self.input, _ChangeRuntime(self, engine).on_event)


def _as_value(v: Any) -> float | tuple[float, ...] | None:
    """A number or a vector of numbers, else None."""
    if isinstance(v, bool):
        return None
    if isinstance(v, int | float):
        return float(v)
    if isinstance(v, tuple) and v and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v):
        return tuple(float(x) for x in v)
    return None


class _ChangeRuntime(Runtime):
    __slots__ = ("_above", "_dir", "_norm", "_ref", "_spec")

    def __init__(self, spec: Change, engine: Host) -> None:
        super().__init__(spec, engine)
        self._spec = spec
        self._dir = spec.direction
        self._norm = spec.norm
        self._ref: float | tuple[float, ...] | None = spec.reference
        self._above: bool | None = None
        if spec.threshold is not None and spec.reference is not None:
            self._above = self._magnitude(spec.reference) > spec.threshold

    def _magnitude(self, v: float | tuple[float, ...]) -> float:
        return v if isinstance(v, float) else _norm(v, self._norm)

    def _read(self, ev: Event) -> float | tuple[float, ...]:
        name = self._spec.value
        raw: Any = ev.location if name == "location" else ev.params.get(name)
        v = _as_value(raw)
        if v is None:
            what = "location" if name == "location" else f"numeric parameter {name!r}"
            raise EventError(f"{self.where}.value", f"event {ev.type} at {ev.time:g} has no {what}")
        return v

    def on_event(self, ev: Event) -> None:
        v = self._read(ev)
        spec = self._spec
        if spec.threshold is not None:
            above = self._magnitude(v) > spec.threshold
            if self._above is None:
                self._above = above
                return
            if above == self._above:
                return
            self._above = above
            direction = "increased" if above else "decreased"
            if self._dir != "any" and direction != self._dir + "d":
                return
            change = self._magnitude(v) - spec.threshold
            self.raise_event(
                ev.time,
                ev.robot,
                ev.location,
                (ev,),
                {"value": v, "threshold": spec.threshold, "change": change, "direction": direction},
            )
            return
        ref = self._ref
        if ref is None:
            self._ref = v
            return
        delta = spec.delta if spec.delta is not None else 0.0
        params: dict[str, ParamValue]
        if isinstance(v, float) and isinstance(ref, float):
            diff = v - ref
            if self._dir == "any":
                fire = abs(diff) > delta
            elif self._dir == "increase":
                fire = diff > delta
                if diff < 0:  # measure the next increase from the lowest value
                    self._ref = v
            else:
                fire = -diff > delta
                if diff > 0:  # measure the next decrease from the highest value
                    self._ref = v
            if not fire:
                return
            params = {
                "value": v,
                "reference": ref,
                "change": diff,
                "direction": "increased" if diff > 0 else "decreased",
            }
        else:
            if isinstance(v, float) or isinstance(ref, float) or len(v) != len(ref):
                raise EventError(
                    f"{self.where}.value",
                    f"event {ev.type} at {ev.time:g}: value {v!r} and reference {ref!r} "
                    "do not have the same dimension",
                )
            if self._dir != "any":
                raise EventError(f"{self.where}.direction", "vectors are not ordered; use 'any'")
            dist = _norm(tuple(a - b for a, b in zip(v, ref, strict=True)), self._norm)
            if not dist > delta:
                return
            params = {"value": v, "reference": ref, "change": dist}
        self._ref = v
        self.raise_event(ev.time, ev.robot, ev.location, (ev,), params)


# --------------------------------------------------------------------------- or
@dataclass(frozen=True, kw_only=True)
class Or(OperatorSpec):
    """Or: raise an event whenever one of ``events`` occurs.

    The output copies the input's parameters and location. With
    ``once_per_instant`` at most one event is raised per time stamp (useful
    when several alternatives complete at the same moment, as in the ladder
    example of 4.1.4).
    """

    kind: ClassVar[str] = "or"

    events: tuple[str, ...]
    once_per_instant: bool = False

    def _check(self) -> None:
        self._set("events", event_types(self.events, "events", minimum=1))
        if len(set(self.events)) != len(self.events):
            raise EventError("events", "lists an event type twice")
        check_bool(self.once_per_instant, "once_per_instant")

    def inputs(self) -> tuple[str, ...]:
        """The alternatives."""
        return self.events

    def build(self, engine: Host) -> None:
        """Subscribe a fresh state to every alternative."""
        rt = _OrRuntime(self, engine)
        for t in self.events:
            engine.subscribe(t, rt.on_event)


class _OrRuntime(Runtime):
    __slots__ = ("_last", "_once")

    def __init__(self, spec: Or, engine: Host) -> None:
        super().__init__(spec, engine)
        self._once = spec.once_per_instant
        self._last = -math.inf

    def on_event(self, ev: Event) -> None:
        if self._once:
            if ev.time == self._last:
                return
            self._last = ev.time
        self.raise_event(ev.time, ev.robot, ev.location, (ev,), ev.params)


# --------------------------------------------------------------------------- filter
@dataclass(frozen=True, kw_only=True)
class Filter(OperatorSpec):
    """Filter (selection): pass on the events that satisfy a condition, computing parameters.

    ``condition`` and the ``compute`` expressions read the input event's
    parameters (:mod:`tasking.events.expr`). The output keeps the input's
    parameters (unless ``keep_params`` is false) plus the computed ones.
    Not one of the thesis's operators; it turns counts into the soccer
    superiority events (7.3) and the kick stability ratio (4.1.4).
    """

    kind: ClassVar[str] = "filter"

    events: tuple[str, ...]
    condition: Expression | None = None
    compute: tuple[tuple[str, Expression], ...] = ()
    keep_params: bool = True

    def _check(self) -> None:
        self._set("events", event_types(self.events, "events", minimum=1))
        if self.condition is not None:
            self._set("condition", expression(self.condition, "condition"))
        comp = self.compute
        items: list[tuple[str, Any]]
        if isinstance(comp, Mapping):
            items = list(comp.items())
        elif isinstance(comp, Seq) and not isinstance(comp, str):
            items = [tuple(p) for p in comp]  # type: ignore[misc]
        else:
            raise EventError("compute", "must be an object {name: expression}")
        out: list[tuple[str, Expression]] = []
        for pair in items:
            if len(pair) != 2 or not isinstance(pair[0], str) or not pair[0].isidentifier():
                raise EventError("compute", f"entries must be name: expression, got {pair!r}")
            out.append((pair[0], expression(pair[1], f"compute.{pair[0]}")))
        self._set("compute", tuple(out))
        check_bool(self.keep_params, "keep_params")

    def _field_json(self, name: str, value: Any) -> Any:
        if name == "compute":
            return {k: e.source for k, e in value}
        return _jsonable(value)

    def inputs(self) -> tuple[str, ...]:
        """The filtered types."""
        return self.events

    def build(self, engine: Host) -> None:
        """Subscribe a fresh state to the input types."""
        rt = _FilterRuntime(self, engine)
        for t in self.events:
            engine.subscribe(t, rt.on_event)


class _FilterRuntime(Runtime):
    __slots__ = ("_compute", "_cond", "_keep")

    def __init__(self, spec: Filter, engine: Host) -> None:
        super().__init__(spec, engine)
        self._cond = spec.condition
        self._compute = spec.compute
        self._keep = spec.keep_params

    def on_event(self, ev: Event) -> None:
        env = ev.params
        if self._cond is not None and not self._cond.evaluate(env, f"{self.where}.condition"):
            return
        if not self._compute:
            params = env if self._keep else Params._trusted({})
        else:
            d: dict[str, ParamValue] = dict(env) if self._keep else {}
            for name, ex in self._compute:
                where = f"{self.where}.compute.{name}"
                d[name] = freeze_value(ex.evaluate(env, where), where)
            params = Params._trusted(d)
        self.raise_event(ev.time, ev.robot, ev.location, (ev,), params)
