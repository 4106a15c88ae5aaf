"""formulations.schedule, the methods' one index-level evaluator, against tasking.plan.evaluate.

Random instances and random routes are built directly (the moves a route uses are made
possible, no filtering); every semantic is drawn: idle (t_min), lateness (t_max), hard
deadlines, precedence releases (also cyclic), service times (geometric costs), the estimate
of unscheduled tasks (impossible moves included) and t_now.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from formulations.schedule import (
    RouteTiming,
    append_arrival,
    append_step,
    estimated_lateness,
    evaluate_routes,
    route_objective,
)
from tasking.instance import Instance, Robot, Task
from tasking.plan import evaluate

_TIME = st.sampled_from([0.0, 0.5, 1.0, 2.0, 3.25, 7.0])
_WINDOW = st.floats(0.0, 12.0).map(lambda v: round(v, 2))


@st.composite
def cases(draw: Any) -> tuple[Instance, list[list[int]], list[tuple[int, int, float]]]:
    """An instance, valid routes (task indices per robot) and precedences over tasks."""
    n = draw(st.integers(1, 3))
    m = draw(st.integers(0, 6))
    owner = draw(st.lists(st.integers(-1, n - 1), min_size=m, max_size=m))  # -1: unscheduled
    order = draw(st.permutations(range(m)))
    routes = [[j for j in order if owner[j] == i] for i in range(n)]
    geometric = draw(st.booleans())
    tasks = []
    for j in range(m):
        t_min = draw(st.one_of(st.just(0.0), _WINDOW))
        t_max = t_min + draw(st.one_of(st.just(math.inf), _WINDOW))
        tasks.append(
            Task(
                id=f"t{j}",
                revenue=draw(st.sampled_from([0.0, 1.0, 5.0, 40.0])),
                t_min=t_min,
                t_max=t_max,
                hard_deadline=bool(draw(st.booleans())) and math.isfinite(t_max),
                location=(draw(_WINDOW), draw(_WINDOW)) if geometric else None,
                service_time=draw(st.sampled_from([0.0, 0.5, 2.0])) if geometric else 0.0,
            )
        )
    robots = [
        Robot(id=f"r{i}", location=(draw(_WINDOW), draw(_WINDOW)) if geometric else None) for i in range(n)
    ]
    common = {
        "t_now": draw(st.sampled_from([0.0, 1.5, 4.0])),
        "alpha_idle": draw(st.sampled_from([0.0, 0.5, 1.0, 3.0])),
        "alpha_late": draw(st.sampled_from([0.0, 1.0, 100.0])),
        "horizon": max(1, max((len(r) for r in routes), default=1)),
    }
    if geometric:
        inst = Instance(robots=tuple(robots), tasks=tuple(tasks), **common)
    else:
        # the matrices from a drawn seed (a list strategy of ~100 floats made each example slow)
        rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
        shape = (n, m + 1, m)
        grid = np.array([0.0, 0.5, 1.0, 2.0, 3.25, 7.0, math.inf])
        K, E = grid[rng.integers(0, grid.size, shape)], grid[rng.integers(0, grid.size, shape)]
        for i, route in enumerate(routes):  # the moves the routes use are possible
            prev = 0
            for j in route:
                K[i, prev, j] = draw(_TIME) if not np.isfinite(K[i, prev, j]) else K[i, prev, j]
                E[i, prev, j] = draw(_TIME) if not np.isfinite(E[i, prev, j]) else E[i, prev, j]
                prev = j + 1
        inst = Instance(robots=tuple(robots), tasks=tuple(tasks), costs=K, times=E, **common)
    # b = a + 1 + d (mod m): a task never waits for itself; pairs of unscheduled tasks impose nothing
    pairs = (
        draw(st.lists(st.tuples(st.integers(0, m - 1), st.integers(0, m - 2), _TIME), max_size=4))
        if m > 1
        else []
    )
    prec = [(a, (a + 1 + d) % m, lag) for a, d, lag in pairs]
    return inst, routes, prec


def _reference(inst: Instance, routes: list[list[int]], prec: list[tuple[int, int, float]]) -> Any:
    ids = {inst.robots[i].id: tuple(inst.tasks[j].id for j in r) for i, r in enumerate(routes)}
    pairs = [(inst.tasks[a].id, inst.tasks[b].id, lag) for a, b, lag in prec]
    return evaluate(inst, ids, precedences=pairs)


def _arrays(prec: list[tuple[int, int, float]]) -> tuple[Any, Any, Any]:
    return (
        np.array([a for a, _, _ in prec], dtype=np.int64),
        np.array([b for _, b, _ in prec], dtype=np.int64),
        np.array([g for _, _, g in prec], dtype=np.float64),
    )


def _close(a: float, b: float) -> bool:
    return a == b or abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))


@settings(max_examples=40, deadline=None)
@given(cases())
def test_every_figure_matches_plan_evaluate(case: Any) -> None:
    inst, routes, prec = case
    ref = _reference(inst, routes, prec)
    assert not [v for v in ref.violations if "cyclic" not in v and "hard deadline" not in v]
    data = inst.arrays()
    got = evaluate_routes(data, routes, _arrays(prec))
    for j, task in enumerate(inst.tasks):
        if task.id in ref.completion_times:
            assert got.scheduled[j]
            assert _close(got.arrival[j], ref.arrival[task.id])
            assert _close(got.completion[j], ref.completion_times[task.id])
            assert _close(got.idle[j], ref.idle[task.id])
            assert _close(got.lateness[j], ref.lateness[task.id])
        else:
            assert not got.scheduled[j] and math.isnan(got.completion[j])
            assert got.idle[j] == 0.0 and got.lateness[j] == 0.0
        if task.id in ref.estimated_lateness:
            assert _close(got.estimate[j], ref.estimated_lateness[task.id])
        else:
            assert math.isnan(got.estimate[j])
    assert _close(got.travel, ref.travel_cost)
    assert _close(got.revenue, ref.revenue)
    assert _close(got.objective, ref.objective)
    assert _close(route_objective(data, routes, _arrays(prec)), ref.objective)
    dense = replace(data, K=np.asarray(data.K), E=np.asarray(data.E))  # arrays instead of the shared form
    assert evaluate_routes(dense, routes, _arrays(prec)).objective == got.objective
    assert got.settled == (not any("cyclic" in v for v in ref.violations))
    missed = {inst.tasks[j].id for j in np.flatnonzero(got.missed(data, tol=1e-6))}
    assert missed == {
        t for t in ref.completion_times if f"task {t} misses its hard deadline" in " ".join(ref.violations)
    }


@settings(max_examples=40, deadline=None)
@given(cases())
def test_route_walk_and_append_step_agree_with_the_evaluator(case: Any) -> None:
    """The scalar walk (search loops) and the vectorized append (greedy, estimates) are the same rule."""
    inst, routes, _ = case
    data = inst.arrays()
    full = evaluate_routes(data, routes)
    timing = RouteTiming.of(data)
    K, E = np.asarray(data.K).tolist(), np.asarray(data.E).tolist()
    total = 0.0
    for i, route in enumerate(routes):
        done: list[float] = []
        pen: list[float] = []
        cost, row, t = timing.walk(K[i], E[i], route, completions=done, penalties=pen)
        total += cost
        assert (row, t) == (full.end_row[i], full.end_time[i])
        assert done == [full.completion[j] for j in route]
        expect = [data.alpha_idle * full.idle[j] + data.alpha_late * full.lateness[j] for j in route]
        assert all(_close(a, b) for a, b in zip(pen, expect, strict=True))
        stopped = timing.walk(K[i], E[i], route, stop=True)[0]
        misses = bool(full.missed(data)[route].any()) if route else False
        assert (stopped == math.inf) == misses
        assert misses or stopped == cost
        if route and not misses:  # a command's deadline or slot limit on the last task stops the walk
            j, q = route[-1], len(route) - 1
            due = [math.inf] * data.m
            due[j] = float(full.completion[j]) - 1e-3
            assert timing.walk(K[i], E[i], route, stop=True, due=due)[0] == math.inf
            due[j] += 2e-3
            assert timing.walk(K[i], E[i], route, stop=True, due=due)[0] == cost
            slots = [data.m] * data.m
            slots[j] = q
            assert timing.walk(K[i], E[i], route, stop=True, slots=slots)[0] == math.inf
            slots[j] = q + 1
            assert timing.walk(K[i], E[i], route, stop=True, slots=slots)[0] == cost
    charged = float(np.nansum(full.estimate)) * data.alpha_late
    assert _close(total + charged, full.objective)
    # appending each task to the route ends: the evaluator's figures for the one-task-longer route
    arrival = append_arrival(data.E, full.end_row, full.end_time, K=data.K)
    fin, idle, late = append_step(data, arrival)
    for i, route in enumerate(routes):
        for j in np.flatnonzero(~full.scheduled).tolist():
            if not np.isfinite(arrival[i, j]):
                continue
            longer = [list(r) for r in routes]
            longer[i] = [*route, j]
            again = evaluate_routes(data, longer)
            assert _close(arrival[i, j], again.arrival[j])
            assert _close(fin[i, j], again.completion[j])
            assert _close(idle[i, j], again.idle[j])
            assert _close(late[i, j], again.lateness[j])
    todo = np.flatnonzero(~full.scheduled & np.isfinite(data.t_max))
    est = estimated_lateness(data, full.end_row, full.end_time, todo)
    assert np.array_equal(est, full.estimate[todo], equal_nan=True)
    E_inf = np.where(np.isfinite(np.asarray(data.K)), np.asarray(data.E), np.inf).tolist()
    scalar = timing.estimate(E_inf, full.end_row.tolist(), full.end_time.tolist(), todo.tolist())
    assert _close(scalar, data.alpha_late * float(np.nansum(est)))


def test_idle_is_the_whole_wait_and_an_unreachable_task_costs_nothing() -> None:
    """Hand-computed: defect (a) (the whole wait is idle) and the estimate's reachability rule."""
    K = np.array(
        [[[1.0, 2.0, math.inf], [math.inf, 1.0, math.inf], [1.0, math.inf, math.inf], [math.inf] * 3]]
    )
    tasks = [Task("a", revenue=5.0, t_min=4.0), Task("b", t_max=3.0), Task("c", t_max=0.0)]
    inst = Instance(
        robots=(Robot("r"),), tasks=tuple(tasks), costs=K, t_now=1.0, alpha_idle=2.0, alpha_late=10.0
    )
    got = evaluate_routes(inst.arrays(), [[0]])
    assert got.arrival[0] == 2.0 and got.completion[0] == 4.0 and got.idle[0] == 2.0
    # b appended after a: 4 + 1 = 5, 2 late; c cannot be reached after a: no estimate
    assert got.estimate[1] == 2.0 and math.isnan(got.estimate[2])
    assert got.objective == pytest.approx(1.0 + 2.0 * 2.0 - 5.0 + 10.0 * 2.0)
