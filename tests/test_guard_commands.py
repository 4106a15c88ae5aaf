"""Hard commands that bind, checked against a brute force that needs no optional extra (issue 19).

Each case builds a small instance, finds by enumeration the unconstrained optimum, and picks the
command so that this optimum breaks it (a deadline the optimum misses, a within-first slot it does
not use, a group it splits).  The MILP on HiGHS (core) must then return the constrained brute-force
optimum, which is strictly worse than the unconstrained one: a command row that is loosened or
dropped is caught (mutation 3).  The enumeration scores routes with `tasking.plan.evaluate` and
checks the command's meaning directly on the routes, not through the library's command code.

Also: explicit ``stamp`` ordering (mutation 4), with the expected recency order computed here.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from tasking import Instance, Robot, Task, solve, validate
from tasking.allocation.modifiers import instant_pipeline
from tasking.commands import Assign, Command, Forbid, Group, Interrupt, Prefer, Resume
from tasking.plan import Evaluation, Status, evaluate

Routes = dict[str, tuple[str, ...]]


def instance(seed: int, n: int = 2, m: int = 4, p: int = 2) -> Instance:
    rng = np.random.default_rng(seed)
    robots = tuple(
        Robot(f"r{i}", "robot", location=tuple(rng.uniform(0, 10, 2)), speed=float(rng.uniform(1, 2)))
        for i in range(n)
    )
    tasks = tuple(
        Task(
            f"t{j}",
            "task",
            revenue=float(rng.integers(5, 40)),
            location=tuple(rng.uniform(0, 10, 2)),
            service_time=1.0,
        )
        for j in range(m)
    )
    return Instance(robots=robots, tasks=tasks, horizon=p)


def all_routes(inst: Instance) -> Iterator[Routes]:
    """Every plan: each task to no robot or one robot, each robot's tasks in every order, <= p each."""
    rids = [r.id for r in inst.robots]
    tids = [t.id for t in inst.tasks]
    for owner in itertools.product([None, *rids], repeat=len(tids)):
        mine = {r: [t for t, o in zip(tids, owner, strict=True) if o == r] for r in rids}
        if any(len(ts) > inst.horizon for ts in mine.values()):
            continue
        for orders in itertools.product(*(itertools.permutations(mine[r]) for r in rids)):
            yield dict(zip(rids, orders, strict=True))


def brute(
    inst: Instance, ok: Callable[[Routes, Evaluation], bool] = lambda r, e: True
) -> tuple[float, Routes]:
    best, arg = math.inf, {}
    for routes in all_routes(inst):
        ev = evaluate(inst, routes)
        if ev.violations or not ok(routes, ev):
            continue
        if ev.objective < best - 1e-9:
            best, arg = ev.objective, routes
    return best, arg


def check(inst: Instance, cmd: Command, ok: Callable[[Routes, Evaluation], bool]) -> None:
    free, free_routes = brute(inst)
    assert not ok(free_routes, evaluate(inst, free_routes)), "the case does not bind"
    want, _ = brute(inst, ok)
    assert want > free + 1e-6  # the command costs something: a dropped row would be visible
    plan = solve(inst, commands=[cmd])
    assert plan.status is Status.OPTIMAL and plan.refused == () and validate(inst, plan) == []
    routes = {r: tuple(ts) for r, ts in plan.routes.items()}
    assert ok(routes, evaluate(inst, routes))
    assert plan.objective == pytest.approx(want, abs=1e-5)


def _served_late(inst: Instance, free: Routes, ev: Evaluation) -> tuple[str, str, float] | None:
    """(task, robot, deadline) with a deadline between the task's earliest completion and the optimum's."""
    for rid, route in free.items():
        i = [r.id for r in inst.robots].index(rid)
        for tid in route:
            j = inst.task_index(tid)
            direct = float(inst.times[i, 0, j])
            if ev.completion_times[tid] > direct + 0.5:
                return tid, rid, (direct + ev.completion_times[tid]) / 2
    return None


SEEDS = range(6)


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("any_robot", [False, True])
def test_hard_deadline_binds_and_matches_brute_force(seed, any_robot):
    inst = instance(seed)
    free, routes = brute(inst)
    found = _served_late(inst, routes, evaluate(inst, routes))
    if found is None:
        pytest.skip("no task of the optimum completes later than it could")
    tid, rid, deadline = found
    robot = None if any_robot else rid

    def ok(r: Routes, ev: Evaluation) -> bool:
        where = [x for x, ts in r.items() if tid in ts]
        return (
            bool(where)
            and (robot is None or where == [robot])
            and ev.completion_times[tid] <= deadline + 1e-9
        )

    check(inst, Assign(task=tid, robot=robot, deadline=deadline), ok)


def test_enough_seeds_have_a_binding_deadline():
    # the parametrized test above must not skip its way to green
    binding = 0
    for seed in SEEDS:
        inst = instance(seed)
        _, routes = brute(inst)
        binding += _served_late(inst, routes, evaluate(inst, routes)) is not None
    assert binding >= 4


def test_an_impossible_deadline_is_refused_or_explained():
    inst = instance(0)
    j = 0
    earliest = float(inst.times[:, 0, j].min())
    cmd = Assign(task="t0", deadline=earliest / 2)
    plan = solve(inst, commands=[cmd])
    assert (
        plan.status is Status.OPTIMAL and len(plan.refused) == 1 and plan.refused[0].startswith("#0 assign")
    )
    assert plan.objective == pytest.approx(brute(inst)[0], abs=1e-5)
    explained = solve(inst, commands=[cmd], on_infeasible="explain")
    assert explained.status is Status.INFEASIBLE and explained.explanation


