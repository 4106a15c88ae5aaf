"""The ``tasking events`` command: ``replay STREAM.jsonl --rules R --policies P`` and ``import BAG``.

``tasking events import BAG --mapping MAP.json [--out STREAM.jsonl]`` is :mod:`tasking.events.bag_import`.

:func:`add_parser` adds the command to the main CLI's subparsers and
:func:`run` executes it: the sent events are printed one JSON per line,
then the summary (one JSON object ``{"summary": ...}`` with ``--json``,
else a few readable lines). Exit code 0; 1 on bad input with one line on
stderr naming the problem.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, TextIO

from tasking.events.config import load_rules
from tasking.events.errors import EventError
from tasking.events.event import event_to_json
from tasking.events.pipeline import Summary, Tally
from tasking.events.policies import load_policies
from tasking.events.replay import read_stream, replay

__all__ = ["EXIT_INPUT", "EXIT_OK", "add_parser", "run"]

EXIT_OK, EXIT_INPUT = 0, 1


def _time(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a time, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite time, got {text}")
    return v


def add_parser(subparsers: Any) -> None:
    """Add the ``events`` command (``replay`` and ``import`` subcommands) to an argparse subparsers object."""
    ev = subparsers.add_parser("events", help="event-based communication: replay recorded streams")
    sub = ev.add_subparsers(dest="events_command", required=True)
    rp = sub.add_parser(
        "replay",
        help="run a recorded event stream through operators, tags and policies",
        description="Print the events that would reach the supervisor (one JSON per line), then a summary.",
    )
    rp.add_argument("stream", type=Path, metavar="STREAM.jsonl", help="one JSON event per line")
    rp.add_argument("--rules", type=Path, default=None, metavar="RULES", help="rules file (JSON)")
    rp.add_argument("--policies", type=Path, default=None, metavar="POLICIES", help="policy set file (JSON)")
    rp.add_argument("--start", type=_time, default=None, metavar="T", help="initial clock")
    rp.add_argument("--until", type=_time, default=None, metavar="T", help="end of the stream")
    rp.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    ip = sub.add_parser(
        "import",
        help="turn a ROS 2 bag (rosbag2 SQLite3 or MCAP) into an event stream by a mapping file",
        description="Print the events (one JSON per line) or write them with --out, then a summary.",
    )
    ip.add_argument("bag", type=Path, metavar="BAG", help="rosbag2 directory, .db3 or .mcap file")
    ip.add_argument("--mapping", type=Path, required=True, metavar="MAP.json", help="topics -> events")
    ip.add_argument("--out", type=Path, default=None, metavar="STREAM.jsonl", help="write the stream here")
    ip.add_argument("--json", action="store_true", help="print the summary as one JSON object")


def _pct(part: int, whole: int) -> str:
    return f"{100.0 * part / whole:.1f} %" if whole else "-"


def _table(title: str, rows: dict[str, Tally], out: TextIO) -> None:
    if not rows:
        return
    width = max(len(k) for k in rows)
    print(f"{title}:", file=out)
    for k, t in rows.items():
        print(
            f"  {k:<{width}}  {t.events:>8} events  {t.sent:>8} sent  {t.suppressed:>8} suppressed",
            file=out,
        )


def _print_summary(s: Summary, out: TextIO) -> None:
    print(
        f"summary: {s.events} events, {s.sent} sent, {s.suppressed} suppressed; "
        f"{s.total.bytes_sent} of {s.total.bytes} bytes sent ({_pct(s.total.bytes_sent, s.total.bytes)})",
        file=out,
    )
    _table("by criticality", s.by_criticality, out)
    _table("by type", s.by_type, out)
    _table("by tag", s.by_tag, out)
    if s.conflicts:
        print(f"conflicts: {', '.join(s.conflicts)}", file=out)


def _cmd_replay(args: argparse.Namespace, out: TextIO) -> int:
    rules = load_rules(args.rules) if args.rules is not None else None
    policies = load_policies(args.policies) if args.policies is not None else None
    events = read_stream(args.stream)
    if args.start is not None and events and args.start > events[0].time:
        raise EventError("--start", f"{args.start:g} is after the first event ({events[0].time:g})")
    if args.until is not None and events and args.until < events[-1].time:
        raise EventError("--until", f"{args.until:g} is before the last event ({events[-1].time:g})")
    res = replay(events, rules, policies, start=args.start, until=args.until)
    for ev in res.sent:
        print(event_to_json(ev), file=out)
    if args.json:
        print(json.dumps({"summary": res.summary.to_dict()}), file=out)
    else:
        _print_summary(res.summary, out)
    return EXIT_OK


def _cmd_import(args: argparse.Namespace, out: TextIO) -> int:
    from tasking.events.bag_import import BagUnavailableError, import_bag, load_mapping
    from tasking.events.replay import write_stream

    mapping = load_mapping(args.mapping)
    try:
        res = import_bag(args.bag, mapping)
    except BagUnavailableError as exc:
        raise EventError("events import", str(exc)) from None
    if args.out is not None:
        try:
            write_stream(args.out, res.events)
        except OSError as exc:
            raise EventError(f"--out {args.out}", f"cannot be written ({exc.strerror or exc})") from None
    else:
        for ev in res.events:
            print(event_to_json(ev), file=out)
    summary = res.to_dict()
    if args.json:
        print(json.dumps({"summary": summary}), file=out)
    else:
        print(f"summary: {summary['events']} events over {summary['duration']:g} s", file=out)
        for topic, t in summary["topics"].items():
            print(f"  {topic} ({t['msgtype']}): {t['messages']} messages, {t['events']} events", file=out)
    return EXIT_OK


def run(args: argparse.Namespace, *, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Execute a parsed ``events`` command; returns the exit code (0 ok, 1 bad input)."""
    stdout = out if out is not None else sys.stdout
    stderr = err if err is not None else sys.stderr
    try:
        if args.events_command == "replay":
            return _cmd_replay(args, stdout)
        if args.events_command == "import":
            return _cmd_import(args, stdout)
        raise EventError("events", f"unknown subcommand {args.events_command!r}")
    except EventError as exc:
        print(f"tasking events: error: {exc}", file=stderr)
        return EXIT_INPUT
