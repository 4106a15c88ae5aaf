"""Recorded robot data: a ROS 2 bag turned into an event stream (``tasking events import``).

A ROS 2 recording — a rosbag2 directory (SQLite3 or MCAP storage), its ``.db3`` file or a bare
``.mcap`` file — is read with ``rosbags`` (extra ``ros``: ``pip install 'tasking[ros]'``; no ROS
installation needed, message types come from the bag or rosbags' type store).  A **mapping file**
says which topics become which events; the result is an ordinary stream (the JSON-lines format of
:func:`tasking.events.replay.write_stream`), so a recorded mission replays through the operators,
tags and policies like any other (``tasking events replay``).

Mapping file::

    {"description": "free text, ignored",
     "robot": "ugv1",                      # default robot of every topic (optional)
     "time": "header",                     # default time source: "receive" (default) or "header"
     "topics": {
       "/ugv1/pose": {"type": "robot.pose", "robot": {"field": "header.frame_id"},
                      "location": ["pose.position.x", "pose.position.y"]},
       "/ugv1/battery": {"type": "battery.level", "params": {"fraction": "percentage"},
                         "compute": {"level": "round(fraction * 100, 1)"}},
       "/ugv1/status": [
         {"type": {"field": "data", "map": {"stopped": "motion.wantsToStop"}}},
         {"type": "victim.found", "when": {"data": "victim"}, "criticality": "warning",
          "text": "victim reported on {topic}", "params": {"topic": "data"}}]}}

Each topic maps to one rule or a list of rules (each message is tried against every rule, and each
rule whose ``when`` holds makes one event).  A rule's fields:

``type`` (required)
    The event type: a dotted name, or ``{"field": PATH, "map": {VALUE: TYPE}, "default": TYPE}``:
    the message field's value looked up in ``map`` (a message whose value is not in it, without a
    ``default``, makes no event); without ``map`` the field's value is the type itself.
``robot``
    A robot id, or ``{"field": PATH}`` (e.g. ``header.frame_id``); default the file's ``robot``.
``time``
    ``"receive"`` (the bag's receive timestamp), ``"header"`` (``header.stamp``) or
    ``{"field": PATH}`` (a ``builtin_interfaces/Time`` or a number of seconds).  Event times are
    seconds relative to the earliest time of all messages on the mapped topics (each measured with
    its rule's source); the stream is sorted by time (stable, so equal times keep the bag's order).
``params``
    ``{NAME: PATH}``: event parameters from message fields.  Sub-messages become objects, arrays
    lists; a NaN (ROS's "unknown", e.g. in ``BatteryState``) becomes ``null``.
``compute``
    ``{NAME: EXPRESSION}``: parameters computed from ``params`` with the expressions of the rules
    files (``"fraction * 100"``), after ``params``.
``location``
    A list of 2 or 3 field paths (x, y[, z]), numbers.
``criticality``
    ``information`` (default), ``warning``, ``error``, or ``{"field", "map", "default"}`` as for
    ``type`` (unmapped values fall back to ``default``, else ``information``).
``text``, ``tags``
    A text template whose ``{placeholders}`` name parameters; a list of tags.
``when``
    ``{PATH: VALUE, ...}``: the rule applies to a message only if every field equals its value.

A field path is dotted with optional indices: ``pose.position.x``, ``cell_voltage[0]``,
``status.values[2].value``.  Errors name the mapping file and the field: a topic that is not in
the bag, a path that names no field of the message (``map.json: topics./ugv1/battery.params.
fraction: no field 'percentag' in sensor_msgs/msg/BatteryState (message 1)``), a value that is
not a valid type, robot or number, or a mapping that is not valid JSON or has unknown fields.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tasking.errors import MissingExtraError
from tasking.events.errors import EventError
from tasking.events.event import Criticality, Event, check_event_type
from tasking.events.expr import Expression
from tasking.jsonfile import read_json

__all__ = [
    "BagImport",
    "BagMapping",
    "BagUnavailableError",
    "TopicRule",
    "TopicTally",
    "import_bag",
    "load_mapping",
    "mapping_from_dict",
]

_PATH_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*)*\Z")
_SEGMENT_RE = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)|\[(\d+)\]")
_RULE_FIELDS = {
    "type",
    "robot",
    "time",
    "params",
    "compute",
    "location",
    "criticality",
    "text",
    "tags",
    "when",
}
_TOP_FIELDS = {"description", "robot", "time", "topics"}


class BagUnavailableError(MissingExtraError, ImportError):
    """The ``ros`` extra (rosbags) is not installed."""


# ---------------------------------------------------------------------------- the mapping


@dataclass(frozen=True)
class FieldPath:
    """A dotted field path with indices, parsed once (``pose.position.x``, ``cell_voltage[0]``)."""

    text: str
    steps: tuple[str | int, ...] = dataclasses.field(init=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.text, str) or not _PATH_RE.match(self.text):
            raise EventError("path", f"must be a field path like 'pose.position.x', got {self.text!r}")
        steps: list[str | int] = []
        for name, index in _SEGMENT_RE.findall(self.text):
            steps.append(name if name else int(index))
        object.__setattr__(self, "steps", tuple(steps))


@dataclass(frozen=True)
class Lookup:
    """A value read from a field, optionally translated by a table (``{"field", "map", "default"}``)."""

    path: FieldPath
    table: Mapping[str, str] | None = None
    default: str | None = None


@dataclass(frozen=True)
class TopicRule:
    """One rule of a topic: how a message becomes an event (see the module docstring)."""

    topic: str
    where: str
    type: str | Lookup
    robot: str | FieldPath | None
    time: str | FieldPath
    params: Mapping[str, FieldPath]
    compute: Mapping[str, Expression]
    location: tuple[FieldPath, ...] | None
    criticality: Criticality | Lookup
    text: str | None
    tags: tuple[str, ...]
    when: Mapping[str, tuple[FieldPath, Any]]


@dataclass(frozen=True)
class BagMapping:
    """A parsed mapping file: topic -> rules."""

    name: str
    rules: Mapping[str, tuple[TopicRule, ...]]


def _obj(value: Any, where: str, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise EventError(where, f"must be a JSON object, got {type(value).__name__}")
    extra = sorted(k for k in value if k not in allowed)
    if extra:
        raise EventError(f"{where}.{extra[0]}", f"unknown field (allowed: {', '.join(sorted(allowed))})")
    return dict(value)


def _path(value: Any, where: str) -> FieldPath:
    try:
        return FieldPath(value)
    except EventError as exc:
        raise EventError(where, exc.problem) from None


def _lookup(value: Any, where: str, check: Any) -> Lookup:
    o = _obj(value, where, {"field", "map", "default"})
    if "field" not in o:
        raise EventError(f"{where}.field", "is required")
    table = None
    if "map" in o:
        if not isinstance(o["map"], Mapping) or not o["map"]:
            raise EventError(f"{where}.map", "must be a non-empty object {value: result}")
        table = {str(k): check(v, f"{where}.map.{k}") for k, v in o["map"].items()}
    default = check(o["default"], f"{where}.default") if o.get("default") is not None else None
    return Lookup(_path(o["field"], f"{where}.field"), table, default)


def _event_type(value: Any, where: str) -> str:
    return check_event_type(value, where)


def _label(value: Any, where: str) -> str:
    return Criticality.parse(value, where).label


def _time_source(value: Any, where: str) -> str | FieldPath:
    if value in ("receive", "header"):
        return str(value)
    if isinstance(value, Mapping):
        o = _obj(value, where, {"field"})
        if "field" not in o:
            raise EventError(f"{where}.field", "is required")
        return _path(o["field"], f"{where}.field")
    raise EventError(where, f'must be "receive", "header" or {{"field": PATH}}, got {value!r}')


def _robot(value: Any, where: str) -> str | FieldPath:
    if isinstance(value, str) and value.strip() == value and value:
        return value
    if isinstance(value, Mapping):
        o = _obj(value, where, {"field"})
        if "field" not in o:
            raise EventError(f"{where}.field", "is required")
        return _path(o["field"], f"{where}.field")
    raise EventError(where, f'must be a robot id or {{"field": PATH}}, got {value!r}')


def _rule(topic: str, value: Any, where: str, robot: Any, time: str | FieldPath) -> TopicRule:
    o = _obj(value, where, _RULE_FIELDS)
    if "type" not in o:
        raise EventError(f"{where}.type", "is required")
    etype: str | Lookup = (
        _lookup(o["type"], f"{where}.type", _event_type)
        if isinstance(o["type"], Mapping)
        else _event_type(o["type"], f"{where}.type")
    )
    rob = _robot(o["robot"], f"{where}.robot") if "robot" in o else robot
    if rob is None:
        raise EventError(f"{where}.robot", "is required (here or at the top of the mapping)")
    params_in = o.get("params", {})
    if not isinstance(params_in, Mapping):
        raise EventError(f"{where}.params", "must be an object {name: field path}")
    params = {str(k): _path(v, f"{where}.params.{k}") for k, v in params_in.items()}
    compute_in = o.get("compute", {})
    if not isinstance(compute_in, Mapping):
        raise EventError(f"{where}.compute", "must be an object {name: expression}")
    compute: dict[str, Expression] = {}
    for k, src in compute_in.items():
        try:
            compute[str(k)] = Expression(src)
        except EventError as exc:
            raise EventError(f"{where}.compute.{k}", exc.problem) from None
    location = None
    if "location" in o:
        loc = o["location"]
        if isinstance(loc, str) or not isinstance(loc, Sequence) or len(loc) not in (2, 3):
            raise EventError(f"{where}.location", "must be a list of 2 or 3 field paths (x, y[, z])")
        location = tuple(_path(p, f"{where}.location[{i}]") for i, p in enumerate(loc))
    crit: Criticality | Lookup = Criticality.INFORMATION
    if "criticality" in o:
        c = o["criticality"]
        if isinstance(c, Mapping):
            crit = _lookup(c, f"{where}.criticality", _label)
        else:
            crit = Criticality.parse(c, f"{where}.criticality")
    text = o.get("text")
    if text is not None and not isinstance(text, str):
        raise EventError(f"{where}.text", "must be a string")
    tags = o.get("tags", [])
    if (
        isinstance(tags, str)
        or not isinstance(tags, Sequence)
        or not all(isinstance(t, str) and t for t in tags)
    ):
        raise EventError(f"{where}.tags", "must be a list of non-empty strings")
    when_in = o.get("when", {})
    if not isinstance(when_in, Mapping):
        raise EventError(f"{where}.when", "must be an object {field path: value}")
    when = {}
    for k, v in when_in.items():
        if isinstance(v, Mapping | list):
            raise EventError(f"{where}.when.{k}", "must be a number, string, boolean or null")
        when[str(k)] = (_path(k, f"{where}.when.{k}"), v)
    return TopicRule(
        topic=topic,
        where=where,
        type=etype,
        robot=rob,
        time=_time_source(o["time"], f"{where}.time") if "time" in o else time,
        params=params,
        compute=compute,
        location=location,
        criticality=crit,
        text=text,
        tags=tuple(tags),
        when=when,
    )


def mapping_from_dict(obj: Any, name: str = "mapping") -> BagMapping:
    """Parse a mapping (the JSON object of a mapping file); errors are prefixed with ``name``.

    Raises
    ------
    EventError
        Naming the field, e.g. ``map.json: topics./pose.location: must be a list of 2 or 3 field paths``.
    """
    try:
        o = _obj(obj, "mapping", _TOP_FIELDS)
        robot = _robot(o["robot"], "robot") if "robot" in o else None
        time = _time_source(o.get("time", "receive"), "time")
        topics = o.get("topics")
        if not isinstance(topics, Mapping) or not topics:
            raise EventError("topics", "must be a non-empty object {topic: rule or list of rules}")
        rules: dict[str, tuple[TopicRule, ...]] = {}
        for topic, spec in topics.items():
            where = f"topics.{topic}"
            if not isinstance(topic, str) or not topic.startswith("/"):
                raise EventError(where, "a topic name must start with '/'")
            if isinstance(spec, list):
                if not spec:
                    raise EventError(where, "must hold at least one rule")
                rules[topic] = tuple(
                    _rule(topic, r, f"{where}[{i}]", robot, time) for i, r in enumerate(spec)
                )
            else:
                rules[topic] = (_rule(topic, spec, where, robot, time),)
    except EventError as exc:
        raise EventError(f"{name}: {exc.field}", exc.problem) from None
    return BagMapping(name=name, rules=rules)


def load_mapping(path: str | Path) -> BagMapping:
    """Read a mapping file (see the module docstring)."""
    return mapping_from_dict(read_json(path, EventError), str(path))


# ---------------------------------------------------------------------------- reading messages


class _MissingFieldError(Exception):
    def __init__(self, step: str | int) -> None:
        self.step = step


def _get(msg: Any, path: FieldPath) -> Any:
    value = msg
    for step in path.steps:
        if isinstance(step, int):
            try:
                value = value[step]
            except (IndexError, TypeError, KeyError):
                raise _MissingFieldError(f"[{step}]") from None
        else:
            if not dataclasses.is_dataclass(value) or step.isupper() or not hasattr(value, step):
                raise _MissingFieldError(step)
            value = getattr(value, step)
    return value


def _json_value(value: Any) -> Any:
    """A message value as JSON: sub-messages become objects, arrays lists, NaN null."""
    if isinstance(value, np.ndarray):
        return [_json_value(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, list | tuple):
        return [_json_value(v) for v in value]
    if isinstance(value, bytes):
        return list(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {
            f.name: _json_value(getattr(value, f.name))
            for f in dataclasses.fields(value)
            if not f.name.isupper() and not f.name.startswith("__")
        }
    return str(value)


def _key(value: Any) -> str:
    """The table key of a field value: strings as they are, other values as their JSON."""
    v = _json_value(value)
    return v if isinstance(v, str) else json.dumps(v)


@dataclass(frozen=True)
class TopicTally:
    """Per topic: messages read, events made, messages no rule turned into an event."""

    msgtype: str
    messages: int
    events: int
    skipped: int


@dataclass(frozen=True)
class BagImport:
    """The outcome of :func:`import_bag`.

    Attributes
    ----------
    events : tuple of Event
        The stream, in time order (seconds from ``start_ns``).
    topics : mapping topic -> TopicTally
    start_ns : int
        The absolute time (ns, in the rules' clocks) of event time 0.
    """

    events: tuple[Event, ...]
    topics: Mapping[str, TopicTally]
    start_ns: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (``tasking events import --json``)."""
        by_type: dict[str, int] = {}
        for ev in self.events:
            by_type[ev.type] = by_type.get(ev.type, 0) + 1
        return {
            "events": len(self.events),
            "start_ns": self.start_ns,
            "duration": self.events[-1].time if self.events else 0.0,
            "by_type": dict(sorted(by_type.items())),
            "topics": {t: dataclasses.asdict(v) for t, v in self.topics.items()},
        }


class _Ctx:
    """Where a message is, for error messages."""

    def __init__(self, rule: TopicRule, msgtype: str, index: int) -> None:
        self.rule, self.msgtype, self.index = rule, msgtype, index

    def get(self, msg: Any, path: FieldPath, field: str) -> Any:
        try:
            return _get(msg, path)
        except _MissingFieldError as exc:
            raise EventError(
                f"{self.rule.where}.{field}",
                f"no field {exc.step!r} of {path.text!r} in {self.msgtype} "
                f"(message {self.index} of {self.rule.topic})",
            ) from None

    def fail(self, field: str, problem: str) -> EventError:
        return EventError(
            f"{self.rule.where}.{field}", f"{problem} (message {self.index} of {self.rule.topic})"
        )


def _stamp_ns(value: Any, ctx: _Ctx, field: str) -> int:
    if dataclasses.is_dataclass(value) and hasattr(value, "sec") and hasattr(value, "nanosec"):
        return int(value.sec) * 1_000_000_000 + int(value.nanosec)
    v = value.item() if isinstance(value, np.generic) else value
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ctx.fail(field, f"must be a builtin_interfaces/Time or a number of seconds, got {v!r}")
    return round(v * 1e9)


def _time_ns(rule: TopicRule, msg: Any, receive_ns: int, ctx: _Ctx) -> int:
    if rule.time == "receive":
        return receive_ns
    path = FieldPath("header.stamp") if rule.time == "header" else rule.time
    assert isinstance(path, FieldPath)
    return _stamp_ns(ctx.get(msg, path, "time"), ctx, "time")


def _applies(rule: TopicRule, msg: Any, ctx: _Ctx) -> bool:
    for key, (path, want) in rule.when.items():
        got = _json_value(ctx.get(msg, path, f"when.{key}"))
        if got != want or isinstance(got, bool) != isinstance(want, bool):
            return False
    return True


def _make(rule: TopicRule, msg: Any, ctx: _Ctx) -> dict[str, Any] | None:
    """The event's fields without its time, or None when the type table has no entry."""
    if isinstance(rule.type, Lookup):
        raw = ctx.get(msg, rule.type.path, "type.field")
        if rule.type.table is None:
            etype = _json_value(raw)
        else:
            etype = rule.type.table.get(_key(raw), rule.type.default)
            if etype is None:
                return None
        try:
            etype = check_event_type(etype, "type")
        except EventError as exc:
            raise ctx.fail("type", exc.problem) from None
    else:
        etype = rule.type
    if isinstance(rule.robot, FieldPath):
        robot = _json_value(ctx.get(msg, rule.robot, "robot"))
        if not isinstance(robot, str) or not robot.strip():
            raise ctx.fail("robot", f"must be a non-empty string, got {robot!r}")
    else:
        robot = rule.robot
    if isinstance(rule.criticality, Lookup):
        raw = ctx.get(msg, rule.criticality.path, "criticality.field")
        table = rule.criticality.table or {}
        label = table.get(_key(raw), rule.criticality.default) if table else _json_value(raw)
        try:
            crit = Criticality.parse(label if label is not None else "information", "criticality")
        except EventError as exc:
            raise ctx.fail("criticality", exc.problem) from None
    else:
        crit = rule.criticality
    params = {k: _json_value(ctx.get(msg, p, f"params.{k}")) for k, p in rule.params.items()}
    for k, expr in rule.compute.items():
        value = expr.evaluate(params, f"{rule.where}.compute.{k}")
        if isinstance(value, float) and not math.isfinite(value):
            raise ctx.fail(f"compute.{k}", f"gave {value!r}, not a finite number")
        params[k] = value
    out: dict[str, Any] = {"type": etype, "robot": robot, "criticality": crit, "params": params}
    if rule.location is not None:
        loc = []
        for i, p in enumerate(rule.location):
            v = _json_value(ctx.get(msg, p, f"location[{i}]"))
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise ctx.fail(f"location[{i}]", f"must be a finite number, got {v!r}")
            loc.append(float(v))
        out["location"] = tuple(loc)
    if rule.text is not None:
        out["text"] = rule.text
    if rule.tags:
        out["tags"] = rule.tags
    return out


def _open(bag: Path) -> Any:
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise BagUnavailableError("reading ROS 2 bags needs rosbags: pip install 'tasking[ros]'") from None
    if not bag.exists():
        raise EventError(str(bag), "does not exist")
    try:
        reader = AnyReader([bag], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except Exception as exc:  # rosbags raises its own error types, and OSError for files
        raise EventError(str(bag), f"cannot be read as a ROS 2 bag ({exc})") from None
    return reader


def import_bag(bag: str | Path, mapping: BagMapping) -> BagImport:
    """Turn a ROS 2 recording into events by ``mapping`` (see the module docstring).

    Parameters
    ----------
    bag : str or Path
        A rosbag2 directory (SQLite3 or MCAP storage), its ``.db3`` file or an ``.mcap`` file.
    mapping : BagMapping
        From :func:`load_mapping` or :func:`mapping_from_dict`.

    Raises
    ------
    BagUnavailableError
        If ``rosbags`` is not installed.
    EventError
        For an unreadable bag, a mapped topic the bag does not have, a field path that names no
        field of the message, or a value that makes no valid event (naming the mapping's field).
    """
    path = Path(bag)
    reader = _open(path)
    try:
        types = {c.topic: c.msgtype for c in reader.connections}
        for topic in mapping.rules:
            if topic not in types:
                have = ", ".join(sorted(types)) or "none"
                raise EventError(
                    f"{mapping.name}: topics.{topic}", f"no such topic in {path} (topics: {have})"
                )
        conns = [c for c in reader.connections if c.topic in mapping.rules]
        counts = {t: [0, 0, 0] for t in mapping.rules}
        made: list[tuple[int, int, dict[str, Any]]] = []  # (absolute ns, order, fields)
        first: int | None = None
        for conn, receive_ns, raw in reader.messages(connections=conns):
            topic, msgtype = conn.topic, conn.msgtype
            tally = counts[topic]
            tally[0] += 1
            try:
                msg = reader.deserialize(raw, msgtype)
            except Exception as exc:  # an unknown type or a corrupt message: rosbags' own errors
                raise EventError(
                    str(path), f"{topic}: message {tally[0]} cannot be decoded ({exc})"
                ) from None
            produced = 0
            for rule in mapping.rules[topic]:
                ctx = _Ctx(rule, msgtype, tally[0])
                try:
                    t_ns = _time_ns(rule, msg, int(receive_ns), ctx)
                    first = t_ns if first is None else min(first, t_ns)
                    if not _applies(rule, msg, ctx):
                        continue
                    fields = _make(rule, msg, ctx)
                except EventError as exc:
                    raise EventError(f"{mapping.name}: {exc.field}", exc.problem) from None
                if fields is not None:
                    made.append((t_ns, len(made), fields))
                    produced += 1
            tally[1] += produced
            tally[2] += produced == 0
    finally:
        reader.close()
    start = first if first is not None else 0
    made.sort(key=lambda m: (m[0], m[1]))
    events = []
    for t_ns, _, fields in made:
        try:
            events.append(Event(time=(t_ns - start) / 1e9, **fields))
        except EventError as exc:
            raise EventError(f"{mapping.name}: event {fields['type']}", str(exc)) from None
    tallies = {t: TopicTally(types[t], *c) for t, c in counts.items()}
    return BagImport(events=tuple(events), topics=tallies, start_ns=start)
