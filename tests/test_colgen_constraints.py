"""Column generation under supervisor constraints: route rules against the brute-force reference.

Random small instances (with and without time windows) get random mixes of
the kinds colgen enforces (same robot, different robots, route limits, hard
or soft, and hard assign/forbid/exclude-sequence, conflicting ones
included).  Against :func:`tasking.testing.reference`: an infeasible mix is
reported ``INFEASIBLE``; otherwise every plan passes the validator with
every constraint in force, its value (objective plus soft penalties) is
never below the optimum, the bound is never NaN nor above it, and a plan
called optimal reaches it.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tasking.commands import Assign, Command, ExcludeSequence, Forbid
from tasking.constraints import (
    Constraint,
    DifferentRobots,
    Precede,
    RouteLimit,
    SameRobot,
    UnsupportedConstraintError,
)
from tasking.families import generate
from tasking.instance import Instance
from tasking.plan import Status, validate
from tasking.planning.colgen import colgen_plan
from tasking.testing.brute_force import is_separable, reference
from tasking.testing.strategies import command_sets, property_settings, small_instances

KINDS = ("assign", "forbid", "exclude_sequence", "same_robot", "different_robots", "route_limit")


def check_against_reference(instance: Instance, commands: list[Command]) -> None:
    ref = reference(instance, None, commands)
    plan = colgen_plan(instance, commands=commands)
    if not ref.feasible:
        assert plan.status is Status.INFEASIBLE, (plan.status, dict(plan.routes), plan.message)
        assert not any(plan.routes.values()) and "infeasible" in plan.message
        return
    assert plan.status.has_plan, (plan.status, plan.message)
    assert validate(ref.prepared, plan, constraints=ref.constraints) == []
    value = plan.objective + ref.penalty(plan.routes)
    tol = 1e-6 * max(1.0, abs(ref.value)) + 1e-5
    assert value >= ref.value - tol
    assert not math.isnan(plan.bound) and plan.bound <= ref.value + tol, (plan.bound, ref.value)
    if is_separable(ref.prepared):  # the set-partitioning value is the objective: colgen proves it
        assert plan.status is Status.OPTIMAL, plan.message
    if plan.status is Status.OPTIMAL:
        assert value == pytest.approx(ref.value, rel=1e-6, abs=1e-5), (dict(plan.routes), ref.routes)
    soft = {c.label for c in ref.constraints if not c.hard}
    assert {lab for lab, _ in plan.violated} <= soft


@property_settings(25)
@given(small_instances(min_tasks=2), st.data())
def test_route_kinds_match_the_brute_force(instance: Instance, data: st.DataObject) -> None:
    check_against_reference(instance, data.draw(command_sets(instance, kinds=KINDS)))


@property_settings(8)
@given(small_instances(min_tasks=3, windows=True), st.data())
def test_soft_kinds_with_time_windows_match_the_brute_force(instance: Instance, data: st.DataObject) -> None:
    tasks = [t.id for t in instance.tasks]
    many = st.lists(st.sampled_from(tasks), min_size=2, max_size=3, unique=True).map(tuple)
    commands: list[Command] = [
        SameRobot(tasks=data.draw(many), hard=False, penalty=float(data.draw(st.integers(1, 30)))),
        DifferentRobots(tasks=data.draw(many), hard=False, penalty=float(data.draw(st.integers(1, 30)))),
        RouteLimit(
            max_cost=float(data.draw(st.integers(0, 30))),
            max_time=float(data.draw(st.integers(0, 40))),
            hard=False,
            penalty=float(data.draw(st.integers(1, 5))),
        ),
    ]
    check_against_reference(instance, commands)


@pytest.mark.parametrize("seed", [0, 1])
def test_larger_mixes_match_cpsat(seed: int) -> None:
    pytest.importorskip("ortools.sat.python.cp_model")
    from tasking.planning.backends import SolveOptions
    from tasking.planning.milp import Planner

    inst = generate("time_windows", 3, 8, seed)
    ids = [t.id for t in inst.tasks]
    commands: list[Command] = [
        SameRobot(tasks=(ids[0], ids[1], ids[2])),
        DifferentRobots(tasks=(ids[3], ids[4], ids[5])),
        RouteLimit(robots=("r1",), max_cost=40.0),
        RouteLimit(max_time=60.0, hard=False, penalty=2.0),
        SameRobot(tasks=(ids[6], ids[7]), hard=False, penalty=5.0),
        Forbid(robots=("r2",), tasks=(ids[3],)),
        Assign(task=ids[4], robot="r2"),
        ExcludeSequence(pairs=((ids[0], ids[1]),)),
    ]
    ours = colgen_plan(inst, commands=commands)
    opts = SolveOptions(presolve_stats=False, mip_rel_gap=0.0, threads=1, seed=0)
    planner = Planner("circuit", "cpsat", opts)
    ref = planner.solve(inst, commands=commands)
    prep = planner.prepare(inst, commands)
    assert ref.status is Status.OPTIMAL and ours.status is Status.OPTIMAL, ours.message
    assert validate(prep.instance, ours, constraints=prep.directives.all_constraints) == []
    penalty = dict(ours.violated)
    value = ours.objective + sum(c.penalty * penalty.get(c.label, 0.0) for c in prep.directives.constraints)
    ref_value = ref.objective + sum(
        c.penalty * dict(ref.violated).get(c.label, 0.0) for c in prep.directives.constraints
    )
    assert value == pytest.approx(ref_value, rel=1e-7, abs=1e-5)
    assert ours.bound == pytest.approx(value, rel=1e-9, abs=1e-6)


def _line() -> Instance:
    return generate("uniform", 2, 4, 0)


class _Clock:
    """Counts readings: colgen reads it once before the commands are translated, then while solving."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self) -> float:
        self.calls += 1
        return float(self.calls)


