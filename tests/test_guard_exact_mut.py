"""`formulations.exact` on the cases its mutation run left unchecked (issue 19, preset `exact`).

Two kinds of check.  The model as documented in the module docstring (and written by
``tasking solve --write-model``): block names, shapes and axes, the bounds of the indicator
columns, which row families exist for which data, the symmetry rows (X4) of identical robots,
``time_bounds``, dominance and column fixing.  And plans against brute force on small explicit
instances where the estimated lateness of unscheduled tasks (E1)-(E4) binds: a robot whose last
task has no move to the task, a robot that is idle, a task no robot can reach, a route end whose
relaxed rows must stay slack; plus a short wait, a long precedence lag, identical robots that are
not neighbours, and the index the requirements use (route limits, slots, excluded moves).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from formulations.exact import ExactFormulation, time_bounds
from formulations.model import MilpModel, ProblemArrays
from formulations.requirements import AssignReq, ForbidReq, GroupReq, PrecedeReq, dominant_tasks
from tasking import solve as plan_solve
from tasking.instance import Instance, Robot, Task
from tasking.plan import Status, evaluate
from tasking.planning.backends import SolveOptions
from tasking.planning.milp import solve
from tasking.testing.brute_force import brute_force, reference

OPTIONS = SolveOptions(presolve_stats=False)
INF = math.inf


def explicit(
    K: list[list[list[float]]],
    E: list[list[list[float]]] | None = None,
    *,
    revenue: list[float],
    t_min: list[float] | None = None,
    t_max: list[float] | None = None,
    horizon: int = 1,
    alpha_idle: float = 0.0,
    alpha_late: float = 1.0,
    t_now: float = 0.0,
) -> Instance:
    """An instance from cost and time matrices ``[robot][configuration][task]`` (``E`` default ``K``)."""
    Ka = np.array(K, dtype=float)
    Ea = Ka if E is None else np.array(E, dtype=float)
    n, _, m = Ka.shape
    lo = t_min or [0.0] * m
    hi = t_max or [INF] * m
    return Instance(
        robots=tuple(Robot(f"r{i}") for i in range(n)),
        tasks=tuple(Task(f"t{j}", revenue=revenue[j], t_min=lo[j], t_max=hi[j]) for j in range(m)),
        costs=Ka,
        times=Ea,
        horizon=horizon,
        alpha_idle=alpha_idle,
        alpha_late=alpha_late,
        t_now=t_now,
    )


def check(inst: Instance) -> float:
    """The exact MILP's plan and objective equal the brute-force optimum; return it."""
    plan = solve(inst, formulation="exact", options=OPTIONS)
    best, routes = brute_force(inst, inst.horizon)
    assert math.isfinite(best)
    assert plan.status is Status.OPTIMAL, plan.message
    got = evaluate(inst, plan.routes, inst.horizon)
    assert got.violations == ()
    assert got.objective == pytest.approx(best, abs=1e-6), (plan.routes, routes)
    assert plan.objective == pytest.approx(best, abs=1e-5), (plan.routes, routes)
    return best


def rich() -> Instance:
    """Twins r0, r1 and a third robot; a hard deadline, a wait for ``t_min``, an unbounded task."""
    return Instance(
        robots=(
            Robot("r0", location=(0.0, 0.0)),
            Robot("r1", location=(0.0, 0.0)),
            Robot("r2", location=(5.0, 0.0)),
        ),
        tasks=(
            Task("a", revenue=10.0, location=(1.0, 0.0), t_max=2.0, hard_deadline=True),
            Task("b", revenue=10.0, location=(2.0, 0.0), t_min=6.0, t_max=9.0),
            Task("c", revenue=10.0, location=(3.0, 0.0)),
        ),
        horizon=2,
        alpha_idle=1.0,
        alpha_late=2.0,
    )


def block(model: MilpModel, name: str, rows: bool = False) -> slice:
    for b in model.row_blocks if rows else model.col_blocks:
        if b.name == name:
            return slice(b.start, b.stop)
    raise KeyError(name)


def names(model: MilpModel, rows: bool) -> list[str]:
    return [b.name for b in (model.row_blocks if rows else model.col_blocks)]


# ------------------------------------------------------------------ the model as documented


