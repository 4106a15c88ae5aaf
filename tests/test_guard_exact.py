"""The exact MILP against brute force on small timed instances, fast (issue 19, mutation preset `exact`).

`test_exact_vs_brute_force.py` checks the same on random instances, but takes minutes, too long for
mutation testing; here a fixed set of seeded instances covers each part of the model that only some
data build: soft deadlines with the estimated lateness of unscheduled tasks (E1)-(E4), waits for
``t_min`` (W), hard deadlines (H), identical robots (symmetry rows X4) and explicit cost matrices.
The optimum of `formulations.exact` (HiGHS, core) must equal the brute-force optimum of the
library objective (`tasking.plan.evaluate`), and its plan must validate.
"""

from __future__ import annotations

import numpy as np
import pytest

from tasking.instance import Instance, Robot, Task
from tasking.plan import Status, evaluate, validate
from tasking.planning.backends import SolveOptions
from tasking.planning.milp import solve
from tasking.testing.brute_force import brute_force

OPTIONS = SolveOptions(presolve_stats=False)


def timed(seed: int, *, twins: bool = False, hard: bool = False, n: int = 2, m: int = 4) -> Instance:
    """Random robots and tasks with time windows; ``twins``: robots alike; ``hard``: hard deadlines."""
    rng = np.random.default_rng(seed)
    loc = tuple(rng.uniform(0, 6, 2))
    robots = tuple(
        Robot(
            f"r{i}",
            location=loc if twins else tuple(rng.uniform(0, 6, 2)),
            speed=1.0 if twins else float(rng.uniform(0.8, 2.0)),
        )
        for i in range(n)
    )
    tasks = []
    for j in range(m):
        t_min = float(rng.choice([0.0, rng.uniform(2, 8)]))
        t_max = float(rng.choice([np.inf, t_min + rng.uniform(1, 6)]))
        tasks.append(
            Task(
                f"t{j}",
                revenue=float(rng.integers(5, 30)),
                location=tuple(rng.uniform(0, 6, 2)),
                service_time=float(rng.uniform(0, 1)),
                t_min=t_min,
                t_max=t_max,
                hard_deadline=hard and bool(np.isfinite(t_max)) and bool(rng.random() < 0.5),
            )
        )
    return Instance(
        robots=robots,
        tasks=tuple(tasks),
        horizon=2,
        alpha_idle=float(rng.choice([0.0, 0.5, 2.0])),
        alpha_late=float(rng.choice([1.0, 10.0])),
        t_now=float(rng.choice([0.0, 1.5])),
    )


def check(inst: Instance) -> None:
    plan = solve(inst, formulation="exact", options=OPTIONS)
    best, routes = brute_force(inst, inst.horizon)
    if not np.isfinite(best):
        assert plan.status is Status.INFEASIBLE, plan.message
        return
    assert plan.status is Status.OPTIMAL, plan.message
    assert validate(inst, plan) == []
    got = evaluate(inst, plan.routes, inst.horizon)
    assert got.objective == pytest.approx(best, rel=1e-6, abs=1e-6), (plan.routes, routes)
    assert plan.objective == pytest.approx(best, rel=1e-6, abs=1e-5), (plan.routes, routes)


@pytest.mark.parametrize("seed", range(10))
def test_soft_windows_and_waits_match_brute_force(seed: int) -> None:
    check(timed(seed))


@pytest.mark.parametrize("seed", range(6))
def test_hard_deadlines_match_brute_force(seed: int) -> None:
    check(timed(100 + seed, hard=True))


@pytest.mark.parametrize("seed", range(6))
def test_identical_robots_match_brute_force(seed: int) -> None:
    check(timed(200 + seed, twins=True, n=3, m=4))


@pytest.mark.parametrize("seed", range(4))
def test_explicit_costs_match_brute_force(seed: int) -> None:
    """Costs and times given as matrices (costs not the travel times); an impossible move here and there."""
    base = timed(300 + seed)
    rng = np.random.default_rng(seed)
    n, m = base.n, base.m
    K = rng.uniform(0.5, 5.0, (n, m + 1, m))
    E = rng.uniform(0.5, 4.0, (n, m + 1, m))
    K[0, 0, rng.integers(m)] = np.inf
    E[np.isinf(K)] = np.inf
    check(Instance(robots=base.robots, tasks=base.tasks, costs=K, times=E, horizon=2, alpha_idle=1.0))


