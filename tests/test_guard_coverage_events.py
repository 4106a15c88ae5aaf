"""Public functions the whole suite never ran (issue 19, coverage report): events, queries, incumbents.

Each test calls the function through its public import and pins what it returns, so that a
one-line break of the function fails it.
"""

from __future__ import annotations

import pytest

from tasking.cli.incumbent_watch import SolveWatch
from tasking.events import Engine, Event, EventError, FollowedBy, Params, Pipeline, PolicyManager, TagRegistry
from tasking.events.tags import TagConfig
from tasking.planning.milp import PlanIncumbent
from tasking.queries import (
    STOP,
    FakeClock,
    IncumbentSupervisor,
    Mode,
    ModePolicy,
    NumericRange,
    Query,
    QueryError,
    QueryManager,
    SystemClock,
)

# ----------------------------------------------------------------------------- engine and pipeline


def test_pending_timers_counts_scheduled_timers_including_cancelled_ones_until_they_pop() -> None:
    eng = Engine([FollowedBy(output="s", first="w", second="!m", within=3.0)])
    assert eng.pending_timers == 0
    eng.push(Event("w", 0.0, "r1"))
    assert eng.pending_timers == 1  # the negated sequence's timeout at 3
    eng.push(Event("w", 1.0, "r1"))
    assert eng.pending_timers == 2
    eng.push(Event("m", 2.0, "r1"))  # cancels both sequences; their timers stay queued
    assert eng.pending_timers == 2
    eng.advance(10.0)
    assert eng.pending_timers == 0
    assert [e.type for e in eng.events] == ["w", "w", "m"]  # cancelled: no "s"


def test_pipeline_push_and_advance_drive_the_engine_and_send_the_timed_output() -> None:
    pipe = Pipeline([FollowedBy(output="s", first="w", second="!m", within=3.0)], PolicyManager())
    pipe.push(Event("w", 0.0, "r1"))
    assert pipe.engine.clock == 0.0 and pipe.engine.pending_timers == 1
    pipe.advance(2.5)
    assert pipe.engine.clock == 2.5 and "s" not in [e.type for e in pipe.sent]
    pipe.advance(3.0)  # a timer fires once the clock moves past its deadline, not at it
    assert pipe.engine.pending_timers == 1 and "s" not in [e.type for e in pipe.sent]
    pipe.advance(3.5)
    assert pipe.engine.pending_timers == 0 and pipe.engine.clock == 3.5
    assert [(e.type, e.time) for e in pipe.sent if e.type == "s"] == [("s", 3.0)]
    with pytest.raises(EventError, match="before the clock"):
        pipe.push(Event("w", 1.0, "r1"))


# ----------------------------------------------------------------------------- events


def test_params_repr_and_merged() -> None:
    p = Params({"a": 1, "b": [1, 2]})
    assert repr(p) == "Params({'a': 1, 'b': (1, 2)})"
    q = p.merged({"b": 3, "c": "x"})
    assert isinstance(q, Params) and dict(q) == {"a": 1, "b": 3, "c": "x"}
    assert dict(p) == {"a": 1, "b": (1, 2)}  # the original is unchanged
    assert p.merged({}) == p and p.merged({}) is not p


def test_event_to_dict_is_the_json_object_without_defaults() -> None:
    e = Event("robot.battery", 1.5, "r1", params={"level": 3}, location=(1.0, 2.0))
    assert e.to_dict() == {
        "type": "robot.battery",
        "time": 1.5,
        "robot": "r1",
        "location": [1.0, 2.0],
        "params": {"level": 3},
    }
    assert Event("x", 0.0, "r2").to_dict() == {"type": "x", "time": 0.0, "robot": "r2"}


def test_tag_registry_auto_prefix_switch_and_types_for() -> None:
    reg = TagRegistry(TagConfig.from_dict({"manual": {"victim": ["robot.victim.*", "camera.hit"]}}))
    known = ["robot.victim.found", "camera.hit", "robot.pose", "x"]
    assert reg.auto_prefix is True
    assert reg.tags_for("robot.victim.found") == ("robot", "robot.victim", "victim")
    assert reg.types_for("robot", known) == ("robot.victim.found", "robot.pose")
    assert reg.types_for("victim", known) == ("robot.victim.found", "camera.hit")
    changes: list[int] = []
    reg.subscribe(lambda: changes.append(1))
    reg.set_auto_prefix(False)
    assert reg.auto_prefix is False and changes == [1]
    assert reg.tags_for("robot.victim.found") == ("victim",)  # the cache was dropped
    assert reg.types_for("robot", known) == ()
    reg.set_auto_prefix(True)
    assert reg.types_for("robot", known) == ("robot.victim.found", "robot.pose")
    with pytest.raises(EventError, match="auto_prefix: must be true or false"):
        reg.set_auto_prefix(1)
    assert TagRegistry(TagConfig.from_dict({"auto_prefix": False})).auto_prefix is False


# ----------------------------------------------------------------------------- queries


def test_clock_reprs() -> None:
    assert repr(SystemClock()) == "SystemClock()"
    clk = FakeClock()
    assert repr(clk) == "FakeClock(0.0)"
    clk.advance(2.5)
    assert repr(clk) == "FakeClock(2.5)"


def test_query_manager_t_veto_reads_back_what_was_set() -> None:
    mgr = QueryManager(clock=FakeClock(), t_veto=4.0)
    assert mgr.t_veto == 4.0
    mgr.t_veto = 2.5
    assert mgr.t_veto == 2.5
    assert QueryManager(clock=FakeClock()).t_veto == 10.0
    with pytest.raises(QueryError):
        mgr.t_veto = -1.0
    assert mgr.t_veto == 2.5


def test_mode_policy_types_tags_are_copies_and_the_repr_names_them() -> None:
    pol = ModePolicy("AC", types={"photo": "AV"}, tags={"victim": "SD"})
    assert pol.types == {"photo": Mode.AV} and pol.tags == {"victim": Mode.SD}
    pol.types["other"] = Mode.AA
    pol.tags.clear()
    assert pol.types == {"photo": Mode.AV} and pol.tags == {"victim": Mode.SD}  # copies
    pol.set_type("scan", "AA")
    assert pol.types == {"photo": Mode.AV, "scan": Mode.AA}
    assert repr(pol) == "ModePolicy(default=AC, types={'photo': 'AV', 'scan': 'AA'}, tags={'victim': 'SD'})"
    assert repr(ModePolicy()) == "ModePolicy(default=SD, types={}, tags={})"


def test_query_is_numeric_only_for_a_numeric_range() -> None:
    assert Query(type="speed", description="how fast?", options=NumericRange(0.0, 2.0)).is_numeric is True
    assert Query(type="go", description="go on?", options=("yes", "no")).is_numeric is False


def test_solve_watch_poll_forwards_the_supervisor_and_is_false_without_one() -> None:
    assert SolveWatch().poll() is False
    clk = FakeClock()
    mgr = QueryManager(ModePolicy(), clock=clk)
    watch = SolveWatch(supervisor=IncumbentSupervisor(mgr, t_veto=10.0))
    first = PlanIncumbent(0.1, -100.0, -110.0, 0.5, {"r1": ("t1",)})
    assert watch(first) is False and watch.seen == [first]
    assert watch.poll() is False
    clk.advance(1)
    assert watch.supervisor is not None
    qid = watch.supervisor.history[0].query.id
    assert qid is not None
    mgr.answer(qid, STOP)
    assert watch.poll() is True and watch.chosen is first