def test_the_blocks_are_named_shaped_and_labelled_as_documented() -> None:
    """Names, shapes and axes of every block; they make the names of a written model file."""
    data = rich().arrays()
    model = ExactFormulation().build(data)
    assert model.name == "exact"
    assert [(b.name, b.shape, b.axes) for b in model.col_blocks] == [
        ("f1", (3, 3), ("i", "b")),
        ("f", (1, 3, 3, 3), ("k", "i", "a", "b")),
        ("v", (3,), ("b",)),
        ("tbar", (3,), ("b",)),
        ("w", (3,), ("b",)),
        ("l", (3,), ("b",)),
        ("e", (3, 4), ("i", "c")),
        ("that", (3, 2), ("i", "d")),
        ("d", (3, 2), ("i", "d")),
        ("u", (2,), ("d",)),
    ]
    assert [(b.name, b.shape, b.axes, b.label) for b in model.row_blocks] == [
        ("(X1)", (3,), ("b",), "(X1)"),
        ("(X2)", (3,), ("i",), "(X2)"),
        ("(X3)", (1, 3, 3), ("k", "i", "a"), "(X3)"),
        ("(X4)", (1,), ("pair",), "(X4)"),
        ("(T1)", (3,), ("b",), "(T1)"),
        ("(T2)", (18,), ("arc",), "(T2)"),
        ("(W1)", (9,), ("first_arc",), "(W1)"),
        ("(W2)", (18,), ("arc",), "(W2)"),
        ("(L)", (2,), ("late_task",), "(L)"),
        ("(E1)", (3, 4), ("i", "c"), "(E1)"),
        ("(E2)", (18,), ("move",), "(E2)"),
        ("(E3a)", (2,), ("d",), "(E3a)"),
        ("(E3b)", (6,), ("i_d",), "(E3b)"),
        ("(E3c)", (6,), ("i_d",), "(E3c)"),
        ("(E4)", (6,), ("i_d",), "(E4)"),
        ("(H)", (1,), ("hard_task",), "(5.28)"),
    ]
    cols, rows = model.col_names(), model.row_names()
    assert len(cols) == model.num_cols and len(rows) == model.num_rows
    for name in ("f1_i2_b1", "f_k0_i1_a2_b0", "tbar_b2", "e_i2_c3", "that_i1_d0", "u_d1"):
        assert name in cols
    for name in ("X3_k0_i1_a2", "X4_pair0", "E1_i2_c3", "E2_move17", "E3b_i_d5", "H_hard_task0"):
        assert name in rows


def test_the_indicator_and_time_columns_have_the_documented_bounds() -> None:
    """``e`` in [0, 1], ``d``, ``u`` binary, ``that`` <= T_hi, ``tbar`` in [t_min, T_hi]; rows (E1)-(E4)."""
    data = rich().arrays()
    model = ExactFormulation().build(data)
    _, t_hi = time_bounds(data)
    lo, hi, integer = model.col_lo, model.col_hi, model.integrality
    e, that, tbar = block(model, "e"), block(model, "that"), block(model, "tbar")
    assert (lo[e] == 0).all() and (hi[e] == 1).all() and not integer[e].any()
    for name in ("d", "u"):
        s = block(model, name)
        assert (lo[s] == 0).all() and (hi[s] == 1).all() and integer[s].all(), name
    assert (lo[that] == 0).all() and (hi[that] == t_hi).all()
    np.testing.assert_array_equal(lo[tbar], data.t_min)
    np.testing.assert_array_equal(hi[tbar], np.maximum(t_hi, data.t_min))
    late, wait = block(model, "l"), block(model, "w")
    np.testing.assert_array_equal(hi[late], np.where(np.isfinite(data.t_max), INF, 0.0))
    assert (lo[late] == 0).all() and (model.c[late] == data.alpha_late).all()
    assert (lo[wait] == 0).all() and (hi[wait] == INF).all() and (model.c[wait] == data.alpha_idle).all()
    rlo, rhi = model.row_lo, model.row_hi
    e1 = block(model, "(E1)", rows=True)
    at_start = (np.arange(3 * 4) % 4 == 0).astype(float)  # e_i0 + sum_b f1_ib = 1, the others 0
    np.testing.assert_array_equal(rlo[e1], at_start)
    np.testing.assert_array_equal(rhi[e1], at_start)
    expect = {
        "(E3a)": (1.0, 1.0),
        "(E3b)": (-INF, 0.0),
        "(E3c)": (-INF, 1.0),
        "(E4)": (-t_hi, INF),
        "(X4)": (0.0, INF),
    }
    for name, (a, b) in expect.items():
        s = block(model, name, rows=True)
        assert (rlo[s] == a).all() and (rhi[s] == b).all(), name


