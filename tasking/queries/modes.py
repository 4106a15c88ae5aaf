"""Query modes and the mode policy of the query manager (thesis 5.1.2, Figure 5.1).

Three modes transfer the decision to the supervisor:

- ``SD`` supervisor decision: the options are shown without preference and
  the supervisor must choose;
- ``AC`` autonomous with confirmation: a suggested option is highlighted;
  the supervisor confirms it or picks another;
- ``AV`` autonomous with veto: as AC, but the suggestion is taken
  automatically once ``t_veto`` has passed without a veto.

Three decide without the supervisor:

- ``AD`` autonomous default: the suggestion (else the first option, else
  the lower bound of a numeric range);
- ``AR`` autonomous random: a uniformly random option (or value in the
  range) from the manager's seeded generator;
- ``AA`` autonomous algorithm: a pluggable decision function.

:class:`ModePolicy` picks the mode of a query, changeable at run time. Modes
are set per query type and per tag; the **lookup order** is, most specific
first:

1. the query's exact type;
2. the tags attached to the query itself, in the order given;
3. the type's *manual* tags from the tag registry, in registry order;
4. the type's *automatic* prefix tags, longest first
   (``rescue.victim`` before ``rescue`` for ``rescue.victim.verify``);
5. the query's own ``default_mode`` (the querist's proposal);
6. the policy's ``default``.

The first step with a mode set decides. The tags come from a
:class:`~tasking.events.tags.TagRegistry` (anything with
``tags_for(type)``), so the policies of the events and of the queries
share one tagging; without a registry only the automatic prefix tags of
:func:`~tasking.events.tags.prefix_tags` are used.
"""

from __future__ import annotations

import enum
import threading
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

from tasking.events.tags import prefix_tags
from tasking.queries.errors import QueryError, check_query_type, check_tag

if TYPE_CHECKING:  # pragma: no cover
    from tasking.queries.query import Query

__all__ = ["Mode", "ModeChoice", "ModePolicy", "TagSource"]


class Mode(enum.Enum):
    """A query mode (thesis 5.1.2)."""

    SD = "SD"
    AC = "AC"
    AV = "AV"
    AD = "AD"
    AR = "AR"
    AA = "AA"

    @property
    def supervised(self) -> bool:
        """Whether the decision is transferred to the supervisor (SD, AC, AV)."""
        return self in (Mode.SD, Mode.AC, Mode.AV)

    @property
    def highlights(self) -> bool:
        """Whether a suggestion is highlighted for the supervisor (AC, AV)."""
        return self in (Mode.AC, Mode.AV)

    @property
    def label(self) -> str:
        """The long name, e.g. ``autonomous with veto``."""
        return _LABELS[self]

    @classmethod
    def parse(cls, value: Any, name: str = "mode") -> Mode:
        """A mode from its abbreviation (case-insensitive) or the mode itself.

        Raises
        ------
        QueryError
            ``name`` for anything else.
        """
        if isinstance(value, Mode):
            return value
        if isinstance(value, str):
            try:
                return cls(value.upper())
            except ValueError:
                pass
        raise QueryError(name, f"must be one of SD, AC, AV, AD, AR, AA; got {value!r}")


_LABELS = {
    Mode.SD: "supervisor decision",
    Mode.AC: "autonomous with confirmation",
    Mode.AV: "autonomous with veto",
    Mode.AD: "autonomous default",
    Mode.AR: "autonomous random",
    Mode.AA: "autonomous algorithm",
}


class TagSource(Protocol):
    """What the policy needs of a tag registry: the tags of an event type."""

    def tags_for(self, event_type: str) -> tuple[str, ...]:
        """Automatic and manual tags of ``event_type``."""
        ...


@dataclass(frozen=True)
class ModeChoice:
    """The mode of a query and where it came from.

    Attributes
    ----------
    mode : Mode
    source : str
        ``"type"``, ``"tag"``, ``"query"`` (its ``default_mode``) or ``"default"``.
    key : str or None
        The type or tag whose setting decided (``None`` for query/default).
    """

    mode: Mode
    source: str
    key: str | None = None


def lookup_keys(
    query_type: str, own_tags: Iterable[str] = (), registry: TagSource | None = None
) -> tuple[tuple[str, str], ...]:
    """The ``(kind, key)`` candidates of a query in lookup order (see the module docstring).

    ``kind`` is ``"type"`` for the first entry and ``"tag"`` for the rest; a
    tag appears once, at its first (most specific) place.
    """
    auto = prefix_tags(query_type)
    reg = registry.tags_for(query_type) if registry is not None else auto
    auto_set = set(auto)
    manual = [t for t in reg if t not in auto_set]
    auto_present = sorted((t for t in reg if t in auto_set), key=len, reverse=True)
    out: dict[str, None] = {}
    for t in (*own_tags, *manual, *auto_present):
        out.setdefault(t, None)
    return (("type", query_type), *(("tag", t) for t in out))


