"""The shared backend suite: every registered backend on the same canonical cases.

Tests are generated from the registry and from each backend's declared
:class:`Capabilities`: every backend runs the canonical models (built with
:class:`ModelBuilder`) and instances (through the planner) with known optima,
random brute-force cases, an infeasible model, an unbounded LP and a
time-limited solve without incumbent; callback, IIS, MIP-start and
presolve-statistics tests run where the capability is declared, and their
"ignored" counterparts where it is not.  A backend whose solver package is
missing is skipped with the extra to install as the reason.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import math
import tomllib
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from formulations.model import Block, MilpModel, ModelBuilder
from tasking.instance import Instance
from tasking.io import load_instance
from tasking.plan import Plan, Status, evaluate, validate
from tasking.planning.backends import (
    BACKENDS,
    BackendSpec,
    BackendUnavailableError,
    available_backends,
    get_backend,
    is_available,
)
from tasking.planning.backends.base import Capabilities, SolveOptions, SolverResult, relative_gap
from tasking.planning.milp import PlanIncumbent, Planner
from tasking.testing.brute_force import brute_force
from tasking.testing.strategies import instances, property_settings, time_window_instances

ROOT = Path(__file__).resolve().parent.parent
INSTANCES = ROOT / "instances"
OPTIONS = SolveOptions(presolve_stats=False, time_limit=60.0)
TOL = 1e-6

# Known defects of other backends, kept visible here until fixed (strict xfail).
KNOWN_ISSUES: dict[tuple[str, str], str] = {}


# ------------------------------------------------------------------ registry


def _unavailable(name: str) -> str | None:
    """Why backend ``name`` cannot run here (``None``: it can)."""
    spec = BACKENDS[name]
    if importlib.util.find_spec(spec.package) is None:
        extra = f"pip install 'tasking[{spec.extra}]'" if spec.extra else f"pip install {spec.package}"
        return f"backend {name!r} needs {spec.package!r} ({extra})"
    try:
        get_backend(name)
    except BackendUnavailableError as exc:  # e.g. a second package the first one drives
        return str(exc)
    return None


def _capabilities(name: str) -> Capabilities:
    spec = BACKENDS[name]
    try:
        caps = getattr(importlib.import_module(spec.module), spec.cls).capabilities
    except ImportError:  # a module that imports its solver eagerly; it is skipped anyway
        return Capabilities()
    assert isinstance(caps, Capabilities)
    return caps


NAMES = list(BACKENDS)


def MILP(c: Capabilities) -> bool:  # noqa: N802 - a predicate used as a constant
    """Backends that take MilpModel directly (the model-level cases)."""
    return c.model == "milp"


CAPS = {n: _capabilities(n) for n in NAMES}


def backends(where: Callable[[Capabilities], bool] = lambda c: True, issue: str | None = None) -> list[Any]:
    """``pytest.param`` per registered backend whose capabilities satisfy ``where``."""
    out = []
    for n in NAMES:
        if not where(CAPS[n]):
            continue
        marks: list[Any] = []
        reason = _unavailable(n)
        if reason is not None:
            marks.append(pytest.mark.skip(reason=reason))
        if issue is not None and (n, issue) in KNOWN_ISSUES:
            marks.append(pytest.mark.xfail(reason=KNOWN_ISSUES[(n, issue)], strict=True))
        out.append(pytest.param(n, marks=marks, id=n))
    return out


def solve_model(name: str, model: MilpModel, options: SolveOptions = OPTIONS, **kw: Any) -> SolverResult:
    return get_backend(name).solve(model, options, **kw)


def approx(x: float) -> Any:
    return pytest.approx(x, rel=1e-6, abs=1e-5)


def check_solution(model: MilpModel, res: SolverResult) -> None:
    """A result with a plan carries a vector that satisfies the model and matches the objective."""
    assert res.status.has_plan, res.message
    assert res.x is not None and res.x.shape == (model.num_cols,)
    assert model.violations(res.x, tol=1e-5) == []
    assert float(model.c @ res.x + model.offset) == approx(res.objective)
    if math.isfinite(res.bound):
        assert res.bound <= res.objective + 1e-5 * max(1.0, abs(res.objective))


def check_no_plan(res: SolverResult) -> None:
    assert not res.status.has_plan
    assert res.x is None, "a result without a plan must not carry a vector"
    assert math.isnan(res.objective)


# ------------------------------------------------------------ canonical models


def knapsack() -> MilpModel:
    """Binary knapsack, values (10, 13, 7, 8), weights (3, 4, 2, 3), capacity 7, offset 5.

    Optimum: items 0 and 1 (value 23), objective -23 + 5 = -18, unique.
    """
    mb = ModelBuilder("knapsack")
    x = mb.add_cols("x", (4,), ("item",), ub=1.0, cost=[-10.0, -13.0, -7.0, -8.0], integer=True)
    mb.add_rows("capacity", (1,), ("k",), [(0, x, [3.0, 4.0, 2.0, 3.0])], hi=7.0)
    mb.add_objective_offset(5.0)
    return mb.build()


def mixed() -> MilpModel:
    """Integer, binary, bounded and free continuous columns; >=, ranged and = rows.

    minimise -2 n + y + 3 z + 1.25 with n integer in [-3, 3], y in [0, 10], z
    binary, w free, subject to n + y >= 2.5, -1 <= n - 2 z <= 1, y - w = 0.5.
    Per (n, z) the best y is max(0, 2.5 - n); the unique optimum is n = 3,
    z = 1, y = 0, w = -0.5 with objective -6 + 3 + 1.25 = -1.75.
    """
    mb = ModelBuilder("mixed")
    n = mb.add_cols("n", (), (), lb=-3.0, ub=3.0, cost=-2.0, integer=True)
    y = mb.add_cols("y", (), (), lb=0.0, ub=10.0, cost=1.0)
    z = mb.add_cols("z", (), (), lb=0.0, ub=1.0, cost=3.0, integer=True)
    w = mb.add_cols("w", (), (), lb=-np.inf, ub=np.inf)
    mb.add_rows("cover", (1,), ("k",), [(0, [n, y], 1.0)], lo=2.5)
    mb.add_rows("range", (1,), ("k",), [(0, [n, z], [1.0, -2.0])], lo=-1.0, hi=1.0)
    mb.add_rows("link", (1,), ("k",), [(0, [y, w], [1.0, -1.0])], lo=0.5, hi=0.5)
    mb.add_objective_offset(1.25)
    return mb.build()


def lp() -> MilpModel:
    """min x + y, x + 2 y >= 4, 3 x + y >= 6, x, y >= 0: optimum 2.8 at (1.6, 1.2)."""
    mb = ModelBuilder("lp")
    x = mb.add_cols("x", (2,), ("j",), cost=1.0)
    mb.add_rows("a", (2,), ("k",), [([0, 0, 1, 1], x[[0, 1, 0, 1]], [1.0, 2.0, 3.0, 1.0])], lo=[4.0, 6.0])
    return mb.build()


MODEL_CASES: dict[str, tuple[Callable[[], MilpModel], float, list[float]]] = {
    "knapsack": (knapsack, -18.0, [1.0, 1.0, 0.0, 0.0]),
    "mixed": (mixed, -1.75, [3.0, 0.0, 1.0, -0.5]),
    "lp": (lp, 2.8, [1.6, 1.2]),
}


def lp_infeasible() -> MilpModel:
    """Binary x0..x2: rows 0 (x0 + x1 >= 2) and 1 (x1 + x2 <= 0.5) conflict already in the LP.

    Rows 2 and 3 are satisfiable on their own and not part of any conflict.
    """
    mb = ModelBuilder("lp_infeasible")
    x = mb.add_cols("x", (3,), ("j",), ub=1.0, cost=1.0, integer=True)
    mb.add_rows("need", (1,), ("k",), [(0, x[[0, 1]], 1.0)], lo=2.0)
    mb.add_rows("forbid", (1,), ("k",), [(0, x[[1, 2]], 1.0)], hi=0.5)
    mb.add_rows("loose", (2,), ("k",), [([0, 0, 1], x[[0, 2, 2]], 1.0)], lo=0.0, hi=[2.0, 1.0])
    return mb.build()


def integer_infeasible() -> MilpModel:
    """2 x0 + 2 x1 = 1 with binaries: the LP relaxation is feasible, no integer point is."""
    mb = ModelBuilder("integer_infeasible")
    x = mb.add_cols("x", (2,), ("j",), ub=1.0, cost=1.0, integer=True)
    mb.add_rows("odd", (1,), ("k",), [(0, x, 2.0)], lo=1.0, hi=1.0)
    mb.add_rows("loose", (1,), ("k",), [(0, x, 1.0)], hi=2.0)
    return mb.build()


def unbounded_lp() -> MilpModel:
    """min -x, x - y <= 1, x, y >= 0: unbounded along x = y."""
    mb = ModelBuilder("unbounded")
    x = mb.add_cols("x", (2,), ("j",), cost=[-1.0, 0.0])
    mb.add_rows("a", (1,), ("k",), [(0, x, [1.0, -1.0])], hi=1.0)
    return mb.build()


def market_split(rows: int = 4, cols: int = 30, seed: int = 1) -> MilpModel:
    """A market-split equality system (Cornuejols-Dawande): solvers find no feasible point quickly.

    The zero vector violates every row, so a zero "solution" is detectably fake.
    """
    rng = np.random.default_rng(seed)
    a = rng.integers(0, 100, (rows, cols)).astype(np.float64)
    b = np.floor(a.sum(axis=1) / 2)
    mb = ModelBuilder("market_split")
    x = mb.add_cols("x", (cols,), ("j",), ub=1.0, cost=rng.integers(1, 10, cols), integer=True)
    r, c = np.nonzero(a)
    mb.add_rows("split", (rows,), ("k",), [(r, x[c], a[r, c])], lo=b, hi=b)
    return mb.build()


def only_rows(model: MilpModel, rows: list[int]) -> MilpModel:
    """The same columns with a subset of the rows."""
    k = len(rows)
    return replace(
        model,
        A=model.A[rows],
        row_lo=model.row_lo[rows],
        row_hi=model.row_hi[rows],
        row_blocks=(Block("subset", 0, k, (k,), ("row",), "subset"),) if k else (),
    )


# --------------------------------------------------------- canonical instances


def _expected(name: str) -> tuple[Instance, int, float, dict[str, tuple[str, ...]]]:
    path = INSTANCES / f"{name}.json"
    exp = json.loads(path.read_text())["meta"]["expected_optimum"]
    routes = {r: tuple(ts) for r, ts in exp["routes"].items()}
    return load_instance(path), int(exp["horizon"]), float(exp["objective"]), routes


INSTANCE_CASES = ["two_robots_explicit", "tiny_line", "time_windows", "heterogeneous"]


def check_plan(instance: Instance, plan: Plan) -> None:
    assert validate(instance, plan) == [], plan.message


# ===================================================================== tests


def test_registry_names_packages_and_extras() -> None:
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    for name, spec in BACKENDS.items():
        assert importlib.util.find_spec(spec.module) is not None, name
        assert spec.extra is None or spec.extra in extras, (name, spec.extra)
        assert is_available(name) == (importlib.util.find_spec(spec.package) is not None)
    assert set(available_backends()) <= set(BACKENDS)


def test_missing_backend_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    fake = BackendSpec(
        "tasking.planning.backends.no_such_module", "NoSuchBackend", "tasking_no_such_solver", "nosolver"
    )
    monkeypatch.setitem(BACKENDS, "fake", fake)
    assert not is_available("fake") and "fake" not in available_backends()
    with pytest.raises(BackendUnavailableError, match=r"tasking\[nosolver\]"):
        get_backend("fake")
    with pytest.raises(BackendUnavailableError, match=r"tasking\[nosolver\]"):
        Planner(backend="fake")
    with pytest.raises(ValueError, match="unknown backend"):
        get_backend("no-such-backend")


@pytest.mark.skipif(importlib.util.find_spec("cvxpy") is None, reason="needs cvxpy")
def test_cvxpy_scip_without_pyscipopt_names_both_extras(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.util.find_spec

    def find_spec(name: str, *args: Any) -> Any:
        return None if name == "pyscipopt" else real(name, *args)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    with pytest.raises(BackendUnavailableError, match=r"tasking\[cvxpy,scip\]"):
        get_backend("cvxpy-scip")


# ------------------------------------------------------------ models: optima


@pytest.mark.parametrize("case", list(MODEL_CASES))
@pytest.mark.parametrize("name", backends(MILP))
def test_canonical_model_optimum(name: str, case: str) -> None:
    make, optimum, x_opt = MODEL_CASES[case]
    model = make()
    res = solve_model(name, model)
    assert res.status is Status.OPTIMAL, res.message
    check_solution(model, res)
    assert res.objective == approx(optimum)
    assert res.x is not None and res.x == pytest.approx(x_opt, abs=1e-6)
    assert res.gap == pytest.approx(relative_gap(res.objective, res.bound), nan_ok=True)


@pytest.mark.parametrize("name", backends(MILP))
def test_infeasible_model(name: str) -> None:
    model = lp_infeasible()
    res = solve_model(name, model)
    assert res.status is Status.INFEASIBLE, res.message
    check_no_plan(res)
    if not CAPS[name].iis:
        assert res.iis_rows == ()
        return
    rows = list(res.iis_rows)
    assert rows, "an LP-infeasible model must yield an IIS"
    assert set(rows) <= set(range(model.num_rows))
    # a real conflict: the rows alone are infeasible, and each one is needed
    assert solve_model(name, only_rows(model, rows)).status is Status.INFEASIBLE
    for r in rows:
        rest = [q for q in rows if q != r]
        assert solve_model(name, only_rows(model, rest)).status is Status.OPTIMAL, (rows, r)


@pytest.mark.parametrize("name", backends(MILP))
def test_integer_infeasible_model(name: str) -> None:
    model = integer_infeasible()
    res = solve_model(name, model)
    assert res.status is Status.INFEASIBLE, res.message
    check_no_plan(res)
    if res.iis_rows:  # an IIS, where one is given, must still be a real conflict
        assert solve_model(name, only_rows(model, list(res.iis_rows))).status is Status.INFEASIBLE


@pytest.mark.parametrize("name", backends(MILP))
def test_unbounded_lp(name: str) -> None:
    res = solve_model(name, unbounded_lp())
    assert res.status is Status.UNBOUNDED, res.message
    check_no_plan(res)


@pytest.mark.parametrize("name", backends(MILP))
def test_time_limit_without_incumbent_gives_no_solution(name: str) -> None:
    # cvxpy/HiGHS reports "user_limit" and a zero vector here: it must not become a plan
    res = solve_model(name, market_split(), SolveOptions(time_limit=0.3, presolve_stats=False))
    assert res.status is Status.NO_SOLUTION, (res.status, res.message)
    check_no_plan(res)
    assert res.solve_seconds < 10.0


@pytest.mark.parametrize("name", backends(MILP))
def test_empty_model(name: str) -> None:
    model = ModelBuilder("empty").build()
    res = solve_model(name, replace(model, offset=2.5))
    assert res.status is Status.OPTIMAL and res.objective == approx(2.5), res.message


# ------------------------------------------------------ instances: optima


@pytest.mark.parametrize("case", INSTANCE_CASES)
@pytest.mark.parametrize("name", backends())
def test_canonical_instance_optimum(name: str, case: str) -> None:
    instance, p, optimum, routes = _expected(case)
    plan = Planner(backend=name, options=OPTIONS).solve(instance, p)
    assert plan.status is Status.OPTIMAL, plan.message
    check_plan(instance, plan)
    assert plan.objective == approx(optimum)
    assert dict(plan.routes) == routes  # the files state that the optimum is unique
    assert plan.backend == name


PROPERTY = property_settings(10)


@pytest.mark.parametrize("name", backends())
@PROPERTY
@given(st.one_of(instances(max_tasks=6), time_window_instances(max_tasks=5)).filter(lambda i: i.m >= 2))
def test_random_instances_match_brute_force(name: str, instance: Instance) -> None:
    p = instance.horizon
    plan = Planner(backend=name, options=OPTIONS).solve(instance, p)
    assert plan.status is Status.OPTIMAL, plan.message
    check_plan(instance, plan)
    best, best_routes = brute_force(instance, p)
    assert evaluate(instance, plan.routes, p).objective == approx(best), (plan.routes, best_routes)
    assert plan.objective == approx(best)


def test_all_backends_agree() -> None:
    names = [n for n in NAMES if _unavailable(n) is None]
    milp = [n for n in names if MILP(CAPS[n])]
    assert "highs" in names
    for case, (make, _, _) in MODEL_CASES.items():
        model = make()
        got = {n: solve_model(n, model) for n in milp}
        assert {r.status for r in got.values()} == {Status.OPTIMAL}, case
        values = [r.objective for r in got.values()]
        assert max(values) - min(values) <= 1e-5 * max(1.0, abs(values[0])), (case, values)
    for case in INSTANCE_CASES:
        instance, p, _, _ = _expected(case)
        plans = {n: Planner(backend=n, options=OPTIONS).solve(instance, p) for n in names}
        values = [pl.objective for pl in plans.values()]
        assert {pl.status for pl in plans.values()} == {Status.OPTIMAL}, case
        assert max(values) - min(values) <= 1e-5 * max(1.0, abs(values[0])), (case, values)
    for make in (lp_infeasible, integer_infeasible, unbounded_lp):
        model = make()
        assert len({solve_model(n, model).status for n in milp}) == 1, model.name


# ---------------------------------------------------------------- callbacks

CALLBACK_CASE = ("two_rooms", 2)  # three improving incumbents with HiGHS and SCIP


def _callback_instance() -> tuple[Instance, int]:
    return load_instance(INSTANCES / f"{CALLBACK_CASE[0]}.json"), CALLBACK_CASE[1]


def _plain_start(name: str, instance: Instance) -> dict[str, tuple[str, ...]] | None:
    """An empty start for CP-SAT, whose automatic route hint finds this optimum as its first incumbent."""
    return {r.id: () for r in instance.robots} if name == "cpsat" else None


@pytest.mark.parametrize("name", backends(lambda c: c.callbacks))
def test_callback_sees_improving_incumbents(name: str) -> None:
    instance, p = _callback_instance()
    seen: list[PlanIncumbent] = []
    start = _plain_start(name, instance)
    plan = Planner(backend=name, options=OPTIONS).solve(instance, p, callback=seen.append, start=start)
    assert plan.status is Status.OPTIMAL, plan.message
    check_plan(instance, plan)
    assert len(seen) >= 2, [i.objective for i in seen]
    for prev, inc in zip(seen, seen[1:], strict=False):
        assert inc.objective < prev.objective  # improving only
        assert inc.elapsed >= prev.elapsed
    for inc in seen:
        assert inc.elapsed >= 0.0 and math.isfinite(inc.objective)
        assert not (inc.bound > inc.objective + 1e-6 * max(1.0, abs(inc.objective)))
        assert inc.gap == pytest.approx(relative_gap(inc.objective, inc.bound), nan_ok=True)
        assert set(inc.routes) == {r.id for r in instance.robots}
        ev = evaluate(instance, inc.routes, p)
        assert ev.violations == ()
        # the decoded routes are at least as good as the incumbent vector says
        assert ev.objective <= inc.objective + 1e-5
    assert seen[-1].objective == approx(plan.objective)


@pytest.mark.parametrize(("stop_at", "presolve_stats"), [(2, False), (1, True)])
@pytest.mark.parametrize("name", backends(lambda c: c.callbacks, issue="stop"))
def test_callback_stop_returns_the_shown_incumbent(name: str, stop_at: int, presolve_stats: bool) -> None:
    instance, p = _callback_instance()
    seen: list[PlanIncumbent] = []

    def stop(inc: PlanIncumbent) -> bool:
        seen.append(inc)
        return len(seen) == stop_at

    options = replace(OPTIONS, presolve_stats=presolve_stats)  # a stop may come during presolve
    plan = Planner(backend=name, options=options).solve(
        instance, p, callback=stop, start=_plain_start(name, instance)
    )
    assert len(seen) == stop_at, "the callback must not be called after it asked to stop"
    assert plan.status is Status.STOPPED, (plan.status, plan.message)
    check_plan(instance, plan)
    assert dict(plan.routes) == seen[-1].routes
    assert plan.objective == approx(seen[-1].objective)


@pytest.mark.parametrize("name", backends(lambda c: c.callbacks))
def test_callback_exception_is_reported(name: str) -> None:
    instance, p = _callback_instance()
    calls: list[PlanIncumbent] = []

    def failing(inc: PlanIncumbent) -> None:
        calls.append(inc)
        if len(calls) == 2:
            raise RuntimeError("callback failed on purpose")

    plan = Planner(backend=name, options=OPTIONS).solve(
        instance, p, callback=failing, start=_plain_start(name, instance)
    )
    assert len(calls) == 2, "a failing callback stops the reports"
    assert "RuntimeError: callback failed on purpose" in plan.message
    assert plan.status in (Status.STOPPED, Status.OPTIMAL), (plan.status, plan.message)
    check_plan(instance, plan)
    if plan.status is Status.STOPPED:
        assert dict(plan.routes) == calls[-1].routes


@pytest.mark.parametrize("name", backends(lambda c: not c.callbacks))
def test_callback_ignored_without_capability(name: str) -> None:
    instance, p, optimum, _ = _expected("two_robots_explicit")
    calls: list[PlanIncumbent] = []
    plan = Planner(backend=name, options=OPTIONS).solve(instance, p, callback=calls.append)
    assert calls == []
    assert plan.status is Status.OPTIMAL and plan.objective == approx(optimum)


# --------------------------------------------------------------- MIP start


@pytest.mark.parametrize("case", ["two_robots_explicit", "time_windows", "heterogeneous"])
@pytest.mark.parametrize("name", backends())
def test_mip_start_keeps_the_optimum(name: str, case: str) -> None:
    # with the capability the start is passed on; without it, it is ignored
    instance, p, optimum, routes = _expected(case)
    planner = Planner(backend=name, options=OPTIONS)
    for start in (routes, dict(list(routes.items())[:1])):  # full, and one robot only
        plan = planner.solve(instance, p, start=start)
        assert plan.status is Status.OPTIMAL, plan.message
        check_plan(instance, plan)
        assert plan.objective == approx(optimum)


@pytest.mark.parametrize("name", backends(lambda c: c.mip_start and c.callbacks and c.model == "milp"))
def test_mip_start_is_the_first_incumbent_reported(name: str) -> None:
    # a start the solver uses is reported as an incumbent (HiGHS: first; SCIP completes the partial
    # solution after its trivial heuristic); -12 (items 0 and 2) is found by neither without the start,
    # so a start that is dropped on the way fails here (the optimum alone cannot tell)
    model = knapsack()
    start = np.array([1.0, 0.0, 1.0, 0.0])
    seen: list[Any] = []
    res = solve_model(name, model, OPTIONS, callback=seen.append, start=start)
    assert res.status is Status.OPTIMAL and res.objective == approx(-18.0)
    used = [inc for inc in seen if inc.objective == approx(-12.0)]
    assert used and np.allclose(used[0].x, start), [inc.objective for inc in seen]
    if name == "highs":  # HiGHS checks a start before any heuristic
        assert seen[0] is used[0]
    control: list[Any] = []
    solve_model(name, model, OPTIONS, callback=control.append)
    assert all(inc.objective != approx(-12.0) for inc in control)


@pytest.mark.parametrize("case", ["two_robots_explicit", "heterogeneous"])
@pytest.mark.parametrize("name", backends(lambda c: c.mip_start and c.callbacks))
def test_route_start_is_the_first_incumbent(name: str, case: str) -> None:
    # the optimal routes of two robots swapped: a feasible, worse plan that every backend reports
    # first when it takes the start, and never reaches without it
    instance, p, optimum, routes = _expected(case)
    first, *_, last = list(routes)
    start = {first: routes[last], last: routes[first]}
    worse = evaluate(instance, start, p)
    assert not worse.violations and worse.objective > optimum + 1.0
    planner = Planner(backend=name, options=OPTIONS)
    seen: list[PlanIncumbent] = []
    plan = planner.solve(instance, p, start=start, callback=seen.append)
    assert plan.status is Status.OPTIMAL and plan.objective == approx(optimum)
    assert seen and seen[0].objective == approx(worse.objective), [i.objective for i in seen]
    assert {r: ts for r, ts in seen[0].routes.items() if ts} == start
    control: list[PlanIncumbent] = []
    planner.solve(instance, p, callback=control.append)
    assert all(i.objective != approx(worse.objective) for i in control)


@pytest.mark.parametrize("presolve_stats", [False, True])
@pytest.mark.parametrize("name", backends(lambda c: c.mip_start and c.model == "milp"))
def test_mip_start_vector_with_unknowns(name: str, presolve_stats: bool) -> None:
    model = mixed()
    start = np.array([3.0, np.nan, 1.0, np.nan])  # integers known, continuous unknown
    res = solve_model(name, model, replace(OPTIONS, presolve_stats=presolve_stats), start=start)
    assert res.status is Status.OPTIMAL, res.message
    check_solution(model, res)
    assert res.objective == approx(-1.75)


# ------------------------------------------------------------ settings


@pytest.mark.parametrize("name", backends(MILP))
def test_thread_count_may_change_between_solves(name: str) -> None:
    # HiGHS keeps its first thread count process-wide unless the scheduler is reset
    model = knapsack()
    for threads in (1, 2, 1):
        res = solve_model(name, model, replace(OPTIONS, threads=threads))
        assert res.status is Status.OPTIMAL and res.objective == approx(-18.0), (threads, res.message)


@pytest.mark.parametrize("name", backends())
def test_same_options_same_result(name: str) -> None:
    instance, p, _, _ = _expected("time_windows")
    model = Planner(backend=name).build(instance, p)
    first, second = (solve_model(name, model, replace(OPTIONS, seed=7)) for _ in range(2))
    assert first.status is second.status is Status.OPTIMAL
    assert first.x is not None and second.x is not None
    assert np.array_equal(np.round(first.x, 6), np.round(second.x, 6))
    assert first.nodes == second.nodes


# ------------------------------------------------------ presolve statistics


@pytest.mark.parametrize("name", backends())
def test_presolve_statistics(name: str) -> None:
    instance, p, _, _ = _expected("time_windows")
    with_stats = Planner(backend=name, options=SolveOptions(presolve_stats=True)).solve(instance, p)
    without = Planner(backend=name, options=SolveOptions(presolve_stats=False)).solve(instance, p)
    assert with_stats.status is without.status is Status.OPTIMAL
    assert with_stats.model is not None and without.model is not None
    assert without.model.presolved_rows is None
    stats = (with_stats.model.presolved_rows, with_stats.model.presolved_cols, with_stats.model.presolved_nnz)
    if CAPS[name].presolve_stats:
        assert all(isinstance(v, int) and v >= 0 for v in stats), stats
        assert stats[1] is not None and stats[1] <= with_stats.model.cols
    else:
        assert stats == (None, None, None)


def test_left_after_is_the_limit_less_what_was_spent_but_never_nothing() -> None:
    assert SolveOptions(time_limit=10.0).left_after(2.5) == 7.5
    assert SolveOptions(time_limit=10.0).left_after(0.0) == 10.0
    assert SolveOptions(time_limit=10.0).left_after(12.0) == pytest.approx(0.1)  # 1 % of the limit, > 0
    assert SolveOptions().left_after(5.0) is None  # no limit stays no limit
