"""Declarative operator definitions: the RULES file.

A rules file is a JSON object::

    {"description": "free text, ignored",
     "tags": {"auto_prefix": true, "manual": {"robot.status": ["signOfLife"]}},
     "operators": [
        {"op": "change", "input": "referee.score", "value": "own", "delta": 0,
         "direction": "increase", "output": "goal.own"},
        {"op": "sequence", "first": "goal.own", "second": "goal.own",
         "interrupt": ["goal.opponent"], "output": "run.own.pair"}
     ]}

Each operator object has ``op`` (``change``, ``not``, ``and``, ``or``,
``sequence``, ``count``, ``collection``, ``filter``, ``watchdog``), an
``output`` type, optional ``criticality``, ``tags`` and ``text``, and the
fields of its definition class (see :data:`OPERATORS`). Errors name the
field, e.g. ``rules.json: operators[3].within: must be >= 0``.
Operators whose outputs feed back into their own inputs are refused.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from collections.abc import Sequence as Seq
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tasking.events.errors import EventError, dumps
from tasking.events.operators import Change, Filter, OperatorSpec, Or
from tasking.events.sequence import FollowedBy, Negation
from tasking.events.tags import TagConfig
from tasking.events.watchdog import SignOfLife
from tasking.events.windows import And, Count, Gather
from tasking.jsonfile import read_json

__all__ = ["OPERATORS", "Rules", "load_rules", "operator_from_dict", "save_rules"]

OPERATORS: dict[str, type[OperatorSpec]] = {
    cls.kind: cls for cls in (Change, Negation, And, Or, FollowedBy, Count, Gather, Filter, SignOfLife)
}
"""Operator kind (the ``op`` field) -> definition class."""


def operator_from_dict(obj: Any, where: str = "operator") -> OperatorSpec:
    """One operator definition from its rules-file object."""
    if not isinstance(obj, Mapping):
        raise EventError(where, f"must be a JSON object, got {type(obj).__name__}")
    kind = obj.get("op")
    if kind is None:
        raise EventError(f"{where}.op", f"is required (one of {', '.join(OPERATORS)})")
    cls = OPERATORS.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise EventError(f"{where}.op", f"must be one of {', '.join(OPERATORS)}, got {kind!r}")
    return cls.from_dict(obj, where)


def _find_cycle(operators: tuple[OperatorSpec, ...]) -> tuple[int, str] | None:
    """(index of an operator, type) if an operator's output reaches one of its own inputs."""
    consumers: dict[str, list[int]] = {}
    for i, op in enumerate(operators):
        for t in op.inputs():
            consumers.setdefault(t, []).append(i)
    for i, op in enumerate(operators):
        targets = set(op.inputs())
        seen: set[str] = set()
        stack = list(op.outputs())
        while stack:
            t = stack.pop()
            if t in targets:
                return i, t
            if t in seen:
                continue
            seen.add(t)
            for j in consumers.get(t, ()):
                stack.extend(operators[j].outputs())
    return None


@dataclass(frozen=True)
class Rules:
    """A set of operator definitions and the manual tagging.

    Parameters
    ----------
    operators : tuple of OperatorSpec
        In delivery order.
    tags : TagConfig
        Manual tag mappings (the ``tags`` section).
    """

    operators: tuple[OperatorSpec, ...] = ()
    tags: TagConfig = field(default_factory=TagConfig)

    def __post_init__(self) -> None:
        ops = tuple(self.operators)
        for i, op in enumerate(ops):
            if not isinstance(op, OperatorSpec):
                raise EventError(f"operators[{i}]", f"must be an operator definition, got {op!r}")
        cyc = _find_cycle(ops)
        if cyc is not None:
            i, t = cyc
            raise EventError(
                f"operators[{i}]",
                f"its output {ops[i].output!r} feeds back into its own input {t!r}",
            )
        object.__setattr__(self, "operators", ops)
        if not isinstance(self.tags, TagConfig):
            raise EventError("tags", f"must be a TagConfig, got {type(self.tags).__name__}")

    def outputs(self) -> tuple[str, ...]:
        """Every type the operators raise, in definition order."""
        return tuple(dict.fromkeys(t for op in self.operators for t in op.outputs()))

    def to_dict(self) -> dict[str, Any]:
        """The rules-file object."""
        return {"tags": self.tags.to_dict(), "operators": [op.to_dict() for op in self.operators]}

    @classmethod
    def from_dict(cls, obj: Any, where: str = "rules") -> Rules:
        """Parse a rules-file object; errors name the field (``rules.operators[3].within``)."""
        if not isinstance(obj, Mapping):
            raise EventError(where, f"must be a JSON object, got {type(obj).__name__}")
        extra = sorted(set(obj) - {"operators", "tags", "description"})
        if extra:
            raise EventError(f"{where}.{extra[0]}", "unknown field")
        raw = obj.get("operators", [])
        if isinstance(raw, str) or not isinstance(raw, Seq):
            raise EventError(f"{where}.operators", "must be a list of operator objects")
        ops = tuple(operator_from_dict(o, f"{where}.operators[{i}]") for i, o in enumerate(raw))
        tags = TagConfig.from_dict(obj.get("tags", {}), f"{where}.tags")
        try:
            return cls(ops, tags)
        except EventError as exc:
            raise EventError(f"{where}.{exc.field}", exc.problem) from None

    @classmethod
    def of(cls, operators: Iterable[OperatorSpec], tags: TagConfig | None = None) -> Rules:
        """Rules from an iterable of definitions."""
        return cls(tuple(operators), tags if tags is not None else TagConfig())


def load_rules(path: str | Path) -> Rules:
    """Read a RULES file; errors name the file and the field."""
    p = Path(path)
    data = read_json(p, EventError)
    try:
        return Rules.from_dict(data, "rules")
    except EventError as exc:
        raise EventError(f"{p}: {exc.field.removeprefix('rules.')}", exc.problem) from None


def save_rules(path: str | Path, rules: Rules, *, description: str | None = None) -> None:
    """Write a RULES file (two-space indented JSON)."""
    d: dict[str, Any] = {}
    if description:
        d["description"] = description
    d.update(rules.to_dict())
    Path(path).write_text(dumps(d) + "\n", encoding="utf-8")
