"""LiveMission: run_sim's semantics stepped from outside, with commands, events, queries and a log."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace

import pytest
from conftest import strict_json
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tasking.commands import Assign, CommandError, Forbid
from tasking.events import Event, EventError, PolicySet, TagPolicy
from tasking.planning.backends import SolveOptions
from tasking.planning.milp import Planner
from tasking.queries import INCUMBENT_TYPE, Mode, ModePolicy
from tasking.sim import RobotLost, SimError, load_scenario, run_sim
from tasking.sim.live import LiveMission, MissionReplay

SCENARIO = "instances/scenarios/robocup2009.json"


def fake_clock():
    ticks = itertools.count()
    return lambda: next(ticks) * 1e-3


@pytest.fixture(scope="module")
def sc():
    return load_scenario(SCENARIO)


def mission(sc, **kw):
    kw.setdefault("allocator", "greedy")
    kw.setdefault("clock", fake_clock())
    return LiveMission(sc.world, name=sc.name, **kw)


def summary(res):
    d = res.to_dict()
    d["steps"] = [(s.time, s.trigger, dict(s.routes), s.status, s.objective, s.violations) for s in res.steps]
    d["events"] = [(e.type, e.time, e.robot) for e in res.events]
    return json.dumps(d, sort_keys=True, default=str)


def test_agrees_with_run_sim_when_driven_to_the_end_without_interaction(sc):
    planner = Planner(backend="highs", options=SolveOptions(time_limit=20))
    common = dict(faults=sc.faults, config=sc.config, seed=sc.seed, commands=sc.commands)
    ref = run_sim(sc.world, planner=planner, horizon=2, sync=True, clock=fake_clock(), **common)
    live = mission(sc, allocator=None, planner=planner, horizon=2, sync=True, **common)
    try:
        res = live.run()
        assert summary(res) == summary(ref)  # one loop: the same result, event for event
        assert res.invalid_steps == () and live.status == "complete"
    finally:
        live.close()
    # paced in small steps (as the console's driver does): the same decisions
    ref = run_sim(sc.world, allocator="greedy", clock=fake_clock(), **common)
    live = mission(sc, **common)
    try:
        t = 0.0
        while live.finished is None:
            t += 0.7
            live.advance(t)
        res = live.result()
        assert res.executed == ref.executed and res.finished == ref.finished
        assert [(s.trigger, dict(s.routes)) for s in res.steps] == [
            (s.trigger, dict(s.routes)) for s in ref.steps
        ]
        assert res.metrics.mission_time == pytest.approx(ref.metrics.mission_time, abs=1e-9)
        assert res.invalid_steps == ()
    finally:
        live.close()


@pytest.fixture(scope="module")
def hungarian_ref(sc):
    return run_sim(sc.world, allocator="hungarian", clock=fake_clock())


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(steps=st.lists(st.floats(min_value=0.3, max_value=9.0), min_size=1, max_size=6))
def test_any_pacing_gives_run_sims_decisions(sc, hungarian_ref, steps):
    live = mission(sc, allocator="hungarian", snapshot_every=1e6, victim_queries=False)
    try:
        t, k = 0.0, 0
        while live.finished is None and t < 1000:
            t += steps[k % len(steps)]
            k += 1
            live.advance(t)
        res, ref = live.result(), hungarian_ref
        assert res.executed == ref.executed and res.finished == ref.finished
        assert [(s.trigger, dict(s.routes)) for s in res.steps] == [
            (s.trigger, dict(s.routes)) for s in ref.steps
        ]
    finally:
        live.close()


class _BrokenPlanner(Planner):
    """Reports a wrong objective: the validator must catch it."""

    def solve(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        plan = super().solve(*args, **kwargs)
        return replace(plan, objective=plan.objective + 100.0)


def test_every_executed_plan_is_validated_and_an_invalid_one_is_reported(sc):
    live = mission(
        sc, allocator=None, planner=_BrokenPlanner(backend="highs"), horizon=1, incumbent_queries=False
    )
    try:
        live.advance(1.0)
        snap = live.snapshot()
        assert snap["mission"]["invalid_plans"] >= 1
        assert any("objective" in v for v in snap["mission"]["replans"][0]["violations"])
        assert live.result().invalid_steps
    finally:
        live.close()


def test_bad_commands_raise_naming_the_field_and_change_nothing(sc):
    live = mission(sc)
    try:
        live.advance(3.0)
        before = json.dumps(live.snapshot(), sort_keys=True)
        bad = [
            (
                {"kind": "forbid", "robots": ["nobody"], "tasks": ["12"]},
                "commands[0].robots: no robot 'nobody'",
            ),
            (
                [{"kind": "resume", "robot": "uav"}, {"kind": "assign", "task": "99"}],
                "commands[1].task: no task",
            ),
            ({"kind": "forbid", "task_types": ["dance"]}, "commands[0].task_types"),
            ({"kind": "jump"}, "commands[0].kind"),
            ({"kind": "delete_task", "task": "10"}, "commands[0].task: no open task '10'"),  # done at t=2
            ({"kind": "resume", "robot": "uav", "stamp": 4}, "commands[0].stamp"),
            ([], "commands: is empty"),
        ]
        for body, needle in bad:
            with pytest.raises(CommandError) as err:
                live.submit(body)
            assert str(err.value).startswith(needle), (body, str(err.value))
        assert json.dumps(live.snapshot(), sort_keys=True) == before
    finally:
        live.close()


def test_outcomes_in_force_refused_replaced_lapsed_applied(sc):
    live = mission(sc)
    try:
        live.advance(3.0)
        out = live.submit([Assign(task="12", robot="uav"), Assign(task="13", robot="uav")])
        out += live.submit(
            [
                {"kind": "prefer", "robots": ["uav"], "task_types": ["explore"], "factor": 2.0},
                {"kind": "prefer", "robots": ["uav"], "task_types": ["explore"], "factor": 0.5},
                {"kind": "forbid", "robots": ["uav"], "tasks": ["10"]},  # 10 is done
                {"kind": "add_task", "task": {"id": "x1", "type": "explore", "location": [5.5, 6.5]}},
            ]
        )
        assert [o.status for o in out] == ["pending"] * 6
        live.advance(3.5)
        got = {o.id: o for o in live.outcomes()}
        assert got[1].status == "in_force"
        assert got[2].status == "refused" and "conflict" in got[2].reason
        assert got[3].status == "replaced" and got[3].reason == f"replaced by {got[4].label}"
        assert got[4].status == "in_force"
        assert got[5].status == "lapsed" and "done" in got[5].reason
        assert got[6].status == "applied"
        assert got[1].label.startswith("#") and "x1" in {t["id"] for t in live.snapshot()["tasks"]}
        assert live.mission.steps[-1].trigger == "command"
        res = live.run()
        assert "12" in res.executed["uav"] and "13" not in res.executed["uav"][:1]
        assert "x1" in {t for r in res.executed.values() for t in r}
    finally:
        live.close()


def test_forbidden_task_is_never_done_by_that_robot(sc):
    live = mission(sc)
    try:
        live.advance(0.5)
        live.submit([Forbid(robots=("uav",), tasks=("19", "12"))])
        res = live.run()
        assert not {"19", "12"} & set(res.executed["uav"]) and res.finished == "complete"
    finally:
        live.close()


def test_ingested_events_take_the_same_path(sc):
    live = mission(sc)
    try:
        live.advance(4.0)
        live.ingest([Event("robot.stuck", 4.0, "tracked", params={"duration": 3.0})])
        with pytest.raises(EventError, match=r"events\[0\]\.time"):
            live.ingest([Event("robot.stuck", 1.0, "tracked")])  # before the mission clock
        live.advance(4.5)
        snap = live.snapshot()
        tracked = next(r for r in snap["robots"] if r["id"] == "tracked")
        assert tracked["health"]["stuck"] and not tracked["available"]
        assert snap["mission"]["replans"][-1]["trigger"] == "robot.stuck"
        logged = live.events_json(robot="tracked")["events"]
        assert any(e["type"] == "robot.stuck" and e["sent"] for e in logged)
    finally:
        live.close()


def test_an_event_dated_after_the_mission_time_waits_for_it(sc):
    # it used to go into the event engine at once, ahead of the simulator's own events of the step:
    # "task.started at 5.5 is before the clock 8"
    live = mission(sc)
    try:
        live.advance(5.0)
        assert live.ingest([Event("camera.snapshot", 8.0, "ext1", text="later")]) == 1
        live.advance(6.0)
        assert not any(e["type"] == "camera.snapshot" for e in live.events_json()["events"])
        live.advance(20.0)
        got = [e for e in live.events_json()["events"] if e["type"] == "camera.snapshot"]
        assert [e["time"] for e in got] == [8.0]  # taken in at its own time, not stamped later
        assert live.error is None and live.sim.time == pytest.approx(20.0)
    finally:
        live.close()


def test_health_as_the_supervisor_knows_it(sc):
    live = mission(sc, faults=(RobotLost(time=3.0, robot="uav"),))
    try:
        live.advance(2.9)
        uav = next(r for r in live.snapshot()["robots"] if r["id"] == "uav")
        assert not uav["health"]["lost"] and uav["health"]["battery"] is None
        live.advance(31.0)  # no sign of life for 2.5 periods of 5 s: lost; battery reports every 30 s
        snap = live.snapshot()
        uav = next(r for r in snap["robots"] if r["id"] == "uav")
        assert uav["health"]["lost"] and uav["last_sign_of_life"] == 0.0
        wheeled = next(r for r in snap["robots"] if r["id"] == "wheeled")
        assert 0 < wheeled["health"]["battery"] <= 1
        assert not uav["available"] and not uav["health"]["stuck"]
    finally:
        live.close()


def test_victim_queries_on_the_mission_clock_and_false_positive_deletes(sc):
    live = mission(sc, config=replace(sc.config, random_victims=3), t_veto=5.0)
    try:
        live.advance(6.2)  # the first victim is found at 6.14
        open_ = live.queries.pending()
        assert len(open_) == 1 and open_[0].query.type == "rescue.object.recognize"
        vid = open_[0].query.payload["object"]
        assert open_[0].deadline == pytest.approx(open_[0].query.time + 5.0)
        live.answer_query(open_[0].id, {"answer": "false_positive"})
        live.advance(6.4)
        snap = live.snapshot()
        task = next(t for t in snap["tasks"] if t["id"] == vid)
        assert task["state"] == "deleted"
        assert next(v for v in snap["victims"] if v["task"] == vid)["state"] == "false_positive"
        t = 6.4
        while not live.queries.pending() and t < 120:  # the next victim
            t += 0.5
            live.advance(t)
        second = live.queries.pending()[0]
        live.advance(second.deadline + 0.01)  # nobody vetoed: the suggestion is taken
        assert live.queries.handle(second.id).answer() == "victim"
        assert any(e["type"] == "query.answered" for e in live.events_json()["events"])
        json.dumps(snap, allow_nan=False)
    finally:
        live.close()


def test_incumbent_queries_stop_executes_that_incumbent(sc):
    policy = ModePolicy()
    policy.set_type(INCUMBENT_TYPE, Mode.AA)
    live = mission(sc, allocator=None, planner=Planner(backend="highs"), horizon=2, query_policy=policy)
    live.queries.set_algorithm(INCUMBENT_TYPE, lambda q: "stop")  # an agent stops on the first incumbent
    try:
        live.advance(0.0)
        step = live.mission.steps[0]
        assert step.status == "stopped" and not step.violations
        first = live.queries.log.decisions(INCUMBENT_TYPE)[0]
        assert first.answer == "stop"
        shown = {r: tuple(v) for r, v in first.state["routes"].items() if v}  # the incumbent's payload
        assert shown == {r: v for r, v in step.routes.items() if v}
    finally:
        live.close()


def test_policies_filter_what_is_sent_and_conflicts_are_asked(sc):
    pset = PolicySet(
        mission="t",
        mode="ask",
        policies=(TagPolicy("task", "S+"), TagPolicy("criticality.information", "S-")),
    )
    live = mission(sc, policies=pset)
    sent = []
    live.subscribe(lambda kind, data: sent.append(data) if kind == "event" else None)
    try:
        live.advance(2.0)
        conflict = [p for p in live.queries.pending() if p.query.type == "events.policy.conflict"]
        assert conflict and live.queries.handle(conflict[0].id).query.suggestion == "S-"
        assert not any("task" in e["tags"] for e in sent)  # the newest policy applies until answered
        for c in conflict:
            live.answer_query(c.id, {"answer": "S+"})
        live.advance(6.0)
        assert any(e["type"] == "task.done" for e in sent)
        body = live.set_policies({"mode": "last_wins", "policies": [{"tag": "task", "policy": "S-"}]})
        assert body["policies"] == [{"tag": "task", "policy": "S-"}] and body["version"] >= 3
        n = len(sent)
        live.advance(20.0)
        assert not any("task" in e["tags"] for e in sent[n:])
        assert any(e["sent"] is False and "task" in e["tags"] for e in live.events_json(since=6.1)["events"])
        with pytest.raises(EventError, match=r"policies\.policies\[0\]\.policy"):
            live.set_policies({"policies": [{"tag": "task", "policy": "maybe"}]})
        assert live.policies_json()["policies"] == [{"tag": "task", "policy": "S-"}]
    finally:
        live.close()


def test_snapshot_is_strict_json_and_the_log_replays(sc, tmp_path):
    path = tmp_path / "m.sqlite"
    live = mission(sc, log_path=path, snapshot_every=5.0)
    live.advance(11.0)
    snap = strict_json(json.dumps(live.snapshot()))
    assert {r["id"] for r in snap["robots"]} == {"wheeled", "tracked", "uav"}
    assert snap["mission"]["tasks_total"] == 20 and snap["mission"]["status"] == "running"
    states = {t["state"] for t in snap["tasks"]}
    assert "done" in states and states <= {"open", "planned", "active", "done", "late", "deleted"}
    active = [r for r in snap["robots"] if r["current_task"]]
    assert all(r["task_eta"] is None or r["task_eta"] >= r["task_since"] for r in active)
    live.run()
    live.close()
    rep = MissionReplay(path)
    try:
        times = rep.times()
        assert times[0] == 0.0 and times[-1] == pytest.approx(live.time) and len(times) >= 3
        early = rep.snapshot(7.0)
        assert early["mission"]["time"] <= 7.0 and early["mission"]["read_only"]
        assert rep.snapshot()["mission"]["status"] == "complete"
        assert rep.events_json(until=7.0)["events"] and rep.arena_json()["rows"] == 40
    finally:
        rep.close()


def test_deadline_tasks_at_risk(sc):
    late = [replace(t, t_max=1.0) if t.id == "14" else t for t in sc.world.tasks]
    live = LiveMission(replace(sc.world, tasks=tuple(late)), allocator="greedy", clock=fake_clock())
    try:
        live.advance(0.5)
        t14 = next(t for t in live.snapshot()["tasks"] if t["id"] == "14")
        assert t14["t_max"] == 1.0 and t14["at_risk"]
        live.advance(2.0)
        assert next(t for t in live.snapshot()["tasks"] if t["id"] == "14")["state"] == "late"
    finally:
        live.close()


def test_arguments_are_checked(sc):
    with pytest.raises(Exception, match="t_veto"):
        LiveMission(sc.world, t_veto=-1)
    with pytest.raises(Exception, match="snapshot_every"):
        LiveMission(sc.world, snapshot_every=0)
    live = mission(sc)
    live.close()
    with pytest.raises(Exception, match="closed"):
        live.advance(1.0)
    assert math.isfinite(live.time)


def test_a_failing_step_stops_the_mission_with_status_error(sc):
    class Failing(Planner):
        def solve(self, *args, **kwargs):  # type: ignore[no-untyped-def]
            raise RuntimeError("solver exploded")

    live = mission(sc, allocator=None, planner=Failing(backend="highs"), horizon=1)
    try:
        with pytest.raises(RuntimeError, match="exploded"):
            live.advance(1.0)
        snap = live.snapshot()
        assert snap["mission"]["status"] == "error" and "solver exploded" in snap["mission"]["error"]
        (ev,) = live.events_json(criticality="error")["events"]
        assert ev["type"] == "mission.error" and "solver exploded" in ev["text"]
        assert live.advance(5.0) == 0.0  # stays stopped
        with pytest.raises(SimError, match="over"):
            live.submit({"kind": "resume", "robot": "uav"})
    finally:
        live.close()