def test_impossible_moves_are_columns_fixed_to_zero_without_cost() -> None:
    """An impossible first move or arc: upper bound 0 and cost 0; possible ones: bound 1, cost K."""
    K = [
        [[1.0, INF, 2.0], [INF, 1.0, 3.0], [1.0, INF, 2.0], [2.0, 2.0, INF]],
        [[INF, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, INF, 1.0]],
    ]
    inst = explicit(K, revenue=[5.0, 5.0, 5.0], horizon=2)
    data = inst.arrays()
    model = ExactFormulation().build(data)
    poss = data.possible
    f1, f = block(model, "f1"), block(model, "f")
    first = poss[:, 0, :]
    np.testing.assert_array_equal(model.col_hi[f1].reshape(first.shape), first.astype(float))
    np.testing.assert_array_equal(model.c[f1].reshape(first.shape), np.where(first, data.K[:, 0, :], 0.0))
    arcs = poss[:, 1:, :] & ~np.eye(3, dtype=bool)[None]
    np.testing.assert_array_equal(model.col_hi[f].reshape(arcs.shape), arcs.astype(float))
    np.testing.assert_array_equal(model.c[f].reshape(arcs.shape), np.where(arcs, data.K[:, 1:, :], 0.0))
    assert np.isfinite(model.c).all() and np.isfinite(model.A.data).all()


def x4_rows(
    robots: list[tuple[float, float]], **kw: bool
) -> tuple[MilpModel, ExactFormulation, ProblemArrays]:
    inst = Instance(
        robots=tuple(Robot(f"r{i}", location=(x, 0.0), speed=s) for i, (x, s) in enumerate(robots)),
        tasks=tuple(Task(f"t{j}", revenue=9.0, location=(float(j), 1.0)) for j in range(3)),
        horizon=2,
    )
    form = ExactFormulation(**kw)
    data = inst.arrays()
    return form.build(data), form, data


@pytest.mark.parametrize(
    ("robots", "pairs"),
    [
        ([(0.0, 1.0), (0.0, 1.0)], [(0, 1)]),  # two twins
        ([(0.0, 1.0), (0.0, 1.0), (0.0, 1.0)], [(0, 1), (1, 2)]),
        ([(3.0, 1.0), (0.0, 1.0), (0.0, 1.0)], [(1, 2)]),  # the twins are not robot 0
        ([(0.0, 1.0), (0.0, 1.0), (3.0, 1.0)], [(0, 1)]),
        ([(0.0, 1.0), (3.0, 1.0), (0.0, 1.0)], []),  # alike but not neighbours
    ],
)
def test_symmetry_rows_count_tasks_of_each_identical_pair(
    robots: list[tuple[float, float]], pairs: list[tuple[int, int]]
) -> None:
    """(X4) has one row per pair of neighbouring identical robots: tasks of i minus tasks of i + 1, >= 0."""
    model, form, data = x4_rows(robots)
    if not pairs:
        assert "(X4)" not in names(model, rows=True)
        return
    rows = block(model, "(X4)", rows=True)
    assert rows.stop - rows.start == len(pairs)
    plans = ([[0, 1], [2], []], [[], [2, 0], [1]], [[1], [], [0, 2]])
    for routes in plans:
        x = np.nan_to_num(form.encode(data, model, routes[: data.n]))
        act = model.row_activity(x)[rows]
        counts = [len(r) for r in routes[: data.n]]
        np.testing.assert_array_equal(act, [counts[a] - counts[b] for a, b in pairs])
    assert (model.row_lo[rows] == 0).all()


def test_robots_alike_in_costs_only_or_without_symmetry_breaking_get_no_symmetry_rows() -> None:
    """Same costs but other times, or the reverse, is not identical; ``symmetry_breaking=False`` adds none."""
    same = [[[1.0, 2.0], [1.0, 1.0], [2.0, 1.0]]] * 2
    other = [same[0], [[2.0, 2.0], [1.0, 1.0], [2.0, 1.0]]]
    for K, E in ((same, other), (other, same)):
        data = explicit(K, E, revenue=[5.0, 5.0], horizon=2).arrays()
        assert "(X4)" not in names(ExactFormulation().build(data), rows=True)
    twins = explicit(same, same, revenue=[5.0, 5.0], horizon=2).arrays()
    assert "(X4)" in names(ExactFormulation().build(twins), rows=True)
    assert "(X4)" not in names(ExactFormulation(symmetry_breaking=False).build(twins), rows=True)


