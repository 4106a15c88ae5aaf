"""The error type of the event subsystem and the value checks shared by its modules."""

from __future__ import annotations

import json
import math
from typing import Any

from tasking.errors import InputError

__all__ = ["EventError"]


class EventError(InputError):
    """Invalid event data, operator definition, policy or file.

    Parameters
    ----------
    field : str
        Path of the offending field, e.g. ``"rules.operators[2].within"`` or
        ``"stream.jsonl line 4: time"``.
    problem : str
        What is wrong with it.
    leaf : str, optional
        The field name relative to its owner (``"within"``), used by loaders to
        re-prefix the path with the location in a file; defaults to ``field``.

    Attributes
    ----------
    field, problem, leaf : str
        As given.
    """

    def __init__(self, field: str, problem: str, *, leaf: str | None = None) -> None:
        self.field = field
        self.problem = problem
        self.leaf = field if leaf is None else leaf
        super().__init__(f"{field}: {problem}")

    def reprefixed(self, prefix: str) -> EventError:
        """The same problem with the path ``prefix.leaf``."""
        return EventError(f"{prefix}.{self.leaf}" if prefix else self.leaf, self.problem)


def check_number(value: Any, name: str, *, allow_inf: bool = False, leaf: str | None = None) -> float:
    """``value`` as a float; bools, strings, NaN and (unless allowed) infinities are refused."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise EventError(name, f"must be a number, got {value!r}", leaf=leaf)
    v = float(value)
    if math.isnan(v):
        raise EventError(name, "is NaN", leaf=leaf)
    if math.isinf(v) and not allow_inf:
        raise EventError(name, "must be finite", leaf=leaf)
    return v


def check_non_negative(value: Any, name: str, *, leaf: str | None = None) -> float:
    """A finite number >= 0."""
    v = check_number(value, name, leaf=leaf)
    if v < 0:
        raise EventError(name, f"must be >= 0, got {v:g}", leaf=leaf)
    return v


def check_positive(value: Any, name: str, *, leaf: str | None = None) -> float:
    """A finite number > 0."""
    v = check_number(value, name, leaf=leaf)
    if v <= 0:
        raise EventError(name, f"must be > 0, got {v:g}", leaf=leaf)
    return v


def check_int(value: Any, name: str, *, minimum: int = 0, leaf: str | None = None) -> int:
    """An integer >= ``minimum`` (bools refused)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise EventError(name, f"must be an integer, got {value!r}", leaf=leaf)
    if value < minimum:
        raise EventError(name, f"must be >= {minimum}, got {value}", leaf=leaf)
    return value


def check_name(value: Any, name: str, *, leaf: str | None = None) -> str:
    """A non-empty string without whitespace (event types, tags, robot names)."""
    if not isinstance(value, str) or not value or value != value.strip() or any(c.isspace() for c in value):
        raise EventError(name, f"must be a non-empty string without spaces, got {value!r}", leaf=leaf)
    return value


def check_bool(value: Any, name: str, *, leaf: str | None = None) -> bool:
    """A JSON boolean."""
    if not isinstance(value, bool):
        raise EventError(name, f"must be true or false, got {value!r}", leaf=leaf)
    return value


def dumps(obj: Any, *, width: int = 100, indent: int = 2) -> str:
    """JSON for files people read: objects and lists that fit in ``width`` stay on one line."""

    def render(o: Any, level: int) -> str:
        flat = json.dumps(o, ensure_ascii=False)
        pad = " " * (indent * level)
        if len(flat) + len(pad) <= width or not isinstance(o, dict | list) or not o:
            return flat
        inner = " " * (indent * (level + 1))
        if isinstance(o, dict):
            items = [
                f"{inner}{json.dumps(k, ensure_ascii=False)}: {render(v, level + 1)}" for k, v in o.items()
            ]
            return "{\n" + ",\n".join(items) + "\n" + pad + "}"
        items = [f"{inner}{render(v, level + 1)}" for v in o]
        return "[\n" + ",\n".join(items) + "\n" + pad + "]"

    return render(obj, 0)
