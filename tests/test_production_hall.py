"""The production hall scenario (thesis 2.1.1, Figure 2.6): shipped instance, plans, missions, brute force."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from brute_force import brute_force

from tasking.instance import Instance
from tasking.io import instance_to_dict, load_instance
from tasking.plan import Plan, evaluate, validate
from tasking.planning.milp import Planner, SolveOptions
from tasking.planning.mission import run_mission
from tasking.scenarios import production_hall as ph

SHIPPED = Path(__file__).resolve().parent.parent / "instances" / "production_hall.json"
TOL = 1e-6


@pytest.fixture(scope="module")
def hall() -> Instance:
    return load_instance(SHIPPED)


def _check_times(inst: Instance, plan: Plan) -> None:
    """No task before its material arrives; every scheduled hard delivery on time."""
    for tid, c in plan.completion_times.items():
        t = inst.tasks[inst.task_index(tid)]
        assert c >= t.t_min - TOL, tid
        if t.hard_deadline:
            assert c <= t.t_max + TOL, tid


def test_shipped_file_matches_the_builder(hall: Instance) -> None:
    data = json.loads(SHIPPED.read_text(encoding="utf-8"))
    built = instance_to_dict(ph.production_hall())
    assert {k: v for k, v in data.items() if k != "meta"} == json.loads(json.dumps(built))
    assert data["meta"]["description"]
    assert set(data["meta"]["stations"]) == {"C1", "C2", "C3", "C4"}
    assert (hall.n, hall.m) == (3, len(ph.TRANSPORTS))


def test_costs_and_windows_by_hand(hall: Instance) -> None:
    j = hall.task_index("C1.wood_seat")
    # r1 at (9, 1) -> wood bay (2, 4): 7 + 3; bay -> C1 (20, 4): 18; handling 10
    assert hall.costs[hall.robot_index("r1"), 0, j] == pytest.approx(10 + 18 + 10)
    # after C4.metal (drop at C4 (20, 16)) -> cushion bay (2, 8): 18 + 8; -> C2 (20, 8): 18; + 10
    a = hall.task_index("C4.metal") + 1
    assert hall.costs[0, a, hall.task_index("C2.cushion")] == pytest.approx(26 + 18 + 10)
    # t_min = arrival + direct leg: C3.cushion arrives at 90, leg (2, 8) -> (20, 12) = 22 m + 10 s
    assert hall.tasks[hall.task_index("C3.cushion")].t_min == pytest.approx(90 + 22 + 10)
    hard = {t.id for t in hall.tasks if t.hard_deadline}
    assert hard == {"C4.plastic", "C4.metal", "C1.chair", "C4.chair"}
    assert all(math.isfinite(t.t_max) for t in hall.tasks if t.hard_deadline)


def test_exact_plan_on_the_shipped_hall(hall: Instance) -> None:
    plan = Planner(options=SolveOptions(seed=0)).solve(hall, 1)
    assert plan.status.has_plan and plan.status.value == "optimal"
    assert validate(hall, plan) == []
    assert sum(len(r) for r in plan.routes.values()) == hall.n
    _check_times(hall, plan)


def test_exact_full_plan_meets_every_hard_delivery() -> None:
    inst = ph.production_hall(
        [t for t in ph.TRANSPORTS if t[0].startswith(("C4", "C1"))], robots=("r1", "r2"), horizon=3
    )
    plan = Planner(options=SolveOptions(seed=0)).solve(inst)
    assert plan.status.value == "optimal"
    assert validate(inst, plan) == []
    assert sorted(t for r in plan.routes.values() for t in r) == sorted(t.id for t in inst.tasks)
    _check_times(inst, plan)
    assert all(v == 0 for v in plan.lateness.values())


def test_rolling_horizon_mission_completes_every_delivery(hall: Instance) -> None:
    seen: list[Instance] = []

    def keep(inst: Instance, step: int) -> Instance:
        seen.append(inst)
        return inst

    res = run_mission(hall, horizon=1, prepare=keep)
    assert res.status == "complete" and res.remaining == ()
    assert sorted(t for r in res.routes.values() for t in r) == sorted(t.id for t in hall.tasks)
    for inst, step in zip(seen, res.steps, strict=True):
        assert validate(inst, step.plan) == []
        _check_times(inst, step.plan)
    # the executed routes, replayed from the start, meet every hard delivery and no arrival is beaten
    ev = evaluate(hall, res.routes, max(len(r) for r in res.routes.values()))
    assert ev.violations == ()
    for t in hall.tasks:
        assert ev.completion_times[t.id] >= t.t_min - TOL
        if t.hard_deadline:
            assert ev.completion_times[t.id] <= t.t_max + TOL
    assert res.mission_time == pytest.approx(max(ev.completion_times.values()))


def test_reduced_optimum_equals_brute_force() -> None:
    inst = ph.reduced(5, robots=("r1", "r2"), horizon=3)
    plan = Planner(options=SolveOptions(seed=0)).solve(inst)
    assert plan.status.value == "optimal"
    assert validate(inst, plan) == []
    best, routes = brute_force(inst)
    assert plan.objective == pytest.approx(best, abs=1e-6)
    assert evaluate(inst, routes, 3).objective == pytest.approx(best, abs=1e-9)


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="robots"):
        ph.production_hall(robots=("r9",))
    with pytest.raises(ValueError, match="m:"):
        ph.reduced(0)