def test_identical_robots_that_are_not_robot_zero_keep_the_optimum() -> None:
    """r0 close by, the twins r1, r2 far: the optimum gives r0 both tasks (rows tie r1 to r2 only)."""
    far = [[30.0, 30.0], [30.0, 30.0], [30.0, 30.0]]
    K = [[[1.0, 2.0], [1.0, 1.0], [1.0, 1.0]], far, far]
    assert check(explicit(K, revenue=[10.0, 10.0], horizon=2)) == pytest.approx(-18.0)


def test_robots_with_equal_costs_but_other_times_are_not_tied() -> None:
    """Same costs, r1 ten times faster: both tasks on r1 meet the deadlines; tasks of r0 >= r1's would not."""
    K = [[[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]] * 2
    E = [[[10.0, 10.0], [10.0, 10.0], [10.0, 10.0]], [[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]]
    inst = explicit(K, E, revenue=[20.0, 20.0], t_max=[3.0, 3.0], horizon=2, alpha_late=10.0)
    assert check(inst) == pytest.approx(-38.0)


def test_time_bounds_follow_the_documented_formula() -> None:
    """T_ub = t0 + p eta_max, with a precedence t0 + min(m, n p) max(eta_max, lag); T_hi = T_ub + eta_max."""
    K = [[[1.0, 2.0, 4.0], [1.0, 1.0, 3.0], [1.0, 1.0, 1.0], [2.0, 2.0, 1.0]]]
    data = explicit(K, revenue=[1.0] * 3, t_min=[0.0, 2.5, 0.0], horizon=2, t_now=1.0).arrays()
    assert time_bounds(data) == (2.5 + 2 * 4.0, 2.5 + 3 * 4.0)
    chain = [PrecedeReq("p", before=0, after=1, lag=6.0)]  # chain of min(3, 1 * 2) = 2 links of 6
    assert time_bounds(data, chain) == (2.5 + 2 * 6.0, 2.5 + 2 * 6.0 + 4.0)
    three = explicit([K[0], K[0]], revenue=[1.0] * 3, horizon=2).arrays()  # min(3, 2 * 2) = 3 links
    assert time_bounds(three, chain) == (3 * 6.0, 3 * 6.0 + 4.0)


def test_time_bounds_without_moves_or_tasks() -> None:
    """No possible move: eta_max = 0 and both bounds are t0; no task: both are t_now."""
    none = explicit([[[INF, INF], [INF, INF], [INF, INF]]], revenue=[1.0, 1.0], t_min=[0.0, 4.0], t_now=1.0)
    assert time_bounds(none.arrays()) == (4.0, 4.0)
    empty = Instance(robots=(Robot("r0", location=(0.0, 0.0)),), tasks=(), t_now=2.0)
    assert time_bounds(empty.arrays()) == (2.0, 2.0)


def test_an_instance_without_tasks_or_without_possible_moves_plans_nothing() -> None:
    """Zero tasks: an empty plan; every move impossible but a deadline: nothing scheduled, nothing charged."""
    empty = Instance(robots=(Robot("r0", location=(0.0, 0.0)),), tasks=(), alpha_idle=1.0)
    plan = solve(empty, formulation="exact", options=OPTIONS)
    assert plan.status is Status.OPTIMAL and plan.routes == {"r0": ()}
    none = explicit(
        [[[INF, INF], [INF, INF], [INF, INF]]], revenue=[5.0, 5.0], t_max=[1.0, INF], alpha_idle=1.0
    )
    plan = solve(none, formulation="exact", options=OPTIONS)
    assert plan.status is Status.OPTIMAL and plan.routes == {"r0": ()}
    assert plan.objective == pytest.approx(0.0)


def test_a_route_time_limit_without_tasks_plans_nothing() -> None:
    """The limit makes the model carry completion times, of no task: the index's time bound is 0."""
    from tasking.constraints import RouteLimit

    empty = Instance(robots=(Robot("r0", location=(0.0, 0.0)),), tasks=())
    plan = plan_solve(empty, commands=[RouteLimit(max_time=5.0)], method="exact/highs")
    assert plan.status is Status.OPTIMAL and plan.routes == {"r0": ()}


@pytest.mark.parametrize(
    ("kw", "present"),
    [
        ({}, set()),  # no finite t_max, no wait: no timing at all
        ({"t_max": [3.0, INF], "alpha_late": 0.0}, set()),  # a deadline that costs nothing
        ({"t_max": [3.0, INF]}, {"tbar", "l", "e"}),
        ({"t_min": [1.0, 2.0], "alpha_idle": 1.0}, set()),  # t_min equal to the earliest arrival
        ({"t_min": [1.0, 2.5], "alpha_idle": 1.0}, {"tbar", "w"}),  # task 1 may wait 0.5
        ({"t_min": [1.0, 2.5], "alpha_idle": 0.0}, set()),  # a wait that costs nothing
        ({"t_min": [0.5, 1.5], "alpha_idle": 1.0}, set()),  # t_min before the earliest arrival
        ({"t_min": [0.0, 1.5], "alpha_idle": 1.0, "t_now": 1.0}, set()),  # earliest = t_now + cheapest
    ],
)
def test_timing_columns_exist_only_when_the_data_make_them_matter(
    kw: dict[str, Any], present: set[str]
) -> None:
    """tbar/w/l/e only for a charged deadline or wait (earliest arrival: t_now + cheapest move in)."""
    K = [[[1.0, 2.0], [5.0, 4.0], [3.0, 5.0]], [[3.0, 3.0], [5.0, 2.0], [5.0, 5.0]]]
    model = ExactFormulation().build(explicit(K, revenue=[5.0, 5.0], horizon=2, **kw).arrays())
    assert {"tbar", "w", "l", "e"} & set(names(model, rows=False)) == present


def test_a_precedence_adds_waits_only_when_idle_time_costs() -> None:
    K = [[[1.0, 2.0], [5.0, 4.0], [3.0, 5.0]]]
    prec = [PrecedeReq("p", before=0, after=1, lag=1.0)]
    for alpha, present in ((0.0, set()), (1.0, {"w"})):
        data = explicit(K, revenue=[5.0, 5.0], horizon=2, alpha_idle=alpha).arrays()
        model = ExactFormulation().build(data, prec)
        assert {"w"} & set(names(model, rows=False)) == present
    model = ExactFormulation().build(explicit(K, revenue=[5.0, 5.0], horizon=2, alpha_idle=1.0).arrays())
    assert "w" not in names(model, rows=False)  # no wait without the precedence


def test_dominant_tasks_are_fixed_as_scheduled() -> None:
    """``dominance``: v >= 1 exactly for the dominant tasks (with a self-move that is impossible)."""
    K = [[[1.0, 1.0], [INF, 1.0], [1.0, INF]], [[1.0, 1.0], [INF, 1.0], [1.0, INF]]]
    data = explicit(K, revenue=[5.0, 5.0], horizon=1).arrays()
    fix = dominant_tasks(data)
    assert fix.all()
    model = ExactFormulation().build(data)
    np.testing.assert_array_equal(model.col_lo[block(model, "v")], fix.astype(float))
    off = ExactFormulation(dominance=False).build(data)
    assert (off.col_lo[block(off, "v")] == 0).all()


def test_extend_undoes_dominance_and_names_missing_completion_times() -> None:
    """A command appended to a built model frees the tasks it touches; a deadline needs tbar."""
    K = [[[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]]
    data = explicit(K, revenue=[5.0, 5.0], horizon=2).arrays()
    form = ExactFormulation()
    model = form.build(data)
    assert (model.col_lo[block(model, "v")] == 1).all()
    forbid = ForbidReq("no", robots=np.array([0]), tasks=np.array([1]))
    later = form.extend(data, model, [forbid])
    np.testing.assert_array_equal(later.col_lo[block(later, "v")], [1.0, 0.0])
    with pytest.raises(ValueError, match="no completion times"):
        form.extend(data, model, [AssignReq("late", task=0, robots=(0,), deadline=3.0)])


def test_fix_columns_fixes_forbidden_visits_only_when_asked() -> None:
    K = [[[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]], [[2.0, 2.0], [2.0, 2.0], [2.0, 2.0]]]
    data = explicit(K, revenue=[5.0, 5.0], horizon=2).arrays()
    forbid = ForbidReq("no", robots=np.array([0]), tasks=np.array([1]))
    on = ExactFormulation().build(data, [forbid])
    off = ExactFormulation(fix_columns=False).build(data, [forbid])
    f1_on, f1_off = on.col_hi[block(on, "f1")].reshape(2, 2), off.col_hi[block(off, "f1")].reshape(2, 2)
    np.testing.assert_array_equal(f1_on, [[1.0, 0.0], [1.0, 1.0]])
    np.testing.assert_array_equal(f1_off, np.ones((2, 2)))
    f_on = on.col_hi[block(on, "f")].reshape(1, 2, 2, 2)
    assert f_on[0, 0, 0, 1] == 0.0 and off.col_hi[block(off, "f")].reshape(1, 2, 2, 2)[0, 0, 0, 1] == 1.0
    assign = AssignReq("mine", task=0, robots=(1,))
    on = ExactFormulation(dominance=False).build(data, [assign])
    off = ExactFormulation(dominance=False, fix_columns=False).build(data, [assign])
    np.testing.assert_array_equal(on.col_lo[block(on, "v")], [1.0, 0.0])  # the assigned task is scheduled
    np.testing.assert_array_equal(off.col_lo[block(off, "v")], [0.0, 0.0])
    np.testing.assert_array_equal(on.col_hi[block(on, "f1")].reshape(2, 2), [[0.0, 1.0], [1.0, 1.0]])


def test_symmetric_requirements_keep_the_symmetry_rows() -> None:
    """An assignment to every robot or a group treats twins alike: (X4) keeps its lower bound 0."""
    model, form, data = x4_rows([(0.0, 1.0), (0.0, 1.0)])
    for req in (AssignReq("all", task=0, robots=(0, 1)), GroupReq("g", tasks=(0, 1))):
        ext = form.build(data, [req])
        assert (ext.row_lo[block(ext, "(X4)", rows=True)] == 0).all(), req
    one = form.build(data, [AssignReq("one", task=0, robots=(1,))])
    assert (one.row_lo[block(one, "(X4)", rows=True)] == -INF).all()


def test_an_empty_group_builds() -> None:
    """A group of no tasks (at least 0 of them) has rows without terms."""
    K = [[[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]]
    data = explicit(K, revenue=[5.0, 5.0], horizon=2).arrays()
    model = ExactFormulation().build(data, [GroupReq("g", tasks=(), min_tasks=0)])
    assert "(5.32)" in names(model, rows=True)


def test_encode_fills_the_later_robots_after_an_empty_route() -> None:
    """Robot 0 empty, robot 1 does 2 then 1: its first-task and arc columns, in layer 0."""
    K = [[[1.0, 1.0, 1.0]] * 4] * 2
    data = explicit(K, revenue=[5.0] * 3, horizon=3).arrays()
    form = ExactFormulation()
    model = form.build(data)
    routes = [[], [2, 1, 0]]
    x = form.encode(data, model, routes)
    f1 = np.zeros((2, 3))
    f = np.zeros((2, 2, 3, 3))
    f1[1, 2] = 1.0
    f[0, 1, 2, 1] = f[1, 1, 1, 0] = 1.0
    np.testing.assert_array_equal(model.block_values(x, "f1").reshape(f1.shape), f1)
    np.testing.assert_array_equal(model.block_values(x, "f").reshape(f.shape), f)
    np.testing.assert_array_equal(model.block_values(x, "v"), [1.0, 1.0, 1.0])
    assert form.decode(data, model, x) == routes


# ------------------------------------------------------------- estimates that bind, vs brute force


def test_a_robot_whose_last_task_cannot_reach_the_task_is_not_counted() -> None:
    """r0 does t0 and has no move on to t1; idle r1 reaches t1 at 6 (t_max 2): estimated lateness 4.

    r0's start (0.5 away) and the end after the unscheduled t2 (0.1 away) are not where its route
    ends, so neither may be used; r1's empty route ends at its start, which must count.
    """
    K = [
        [[1.0, 20.0, 50.0], [INF, INF, INF], [1.0, INF, 1.0], [1.0, 1.0, INF]],
        [[INF, 2.0, 50.0], [INF, INF, INF], [INF, INF, 1.0], [INF, INF, INF]],
    ]
    E = [
        [[1.0, 0.5, 1.0], [INF, INF, INF], [1.0, INF, 1.0], [1.0, 0.1, INF]],
        [[INF, 6.0, 1.0], [INF, INF, INF], [INF, INF, 1.0], [INF, INF, INF]],
    ]
    inst = explicit(K, E, revenue=[10.0, 1.0, 1.0], t_max=[INF, 2.0, INF])
    assert check(inst) == pytest.approx(-9.0 + 4.0)


def test_the_estimate_appends_to_the_last_task_of_the_route() -> None:
    """One robot does t1 (done at 5) and leaves t0 out: estimate 5 + 1 (t_max 2), not from another task."""
    K = [[[30.0, 1.0, 30.0], [30.0, 30.0, 30.0], [30.0, 30.0, 30.0], [30.0, 30.0, 30.0]]]
    E = [[[1.0, 5.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]]
    inst = explicit(K, E, revenue=[1.0, 10.0, 1.0], t_max=[2.0, INF, INF])
    assert check(inst) == pytest.approx(-9.0 + 4.0)


def test_the_rows_of_route_ends_not_taken_stay_slack() -> None:
    """Idle r1 reaches t1 at 0.1 (t_max 1), no lateness; its unused end after t0 (done at 5) is 5 away."""
    K = [[[1.0, 20.0], [1.0, 20.0], [1.0, 1.0]], [[30.0, 20.0], [1.0, 1.0], [1.0, 1.0]]]
    E = [[[5.0, 5.0], [1.0, 5.0], [1.0, 1.0]], [[5.0, 0.1], [1.0, 5.0], [1.0, 1.0]]]
    inst = explicit(K, E, revenue=[10.0, 1.0], t_max=[INF, 1.0])
    assert check(inst) == pytest.approx(-9.0)


def test_a_task_no_robot_can_reach_is_left_out_uncharged() -> None:
    """t1 has a deadline but no possible move leads to it: no estimate, the rest is planned."""
    K = [[[1.0, INF], [1.0, INF], [1.0, INF]], [[2.0, INF], [1.0, INF], [1.0, INF]]]
    inst = explicit(K, revenue=[5.0, 5.0], t_max=[INF, 1.0], horizon=2)
    assert check(inst) == pytest.approx(-4.0)


def test_an_unused_arc_into_a_task_done_early_stays_slack() -> None:
    """r0 does t0, t1 (done at 10); r1 does t2 at 1 (t_max 2). r0's unused arc t1 -> t2 must not delay t2."""
    far = [50.0, 50.0, 50.0]
    K = [
        [[1.0, 50.0, 50.0], [50.0, 1.0, 50.0], [50.0, 50.0, 50.0], far],
        [[50.0, 50.0, 1.0], far, far, far],
    ]
    E = [
        [[5.0, 5.0, 5.0], [5.0, 5.0, 5.0], [5.0, 5.0, 5.0], [5.0, 5.0, 5.0]],
        [[5.0, 5.0, 1.0], [5.0, 5.0, 5.0], [5.0, 5.0, 5.0], [5.0, 5.0, 5.0]],
    ]
    inst = explicit(K, E, revenue=[10.0, 10.0, 10.0], t_max=[INF, INF, 2.0], horizon=2, alpha_late=10.0)
    assert check(inst) == pytest.approx(-27.0)


def test_a_wait_is_charged_only_on_the_first_move_taken() -> None:
    """t0 (t_min 3): r0 would arrive at 1 and wait, r1 arrives at 3; r0 cannot repeat t0 (no self-move)."""
    K = [[[1.0, 9.0], [INF, 9.0], [9.0, INF]], [[1.0, 9.0], [9.0, 9.0], [9.0, INF]]]
    E = [[[1.0, 1.0], [INF, 1.0], [1.0, INF]], [[3.0, 1.0], [1.0, 1.0], [1.0, INF]]]
    inst = explicit(K, E, revenue=[10.0, 1.0], t_min=[3.0, 0.0], horizon=2, alpha_idle=1.0)
    assert check(inst) == pytest.approx(-9.0)


@pytest.mark.parametrize("seed", range(8))
def test_sparse_moves_with_deadlines_match_brute_force(seed: int) -> None:
    """Random matrices with a third of the moves impossible, every task with a deadline."""
    rng = np.random.default_rng(700 + seed)
    n, m = 2, 3
    K = rng.uniform(0.5, 6.0, (n, m + 1, m))
    E = rng.uniform(0.5, 5.0, (n, m + 1, m))
    K[rng.random(K.shape) < 0.33] = INF
    E[np.isinf(K)] = INF
    inst = Instance(
        robots=(Robot("r0"), Robot("r1")),
        tasks=tuple(
            Task(f"t{j}", revenue=float(rng.integers(2, 12)), t_max=float(rng.uniform(1.0, 5.0)))
            for j in range(m)
        ),
        costs=K,
        times=E,
        horizon=int(rng.integers(1, 3)),
        alpha_late=float(rng.choice([1.0, 4.0])),
        alpha_idle=float(rng.choice([0.0, 1.0])),
        t_now=float(rng.choice([0.0, 0.5])),
    )
    check(inst)


def test_a_short_wait_is_charged() -> None:
    """t_min 1.5, arrival 1: the wait of 0.5 costs 15, more than the task earns; it is left out."""
    inst = explicit([[[1.0], [1.0]]], revenue=[10.0], t_min=[1.5], alpha_idle=30.0)
    assert check(inst) == pytest.approx(0.0)
    cheap = explicit([[[1.0], [1.0]]], revenue=[10.0], t_min=[1.5], alpha_idle=2.0)
    assert check(cheap) == pytest.approx(1.0 + 1.0 - 10.0)


def test_a_precedence_lag_longer_than_the_routes_is_met() -> None:
    """t1 must complete 10 after t0 (each 1 away): t1 waits and completes at 11, beyond p * eta_max."""
    from tasking.constraints import Precede

    inst = explicit([[[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]] * 2, revenue=[10.0, 100.0], alpha_idle=0.5)
    cmds = [Precede(before="t0", after="t1", lag=10.0)]
    ref = reference(inst, commands=cmds)
    plan = plan_solve(inst, commands=cmds, method="exact/highs")
    assert plan.status is Status.OPTIMAL, plan.message
    assert set(plan.routes["r0"]) | set(plan.routes["r1"]) == {"t0", "t1"}
    assert plan.objective == pytest.approx(ref.value, abs=1e-5)


# ------------------------------------------------------------------ the index the requirements use


@pytest.mark.parametrize("horizon", [1, 3])
def test_route_cost_limits_count_the_moves_of_every_layer(horizon: int) -> None:
    """A travel budget per robot (R1) over first moves and later arcs, for p = 1 (no arcs) and p = 3."""
    from tasking.constraints import RouteLimit

    K = [
        [[1.0, 2.0, 3.0], [INF, 1.0, 2.5], [1.5, INF, 1.0], [0.5, 1.0, INF]],
        [[2.0, 1.0, INF], [INF, 2.0, 1.0], [1.0, INF, 2.0], [2.0, 0.5, INF]],
    ]
    inst = explicit(K, revenue=[4.0, 4.0, 4.0], horizon=horizon)
    for budget in (1.5, 2.5, 3.5):
        cmds = [
            RouteLimit(robots=("r0",), max_cost=budget),
            RouteLimit(robots=("r1",), max_cost=budget - 0.5),
        ]
        ref = reference(inst, commands=cmds)
        plan = plan_solve(inst, commands=cmds, method="exact/highs")
        assert plan.status is Status.OPTIMAL, plan.message
        assert plan.objective == pytest.approx(ref.value, abs=1e-6), (budget, plan.routes, ref.routes)


def test_an_assignment_within_the_first_two_slots_allows_the_second() -> None:
    """t1 within r0's first 2 slots of 3: the cheap route t0, t1 is allowed."""
    from tasking.commands import Assign

    K = [[[1.0, 9.0, 9.0], [9.0, 1.0, 9.0], [9.0, 9.0, 1.0], [9.0, 9.0, 9.0]]]
    inst = explicit(K, revenue=[10.0, 10.0, 10.0], horizon=3)
    cmds = [Assign(task="t1", robot="r0", within_first=2)]
    ref = reference(inst, commands=cmds)
    plan = plan_solve(inst, commands=cmds, method="exact/highs")
    assert plan.routes["r0"][:2] == ("t0", "t1")
    assert plan.objective == pytest.approx(ref.value, abs=1e-6)


def test_excluded_moves_of_several_pairs_and_layers() -> None:
    """Two excluded moves over three layers for both robots: the brute-force optimum."""
    from tasking.commands import ExcludeSequence

    K = [
        [[1.0, 2.0, 3.0], [2.0, 1.0, 1.0], [1.0, 2.0, 1.0], [1.0, 1.0, 2.0]],
        [[3.0, 2.0, 1.0], [1.0, 2.0, 1.0], [2.0, 2.0, 1.0], [1.0, 1.0, 3.0]],
    ]
    inst = explicit(K, revenue=[4.0, 4.0, 4.0], horizon=3)
    cmds = [ExcludeSequence(pairs=(("t0", "t1"), ("t2", "t0")))]
    ref = reference(inst, commands=cmds)
    plan = plan_solve(inst, commands=cmds, method="exact/highs")
    assert plan.status is Status.OPTIMAL, plan.message
    assert plan.objective == pytest.approx(ref.value, abs=1e-6)
    for route in plan.routes.values():
        assert ("t0", "t1") not in zip(route, route[1:], strict=False) and ("t2", "t0") not in zip(
            route, route[1:], strict=False
        )
