"""Guards of `tasking.plan` found by mutation testing (issue 19).

Every figure of `evaluate` is checked against a schedule worked out by hand (costs and times differ,
`t_now` is not 0, both penalty weights are not 1), and every message, field and tolerance of
`validate`, `Plan`, `Plan.to_dict`, `relative_gap` and `plan_from_routes` is pinned.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from conftest import strict_json

from tasking.instance import Instance, Robot, Task
from tasking.plan import (
    OPTIMAL_GAP,
    ModelStats,
    Plan,
    Status,
    evaluate,
    plan_from_routes,
    relative_gap,
    validate,
)

INF = math.inf

# rows: start, from A, from B, from C, from D; columns: A, B, C, D
K0 = [[2, 3, 5, 4], [INF, 2, 1, 3], [2, INF, INF, 2], [2, 2, INF, 1], [1, 1, 1, INF]]
E0 = [[1, 2, 3, 9], [INF, 1, 2, 2], [1, INF, INF, 1], [1, 1, INF, 2], [1, 1, 1, INF]]
K1 = [[INF, 8, 4, 6], [INF, 3, 3, 3], [3, INF, 3, 3], [3, 3, INF, 3], [3, 3, 3, INF]]
E1 = [[INF, 5, 3, 4], [INF, 2, 2, 2], [2, INF, 2, 2], [2, 2, INF, 4], [2, 2, 2, INF]]


@pytest.fixture
def inst() -> Instance:
    tasks = (
        Task("A", revenue=10.0, t_min=4.0),
        Task("B", revenue=10.0, t_max=6.0, hard_deadline=True),
        Task("C", revenue=7.0, t_max=20.0),
        Task("D", revenue=3.0, t_max=1.0),
    )
    return Instance(
        robots=(Robot("r0"), Robot("r1")),
        tasks=tasks,
        costs={"r0": K0, "r1": K1},
        times={"r0": E0, "r1": E1},
        t_now=1.0,
        alpha_idle=2.0,
        alpha_late=5.0,
        horizon=2,
    )


ROUTES = {"r0": ("A", "B"), "r1": ("C",)}


def test_evaluate_matches_the_hand_schedule(inst: Instance) -> None:
    ev = evaluate(inst, ROUTES)
    # r0: A arrives 1 + 1 = 2, waits for t_min 4; B arrives 4 + 1 = 5 (deadline 6). r1: C at 1 + 3 = 4
    assert ev.arrival == {"A": 2.0, "B": 5.0, "C": 4.0}
    assert ev.completion_times == {"A": 4.0, "B": 5.0, "C": 4.0}
    assert ev.idle == {"A": 2.0, "B": 0.0, "C": 0.0}
    assert ev.lateness == {"A": 0.0, "B": 0.0, "C": 0.0}
    # D (unscheduled, t_max 1): soonest append r0 5 + E0[B, D] = 6, r1 4 + E1[C, D] = 8 -> 6 - 1
    assert ev.estimated_lateness == {"D": 5.0}
    assert ev.travel_cost == 2 + 2 + 4 and ev.revenue == 27.0
    assert ev.objective == 8 + 2.0 * 2 + 5.0 * 5 - 27  # 10
    assert ev.violations == () and ev.routes == ROUTES
    assert ev.makespan == 5.0


def test_estimate_skips_robots_that_cannot_reach_and_tasks_without_deadline(inst: Instance) -> None:
    # r1 empty: from its start it cannot reach A (inf); A has no deadline anyway -> no estimate for A
    ev = evaluate(inst, {"r0": ("B",)})
    # r0 at B (done 1 + 2 = 3): D at 3 + 1 = 4; r1 from its start at t_now: D at 1 + 4 = 5 -> 4 - 1
    assert ev.estimated_lateness == {"C": 0.0, "D": 3.0}
    assert "A" not in ev.estimated_lateness
    ev = evaluate(inst, {})
    # nothing scheduled: D from the starts: r0 1 + 9 = 10, r1 1 + 4 = 5; C: r0 1 + 3, r1 1 + 3
    assert ev.estimated_lateness == {"B": 0.0, "C": 0.0, "D": 4.0}
    assert ev.objective == 5.0 * 4.0 and math.isnan(ev.makespan)


def test_a_task_nobody_can_reach_gets_no_estimate() -> None:
    inst = Instance(
        robots=(Robot("r0"),),
        tasks=(Task("A", t_max=1.0), Task("B", t_max=1.0)),
        costs={"r0": [[1, INF], [INF, INF], [1, INF]]},
        t_now=0.0,
        horizon=2,
    )
    assert evaluate(inst, {}).estimated_lateness == {"A": 0.0}
    # from A, B is unreachable too: still no estimate (the row of A is used, not the start's)
    assert evaluate(inst, {"r0": ("A",)}).estimated_lateness == {}


def test_lateness_and_hard_deadline_messages(inst: Instance) -> None:
    late = Instance(
        robots=inst.robots,
        tasks=(*inst.tasks[:2], Task("C", revenue=7.0, t_max=3.5), inst.tasks[3]),
        costs={"r0": K0, "r1": K1},
        times={"r0": E0, "r1": E1},
        t_now=1.0,
        alpha_idle=2.0,
        alpha_late=5.0,
        horizon=2,
    )
    ev = evaluate(late, ROUTES)
    assert ev.lateness["C"] == 0.5 and ev.violations == ()  # soft: charged, not a violation
    assert ev.objective == 8 + 4 + 5.0 * (0.5 + 5) - 27
    # a precedence C -> B with lag 2.5: B waits until 4 + 2.5 = 6.5, after its hard deadline 6
    ev = evaluate(inst, ROUTES, precedences=[("C", "B", 2.5)])
    assert ev.completion_times["B"] == 6.5 and ev.idle["B"] == 1.5 and ev.lateness["B"] == 0.5
    assert ev.violations == ("task B misses its hard deadline 6 (completes at 6.5)",)
    # within the tolerance of 1e-6 a hard deadline is met
    ev = evaluate(inst, ROUTES, precedences=[("C", "B", 2.0 + 5e-7)])
    assert ev.violations == () and ev.lateness["B"] == pytest.approx(5e-7)


def test_precedences_wait_and_propagate(inst: Instance) -> None:
    # A -> C with lag 1.5: C (arrives 4) waits until 4 + 1.5 = 5.5; its successors on r1 would wait too
    ev = evaluate(inst, ROUTES, precedences=[("A", "C", 1.5)])
    assert ev.completion_times == {"A": 4.0, "B": 5.0, "C": 5.5}
    assert ev.idle["C"] == 1.5 and ev.arrival["C"] == 4.0
    # two waits into the same task: the later one counts
    ev = evaluate(inst, ROUTES, precedences=[("A", "C", 1.5), ("B", "C", 0.25)])
    assert ev.completion_times["C"] == 5.5
    ev = evaluate(inst, ROUTES, precedences=[("A", "C", 0.5), ("B", "C", 0.75)])
    assert ev.completion_times["C"] == 5.75
    # a pair with an unscheduled task imposes nothing
    assert evaluate(inst, ROUTES, precedences=[("D", "C", 50.0)]).completion_times["C"] == 4.0
    # a chain through two robots: B after C (r1) pushes nothing back to C
    ev = evaluate(inst, ROUTES, precedences=[("C", "B", 1.5)])
    assert ev.completion_times == {"A": 4.0, "B": 5.5, "C": 4.0} and ev.violations == ()


def test_cyclic_waits_are_reported_with_the_late_pairs(inst: Instance) -> None:
    # four passes (3 scheduled tasks + 1), each pushing one of B, C by 1; C->B is met at the end
    ev = evaluate(inst, ROUTES, precedences=[("B", "C", 1.0), ("C", "B", 1.0)])
    assert ev.completion_times == {"A": 4.0, "B": 9.0, "C": 8.0}
    assert ev.violations == ("cyclic waits: B->C", "task B misses its hard deadline 6 (completes at 9)")
    # a wait that settles in one pass is not cyclic
    assert evaluate(inst, ROUTES, precedences=[("A", "C", 0.0)]).violations == ()


def test_every_route_violation_message(inst: Instance) -> None:
    ev = evaluate(inst, {"zz": ("A",), "r0": ("B", "C", "A"), "r1": ("A", "Q", "B")})
    assert ev.violations == (
        "unknown robot 'zz'",
        "robot r0 has 3 tasks, more than the horizon p = 2",
        "robot r0 cannot move from task B to task C",
        "robot r1 has 3 tasks, more than the horizon p = 2",
        "task A is scheduled twice (robots r0 and r1)",
        "robot r1: unknown task 'Q'",
        "task B is scheduled twice (robots r0 and r1)",
    )
    assert "zz" not in ev.routes and ev.routes["r0"] == ("B", "C", "A")


def test_an_impossible_move_costs_nothing_and_takes_no_time(inst: Instance) -> None:
    ev = evaluate(inst, {"r1": ("A",)})
    assert ev.violations == ("robot r1 cannot move from its start to task A",)
    assert ev.travel_cost == 0.0 and ev.arrival["A"] == 1.0 and ev.completion_times["A"] == 4.0
    ev = evaluate(inst, {"r0": ("B", "C")})
    assert ev.violations == ("robot r0 cannot move from task B to task C",)
    assert ev.travel_cost == 3.0 and ev.arrival["C"] == ev.completion_times["B"] == 3.0
    assert evaluate(inst, {"r0": ("A",)}, horizon=0).violations == (
        "robot r0 has 1 tasks, more than the horizon p = 0",
    )
    assert evaluate(inst, {"r0": ("A", "B")}, horizon=2).violations == ()


def test_relative_gap() -> None:
    assert relative_gap(10.0, 8.0) == 0.2
    assert relative_gap(-10.0, -12.0) == 0.2
    assert relative_gap(0.5, 0.0) == 0.5  # max(1, |objective|)
    assert relative_gap(8.0, 10.0) == 0.25
    for a, b in ((math.nan, 1.0), (1.0, math.nan), (math.inf, 1.0), (1.0, -math.inf)):
        assert math.isnan(relative_gap(a, b))


def test_status_has_plan() -> None:
    assert {s for s in Status if s.has_plan} == {Status.OPTIMAL, Status.FEASIBLE, Status.STOPPED}
    assert [s.value for s in Status] == [
        "optimal",
        "feasible",
        "infeasible",
        "unbounded",
        "no_solution",
        "stopped",
        "error",
    ]


def test_optimal_with_a_gap_is_feasible() -> None:
    assert Plan(Status.OPTIMAL, {}, gap=OPTIMAL_GAP).status is Status.OPTIMAL
    assert Plan(Status.OPTIMAL, {}, gap=2 * OPTIMAL_GAP).status is Status.FEASIBLE
    assert Plan(Status.OPTIMAL, {}).status is Status.OPTIMAL  # nan gap
    assert Plan(Status.STOPPED, {}, gap=0.5).status is Status.STOPPED
    assert OPTIMAL_GAP == 1e-6


def test_to_dict_every_field(inst: Instance) -> None:
    plan = Plan(
        Status.FEASIBLE,
        {"r0": ("A", "B"), "r1": ()},
        completion_times={"A": 4.0, "B": math.inf},
        idle={"A": 2.0},
        lateness={"A": math.nan},
        travel_cost=8.0,
        revenue=20.0,
        objective=-3.0,
        bound=math.inf,
        gap=0.25,
        horizon=2,
        formulation="exact",
        backend="highs",
        model=ModelStats(10, 20, 30, 4, 5, None),
        build_seconds=0.5,
        solve_seconds=1.5,
        explanation=("x",),
        message="msg",
        refused=("r",),
        violated=(("c", 2.0),),
        lapsed=("l",),
        method="exact/highs",
        reason="why",
    )
    d = plan.to_dict()
    assert d == {
        "status": "feasible",
        "objective": -3.0,
        "bound": None,
        "gap": 0.25,
        "routes": {"r0": ["A", "B"], "r1": []},
        "completion_times": {"A": 4.0, "B": None},
        "idle": {"A": 2.0},
        "lateness": {"A": None},
        "travel_cost": 8.0,
        "revenue": 20.0,
        "horizon": 2,
        "formulation": "exact",
        "backend": "highs",
        "model": {
            "rows": 10,
            "cols": 20,
            "nnz": 30,
            "presolved_rows": 4,
            "presolved_cols": 5,
            "presolved_nnz": None,
        },
        "build_seconds": 0.5,
        "solve_seconds": 1.5,
        "explanation": ["x"],
        "refused": ["r"],
        "violated": [{"command": "c", "amount": 2.0}],
        "lapsed": ["l"],
        "message": "msg",
        "method": "exact/highs",
        "reason": "why",
    }
    import json

    assert strict_json(json.dumps(d)) == d
    empty = Plan(Status.NO_SOLUTION, {"r0": ()}, travel_cost=-math.inf, revenue=math.nan).to_dict()
    assert empty["model"] is None and empty["objective"] is None and empty["gap"] is None
    assert empty["travel_cost"] is None and empty["revenue"] is None
    strict_json(json.dumps(empty))


def _exact(inst: Instance, routes: dict[str, tuple[str, ...]], **kw: object) -> Plan:
    return plan_from_routes(inst, routes, status=Status.OPTIMAL, **kw)  # type: ignore[arg-type]


def test_validate_passes_the_exact_figures_and_names_each_mismatch(inst: Instance) -> None:
    import dataclasses

    good = _exact(inst, ROUTES)
    assert validate(inst, good) == []
    bad = dataclasses.replace(
        good,
        completion_times={**good.completion_times, "B": 9.0},
        idle={"A": 2.0, "B": 0.0},  # C missing
        lateness={**good.lateness, "Z": 1.0},  # an extra task
        travel_cost=9.0,
        revenue=26.0,
        objective=11.0,
    )
    assert validate(inst, bad) == [
        "completion time of task B: reported 9.0, recomputed 5.0",
        "idle time of task C: reported None, recomputed 0.0",
        "lateness of task Z: reported 1.0, recomputed None",
        "travel cost: reported 9, recomputed 8",
        "revenue: reported 26, recomputed 27",
        "objective: reported 11, recomputed 10",
    ]


def test_validate_tolerances(inst: Instance) -> None:
    import dataclasses

    good = _exact(inst, ROUTES)

    def off(d: float, rel_tol: float = 1e-6, abs_tol: float = 1e-5) -> list[str]:
        plan = dataclasses.replace(good, objective=good.objective + d)
        return validate(inst, plan, rel_tol=rel_tol, abs_tol=abs_tol)

    # |a - b| <= rel_tol * max(1, |a|, |b|) + abs_tol, objective 10
    assert off(1e-5 + 1e-5 * 0.9) == []  # 10 * 1e-6 + 1e-5 = 2e-5
    assert off(2.1e-5) != []
    assert off(0.5, rel_tol=0.0, abs_tol=0.5) == [] and off(0.51, rel_tol=0.0, abs_tol=0.5) != []
    assert off(0.5, rel_tol=0.05, abs_tol=0.0) == []  # 0.05 * 10.5 >= 0.5
    assert off(0.6, rel_tol=0.05, abs_tol=0.0) != []  # 0.05 * 10.6 < 0.6
    small = dataclasses.replace(good, completion_times={**good.completion_times, "A": 4.0 + 0.9})
    assert validate(inst, small, rel_tol=0.0, abs_tol=1.0) == []
    # the relative part grows with the smaller figure too: max(1, |a|, |b|)
    neg = dataclasses.replace(good, travel_cost=8.0 * 1.05)
    assert validate(inst, neg, rel_tol=0.05, abs_tol=0.0) == []


def test_validate_without_a_plan_and_with_constraints(inst: Instance) -> None:
    assert validate(inst, Plan(Status.NO_SOLUTION, {"r0": ()})) == []
    assert validate(inst, Plan(Status.INFEASIBLE, {"r0": ("A",)})) == ["status infeasible but routes given"]
    good = _exact(inst, ROUTES)
    seen: list[tuple[Instance, object, Any]] = []

    class Hard:
        hard, label = True, "hard"

        def check(self, instance: Instance, routes: object, ev: Any) -> list[str]:
            seen.append((instance, routes, ev))
            return ["hard broken"]

    class Soft(Hard):
        hard = False

        def check(self, instance: Instance, routes: object, ev: Any) -> list[str]:
            return ["soft broken"]

    assert validate(inst, good, constraints=[Soft(), Hard()]) == ["hard broken"]
    ((i, routes, ev),) = seen
    assert i is inst and routes == ROUTES and ev.objective == 10.0
    # the plan's precedences shape the recomputation
    waits = _exact(inst, ROUTES, precedences=[("A", "C", 1.5)])
    assert validate(inst, waits) == [] and waits.completion_times["C"] == 5.5
    assert validate(inst, type(good)(**{**good.__dict__, "precedences": (("A", "C", 1.5),)})) != []


def test_validate_uses_the_plans_horizon(inst: Instance) -> None:
    import dataclasses

    plan = _exact(inst, {"r0": ("A", "B")}, horizon=2)
    assert validate(inst, plan) == []
    assert validate(inst, dataclasses.replace(plan, horizon=1)) == [
        "robot r0 has 2 tasks, more than the horizon p = 1"
    ]


def test_plan_from_routes_fills_every_figure(inst: Instance) -> None:
    plan = plan_from_routes(
        inst,
        {"r0": ["A", "B"]},
        3,
        backend="b",
        formulation="f",
        solve_seconds=2.5,
        bound=8.0,
        message="m",
        precedences=[("A", "B", 2)],
    )
    ev = evaluate(inst, {"r0": ("A", "B"), "r1": ()}, 3, precedences=[("A", "B", 2.0)])
    assert plan.status is Status.FEASIBLE and plan.routes == {"r0": ("A", "B"), "r1": ()}
    assert plan.completion_times == ev.completion_times == {"A": 4.0, "B": 6.0}
    assert plan.idle == ev.idle and plan.lateness == ev.lateness
    assert plan.estimated_lateness == ev.estimated_lateness
    assert (plan.travel_cost, plan.revenue, plan.objective) == (ev.travel_cost, ev.revenue, ev.objective)
    assert plan.bound == 8.0 and plan.gap == relative_gap(ev.objective, 8.0)
    assert (plan.horizon, plan.backend, plan.formulation) == (3, "b", "f")
    assert (plan.solve_seconds, plan.message) == (2.5, "m")
    assert plan.precedences == (("A", "B", 2.0),) and isinstance(plan.precedences[0][2], float)
    assert plan_from_routes(inst, {}).horizon == 2
    assert math.isnan(plan_from_routes(inst, {}).gap)


# ------------------------------------------------ survivors of the first mutmut run (bench.mutation plan)


def test_an_empty_route_estimates_from_the_robots_start(inst: Instance) -> None:
    # r1 listed with an empty route: D from its start (1 + E1[start, D] = 5), not from a task's row
    assert evaluate(inst, {"r0": ("B",), "r1": ()}).estimated_lateness == {"C": 0.0, "D": 3.0}
    assert evaluate(inst, {"r1": ()}).estimated_lateness["D"] == 4.0


def test_estimate_needs_both_a_finite_cost_and_a_finite_time() -> None:
    inst = Instance(
        robots=(Robot("r0"), Robot("r1")),
        tasks=(Task("A", t_max=0.0),),
        costs={"r0": [[INF], [INF]], "r1": [[5], [INF]]},
        times={"r0": [[1], [INF]], "r1": [[5], [INF]]},  # r0: a finite time but no finite cost
        t_now=0.0,
        horizon=1,
    )
    assert evaluate(inst, {}).estimated_lateness == {"A": 5.0}


def test_a_lateness_of_exactly_the_tolerance_meets_a_hard_deadline() -> None:
    inst = Instance(
        robots=(Robot("r0"),),
        tasks=(Task("A", t_max=0.0, hard_deadline=True),),
        costs={"r0": [[1.0], [INF]]},
        times={"r0": [[1e-6], [INF]]},
        t_now=0.0,
        horizon=1,
    )
    ev = evaluate(inst, {"r0": ("A",)})
    assert ev.lateness == {"A": 1e-6} and ev.violations == ()


def test_cyclic_waits_list_every_late_pair(inst: Instance) -> None:
    ev = evaluate(inst, ROUTES, precedences=[("A", "C", 1.0), ("C", "A", 1.0)])
    assert ev.violations[0] == "cyclic waits: A->C, C->A"


def test_validate_relative_tolerance_uses_one_and_both_figures(inst: Instance) -> None:
    import dataclasses

    good = _exact(inst, ROUTES)
    # below 1 the relative part is rel_tol * 1: an idle of 0 reported as 0.05 passes at rel_tol 0.1,
    # 0.15 does not (a floor of 2 would let it pass)
    for reported, ok in ((0.05, True), (0.15, False)):
        plan = dataclasses.replace(good, idle={**good.idle, "B": reported})
        assert (validate(inst, plan, rel_tol=0.1, abs_tol=0.0) == []) is ok, reported
    # the larger of the two figures counts: reported 9.05 against 10 passes at rel_tol 0.1
    low = dataclasses.replace(good, objective=9.05)
    assert validate(inst, low, rel_tol=0.1, abs_tol=0.0) == []
    assert validate(inst, dataclasses.replace(good, objective=8.95), rel_tol=0.1, abs_tol=0.0) != []


def test_plan_from_routes_defaults(inst: Instance) -> None:
    plan = plan_from_routes(inst, {"r0": ("A",)})
    assert (plan.backend, plan.formulation, plan.message, plan.solve_seconds) == ("", "", "", 0.0)
    assert plan.status is Status.FEASIBLE and math.isnan(plan.bound) and plan.precedences == ()
