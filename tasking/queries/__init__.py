"""Robot-initiated queries and the query manager (thesis 5.1), and AV incumbent queries (7.4.3).

- :class:`Query` (:mod:`~tasking.queries.query`): a special event carrying
  a decision, its options (a fixed set or a :class:`NumericRange`), an
  optional suggestion, tags and a payload; :meth:`Query.to_event`.
- :class:`Mode` and :class:`ModePolicy` (:mod:`~tasking.queries.modes`):
  SD, AC, AV, AD, AR, AA chosen per query type or tag, at run time.
- :class:`QueryManager` and :class:`QueryHandle`
  (:mod:`~tasking.queries.manager`): asking, answering, confirming and
  vetoing; acknowledgement events; timing through an injected
  :class:`Clock` (:class:`SystemClock`, :class:`FakeClock`).
- :class:`DecisionLog` (:mod:`~tasking.queries.log`): decisions, veto
  rates, promotion proposals, JSON export.
- :mod:`~tasking.queries.examples`: the examples of 5.1.3.
- :mod:`~tasking.queries.incumbent`: incumbent queries,
  :class:`IncumbentSupervisor` for the planner callback, PNG rendering and
  automated supervision rules.

Importing this package has no side effects (matplotlib and scipy are
imported only when used).
"""

from __future__ import annotations

from tasking.queries.clock import Clock, FakeClock, SystemClock
from tasking.queries.errors import QueryClosedError, QueryError, QueryPendingError
from tasking.queries.incumbent import (
    CONTINUE,
    INCUMBENT_TYPE,
    STOP,
    IncumbentEntry,
    IncumbentSupervisor,
    PlotUnavailableError,
    incumbent_query,
    render_routes_png,
    room_clusters,
    routes_separated,
    stop_when_any,
    stop_when_gap_below,
    stop_when_rooms_separated,
)
from tasking.queries.log import AnsweredBy, Decision, DecisionLog, Promotion, TypeStats
from tasking.queries.manager import (
    ACK_TYPE,
    WITHDRAWN_TYPE,
    DecisionFunction,
    PendingQuery,
    QueryHandle,
    QueryManager,
)
from tasking.queries.modes import Mode, ModeChoice, ModePolicy
from tasking.queries.query import AnswerValue, NumericRange, Query

__all__ = [
    "ACK_TYPE",
    "CONTINUE",
    "INCUMBENT_TYPE",
    "STOP",
    "WITHDRAWN_TYPE",
    "AnswerValue",
    "AnsweredBy",
    "Clock",
    "Decision",
    "DecisionFunction",
    "DecisionLog",
    "FakeClock",
    "IncumbentEntry",
    "IncumbentSupervisor",
    "Mode",
    "ModeChoice",
    "ModePolicy",
    "NumericRange",
    "PendingQuery",
    "PlotUnavailableError",
    "Promotion",
    "Query",
    "QueryClosedError",
    "QueryError",
    "QueryHandle",
    "QueryManager",
    "QueryPendingError",
    "SystemClock",
    "TypeStats",
    "incumbent_query",
    "render_routes_png",
    "room_clusters",
    "routes_separated",
    "stop_when_any",
    "stop_when_gap_below",
    "stop_when_rooms_separated",
]
