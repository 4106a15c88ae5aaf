"""Events (thesis 4.1.2): immutable, validated, JSON round-trip.

An event has a dotted type (``victim.found``), a detection time, the robot
that detected it, a criticality (4.2.1), a list of tags (4.2.2) and an
optional payload: a location, an image (inline bytes or a file reference), a
map excerpt, the sub-events a complex event was built from, and a
parameterised text whose ``{placeholders}`` name entries of ``params``.
"""

from __future__ import annotations

import base64
import binascii
import enum
import json
import math
import re
import string
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Union

from tasking.events.errors import EventError, check_name, check_number, check_positive

__all__ = [
    "Criticality",
    "Event",
    "Image",
    "MapExcerpt",
    "Params",
    "ParamValue",
    "event_from_dict",
    "event_from_json",
    "event_to_dict",
    "event_to_json",
]

ParamValue = Union[None, bool, int, float, str, tuple["ParamValue", ...], "Params"]
"""A frozen JSON value: scalars, tuples (JSON lists) and :class:`Params` (objects)."""

_TYPE_RE = re.compile(r"[A-Za-z0-9_\-]+(\.[A-Za-z0-9_\-]+)*\Z")


class Criticality(enum.IntEnum):
    """Notification level of an event (thesis 4.2.1), ordered ``INFORMATION < WARNING < ERROR``."""

    INFORMATION = 0
    WARNING = 1
    ERROR = 2

    @property
    def label(self) -> str:
        """The lowercase name used in files: ``information``, ``warning``, ``error``."""
        return self.name.lower()

    @property
    def tag(self) -> str:
        """The automatic tag policies use for this level: ``criticality.warning`` etc."""
        return _CRITICALITY_TAGS[self]

    @classmethod
    def parse(cls, value: Any, name: str = "criticality") -> Criticality:
        """A level from its label (or the level itself)."""
        if isinstance(value, Criticality):
            return value
        if isinstance(value, str):
            try:
                return cls[value.upper()]
            except KeyError:
                pass
        raise EventError(name, f"must be one of information, warning, error; got {value!r}")


_CRITICALITY_TAGS = {c: f"criticality.{c.name.lower()}" for c in Criticality}


def check_event_type(value: Any, name: str, *, leaf: str | None = None) -> str:
    """A dotted event type: segments of letters, digits, ``_`` or ``-`` joined by dots."""
    if not isinstance(value, str) or not _TYPE_RE.match(value):
        raise EventError(
            name,
            f"must be a dotted name like 'victim.found' (letters, digits, _ and -), got {value!r}",
            leaf=leaf,
        )
    return value


def check_tag(value: Any, name: str, *, leaf: str | None = None) -> str:
    """A tag: a non-empty string without leading or trailing whitespace."""
    if not isinstance(value, str) or not value.strip() or value != value.strip():
        raise EventError(name, f"must be a non-empty string, got {value!r}", leaf=leaf)
    return value


class Params(Mapping[str, ParamValue]):
    """An immutable, hashable mapping of JSON values (the event's parameters).

    Nested lists become tuples and nested objects :class:`Params`; NaN and
    infinities are refused, as JSON cannot carry them.
    """

    __slots__ = ("_d", "_hash")

    def __init__(self, data: Mapping[str, Any] | None = None, *, name: str = "params") -> None:
        d: dict[str, ParamValue] = {}
        if data is not None:
            if not isinstance(data, Mapping):
                raise EventError(name, f"must be an object, got {type(data).__name__}")
            for k, v in data.items():
                if not isinstance(k, str) or not k:
                    raise EventError(name, f"keys must be non-empty strings, got {k!r}")
                d[k] = freeze_value(v, f"{name}.{k}")
        self._d = d
        self._hash: int | None = None

    @classmethod
    def _trusted(cls, d: dict[str, ParamValue]) -> Params:
        """Wrap an already frozen dict without copying or checking (operators' hot path)."""
        p = object.__new__(cls)
        p._d = d
        p._hash = None
        return p

    def __getitem__(self, key: str) -> ParamValue:
        return self._d[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._d)

    def __len__(self) -> int:
        return len(self._d)

    def __contains__(self, key: object) -> bool:
        return key in self._d

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Params):
            return self._d == other._d
        if isinstance(other, Mapping):
            return self._d == dict(other)
        return NotImplemented

    def __hash__(self) -> int:
        if self._hash is None:
            self._hash = hash(frozenset(self._d.items()))
        return self._hash

    def __repr__(self) -> str:
        return f"Params({self._d!r})"

    def to_json(self) -> dict[str, Any]:
        """Plain JSON-ready dict (tuples back to lists)."""
        return {k: thaw_value(v) for k, v in self._d.items()}

    def merged(self, extra: Mapping[str, ParamValue]) -> Params:
        """A copy with ``extra`` (already frozen values) added or replaced."""
        d = dict(self._d)
        d.update(extra)
        return Params._trusted(d)


