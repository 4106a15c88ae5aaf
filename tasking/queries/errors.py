"""The error types of the query subsystem and the name checks shared by its modules."""

from __future__ import annotations

import re
from typing import Any

from tasking.errors import InputError

__all__ = ["QueryClosedError", "QueryError", "QueryPendingError"]


class QueryError(InputError):
    """Invalid query data, answer, mode policy or supervisor action.

    Parameters
    ----------
    field : str
        Path of the offending field, e.g. ``"options[2]"``, ``"suggestion"``
        or ``"payload.routes.uav1"``.
    problem : str
        What is wrong with it.

    Attributes
    ----------
    field, problem : str
        As given.
    """

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


class QueryClosedError(QueryError):
    """A supervisor action on a query that is already answered (or withdrawn).

    Typical race: the t_veto deadline passed before the veto arrived.
    """


class QueryPendingError(QueryError):
    """The answer of a query that is still open was asked for."""


_TYPE_RE = re.compile(r"[A-Za-z0-9_\-]+(\.[A-Za-z0-9_\-]+)*\Z")


def check_query_type(value: Any, name: str = "type") -> str:
    """A dotted query type such as ``rescue.victim.verify`` (the event-type syntax)."""
    if not isinstance(value, str) or not _TYPE_RE.match(value):
        raise QueryError(
            name, f"must be a dotted name like 'victim.verify' (letters, digits, _ and -), got {value!r}"
        )
    return value


def check_tag(value: Any, name: str) -> str:
    """A tag: a non-empty string without leading or trailing whitespace."""
    if not isinstance(value, str) or not value.strip() or value != value.strip():
        raise QueryError(name, f"must be a non-empty string, got {value!r}")
    return value
