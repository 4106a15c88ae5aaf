"""Event-based communication between the robot team and the supervisor (thesis chapter 4).

- :mod:`~tasking.events.event`: immutable :class:`Event` with criticality,
  tags and payload (location, image, map, sub-events, parameterised text),
  JSON round-trip.
- Operators (4.1.3), declared by frozen definitions and run by an
  event-time :class:`Engine`: :class:`Change`, :class:`Negation`,
  :class:`And`, :class:`Or`, :class:`Sequence`, :class:`Count`,
  :class:`Collection`, :class:`Filter`, and the :class:`SignOfLife`
  watchdog (4.2.1); :class:`Rules` load them from a file.
- :class:`TagRegistry` (4.2.2), :class:`PolicyManager` and :class:`PolicySet` (4.3).
- :class:`Pipeline`: operators, tagging and policy filter together;
  :func:`replay` of a recorded stream; :class:`EventLog` (SQLite, WAL).

Importing this package has no side effects.
"""

from __future__ import annotations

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
from tasking.events.sequence import Negation, Sequence
from tasking.events.tags import TagConfig, TagRegistry, prefix_tags
from tasking.events.watchdog import SignOfLife
from tasking.events.windows import And, Collection, Count

__all__ = [
    "OPERATORS",
    "And",
    "Change",
    "Collection",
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
    "Sequence",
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