class ModePolicy:
    """Per-type and per-tag query modes with a default, changeable at run time.

    Parameters
    ----------
    default : Mode or str
        The mode when nothing else applies; ``SD`` (the supervisor decides)
        unless given.
    types : mapping of str to Mode, optional
        Initial modes per exact query type.
    tags : mapping of str to Mode, optional
        Initial modes per tag.
    registry : TagSource, optional
        The tag registry (e.g. the event policy manager's
        :class:`~tasking.events.tags.TagRegistry`); automatic prefix tags only
        if omitted.

    Notes
    -----
    Thread-safe: the supervisor may change modes while the querists ask.
    The lookup order is in the module docstring.
    """

    def __init__(
        self,
        default: Mode | str = Mode.SD,
        *,
        types: Mapping[str, Mode | str] | None = None,
        tags: Mapping[str, Mode | str] | None = None,
        registry: TagSource | None = None,
    ) -> None:
        self._lock = threading.RLock()
        self._default = Mode.parse(default, "default")
        self._types: dict[str, Mode] = {}
        self._tags: dict[str, Mode] = {}
        self.registry = registry
        for k, m in (types or {}).items():
            self.set_type(k, m)
        for k, m in (tags or {}).items():
            self.set_tag(k, m)

    # -- settings --------------------------------------------------------------------
    @property
    def default(self) -> Mode:
        """The mode when no type, tag or query default applies."""
        return self._default

    @default.setter
    def default(self, value: Mode | str) -> None:
        with self._lock:
            self._default = Mode.parse(value, "default")

    @property
    def types(self) -> dict[str, Mode]:
        """A copy of the per-type modes."""
        with self._lock:
            return dict(self._types)

    @property
    def tags(self) -> dict[str, Mode]:
        """A copy of the per-tag modes."""
        with self._lock:
            return dict(self._tags)

    def set_type(self, query_type: str, mode: Mode | str) -> None:
        """Use ``mode`` for queries of exactly ``query_type``."""
        key = check_query_type(query_type, "query_type")
        m = Mode.parse(mode, f"types.{key}")
        with self._lock:
            self._types[key] = m

    def set_tag(self, tag: str, mode: Mode | str) -> None:
        """Use ``mode`` for queries carrying ``tag`` (unless their type has a mode)."""
        key = check_tag(tag, "tag")
        m = Mode.parse(mode, f"tags.{key}")
        with self._lock:
            self._tags[key] = m

    def clear_type(self, query_type: str) -> None:
        """Remove the mode of ``query_type``.

        Raises
        ------
        QueryError
            ``query_type`` if it has none.
        """
        with self._lock:
            if query_type not in self._types:
                raise QueryError("query_type", f"{query_type!r} has no mode set")
            del self._types[query_type]

    def clear_tag(self, tag: str) -> None:
        """Remove the mode of ``tag``.

        Raises
        ------
        QueryError
            ``tag`` if it has none.
        """
        with self._lock:
            if tag not in self._tags:
                raise QueryError("tag", f"{tag!r} has no mode set")
            del self._tags[tag]

    # -- lookup ------------------------------------------------------------------------
    def keys(self, query_type: str, own_tags: Iterable[str] = ()) -> tuple[tuple[str, str], ...]:
        """The ``(kind, key)`` lookup candidates for a query type and its own tags."""
        return lookup_keys(query_type, own_tags, self.registry)

    def resolve(
        self, query_type: str, own_tags: Iterable[str] = (), fallback: Mode | None = None
    ) -> ModeChoice:
        """The mode for a query type with ``own_tags`` and the querist's ``fallback``."""
        candidates = self.keys(query_type, own_tags)
        with self._lock:
            for kind, key in candidates:
                table = self._types if kind == "type" else self._tags
                mode = table.get(key)
                if mode is not None:
                    return ModeChoice(mode, kind, key)
            if fallback is not None:
                return ModeChoice(fallback, "query")
            return ModeChoice(self._default, "default")

    def choice_for(self, query: Query) -> ModeChoice:
        """The :class:`ModeChoice` of ``query`` (its type, tags and ``default_mode``)."""
        return self.resolve(query.type, query.tags, query.default_mode)

    def mode_for(self, query: Query) -> Mode:
        """The mode of ``query``."""
        return self.choice_for(query).mode

    # -- persistence -----------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """``{"default": "SD", "types": {type: mode}, "tags": {tag: mode}}``."""
        with self._lock:
            return {
                "default": self._default.value,
                "types": {k: m.value for k, m in self._types.items()},
                "tags": {k: m.value for k, m in self._tags.items()},
            }

    @classmethod
    def from_dict(cls, obj: Any, *, registry: TagSource | None = None) -> ModePolicy:
        """Parse :meth:`to_dict` output; errors name the field (``tags.victim``)."""
        if not isinstance(obj, Mapping):
            raise QueryError("modes", f"must be a JSON object, got {type(obj).__name__}")
        extra = sorted(set(obj) - {"default", "types", "tags"})
        if extra:
            raise QueryError(extra[0], "unknown field")
        for part in ("types", "tags"):
            if not isinstance(obj.get(part, {}), Mapping):
                raise QueryError(part, "must be an object {name: mode}")
        default = obj.get("default", Mode.SD)
        return cls(default, types=obj.get("types"), tags=obj.get("tags"), registry=registry)

    def __repr__(self) -> str:
        d = self.to_dict()
        return f"ModePolicy(default={d['default']}, types={d['types']}, tags={d['tags']})"