@pytest.mark.parametrize(
    "commands",
    [
        [Precede(before="t1", after="t2")],
        [
            SameRobot(tasks=("t1", "t2")),
            RouteLimit(max_cost=50.0),
            Precede(before="t3", after="t4", hard=False),
        ],
    ],
)
def test_precedence_is_refused_by_name_before_solving(commands: list[Command]) -> None:
    clock = _Clock()
    words = next(c.describe() for c in commands if isinstance(c, Precede))
    with pytest.raises(UnsupportedConstraintError) as err:
        colgen_plan(_line(), commands=commands, clock=clock)
    msg = str(err.value)
    assert re.match(rf"'#\d+ {re.escape(words)}': colgen cannot enforce it \(a precedence couples", msg), msg
    assert msg.endswith("methods that can: exact, circuit, lns, portfolio")
    assert clock.calls == 1  # nothing was solved


@dataclass(frozen=True)
class _Odd(Constraint):
    """A user's constraint with only a plan check: robot r1 takes an odd number of tasks."""

    kind: ClassVar[str] = "odd"

    def check(self, instance: Instance, routes: object, evaluation: object) -> list[str]:
        return []


def test_a_constraint_without_route_rules_is_refused_naming_the_methods() -> None:
    with pytest.raises(
        UnsupportedConstraintError, match=r"it has no route rules.*methods that can: lns, portfolio"
    ):
        colgen_plan(_line(), commands=[_Odd()])


@pytest.mark.parametrize(
    "make",
    [
        lambda: [Assign(task="t1", robot="r1"), RouteLimit(robots=("r1",), max_cost=0.0)],
        lambda: [
            SameRobot(tasks=("t1", "t2")),
            DifferentRobots(tasks=("t1", "t2")),
            Assign(task="t1"),
            Assign(task="t2"),
        ],
        lambda: [
            Assign(task="t1", robot="r1", within_first=1),
            Assign(task="t2", robot="r1", within_first=1),
        ],
    ],
)
def test_infeasible_mixes_are_reported(make: Callable[[], list[Command]]) -> None:
    plan = colgen_plan(_line(), commands=make())
    assert plan.status is Status.INFEASIBLE and not any(plan.routes.values())
    assert plan.message.startswith("proven infeasible")


def test_soft_kinds_report_their_violation() -> None:
    inst = _line()
    commands: list[Command] = [
        DifferentRobots(tasks=("t1", "t2", "t3", "t4"), hard=False, penalty=0.01),
        RouteLimit(max_cost=0.0, hard=False, penalty=0.01),
    ]
    plan = colgen_plan(inst, commands=commands)
    ref = reference(inst, None, commands)
    assert plan.status is Status.OPTIMAL
    got = dict(plan.violated)
    assert got and set(got) <= {c.label for c in ref.constraints}
    assert plan.objective + ref.penalty(plan.routes) == pytest.approx(ref.value, abs=1e-6)
