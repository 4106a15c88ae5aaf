"""The events' "ask the supervisor" conflict mode answered through the query manager."""

from __future__ import annotations

from tasking.events import Event, PolicyManager
from tasking.queries import FakeClock, Mode, ModePolicy, QueryManager
from tasking.queries.conflicts import CONFLICT_TYPE, QueryConflictResolver


def setup(mode: Mode) -> tuple[QueryManager, PolicyManager]:
    manager = QueryManager(ModePolicy(mode), clock=FakeClock())
    resolver = QueryConflictResolver(manager)
    policies = PolicyManager(default="communicative", mode="ask", resolver=resolver)
    resolver.attach(policies)
    policies.define("victim", "S+")
    policies.define("perception", "S-")
    return manager, policies


EVENT = Event("victim.found", 1.0, "ugv1", tags=("perception",))


def test_a_late_supervisor_answer_resolves_the_conflict():
    manager, policies = setup(Mode.SD)
    assert policies.should_send(EVENT) is False  # the preliminary (newest) policy, S-, applies
    (pending,) = manager.pending()
    assert pending.query.type == CONFLICT_TYPE and pending.query.options == ("S+", "S-", "D")
    assert "victim: S+, perception: S-" in pending.query.description
    manager.answer(pending.id, "S+")
    assert policies.should_send(EVENT) is True
    assert manager.pending() == ()


def test_an_autonomous_default_answers_at_once():
    manager, policies = setup(Mode.AD)
    assert policies.should_send(EVENT) is False  # AD takes the suggestion: the preliminary S-
    assert manager.pending() == () and len(manager.acknowledgements) == 1


def test_the_acknowledgement_of_a_conflict_query_is_evaluated_again():
    # the query carries the event's tags, criticality tag included; evaluating its acknowledgement
    # (which has them too) used to raise "tag 'criticality.information' is listed twice"
    manager, policies = setup(Mode.AD)
    policies.should_send(EVENT)
    (ack,) = manager.acknowledgements
    assert "criticality.information" in ack.tags and "perception" in ack.tags
    assert policies.should_send(ack) in (True, False)
    tags = manager.acknowledgements[-1].tags
    assert len(tags) == len(set(tags))
