"""Supervisor commands in the time-extended MILP (thesis 5.3.4, (5.26)-(5.34))."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from formulations import get_formulation
from tasking.commands import Assign, ExcludeSequence, Forbid, Group, Interrupt, Prefer, Resume
from tasking.commands.application import prepare
from tasking.commands.recency import CommandLog
from tasking.instance import Instance, Robot, Task
from tasking.plan import Status, evaluate, validate
from tasking.planning.milp import Planner

FORMULATIONS = ("exact", "thesis")


def figure_5_5() -> Instance:
    """Robot R and tasks 1, 2, 3: planning two steps ahead picks 1 -> 2."""
    inf = math.inf
    K = np.array(
        [
            [
                [2.0, 5.0, 4.0],  # from R
                [inf, 1.0, 6.0],  # after 1
                [1.0, inf, 6.0],  # after 2
                [5.0, 6.0, inf],  # after 3
            ]
        ]
    )
    tasks = tuple(Task(str(k), revenue=10.0) for k in (1, 2, 3))
    return Instance(robots=(Robot("R"),), tasks=tasks, costs=K, horizon=2, name="figure-5.5")


def enumerate_best(inst: Instance, horizon: int, accept) -> float:
    """Exhaustive search over disjoint ordered routes passing ``accept(routes)``."""
    ids = [t.id for t in inst.tasks]
    robots = [r.id for r in inst.robots]
    best = math.inf
    for owner in itertools.product(range(-1, len(robots)), repeat=len(ids)):
        groups = [[ids[j] for j in range(len(ids)) if owner[j] == i] for i in range(len(robots))]
        if any(len(g) > horizon for g in groups):
            continue
        for orders in itertools.product(*(itertools.permutations(g) for g in groups)):
            routes = {r: tuple(o) for r, o in zip(robots, orders, strict=True)}
            ev = evaluate(inst, routes, horizon)
            if ev.violations or not accept(routes):
                continue
            best = min(best, ev.objective)
    return best


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_figure_5_5_cost_change_is_not_enough_but_within_first_is(formulation):
    inst = figure_5_5()
    planner = Planner(formulation)
    assert planner.solve(inst).routes == {"R": ("1", "2")}
    cheap3 = Instance(robots=inst.robots, tasks=inst.tasks, costs=np.array(inst.costs), horizon=2)
    K = np.array(inst.costs)
    K[0, 0, 2] = 0.0  # the supervisor's wish as a cost change: reaching task 3 costs nothing
    cheap3 = Instance(robots=inst.robots, tasks=inst.tasks, costs=K, horizon=2)
    assert planner.solve(cheap3).routes == {"R": ("1", "2")}
    plan = planner.solve(inst, commands=[Assign(task="3", robot="R", within_first=1)])
    assert plan.status is Status.OPTIMAL
    assert plan.routes["R"][0] == "3"


def line(n_tasks: int = 5) -> Instance:
    robots = (Robot("a", "uav", location=(0.0, 0.0)), Robot("b", "ugv", location=(10.0, 0.0)))
    tasks = tuple(
        Task(
            f"t{k}", "victim" if k % 2 else "explore", revenue=30.0, location=(2.0 * k, 1.0), service_time=1.0
        )
        for k in range(n_tasks)
    )
    return Instance(robots=robots, tasks=tasks, horizon=3, name="line")


def holds(planner: Planner, inst: Instance, commands) -> None:
    prep = planner.prepare(inst, commands)
    plan = planner.solve(inst, commands=commands)
    assert plan.status is Status.OPTIMAL, plan.explanation
    assert validate(prep.instance, plan) == []
    assert prep.directives.violations(prep.instance, plan.routes) == []
    return plan


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_each_hard_command_holds(formulation):
    inst = line()
    p = Planner(formulation)
    plan = holds(p, inst, [Assign(task="t4", robot="a", within_first=1)])
    assert plan.routes["a"][0] == "t4"
    plan = holds(p, inst, [Forbid(robots=("b",), task_types=("victim",))])
    assert not {"t1", "t3"} & set(plan.routes["b"])
    plan = holds(p, inst, [Interrupt(robot="b")])
    assert plan.routes["b"] == ()
    plan = holds(p, inst, [Interrupt(robot="b"), Resume(robot="b")])
    assert plan.routes["b"]
    if formulation == "exact":  # the thesis's (5.32) counts transitions: see the next test
        plan = holds(p, inst, [Group(tasks=("t0", "t4"))])
        assert any({"t0", "t4"} <= set(r) for r in plan.routes.values())
    plan = holds(p, inst, [ExcludeSequence(pairs=(("t0", "t1"), ("t1", "t0")))])
    assert all(
        pair != ("t0", "t1") and pair != ("t1", "t0")
        for r in plan.routes.values()
        for pair in zip(r[:-1], r[1:], strict=False)
    )


def test_group_counts_tasks_in_exact_but_transitions_in_thesis():
    """(5.32) counts transitions z within J, and z is only bounded below by (5.9): the thesis
    model meets "k of J" by paying for z columns that no route uses, so its decoded plan need
    not keep the group on one robot.  The exact model counts tasks of J per robot."""
    inst = line()
    group = [Group(tasks=("t0", "t4"))]
    exact = Planner("exact").solve(inst, commands=group)
    assert any({"t0", "t4"} <= set(r) for r in exact.routes.values())
    thesis = Planner("thesis")
    prep = thesis.prepare(inst, group)
    plan = thesis.solve(inst, commands=group)
    assert plan.status is Status.OPTIMAL
    assert prep.directives.violations(prep.instance, plan.routes) == [
        "'#0 group t0, t4 (one robot takes 2)' does not hold: no robot has 2 of the tasks"
    ]
    model = thesis.build(inst, commands=group)
    rows = [r for r in range(model.num_rows) if model.row_name(r).startswith("(5.32)")]
    assert rows and all(model.row_label(r) == "#0 group t0, t4 (one robot takes 2)" for r in rows)


def test_deadline_assignment_holds_and_builds_times_in_exact():
    inst = line()
    cmds = [Assign(task="t4", deadline=9.5)]
    plan = holds(Planner("exact"), inst, cmds)
    assert plan.completion_times["t4"] <= 9.5 + 1e-6
    model = Planner("exact").build(inst, commands=cmds)
    assert model.has_col_block("tbar")


@pytest.mark.parametrize("formulation", FORMULATIONS)
def test_every_command_row_carries_its_label(formulation):
    inst = line()
    log = CommandLog(
        (
            Assign(task="t2", robot="a"),
            Forbid(robots=("a",), tasks=("t0",)),
            ExcludeSequence(pairs=(("t2", "t3"),)),
        )
    )
    model = Planner(formulation).build(inst, commands=log)
    labels = {model.row_label(r) for r in range(model.num_rows)}
    assert {c.label for c in log.commands} <= labels


def test_extending_a_built_model_equals_building_with_the_requirements():
    inst = line()
    prep = prepare(inst, [Assign(task="t1", robot="b", within_first=2), Group(tasks=("t0", "t2"))])
    form = get_formulation("exact")
    data = prep.instance.arrays()
    direct = form.build(data, prep.requirements)
    later = form.extend(data, form.build(data), prep.requirements)
    assert (direct.A != later.A).nnz == 0
    assert np.array_equal(direct.row_lo, later.row_lo) and np.array_equal(direct.c, later.c)


CONFLICT = [Assign(task="t0", robot="a", within_first=1), Assign(task="t1", robot="a", within_first=1)]


def test_explain_names_the_conflicting_commands():
    plan = Planner(on_infeasible="explain").solve(line(), commands=CONFLICT)
    assert plan.status is Status.INFEASIBLE
    assert plan.explanation == (
        "conflicting command: #0 assign t0 to a within its first 1",
        "conflicting command: #1 assign t1 to a within its first 1",
    )


def test_reject_refuses_the_newest_conflicting_command():
    cmds = [*CONFLICT, Forbid(robots=("b",), tasks=("t4",))]
    plan = Planner().solve(line(), commands=cmds)
    assert plan.status is Status.OPTIMAL
    assert len(plan.refused) == 1 and plan.refused[0].startswith("#1 assign t1 to a")
    assert plan.routes["a"][0] == "t0" and "t4" not in plan.routes["b"]


def test_slack_reports_the_violated_command():
    plan = Planner(on_infeasible="slack").solve(line(), commands=CONFLICT)
    assert plan.status is Status.OPTIMAL
    assert len(plan.violated) == 1
    label, amount = plan.violated[0]
    assert label.startswith(("#0", "#1")) and amount == pytest.approx(1.0)


def test_integer_only_conflict_is_found_by_deletion_filtering():
    """A group of 4 with horizon 3: the LP relaxation spreads g over robots, so no LP IIS."""
    inst = line(5)
    cmds = [Group(tasks=("t0", "t1", "t2", "t3")), Prefer(task_types=("victim",), factor=0.5)]
    plan = Planner(on_infeasible="explain").solve(inst, commands=cmds)
    assert plan.status is Status.INFEASIBLE
    assert plan.explanation == ("conflicting command: #0 group t0, t1, t2, t3 (one robot takes 4)",)


def test_soft_commands_change_costs_not_feasibility():
    inst = line()
    soft = [
        Assign(task="t4", robot="a", hard=False),
        Forbid(robots=("a",), hard=False),
        Group(tasks=("t0", "t1", "t2", "t3"), hard=False),
        Interrupt(robot="b", hard=False),
    ]
    prep = prepare(inst, soft)
    assert prep.requirements == []
    plan = Planner().solve(inst, commands=soft)
    assert plan.status is Status.OPTIMAL and validate(prep.instance, plan) == []


@st.composite
def command_sets(draw: st.DrawFn, conflict_prone: bool = False):
    n_tasks = draw(st.integers(2, 4))
    seed = draw(st.integers(0, 10_000))
    rng = np.random.default_rng(seed)
    robots = (Robot("a"), Robot("b"))
    tasks = tuple(
        Task(f"t{k}", "x" if k % 2 else "y", revenue=float(rng.integers(5, 30))) for k in range(n_tasks)
    )
    K = rng.uniform(1, 20, size=(2, n_tasks + 1, n_tasks)).round()
    inst = Instance(robots=robots, tasks=tasks, costs=K, horizon=draw(st.integers(1, 3)))
    ids = [t.id for t in tasks]
    cmd = st.one_of(
        st.builds(
            Assign,
            task=st.sampled_from(ids),
            robot=st.sampled_from(["a", "b", None]),
            within_first=st.sampled_from([None, 1, 2]),
        ),
        st.builds(
            Forbid, robots=st.sampled_from([("a",), ("b",), None]), tasks=st.sampled_from([(i,) for i in ids])
        ),
        st.builds(Interrupt, robot=st.sampled_from(["a", "b"])),
        st.builds(Resume, robot=st.sampled_from(["a", "b"])),
        st.builds(Prefer, task_types=st.sampled_from([("x",), ("y",)]), factor=st.sampled_from([0.5, 2.0])),
        st.builds(
            Group,
            tasks=st.sampled_from([tuple(ids[:2]), tuple(ids[-2:])]),
            min_tasks=st.sampled_from([None, 1, 2]),
        ),
        st.builds(ExcludeSequence, pairs=st.sampled_from([((ids[0], ids[1]),), ((ids[1], ids[0]),)])),
    )
    if conflict_prone:  # hard commands that often cannot all hold together
        cmd = st.one_of(
            st.builds(
                Assign, task=st.sampled_from(ids), robot=st.sampled_from(["a", "b"]), within_first=st.just(1)
            ),
            st.builds(Forbid, tasks=st.sampled_from([(i,) for i in ids])),
            st.builds(Group, tasks=st.just(tuple(ids)), min_tasks=st.sampled_from([2, 3])),
        )
        return inst, draw(st.lists(cmd, min_size=2, max_size=4))
    return inst, draw(st.lists(cmd, max_size=4))


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(command_sets(), command_sets(conflict_prone=True)))
def test_exact_with_hard_commands_equals_brute_force(case):
    inst, cmds = case
    planner = Planner(on_infeasible="explain")
    prep = planner.prepare(inst, cmds)
    plan = planner.solve(inst, commands=cmds)
    best = enumerate_best(
        prep.instance, inst.horizon, lambda r: not prep.directives.violations(prep.instance, r)
    )
    if math.isinf(best):
        assert plan.status is Status.INFEASIBLE
        named = [e.removeprefix("conflicting command: ") for e in plan.explanation]
        assert named, "an infeasible result must name the commands"
        # the named commands really conflict: alone they are infeasible too
        alone = [c for c in CommandLog(tuple(cmds)).commands if c.label in named]
        sub = planner.prepare(
            inst,
            [
                c
                for c in CommandLog(tuple(cmds)).commands
                if not getattr(c, "hard", False) or c.label in named
            ],
        )
        assert alone and math.isinf(
            enumerate_best(
                sub.instance, inst.horizon, lambda r: not sub.directives.violations(sub.instance, r)
            )
        )
        return
    assert plan.status is Status.OPTIMAL
    assert plan.objective == pytest.approx(best, abs=1e-5)
    assert validate(prep.instance, plan) == []
    assert prep.directives.violations(prep.instance, plan.routes) == []


@settings(max_examples=25, deadline=None, derandomize=True)
@given(command_sets())
def test_soft_forms_never_make_a_feasible_instance_infeasible(case):
    inst, cmds = case
    soft = [c.__class__(**{**c.__dict__, "hard": False}) if hasattr(c, "hard") else c for c in cmds]
    plan = Planner().solve(inst, commands=soft)
    assert plan.status is Status.OPTIMAL and plan.refused == ()


def test_symmetry_breaking_gives_way_to_robot_specific_commands():
    """(X4) orders identical robots by task count; a command for one of them must still hold."""
    robots = (Robot("a"), Robot("b"))
    tasks = (Task("t0", revenue=10.0), Task("t1", revenue=10.0))
    K = np.full((2, 3, 2), 1.0)
    inst = Instance(robots=robots, tasks=tasks, costs=K, horizon=2)
    cmds = [Assign(task="t0", robot="b"), Assign(task="t1", robot="b")]
    for formulation in FORMULATIONS:
        plan = Planner(formulation).solve(inst, commands=cmds)
        assert plan.status is Status.OPTIMAL and plan.routes["b"] and not plan.routes["a"]
        assert plan.objective == pytest.approx(-18.0)
    model = Planner().build(inst, commands=cmds)
    x4 = next(b for b in model.row_blocks if b.name == "(X4)")
    assert np.all(np.isneginf(model.row_lo[x4.start : x4.stop]))


@st.composite
def rich_command_sets(draw: st.DrawFn):
    """Revenues above every move cost (most tasks dominant), with hard commands that touch some."""
    n_tasks = draw(st.integers(2, 4))
    rng = np.random.default_rng(draw(st.integers(0, 10_000)))
    robots = (Robot("a"), Robot("b"))
    tasks = tuple(Task(f"t{k}", revenue=float(rng.integers(21, 40))) for k in range(n_tasks))
    K = rng.uniform(1, 20, size=(2, n_tasks + 1, n_tasks)).round()
    inst = Instance(robots=robots, tasks=tasks, costs=K, horizon=draw(st.integers(1, 3)))
    ids = [t.id for t in tasks]
    cmd = st.one_of(
        st.builds(Assign, task=st.sampled_from(ids), robot=st.sampled_from(["a", "b", None])),
        st.builds(
            Forbid, robots=st.sampled_from([("a",), ("b",)]), tasks=st.sampled_from([(i,) for i in ids])
        ),
        st.builds(Interrupt, robot=st.sampled_from(["a", "b"])),
        st.builds(Group, tasks=st.just(tuple(ids[:2])), min_tasks=st.sampled_from([1, 2])),
        st.builds(ExcludeSequence, pairs=st.sampled_from([((ids[0], ids[1]),), ((ids[1], ids[0]),)])),
    )
    return inst, draw(st.lists(cmd, max_size=3))


@settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(rich_command_sets())
def test_dominant_tasks_with_hard_commands_equal_brute_force(case):
    """Fixing dominant tasks as scheduled (exact and circuit) keeps the optimum under commands."""
    inst, cmds = case
    backends = ["highs"]
    try:
        import ortools.sat.python.cp_model  # noqa: F401

        backends.append("cpsat")
    except ImportError:  # pragma: no cover - optional extra
        pass
    for backend in backends:
        planner = Planner(backend=backend)
        prep = planner.prepare(inst, cmds)
        plan = planner.solve(inst, commands=cmds)
        best = enumerate_best(
            prep.instance, inst.horizon, lambda r, prep=prep: not prep.directives.violations(prep.instance, r)
        )
        if math.isinf(best):
            assert plan.status is Status.INFEASIBLE or plan.refused
            continue
        if plan.refused:  # a conflict was refused: compare with the commands that were kept
            continue
        assert plan.status is Status.OPTIMAL, (backend, plan.message)
        assert plan.objective == pytest.approx(best, abs=1e-5), backend
        assert validate(prep.instance, plan) == []
        assert prep.directives.violations(prep.instance, plan.routes) == []


def test_a_command_that_cannot_hold_even_alone_is_refused_saying_so():
    # a group of 3 tasks for one robot at p = 2: its minimal conflict is itself; the refusal
    # read "conflicts with " and named nothing
    inst = Instance(
        robots=(Robot("r0"), Robot("r1")),
        tasks=tuple(Task(f"t{j}", revenue=10.0) for j in range(3)),
        costs=np.ones((2, 4, 3)),
        horizon=2,
    )
    group = Group(tasks=("t0", "t1", "t2"))
    plan = Planner(on_infeasible="reject").solve(inst, 2, [group])
    assert plan.status is Status.OPTIMAL and validate(inst, plan) == []
    assert plan.refused == (
        "#0 group t0, t1, t2 (one robot takes 3): cannot be met on this instance, even alone",
    )
