"""Queries: decisions a robot hands to the query manager (thesis 5.1.1).

A :class:`Query` is a special event: it has a dotted type (its prefixes are
automatic tags, as for every event), tags, the querist robot and a payload,
and in addition the description of the decision and its possible answers,
either a fixed set of options or a free numeric parameter with bounds
(:class:`NumericRange`), plus an optional suggested answer.
:meth:`Query.to_event` gives the :class:`~tasking.events.event.Event` sent
to the supervisor.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, TypeAlias

import numpy as np

from tasking.events.event import Criticality, Event, Image
from tasking.queries.errors import QueryError, check_query_type, check_tag
from tasking.queries.modes import Mode

__all__ = [
    "AnswerValue",
    "JsonValue",
    "NumericRange",
    "Query",
    "freeze_json",
    "options_from_dict",
    "options_to_dict",
    "thaw_json",
]

AnswerValue: TypeAlias = str | int | float
"""An answer: one of a fixed set of option strings, or a number in a :class:`NumericRange`."""

JsonValue: TypeAlias = None | bool | int | float | str | tuple["JsonValue", ...] | Mapping[str, "JsonValue"]
"""A frozen JSON value: scalars, tuples (lists) and read-only mappings (objects)."""


def _tags(value: Any, name: str) -> tuple[str, ...]:
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise QueryError(name, f"must be a list of strings, got {value!r}")
    tags = tuple(check_tag(t, f"{name}[{i}]") for i, t in enumerate(value))
    dup = next((t for t in tags if tags.count(t) > 1), None)
    if dup is not None:
        raise QueryError(name, f"tag {dup!r} is listed twice")
    return tags


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise QueryError(name, f"must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise QueryError(name, f"must be finite, got {v!r}")
    return v


def freeze_json(value: Any, name: str) -> JsonValue:
    """Validate a JSON value and make it immutable (lists -> tuples, objects -> read-only mappings).

    NumPy scalars become Python numbers; NaN, infinities and other types are refused.
    """
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int | np.integer) and not isinstance(value, bool):
        return int(value)
    if isinstance(value, float | np.floating):
        return _number(value, name)
    if isinstance(value, Mapping):
        out: dict[str, JsonValue] = {}
        for k, v in value.items():
            if not isinstance(k, str) or not k:
                raise QueryError(name, f"keys must be non-empty strings, got {k!r}")
            out[k] = freeze_json(v, f"{name}.{k}")
        return MappingProxyType(out)
    if isinstance(value, list | tuple):
        return tuple(freeze_json(v, f"{name}[{i}]") for i, v in enumerate(value))
    raise QueryError(name, f"must be a JSON value, got {type(value).__name__}")


def thaw_json(value: Any) -> Any:
    """The plain JSON form (lists and dicts) of a frozen value."""
    if isinstance(value, tuple | list):
        return [thaw_json(v) for v in value]
    if isinstance(value, Mapping):
        return {k: thaw_json(v) for k, v in value.items()}
    return value


@dataclass(frozen=True)
class NumericRange:
    """A free numeric parameter with bounds, ``low <= value <= high``.

    Parameters
    ----------
    low, high : float
        Finite bounds, ``low <= high``.
    integer : bool
        Only whole numbers are valid answers (they are returned as ``int``).
    """

    low: float
    high: float
    integer: bool = False

    def __post_init__(self) -> None:
        low = _number(self.low, "options.low")
        high = _number(self.high, "options.high")
        if not isinstance(self.integer, bool):
            raise QueryError("options.integer", f"must be true or false, got {self.integer!r}")
        if low > high:
            raise QueryError("options.high", f"must be >= low ({low:g}), got {high:g}")
        if self.integer and (math.ceil(low) > math.floor(high)):
            raise QueryError("options", f"[{low:g}, {high:g}] contains no whole number")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    def check(self, value: Any, name: str = "answer") -> int | float:
        """``value`` as a valid answer (``int`` for integer ranges).

        Raises
        ------
        QueryError
            ``name`` if it is not a number inside the bounds.
        """
        v = _number(value, name)
        if not self.low <= v <= self.high:
            raise QueryError(name, f"must lie in [{self.low:g}, {self.high:g}], got {v:g}")
        if self.integer:
            if not v.is_integer():
                raise QueryError(name, f"must be a whole number, got {v:g}")
            return int(v)
        return v

    @property
    def lower(self) -> int | float:
        """The smallest valid answer (the default answer of a range)."""
        return math.ceil(self.low) if self.integer else self.low

    def to_dict(self) -> dict[str, Any]:
        """``{"low": ..., "high": ..., "integer": ...}``."""
        return {"low": self.low, "high": self.high, "integer": self.integer}


Options: TypeAlias = tuple[str, ...] | NumericRange
"""The possible answers: a fixed set of option strings, or a :class:`NumericRange`."""


def options_to_dict(options: Options) -> list[str] | dict[str, Any]:
    """JSON form: a list of strings, or the range object."""
    return options.to_dict() if isinstance(options, NumericRange) else list(options)


def options_from_dict(obj: Any, name: str = "options") -> Options:
    """Inverse of :func:`options_to_dict`."""
    if isinstance(obj, Mapping):
        extra = sorted(set(obj) - {"low", "high", "integer"})
        if extra:
            raise QueryError(f"{name}.{extra[0]}", "unknown field")
        for req in ("low", "high"):
            if req not in obj:
                raise QueryError(f"{name}.{req}", "is required")
        return NumericRange(obj["low"], obj["high"], obj.get("integer", False))
    return _options(obj, name)


def _options(value: Any, name: str) -> Options:
    if isinstance(value, NumericRange):
        return value
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise QueryError(name, f"must be a list of option strings or a NumericRange, got {value!r}")
    opts = tuple(value)
    if not opts:
        raise QueryError(name, "must offer at least one option")
    for i, o in enumerate(opts):
        if not isinstance(o, str) or not o.strip():
            raise QueryError(f"{name}[{i}]", f"must be a non-empty string, got {o!r}")
    dup = next((o for o in opts if opts.count(o) > 1), None)
    if dup is not None:
        raise QueryError(name, f"option {dup!r} is listed twice")
    return opts


def check_answer(options: Options, value: Any, name: str = "answer") -> AnswerValue:
    """``value`` as a valid answer for ``options``."""
    if isinstance(options, NumericRange):
        return options.check(value, name)
    if not isinstance(value, str) or value not in options:
        raise QueryError(name, f"must be one of {', '.join(map(repr, options))}; got {value!r}")
    return value


def _escape(text: str) -> str:
    return text.replace("{", "{{").replace("}", "}}")


@dataclass(frozen=True)
class Query:
    """A decision handed from a robot to the query manager (thesis 5.1.1).

    Parameters
    ----------
    type : str
        Dotted query type, e.g. ``rescue.victim.verify``; modes are chosen per
        type and per tag (its prefixes ``rescue``, ``rescue.victim`` are tags).
    description : str
        The decision, as shown to the supervisor.
    options : sequence of str or NumericRange
        A fixed set of options (non-empty, distinct strings) or a free numeric
        parameter with bounds.
    suggestion : str or number, optional
        The querist's suggested answer; must be one of the options.
    tags : sequence of str
        Tags of this occurrence (besides the type's own tags).
    payload : mapping
        JSON values describing the situation (``routes``, ``gap``, ``score``,
        ...); stored read-only.
    robot : str
        The querist.
    criticality : Criticality
        Notification level of the query event.
    location : tuple of float, optional
        Where the decision is needed (2-D or 3-D).
    image : bytes, optional
        An image payload, PNG unless ``media_type`` says otherwise.
    media_type : str
        MIME type of ``image``.
    t_veto : float, optional
        Seconds the supervisor has to veto in AV mode; the manager's default if
        omitted.
    default_mode : Mode, optional
        The querist's proposed mode, used when no mode policy names the type
        or one of its tags (before the policy's default).
    id : int, optional
        Assigned by the manager when the query is asked.
    time : float, optional
        When the query was asked (stamped by the manager from its clock).
    """

    type: str
    description: str
    options: Options
    suggestion: AnswerValue | None = None
    tags: tuple[str, ...] = ()
    payload: Mapping[str, JsonValue] = field(default_factory=lambda: MappingProxyType({}))
    robot: str = "team"
    criticality: Criticality = Criticality.INFORMATION
    location: tuple[float, ...] | None = None
    image: bytes | None = field(default=None, repr=False)
    media_type: str = "image/png"
    t_veto: float | None = None
    default_mode: Mode | None = None
    id: int | None = None
    time: float | None = None

    def __post_init__(self) -> None:
        check_query_type(self.type, "type")
        if not isinstance(self.description, str) or not self.description.strip():
            raise QueryError("description", f"must be a non-empty string, got {self.description!r}")
        opts = _options(self.options, "options")
        object.__setattr__(self, "options", opts)
        if self.suggestion is not None:
            object.__setattr__(self, "suggestion", check_answer(opts, self.suggestion, "suggestion"))
        object.__setattr__(self, "tags", _tags(self.tags, "tags"))
        if not isinstance(self.payload, Mapping):
            raise QueryError("payload", f"must be an object, got {type(self.payload).__name__}")
        object.__setattr__(self, "payload", freeze_json(self.payload, "payload"))
        r = self.robot
        if not isinstance(r, str) or not r or any(c.isspace() for c in r):
            raise QueryError("robot", f"must be a non-empty string without spaces, got {r!r}")
        if not isinstance(self.criticality, Criticality):
            try:
                object.__setattr__(self, "criticality", Criticality.parse(self.criticality))
            except ValueError:
                raise QueryError(
                    "criticality", f"must be information, warning or error, got {self.criticality!r}"
                ) from None
        if self.location is not None:
            loc = self.location
            if isinstance(loc, str) or not isinstance(loc, Sequence) or len(loc) not in (2, 3):
                raise QueryError("location", f"must be a list of 2 or 3 coordinates, got {loc!r}")
            coords = tuple(_number(v, f"location[{k}]") for k, v in enumerate(loc))
            object.__setattr__(self, "location", coords)
        if self.image is not None and not isinstance(self.image, bytes):
            raise QueryError("image", f"must be bytes, got {type(self.image).__name__}")
        if not isinstance(self.media_type, str) or "/" not in self.media_type:
            raise QueryError("media_type", f"must be a MIME type, got {self.media_type!r}")
        if self.t_veto is not None:
            tv = _number(self.t_veto, "t_veto")
            if tv < 0:
                raise QueryError("t_veto", f"must be >= 0, got {tv:g}")
            object.__setattr__(self, "t_veto", tv)
        if self.default_mode is not None:
            object.__setattr__(self, "default_mode", Mode.parse(self.default_mode, "default_mode"))
        if self.id is not None and (isinstance(self.id, bool) or not isinstance(self.id, int) or self.id < 1):
            raise QueryError("id", f"must be a positive integer, got {self.id!r}")
        if self.time is not None:
            object.__setattr__(self, "time", _number(self.time, "time"))

    # -- answers -----------------------------------------------------------------
    @property
    def is_numeric(self) -> bool:
        """Whether the options are a free numeric parameter."""
        return isinstance(self.options, NumericRange)

    def check_answer(self, value: Any, name: str = "answer") -> AnswerValue:
        """``value`` as a valid answer to this query.

        Raises
        ------
        QueryError
            ``name`` if it is not one of the options (or outside the range).
        """
        return check_answer(self.options, value, name)

    def default_answer(self) -> AnswerValue:
        """The autonomous default (AD): the suggestion, else the first option, else the lower bound."""
        if self.suggestion is not None:
            return self.suggestion
        if isinstance(self.options, NumericRange):
            return self.options.lower
        return self.options[0]

    # -- the event ---------------------------------------------------------------
    def to_event(self, time: float | None = None) -> Event:
        """The query as an :class:`~tasking.events.event.Event` for the supervisor.

        The event has the query's type, robot, criticality, tags, location and
        image; its text is the description, and its ``params`` hold
        ``query_id`` (once asked), ``options``, ``suggestion``, ``t_veto`` and
        the ``payload``.

        Parameters
        ----------
        time : float, optional
            Event time; defaults to the query's ``time``.

        Raises
        ------
        QueryError
            ``time`` if neither is set (ask the query through a manager first).
        """
        t = time if time is not None else self.time
        if t is None:
            raise QueryError("time", "is not set; ask the query through a QueryManager or pass a time")
        params: dict[str, Any] = {"options": options_to_dict(self.options)}
        if self.id is not None:
            params["query_id"] = self.id
        if self.suggestion is not None:
            params["suggestion"] = self.suggestion
        if self.t_veto is not None:
            params["t_veto"] = self.t_veto
        if self.payload:
            params["payload"] = thaw_json(self.payload)
        return Event(
            type=self.type,
            time=t,
            robot=self.robot,
            criticality=self.criticality,
            tags=self.tags,
            location=self.location,
            image=Image(data=self.image, media_type=self.media_type) if self.image is not None else None,
            text=_escape(self.description),
            params=params,
        )

    def to_dict(self) -> dict[str, Any]:
        """A JSON object of the query (the image is left out; see :meth:`to_event`)."""
        d: dict[str, Any] = {
            "type": self.type,
            "description": self.description,
            "options": options_to_dict(self.options),
            "robot": self.robot,
        }
        if self.id is not None:
            d["id"] = self.id
        if self.time is not None:
            d["time"] = self.time
        if self.suggestion is not None:
            d["suggestion"] = self.suggestion
        if self.tags:
            d["tags"] = list(self.tags)
        if self.payload:
            d["payload"] = thaw_json(self.payload)
        if self.criticality is not Criticality.INFORMATION:
            d["criticality"] = self.criticality.label
        if self.location is not None:
            d["location"] = list(self.location)
        if self.t_veto is not None:
            d["t_veto"] = self.t_veto
        if self.default_mode is not None:
            d["default_mode"] = self.default_mode.value
        return d
