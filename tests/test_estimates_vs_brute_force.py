"""The LNS and colgen on time windows against brute force: the estimated lateness of unscheduled tasks.

The library objective charges every unscheduled task with a finite ``t_max`` the lateness it would
have if the robot that reaches it soonest took it next.  Giving a robot a task then moves the
estimates of the other tasks (that robot reaches them later, or from elsewhere), so an insertion
valued by its route alone can look worse than it is, and the set-partitioning value over routes
(which leaves the estimates out) can look better than a plan is.  On
``generate("time_windows", 2, 5, 4)`` both once returned the empty plan (42.55) where the optimum
is 23.81.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tasking.commands.application import prepare
from tasking.families import generate
from tasking.instance import Instance, Robot, Task
from tasking.plan import Status, evaluate, validate
from tasking.planning.colgen import colgen_plan
from tasking.planning.lns import _feasible_prefix, _Problem, lns_plan
from tasking.testing.brute_force import brute_force
from tasking.testing.strategies import time_window_instances


@st.composite
def plane_windows(draw: st.DrawFn, max_robots: int = 2, max_tasks: int = 5) -> Instance:
    """Robots and tasks at points of a grid, costs and times the distances, windows, lateness charged.

    Distances keep the triangle inequality, as the shipped families do: no task is worth taking
    only as a stepping stone to others (the LNS, a heuristic, is not asked to find such detours).
    """
    n = draw(st.integers(1, max_robots))
    m = draw(st.integers(1, max_tasks))
    coord = st.tuples(st.integers(0, 10), st.integers(0, 10))
    at = np.array([draw(coord) for _ in range(n + m)], dtype=np.float64)
    robots, places = at[:n], at[n:]
    d_start = np.linalg.norm(robots[:, None, :] - places[None, :, :], axis=2)  # (n, m)
    d_tasks = np.linalg.norm(places[:, None, :] - places[None, :, :], axis=2)  # (m, m)
    K = np.concatenate([d_start[:, None, :], np.broadcast_to(d_tasks, (n, m, m))], axis=1)
    tasks = []
    for j in range(m):
        t_min = float(draw(st.integers(0, 12)))
        width = draw(st.one_of(st.none(), st.integers(0, 12)))
        tasks.append(
            Task(
                f"t{j}",
                revenue=float(draw(st.integers(0, 25))),
                t_min=t_min,
                t_max=math.inf if width is None else t_min + width,
            )
        )
    return Instance(
        robots=tuple(Robot(f"r{i}") for i in range(n)),
        tasks=tuple(tasks),
        costs=K,
        t_now=0.0,
        alpha_idle=float(draw(st.sampled_from([0, 1]))),
        alpha_late=float(draw(st.sampled_from([5, 50, 100]))),
        horizon=draw(st.integers(1, 4)),
        name="plane-tw",
    )


class FakeClock:
    """One 'second' per reading: a time limit is an iteration budget."""

    def __init__(self) -> None:
        self.t = itertools.count()

    def __call__(self) -> float:
        return float(next(self.t))


def lns(inst: Instance, ticks: int = 200, seed: int = 0) -> float:
    plan = lns_plan(inst, time_limit=ticks, seed=seed, clock=FakeClock())
    assert validate(inst, plan) == []
    return evaluate(inst, plan.routes, inst.horizon).objective


def colgen(inst: Instance) -> tuple[Status, float, float]:
    plan = colgen_plan(inst, clock=FakeClock())  # no time limit: to the proof
    assert validate(inst, plan) == []
    return plan.status, evaluate(inst, plan.routes, inst.horizon).objective, plan.bound


def test_the_reported_instance() -> None:
    inst = generate("time_windows", 2, 5, 4)
    best, _ = brute_force(inst)
    assert best == pytest.approx(23.807513609, abs=1e-6)
    assert evaluate(inst, {r.id: () for r in inst.robots}, inst.horizon).objective > best + 10
    assert lns(inst) == pytest.approx(best, abs=1e-6)
    status, obj, bound = colgen(inst)
    assert status is Status.OPTIMAL
    assert obj == pytest.approx(best, abs=1e-6)
    assert bound == pytest.approx(best, abs=1e-6)


@pytest.mark.parametrize("seed", [0, 3])  # 3: the optimum needs a pair that only pays together
def test_the_family_at_two_by_five(seed: int) -> None:
    inst = generate("time_windows", 2, 5, seed)
    best, _ = brute_force(inst)
    assert lns(inst) == pytest.approx(best, abs=1e-6)
    status, obj, _ = colgen(inst)
    assert status is Status.OPTIMAL
    assert obj == pytest.approx(best, abs=1e-6)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=time_window_instances(max_robots=2, max_tasks=5, max_horizon=3))
def test_colgen_proves_the_brute_force_optimum(inst: Instance) -> None:
    best, _ = brute_force(inst)
    status, obj, bound = colgen(inst)
    assert status is Status.OPTIMAL  # tiny instances: always proven without a time limit
    assert obj == pytest.approx(best, rel=1e-9, abs=1e-6)
    assert bound <= best + 1e-6


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=plane_windows())
def test_lns_reaches_the_brute_force_optimum(inst: Instance) -> None:
    # 300 iterations: 200 of 200 drawn instances reached the optimum (120 iterations: 148 of 150)
    best, _ = brute_force(inst)
    assert lns(inst, 300) == pytest.approx(best, rel=1e-9, abs=1e-6)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inst=time_window_instances(max_robots=3, max_tasks=6, max_horizon=3, min_tasks=1))
def test_insertion_values_are_whole_objective_changes(inst: Instance) -> None:
    # what repair prices (route cost + change of every estimate) equals the change of the objective
    prep = prepare(inst, None)
    pb = _Problem(prep.instance, None, prep.directives)
    rng = np.random.default_rng(0)
    routes = [_feasible_prefix(pb, i, ()) for i in range(pb.n)]
    for j in rng.permutation(pb.m)[: pb.m // 2].tolist():
        for i in rng.permutation(pb.n).tolist():
            r = pb.route(i, (*routes[i].tasks, j))
            if r is not None:
                routes[i] = r
                break
    base = pb.total(routes)[0]
    U, soon, total = pb._est_state(routes)
    cand = np.flatnonzero(~pb.scheduled(routes)).astype(np.int64)
    for i, r in enumerate(routes):
        costs, ends = pb._full(i, r)
        value = costs[cand] + pb._est_change(i, r, cand, ends[cand], U, soon, total)
        for k, j in enumerate(cand.tolist()):
            for pos in range(len(r.tasks) + 1):
                new = pb.route(i, (*r.tasks[:pos], j, *r.tasks[pos:]))
                if new is None or not np.isfinite(costs[j, pos]):
                    continue
                trial = list(routes)
                trial[i] = new
                assert value[k, pos] == pytest.approx(pb.total(trial)[0] - base, abs=1e-6)
