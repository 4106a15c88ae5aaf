import math
from pathlib import Path

import pytest

from tasking.instance import Instance, Robot, Task
from tasking.io import load_instance
from tasking.plan import evaluate, validate
from tasking.planning.milp import Planner
from tasking.planning.mission import run_mission

ROOT = Path(__file__).resolve().parents[1]
RIGHT_ROOM = {str(k) for k in range(1, 10)}


def line_instance() -> Instance:
    robots = (Robot("r1", location=(0.0, 0.0)), Robot("r2", location=(10.0, 0.0)))
    tasks = tuple(Task(f"t{k}", revenue=50, location=(float(k), 1.0)) for k in range(1, 10))
    return Instance(robots=robots, tasks=tasks, horizon=2, name="line")


def check_mission(inst: Instance, res) -> None:
    done = [t for ts in res.routes.values() for t in ts]
    assert sorted(done) == sorted(t.id for t in inst.tasks)
    assert len(done) == len(set(done))
    current = inst
    travel = 0.0
    for step in res.steps:
        assert validate(current, step.plan) == []
        ev = evaluate(current, step.executed, step.plan.horizon)
        assert ev.violations == ()
        travel += ev.travel_cost
        assert step.t_end == pytest.approx(max(ev.completion_times.values()))
        current = current.advance(
            [t for ts in step.executed.values() for t in ts],
            {r: ts[-1] for r, ts in step.executed.items() if ts},
            step.t_end,
        )
    assert res.travel_cost == pytest.approx(travel)
    assert res.mission_time == pytest.approx(res.steps[-1].t_end)


def test_rolling_horizon_executes_every_task_once():
    inst = line_instance()
    res = run_mission(inst, horizon=2)
    assert res.status == "complete" and res.remaining == ()
    assert len(res.steps) == 3  # 9 tasks, 2 robots x 2 per step
    check_mission(inst, res)


def test_receding_horizon_commits_only_first_tasks():
    inst = line_instance()
    res = run_mission(inst, horizon=3, commit=1)
    assert all(len(ts) <= 1 for s in res.steps for ts in s.executed.values())
    assert all(any(len(ts) == 3 for ts in s.plan.routes.values()) for s in res.steps[:2])
    check_mission(inst, res)


def test_mission_stalls_when_no_task_can_be_assigned():
    robots = (Robot("r", location=(0.0, 0.0)),)
    tasks = (Task("ok", revenue=100, location=(1.0, 0.0)), Task("worthless", revenue=0, location=(50.0, 0.0)))
    res = run_mission(Instance(robots=robots, tasks=tasks, horizon=2))
    assert res.status == "stalled" and res.remaining == ("worthless",)
    assert res.routes == {"r": ("ok",)}


def test_commit_must_be_positive():
    with pytest.raises(ValueError, match="commit"):
        run_mission(line_instance(), commit=0)


def test_two_rooms_short_horizon_shares_the_right_room_and_travels_more():
    """Thesis 7.4.2: with p <= 4 both UAVs start in the right room; p >= 5 sends one left."""
    inst = load_instance(ROOT / "instances" / "two_rooms.json")
    planner = Planner()
    short = run_mission(inst, planner, horizon=3)
    full = run_mission(inst, planner, horizon=9)
    check_mission(inst, short)
    check_mission(inst, full)
    first = short.steps[0].executed
    assert all(ts and set(ts) <= RIGHT_ROOM for ts in first.values())
    assert len(full.steps) == 1
    assert sorted(len(set(ts) & RIGHT_ROOM) for ts in full.routes.values()) == [0, 9]
    assert short.travel_cost > 1.1 * full.travel_cost
    assert short.mission_time > full.mission_time


@pytest.mark.parametrize("start", ["previous", "greedy", "none"])
def test_mip_starts_do_not_change_the_mission(start):
    inst = line_instance()
    base = run_mission(inst, horizon=3, commit=1, start="none")
    res = run_mission(inst, horizon=3, commit=1, start=start)
    # a start changes which of several optimal plans is found, never the optimum of a step
    assert res.steps[0].plan.objective == pytest.approx(base.steps[0].plan.objective)
    assert all(s.plan.status.value == "optimal" for s in res.steps)
    check_mission(inst, res)


def test_greedy_plan_is_valid_and_no_better_than_the_optimum():
    from tasking.planning.greedy import greedy_plan

    inst = load_instance(ROOT / "instances" / "two_rooms.json")
    for p in (1, 3, 9):
        routes = greedy_plan(inst, p)
        ev = evaluate(inst, routes, p)
        assert ev.violations == ()
        assert ev.objective >= Planner().solve(inst, p).objective - 1e-6


def test_missed_soft_deadlines_are_sunk_so_the_rolling_horizon_does_not_stall():
    from dataclasses import replace

    from tasking.planning.mission import sink_missed_deadlines

    inst = load_instance(ROOT / "instances" / "robocup2009.json")
    tight = {"14": 20.0, "3": 35.0}  # task 3 cannot be met by anyone once step 1 is over
    inst = replace(inst, tasks=tuple(replace(t, t_max=tight.get(t.id, t.t_max)) for t in inst.tasks))
    stalled = run_mission(inst, horizon=2, sink_missed=False)
    assert stalled.status == "stalled" and stalled.remaining
    done = run_mission(inst, horizon=2)
    assert done.status == "complete" and not done.remaining
    for s in done.steps:
        assert s.executed
    late = replace(inst, t_now=500.0)
    sunk = sink_missed_deadlines(late)
    assert all(math.isinf(t.t_max) for t in sunk.tasks)
    hard = replace(late, tasks=tuple(replace(t, hard_deadline=t.id == "3") for t in late.tasks))
    assert sink_missed_deadlines(hard).tasks[hard.task_index("3")].t_max == 35.0
    assert sink_missed_deadlines(inst) is inst  # nothing missed at the start