EMPTY_PARAMS = Params()


def freeze_value(value: Any, name: str) -> ParamValue:
    """Validate a JSON value and make it immutable."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise EventError(name, f"must be finite, got {value!r}")
        return value
    if isinstance(value, Params):
        return value
    if isinstance(value, Mapping):
        return Params(value, name=name)
    if isinstance(value, list | tuple):
        return tuple(freeze_value(v, f"{name}[{i}]") for i, v in enumerate(value))
    raise EventError(name, f"must be a JSON value, got {type(value).__name__}")


def thaw_value(value: ParamValue) -> Any:
    """The plain JSON form of a frozen value."""
    if isinstance(value, tuple):
        return [thaw_value(v) for v in value]
    if isinstance(value, Params):
        return value.to_json()
    return value


def _point(value: Any, name: str) -> tuple[float, ...]:
    if isinstance(value, str) or not isinstance(value, Sequence) or len(value) not in (2, 3):
        raise EventError(name, f"must be a list of 2 or 3 coordinates, got {value!r}")
    return tuple(check_number(v, f"{name}[{k}]") for k, v in enumerate(value))


@dataclass(frozen=True, slots=True)
class Image:
    """An image payload: inline bytes or a reference to a file, exactly one of them.

    Parameters
    ----------
    data : bytes, optional
        The encoded image (serialised as base64).
    uri : str, optional
        A file path or URI where the image is stored.
    media_type : str
        MIME type, ``image/png`` by default.
    """

    data: bytes | None = None
    uri: str | None = None
    media_type: str = "image/png"

    def __post_init__(self) -> None:
        if (self.data is None) == (self.uri is None):
            raise EventError("image", "give exactly one of data and uri")
        if self.data is not None and not isinstance(self.data, bytes):
            raise EventError("image.data", f"must be bytes, got {type(self.data).__name__}")
        if self.uri is not None and (not isinstance(self.uri, str) or not self.uri):
            raise EventError("image.uri", f"must be a non-empty string, got {self.uri!r}")
        if not isinstance(self.media_type, str) or "/" not in self.media_type:
            raise EventError("image.media_type", f"must be a MIME type, got {self.media_type!r}")

    def to_json(self) -> dict[str, Any]:
        """``{"data": base64, "media_type": ...}`` or ``{"uri": ..., "media_type": ...}``."""
        d: dict[str, Any] = {}
        if self.data is not None:
            d["data"] = base64.b64encode(self.data).decode("ascii")
        else:
            d["uri"] = self.uri
        d["media_type"] = self.media_type
        return d

    @classmethod
    def from_json(cls, obj: Any, name: str = "image") -> Image:
        """Parse the JSON form; the base64 must be valid."""
        o = _object(obj, name, {"data", "uri", "media_type"})
        data = o.get("data")
        raw: bytes | None = None
        if data is not None:
            if not isinstance(data, str):
                raise EventError(f"{name}.data", "must be a base64 string")
            try:
                raw = base64.b64decode(data, validate=True)
            except (binascii.Error, ValueError):
                raise EventError(f"{name}.data", "is not valid base64") from None
        return cls(data=raw, uri=o.get("uri"), media_type=o.get("media_type", "image/png"))


@dataclass(frozen=True, slots=True)
class MapExcerpt:
    """A map payload: an occupancy-grid excerpt, a robot path on it, or a file reference.

    Parameters
    ----------
    origin : tuple of float
        World coordinates of cell ``[0][0]``.
    resolution : float
        Cell size, > 0.
    cells : tuple of tuple of int
        Rows of occupancy values, -1 unknown, 0 (free) to 100 (occupied); rectangular.
    path : tuple of points
        The robot's travelled path (2-D or 3-D points), optional.
    uri : str, optional
        Where the full map is stored, instead of or besides the cells.
    """

    origin: tuple[float, ...] = (0.0, 0.0)
    resolution: float = 1.0
    cells: tuple[tuple[int, ...], ...] = ()
    path: tuple[tuple[float, ...], ...] = ()
    uri: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", _point(self.origin, "map.origin"))
        object.__setattr__(self, "resolution", check_positive(self.resolution, "map.resolution"))
        if isinstance(self.cells, str) or not isinstance(self.cells, Sequence):
            raise EventError("map.cells", "must be a list of rows")
        rows: list[tuple[int, ...]] = []
        for r, row in enumerate(self.cells):
            if isinstance(row, str) or not isinstance(row, Sequence):
                raise EventError(f"map.cells[{r}]", "must be a list of integers")
            if rows and len(row) != len(rows[0]):
                raise EventError(f"map.cells[{r}]", f"has {len(row)} cells, row 0 has {len(rows[0])}")
            for c, v in enumerate(row):
                if isinstance(v, bool) or not isinstance(v, int) or not -1 <= v <= 100:
                    raise EventError(f"map.cells[{r}][{c}]", f"must be an integer in -1..100, got {v!r}")
            rows.append(tuple(row))
        object.__setattr__(self, "cells", tuple(rows))
        if isinstance(self.path, str) or not isinstance(self.path, Sequence):
            raise EventError("map.path", "must be a list of points")
        path = tuple(_point(p, f"map.path[{i}]") for i, p in enumerate(self.path))
        object.__setattr__(self, "path", path)
        if self.uri is not None and (not isinstance(self.uri, str) or not self.uri):
            raise EventError("map.uri", f"must be a non-empty string, got {self.uri!r}")
        if not rows and self.uri is None and not path:
            raise EventError("map", "needs cells, a path or a uri")

    def to_json(self) -> dict[str, Any]:
        """The JSON object; empty parts are left out."""
        d: dict[str, Any] = {"origin": list(self.origin), "resolution": self.resolution}
        if self.cells:
            d["cells"] = [list(r) for r in self.cells]
        if self.path:
            d["path"] = [list(p) for p in self.path]
        if self.uri is not None:
            d["uri"] = self.uri
        return d

    @classmethod
    def from_json(cls, obj: Any, name: str = "map") -> MapExcerpt:
        """Parse the JSON form."""
        o = _object(obj, name, {"origin", "resolution", "cells", "path", "uri"})
        try:
            return cls(**o)
        except EventError as exc:
            raise EventError(name + exc.field[len("map") :], exc.problem) from None


def _placeholders(text: str) -> set[str]:
    names: set[str] = set()
    for _lit, fname, _spec, _conv in string.Formatter().parse(text):
        if fname is not None:
            if not fname.isidentifier():
                raise EventError("text", f"placeholder {{{fname}}} must be a plain name")
            names.add(fname)
    return names


@dataclass(frozen=True, slots=True)
class Event:
    """An immutable event (thesis 4.1.2).

    Parameters
    ----------
    type : str
        Dotted name, e.g. ``victim.found``; its prefixes become automatic tags.
    time : float
        Detection time (event time; the clock of the operators).
    robot : str
        The robot that detected the event.
    criticality : Criticality
        Information, warning or error.
    tags : tuple of str
        Tags attached to this occurrence (the tagging step adds the registry's).
    location : tuple of float, optional
        Where the event happened (2-D or 3-D).
    image : Image, optional
        Inline image bytes or a reference to an image file.
    map : MapExcerpt, optional
        A map excerpt (occupancy cells, path) or a map file reference.
    sub_events : tuple of Event
        The events a complex event was built from.
    text : str, optional
        Parameterised text; ``{name}`` placeholders name entries of ``params``
        (see :meth:`message`).
    params : Mapping
        JSON values describing the event (``velocity``, ``count``, ...); stored
        as an immutable :class:`Params`.
    """

    type: str
    time: float
    robot: str
    criticality: Criticality = Criticality.INFORMATION
    tags: tuple[str, ...] = ()
    location: tuple[float, ...] | None = None
    image: Image | None = None
    map: MapExcerpt | None = None
    sub_events: tuple[Event, ...] = ()
    text: str | None = None
    params: Mapping[str, ParamValue] = field(default=EMPTY_PARAMS)

    def __post_init__(self) -> None:
        check_event_type(self.type, "type")
        time = check_number(self.time, "time")
        if abs(time) > MAX_TIME:  # beyond, time + a period == time and a periodic check never ends
            raise EventError("time", f"must be within +-{MAX_TIME:g} s, got {time:g}")
        object.__setattr__(self, "time", time)
        check_name(self.robot, "robot")
        if not isinstance(self.criticality, Criticality):
            object.__setattr__(self, "criticality", Criticality.parse(self.criticality))
        if isinstance(self.tags, str) or not isinstance(self.tags, Sequence):
            raise EventError("tags", f"must be a list of strings, got {self.tags!r}")
        tags = tuple(check_tag(t, f"tags[{i}]") for i, t in enumerate(self.tags))
        if len(set(tags)) != len(tags):
            dup = next(t for t in tags if tags.count(t) > 1)
            raise EventError("tags", f"tag {dup!r} is listed twice")
        object.__setattr__(self, "tags", tags)
        if self.location is not None:
            object.__setattr__(self, "location", _point(self.location, "location"))
        if self.image is not None and not isinstance(self.image, Image):
            raise EventError("image", f"must be an Image, got {type(self.image).__name__}")
        if self.map is not None and not isinstance(self.map, MapExcerpt):
            raise EventError("map", f"must be a MapExcerpt, got {type(self.map).__name__}")
        if isinstance(self.sub_events, Event) or not isinstance(self.sub_events, Sequence):
            raise EventError("sub_events", "must be a list of events")
        for i, sub in enumerate(self.sub_events):
            if not isinstance(sub, Event):
                raise EventError(f"sub_events[{i}]", f"must be an Event, got {type(sub).__name__}")
        object.__setattr__(self, "sub_events", tuple(self.sub_events))
        if not isinstance(self.params, Params):
            object.__setattr__(self, "params", Params(self.params))
        if self.text is not None:
            if not isinstance(self.text, str):
                raise EventError("text", f"must be a string, got {type(self.text).__name__}")
            try:
                names = _placeholders(self.text)
            except ValueError as exc:
                if isinstance(exc, EventError):
                    raise
                raise EventError("text", f"is not a valid template ({exc})") from None
            missing = sorted(names - set(self.params))
            if missing:
                raise EventError("text", f"placeholder {{{missing[0]}}} names no entry of params")

    def message(self) -> str:
        """The text with its placeholders filled from ``params`` (``""`` without text).

        A placeholder that names no parameter is left as it is.
        """
        if self.text is None:
            return ""
        values = _Missing({k: thaw_value(v) for k, v in self.params.items()})
        try:
            return self.text.format_map(values)
        except (ValueError, TypeError, IndexError):
            return self.text

    def with_tags(self, tags: tuple[str, ...]) -> Event:
        """A copy with ``tags`` replacing the event's tags (not re-validated)."""
        return _copy(self, tags)

    def to_dict(self) -> dict[str, Any]:
        """See :func:`event_to_dict`."""
        return event_to_dict(self)

    def to_json(self) -> str:
        """See :func:`event_to_json`."""
        return event_to_json(self)


class _Missing(dict[str, Any]):
    def __missing__(self, key: str) -> str:
        return "{" + key + "}"


_new = object.__new__
_set = object.__setattr__


def _copy(ev: Event, tags: tuple[str, ...]) -> Event:
    e = _new(Event)
    _set(e, "type", ev.type)
    _set(e, "time", ev.time)
    _set(e, "robot", ev.robot)
    _set(e, "criticality", ev.criticality)
    _set(e, "tags", tags)
    _set(e, "location", ev.location)
    _set(e, "image", ev.image)
    _set(e, "map", ev.map)
    _set(e, "sub_events", ev.sub_events)
    _set(e, "text", ev.text)
    _set(e, "params", ev.params)
    return e


def make_event(
    type: str,
    time: float,
    robot: str,
    criticality: Criticality,
    tags: tuple[str, ...],
    location: tuple[float, ...] | None,
    sub_events: tuple[Event, ...],
    text: str | None,
    params: Params,
) -> Event:
    """Build an event from already valid parts without re-checking them (operators' hot path)."""
    e = _new(Event)
    _set(e, "type", type)
    _set(e, "time", time)
    _set(e, "robot", robot)
    _set(e, "criticality", criticality)
    _set(e, "tags", tags)
    _set(e, "location", location)
    _set(e, "image", None)
    _set(e, "map", None)
    _set(e, "sub_events", sub_events)
    _set(e, "text", text)
    _set(e, "params", params)
    return e


_EVENT_FIELDS = {
    "type",
    "time",
    "robot",
    "criticality",
    "tags",
    "location",
    "image",
    "map",
    "sub_events",
    "text",
    "params",
}


def _object(obj: Any, name: str, allowed: set[str]) -> dict[str, Any]:
    if not isinstance(obj, Mapping):
        raise EventError(name, f"must be a JSON object, got {type(obj).__name__}")
    extra = sorted(k for k in obj if k not in allowed)
    if extra:
        raise EventError(f"{name}.{extra[0]}", "unknown field")
    return dict(obj)


def event_to_dict(ev: Event) -> dict[str, Any]:
    """The JSON object of an event; defaults (no tags, no payload) are left out."""
    d: dict[str, Any] = {"type": ev.type, "time": ev.time, "robot": ev.robot}
    if ev.criticality is not Criticality.INFORMATION:
        d["criticality"] = ev.criticality.label
    if ev.tags:
        d["tags"] = list(ev.tags)
    if ev.location is not None:
        d["location"] = list(ev.location)
    if ev.image is not None:
        d["image"] = ev.image.to_json()
    if ev.map is not None:
        d["map"] = ev.map.to_json()
    if ev.sub_events:
        d["sub_events"] = [event_to_dict(s) for s in ev.sub_events]
    if ev.text is not None:
        d["text"] = ev.text
    if ev.params:
        d["params"] = {k: thaw_value(v) for k, v in ev.params.items()}
    return d


def event_from_dict(obj: Any, where: str = "") -> Event:
    """Build an event from its JSON object; errors name the field (``where.time``)."""
    pre = f"{where}." if where else ""
    if not isinstance(obj, Mapping):
        raise EventError(where or "event", f"must be a JSON object, got {type(obj).__name__}")
    extra = sorted(k for k in obj if k not in _EVENT_FIELDS)
    if extra:
        raise EventError(f"{pre}{extra[0]}", "unknown field")
    o = dict(obj)
    for req in ("type", "time", "robot"):
        if req not in o:
            raise EventError(f"{pre}{req}", "is required")
    try:
        if "criticality" in o:
            o["criticality"] = Criticality.parse(o["criticality"])
        if "image" in o and o["image"] is not None:
            o["image"] = Image.from_json(o["image"])
        if "map" in o and o["map"] is not None:
            o["map"] = MapExcerpt.from_json(o["map"])
        if "params" in o:
            o["params"] = Params(o["params"])
    except EventError as exc:
        raise EventError(pre + exc.field, exc.problem) from None
    subs = o.get("sub_events", ())
    if "sub_events" in o:
        if not isinstance(subs, list):
            raise EventError(f"{pre}sub_events", "must be a list of events")
        o["sub_events"] = tuple(event_from_dict(s, f"{pre}sub_events[{i}]") for i, s in enumerate(subs))
    try:
        return Event(**o)
    except EventError as exc:
        raise EventError(pre + exc.field, exc.problem) from None


MAX_TIME = 1e12
"""Largest event time magnitude in seconds (epoch seconds fit; ``docs/formats/limits.md``)."""


def event_to_json(ev: Event) -> str:
    """One compact JSON line (no trailing newline)."""
    return json.dumps(event_to_dict(ev), separators=(",", ":"), ensure_ascii=False)


def event_from_json(text: str, where: str = "") -> Event:
    """Parse one JSON line; invalid JSON is an :class:`EventError` too."""
    from tasking.jsonfile import check_shape

    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise EventError(where or "event", f"not valid JSON ({exc.msg} at column {exc.colno})") from None
    except RecursionError:
        raise EventError(where or "event", "is nested too deep") from None
    problem = check_shape(obj)
    if problem:
        raise EventError(where or "event", problem)
    return event_from_dict(obj, where)
