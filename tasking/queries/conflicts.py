"""Policy conflicts put to the supervisor as queries (thesis 4.3, conflict mode "ask").

:class:`QueryConflictResolver` implements the events package's
:class:`~tasking.events.policies.ConflictResolver`: each conflict becomes a
query of type ``events.policy.conflict`` with the options ``S+``, ``S-`` and
``D`` and the preliminary (most recent) policy as suggestion.  An answer that
is there at once (AD, AR, AA modes) is returned; otherwise the preliminary
policy applies and the answer, when it arrives, is passed to
:meth:`PolicyManager.resolve`.
"""

from __future__ import annotations

from tasking.events.policies import Conflict, Policy, PolicyManager
from tasking.queries.manager import QueryManager
from tasking.queries.query import Query

__all__ = ["CONFLICT_TYPE", "QueryConflictResolver"]

CONFLICT_TYPE = "events.policy.conflict"


class QueryConflictResolver:
    """Ask the supervisor, through the query manager, which policy an event type gets.

    Parameters
    ----------
    manager : QueryManager
        Where the queries go.
    policies : PolicyManager, optional
        Receives late answers through ``resolve``; set it with :meth:`attach`
        when the resolver is created before the policy manager.
    """

    def __init__(self, manager: QueryManager, policies: PolicyManager | None = None) -> None:
        self.manager = manager
        self.policies = policies

    def attach(self, policies: PolicyManager) -> None:
        """Set the policy manager that late answers resolve."""
        self.policies = policies

    def ask(self, conflict: Conflict) -> Policy | None:
        """Raise the conflict query; its answer if already decided, else ``None``."""
        sources = ", ".join(f"{s.tag}: {s.policy.value}" for s in conflict.sources)
        query = Query(
            CONFLICT_TYPE,
            f"policies of {conflict.event_type} contradict each other ({sources}); send it?",
            tuple(p.value for p in conflict.options()),
            suggestion=conflict.preliminary.value,
            tags=conflict.tags,
            payload={"event_type": conflict.event_type},
        )
        handle = self.manager.ask(query)
        if handle.done():
            return Policy.parse(handle.answer(), "answer")
        event_type = conflict.event_type

        def late(ack: object) -> None:
            if handle.done() and self.policies is not None:
                unsubscribe()
                self.policies.resolve(event_type, str(handle.answer()))

        unsubscribe = self.manager.subscribe(late)
        return None
