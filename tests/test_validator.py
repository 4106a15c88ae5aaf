"""Crafted bad plans are caught by :func:`tasking.plan.validate`; good ones pass."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tasking.instance import Instance, Robot, Task
from tasking.plan import Plan, Status, evaluate, validate
from tasking.planning.milp import solve

INF = math.inf


@pytest.fixture
def instance() -> Instance:
    """Two robots, three tasks; C cannot be reached from A by r0; B has a hard deadline."""
    tasks = (
        Task("A", revenue=10.0, t_min=4.0),
        Task("B", revenue=10.0, t_max=6.0, hard_deadline=True),
        Task("C", revenue=10.0, t_max=20.0),
    )
    K0 = [[2.0, 3.0, 5.0], [INF, 2.0, INF], [2.0, INF, 2.0], [2.0, 2.0, INF]]
    K1 = [[3.0, 8.0, 4.0], [INF, 3.0, 3.0], [3.0, INF, 3.0], [3.0, 3.0, INF]]
    return Instance(
        robots=(Robot("r0"), Robot("r1")),
        tasks=tasks,
        costs={"r0": K0, "r1": K1},
        alpha_idle=1.0,
        alpha_late=5.0,
        horizon=2,
    )


def plan_of(instance: Instance, routes: dict[str, tuple[str, ...]], horizon: int | None = None) -> Plan:
    """A plan whose figures are exactly the recomputed ones for ``routes``."""
    p = instance.horizon if horizon is None else horizon
    ev = evaluate(instance, routes, p)
    return Plan(
        status=Status.OPTIMAL,
        routes=routes,
        completion_times=ev.completion_times,
        idle=ev.idle,
        lateness=ev.lateness,
        estimated_lateness=ev.estimated_lateness,
        travel_cost=ev.travel_cost,
        revenue=ev.revenue,
        objective=ev.objective,
        horizon=p,
    )


GOOD = {"r0": ("A", "B"), "r1": ("C",)}


def test_good_plan_passes(instance: Instance) -> None:
    plan = plan_of(instance, GOOD)
    assert validate(instance, plan) == []
    # r0: A arrives 2, waits to 4 (idle 2); B at 4 + 2 = 6 (on time); r1: C at 4.
    assert dict(plan.completion_times) == {"A": 4.0, "B": 6.0, "C": 4.0}
    assert dict(plan.idle) == {"A": 2.0, "B": 0.0, "C": 0.0}
    assert plan.objective == pytest.approx(2 + 2 + 4 + 1.0 * 2 - 30)


def test_solver_plan_passes(instance: Instance) -> None:
    plan = solve(instance)
    assert plan.status is Status.OPTIMAL
    assert validate(instance, plan) == []


def test_empty_plan_passes(instance: Instance) -> None:
    plan = plan_of(instance, {"r0": (), "r1": ()})
    assert validate(instance, plan) == []
    # B and C are left out and charged their estimated lateness (B: 3 <= 6, C: 4 <= 20).
    assert plan.objective == pytest.approx(0.0)


def only(violations: list[str], needle: str) -> None:
    assert violations, "expected a violation"
    assert any(needle in v for v in violations), violations


def test_task_twice_on_one_robot(instance: Instance) -> None:
    plan = plan_of(instance, {"r0": ("A", "A"), "r1": ()})
    only(validate(instance, plan), "scheduled twice")


def test_task_on_two_robots(instance: Instance) -> None:
    plan = plan_of(instance, {"r0": ("C",), "r1": ("C",)})
    only(validate(instance, plan), "task C is scheduled twice")


def test_more_tasks_than_the_horizon(instance: Instance) -> None:
    routes = {"r0": (), "r1": ("C", "A", "B")}
    plan = plan_of(instance, routes, horizon=3)
    assert "more than the horizon" not in " ".join(validate(instance, plan))
    short = dataclasses.replace(plan, horizon=2)
    only(validate(instance, short), "more than the horizon p = 2")


def test_impossible_move(instance: Instance) -> None:
    plan = plan_of(instance, {"r0": ("A", "C"), "r1": ()})
    only(validate(instance, plan), "r0 cannot move from task A to task C")


def test_missed_hard_deadline(instance: Instance) -> None:
    # r1 reaches B at 8 > t_max = 6.
    plan = plan_of(instance, {"r0": (), "r1": ("B",)})
    only(validate(instance, plan), "task B misses its hard deadline 6")


def test_objective_that_does_not_match(instance: Instance) -> None:
    plan = plan_of(instance, GOOD)
    bad = dataclasses.replace(plan, objective=plan.objective + 1.0)
    only(validate(instance, bad), "objective: reported")
    # within the relative tolerance it still passes
    near = dataclasses.replace(plan, objective=plan.objective * (1 + 1e-9))
    assert validate(instance, near) == []


def test_wrong_completion_time(instance: Instance) -> None:
    plan = plan_of(instance, GOOD)
    times = dict(plan.completion_times)
    times["A"] = 2.0  # arrival, ignoring the wait for t_min
    only(
        validate(instance, dataclasses.replace(plan, completion_times=times)),
        "completion time of task A",
    )


def test_missing_completion_time(instance: Instance) -> None:
    plan = plan_of(instance, GOOD)
    times = {k: v for k, v in plan.completion_times.items() if k != "C"}
    only(
        validate(instance, dataclasses.replace(plan, completion_times=times)),
        "completion time of task C",
    )


def test_wrong_idle_lateness_travel_revenue(instance: Instance) -> None:
    plan = plan_of(instance, GOOD)
    only(
        validate(instance, dataclasses.replace(plan, idle={**plan.idle, "A": 1.0})),
        "idle time of task A",
    )
    late = {**plan.lateness, "B": 1.0}
    only(validate(instance, dataclasses.replace(plan, lateness=late)), "lateness of task B")
    only(validate(instance, dataclasses.replace(plan, travel_cost=0.0)), "travel cost")
    only(validate(instance, dataclasses.replace(plan, revenue=0.0)), "revenue")


def test_unknown_robot(instance: Instance) -> None:
    plan = plan_of(instance, {"r0": ("A",), "ghost": ("B",)})
    only(validate(instance, plan), "unknown robot 'ghost'")


def test_unknown_task(instance: Instance) -> None:
    plan = plan_of(instance, {"r0": ("A", "Z"), "r1": ()})
    only(validate(instance, plan), "unknown task 'Z'")


def test_routes_without_a_plan_status(instance: Instance) -> None:
    plan = dataclasses.replace(plan_of(instance, GOOD), status=Status.INFEASIBLE)
    only(validate(instance, plan), "status infeasible but routes given")
    empty = Plan(status=Status.INFEASIBLE, routes={"r0": (), "r1": ()})
    assert validate(instance, empty) == []


def test_impossible_first_move_in_times_only() -> None:
    # Finite cost but infinite time is still an impossible move.
    inst = Instance(
        robots=(Robot("r"),),
        tasks=(Task("A", revenue=5.0),),
        costs=np.array([[[1.0], [INF]]]),
        times=np.array([[[INF], [INF]]]),
        horizon=1,
    )
    only(validate(inst, plan_of(inst, {"r": ("A",)})), "r cannot move from its start to task A")
