"""Run-time changes of the policy manager reach the cached decisions (issue 19, mutation 6).

The manager caches one decision per (type, criticality, own tags); every setter must empty
that cache.  Each test decides once (filling the cache), changes one setting at run time and
decides again through the public API (`should_send`, `Pipeline`).
"""

from __future__ import annotations

import pytest

from tasking.events import (
    ConflictMode,
    Event,
    EventError,
    Pipeline,
    Policy,
    PolicyManager,
    PolicySet,
    TagConfig,
    TagPolicy,
    TagRegistry,
)

SP, SM = Policy.SEND, Policy.SUPPRESS


def conflicted(**kwargs: object) -> PolicyManager:
    """'x.e' carries tags a and b; a says S-, then b says S+: a conflict resolved S+ by last_wins."""
    mgr = PolicyManager(TagRegistry(TagConfig(manual=(("a", ("x.e",)), ("b", ("x.e",))))), **kwargs)
    mgr.define("a", SM)
    mgr.define("b", SP)
    return mgr


EV = Event("x.e", 1.0, "r1")


def test_changing_the_conflict_mode_at_run_time_changes_the_decision():
    mgr = conflicted(default="silent")
    assert mgr.should_send(EV)  # last_wins: S+ (the decision is cached now)
    mgr.mode = "default"  # the conflict now falls back to D = silent
    assert mgr.mode is ConflictMode.DEFAULT
    assert not mgr.should_send(EV)
    mgr.mode = ConflictMode.LAST_WINS
    assert mgr.should_send(EV)


def test_changing_the_mode_inside_a_running_pipeline():
    mgr = conflicted(default="silent")
    pipe = Pipeline([], mgr)
    pipe.run([Event("x.e", 1.0, "r1")])
    mgr.mode = "default"
    pipe.run([Event("x.e", 2.0, "r1")])
    mgr.mode = "last_wins"
    pipe.run([Event("x.e", 3.0, "r1")])
    assert [e.time for e in pipe.sent] == [1.0, 3.0]


def test_changing_the_default_at_run_time_changes_the_decision():
    mgr = PolicyManager(default="communicative")
    ev = Event("y.e", 0.0, "r1")
    assert mgr.should_send(ev)
    mgr.default = "silent"
    assert mgr.default is SM and not mgr.should_send(ev)


def test_define_remove_clear_and_load_at_run_time():
    mgr = PolicyManager(default="silent")
    ev = Event("victim.found", 0.0, "r1")
    assert not mgr.should_send(ev)
    mgr.define("victim", "S+")
    assert mgr.should_send(ev)
    mgr.remove("victim")
    assert not mgr.should_send(ev)
    mgr.define("victim", "S+")
    mgr.clear()
    assert not mgr.should_send(ev) and mgr.policies == ()
    mgr.load(PolicySet(default=SP, policies=(TagPolicy("victim", SM),)))
    assert not mgr.should_send(ev) and mgr.should_send(Event("other.e", 0.0, "r1"))
    with pytest.raises(EventError) as exc:
        mgr.remove("nothing")
    assert exc.value.field == "tag" and "'nothing' has no policy" in str(exc.value)


def test_a_tag_change_at_run_time_changes_the_decision():
    mgr = PolicyManager(default="silent")
    mgr.define("important", "S+")
    ev = Event("z.e", 0.0, "r1")
    assert not mgr.should_send(ev)
    mgr.tags.add("important", "z.e")
    assert mgr.should_send(ev)
    mgr.tags.remove("important", "z.e")
    assert not mgr.should_send(ev)


def test_an_answer_recorded_at_run_time_changes_the_decision():
    mgr = conflicted(default="silent", mode="ask")  # no resolver: pending, the latest (S+) applies
    assert mgr.evaluate("x.e").pending and mgr.should_send(EV)
    mgr.resolve("x.e", "S-")
    assert not mgr.should_send(EV) and not mgr.evaluate("x.e").pending
    assert mgr.evaluate("x.e").resolved is SM
