"""The MILP formulations against an exhaustive search over every plan.

The exact formulation's optimum must equal the brute-force optimum of the
library objective (:func:`tasking.plan.evaluate`) on random instances, with
and without time windows, and its plans must validate.  The thesis
formulation is checked where its own assumptions hold (no time windows,
positive costs, large revenues).  A few hand-built cases pin the semantics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings

from tasking.instance import Instance, Robot, Task
from tasking.plan import Plan, Status, evaluate, validate
from tasking.planning.backends import SolveOptions
from tasking.planning.milp import solve
from tasking.testing.brute_force import brute_force
from tasking.testing.strategies import (
    instances,
    property_settings,
    thesis_big_m_ok,
    thesis_instances,
    time_window_instances,
)

OPTIONS = SolveOptions(presolve_stats=False)
INF = math.inf

PROPERTY = property_settings()


def approx(x: float) -> object:
    return pytest.approx(x, rel=1e-6, abs=1e-6)


def plan_for(instance: Instance, formulation: str = "exact", horizon: int | None = None) -> Plan:
    p = instance.horizon if horizon is None else horizon
    return solve(instance, horizon=p, formulation=formulation, options=OPTIONS)


def check_against_brute_force(instance: Instance, formulation: str = "exact") -> Plan:
    """Solve, validate, and compare with brute force; returns the plan."""
    p = instance.horizon
    plan = plan_for(instance, formulation)
    assert plan.status is Status.OPTIMAL, plan.message
    assert validate(instance, plan) == []
    best, best_routes = brute_force(instance, p)
    got = evaluate(instance, plan.routes, p)
    assert got.objective == approx(best), (plan.routes, best_routes)
    # The solver's own figure carries its feasibility tolerance (idle/lateness rows
    # violated by ~1e-7, times alpha): compare it at the validator's tolerance.
    assert plan.objective == pytest.approx(best, rel=1e-6, abs=1e-5), (plan.routes, best_routes)
    return plan


# ---------------------------------------------------------------- properties


@settings(PROPERTY, max_examples=250)
@given(instances())
def test_exact_equals_brute_force_without_time_windows(instance: Instance) -> None:
    check_against_brute_force(instance)


@settings(PROPERTY, max_examples=250)
@given(time_window_instances())
def test_exact_equals_brute_force_with_time_windows(instance: Instance) -> None:
    check_against_brute_force(instance)


@settings(PROPERTY, max_examples=120)
@given(thesis_instances(max_tasks=5))
def test_thesis_equals_brute_force_under_its_assumptions(instance: Instance) -> None:
    check_against_brute_force(instance, formulation="thesis")


# ---------------------------------------------------------------- hand cases


def line_instance() -> Instance:
    robot = Robot("r", location=(0.0, 0.0))
    tasks = tuple(Task(c, revenue=10.0, location=(float(x), 0.0)) for c, x in (("A", 1), ("B", 2), ("C", 3)))
    return Instance(robots=(robot,), tasks=tasks, horizon=3)


def test_one_robot_three_tasks_on_a_line() -> None:
    inst = line_instance()
    plan = check_against_brute_force(inst)
    assert plan.routes == {"r": ("A", "B", "C")}
    assert plan.travel_cost == approx(3.0)
    assert plan.objective == approx(3.0 - 30.0)
    assert dict(plan.completion_times) == approx({"A": 1.0, "B": 2.0, "C": 3.0})


def test_line_with_horizon_two_stops_after_two_tasks() -> None:
    inst = line_instance()
    plan = plan_for(inst, horizon=2)
    assert plan.routes == {"r": ("A", "B")}
    assert plan.objective == approx(2.0 - 20.0)
    assert brute_force(inst, 2)[0] == approx(-18.0)


def test_waiting_for_t_min_is_charged_in_full() -> None:
    # A is close but opens at t = 10 (wait 9, idle cost 9); B is far (cost 25).
    # A: 1 + 9 - 20 = -10;  B: 25 - 20 = -5.
    tasks = (Task("A", revenue=20.0, t_min=10.0), Task("B", revenue=20.0))
    K = np.array([[[1.0, 25.0], [INF, 30.0], [30.0, INF]]])
    inst = Instance(robots=(Robot("r"),), tasks=tasks, costs=K, alpha_idle=1.0, alpha_late=0.0, horizon=1)
    plan = check_against_brute_force(inst)
    assert plan.routes == {"r": ("A",)}
    assert plan.completion_times["A"] == approx(10.0)
    assert plan.idle["A"] == approx(9.0)  # t_min - arrival, not half of it
    assert plan.objective == approx(-10.0)


def test_hard_deadline_forces_the_faster_robot() -> None:
    # slow: cheap (2) but takes 10 > t_max = 5; fast: costs 8, takes 3.
    task = Task("T", revenue=20.0, t_max=5.0, hard_deadline=True)
    K = np.array([[[2.0], [INF]], [[8.0], [INF]]])
    E = np.array([[[10.0], [INF]], [[3.0], [INF]]])
    robots = (Robot("slow"), Robot("fast"))
    inst = Instance(robots=robots, tasks=(task,), costs=K, times=E, alpha_late=0.0, horizon=1)
    plan = check_against_brute_force(inst)
    assert plan.routes == {"slow": (), "fast": ("T",)}
    assert plan.objective == approx(8.0 - 20.0)
    # Without the deadline the slow robot is cheaper.
    soft = Instance(robots=robots, tasks=(Task("T", revenue=20.0),), costs=K, times=E, horizon=1)
    assert check_against_brute_force(soft).routes == {"slow": ("T",), "fast": ()}


def test_unscheduled_task_is_charged_estimated_lateness() -> None:
    # m = 2 > n p = 1.  Doing A (rev 30, time 5) leaves B (t_max 3) out; appending B
    # after A would complete at 5 + 4 = 9: estimated lateness 6, charged alpha_late = 1.
    # A: 5 - 30 + 6 = -19.  B: 4 - 10 + late 1 = -5.  Nothing: est 4 - 3 = 1.
    tasks = (Task("A", revenue=30.0), Task("B", revenue=10.0, t_max=3.0))
    K = np.array([[[5.0, 4.0], [INF, 4.0], [5.0, INF]]])
    inst = Instance(robots=(Robot("r"),), tasks=tasks, costs=K, alpha_idle=0.0, alpha_late=1.0, horizon=1)
    plan = check_against_brute_force(inst)
    assert plan.routes == {"r": ("A",)}
    assert dict(plan.estimated_lateness) == approx({"B": 6.0})
    assert plan.objective == approx(-19.0)


def test_estimate_uses_the_robot_that_reaches_the_task_soonest() -> None:
    # Two robots, p = 1, three tasks; C (t_max 0) is left out whatever happens.
    # r0 ends at A (t = 2), from which C takes 10; r1 ends at B (t = 3), from which C takes 1.
    tasks = (Task("A", revenue=50.0), Task("B", revenue=50.0), Task("C", revenue=0.0, t_max=0.0))
    K0 = [[2.0, 9.0, 20.0], [INF, 9.0, 10.0], [9.0, INF, 10.0], [9.0, 9.0, INF]]
    K1 = [[9.0, 3.0, 20.0], [INF, 9.0, 1.0], [9.0, INF, 1.0], [9.0, 9.0, INF]]
    inst = Instance(
        robots=(Robot("r0"), Robot("r1")),
        tasks=tasks,
        costs={"r0": K0, "r1": K1},
        alpha_idle=0.0,
        alpha_late=1.0,
        horizon=1,
    )
    best, routes = brute_force(inst)
    assert routes == {"r0": ("A",), "r1": ("B",)}
    assert best == approx(2.0 + 3.0 - 100.0 + 4.0)  # C estimated at 3 + 1
    check_against_brute_force(inst)


def test_task_with_every_move_impossible_is_left_out() -> None:
    # B cannot be reached by anyone, from anywhere; its deadline is not charged.
    tasks = (Task("A", revenue=10.0), Task("B", revenue=1000.0, t_max=0.0))
    K = np.array([[[3.0, INF], [INF, INF], [3.0, INF]], [[4.0, INF], [INF, INF], [4.0, INF]]])
    inst = Instance(robots=(Robot("r0"), Robot("r1")), tasks=tasks, costs=K, alpha_late=50.0, horizon=2)
    plan = check_against_brute_force(inst)
    assert plan.routes == {"r0": ("A",), "r1": ()}
    assert dict(plan.estimated_lateness) == {}
    assert plan.objective == approx(3.0 - 10.0)


def test_horizon_one_gives_each_robot_at_most_one_task() -> None:
    tasks = tuple(Task(c, revenue=10.0) for c in "ABC")
    K0 = [[1.0, 5.0, 9.0], [INF, 1.0, 1.0], [1.0, INF, 1.0], [1.0, 1.0, INF]]
    K1 = [[4.0, 2.0, 10.0], [INF, 1.0, 1.0], [1.0, INF, 1.0], [1.0, 1.0, INF]]
    inst = Instance(robots=(Robot("r0"), Robot("r1")), tasks=tasks, costs={"r0": K0, "r1": K1}, horizon=1)
    plan = check_against_brute_force(inst)
    assert plan.routes == {"r0": ("A",), "r1": ("B",)}
    assert plan.objective == approx(1.0 + 2.0 - 20.0)
    assert max(len(r) for r in plan.routes.values()) <= 1


def test_no_tasks_gives_the_empty_plan() -> None:
    inst = Instance(robots=(Robot("r0"), Robot("r1")), tasks=(), costs=np.zeros((2, 1, 0)), horizon=2)
    plan = plan_for(inst)
    assert plan.status is Status.OPTIMAL
    assert plan.routes == {"r0": (), "r1": ()}
    assert plan.objective == approx(0.0)
    assert validate(inst, plan) == []
    assert brute_force(inst) == (0.0, {"r0": (), "r1": ()})


# ------------------------------------------- thesis defects, documented here


def two_task_cycle(revenue: float) -> Instance:
    # p = 1: one task at most.  A -> B takes 6 and B -> A takes 20 (a cycle of 26).
    tasks = (Task("A", revenue=revenue), Task("B", revenue=revenue))
    K = np.array([[[1.0, 1.0], [1.0, 6.0], [20.0, 1.0]]])
    return Instance(robots=(Robot("r"),), tasks=tasks, costs=K, alpha_idle=0.0, alpha_late=0.0, horizon=1)


def test_thesis_big_m_below_a_two_task_cycle_cuts_off_every_nonempty_plan() -> None:
    # The thesis's M = t_now + rho n p = 25 exceeds every single move (<= 20) but not
    # the cycle eta(A->B) + eta(B->A) = 26 that (5.19)/(5.24) (estimate of the
    # unscheduled task) and (5.17) (relaxed unused arc back) close: scheduling
    # either task is infeasible, so the thesis returns the empty plan.
    inst = two_task_cycle(25.0)
    assert brute_force(inst)[0] == approx(-24.0)
    assert check_against_brute_force(inst).objective == approx(-24.0)
    thesis = plan_for(inst, "thesis")
    assert thesis.status is Status.OPTIMAL
    assert thesis.routes == {"r": ()}
    assert thesis.objective == approx(0.0)
    assert validate(inst, thesis) == []
    # With M = 26 the cycle fits and the thesis finds the optimum again.
    ok = two_task_cycle(26.0)
    thesis = plan_for(ok, "thesis")
    assert evaluate(ok, thesis.routes, 1).objective == approx(brute_force(ok)[0])


def test_thesis_is_infeasible_when_big_m_is_below_a_positive_diagonal() -> None:
    # Revenue 0 gives M = t_now = 0 < eta_jj = 1: the self-pair row (5.17) with
    # j1 = j2 reads -p1_j >= eta_jj - M, contradicting (5.12) p1_j >= 0 --
    # even the empty plan is cut off.
    inst = Instance(
        robots=(Robot("r"),),
        tasks=(Task("A", revenue=0.0),),
        costs=np.array([[[1.0], [1.0]]]),
        horizon=1,
    )
    assert check_against_brute_force(inst).routes == {"r": ()}
    thesis = plan_for(inst, "thesis")
    assert thesis.status is Status.INFEASIBLE
    assert "(5.17)[i=0, j1=0, j2=0]" in thesis.explanation


def test_thesis_lets_a_task_serve_as_a_waypoint_for_a_second_robot() -> None:
    # Without the triangle inequality, r1 reaches t1 cheaply only through t0 (1 + 1
    # instead of 10).  The thesis's y are not tied to x, so r1 may pass through t0,
    # which r0 already does (revenue counted once): a duplicate the validator
    # rejects, with a reported objective (-32) below the true optimum (-24).
    X = 10.0
    K0 = [[1.0, X, X], [1.0, X, 1.0], [X, 1.0, X], [X, X, 1.0]]
    K1 = [[1.0, X, X], [1.0, 1.0, X], [X, 1.0, X], [X, X, 1.0]]
    inst = Instance(
        robots=(Robot("r0"), Robot("r1")),
        tasks=tuple(Task(f"t{j}", revenue=12.0) for j in range(3)),
        costs={"r0": K0, "r1": K1},
        alpha_late=0.0,
        horizon=2,
    )
    assert thesis_big_m_ok(inst)
    assert check_against_brute_force(inst).objective == approx(-24.0)
    thesis = plan_for(inst, "thesis")
    assert thesis.status is Status.OPTIMAL
    assert thesis.routes == {"r0": ("t0", "t2"), "r1": ("t0", "t1")}
    assert thesis.objective == approx(-32.0)
    problems = validate(inst, thesis)
    assert "task t0 is scheduled twice (robots r0 and r1)" in problems
    assert any(p.startswith("objective: reported -32") for p in problems)


# ------------------------------------ solver tolerance vs validate tolerance


def estimate_tolerance_instance() -> Instance:
    # Found by hypothesis (shrunk).  The optimum leaves t2 out; its estimated
    # lateness (3, times alpha_late = 5) goes through big-M rows.
    K = [
        [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]],
        [[1.0, 6.0, 1.0], [1.0, INF, 1.0], [1.0, 1.0, 1.0], [2.0, 1.0, 1.0]],
        [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 3.0], [1.0, 1.0, 1.0]],
    ]
    tasks = (Task("t0", revenue=0.0), Task("t1", revenue=15.0), Task("t2", revenue=1.0, t_max=1.0))
    return Instance(
        robots=tuple(Robot(f"r{i}") for i in range(3)),
        tasks=tasks,
        costs=np.array(K),
        t_now=3.0,
        alpha_idle=1.0,
        alpha_late=5.0,
        horizon=3,
    )


def test_exact_plan_is_optimal_where_the_reported_objective_carries_solver_tolerance() -> None:
    inst = estimate_tolerance_instance()
    best, _ = brute_force(inst)
    assert best == approx(1.0)
    plan = plan_for(inst)
    assert plan.status is Status.OPTIMAL
    got = evaluate(inst, plan.routes, inst.horizon)
    assert got.violations == ()
    assert got.objective == approx(best)
    assert plan.objective == pytest.approx(best, abs=1e-4)


def test_exact_plan_with_estimate_validates_at_default_tolerance() -> None:
    inst = estimate_tolerance_instance()
    plan = plan_for(inst)
    assert validate(inst, plan) == []


# ---------------------------------------------------------------- dominance (tasks fixed as scheduled)


@settings(PROPERTY, max_examples=120)
@given(instances(impossible=False, revenue=(20, 40)))
def test_fixing_dominant_tasks_keeps_the_brute_force_optimum(instance: Instance) -> None:
    """Revenues above every move cost make most tasks dominant; both formulations fix them."""
    from formulations.requirements import dominant_tasks

    check_against_brute_force(instance)
    pytest.importorskip("ortools.sat.python.cp_model")
    plan = solve(instance, horizon=instance.horizon, backend="cpsat", options=OPTIONS)
    best, _ = brute_force(instance, instance.horizon)
    assert plan.status is Status.OPTIMAL and validate(instance, plan) == []
    assert plan.objective == approx(best)
    fixed = dominant_tasks(instance.arrays())
    assert all(
        t.id in {j for r in plan.routes.values() for j in r}
        for t, f in zip(instance.tasks, fixed, strict=True)
        if f
    )


def test_dominance_needs_enough_able_robots_and_no_estimates() -> None:
    from formulations.requirements import ForbidReq, dominant_tasks

    robots = (Robot("a"), Robot("b"))
    tasks = tuple(Task(f"t{j}", revenue=30.0) for j in range(3))
    K = np.full((2, 4, 3), 10.0)
    inst = Instance(robots=robots, tasks=tasks, costs=K, horizon=2)
    data = inst.arrays()
    assert dominant_tasks(data).tolist() == [True, True, True]  # 2 robots x 2 slots >= 3 tasks
    forbid_b0 = ForbidReq("f", robots=np.array([1]), tasks=np.array([0]))
    assert dominant_tasks(data, [forbid_b0]).tolist() == [False, True, True]  # 1 x 2 < 3
    assert dominant_tasks(inst.arrays(3), [forbid_b0]).tolist() == [True, True, True]  # 1 x 3 >= 3
    K2 = K.copy()
    K2[0, 2, 0] = 31.0  # robot a after t1 -> t0 costs more than t0 pays
    assert dominant_tasks(Instance(robots=robots, tasks=tasks, costs=K2, horizon=2).arrays()).tolist() == [
        False,
        True,
        True,
    ]
    late = Instance(
        robots=robots, tasks=(*tasks[:2], Task("t2", revenue=30.0, t_max=5.0)), costs=K, horizon=2
    )
    assert not dominant_tasks(late.arrays()).any()  # estimates of unscheduled tasks depend on route ends
