"""Windowed operators: and, count, collection (thesis 4.1.3).

Time windows are closed: an event at ``t - within`` still counts at ``t``.
"""

from __future__ import annotations

import warnings
from collections import deque
from collections.abc import Mapping
from collections.abc import Sequence as Seq
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

from tasking.events.errors import EventError, check_int, check_non_negative
from tasking.events.event import Event, ParamValue, check_event_type
from tasking.events.operators import OperatorSpec, Runtime, _jsonable, event_types

if TYPE_CHECKING:
    from tasking.events.engine import Host

__all__ = ["And", "Count", "Gather"]


def _by_time(events: list[Event]) -> tuple[Event, ...]:
    return tuple(sorted(events, key=lambda e: e.time))


# --------------------------------------------------------------------------- and
@dataclass(frozen=True, kw_only=True)
class And(OperatorSpec):
    """And: raise an event whenever all ``events`` have occurred within ``within``, in any order.

    On each arrival of one of the types, the latest occurrence of every type
    is looked at; if those within ``within`` of the arrival (the arrival
    included) are at least ``min_count`` types (default: all of them), an
    event is raised with those occurrences as sub-events (in time order) and
    the parameter ``count``. Occurrences are not consumed: periodic inputs
    raise the conjunction periodically, as long as it holds.
    ``min_count=k`` is "at least k of the n" (the ladder's 3 of 4 contacts).
    """

    kind: ClassVar[str] = "and"

    events: tuple[str, ...]
    within: float
    min_count: int | None = None

    def _check(self) -> None:
        self._set("events", event_types(self.events, "events", minimum=2))
        if len(set(self.events)) != len(self.events):
            raise EventError("events", "lists an event type twice (use a collection for repeats)")
        self._set("within", check_non_negative(self.within, "within"))
        if self.min_count is not None:
            check_int(self.min_count, "min_count", minimum=1)
            if self.min_count > len(self.events):
                raise EventError("min_count", f"{self.min_count} exceeds the {len(self.events)} event types")

    def inputs(self) -> tuple[str, ...]:
        """The conjuncts."""
        return self.events

    def build(self, engine: Host) -> None:
        """Subscribe a fresh state to every conjunct."""
        rt = _AndRuntime(self, engine)
        for t in self.events:
            engine.subscribe(t, rt.on_event)


class _AndRuntime(Runtime):
    __slots__ = ("_latest", "_need", "_types", "_within")

    def __init__(self, spec: And, engine: Host) -> None:
        super().__init__(spec, engine)
        self._types = spec.events
        self._within = spec.within
        self._need = len(spec.events) if spec.min_count is None else spec.min_count
        self._latest: dict[str, Event] = {}

    def on_event(self, ev: Event) -> None:
        latest = self._latest
        latest[ev.type] = ev
        if len(latest) < self._need:
            return
        t = ev.time
        w = self._within
        parts = [e for e in latest.values() if t - e.time <= w]
        if len(parts) >= self._need:
            self.raise_event(t, ev.robot, ev.location, _by_time(parts), {"count": len(parts)})


# --------------------------------------------------------------------------- count
def _default_label(event_type: str) -> str:
    return event_type.replace(".", "_").replace("-", "_")


@dataclass(frozen=True, kw_only=True)
class Count(OperatorSpec):
    """Count the occurrences of ``events`` over a sliding window.

    The window is either a timespan (``within``: the occurrences in
    ``[t - within, t]``) or the ``last`` n occurrences of any of the types.
    Without ``at_least``, an event is raised at every arrival with the
    counts; with ``at_least=n``, one is raised when the count reaches n
    (it re-arms once the count has dropped below n again).

    ``events`` may also be given as an object ``{label: type}``; the labels
    name the per-type counts in the output parameters (by default the type
    with ``.`` replaced by ``_``). Parameters of the output: ``count`` (all
    types) and one count per label. The sub-event is the arriving event.
    """

    kind: ClassVar[str] = "count"

    events: tuple[str, ...]
    labels: tuple[str, ...] = ()
    within: float | None = None
    last: int | None = None
    at_least: int | None = None

    def _check(self) -> None:
        if isinstance(self.events, Mapping):
            if self.labels:
                raise EventError("labels", "give labels either as the keys of events or here")
            self._set("labels", tuple(self.events.keys()))
            self._set("events", tuple(self.events.values()))
        self._set("events", event_types(self.events, "events", minimum=1))
        if len(set(self.events)) != len(self.events):
            raise EventError("events", "lists an event type twice")
        labels = tuple(self.labels) if self.labels else tuple(_default_label(t) for t in self.events)
        if len(labels) != len(self.events):
            raise EventError("labels", f"needs {len(self.events)} labels, got {len(labels)}")
        for i, lab in enumerate(labels):
            if not isinstance(lab, str) or not lab.isidentifier() or lab == "count":
                raise EventError(f"labels[{i}]", f"must be an identifier other than 'count', got {lab!r}")
        if len(set(labels)) != len(labels):
            raise EventError("labels", "lists a label twice")
        self._set("labels", labels)
        if (self.within is None) == (self.last is None):
            raise EventError("within", "give exactly one of within (a timespan) and last (a number)")
        if self.within is not None:
            self._set("within", check_non_negative(self.within, "within"))
        if self.last is not None:
            check_int(self.last, "last", minimum=1)
        if self.at_least is not None:
            check_int(self.at_least, "at_least", minimum=1)

    def to_dict(self) -> dict[str, Any]:
        """The rules-file object; ``events`` is ``{label: type}`` when the labels are not the defaults."""
        d = super().to_dict()
        d.pop("labels", None)
        if self.labels != tuple(_default_label(t) for t in self.events):
            d["events"] = dict(zip(self.labels, self.events, strict=True))
        return d

    def inputs(self) -> tuple[str, ...]:
        """The counted types."""
        return self.events

    def build(self, engine: Host) -> None:
        """Subscribe a fresh state to the counted types."""
        rt = _CountRuntime(self, engine)
        for t in self.events:
            engine.subscribe(t, rt.on_event)


