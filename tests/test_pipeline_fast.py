"""The factored instantaneous pipeline against the dense one it replaced.

``tests/dense_reference.py`` keeps ``CommandLog.resolve``, ``modify_costs``,
``refuse_newest`` and ``violations`` as they were with dense (n, m) directive
layers.  The fast path (:class:`tasking.commands.recency.PairDirectives`, read
directly by :func:`tasking.allocation.modifiers.modify_costs`) must agree with it exactly on
random logs of every command kind: the dense directives, the modified costs
to the bit, the provenance of every cell, the conflicts, the refused and the
lapsed commands, and the errors.

Also here: every command kind of :mod:`tasking.commands` is handled by every
consumer (issue 20), and an unknown kind is refused by name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np
import pytest
from dense_reference import modify_dense, refuse_dense, resolve_dense, violations_dense
from hypothesis import given
from hypothesis import strategies as st

import tasking.allocation.modifiers as costs_module
from formulations.requirements import AssignReq, ExcludeReq, ForbidReq, GroupReq
from tasking.allocation.modifiers import modify_costs, refuse_newest, violations
from tasking.commands import (
    KINDS,
    AddTask,
    Assign,
    Command,
    CommandError,
    DeleteTask,
    ExcludeSequence,
    Forbid,
    Group,
    Interrupt,
    ModifyTask,
    Prefer,
    Resume,
    UnlockTask,
)
from tasking.commands.recency import (
    EDIT_KINDS,
    RESOLVED_KINDS,
    CommandLog,
    Directives,
    MissionState,
    UnhandledCommandError,
)
from tasking.constraints import DifferentRobots, Precede, RouteLimit, SameRobot
from tasking.instance import Instance, Robot, Task
from tasking.testing.strategies import property_settings

INF = math.inf
FACTORS = (0.25, 0.5, 2.0, 4.0)
TYPES = ("a", "b", "c")


@dataclass(frozen=True)
class Case:
    instance: Any  # an Instance, or a stand-in with what resolve reads
    commands: list[Command]
    done: tuple[str, ...]
    costs: np.ndarray
    assignment: np.ndarray


def _subset(ids: list[str]) -> st.SearchStrategy[tuple[str, ...] | None]:
    return st.none() | st.lists(st.sampled_from(ids), max_size=len(ids), unique=True).map(tuple)


@st.composite
def _command(draw: st.DrawFn, rids: list[str], names: list[str], types: list[str]) -> Command:
    """One command of any kind; ``names`` are the tasks and the done task ids."""
    factor = draw(st.sampled_from(FACTORS))
    hard = draw(st.booleans())
    kind = draw(
        st.sampled_from(
            (
                "forbid",
                "forbid",
                "prefer",
                "prefer",
                "interrupt",
                "resume",
                "assign",
                "assign",
                "group",
                "exclude",
                "precede",
                "same",
                "different",
                "route",
                "edit",
            )
        )
    )
    tasks = _subset(names)
    task_types = st.none() | st.lists(st.sampled_from(types), min_size=1, unique=True).map(tuple)
    if kind == "forbid":
        return Forbid(
            robots=draw(_subset(rids)),
            tasks=draw(tasks),
            task_types=draw(task_types),
            hard=hard,
            factor=factor,
        )
    if kind == "prefer":
        return Prefer(
            robots=draw(_subset(rids)), tasks=draw(tasks), task_types=draw(task_types), factor=factor
        )
    if kind == "interrupt":
        return Interrupt(robot=draw(st.sampled_from(rids)), hard=hard, factor=factor)
    if kind == "resume":
        return Resume(robot=draw(st.sampled_from(rids)))
    if kind == "assign":
        return Assign(
            task=draw(st.sampled_from(names)),
            robot=draw(st.none() | st.sampled_from(rids)),
            within_first=draw(st.none() | st.integers(1, 2)),
            deadline=draw(st.none() | st.sampled_from((5.0, 30.0))),
            hard=draw(st.integers(0, 3)) > 0,  # hard assignments make the conflicts
            factor=factor,
        )
    pair = draw(st.lists(st.sampled_from(names), min_size=2, max_size=2, unique=True))
    many = tuple(draw(st.lists(st.sampled_from(names), min_size=2, max_size=3, unique=True)))
    if kind == "group":
        return Group(
            tasks=many, min_tasks=draw(st.none() | st.integers(1, len(many))), hard=hard, factor=factor
        )
    if kind == "exclude":
        more = draw(st.lists(st.sampled_from(names), min_size=2, max_size=2, unique=True))
        return ExcludeSequence(
            pairs=((pair[0], pair[1]), (more[0], more[1])),
            robots=draw(_subset(rids)),
            hard=hard,
            factor=factor,
        )
    if kind == "precede":
        return Precede(before=pair[0], after=pair[1], lag=draw(st.sampled_from((0.0, 3.0))), hard=hard)
    if kind == "same":
        return SameRobot(tasks=many, hard=hard)
    if kind == "different":
        return DifferentRobots(tasks=many, hard=hard)
    if kind == "route":
        who = st.none() | st.lists(st.sampled_from(rids), min_size=1, unique=True).map(tuple)
        return RouteLimit(robots=draw(who), max_cost=float(draw(st.integers(0, 40))), hard=hard)
    return DeleteTask(task=pair[0])  # a mission edit: resolve leaves it out


@st.composite
def cases(draw: st.DrawFn, max_robots: int = 5, max_tasks: int = 6, max_commands: int = 12) -> Case:
    """A random instance, row-0 costs (some inf), done tasks, and a log of every command kind.

    Stamps are the log positions, or (one draw in three) distinct explicit stamps in
    shuffled issue order, so recency follows the stamps and not the list.
    """
    n = draw(st.integers(1, max_robots))
    m = draw(st.integers(0, max_tasks))
    types = draw(st.lists(st.sampled_from(TYPES), min_size=m, max_size=m))
    vals = draw(st.lists(st.integers(1, 20), min_size=n * m, max_size=n * m))
    C = np.array(vals, dtype=float).reshape(n, m)
    C[
        (C > 16)
        & np.array(draw(st.lists(st.booleans(), min_size=n * m, max_size=n * m)), dtype=bool).reshape(n, m)
    ] = INF
    K = np.full((n, m + 1, m), 5.0)
    K[:, 0, :] = np.where(np.isinf(C), INF, C)
    rids = [f"r{i}" for i in range(n)]
    tids = [f"t{j}" for j in range(m)]
    inst = Instance(
        robots=tuple(Robot(r) for r in rids),
        tasks=tuple(Task(t, types[j]) for j, t in enumerate(tids)),
        costs=K,
    )
    done = tuple(draw(st.lists(st.sampled_from(("d0", "d1", *tids[:1])), unique=True)))
    names = tids + ["d0", "d1"]
    commands = draw(
        st.lists(_command(rids, names, sorted(set(types)) or ["a"]), min_size=0, max_size=max_commands)
    )
    if commands and draw(st.integers(0, 2)) == 0:
        stamps = draw(st.permutations(range(0, 3 * len(commands), 3)))
        commands = [replace(c, stamp=s) for c, s in zip(commands, stamps, strict=True)]
    assignment = np.array(draw(st.lists(st.integers(-1, m - 1), min_size=n, max_size=n)), dtype=np.int64)
    return Case(inst, commands, done, C, assignment)


def _same_directives(fast: Directives, ref: Any) -> None:
    assert fast.labels == ref.labels
    assert fast.lapsed == ref.lapsed
    assert np.array_equal(fast.cost_factor, ref.cost_factor)
    assert np.array_equal(fast.forbidden, ref.forbidden)
    assert np.array_equal(fast.forbid_source, ref.forbid_source)
    assert np.array_equal(fast.interrupted, ref.interrupted)
    assert fast.assignments == ref.assignments
    assert fast.groups == ref.groups
    assert fast.soft_deadlines == ref.soft_deadlines
    assert fast.constraints == ref.constraints
    assert len(fast.exclusions) == len(ref.exclusions)
    for e, r in zip(fast.exclusions, ref.exclusions, strict=True):
        assert e.label == r.label
        assert all(np.array_equal(x, y) for x, y in ((e.robots, r.robots), (e.a, r.a), (e.b, r.b)))
    assert len(fast.pair_factors) == len(ref.pair_factors)
    for pf, pr in zip(fast.pair_factors, ref.pair_factors, strict=True):
        assert pf[3] == pr[3] and all(np.array_equal(x, y) for x, y in zip(pf[:3], pr[:3], strict=True))
    # the point queries agree with the dense arrays they stand for
    n, m = fast.shape
    if n * m:
        ii, jj = np.divmod(np.arange(n * m), m)
        assert np.array_equal(fast.pairs.source_at(ii, jj), ref.forbid_source.ravel())
        assert np.array_equal(fast.pairs.factor_at(ii, jj), ref.cost_factor.ravel())


def check_case(case: Case, cells: int | None = None) -> None:
    """Fast and dense pipelines agree on everything, or raise the same error.

    ``cells``: check ``source_of`` and ``explain`` on that many seeded random cells instead of all.
    """
    log = CommandLog(tuple(case.commands))
    try:
        ref = resolve_dense(log, case.instance, case.done)
    except CommandError as exc:
        with pytest.raises(CommandError) as got:
            log.resolve(case.instance, case.done)
        assert str(got.value) == str(exc)
        return
    fast = log.resolve(case.instance, case.done)
    _same_directives(fast, ref)
    mc, mr = modify_costs(case.costs, fast), modify_dense(case.costs, ref)
    assert np.array_equal(mc.costs, mr.costs)
    assert not mc.costs.flags.writeable
    assert mc.conflicts == mr.conflicts and mc.conflict_sets == mr.conflict_sets
    assert np.array_equal(mc.factor, mr.factor)
    n, m = mc.shape
    every = [(i, j) for i in range(n) for j in range(m)]
    if cells is not None and every:
        every = [every[k] for k in np.random.default_rng(0).choice(len(every), cells)]
    for i, j in every:
        assert mc.source_of(i, j) == mr.source_of(i, j), (i, j)
        assert mc.explain(i, j) == mr.explain(i, j), (i, j)
    assert np.array_equal(mc.source, mr.source)
    assert refuse_newest(case.costs, fast) == refuse_dense(case.costs, ref)
    assert violations(case.assignment, fast) == violations_dense(case.assignment, ref)


@property_settings(max_examples=60)
@given(cases())
def test_fast_pipeline_equals_the_dense_reference(case: Case) -> None:
    check_case(case)


@property_settings(max_examples=60)
@given(cases(max_robots=3, max_tasks=3, max_commands=4))
def test_fast_pipeline_equals_the_dense_reference_on_tiny_logs(case: Case) -> None:
    check_case(case)


class _Team:
    """What resolve reads of an instance (sizes, ids, task types), without n x (m+1) x m matrices."""

    def __init__(self, rids: list[str], tasks: tuple[Task, ...]) -> None:
        self.n, self.m, self.tasks = len(rids), len(tasks), tasks
        self._r = {r: i for i, r in enumerate(rids)}
        self._t = {t.id: j for j, t in enumerate(tasks)}

    def robot_index(self, rid: str) -> int:
        return self._r[rid]

    def task_index(self, tid: str) -> int:
        return self._t[tid]


def _big_case(seed: int, n: int, m: int, k: int) -> Case:
    """A bench-like log (every pair layer, conflicts) on n x m, seeded."""
    rng = np.random.default_rng(seed)
    rids = [f"r{i}" for i in range(n)]
    tids = [f"t{j}" for j in range(m)]
    types = [str(rng.choice(TYPES)) for _ in range(m)]
    C = rng.uniform(1.0, 100.0, (n, m))
    C[rng.random((n, m)) < 0.02] = INF
    inst: Any = _Team(rids, tuple(Task(t, types[j]) for j, t in enumerate(tids)))
    present = sorted(set(types))

    def some(ids: list[str], hi: int) -> tuple[str, ...]:
        size = int(rng.integers(1, min(hi, len(ids)) + 1))
        return tuple(str(x) for x in rng.choice(ids, size, replace=False))

    out: list[Command] = []
    for _ in range(k):
        u = rng.random()
        who = None if rng.random() < 0.3 else some(rids, 4)
        what: dict[str, Any] = (
            {"task_types": (str(rng.choice(present)),)} if rng.random() < 0.5 else {"tasks": some(tids, 6)}
        )
        f = float(rng.choice(FACTORS))
        if u < 0.3:
            out.append(Prefer(robots=who, factor=f, **what))
        elif u < 0.55:
            out.append(Forbid(robots=who, hard=rng.random() < 0.8, factor=f, **what))
        elif u < 0.65:
            out.append(Interrupt(robot=str(rng.choice(rids)), hard=rng.random() < 0.8, factor=f))
        elif u < 0.7:
            out.append(Resume(robot=str(rng.choice(rids))))
        else:
            robot = None if rng.random() < 0.3 else str(rng.choice(rids))
            out.append(Assign(task=str(rng.choice(tids)), robot=robot, hard=rng.random() < 0.9, factor=f))
    return Case(inst, out, (), C, rng.integers(-1, m, n))


@pytest.mark.parametrize(("seed", "n", "m", "k"), [(0, 40, 300, 120), (1, 230, 300, 200), (2, 7, 9, 60)])
def test_fast_pipeline_equals_the_dense_reference_on_bench_like_logs(
    seed: int, n: int, m: int, k: int
) -> None:
    # 230 x 300 spans two row blocks of the cost product (65,536 cells each)
    check_case(_big_case(seed, n, m, k), cells=500)


def test_row_blocks_of_one_row_or_a_few_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    # blocks that split the special rows (per-type layer, soft interrupts) from the plain ones
    for block in (1, 7, 20):
        monkeypatch.setattr(costs_module, "_BLOCK", block)
        for seed in range(12):
            check_case(_big_case(100 + seed, 6, 8, 25))


def test_bad_costs_are_named_in_every_row_block(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(costs_module, "_BLOCK", 4)
    case = _big_case(7, 5, 4, 10)
    d = CommandLog(tuple(case.commands)).resolve(case.instance)
    for value, message in ((0.0, "must be > 0"), (-2.0, "is negative"), (math.nan, "is NaN")):
        for i, j in ((0, 0), (3, 2), (4, 3)):
            C = case.costs.copy()
            C[i, j] = value
            with pytest.raises(ValueError, match=rf"costs\[{i}\]\[{j}\]: .*{message}"):
                modify_costs(C, d)


def test_an_underflowing_product_is_not_a_bad_cost() -> None:
    inst = Instance(robots=(Robot("r0"),), tasks=(Task("t0"), Task("t1")), costs=np.ones((1, 3, 2)))
    d = CommandLog((Prefer(tasks=("t0",), factor=0.001),)).resolve(inst)
    mc = modify_costs(np.array([[5e-324, 1.0]]), d)
    assert mc.costs.tolist() == [[0.0, 1.0]]  # 5e-324 * 0.001 rounds to 0, as the dense product did


def test_directives_stay_factored_until_a_dense_array_is_asked_for() -> None:
    case = _big_case(3, 50, 80, 60)
    d = CommandLog(tuple(case.commands)).resolve(case.instance)
    modify_costs(case.costs, d)
    assert "_dense" not in vars(d)  # modify_costs read the factored layers only
    assert d.forbidden.shape == (50, 80) and "_dense" in vars(d)
    assert not d.forbidden.flags.writeable and not d.cost_factor.flags.writeable


def test_negative_and_huge_stamps_order_commands_like_small_ones() -> None:
    # recency compares log positions: any distinct integer stamps work (the dense layers took
    # stamps below 0 for "no command" and could not hold stamps beyond int32)
    inst = Instance(
        robots=(Robot("r0"), Robot("r1")), tasks=(Task("t0"), Task("t1")), costs=np.ones((2, 3, 2))
    )
    base = [
        Forbid(robots=("r0",), tasks=("t0",)),
        Prefer(robots=("r0",), tasks=("t0", "t1"), factor=2.0),
        Interrupt(robot="r1"),
        Assign(task="t1", robot="r1"),
    ]
    expect = CommandLog(tuple(replace(c, stamp=k) for k, c in enumerate(base))).resolve(inst)
    for shift in (-10, 2**40):
        got = CommandLog(tuple(replace(c, stamp=k + shift) for k, c in enumerate(base))).resolve(inst)
        assert np.array_equal(got.forbidden, expect.forbidden)
        assert np.array_equal(got.cost_factor, expect.cost_factor)
        assert np.array_equal(got.interrupted, expect.interrupted)
        assert [(a.task, a.robots) for a in got.assignments] == [(1, (1,))]


# ----------------------------------------------------------------- every kind, every consumer


def _line(n: int = 2, m: int = 3) -> Instance:
    K = np.ones((n, m + 1, m))
    return Instance(
        robots=tuple(Robot(f"r{i}") for i in range(n)),
        tasks=tuple(Task(f"t{j}", "x") for j in range(m)),
        costs=K,
    )


def _one_of_each() -> dict[type[Command], list[Command]]:
    """Every command kind of tasking.commands, in each of its forms (hard and soft)."""
    return {
        AddTask: [
            AddTask(
                task=Task("t9", "x"),
                costs_from={"r0": [1] * 4, "r1": [1] * 4},
                costs_to={"r0": [1] * 3, "r1": [1] * 3},
            )
        ],
        DeleteTask: [DeleteTask(task="t2")],
        ModifyTask: [ModifyTask(task="t1", set={"revenue": 3.0})],
        UnlockTask: [UnlockTask(task="t1")],
        Assign: [Assign(task="t0", robot="r0"), Assign(task="t0", robot="r0", hard=False)],
        Forbid: [Forbid(robots=("r1",), tasks=("t1",)), Forbid(robots=("r1",), tasks=("t1",), hard=False)],
        Interrupt: [Interrupt(robot="r1"), Interrupt(robot="r1", hard=False)],
        Resume: [Resume(robot="r1")],
        Prefer: [Prefer(tasks=("t2",), factor=0.5)],
        Group: [Group(tasks=("t0", "t1")), Group(tasks=("t0", "t1"), hard=False)],
        ExcludeSequence: [
            ExcludeSequence(pairs=(("t0", "t1"),)),
            ExcludeSequence(pairs=(("t0", "t1"),), hard=False),
        ],
    }


def test_every_command_kind_has_a_consumer() -> None:
    kinds = set(KINDS.values())
    assert kinds == set(_one_of_each())  # the table below covers tasking.commands
    for cls in kinds:
        assert (cls in EDIT_KINDS) != (cls in RESOLVED_KINDS), cls  # exactly one consumer
    assert kinds <= EDIT_KINDS | RESOLVED_KINDS


@pytest.mark.parametrize("cls", sorted(_one_of_each(), key=lambda c: c.kind), ids=lambda c: c.kind)
def test_each_kind_is_handled_by_resolve_apply_edits_and_the_requirements(cls: type[Command]) -> None:
    inst = _line()
    for c in _one_of_each()[cls]:
        log = CommandLog((c,))
        c = log.commands[0]
        edited = log.apply_edits(inst)
        d = log.resolve(edited.instance)
        if cls in EDIT_KINDS:
            # a mission edit changes the mission (or its locks) and steers no allocation
            assert edited.instance is not inst or edited.locks
            assert d.labels == () and not d.has_hard and (d.cost_factor == 1.0).all()
            continue
        with pytest.raises(CommandError, match="is not a mission edit"):
            MissionState(inst).apply(c)
        assert d.labels == (c.label,)
        reqs = d.requirements(d.instance)
        touched = (
            (d.cost_factor != 1.0).any()
            or bool(d.pair_factors)
            or bool(d.soft_deadlines)
            or d.interrupted.any()
        )
        if cls is Resume:  # resume of a robot never interrupted: nothing to do, nothing lapses
            assert reqs == [] and not touched and d.lapsed == ()
        elif getattr(c, "hard", False):
            kind = {Assign: AssignReq, Forbid: ForbidReq, Interrupt: ForbidReq, Group: GroupReq}
            assert [type(r) for r in reqs] == [kind.get(cls, ExcludeReq)]
            assert reqs[0].label == c.label
        else:  # soft forms reach the plan through the costs
            assert reqs == [] and touched, c


@dataclass(frozen=True)
class _Unknown(Command):
    kind: ClassVar[str] = "unknown_kind"


def test_a_kind_without_a_resolution_rule_is_refused_by_name() -> None:
    with pytest.raises(
        UnhandledCommandError, match="'#0 unknown_kind': kind 'unknown_kind' has no resolution"
    ):
        CommandLog((_Unknown(),)).resolve(_line())
    with pytest.raises(CommandError, match="is not a mission edit"):
        MissionState(_line()).apply(replace(_Unknown(), stamp=0))
