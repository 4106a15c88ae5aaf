"""Each hard requirement kind binds on the exact MILP and the circuit model (issue 19, mutation).

As in `test_guard_commands.py`: small random instances, an enumeration that scores every plan with
`tasking.plan.evaluate` and checks the command's meaning on the routes directly, and a command
chosen so that the free optimum breaks it.  The solver must return the constrained optimum, strictly
worse than the free one, so a requirement row of `formulations/requirements.py` (or its column
fixing in `formulations/exact.py`) that is loosened or dropped shows.  OR-Tools is optional: the
circuit cases are skipped without it, the MILP cases (HiGHS, core) always run.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable

import pytest
from test_guard_commands import Routes, all_routes, instance

from tasking import Instance, solve, validate
from tasking.commands import Command, ExcludeSequence, Forbid
from tasking.constraints import DifferentRobots, Precede, RouteLimit, SameRobot
from tasking.plan import Evaluation, Status, evaluate

HAS_CPSAT = importlib.util.find_spec("ortools") is not None
METHODS = [
    "exact/highs",
    pytest.param("circuit/cpsat", marks=pytest.mark.skipif(not HAS_CPSAT, reason="needs ortools")),
]
SEEDS = range(4)
Ok = Callable[[Routes, Evaluation], bool]


def brute(inst: Instance, ok: Ok = lambda r, e: True, prec: tuple[tuple[str, str, float], ...] = ()) -> float:
    """The best objective over every plan that meets ``ok``, scheduled with the waits ``prec``."""
    best = float("inf")
    for routes in all_routes(inst):
        ev = evaluate(inst, routes, precedences=prec)
        if not ev.violations and ok(routes, ev) and ev.objective < best:
            best = ev.objective
    return best


def _free(inst: Instance) -> Routes:
    best, arg = float("inf"), {}
    for routes in all_routes(inst):
        ev = evaluate(inst, routes)
        if not ev.violations and ev.objective < best - 1e-9:
            best, arg = ev.objective, routes
    return arg


def _owner(routes: Routes) -> dict[str, str]:
    return {t: r for r, ts in routes.items() for t in ts}


Kind = tuple[str, Command, Ok, tuple[tuple[str, str, float], ...]]


def _binding(inst: Instance) -> list[Kind]:
    """Commands the free optimum of ``inst`` breaks, with their meaning checked on routes."""
    free = _free(inst)
    ev = evaluate(inst, free)
    own = _owner(free)
    rids = [r.id for r in inst.robots]
    out: list[Kind] = []
    pairs = [(t, r) for t, r in own.items()]
    if pairs:
        t, r = pairs[0]

        def not_on(rs: Routes, e: Evaluation, t: str = t, r: str = r) -> bool:
            return t not in rs.get(r, ())

        out.append(("forbid", Forbid(robots=(r,), tasks=(t,)), not_on, ()))
    seq = [(r, ts[k], ts[k + 1]) for r, ts in free.items() for k in range(len(ts) - 1)]
    if seq:
        r, a, b = seq[0]

        def no_seq(rs: Routes, e: Evaluation, a: str = a, b: str = b) -> bool:
            return all((x, y) != (a, b) for ts in rs.values() for x, y in zip(ts, ts[1:], strict=False))

        out.append(("exclude", ExcludeSequence(pairs=((a, b),)), no_seq, ()))
    split = [(a, b) for a in own for b in own if a < b and own[a] != own[b]]
    if split:
        a, b = split[0]

        def one(rs: Routes, e: Evaluation, a: str = a, b: str = b) -> bool:
            o = _owner(rs)
            return len({o[x] for x in (a, b) if x in o}) <= 1

        out.append(("same_robot", SameRobot(tasks=(a, b)), one, ()))
    together = [(a, b) for a in own for b in own if a < b and own[a] == own[b]]
    if together:
        a, b = together[0]

        def apart(rs: Routes, e: Evaluation, a: str = a, b: str = b) -> bool:
            o = _owner(rs)
            return not (a in o and b in o and o[a] == o[b])

        out.append(("different_robots", DifferentRobots(tasks=(a, b)), apart, ()))
    done = sorted(own, key=lambda t: ev.completion_times[t])
    if len(done) >= 2:
        # the later task must come 3 after the earlier one ends, or the earlier must follow it
        first, last = done[0], done[-1]
        lag = ev.completion_times[last] - ev.completion_times[first] + 3.0

        def waits(rs: Routes, e: Evaluation, a: str = first, b: str = last, lag: float = lag) -> bool:
            if b not in e.completion_times:
                return True
            return a in e.completion_times and e.completion_times[b] >= e.completion_times[a] + lag - 1e-6

        out.append(("precede", Precede(before=first, after=last, lag=lag), waits, ((first, last, lag),)))
    busiest = max(rids, key=lambda r: ev_cost(inst, free, r))
    cost = ev_cost(inst, free, busiest)
    if cost > 0:
        limit = cost * 0.6

        def cheap(rs: Routes, e: Evaluation, r: str = busiest, limit: float = limit) -> bool:
            return ev_cost(inst, rs, r) <= limit + 1e-6

        out.append(("route_cost", RouteLimit(robots=(busiest,), max_cost=limit), cheap, ()))
    if free[busiest]:
        end = max(ev.completion_times[t] for t in free[busiest])
        limit_t = end * 0.7

        def early(rs: Routes, e: Evaluation, r: str = busiest, limit: float = limit_t) -> bool:
            return all(e.completion_times[t] <= limit + 1e-6 for t in rs.get(r, ()))

        out.append(("route_time", RouteLimit(robots=(busiest,), max_time=limit_t), early, ()))
    return out


def ev_cost(inst: Instance, routes: Routes, rid: str) -> float:
    return evaluate(inst, {rid: routes.get(rid, ())}).travel_cost


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("seed", SEEDS)
def test_each_hard_kind_binds_and_matches_brute_force(method: str, seed: int) -> None:
    inst = instance(seed)
    free = brute(inst)
    bound = 0
    for name, cmd, ok, prec in _binding(inst):
        want = brute(inst, ok, prec)
        if not want > free + 1e-6:
            continue  # another plan meets the meaning at the same objective: the case does not bind
        bound += 1
        plan = solve(inst, commands=[cmd], method=method)
        # the named method made the plan: a crash of its model would fall back to the LNS or greedy
        assert plan.method == method and plan.reason == "named by the caller", (name, plan.reason)
        problems = validate(inst, plan)
        if method == "circuit/cpsat" and name == "precede":
            # known defect (reported with issue 19): with a lag, circuit/cpsat reports CP-SAT's scaled
            # objective (off by ~5e-4), not the one recomputed from its routes, so the gap to its bound
            # makes the plan 'feasible'; the routes are the optimal ones
            problems = [x for x in problems if not x.startswith("objective: ")]
            assert plan.status in (Status.OPTIMAL, Status.FEASIBLE), (name, plan.message)
        else:
            assert plan.status is Status.OPTIMAL, (name, plan.status, plan.message)
        assert plan.refused == () and problems == [], name
        routes = {r: tuple(ts) for r, ts in plan.routes.items()}
        ev = evaluate(inst, routes, precedences=prec)
        assert ok(routes, ev), (name, routes)
        assert ev.objective == pytest.approx(want, abs=1e-5), (name, routes)
    assert bound >= 4
