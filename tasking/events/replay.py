"""Offline replay of a recorded event stream (``tasking events replay``).

A stream is a JSON-lines file: one event object per line (the format of
:func:`~tasking.events.event.event_to_json`), in time order; blank lines
are skipped. The replay runs it through the rules' operators, the tagging
and the policy manager, starting the clock at the first event and closing
the stream at the last one (or at ``until``), and reports what would have
reached the supervisor.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from tasking.events.config import Rules
from tasking.events.errors import EventError
from tasking.events.event import Event, event_from_json, event_to_json
from tasking.events.pipeline import Pipeline, Summary
from tasking.events.policies import Conflict, PolicyManager, PolicySet, RecordedAnswers
from tasking.events.tags import TagRegistry

__all__ = ["ReplayResult", "iter_stream", "read_stream", "replay", "write_stream"]


def iter_stream(path: str | Path) -> Iterator[Event]:
    """The events of a JSON-lines file, checked to be in time order.

    Raises
    ------
    EventError
        Naming the file, the line and the field (``stream.jsonl line 4: time: ...``).
    """
    p = Path(path)
    try:
        fh = p.open(encoding="utf-8")
    except OSError as exc:
        raise EventError(str(p), f"cannot be read ({exc.strerror or exc})") from None
    last: float | None = None
    with fh:
        for n, line in enumerate(_lines(fh, p), start=1):
            if not line.strip():
                continue
            where = f"{p} line {n}"
            try:
                ev = event_from_json(line)
            except EventError as exc:
                raise EventError(f"{where}: {exc.field}", exc.problem) from None
            if last is not None and ev.time < last:
                raise EventError(f"{where}: time", f"{ev.time:g} is before the previous event's {last:g}")
            last = ev.time
            yield ev


def _lines(fh: TextIO, p: Path) -> Iterator[str]:
    """The file's lines; bytes that are not UTF-8 are a named error, not a traceback."""
    n = 0
    try:
        for n, line in enumerate(fh, start=1):  # noqa: B007 - n names the bad line below
            yield line
    except UnicodeDecodeError:
        raise EventError(f"{p} line {n + 1}", "is not UTF-8 text") from None


def read_stream(path: str | Path) -> list[Event]:
    """All events of a JSON-lines file (see :func:`iter_stream`)."""
    return list(iter_stream(path))


def write_stream(path: str | Path, events: Iterable[Event]) -> int:
    """Write events as JSON lines; returns how many."""
    n = 0
    with Path(path).open("w", encoding="utf-8") as fh:
        for ev in events:
            fh.write(event_to_json(ev) + "\n")
            n += 1
    return n


@dataclass(frozen=True)
class ReplayResult:
    """The outcome of a replay.

    Attributes
    ----------
    sent : tuple of Event
        The events that would reach the supervisor, tagged, in order.
    summary : Summary
    asked : tuple of Conflict
        Conflicts put to the (recorded) supervisor in ``ask`` mode.
    """

    sent: tuple[Event, ...]
    summary: Summary
    asked: tuple[Conflict, ...]


def replay(
    events: Iterable[Event],
    rules: Rules | None = None,
    policies: PolicySet | None = None,
    *,
    start: float | None = None,
    until: float | None = None,
) -> ReplayResult:
    """Run ``events`` through the operators, tagging and policies.

    Parameters
    ----------
    events : iterable of Event
        In time order.
    rules : Rules, optional
        No operators and automatic tags only if omitted.
    policies : PolicySet, optional
        Communicative, no policies if omitted. In ``ask`` mode the set's
        recorded ``answers`` play the supervisor.
    start : float, optional
        Initial clock; the first event's time by default.
    until : float, optional
        End of the stream; the last event's time by default. Timeouts due by
        then (inclusive) fire.

    Examples
    --------
    >>> from tasking.events import load_policies, load_rules, read_stream
    >>> res = replay(read_stream("instances/events/soccer_referee.jsonl"),
    ...              load_rules("instances/events/soccer_rules.json"),
    ...              load_policies("instances/events/soccer_policies.json"))
    >>> res.summary.events, res.summary.sent
    (160, 33)
    """
    evs = list(events)
    rules = rules if rules is not None else Rules()
    pset = policies if policies is not None else PolicySet()
    resolver = RecordedAnswers(dict(pset.answers))
    manager = PolicyManager.from_set(pset, TagRegistry(rules.tags), resolver=resolver)
    t0 = start if start is not None else (evs[0].time if evs else 0.0)
    pipe = Pipeline(rules, manager, start=t0, measure_bytes=True)
    pipe.run(evs)
    pipe.finish(until)
    return ReplayResult(tuple(pipe.sent), pipe.summary(), tuple(resolver.asked))