@pytest.mark.parametrize("seed", range(3))
def test_an_asymmetric_command_frees_the_symmetry_rows(seed: int) -> None:
    """Identical robots, r0 forbidden every task: (X4) (r0 has at least r1's tasks) must go."""
    from tasking import solve as plan_solve
    from tasking.commands import Forbid

    inst = timed(400 + seed, twins=True, n=3, m=3)
    cmd = Forbid(robots=("r0",), tasks=tuple(t.id for t in inst.tasks))
    plan = plan_solve(inst, commands=[cmd], method="exact/highs")
    assert plan.method == "exact/highs" and plan.status is Status.OPTIMAL, plan.message
    assert plan.routes["r0"] == ()
    rest = Instance(
        robots=inst.robots[1:],
        tasks=inst.tasks,
        horizon=inst.horizon,
        alpha_idle=inst.alpha_idle,
        alpha_late=inst.alpha_late,
        t_now=inst.t_now,
    )
    best, _ = brute_force(rest, rest.horizon)
    assert plan.objective == pytest.approx(best, rel=1e-6, abs=1e-5)
    assert best > brute_force(inst, inst.horizon)[0] - 1e-9  # r0 would help: the rows matter


def test_encode_sets_exactly_the_route_columns() -> None:
    """``encode`` (the MIP start): f1, f and v of the routes at 1, other integer columns 0, the rest NaN."""
    from formulations.exact import ExactFormulation

    inst = timed(500, n=2, m=4)
    data = inst.arrays()
    form = ExactFormulation()
    model = form.build(data)
    routes = [[2, 0], [3]]
    x = form.encode(data, model, routes)
    n, m, p = data.n, data.m, data.horizon
    f1 = np.zeros((n, m))
    f = np.zeros((p - 1, n, m, m))
    v = np.zeros(m)
    f1[0, 2] = f1[1, 3] = 1.0
    f[0, 0, 2, 0] = 1.0
    v[[0, 2, 3]] = 1.0
    np.testing.assert_array_equal(model.block_values(x, "f1").reshape(f1.shape), f1)
    np.testing.assert_array_equal(model.block_values(x, "f").reshape(f.shape), f)
    np.testing.assert_array_equal(model.block_values(x, "v").reshape(v.shape), v)
    rest = np.ones(model.num_cols, dtype=bool)
    for name in ("f1", "f", "v"):
        blk = model.col_block(name)
        rest[blk.start : blk.stop] = False
    integer = np.zeros(model.num_cols, dtype=bool)
    integer[model.integrality] = True
    assert (x[rest & integer] == 0.0).all() and np.isnan(x[rest & ~integer]).all()
    assert (rest & ~integer).any()  # continuous columns are there
    assert form.decode(data, model, x) == routes


@pytest.mark.parametrize("seed", range(3))
def test_an_assignment_to_one_of_identical_robots_frees_the_symmetry_rows(seed: int) -> None:
    """Three twins, a task assigned to the last one: (X4) (earlier twins have no fewer tasks) must go."""
    from tasking import solve as plan_solve
    from tasking.commands import Assign
    from tasking.plan import evaluate as score

    inst = timed(600 + seed, twins=True, n=3, m=3)
    cmd = Assign(task="t0", robot="r2")
    plan = plan_solve(inst, commands=[cmd], method="exact/highs")
    assert plan.method == "exact/highs" and plan.status is Status.OPTIMAL, plan.message
    assert "t0" in plan.routes["r2"]
    # brute force over the plans that give t0 to r2 (every plan of at most p tasks a robot)
    import itertools

    rids, tids = [r.id for r in inst.robots], [t.id for t in inst.tasks]
    best = np.inf
    for owner in itertools.product([None, *rids], repeat=len(tids)):
        if owner[0] != "r2":
            continue
        mine = {r: [t for t, o in zip(tids, owner, strict=True) if o == r] for r in rids}
        if any(len(ts) > inst.horizon for ts in mine.values()):
            continue
        for orders in itertools.product(*(itertools.permutations(mine[r]) for r in rids)):
            ev = score(inst, dict(zip(rids, orders, strict=True)))
            if not ev.violations:
                best = min(best, ev.objective)
    assert plan.objective == pytest.approx(best, rel=1e-6, abs=1e-5)
