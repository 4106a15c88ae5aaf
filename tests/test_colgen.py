"""Column generation with route enumeration: exact against brute force and CP-SAT.

Every plan goes through :func:`tasking.plan.validate`.  Where the objective
is a sum over robots (no estimated lateness of unscheduled tasks) the method
must prove the brute-force optimum; otherwise its bound must stay below the
optimum and a plan it calls optimal must be one.
"""

from __future__ import annotations

import math
from dataclasses import replace
from itertools import count

import numpy as np
import pytest
from hypothesis import given

from formulations.routes import MAX_TASKS, route_cost, solve_routes
from tasking.commands import Group, Prefer
from tasking.commands.application import prepare
from tasking.families import generate
from tasking.instance import Instance, Robot, Task
from tasking.plan import Status, validate
from tasking.planning.colgen import colgen_plan
from tasking.planning.lns import UnsupportedCommandError
from tasking.testing.brute_force import brute_force, is_separable
from tasking.testing.strategies import instances, property_settings, time_window_instances

PROPERTY = property_settings(40)


def check_against_brute_force(instance: Instance) -> None:
    plan = colgen_plan(instance)
    assert validate(instance, plan) == []
    best, _ = brute_force(instance)
    tol = 1e-6 * max(1.0, abs(best))
    assert plan.objective >= best - tol
    assert math.isfinite(plan.bound) and plan.bound <= best + tol
    if is_separable(instance):
        assert plan.status is Status.OPTIMAL
    if plan.status is Status.OPTIMAL:
        assert plan.objective == pytest.approx(best, rel=1e-9, abs=1e-6)


@PROPERTY
@given(instances(max_tasks=6))
def test_optimum_without_time_windows(instance: Instance) -> None:
    check_against_brute_force(instance)


@PROPERTY
@given(time_window_instances(max_tasks=5))
def test_optimum_with_windows_hard_deadlines_and_estimates(instance: Instance) -> None:
    check_against_brute_force(instance)


@pytest.mark.parametrize("seed", [0, 1])
def test_time_window_family_matches_cpsat(seed: int) -> None:
    pytest.importorskip("ortools.sat.python.cp_model")
    from tasking.planning.backends import SolveOptions
    from tasking.planning.milp import Planner

    inst = generate("time_windows", 3, 10, seed)
    ours = colgen_plan(inst)
    ref = Planner("circuit", "cpsat", SolveOptions(presolve_stats=False, mip_rel_gap=0.0)).solve(inst)
    assert ref.status is Status.OPTIMAL and ours.status is Status.OPTIMAL
    assert validate(inst, ours) == []
    assert ours.objective == pytest.approx(ref.objective, rel=1e-7, abs=1e-5)
    assert ours.bound == pytest.approx(ours.objective, rel=1e-9, abs=1e-6)
    assert ours.backend == "colgen" and ours.formulation == "routes" and "proven optimal" in ours.message


def test_hard_groups_are_refused_and_soft_commands_applied() -> None:
    inst = generate("uniform", 2, 6, 0)
    with pytest.raises(UnsupportedCommandError, match="hard commands of this kind: '#0 .*a hard group"):
        colgen_plan(inst, commands=[Group(tasks=("t1", "t2"), min_tasks=2)])
    soft = [Prefer(robots=("r1",), tasks=("t1", "t2"), factor=3.0)]
    plan = colgen_plan(inst, commands=soft)

    edited = prepare(inst, soft).instance
    assert plan.status is Status.OPTIMAL and validate(edited, plan) == []
    assert plan.objective == pytest.approx(brute_force(edited)[0], rel=1e-9, abs=1e-6)


def test_a_time_limit_stops_the_proof_with_a_valid_plan() -> None:
    inst = generate("time_windows", 3, 12, 0)
    ticks = count()

    def clock() -> float:  # a second per reading: the proof runs out of time at once
        return float(next(ticks))

    plan = colgen_plan(inst, time_limit=3, clock=clock)
    assert plan.status is Status.FEASIBLE and validate(inst, plan) == []
    assert "not proven" in plan.message
    assert math.isnan(plan.bound) or plan.bound <= plan.objective + 1e-9


def test_a_label_limit_stops_the_proof_without_losing_the_start() -> None:
    inst = generate("time_windows", 3, 12, 1)
    data = inst.arrays(inst.horizon)
    start = [[0, 1], [2], []]
    res = solve_routes(data, initial=start, max_labels=5)
    assert not res.proven and "labels" in str(res.stats["stopped"])
    assert res.objective <= sum(route_cost(data, i, r) for i, r in enumerate(start)) + 1e-9


def test_bad_inputs_are_named() -> None:
    inst = generate("uniform", 2, 4, 0)
    data = inst.arrays(inst.horizon)
    with pytest.raises(ValueError, match="time_limit"):
        colgen_plan(inst, time_limit=0)
    with pytest.raises(ValueError, match="initial has 1 routes for 2 robots"):
        solve_routes(data, initial=[[0]])
    big = Instance(
        robots=(Robot("r0", location=(0.0, 0.0)),),
        tasks=tuple(Task(f"t{j}", location=(float(j), 0.0)) for j in range(MAX_TASKS + 1)),
    )
    with pytest.raises(ValueError, match=f"at most {MAX_TASKS} tasks"):
        colgen_plan(big)


def test_route_cost_marks_infeasible_routes() -> None:
    data = generate("time_windows", 2, 5, 0).arrays(3)
    assert route_cost(data, 0, []) == 0.0
    j = int(np.flatnonzero(np.isfinite(data.t_max))[0])
    late = replace(data, hard_deadline=np.isfinite(data.t_max), t_now=float(data.t_max[j]) + 1.0)
    assert route_cost(late, 0, [j]) == math.inf
    assert route_cost(replace(late, hard_deadline=np.zeros(5, dtype=bool)), 0, [j]) < math.inf
    assert route_cost(replace(data, K=np.full_like(data.K, np.inf)), 0, [0]) == math.inf
