"""CP-SAT on the circuit formulation: same optimum as the exact MILP, and the backend interface.

The reference is :class:`formulations.exact.ExactFormulation` solved by HiGHS;
objectives are compared as :func:`tasking.plan.evaluate` recomputes them from
the routes.  Data are integers, so the circuit model's scaling is exact and
the optima must agree to rounding.  The reference turns its symmetry breaking
(X4) off when there are requirements: (X4) orders identical robots by task
count, which a robot-specific command can contradict.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from formulations.circuit import CircuitFormulation, CircuitModel, route_objective
from formulations.exact import ExactFormulation
from formulations.model import ProblemArrays
from formulations.requirements import AssignReq, ExcludeReq, ForbidReq, GroupReq, Requirement
from tasking.instance import Instance, Robot, Task
from tasking.io import load_instance
from tasking.plan import Status, evaluate
from tasking.planning.backends.base import Incumbent, SolveOptions, SolverResult
from tasking.planning.backends.cpsat import CpSatBackend, to_cp_model
from tasking.planning.backends.highs import HighsBackend
from tasking.testing.strategies import instances, property_settings, time_window_instances

pytest.importorskip("ortools.sat.python.cp_model")

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]
OPTS = SolveOptions(presolve_stats=False, mip_rel_gap=0.0)
PROPERTY = property_settings(25)
Routes = list[list[int]]


def approx(x: float) -> object:
    return pytest.approx(x, rel=1e-9, abs=1e-6)


def named(instance: Instance, routes: Routes) -> dict[str, tuple[str, ...]]:
    return {r.id: tuple(instance.tasks[j].id for j in routes[i]) for i, r in enumerate(instance.robots)}


def solve_exact(data: ProblemArrays, reqs: Sequence[Requirement] = ()) -> tuple[SolverResult, Routes | None]:
    form = ExactFormulation(symmetry_breaking=not reqs)
    model = form.build(data, reqs)
    res = HighsBackend().solve(model, OPTS)
    return res, form.decode(data, model, res.x) if res.status.has_plan and res.x is not None else None


def solve_circuit(
    data: ProblemArrays, reqs: Sequence[Requirement] = (), options: SolveOptions = OPTS, **kw: object
) -> tuple[SolverResult, Routes | None, CircuitModel]:
    form = CircuitFormulation()
    model = form.build(data, reqs)
    res = CpSatBackend().solve(model, options, **kw)  # type: ignore[arg-type]
    routes = form.decode(data, model, res.x) if res.status.has_plan and res.x is not None else None
    return res, routes, model


def proto_nnz(proto: object) -> int:
    total = 0
    for c in proto.constraints:  # type: ignore[attr-defined]
        total += len(c.enforcement_literal)
        # test has_* first: reading another oneof member would create it
        if c.has_linear():
            total += len(c.linear.vars)
        elif c.has_circuit():
            total += len(c.circuit.literals)
        elif c.has_lin_max():
            total += len(c.lin_max.target.vars) + sum(len(e.vars) for e in c.lin_max.exprs)
        else:  # pragma: no cover - a constraint kind the formulation does not count
            raise AssertionError("unexpected constraint kind")
    return total


def satisfied(instance: Instance, routes: Routes, reqs: Sequence[Requirement], p: int) -> list[str]:
    """Which requirements the routes break (independent of both models)."""
    ev = evaluate(instance, named(instance, routes), p)
    where = {j: (i, k) for i, r in enumerate(routes) for k, j in enumerate(r)}
    out = []
    for q in reqs:
        if isinstance(q, AssignReq):
            i, k = where.get(q.task, (-1, -1))
            ok = i in q.robots and (q.within_first is None or k < max(1, q.within_first))
            if q.deadline is not None:
                ok = ok and ev.completion_times[instance.tasks[q.task].id] <= q.deadline + 1e-9
        elif isinstance(q, ForbidReq):
            ok = all(where.get(int(j), (-1,))[0] != int(i) for i, j in zip(q.robots, q.tasks, strict=True))
        elif isinstance(q, GroupReq):
            ok = any(sum(j in r for j in q.tasks) >= q.min_tasks for r in routes)
        elif isinstance(q, ExcludeReq):
            pairs = {(i, a, b) for i, r in enumerate(routes) for a, b in zip(r[:-1], r[1:], strict=True)}
            ok = not any(
                (int(i), int(a), int(b)) in pairs for i, a, b in zip(q.robots, q.a, q.b, strict=True)
            )
        else:  # pragma: no cover
            raise TypeError(q)
        if not ok:
            out.append(q.label)
    return out


def check_same_optimum(instance: Instance, reqs: Sequence[Requirement] = ()) -> CircuitModel:
    p = instance.horizon
    data = instance.arrays(p)
    ex, ex_routes = solve_exact(data, reqs)
    cs, cs_routes, model = solve_circuit(data, reqs)
    assert model.exact
    assert cs.status is ex.status, (cs.message, ex.message)
    assert cs.status in (Status.OPTIMAL, Status.INFEASIBLE)
    if cs.status is Status.INFEASIBLE:
        return model
    assert cs_routes is not None and ex_routes is not None
    ev = evaluate(instance, named(instance, cs_routes), p)
    assert ev.violations == ()
    hard = [q for q in reqs if q.slack is None]
    assert satisfied(instance, cs_routes, hard, p) == []
    if any(q.slack is not None for q in reqs):
        assert cs.objective == pytest.approx(ex.objective, rel=1e-7, abs=1e-5)  # both include slack
    else:
        best = evaluate(instance, named(instance, ex_routes), p).objective
        assert ev.objective == approx(best), (cs_routes, ex_routes)
        assert cs.objective == approx(ev.objective)  # recomputed in floats
        assert route_objective(data, cs_routes) == approx(ev.objective)
    assert cs.bound == approx(cs.objective)
    return model


# ---------------------------------------------------------------- same optimum


@settings(PROPERTY)
@given(instances())
def test_same_optimum_without_time_windows(instance: Instance) -> None:
    check_same_optimum(instance)


@settings(PROPERTY)
@given(time_window_instances())
def test_same_optimum_with_time_windows_and_hard_deadlines(instance: Instance) -> None:
    check_same_optimum(instance)


@settings(PROPERTY)
@given(time_window_instances(max_robots=2, max_tasks=5, max_horizon=2))
def test_same_optimum_with_estimates_of_unscheduled_tasks(instance: Instance) -> None:
    # m > n p is frequent here: some tasks must stay out and are charged their estimate
    check_same_optimum(instance)


@st.composite
def with_requirements(draw: st.DrawFn, *, slack: bool = False) -> tuple[Instance, list[Requirement]]:
    inst = draw(st.one_of(instances(max_tasks=5), time_window_instances(max_tasks=4)))
    n, m, p = inst.n, inst.m, inst.horizon
    reqs: list[Requirement] = []
    price = 500.0 if slack else None
    for q in range(draw(st.integers(1, 3)) if m else 0):
        kind = draw(st.sampled_from(("assign", "forbid", "group", "exclude")))
        lab = f"{kind}{q}"
        if kind == "assign":
            reqs.append(
                AssignReq(
                    lab,
                    task=draw(st.integers(0, m - 1)),
                    robots=tuple(sorted(draw(st.sets(st.integers(0, n - 1), min_size=1)))),
                    within_first=draw(st.none() | st.integers(1, p)),
                    deadline=draw(st.none() | st.integers(0, 60).map(float)),
                    slack=price,
                )
            )
        elif kind in ("forbid", "exclude"):
            size = draw(st.integers(1, 3))
            robots = np.array(draw(st.lists(st.integers(0, n - 1), min_size=size, max_size=size)))
            a = np.array(draw(st.lists(st.integers(0, m - 1), min_size=size, max_size=size)))
            if kind == "forbid":
                reqs.append(ForbidReq(lab, robots=robots, tasks=a, slack=price))
            else:
                b = np.array(draw(st.lists(st.integers(0, m - 1), min_size=size, max_size=size)))
                reqs.append(ExcludeReq(lab, robots=robots, a=a, b=b, slack=price))
        else:
            tasks = tuple(sorted(draw(st.sets(st.integers(0, m - 1), min_size=1, max_size=3))))
            k = draw(st.integers(1, len(tasks)))
            reqs.append(GroupReq(lab, tasks=tasks, min_tasks=k, slack=price))
    return inst, reqs


@settings(PROPERTY, max_examples=50)
@given(with_requirements())
def test_same_optimum_with_requirements(case: tuple[Instance, list[Requirement]]) -> None:
    instance, reqs = case
    model = check_same_optimum(instance, reqs)
    # the sizes the planner reports are the CP-SAT model's own
    proto = to_cp_model(model).model.proto
    assert (model.num_rows, model.num_cols) == (len(proto.constraints), len(proto.variables))
    assert model.nnz == proto_nnz(proto)
    assert model.col_blocks[0].name == "arc" and all(
        model.row_label(r) in {q.label for q in reqs} for r in range(model.struct_rows, model.num_rows)
    )


@settings(PROPERTY, max_examples=50)
@given(with_requirements(slack=True))
def test_same_optimum_with_slack_requirements(case: tuple[Instance, list[Requirement]]) -> None:
    instance, reqs = case
    check_same_optimum(instance, reqs)


# ---------------------------------------------------------------- known optimum


def test_two_rooms_reaches_the_known_optimum() -> None:
    inst = load_instance(ROOT / "instances" / "two_rooms.json")
    t0 = time.perf_counter()
    res, routes, _ = solve_circuit(inst.arrays(9))
    seconds = time.perf_counter() - t0
    print(f"two_rooms p=9 with CP-SAT (1 worker): {seconds:.2f} s")
    assert res.status is Status.OPTIMAL
    assert routes is not None
    assert res.objective == pytest.approx(-1717.93, abs=1e-6)
    assert evaluate(inst, named(inst, routes), 9).objective == pytest.approx(-1717.93, abs=1e-6)
    assert seconds < 30


# ---------------------------------------------------------------- scaling


def float_instance(*, integral: bool = False) -> Instance:
    rng = np.random.default_rng(5)
    K = rng.uniform(1.0, 9.0, (2, 5, 4))
    windows = [(float(rng.uniform(0, 8)), float(rng.uniform(10, 14))) for _ in range(4)]
    revenue = 12.34567
    if integral:
        K, revenue = np.rint(K), 12.0
        windows = [(float(round(a)), float(round(b))) for a, b in windows]
    tasks = tuple(Task(f"t{j}", revenue=revenue, t_min=lo, t_max=hi) for j, (lo, hi) in enumerate(windows))
    return Instance(
        robots=(Robot("a"), Robot("b")),
        tasks=tasks,
        costs=K,
        alpha_idle=0.5,
        alpha_late=2.25,
        horizon=2,
    )


def test_general_floats_stay_within_the_documented_error_bound() -> None:
    inst = float_instance()
    data = inst.arrays(2)
    ex, ex_routes = solve_exact(data)
    res, routes, model = solve_circuit(data)
    assert not model.exact and model.objective_error_bound > 0
    assert model.obj_scale == 1000 * model.scale  # no r makes these costs integral: the finest
    assert res.status is Status.OPTIMAL and routes is not None and ex_routes is not None
    got = evaluate(inst, named(inst, routes), 2).objective
    assert res.objective == approx(got)  # reported in floats, not the scaled figure
    assert got <= ex.objective + model.objective_error_bound
    assert res.bound <= res.objective


def test_fractional_penalties_scale_the_objective_exactly() -> None:
    model = check_same_optimum(float_instance(integral=True))
    assert model.exact and model.obj_scale == 100 * model.scale  # alpha_late = 2.25 needs r = 100


# ---------------------------------------------------------------- backend interface


@pytest.fixture(scope="module")
def rooms5() -> tuple[ProblemArrays, CircuitModel]:
    data = load_instance(ROOT / "instances" / "two_rooms.json").arrays(5)
    return data, CircuitFormulation().build(data)


def test_a_milp_model_is_refused_with_a_clear_message() -> None:
    data = load_instance(ROOT / "instances" / "tiny_line.json").arrays(2)
    with pytest.raises(TypeError, match="formulation 'circuit'"):
        CpSatBackend().solve(ExactFormulation().build(data), OPTS)


def test_parameters_accept_lists_and_enum_names() -> None:
    # two rooms at p = 3: FIXED_SEARCH takes 22 s to prove p = 5, 0.2 s for p = 3
    model = CircuitFormulation().build(load_instance(ROOT / "instances" / "two_rooms.json").arrays(3))
    reference = CpSatBackend().solve(model, OPTS)
    backend = CpSatBackend({"subsolvers": ["default_lp", "lb_tree_search"], "linearization_level": 1})
    res = backend.solve(model, replace(OPTS, threads=2))
    assert reference.status is Status.OPTIMAL and res.status is Status.OPTIMAL
    assert res.objective == approx(reference.objective)
    assert backend.parameters["subsolvers"] == ["default_lp", "lb_tree_search"]
    by_name = CpSatBackend({"search_branching": "FIXED_SEARCH"}).solve(model, OPTS)
    assert by_name.status is Status.OPTIMAL and by_name.objective == approx(reference.objective)


@pytest.mark.parametrize(
    ("parameters", "message"),
    [
        ({"no_such_field": 1}, "unknown CP-SAT parameter 'no_such_field'"),
        ({"subsolvers": "default_lp"}, "'subsolvers' takes a list"),
        ({"linearization_level": [1, 2]}, "'linearization_level' takes a single value"),
        ({"linearization_level": "high"}, "'linearization_level' cannot be 'high'"),
        ({"search_branching": "NO_SUCH_SEARCH"}, "'search_branching' cannot be 'NO_SUCH_SEARCH'"),
        ({"num_workers": 4}, r"'num_workers' is set by SolveOptions.threads"),
        ({"max_time_in_seconds": 4.0}, r"SolveOptions.time_limit"),
    ],
)
def test_bad_parameters_are_refused_at_construction(parameters: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        CpSatBackend(parameters)


def test_callback_stop_returns_the_shown_incumbent(rooms5: tuple[ProblemArrays, CircuitModel]) -> None:
    data, model = rooms5
    seen: list[Incumbent] = []

    def first(inc: Incumbent) -> bool:
        seen.append(inc)
        return True

    res = CpSatBackend().solve(model, OPTS, callback=first)
    assert len(seen) == 1 and res.incumbents == 1
    assert res.status is Status.STOPPED
    assert res.x is not None and np.array_equal(res.x, seen[0].x)
    assert res.objective == seen[0].objective == route_objective(data, model.routes_of(seen[0].x))
    assert seen[0].bound <= seen[0].objective and seen[0].gap >= 0


def test_an_exception_in_the_callback_is_reported(rooms5: tuple[ProblemArrays, CircuitModel]) -> None:
    _, model = rooms5

    def boom(inc: Incumbent) -> None:
        raise RuntimeError("supervisor crashed")

    res = CpSatBackend().solve(model, OPTS, callback=boom)
    assert res.callback_error == "RuntimeError: supervisor crashed"
    assert "supervisor crashed" in res.message
    assert res.status is Status.STOPPED and res.x is not None


def test_a_hint_equal_to_the_optimum_is_accepted() -> None:
    data = load_instance(ROOT / "instances" / "two_rooms.json").arrays(3)
    form = CircuitFormulation()
    model = form.build(data)
    res = CpSatBackend().solve(model, OPTS)
    assert res.status is Status.OPTIMAL and res.x is not None
    start = form.encode(data, model, form.decode(data, model, res.x))
    seen: list[float] = []
    again = CpSatBackend().solve(model, OPTS, callback=lambda inc: seen.append(inc.objective), start=start)
    assert again.status is Status.OPTIMAL
    assert seen[0] == pytest.approx(res.objective, abs=1e-9)  # the hint is the first incumbent


def test_one_worker_and_a_seed_are_deterministic() -> None:
    model = CircuitFormulation().build(load_instance(ROOT / "instances" / "two_rooms.json").arrays(4))
    options = SolveOptions(presolve_stats=False, threads=1, seed=7)
    runs = []
    for _ in range(2):
        seen: list[float] = []

        def record(inc: Incumbent, seen: list[float] = seen) -> None:
            seen.append(inc.objective)

        res = CpSatBackend().solve(model, options, callback=record)
        assert res.x is not None
        runs.append((seen, res.x.tolist(), res.objective, res.nodes))
    assert runs[0] == runs[1]


def test_time_limit_gives_a_feasible_plan_or_none(rooms5: tuple[ProblemArrays, CircuitModel]) -> None:
    _, model = rooms5
    res = CpSatBackend().solve(model, SolveOptions(presolve_stats=False, time_limit=0.05))
    assert res.status in (Status.FEASIBLE, Status.NO_SOLUTION, Status.OPTIMAL)
    assert (res.x is not None) == res.status.has_plan


def test_infeasible_commands_are_named_by_a_minimal_core() -> None:
    data = load_instance(ROOT / "instances" / "tiny_line.json").arrays(2)
    n, m = data.n, data.m
    reqs: list[Requirement] = [
        GroupReq("group", tasks=tuple(range(m)), min_tasks=1),
        AssignReq("assign", task=0, robots=(0,)),
        ForbidReq("forbid", robots=np.array([0]), tasks=np.array([0])),
        ExcludeReq("exclude", robots=np.array([n - 1]), a=np.array([0]), b=np.array([m - 1])),
    ]
    res, _, model = solve_circuit(data, reqs)
    assert res.status is Status.INFEASIBLE and res.x is None
    assert {model.row_label(r) for r in res.iis_rows} == {"assign", "forbid"}
    assert all(model.row_name(r).startswith(("(5.26)", "(5.29)")) for r in res.iis_rows)
    # the planner's feasibility check zeroes the objective
    feas = replace(model, c=np.zeros_like(model.c))  # what tasking.planning.milp._feasibility does
    assert not feas.has_objective and not model.without_objective().has_objective
    again = CpSatBackend().solve(feas, OPTS)
    assert again.status is Status.INFEASIBLE and set(again.iis_rows) == set(res.iis_rows)


def test_feasibility_model_and_slack_blocks() -> None:
    data = load_instance(ROOT / "instances" / "two_rooms.json").arrays(3)
    reqs = [ForbidReq("no t0 on uav1", robots=np.array([0, 1]), tasks=np.array([0, 0]), slack=1.0)]
    form = CircuitFormulation()
    model = form.build(data, reqs)
    feas = replace(model, c=np.zeros_like(model.c))
    res = CpSatBackend().solve(feas, OPTS)
    assert res.status is Status.OPTIMAL and res.objective == 0.0
    slack = [b for b in model.col_blocks if b.name.startswith("slack")]
    assert [b.label for b in slack] == ["no t0 on uav1"]
    full = CpSatBackend().solve(model, OPTS)
    assert full.x is not None
    paid = float(model.c[slack[0].start : slack[0].stop] @ full.x[slack[0].start : slack[0].stop])
    routes = form.decode(data, model, full.x)
    assert paid == sum(0 in r for r in routes)  # violation = robots doing task 0
    assert full.objective == pytest.approx(route_objective(data, routes) + paid, abs=1e-9)


def test_requirements_need_their_model_parts() -> None:
    data = load_instance(ROOT / "instances" / "tiny_line.json").arrays(3)
    form = CircuitFormulation()
    base = form.build(data)
    with pytest.raises(ValueError, match="no completion times"):
        form.extend(data, base, [AssignReq("late", task=0, robots=(0,), deadline=3.0)])
    with pytest.raises(ValueError, match="no slot positions"):
        form.extend(data, base, [AssignReq("first", task=0, robots=(0,), within_first=1)])
    with pytest.raises(ValueError, match="out of range"):
        form.build(data, [ForbidReq("bad", robots=np.array([5]), tasks=np.array([0]))])
    ext = form.extend(data, base, [ForbidReq("f", robots=np.array([0]), tasks=np.array([0]))])
    assert ext.num_rows == base.num_rows + 1 and ext.row_label(base.num_rows) == "f"


def test_encode_decode_round_trip() -> None:
    inst = load_instance(ROOT / "instances" / "time_windows.json")
    data = inst.arrays()
    form = CircuitFormulation(positions=True)
    model = form.build(data)
    res = CpSatBackend().solve(model, OPTS)
    assert res.x is not None
    routes = form.decode(data, model, res.x)
    x = form.encode(data, model, routes)
    assert form.decode(data, model, np.nan_to_num(x)) == routes
    assert math.isclose(res.objective, evaluate(inst, named(inst, routes), data.horizon).objective)


# ---------------------------------------------------------------- hints and dominance


def test_the_local_search_hint_is_a_valid_plan_that_respects_fixed_domains() -> None:
    from formulations.circuit import heuristic_routes

    inst = load_instance(ROOT / "instances" / "two_rooms.json")
    data = inst.arrays(9)
    model = CircuitFormulation().build(data)
    v = model.col_block("v")
    assert model.x_lo[v.start : v.stop].all()  # revenue 100 beats every move: every task is dominant
    routes = heuristic_routes(model)
    plan = evaluate(inst, named(inst, routes), 9)
    assert plan.violations == ()
    assert plan.objective == pytest.approx(-1717.93, abs=1e-6)  # the known optimum, as a hint
    forbid = ForbidReq("forbid", robots=np.array([0, 1]), tasks=np.array([0, 9]))
    model_f = CircuitFormulation().build(data, [forbid])
    routes_f = heuristic_routes(model_f)
    assert 0 not in routes_f[0] and 9 not in routes_f[1]
    assert heuristic_routes(model_f, seed=3, kicks=2) == heuristic_routes(model_f, seed=3, kicks=2)


def test_commands_undo_the_dominance_of_the_tasks_they_touch() -> None:
    data = load_instance(ROOT / "instances" / "two_rooms.json").arrays(9)
    form = CircuitFormulation()
    v = form.build(data).col_block("v")
    forbid = ForbidReq("forbid", robots=np.array([1]), tasks=np.array([4]))
    for model in (form.build(data, [forbid]), form.extend(data, form.build(data), [forbid])):
        fixed = model.x_lo[v.start : v.stop]
        assert fixed[4] == 0 and fixed.sum() == data.m - 1  # 1 able robot x 9 slots < 18 tasks
    res, routes, _ = solve_circuit(data, [forbid])
    assert res.status is Status.OPTIMAL and routes is not None and 4 not in routes[1]


@pytest.mark.parametrize("lag", [1.0 / 3.0, 2.7182818])
def test_a_lag_the_scale_rounds_is_evaluated_with_its_own_value(lag: float) -> None:
    # the model's integer lag is rint(lag * scale); the reported objective uses the given lag, and
    # the rounded model's bound does not make the plan "optimal" beyond the 1e-6 gap
    from tasking.constraints import Precede
    from tasking.planning import solve

    K = np.array(
        [[[1, 4, 9], [0, 3, 8], [3, 0, 5], [8, 5, 0]], [[6, 2, 3], [0, 4, 5], [4, 0, 1], [5, 1, 0]]], float
    )
    tasks = tuple(Task(f"t{j}", t_min=float(j), revenue=20.0) for j in range(3))
    inst = Instance(robots=(Robot("a"), Robot("b")), tasks=tasks, costs=K, alpha_idle=1.0, horizon=2)
    plan = solve(inst, 2, [Precede("t0", "t2", lag=lag)], method="circuit/cpsat", time_limit=30)
    assert plan.method == "circuit/cpsat" and plan.status.has_plan
    assert plan.routes == {"a": ("t0",), "b": ("t1", "t2")}  # t2 waits for t0 + lag
    ev = evaluate(inst, plan.routes, 2, precedences=[("t0", "t2", lag)])
    assert plan.objective == pytest.approx(ev.objective, rel=1e-12, abs=1e-12)
    assert plan.bound <= plan.objective and plan.objective - plan.bound <= 1e-3  # the lag's rounding
    assert (plan.status is Status.OPTIMAL) == (plan.gap <= 1e-6)


def test_the_time_limit_covers_the_translation_and_the_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    # CP-SAT searched for the whole limit after the hint's local search had taken up to a tenth of
    # it: solve(time_limit=60) on 5 x 50 took 65 s. A fake clock in the backend, one second a reading.
    import types

    import tasking.planning.backends.cpsat as mod

    ticks = iter(float(k) for k in range(1000))
    monkeypatch.setattr(mod, "time", types.SimpleNamespace(perf_counter=lambda: next(ticks)))
    limits: list[float | None] = []
    real = mod._solver

    def spy(options: SolveOptions, parameters: dict[str, object], time_limit: float | None = None) -> object:
        limits.append(time_limit)
        return real(options, parameters, time_limit)

    monkeypatch.setattr(mod, "_solver", spy)
    model = CircuitFormulation().build(load_instance(ROOT / "instances" / "two_rooms.json").arrays(3))
    res = CpSatBackend().solve(model, replace(OPTS, time_limit=10.0))
    assert res.status is Status.OPTIMAL
    assert limits == [9.0]  # the reading before the search is one second after the call began
