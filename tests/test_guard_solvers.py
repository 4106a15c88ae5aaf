"""Stronger checks than the conditional ones in test_backends / test_colgen (issue 19).

- An integer-only conflict: SCIP (documented: IIS also for integer-only conflicts) must return it;
  HiGHS (documented: LP conflicts) may return none, but any rows it returns are a real conflict.
- Column generation: on instances without estimated lateness the status must be ``optimal`` and
  the objective the brute-force optimum (not only "if optimal, then equal"); a proof cut short
  after column generation must carry a finite bound (never NaN) below the objective.
"""

from __future__ import annotations

import math
from itertools import count

import pytest
from test_guard_commands import brute

from formulations.model import MilpModel, ModelBuilder
from tasking.families import generate
from tasking.plan import Status, validate
from tasking.planning.backends import SolveOptions, available_backends, get_backend
from tasking.planning.colgen import colgen_plan


def integer_infeasible() -> MilpModel:
    """2 x0 + 2 x1 = 1 with binaries (row 0): the LP is feasible, no integer point is; row 1 is loose."""
    mb = ModelBuilder("integer_infeasible")
    x = mb.add_cols("x", (2,), ("j",), ub=1.0, cost=1.0, integer=True)
    mb.add_rows("odd", (1,), ("k",), [(0, x, 2.0)], lo=1.0, hi=1.0)
    mb.add_rows("loose", (1,), ("k",), [(0, x, 1.0)], hi=2.0)
    return mb.build()


@pytest.mark.parametrize("name", ["highs", "scip"])
def test_integer_only_conflict(name):
    if name not in available_backends():
        pytest.skip(f"{name} not installed")
    res = get_backend(name).solve(integer_infeasible(), SolveOptions(time_limit=30))
    assert res.status is Status.INFEASIBLE
    if name == "scip":
        assert res.iis_rows == (0,)  # exactly the odd row: the loose one is in no conflict
    else:
        assert res.iis_rows in ((), (0,))


@pytest.mark.parametrize("seed", range(3))
def test_colgen_proves_the_brute_force_optimum_without_estimates(seed):
    inst = generate("uniform", 2, 5, seed)  # no t_max: the objective is a sum over robots
    assert all(math.isinf(t.t_max) for t in inst.tasks)
    plan = colgen_plan(inst)
    best, _ = brute(inst)
    assert plan.status is Status.OPTIMAL and validate(inst, plan) == []
    assert plan.objective == pytest.approx(best, rel=1e-9, abs=1e-6)
    assert plan.bound == pytest.approx(best, rel=1e-9, abs=1e-6)


def test_colgen_cut_short_after_column_generation_has_a_finite_bound():
    inst = generate("time_windows", 3, 12, 0)
    seen = set()
    # a fake clock, one second per reading: reproducible limits. Since the Lagrangian bound (issue 15)
    # every stop after the first restricted-master LP has a bound, even at a limit of one reading;
    # 2000 readings reach the proof
    for limit in (1, 100, 325, 2000):
        ticks = count()
        plan = colgen_plan(inst, time_limit=limit, clock=lambda t=ticks: float(next(t)))
        assert validate(inst, plan) == []
        if plan.status is Status.OPTIMAL:
            seen.add("optimal")
            assert plan.bound == pytest.approx(plan.objective, rel=1e-9, abs=1e-6)
        else:
            seen.add("bound")
            assert plan.status is Status.FEASIBLE and "no bound yet" not in plan.message
            assert math.isfinite(plan.bound) and plan.bound <= plan.objective + 1e-9, plan.message
            assert "Lagrangian bound" in plan.message  # column generation was cut short each time
    assert seen == {"optimal", "bound"}
