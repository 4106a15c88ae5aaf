"""The Lagrangian bound of column generation (:mod:`formulations.routes`, (L1)-(L5)).

A stop anywhere inside column generation (time limit on an injected clock,
or the pricing's label limit) still reports a proven bound: never above the
brute-force optimum nor above the plan's own value.  The bound's parts are
checked one by one against enumeration on small instances with commands:
at the optimal duals of the full master (every feasible route a column) it
equals :math:`z_{LP}`, for any duals with the rows' signs it stays below it,
and the completion bound at a robot's start (2-cycles excluded) stays below
the robot's exact least reduced cost.  Every plan goes through
:func:`tasking.plan.validate`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from itertools import count, permutations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import tasking.planning.colgen as colgen_module
from formulations.model import ProblemArrays
from formulations.routes import (
    _EPS,
    _EXACT_STOP,
    _BudgetError,
    _Master,
    _Robot,
    _Rules,
    route_cost,
    solve_routes,
)
from tasking.commands import Assign, Command
from tasking.commands.application import prepare
from tasking.constraints import SameRobot
from tasking.families import generate
from tasking.instance import Instance
from tasking.plan import Status, validate
from tasking.planning import solve
from tasking.planning.colgen import colgen_plan, route_rules
from tasking.testing.brute_force import reference
from tasking.testing.strategies import command_sets, property_settings, small_instances

KINDS = ("assign", "forbid", "exclude_sequence", "same_robot", "different_robots", "route_limit")


def ticking(step: float = 1.0) -> Callable[[], float]:
    """A clock that advances ``step`` per reading: a time limit of ``k`` stops after ``k`` readings."""
    ticks = count()
    return lambda: step * next(ticks)


def tolerance(value: float) -> float:
    return 1e-6 * max(1.0, abs(value)) + 1e-6


def compiled(instance: Instance, commands: list[Command]) -> tuple[ProblemArrays, _Rules]:
    """The prepared arrays and the route rules compiled as colgen builds them."""
    prep = prepare(instance, commands)
    rules = route_rules(prep.directives, prep.requirements, prep.instance)
    data = prep.instance.arrays(prep.instance.horizon)
    return data, _Rules(data, rules)


def every_route(data: ProblemArrays, rules: _Rules, robot: int) -> list[tuple[list[int], float]]:
    """Every feasible non-empty route of ``robot`` with its cost (brute force)."""
    out = []
    for q in range(1, data.horizon + 1):
        for seq in permutations(range(data.m), q):
            cost = route_cost(data, robot, list(seq), rules)
            if math.isfinite(cost):
                out.append((list(seq), cost))
    return out


def least_reduced(
    master: _Master, duals: np.ndarray, robot: int, routes: list[tuple[list[int], float]]
) -> float:
    """min(0, least reduced cost without the robot's own dual) over ``routes`` of ``robot`` ((L1)-(L2))."""
    best = 0.0
    for seq, cost in routes:
        rows, vals = master.coefficients(robot, seq)
        own = rows != master.m + robot
        best = min(best, cost - float(duals[rows[own]] @ vals[own]))
    return best


@property_settings(30)
@given(small_instances(min_tasks=2), st.data())
def test_a_stop_anywhere_keeps_a_bound_below_the_optimum(instance: Instance, data: st.DataObject) -> None:
    commands: list[Command] = data.draw(st.one_of(st.just([]), command_sets(instance, kinds=KINDS)))
    ref = reference(instance, None, commands)
    readings = data.draw(st.integers(2, 60))
    plan = colgen_plan(instance, commands=commands, time_limit=float(readings), clock=ticking())
    if not ref.feasible:
        assert plan.status is not Status.OPTIMAL
        return
    if plan.status is Status.INFEASIBLE:  # (the start search found nothing and the stop came first)
        pytest.fail(f"feasible instance called infeasible: {plan.message}")
    if not plan.status.has_plan:
        return
    assert validate(ref.prepared, plan, constraints=ref.constraints) == []
    value = plan.objective + ref.penalty(dict(plan.routes))
    if "column generation" in plan.message:  # stopped after at least one LP: a bound all the same
        assert not math.isnan(plan.bound), plan.message
        assert "no bound yet" not in plan.message
    if not math.isnan(plan.bound):
        assert plan.bound <= ref.value + tolerance(ref.value), (plan.bound, ref.value, plan.message)
        assert plan.bound <= value + tolerance(value)
        assert not math.isnan(plan.gap)


@property_settings(60)
@given(small_instances(min_tasks=2, max_tasks=4), st.data())
def test_the_lagrangian_bound_is_z_lp_at_the_optimal_duals_and_below_it_elsewhere(
    instance: Instance, data: st.DataObject
) -> None:
    commands: list[Command] = data.draw(command_sets(instance, kinds=KINDS, max_commands=4))
    check_lagrangian(
        instance, commands, data.draw(st.integers(0, 2**32 - 1)), data.draw(st.sampled_from([0.5, 5.0, 50.0]))
    )


@pytest.mark.parametrize("hard", [False, True])
@pytest.mark.parametrize("penalty", [1.0, 30.0])
def test_the_lagrangian_bound_with_same_robot_rows_and_their_columns(hard: bool, penalty: float) -> None:
    inst = generate("uniform", 2, 4, 0)
    ids = [t.id for t in inst.tasks]
    commands: list[Command] = [
        SameRobot(tasks=tuple(ids[:3]), hard=hard, penalty=penalty),
        Assign(task=ids[3], robot=None, hard=True),  # an equality row (its dual is free)
    ]
    check_lagrangian(inst, commands, 7, 5.0)


def check_lagrangian(instance: Instance, commands: list[Command], seed: int, noise: float) -> None:
    """(L3) at the full master's optimal duals is z_LP; at other duals (random, a rule row pushed) below."""
    ref = reference(instance, None, commands)
    if not ref.feasible:
        return
    arrays, rules = compiled(instance, commands)
    n = arrays.n
    master = _Master(arrays, rules, 1e6)
    routes = [every_route(arrays, rules, i) for i in range(n)]
    for i in range(n):
        for seq, cost in routes[i]:
            master.add(i, seq, cost)
    z_lp, star = master.lp()  # the full master: every feasible route is a column
    assert z_lp <= ref.value + tolerance(ref.value)
    exact = [least_reduced(master, star, i, routes[i]) for i in range(n)]
    assert master.lagrangian_bound(star, exact) == pytest.approx(z_lp, rel=1e-6, abs=1e-6)
    # any duals with the rows' signs (here the optimal ones moved at random): below z_LP, and the
    # completion bound at each robot's start below the robot's exact least reduced cost
    rng = np.random.default_rng(seed)
    y = star + rng.normal(0.0, noise, size=star.shape)
    y[~master.eq] = np.minimum(0.0, y[~master.eq])
    exact_y = [least_reduced(master, y, i, routes[i]) for i in range(n)]
    assert master.lagrangian_bound(y, exact_y) <= z_lp + tolerance(z_lp)
    for row in range(master.same_row0, master.num_rows):  # one rule row pushed: its columns follow
        for push in (1.0, 100.0):
            pushed = star.copy()
            pushed[row] -= push
            exact_pushed = [least_reduced(master, pushed, i, routes[i]) for i in range(n)]
            assert master.lagrangian_bound(pushed, exact_pushed) <= z_lp + tolerance(z_lp), (row, push)
    for i in range(n):
        rb = _Robot(arrays, i, rules)
        prof, mu, touch = master.pricing(y, i, arrays.revenue)
        G = rb.completion_bound(prof)
        close = 1e-9 * max(1.0, abs(exact_y[i]))
        assert G[0][arrays.horizon, 0, 0] <= exact_y[i] + close
        # (L6): an exact labelling's running bound, complete or stopped by the label limit
        # stopped by the label limit, or by the clock after each layer (two readings a layer)
        for most, readings in [(1, math.inf), (2, math.inf), *((10**6, k + 0.5) for k in range(9))]:
            try:
                rb.label(
                    prof,
                    mu,
                    mode="exact",
                    bound=G,
                    touch=touch,
                    max_labels=most,
                    deadline=readings,
                    clock=ticking(),
                )
            except _BudgetError:
                assert most < 10**6 or readings < math.inf
            assert rb.least <= exact_y[i] + close, (most, readings, rb.least, exact_y[i])
        negative = sum(
            1
            for seq, cost in routes[i]
            if float(master.reduced_costs([master.column(i, seq, cost) or 0], y)[0]) < -_EPS
        )
        if negative < _EXACT_STOP:  # complete: the least reduced cost itself (or mu - eps above it)
            assert rb.least == pytest.approx(min(exact_y[i], mu - _EPS), rel=1e-9, abs=1e-9)
    with pytest.raises(ValueError, match="<= 0"):
        master.lagrangian_bound(np.abs(y) + 1.0, exact_y)


@property_settings(80)
@given(small_instances(min_tasks=2, max_tasks=5, max_horizon=3), st.data())
def test_the_completion_bound_is_exact_up_to_three_tasks_without_windows(
    instance: Instance, data: st.DataObject
) -> None:
    # without windows there is no idle nor lateness to bound by buckets, and a walk of at most three
    # tasks with no b -> b and no 2-cycle a -> b -> a is a route: G at the start is the least reduced cost
    arrays = instance.arrays(instance.horizon)
    rules = _Rules(arrays, [])
    prof = np.asarray(data.draw(st.lists(st.integers(-20, 80), min_size=arrays.m, max_size=arrays.m)), float)
    windows = bool(np.isfinite(arrays.t_max).any() or (arrays.t_min > arrays.t_now).any())
    for i in range(arrays.n):
        G, _, _ = _Robot(arrays, i, rules).completion_bound(prof)
        gain = prof - arrays.revenue
        exact = min([0.0] + [cost - float(gain[seq].sum()) for seq, cost in every_route(arrays, rules, i)])
        if windows:
            assert G[arrays.horizon, 0, 0] <= exact + 1e-9 * max(1.0, abs(exact))
        else:
            assert G[arrays.horizon, 0, 0] == pytest.approx(exact, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize(("family", "seed"), [("time_windows", 1), ("time_windows", 2), ("uniform", 0)])
def test_a_label_limit_stop_reports_the_lagrangian_bound(family: str, seed: int) -> None:
    inst = generate(family, 3, 12, seed)
    data = inst.arrays(inst.horizon)
    res = solve_routes(data, max_labels=5)  # stops in the first pricing: one LP solved, z_LP unproven
    assert not res.proven and "labels" in str(res.stats["stopped"])
    assert res.lp_bound is None and res.bound is not None  # None before the Lagrangian bound
    assert res.bound == res.stats["lagrangian"] and res.bound <= res.objective
    full = solve_routes(data)
    assert full.proven and res.bound <= full.objective + tolerance(full.objective)


@pytest.mark.parametrize("readings", [3, 10, 40])
def test_a_time_limit_stop_reports_a_bound_that_tightens(readings: int) -> None:
    inst = generate("time_windows", 3, 12, 0)
    data = inst.arrays(inst.horizon)
    res = solve_routes(data, time_limit=float(readings), clock=ticking())
    assert str(res.stats["stopped"]).startswith("column generation") and res.bound is not None
    later = solve_routes(data, time_limit=float(readings) * 4, clock=ticking())
    assert later.bound is not None and later.bound >= res.bound - 1e-9  # the best over more rounds
    assert max(res.bound, later.bound) <= solve_routes(data).objective + 1e-6


@pytest.mark.parametrize("method", ["colgen", "auto"])
def test_the_planning_entry_reports_the_bound_and_gap_of_a_stopped_colgen(
    method: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    inst = generate("time_windows", 3, 12, 1)
    monkeypatch.setattr(colgen_module, "solve_routes", functools.partial(solve_routes, max_labels=5))
    plan = solve(inst, method=method, seed=0)
    assert plan.method == "colgen" and plan.status is Status.FEASIBLE, (plan.method, plan.message)
    assert validate(inst, plan) == []
    assert math.isfinite(plan.bound) and plan.bound <= plan.objective
    assert math.isfinite(plan.gap) and plan.gap >= 0.0
    assert "no bound yet" not in plan.message