class _CountRuntime(Runtime):
    __slots__ = ("_at_least", "_counts", "_index", "_labels", "_last", "_window", "_within")

    def __init__(self, spec: Count, engine: Host) -> None:
        super().__init__(spec, engine)
        self._index = {t: i for i, t in enumerate(spec.events)}
        self._labels = spec.labels
        self._counts = [0] * len(spec.events)
        self._within = spec.within
        self._last = spec.last
        self._at_least = spec.at_least
        self._window: deque[tuple[float, int]] = deque()

    def on_event(self, ev: Event) -> None:
        t = ev.time
        window = self._window
        counts = self._counts
        w = self._within
        if w is not None:
            while window and t - window[0][0] > w:
                counts[window.popleft()[1]] -= 1
        before = len(window)
        k = self._index[ev.type]
        window.append((t, k))
        counts[k] += 1
        last = self._last
        if last is not None and len(window) > last:
            counts[window.popleft()[1]] -= 1
        n = len(window)
        at_least = self._at_least
        if at_least is not None and not before < at_least <= n:
            return
        params: dict[str, ParamValue] = {"count": n}
        for lab, c in zip(self._labels, counts, strict=True):
            params[lab] = c
        self.raise_event(t, ev.robot, ev.location, (ev,), params)


# --------------------------------------------------------------------------- collection
@dataclass(frozen=True, kw_only=True)
class Gather(OperatorSpec):
    """The collection operator (kind ``collection``): a multiset of events, e.g. four legs and a seat.

    That is ``{E3, E3, E3, E3, E4}``.

    ``require`` gives the number of occurrences of each type (an object
    ``{type: n}`` or a list in which a type may repeat). When all are there
    an event is raised with the earliest occurrences that complete it as
    sub-events; they are consumed, surplus occurrences wait for the next
    collection. With ``within``, occurrences older than ``within`` before
    the arrival are dropped. Parameter of the output: ``count``.
    """

    kind: ClassVar[str] = "collection"

    require: tuple[tuple[str, int], ...]
    within: float | None = None

    def _check(self) -> None:
        req = self.require
        pairs: list[tuple[Any, Any]]
        if isinstance(req, Mapping):
            pairs = list(req.items())
        elif isinstance(req, Seq) and not isinstance(req, str):
            pairs = []
            for i, item in enumerate(req):
                if isinstance(item, str):
                    pairs.append((item, 1))
                elif isinstance(item, Seq) and len(item) == 2:
                    pairs.append((item[0], item[1]))
                else:
                    raise EventError(f"require[{i}]", f"must be an event type, got {item!r}")
        else:
            raise EventError("require", "must be an object {type: count} or a list of types")
        merged: dict[str, int] = {}
        for t, n in pairs:
            check_event_type(t, f"require.{t}")
            merged[t] = merged.get(t, 0) + check_int(n, f"require.{t}", minimum=1)
        if not merged:
            raise EventError("require", "needs at least one event type")
        self._set("require", tuple(merged.items()))
        if self.within is not None:
            self._set("within", check_non_negative(self.within, "within"))

    def _field_json(self, name: str, value: Any) -> Any:
        if name == "require":
            return dict(value)
        return _jsonable(value)

    def inputs(self) -> tuple[str, ...]:
        """The collected types."""
        return tuple(t for t, _ in self.require)

    def build(self, engine: Host) -> None:
        """Subscribe a fresh state to the collected types."""
        rt = _CollectionRuntime(self, engine)
        for t, _ in self.require:
            engine.subscribe(t, rt.on_event)


class _CollectionRuntime(Runtime):
    __slots__ = ("_bufs", "_need", "_within")

    def __init__(self, spec: Gather, engine: Host) -> None:
        super().__init__(spec, engine)
        self._need = spec.require
        self._bufs: dict[str, deque[Event]] = {t: deque() for t, _ in spec.require}
        self._within = spec.within

    def on_event(self, ev: Event) -> None:
        bufs = self._bufs
        t = ev.time
        w = self._within
        if w is not None:
            for buf in bufs.values():
                while buf and t - buf[0].time > w:
                    buf.popleft()
        bufs[ev.type].append(ev)
        for typ, n in self._need:
            if len(bufs[typ]) < n:
                return
        parts: list[Event] = []
        for typ, n in self._need:
            buf = bufs[typ]
            parts.extend(buf.popleft() for _ in range(n))
        self.raise_event(t, ev.robot, ev.location, _by_time(parts), {"count": len(parts)})


def __getattr__(name: str) -> Any:
    """``Collection``: the deprecated name of :class:`Gather` (it shadowed ``collections.abc.Collection``)."""
    if name == "Collection":
        warnings.warn(
            f"{__name__}.Collection is deprecated: use Gather (the name shadows collections.abc.Collection)",
            DeprecationWarning,
            stacklevel=2,
        )
        return Gather
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