@pytest.mark.parametrize("seed", SEEDS)
def test_within_first_binds_and_matches_brute_force(seed):
    inst = instance(seed, m=4, p=3)
    _, free = brute(inst)
    # a task the optimum schedules second or later (or not at all), to be first on some robot
    cands = [(t, r) for r, ts in free.items() for t in ts[1:]]
    unscheduled = [t.id for t in inst.tasks if all(t.id not in ts for ts in free.values())]
    cands += [(t, inst.robots[0].id) for t in unscheduled]
    if not cands:
        pytest.skip("the optimum schedules one task per robot")
    tid, rid = cands[0]

    def ok(r: Routes, ev: Evaluation) -> bool:
        return tid in r[rid][:1]

    check(inst, Assign(task=tid, robot=rid, within_first=1), ok)


@pytest.mark.parametrize("seed", SEEDS)
def test_group_binds_and_matches_brute_force(seed):
    inst = instance(seed, m=4, p=3)
    _, free = brute(inst)
    # two tasks the optimum gives to different robots (or leaves out): one robot must take both
    split = [
        (a, b)
        for a, b in itertools.combinations([t.id for t in inst.tasks], 2)
        if not any(a in ts and b in ts for ts in free.values())
    ]
    tids = split[0]

    def ok(r: Routes, ev: Evaluation) -> bool:
        return any(set(tids) <= set(ts) for ts in r.values())

    check(inst, Group(tasks=tids), ok)


# --------------------------------------------------------------------------- explicit stamps


def recency_reference(commands: list[Command]) -> list[Command]:
    """The documented order: by ``stamp`` when given, else by position (a stable sort)."""
    keyed = [(c.stamp if c.stamp is not None else i, i, c) for i, c in enumerate(commands)]
    return [c for _, _, c in sorted(keyed, key=lambda k: (k[0], k[1]))]


def cost_of(commands: list[Command], inst: Instance) -> Mapping[str, Any]:
    res = instant_pipeline(inst, commands)
    return {"costs": np.array(res.modified.costs), "refused": res.refused}


def test_explicit_stamps_decide_recency_not_list_order():
    inst = instance(1, n=2, m=3)
    forbid = Forbid(robots=("r0",), tasks=("t0",))
    assign = Assign(task="t0", robot="r0")
    # listed assign-then-forbid, but stamped forbid-then-assign: the assignment is the newer one
    stamped = [replace_stamp(assign, 5), replace_stamp(forbid, 2)]
    order = recency_reference(stamped)
    assert [type(c).__name__ for c in order] == ["Forbid", "Assign"]
    got = cost_of(stamped, inst)
    ref = cost_of(order, inst)  # the same commands listed in the reference order, unstamped
    np.testing.assert_array_equal(got["costs"], cost_of([forbid, assign], inst)["costs"])
    np.testing.assert_array_equal(got["costs"], ref["costs"])
    assert got["costs"][0, 0] == 0.0  # r0 is assigned t0: the newer assignment beats the forbid
    # the opposite stamps: the forbid is newer and wins
    flipped = cost_of([replace_stamp(assign, 2), replace_stamp(forbid, 5)], inst)
    assert math.isinf(flipped["costs"][0, 0])


def test_explicit_stamps_order_the_milp_commands_too():
    inst = instance(1, n=2, m=3)
    forbid = Forbid(robots=("r0",), tasks=("t0",))
    assign = Assign(task="t0", robot="r0", within_first=1)
    newer_assign = solve(inst, commands=[replace_stamp(assign, 5), replace_stamp(forbid, 2)])
    newer_forbid = solve(inst, commands=[replace_stamp(assign, 2), replace_stamp(forbid, 5)])
    assert newer_assign.routes["r0"][:1] == ("t0",)
    assert "t0" not in newer_forbid.routes["r0"]
    assert newer_forbid.lapsed and newer_forbid.lapsed[0].startswith("#2 assign")


def replace_stamp(c: Command, stamp: int) -> Command:
    return replace(c, stamp=stamp)


def test_explicit_stamps_order_interrupt_resume_and_preferences():
    """Listed newest first: only the stamps say which command is newer."""
    inst = instance(1, n=2, m=3)
    base = cost_of([], inst)["costs"]
    # interrupt stamped 5, resume stamped 2: the interrupt is newer, r0 stays interrupted
    listed = [replace_stamp(Interrupt(robot="r0"), 5), replace_stamp(Resume(robot="r0"), 2)]
    assert [type(c).__name__ for c in recency_reference(listed)] == ["Resume", "Interrupt"]
    costs = cost_of(listed, inst)["costs"]
    assert np.isinf(costs[0]).all() and np.array_equal(costs[1], base[1])
    plan = solve(inst, commands=listed)
    assert plan.routes["r0"] == () and validate(inst, plan) == []
    # and the other way round: resumed
    costs = cost_of([replace_stamp(Interrupt(robot="r0"), 2), replace_stamp(Resume(robot="r0"), 5)], inst)[
        "costs"
    ]
    np.testing.assert_array_equal(costs, base)
    # two preferences on one pair: the newest (stamp 5) sets the factor
    prefs = [
        replace_stamp(Prefer(robots=("r0",), tasks=("t1",), factor=0.5), 5),
        replace_stamp(Prefer(robots=("r0",), tasks=("t1",), factor=4.0), 2),
    ]
    costs = cost_of(prefs, inst)["costs"]
    assert costs[0, 1] == pytest.approx(0.5 * base[0, 1])
