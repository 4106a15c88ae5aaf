"""Event-based communication between the robot team and the supervisor (thesis chapter 4).

- :mod:`~tasking.events.event`: immutable :class:`Event` with criticality,
  tags and payload (location, image, map, sub-events, parameterised text),
  JSON round-trip.
- Operators (4.1.3), declared by frozen definitions and run by an
  event-time :class:`Engine`: :class:`Change`, :class:`Negation`,
  :class:`And`, :class:`Or`, :class:`FollowedBy` (sequence), :class:`Count`,
  :class:`Gather` (collection), :class:`Filter`, and the :class:`SignOfLife`
  watchdog (4.2.1); :class:`Rules` load them from a file.
- :class:`TagRegistry` (4.2.2), :class:`PolicyManager` and :class:`PolicySet` (4.3).
- :class:`Pipeline`: operators, tagging and policy filter together;
  :func:`replay` of a recorded stream; :class:`EventLog` (SQLite, WAL).

Importing this package has no side effects.
"""

from __future__ import annotations

import sys
import types
from typing import TYPE_CHECKING, Any

from tasking._lazy import lazy_attributes

if TYPE_CHECKING:  # the names for type checkers; at run time __getattr__ imports each on first use
    from tasking.events.config import OPERATORS, Rules, load_rules, operator_from_dict, save_rules
    from tasking.events.engine import Engine
    from tasking.events.errors import EventError
    from tasking.events.event import (
        Criticality,
        Event,
        Image,
        MapExcerpt,
        Params,
        event_from_dict,
        event_from_json,
        event_to_dict,
        event_to_json,
    )
    from tasking.events.expr import Expression
    from tasking.events.log import EventLog, LogEntry
    from tasking.events.operators import Change, Filter, OperatorSpec, Or
    from tasking.events.pipeline import Pipeline, Summary, Tally
    from tasking.events.policies import (
        Conflict,
        ConflictMode,
        ConflictResolver,
        EventPolicy,
        Policy,
        PolicyManager,
        PolicySet,
        PolicyStore,
        RecordedAnswers,
        TagPolicy,
        load_policies,
        save_policies,
    )
    from tasking.events.replay import ReplayResult, iter_stream, read_stream, replay, write_stream
    from tasking.events.sequence import FollowedBy, Negation
    from tasking.events.tags import TagConfig, TagRegistry, prefix_tags
    from tasking.events.watchdog import SignOfLife
    from tasking.events.windows import And, Count, Gather

_HOME = {
    "And": "tasking.events.windows",
    "Change": "tasking.events.operators",
    "Conflict": "tasking.events.policies",
    "ConflictMode": "tasking.events.policies",
    "ConflictResolver": "tasking.events.policies",
    "Count": "tasking.events.windows",
    "Criticality": "tasking.events.event",
    "Engine": "tasking.events.engine",
    "Event": "tasking.events.event",
    "event_from_dict": "tasking.events.event",
    "event_from_json": "tasking.events.event",
    "event_to_dict": "tasking.events.event",
    "event_to_json": "tasking.events.event",
    "EventError": "tasking.events.errors",
    "EventLog": "tasking.events.log",
    "EventPolicy": "tasking.events.policies",
    "Expression": "tasking.events.expr",
    "Filter": "tasking.events.operators",
    "FollowedBy": "tasking.events.sequence",
    "Gather": "tasking.events.windows",
    "Image": "tasking.events.event",
    "iter_stream": "tasking.events.replay",
    "load_policies": "tasking.events.policies",
    "load_rules": "tasking.events.config",
    "LogEntry": "tasking.events.log",
    "MapExcerpt": "tasking.events.event",
    "Negation": "tasking.events.sequence",
    "operator_from_dict": "tasking.events.config",
    "OPERATORS": "tasking.events.config",
    "OperatorSpec": "tasking.events.operators",
    "Or": "tasking.events.operators",
    "Params": "tasking.events.event",
    "Pipeline": "tasking.events.pipeline",
    "Policy": "tasking.events.policies",
    "PolicyManager": "tasking.events.policies",
    "PolicySet": "tasking.events.policies",
    "PolicyStore": "tasking.events.policies",
    "prefix_tags": "tasking.events.tags",
    "read_stream": "tasking.events.replay",
    "RecordedAnswers": "tasking.events.policies",
    "replay": "tasking.events.replay",
    "ReplayResult": "tasking.events.replay",
    "Rules": "tasking.events.config",
    "save_policies": "tasking.events.policies",
    "save_rules": "tasking.events.config",
    "SignOfLife": "tasking.events.watchdog",
    "Summary": "tasking.events.pipeline",
    "TagConfig": "tasking.events.tags",
    "TagPolicy": "tasking.events.policies",
    "TagRegistry": "tasking.events.tags",
    "Tally": "tasking.events.pipeline",
    "write_stream": "tasking.events.replay",
}
"""The module each public name lives in (PEP 562 lazy attributes: a fast ``import tasking.events``)."""

__all__ = [
    "OPERATORS",
    "And",
    "Change",
    "Conflict",
    "ConflictMode",
    "ConflictResolver",
    "Count",
    "Criticality",
    "Engine",
    "Event",
    "EventError",
    "EventLog",
    "EventPolicy",
    "Expression",
    "Filter",
    "FollowedBy",
    "Gather",
    "Image",
    "LogEntry",
    "MapExcerpt",
    "Negation",
    "OperatorSpec",
    "Or",
    "Params",
    "Pipeline",
    "Policy",
    "PolicyManager",
    "PolicySet",
    "PolicyStore",
    "RecordedAnswers",
    "ReplayResult",
    "Rules",
    "SignOfLife",
    "Summary",
    "TagConfig",
    "TagPolicy",
    "TagRegistry",
    "Tally",
    "event_from_dict",
    "event_from_json",
    "event_to_dict",
    "event_to_json",
    "iter_stream",
    "load_policies",
    "load_rules",
    "operator_from_dict",
    "prefix_tags",
    "read_stream",
    "replay",
    "save_policies",
    "save_rules",
    "write_stream",
]


_DEPRECATED = {
    "Sequence": ("FollowedBy", "the old name shadows collections.abc.Sequence"),
    "Collection": ("Gather", "the old name shadows collections.abc.Collection"),
}
"""Old names that shadowed ``collections.abc``; aliases for one release."""

__getattr__, __dir__ = lazy_attributes(__name__, _HOME, __all__, _DEPRECATED)


class _Package(types.ModuleType):
    """The package's module type: a public name wins over the submodule of the same name.

    Importing the submodule :mod:`tasking.events.replay` binds it on the
    package as ``replay``, which would hide the function :func:`replay` (the
    eager imports used to rebind it); that binding is skipped, so the name
    resolves to the function through :func:`__getattr__`.  The submodule
    stays in ``sys.modules``.
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if isinstance(value, types.ModuleType) and name in _HOME and value.__name__ == f"{__name__}.{name}":
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
