"""The communication loop of thesis Figure 4.1: detection, tagging, policy filter.

A :class:`Pipeline` runs the operators of a :class:`~tasking.events.config.Rules`
on an event stream; every event, pushed or raised, is tagged (the tags of
its type from the registry are added to its own) and the policy manager
decides whether it reaches the supervisor. Sent events go to ``on_send``
(by default collected in :attr:`Pipeline.sent`); every event can be
appended to an :class:`~tasking.events.log.EventLog` with its sent flag.
:meth:`Pipeline.summary` counts events per type, tag and criticality, sent
and suppressed, and (with ``measure_bytes``) their JSON bytes.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from tasking.events.config import Rules
from tasking.events.engine import Engine
from tasking.events.event import Criticality, Event, event_to_json
from tasking.events.log import EventLog
from tasking.events.operators import OperatorSpec
from tasking.events.policies import PolicyManager
from tasking.events.tags import TagRegistry

__all__ = ["Pipeline", "Summary", "Tally"]

_StatKey = tuple[str, Criticality, tuple[str, ...], bool]


@dataclass(frozen=True)
class Tally:
    """Counts of one group of events.

    Attributes
    ----------
    events, sent : int
        All events of the group, and those sent.
    bytes, bytes_sent : int
        JSON bytes of all of them and of the sent ones (0 unless measured).
    """

    events: int = 0
    sent: int = 0
    bytes: int = 0
    bytes_sent: int = 0

    @property
    def suppressed(self) -> int:
        """Events of the group not sent."""
        return self.events - self.sent

    def __add__(self, other: Tally) -> Tally:
        return Tally(
            self.events + other.events,
            self.sent + other.sent,
            self.bytes + other.bytes,
            self.bytes_sent + other.bytes_sent,
        )

    def to_dict(self, with_bytes: bool) -> dict[str, int]:
        """``events``, ``sent``, ``suppressed`` (and the bytes)."""
        d = {"events": self.events, "sent": self.sent, "suppressed": self.suppressed}
        if with_bytes:
            d["bytes"] = self.bytes
            d["bytes_sent"] = self.bytes_sent
        return d


@dataclass(frozen=True)
class Summary:
    """What a pipeline processed.

    Attributes
    ----------
    total : Tally
        All events.
    by_type, by_tag, by_criticality : dict of str to Tally
        Per event type, per tag (an event counts for each of its tags) and per level.
    conflicts : tuple of str
        Event types whose policy was in conflict.
    measured_bytes : bool
        Whether the byte counts were measured.
    """

    total: Tally
    by_type: dict[str, Tally]
    by_tag: dict[str, Tally]
    by_criticality: dict[str, Tally]
    conflicts: tuple[str, ...]
    measured_bytes: bool

    @property
    def events(self) -> int:
        """All events."""
        return self.total.events

    @property
    def sent(self) -> int:
        """Events sent to the supervisor."""
        return self.total.sent

    @property
    def suppressed(self) -> int:
        """Events not sent."""
        return self.total.suppressed

    def to_dict(self) -> dict[str, Any]:
        """The JSON summary printed by ``tasking events replay --json``."""
        b = self.measured_bytes
        d: dict[str, Any] = {
            "events": self.events,
            "sent": self.sent,
            "suppressed": self.suppressed,
        }
        if b:
            d["bytes"] = {"all": self.total.bytes, "sent": self.total.bytes_sent}
        d["by_criticality"] = {k: v.to_dict(b) for k, v in self.by_criticality.items()}
        d["by_type"] = {k: v.to_dict(b) for k, v in self.by_type.items()}
        d["by_tag"] = {k: v.to_dict(b) for k, v in self.by_tag.items()}
        d["conflicts"] = list(self.conflicts)
        return d


class Pipeline:
    """Operators, tagging and policy filter on one event stream.

    Parameters
    ----------
    rules : Rules or iterable of OperatorSpec
        Operator definitions and manual tags.
    manager : PolicyManager, optional
        The policies; by default a communicative manager on a registry built
        from ``rules.tags``.
    start : float
        Initial clock of the engine.
    log : EventLog, optional
        Every event is appended with its sent flag (group appends with
        ``log.batch()`` for speed).
    on_send : callable, optional
        Receives each sent event (tagged); by default they are collected in :attr:`sent`.
    measure_bytes : bool
        Count the compact JSON bytes of every event (for bandwidth figures).

    Attributes
    ----------
    engine : Engine
    manager : PolicyManager
    sent : list of Event
        The sent events, when no ``on_send`` is given.
    """

    def __init__(
        self,
        rules: Rules | Iterable[OperatorSpec] = (),
        manager: PolicyManager | None = None,
        *,
        start: float = 0.0,
        log: EventLog | None = None,
        on_send: Callable[[Event], None] | None = None,
        measure_bytes: bool = False,
    ) -> None:
        self.rules = rules if isinstance(rules, Rules) else Rules.of(rules)
        self.manager = manager if manager is not None else PolicyManager(TagRegistry(self.rules.tags))
        self.sent: list[Event] = []
        self._on_send = on_send if on_send is not None else self.sent.append
        self._log = log
        self._measure = measure_bytes
        self._counts: dict[_StatKey, int] = {}
        self._bytes: dict[_StatKey, int] = {}
        self._decide = self.manager.decide
        self._decisions = self.manager.decisions
        sink = self._deliver_full if (log is not None or measure_bytes) else self._deliver
        self.engine = Engine(self.rules.operators, start=start, sink=sink)

    # -- driving -----------------------------------------------------------------
    def push(self, event: Event) -> None:
        """Process one event (see :meth:`Engine.push`)."""
        self.engine.push(event)

    def run(self, events: Iterable[Event]) -> None:
        """Process the events in order."""
        self.engine.run(events)

    def advance(self, until: float) -> None:
        """Move the clock (see :meth:`Engine.advance`)."""
        self.engine.advance(until)

    def finish(self, until: float | None = None) -> None:
        """End the stream (see :meth:`Engine.finish`)."""
        self.engine.finish(until)

    # -- the output stage ----------------------------------------------------------
    def _deliver(self, ev: Event) -> None:
        d = self._decisions.get((ev.type, ev.criticality, ev.tags))
        send, tags, key = d if d is not None else self._decide(ev)
        counts = self._counts
        counts[key] = counts.get(key, 0) + 1
        if send:
            self._on_send(ev if tags == ev.tags else ev.with_tags(tags))

    def _deliver_full(self, ev: Event) -> None:
        send, tags, key = self._decide(ev)
        counts = self._counts
        counts[key] = counts.get(key, 0) + 1
        tagged = ev if tags == ev.tags else ev.with_tags(tags)
        if self._measure:
            n = len(event_to_json(tagged).encode("utf-8"))
            self._bytes[key] = self._bytes.get(key, 0) + n
        if self._log is not None:
            self._log.append(tagged, sent=send)
        if send:
            self._on_send(tagged)

    # -- reporting -------------------------------------------------------------------
    def summary(self) -> Summary:
        """Counts so far per type, tag and criticality."""
        by_type: dict[str, Tally] = {}
        by_tag: dict[str, Tally] = {}
        by_crit: dict[str, Tally] = {c.label: Tally() for c in Criticality}
        total = Tally()
        conflicts: dict[str, None] = {}
        for key, n in self._counts.items():
            etype, crit, tags, send = key
            nb = self._bytes.get(key, 0)
            t = Tally(n, n if send else 0, nb, nb if send else 0)
            total = total + t
            by_type[etype] = by_type.get(etype, Tally()) + t
            by_crit[crit.label] = by_crit[crit.label] + t
            for tag in tags:
                by_tag[tag] = by_tag.get(tag, Tally()) + t
            if self.manager.evaluate(etype, crit, tags).conflict:
                conflicts[etype] = None
        return Summary(
            total=total,
            by_type=dict(sorted(by_type.items())),
            by_tag=dict(sorted(by_tag.items())),
            by_criticality=by_crit,
            conflicts=tuple(sorted(conflicts)),
            measured_bytes=self._measure,
        )
