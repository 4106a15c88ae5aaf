"""Topics: tagging event types (thesis 4.2.2).

A :class:`TagRegistry` maps event types to tags in two ways:

- *automatic* tags from name prefixes: ``victim.found`` is tagged
  ``victim``, ``robot.status.battery`` ``robot`` and ``robot.status``;
- *manual* mappings ``tag -> [event types]``; an entry may be a glob
  pattern (``battery.*``). A tag can be defined with no types yet.

Both can change at run time: :meth:`TagRegistry.add` maps a type to a tag,
:meth:`TagRegistry.remove` takes it out again (if the mapping is automatic
or comes from a pattern, an *exclusion* is recorded), :meth:`TagRegistry.remove_tag`
drops a whole category. Only the manual part (mappings, exclusions, the
automatic-prefix switch) is persisted by :meth:`TagRegistry.save`; the
automatic tags are rebuilt from the names at every start, as 4.2.2 says.

File format (also the ``tags`` section of a rules file)::

    {"auto_prefix": true,
     "manual": {"robot.status": ["signOfLife", "battery.*"]},
     "exclude": {"victim": ["victim.discarded"]}}
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from collections.abc import Sequence as Seq
from dataclasses import dataclass
from fnmatch import fnmatchcase
from pathlib import Path
from typing import Any

from tasking.events.errors import EventError, check_bool, dumps
from tasking.events.event import check_event_type, check_tag
from tasking.jsonfile import read_json

__all__ = ["TagConfig", "TagRegistry", "prefix_tags"]

_Pairs = tuple[tuple[str, tuple[str, ...]], ...]


def prefix_tags(event_type: str) -> tuple[str, ...]:
    """The automatic tags of a type: its proper dotted prefixes, shortest first."""
    parts = event_type.split(".")
    return tuple(".".join(parts[:k]) for k in range(1, len(parts)))


def _is_pattern(entry: str) -> bool:
    return any(c in entry for c in "*?[")


def _check_entry(entry: Any, name: str) -> str:
    if not isinstance(entry, str) or not entry or any(c.isspace() for c in entry):
        raise EventError(name, f"must be an event type or a glob pattern, got {entry!r}")
    if not _is_pattern(entry):
        check_event_type(entry, name)
    return entry


def _pairs(value: Any, name: str) -> _Pairs:
    if isinstance(value, Mapping):
        items = list(value.items())
    elif isinstance(value, Seq) and not isinstance(value, str):
        items = list(value)
    else:
        raise EventError(name, "must be an object {tag: [event types]}")
    out: list[tuple[str, tuple[str, ...]]] = []
    seen: set[str] = set()
    for item in items:
        if not isinstance(item, Seq) or isinstance(item, str) or len(item) != 2:
            raise EventError(name, f"entries must be tag: [event types], got {item!r}")
        tag = check_tag(item[0], name)
        if tag in seen:
            raise EventError(f"{name}.{tag}", "is given twice")
        seen.add(tag)
        types = item[1]
        if isinstance(types, str) or not isinstance(types, Seq):
            raise EventError(f"{name}.{tag}", f"must be a list of event types, got {types!r}")
        entries = tuple(dict.fromkeys(_check_entry(t, f"{name}.{tag}[{i}]") for i, t in enumerate(types)))
        out.append((tag, entries))
    return tuple(out)


@dataclass(frozen=True)
class TagConfig:
    """The persisted (manual) part of a tag registry.

    Parameters
    ----------
    auto_prefix : bool
        Whether name prefixes become tags.
    manual : tuple of (tag, entries)
        Manual mappings; entries are event types or glob patterns.
    exclude : tuple of (tag, entries)
        Types (or patterns) taken out of a tag even if a prefix or pattern maps them.
    """

    auto_prefix: bool = True
    manual: _Pairs = ()
    exclude: _Pairs = ()

    def __post_init__(self) -> None:
        check_bool(self.auto_prefix, "tags.auto_prefix")
        object.__setattr__(self, "manual", _pairs(self.manual, "tags.manual"))
        object.__setattr__(self, "exclude", _pairs(self.exclude, "tags.exclude"))

    def to_dict(self) -> dict[str, Any]:
        """The JSON object."""
        d: dict[str, Any] = {
            "auto_prefix": self.auto_prefix,
            "manual": {t: list(e) for t, e in self.manual},
        }
        exclude = {t: list(e) for t, e in self.exclude if e}
        if exclude:
            d["exclude"] = exclude
        return d

    @classmethod
    def from_dict(cls, obj: Any, where: str = "tags") -> TagConfig:
        """Parse the JSON object; errors name the field (``tags.manual.victim[0]``)."""
        if not isinstance(obj, Mapping):
            raise EventError(where, f"must be a JSON object, got {type(obj).__name__}")
        extra = sorted(set(obj) - {"auto_prefix", "manual", "exclude"})
        if extra:
            raise EventError(f"{where}.{extra[0]}", "unknown field")
        try:
            return cls(
                auto_prefix=obj.get("auto_prefix", True),
                manual=obj.get("manual", {}),
                exclude=obj.get("exclude", {}),
            )
        except EventError as exc:
            if where != "tags" and exc.field.startswith("tags"):
                raise EventError(where + exc.field[4:], exc.problem) from None
            raise


class TagRegistry:
    """Run-time mapping of event types to tags (automatic prefixes plus manual mappings).

    Parameters
    ----------
    config : TagConfig, optional
        Initial manual mappings and exclusions.
    """

    def __init__(self, config: TagConfig | None = None) -> None:
        cfg = config if config is not None else TagConfig()
        self._auto = cfg.auto_prefix
        self._manual: dict[str, list[str]] = {t: list(e) for t, e in cfg.manual}
        self._exclude: dict[str, list[str]] = {t: list(e) for t, e in cfg.exclude}
        self._cache: dict[str, tuple[str, ...]] = {}
        self._listeners: list[Callable[[], None]] = []

    # -- queries ---------------------------------------------------------------
    @property
    def auto_prefix(self) -> bool:
        """Whether name prefixes become tags."""
        return self._auto

    def tags_for(self, event_type: str) -> tuple[str, ...]:
        """The tags of ``event_type``: automatic ones first, then manual ones in definition order."""
        hit = self._cache.get(event_type)
        if hit is not None:
            return hit
        out: dict[str, None] = {}
        if self._auto:
            for t in prefix_tags(event_type):
                out[t] = None
        for tag, entries in self._manual.items():
            if any(e == event_type or (_is_pattern(e) and fnmatchcase(event_type, e)) for e in entries):
                out[tag] = None
        for tag in list(out):
            exact = event_type in self._manual.get(tag, ())
            if not exact and any(fnmatchcase(event_type, e) for e in self._exclude.get(tag, ())):
                del out[tag]
        res = tuple(out)
        self._cache[event_type] = res
        return res

    def manual_tags(self) -> tuple[str, ...]:
        """The manually defined tags, including empty categories."""
        return tuple(self._manual)

    def types_for(self, tag: str, known: Iterable[str]) -> tuple[str, ...]:
        """Which of the ``known`` event types carry ``tag``."""
        return tuple(t for t in known if tag in self.tags_for(t))

    # -- changes at run time ---------------------------------------------------
    def define(self, tag: str) -> None:
        """Create a (still empty) manual category."""
        check_tag(tag, "tag")
        self._manual.setdefault(tag, [])
        self._changed()

    def add(self, tag: str, event_type: str) -> None:
        """Map ``event_type`` (or a glob pattern) to ``tag``; lifts an exclusion of it."""
        check_tag(tag, "tag")
        _check_entry(event_type, "event_type")
        entries = self._manual.setdefault(tag, [])
        if event_type not in entries:
            entries.append(event_type)
        excl = self._exclude.get(tag)
        if excl and event_type in excl:
            excl.remove(event_type)
        self._changed()

    def remove(self, tag: str, event_type: str) -> None:
        """Take ``event_type`` out of ``tag``.

        Raises
        ------
        EventError
            ``event_type`` if the type does not carry the tag.
        """
        entries = self._manual.get(tag, [])
        had_exact = event_type in entries
        if had_exact:
            entries.remove(event_type)
            self._changed()
        if tag in self.tags_for(event_type):
            excl = self._exclude.setdefault(tag, [])
            if event_type not in excl:
                excl.append(event_type)
            self._changed()
        elif not had_exact:
            raise EventError("event_type", f"{event_type!r} does not carry the tag {tag!r}")

    def remove_tag(self, tag: str) -> None:
        """Drop the category ``tag``: its manual mappings, and its automatic ones by an exclusion."""
        self._manual.pop(tag, None)
        self._exclude.pop(tag, None)
        if self._auto:
            self._exclude[tag] = ["*"]
        self._changed()

    def set_auto_prefix(self, on: bool) -> None:
        """Switch the automatic prefix tags on or off."""
        self._auto = check_bool(on, "auto_prefix")
        self._changed()

    def subscribe(self, callback: Callable[[], None]) -> None:
        """Call ``callback()`` after every change (the policy manager drops its cache)."""
        self._listeners.append(callback)

    def _changed(self) -> None:
        self._cache.clear()
        for cb in self._listeners:
            cb()

    # -- persistence -------------------------------------------------------------
    def config(self) -> TagConfig:
        """The manual part, as persisted."""
        return TagConfig(
            auto_prefix=self._auto,
            manual=tuple((t, tuple(e)) for t, e in self._manual.items()),
            exclude=tuple((t, tuple(e)) for t, e in self._exclude.items() if e),
        )

    def save(self, path: str | Path) -> None:
        """Write the manual mappings and exclusions (not the automatic tags) as JSON."""
        Path(path).write_text(dumps(self.config().to_dict()) + "\n", encoding="utf-8")

    @classmethod
    def load(cls, path: str | Path) -> TagRegistry:
        """Read a file written by :meth:`save` (or a ``tags`` section)."""
        p = Path(path)
        data = read_json(p, EventError)
        try:
            return cls(TagConfig.from_dict(data))
        except EventError as exc:
            raise EventError(f"{p}: {exc.field.removeprefix('tags.')}", exc.problem) from None
