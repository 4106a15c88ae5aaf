"""Constraint objects: the protocol, the new kinds on every method, and the property-test kit."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from formulations.requirements import LinearReq, RequirementFormError, Term
from tasking import Instance, Robot, Task
from tasking.commands import (
    Assign,
    CommandError,
    Forbid,
    command_from_dict,
    command_to_dict,
    commands_from_json,
)
from tasking.commands.application import prepare
from tasking.constraints import (
    Constraint,
    DifferentRobots,
    Precede,
    RouteLimit,
    SameRobot,
    UnsupportedConstraintError,
)
from tasking.plan import Status, evaluate, validate
from tasking.planning.lns import lns_plan
from tasking.planning.milp import Planner
from tasking.testing import check_constraint, reference
from tasking.testing.strategies import command_sets, property_settings, small_instances


def line() -> Instance:
    """Robot a at 0, robot b at 10; t1 at 9 (b's), t2 at 1 (a's), t3 at 5."""
    return Instance(
        robots=(Robot("a", location=(0, 0)), Robot("b", location=(10, 0))),
        tasks=(
            Task("t1", revenue=50, location=(9, 0)),
            Task("t2", revenue=50, location=(1, 0)),
            Task("t3", revenue=50, location=(5, 0)),
        ),
        horizon=2,
        alpha_idle=1.0,
    )


def solved(backend: str, inst: Instance, cmds: Sequence[Any], policy: str = "reject") -> Any:
    pl = Planner(backend=backend, on_infeasible=policy)  # type: ignore[arg-type]
    plan = pl.solve(inst, commands=cmds)
    prep = pl.prepare(inst, cmds)
    dropped = {r.split(": ")[0] for r in plan.refused} | {lab for lab, _ in plan.violated}
    live = [c for c in prep.directives.all_constraints if c.label not in dropped]
    assert validate(prep.instance, plan, constraints=live) == []
    return plan


# ------------------------------------------------------------------ precedence semantics


def test_precedence_wait_is_idle_and_delays_later_tasks() -> None:
    inst = line()
    routes = {"a": ("t2", "t3"), "b": ("t1",)}
    free = evaluate(inst, routes)
    ev = evaluate(inst, routes, precedences=[("t1", "t2", 3.0)])
    assert free.completion_times["t2"] == 1.0
    assert ev.completion_times["t1"] == 1.0 and ev.completion_times["t2"] == 4.0  # waits for t1 + 3
    assert ev.idle["t2"] == 3.0
    assert ev.completion_times["t3"] == free.completion_times["t3"] + 3.0  # the wait delays a's later task
    assert ev.objective == pytest.approx(free.objective + 3.0)  # alpha_idle = 1
    assert ev.violations == ()


def test_cyclic_waits_are_a_violation() -> None:
    inst = line()
    ev = evaluate(inst, {"a": ("t2", "t3"), "b": ("t1",)}, precedences=[("t3", "t1", 0.0), ("t1", "t2", 0.0)])
    assert any("cyclic waits" in v for v in ev.violations)


@pytest.mark.parametrize("backend", ["highs", "scip", "cpsat"])
def test_precedence_across_robots_on_every_exact_method(backend: str) -> None:
    inst = line()
    plan = solved(backend, inst, [Precede(before="t1", after="t2", lag=3)])
    ref = reference(inst, None, [Precede(before="t1", after="t2", lag=3)])
    assert plan.status is Status.OPTIMAL
    assert plan.objective == pytest.approx(ref.value)
    assert plan.completion_times["t2"] >= plan.completion_times["t1"] + 3 - 1e-6
    assert plan.precedences == (("t1", "t2", 3.0),)


def test_precedence_lapses_when_before_is_done() -> None:
    inst = line()
    plan = Planner().solve(inst, commands=[Precede(before="t9", after="t2")], done=["t9"])
    assert plan.status is Status.OPTIMAL and plan.lapsed == ("#0 t9 before t2: task t9 is done",)


@pytest.mark.parametrize("backend", ["highs", "cpsat"])
def test_precedence_cycle_is_explained_and_refused(backend: str) -> None:
    inst = line()
    cmds = [Precede(before="t1", after="t2"), Assign(task="t3"), Precede(before="t2", after="t1", lag=1)]
    plan = Planner(backend=backend, on_infeasible="explain").solve(inst, commands=cmds)
    assert plan.status is Status.INFEASIBLE
    assert plan.explanation == (
        "conflicting command: #0 t1 before t2",
        "conflicting command: #2 t2 before t1 by at least 1",
    )
    refused = solved(backend, inst, cmds)
    assert refused.status is Status.OPTIMAL
    assert refused.refused == ("#2 t2 before t1 by at least 1: conflicts with #0 t1 before t2",)


def test_soft_precedence_is_reported_with_its_penalty() -> None:
    inst = line()
    # t2 is forced without t1 (t1 forbidden to both robots): the soft precedence is violated once
    cmds = [
        Forbid(tasks=("t1",)),
        Assign(task="t2"),
        Precede(before="t1", after="t2", hard=False, penalty=7.0),
    ]
    plan = solved("highs", inst, cmds)
    assert plan.violated == (("#2 t1 before t2 (soft)", pytest.approx(1.0)),)
    ref = reference(inst, None, cmds)
    assert plan.objective + 7.0 == pytest.approx(ref.value)


# ------------------------------------------------------------------ the other kinds, by hand


@pytest.mark.parametrize("backend", ["highs", "scip", "cpsat"])
@pytest.mark.parametrize(
    "command",
    [
        SameRobot(tasks=("t1", "t2")),
        DifferentRobots(tasks=("t2", "t3")),
        RouteLimit(max_cost=6),
        RouteLimit(robots=("b",), max_time=1),
        SameRobot(tasks=("t1", "t2", "t3"), hard=False, penalty=5.0),
        RouteLimit(max_cost=2, hard=False, penalty=3.0),
    ],
)
def test_kinds_match_the_reference(backend: str, command: Any) -> None:
    inst = line()
    plan = solved(backend, inst, [command])
    ref = reference(inst, None, [command])
    assert plan.status is Status.OPTIMAL
    assert plan.objective + ref.penalty(plan.routes) == pytest.approx(ref.value)


def test_infeasible_route_limit_is_slackened_by_label() -> None:
    inst = line()
    cmds = [Assign(task="t1", robot="a"), RouteLimit(robots=("a",), max_cost=8.5)]
    assert Planner().solve(inst, commands=cmds).refused == (
        "#1 limit a: travel <= 8.5: conflicts with #0 assign t1 to a",
    )
    plan = solved("highs", inst, cmds, policy="slack")
    assert plan.status is Status.OPTIMAL
    assert [lab for lab, _ in plan.violated] == ["#1 limit a: travel <= 8.5"]
    assert plan.violated[0][1] == pytest.approx(0.5)  # a travels 9 to t1


# ------------------------------------------------------------------ command files


@pytest.mark.parametrize(
    "data",
    [
        {"kind": "precede", "before": "t1", "after": "t2", "lag": 2},
        {"kind": "same_robot", "tasks": ["t1", "t2"], "hard": False, "penalty": 5},
        {"kind": "different_robots", "tasks": ["t1", "t2", "t3"]},
        {"kind": "route_limit", "robots": ["a"], "max_cost": 10, "max_time": 30},
        {"kind": "route_limit", "max_time": 30, "stamp": 4},
    ],
)
def test_command_files_round_trip(data: dict[str, Any]) -> None:
    cmd = command_from_dict(data)
    again = command_from_dict(json.loads(json.dumps(command_to_dict(cmd))))
    assert again == cmd


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"kind": "precede", "before": "t1"}, "commands[0].after"),
        ({"kind": "precede", "before": "t1", "after": "t1"}, "commands[0].after"),
        ({"kind": "precede", "before": "t1", "after": "t2", "lag": -1}, "commands[0].lag"),
        ({"kind": "same_robot", "tasks": ["t1"]}, "commands[0].tasks"),
        ({"kind": "different_robots", "tasks": "t1"}, "commands[0].tasks"),
        ({"kind": "route_limit", "robots": ["a"]}, "commands[0].max_cost"),
        ({"kind": "route_limit", "max_cost": 1, "speed": 3}, "commands[0].speed"),
        ({"kind": "route_limit", "max_cost": 1, "hard": "yes"}, "commands[0].hard"),
        ({"kind": "same_robot", "tasks": ["t1", "t2"], "penalty": 0}, "commands[0].penalty"),
    ],
)
def test_bad_command_files_name_the_field(data: dict[str, Any], field: str) -> None:
    with pytest.raises(CommandError) as err:
        commands_from_json([data])
    assert err.value.field == field


def test_unknown_ids_in_constraints_are_errors() -> None:
    with pytest.raises(CommandError, match="unknown task 'zz'"):
        Planner().solve(line(), commands=[DifferentRobots(tasks=("t1", "zz"))])
    with pytest.raises(CommandError, match="unknown robot 'c'"):
        Planner().solve(line(), commands=[RouteLimit(robots=("c",), max_cost=1)])


# ------------------------------------------------------------------ a user's constraint, outside tasking


@dataclass(frozen=True)
class AtMost(Constraint):
    """Robot ``robot`` does at most ``most`` of ``tasks`` (a user's constraint, not in the package)."""

    kind: ClassVar[str] = "at_most"
    robot: str = ""
    tasks: tuple[str, ...] = ()
    most: int = 1

    def describe(self) -> str:
        return f"{self.robot} does at most {self.most} of {', '.join(self.tasks)}"

    def task_ids(self) -> tuple[str, ...]:
        return self.tasks

    def robot_ids(self) -> tuple[str, ...]:
        return (self.robot,)

    def check(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> list[str]:
        n = sum(1 for t in routes.get(self.robot, ()) if t in self.tasks)
        return [f"'{self.label}' does not hold: {n} tasks"] if n > self.most else []

    def violation(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> float:
        return float(max(0, sum(1 for t in routes.get(self.robot, ()) if t in self.tasks) - self.most))

    def requirements(self, instance: Instance) -> list[LinearReq]:
        i = instance.robot_index(self.robot)
        terms = tuple(Term("visit", instance.task_index(t), robot=i) for t in self.tasks)
        return [LinearReq(self.label, rows=((terms, -math.inf, float(self.most)),), slack=self.slack)]


@dataclass(frozen=True)
class CheckOnly(Constraint):
    """A user's constraint with a plan check only: t1 is never a robot's last task."""

    kind: ClassVar[str] = "not_last"

    def check(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> list[str]:
        return [f"'{self.label}': t1 is last" for r in routes.values() if r and r[-1] == "t1"]


@pytest.mark.parametrize("backend", ["highs", "scip", "cpsat"])
def test_user_constraint_solves_on_every_exact_method(backend: str) -> None:
    inst = line()
    cmd = AtMost(robot="a", tasks=("t1", "t2", "t3"), most=0)
    assert "t2" in solved(backend, inst, []).routes["a"]  # the constraint binds
    plan = solved(backend, inst, [cmd])
    assert plan.routes["a"] == ()
    assert plan.objective == pytest.approx(reference(inst, None, [cmd]).value)
    soft = AtMost(robot="a", tasks=("t1", "t2", "t3"), most=0, hard=False, penalty=1.0)
    cheap = solved(backend, inst, [soft])
    assert cheap.violated == ((soft.label if soft.stamp is not None else "#0 " + soft.describe(), 1.0),)


def test_user_constraint_with_the_lns() -> None:
    inst = line()
    cmd = AtMost(robot="a", tasks=("t2", "t3"), most=1)
    plan = lns_plan(inst, commands=[cmd], time_limit=0.0)
    assert cmd.check(inst, plan.routes, evaluate(inst, plan.routes)) == []
    last = lns_plan(inst, commands=[CheckOnly()], time_limit=0.0)
    assert all(not r or r[-1] != "t1" for r in last.routes.values())


def test_a_method_that_cannot_enforce_says_so_before_solving() -> None:
    with pytest.raises(
        UnsupportedConstraintError, match=r"'#0 not_last': .*methods that can: lns, portfolio"
    ):
        Planner().solve(line(), commands=[CheckOnly()])
    with pytest.raises(RequirementFormError, match="use the 'exact' formulation"):
        Planner(formulation="thesis").solve(line(), commands=[Precede(before="t1", after="t2")])


def test_user_constraint_passes_the_kit() -> None:
    def factory(instance: Instance, draw: Any) -> list[Any]:
        robot = draw(st.sampled_from([r.id for r in instance.robots]))
        tasks = draw(
            st.lists(st.sampled_from([t.id for t in instance.tasks]), min_size=1, max_size=3, unique=True)
        )
        return [
            AtMost(robot=robot, tasks=tuple(tasks), most=draw(st.integers(0, 1)), hard=draw(st.booleans()))
        ]

    check_constraint(factory, methods=("highs", "scip", "cpsat", "lns"), max_examples=10)


def test_the_kit_catches_a_wrong_translation() -> None:
    @dataclass(frozen=True)
    class Wrong(AtMost):
        def requirements(self, instance: Instance) -> list[LinearReq]:  # one too many allowed
            return [replace_rows(r) for r in super().requirements(instance)]

    def replace_rows(r: LinearReq) -> LinearReq:
        ((terms, lo, hi),) = r.rows
        return LinearReq(r.label, rows=((terms, lo, hi + 1),), slack=r.slack)

    def factory(instance: Instance) -> list[Any]:
        return [Wrong(robot="r0", tasks=tuple(t.id for t in instance.tasks), most=0)]

    with pytest.raises(AssertionError, match="does not hold"):
        check_constraint(factory, methods=("highs",), max_examples=20)


# ------------------------------------------------------------------ properties over random mixes


@pytest.mark.parametrize("backend", ["highs", "scip", "cpsat"])
def test_exact_methods_agree_with_brute_force_on_random_mixes(backend: str) -> None:
    check_constraint(lambda inst, draw: draw(command_sets(inst)), methods=(backend,), max_examples=40)


def test_lns_plans_meet_every_hard_kind() -> None:
    check_constraint(lambda inst, draw: draw(command_sets(inst)), methods=("lns",), max_examples=40)


@property_settings(max_examples=40)
@given(small_instances(min_tasks=2), st.data())
def test_explanations_are_minimal_and_really_conflicting(inst: Instance, data: st.DataObject) -> None:
    cmds = data.draw(command_sets(inst))
    ref = reference(inst, None, cmds)
    plan = Planner(on_infeasible="explain").solve(inst, commands=cmds)
    assert (plan.status is Status.INFEASIBLE) == (not ref.feasible)
    if ref.feasible:
        return
    labels = [e.removeprefix("conflicting command: ") for e in plan.explanation]
    assert labels and not ref.feasible_with(labels)  # really conflicting
    for lab in labels:  # minimal: without any one of them the rest can hold
        assert ref.feasible_with([x for x in labels if x != lab])


def test_lns_refuses_a_cycle_instead_of_returning_it() -> None:
    # a hard precedence on the LNS with a cycle: refused by the search, not returned broken
    inst = line()
    with pytest.raises(ValueError, match="no plan meeting the hard commands"):
        lns_plan(
            inst,
            commands=[
                Assign(task="t1"),
                Precede(before="t1", after="t2"),
                Precede(before="t2", after="t1", lag=1),
            ],
            time_limit=0.0,
        )


def test_route_limit_pairs_mask() -> None:
    inst = line()
    mask = RouteLimit(robots=("a",), max_cost=5).pair_limits(inst)
    assert mask.tolist() == [[True, False, False], [False, False, False]]
    assert np.asarray(mask).dtype == bool


def test_readme_user_constraint_and_testing_sections_run_together(monkeypatch: pytest.MonkeyPatch) -> None:
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "tutorials" / "constraint.md").read_text()  # moved from the README
    example = next(b for b in re.findall(r"```python\n(.*?)```", text, flags=re.S) if "class AtMost" in b)
    kit = next(b for b in re.findall(r"```python\n(.*?)```", text, flags=re.S) if "check_constraint(" in b)
    assert len(kit.strip().splitlines()) <= 10
    monkeypatch.chdir(root)
    exec(compile(example + "\n" + kit, "README.md", "exec"), {})


# ------------------------------------------------------------------ other methods


def test_instant_pipeline_gives_each_kind_its_one_task_meaning() -> None:
    from tasking.allocation.modifiers import instant_pipeline, violations

    inst = line()
    ids = ([r.id for r in inst.robots], [t.id for t in inst.tasks])
    res = instant_pipeline(inst, [Precede(before="t1", after="t2"), RouteLimit(robots=("a",), max_cost=5)])
    C = res.modified.costs
    assert np.isinf(C[:, 1]).all()  # t2 waits for t1, which is not done
    assert np.isinf(C[0, 0]) and C[0, 2] == 5.0  # a cannot reach t1 within 5; t3 costs exactly 5
    assert res.modified.explain(0, 0) == "#1 limit a: travel <= 5"
    assert violations([-1, 1], res.directives, *ids) == (
        "'#0 t1 before t2' does not hold: t2 is planned without t1",
    )
    same = instant_pipeline(inst, [SameRobot(tasks=("t1", "t2")), DifferentRobots(tasks=("t1", "t2"))])
    assert np.array_equal(same.modified.costs, inst.costs[:, 0, :])  # neither has a cost form
    assert violations([1, 0], same.directives, *ids) == (
        "'#0 t1, t2 on one robot' does not hold: its tasks are on 2 robots",
    )
    soft = instant_pipeline(inst, [RouteLimit(robots=("a",), max_cost=5, hard=False, penalty=2.0)])
    assert soft.modified.costs[0, 0] == 9.0 + 2.0 * 4.0


def test_colgen_refuses_constraint_objects_by_name() -> None:
    from tasking.planning.colgen import colgen_plan

    with pytest.raises(
        UnsupportedConstraintError, match=r"'#0 t1 before t2': colgen cannot enforce it \(a precedence"
    ):
        colgen_plan(line(), commands=[Precede(before="t1", after="t2")], time_limit=5)
    with pytest.raises(UnsupportedConstraintError, match="methods that can: exact, circuit, lns, portfolio"):
        colgen_plan(line(), commands=[Precede(before="t2", after="t1", hard=False)], time_limit=5)


@pytest.mark.parametrize("peer", ["ortools", "pyvrp"])
def test_peers_translate_what_they_can_and_list_the_rest(peer: str) -> None:
    from tasking.planning.peers import peer_available, solve_peer

    if not peer_available(peer):
        pytest.skip(f"{peer} not installed")
    inst = line()
    cmds = [
        Precede(before="t1", after="t2", lag=3),
        RouteLimit(robots=("a",), max_time=6),
        SameRobot(tasks=("t1", "t3")),
    ]
    res = solve_peer(peer, inst, commands=cmds, time_limit=1.0)
    prep = prepare(inst, cmds)
    untranslated = {u.split(": ")[0] for u in res.untranslated}
    expected = {"#0 t1 before t2 by at least 3", "#2 t1, t3 on one robot"} if peer == "pyvrp" else set()
    assert untranslated == expected
    assert res.plan.status.has_plan
    live = [c for c in prep.directives.all_constraints if c.label not in untranslated]
    assert validate(prep.instance, res.plan, constraints=live) == []
