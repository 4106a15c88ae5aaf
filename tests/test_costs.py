"""The instantaneous cost-modifier stage (thesis 5.3.3, Figure 5.4) against a slow reference.

``reference_costs`` below recomputes the modified costs cell by cell straight
from the commands, following the recency rules of the ``tasking.commands.recency``
module docstring and the README ("Recency, on pairs only") and the Figure
5.4 hierarchy documented in ``tasking.allocation.modifiers``;
it shares no code with ``CommandLog.resolve`` or ``modify_costs``.
``random_log`` draws valid instances and command logs directly (no
filtering).  ``test_allocators`` imports both.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tasking.allocation.allocators import ALLOCATOR_NAMES, get_allocator
from tasking.allocation.modifiers import (
    ModifiedCosts,
    instant_costs,
    instant_pipeline,
    modify_costs,
    refuse_newest,
    violations,
)
from tasking.commands import Assign, Command, Forbid, Interrupt, Prefer, Resume
from tasking.commands.recency import CommandLog, Directives
from tasking.instance import Instance, Robot, Task

INF = math.inf
FACTORS = (0.25, 0.5, 2.0, 4.0)


@dataclass
class Reference:
    values: np.ndarray
    source: np.ndarray
    labels: tuple[str, ...]
    holding: list[tuple[int, int, frozenset[int]]]  # (label index, task, robots where it holds)
    lapsed: list[int]  # label indices of hard assignments that hold nowhere


def _robots(inst: Instance, ids: tuple[str, ...] | None) -> set[int]:
    return set(range(inst.n)) if ids is None else {inst.robot_index(r) for r in ids}


def _tasks(
    inst: Instance, ids: tuple[str, ...] | None, types: tuple[str, ...] | None, done: set[str]
) -> set[int]:
    if ids is None and types is None:
        return set(range(inst.m))
    out = {inst.task_index(t) for t in (ids or ()) if t not in done}
    out |= {j for j, t in enumerate(inst.tasks) if t.type in (types or ())}
    return out


def reference_costs(
    inst: Instance, commands: list[Command], costs: np.ndarray, done: set[str] | None = None
) -> Reference:
    """Cell-by-cell modified costs and deciding command (label index, -1 for none)."""
    done = done or set()
    cmds = CommandLog(tuple(commands)).allocation_commands  # stamped, oldest first
    labels = tuple(c.label for c in cmds)
    n, m = inst.n, inst.m

    def covered(c: Command) -> set[tuple[int, int]]:
        if isinstance(c, Forbid | Prefer):
            return set(itertools.product(_robots(inst, c.robots), _tasks(inst, c.tasks, c.task_types, done)))
        if isinstance(c, Assign) and c.task not in done:
            return set(
                itertools.product(_robots(inst, (c.robot,) if c.robot else None), [inst.task_index(c.task)])
            )
        return set()

    cover = [covered(c) for c in cmds]
    # per pair: newest preference (prefer, soft forbid, soft assign) and newest hard forbid
    pref_stamp = np.full((n, m), -1)
    pref_factor = np.ones((n, m))
    forbid_stamp = np.full((n, m), -1)
    forbid_lab = np.full((n, m), -1)
    for i, j in itertools.product(range(n), range(m)):
        for pos, c in enumerate(cmds):
            if (i, j) not in cover[pos]:
                continue
            soft = isinstance(c, Prefer) or not getattr(c, "hard", True)
            if soft:
                pref_stamp[i, j], pref_factor[i, j] = c.stamp, c.factor
            elif isinstance(c, Forbid):
                forbid_stamp[i, j], forbid_lab[i, j] = c.stamp, pos
    forbid_active = (forbid_stamp >= 0) & (forbid_stamp > pref_stamp)
    # per robot: the interrupt in force (resume cancels it) and the soft interrupt factor
    int_stamp = np.full(n, -1)
    int_ever = np.full(n, -1)  # the newest hard interrupt, resumed or not
    int_lab = np.full(n, -1)
    soft_int = np.ones(n)
    for pos, c in enumerate(cmds):
        if isinstance(c, Interrupt):
            i = inst.robot_index(c.robot)
            if c.hard:
                int_stamp[i], int_lab[i], int_ever[i] = c.stamp, pos, c.stamp
            else:  # a newer soft interrupt replaces a hard one (README, recency)
                soft_int[i] = c.factor
                int_stamp[i], int_lab[i] = -1, -1
        elif isinstance(c, Resume):
            i = inst.robot_index(c.robot)
            int_stamp[i], int_lab[i], soft_int[i] = -1, -1, 1.0
    # hard assignments hold on a robot when newer than every hard forbid of the pair and every hard
    # interrupt of the robot: one that replaced the assignment stays replaced, even once lifted again
    # by a newer preference or resume (README, "Recency, on pairs only")
    holding: list[tuple[int, int, frozenset[int]]] = []
    lapsed: list[int] = []
    for pos, c in enumerate(cmds):
        if not (isinstance(c, Assign) and c.hard) or c.task in done:
            continue
        j = inst.task_index(c.task)
        targets = _robots(inst, (c.robot,) if c.robot else None)
        holds = frozenset(i for i in targets if c.stamp > forbid_stamp[i, j] and c.stamp > int_ever[i])
        if holds:
            holding.append((pos, j, holds))
        else:
            lapsed.append(pos)
    values = np.empty((n, m))
    source = np.full((n, m), -1)
    for i, j in itertools.product(range(n), range(m)):
        override = any(q == j and i in h for _, q, h in holding)
        forbidden = (forbid_active[i, j] or int_stamp[i] >= 0) and not override
        f_src = forbid_lab[i, j] if forbid_active[i, j] else int_lab[i]
        on_task = [pos for pos, q, _ in holding if q == j]
        excluders = [pos for pos, q, h in holding if q == j and i not in h]
        binders = [pos for pos, q, h in holding if h == {i} and q != j]
        if forbidden and int_stamp[i] >= 0:  # 1. autonomy
            values[i, j], source[i, j] = INF, f_src
        elif on_task or binders:  # 2. fixed assignment
            if excluders or binders:
                values[i, j], source[i, j] = INF, max(excluders + binders)
            else:
                values[i, j] = 0.0 if math.isfinite(costs[i, j]) else INF
                source[i, j] = max(on_task)
        elif forbidden:  # 3. forbidden
            values[i, j], source[i, j] = INF, f_src
        else:  # 4. preferences
            values[i, j] = costs[i, j] * pref_factor[i, j] * soft_int[i]
    return Reference(values, source, labels, holding, lapsed)


def feasible(ref_values: np.ndarray, tasks: list[int]) -> bool:
    """Brute force: can each of ``tasks`` get its own robot on a 0-cost pair?"""
    n = ref_values.shape[0]
    if len(tasks) > n:
        return False
    return any(
        all(ref_values[i, q] == 0 for i, q in zip(perm, tasks, strict=True))
        for perm in itertools.permutations(range(n), len(tasks))
    )


def zero_cells(costs: np.ndarray, holding: list[tuple[int, int, frozenset[int]]]) -> np.ndarray:
    """0 where a (robot, task) pair is commanded by ``holding`` and possible; inf elsewhere."""
    n, m = costs.shape
    out = np.full((n, m), INF)
    for i, j in itertools.product(range(n), range(m)):
        on_task = [h for _, q, h in holding if q == j]
        bound_elsewhere = any(h == {i} and q != j for _, q, h in holding)
        if on_task and all(i in h for h in on_task) and not bound_elsewhere and math.isfinite(costs[i, j]):
            out[i, j] = 0.0
    return out


def subsets(ids: tuple[str, ...]) -> st.SearchStrategy[tuple[str, ...] | None]:
    return st.none() | st.lists(st.sampled_from(ids), min_size=1, max_size=len(ids), unique=True).map(tuple)


@functools.cache
def _commands(
    rids: tuple[str, ...], tids: tuple[str, ...], present: tuple[str, ...]
) -> st.SearchStrategy[Command]:
    """One random allocation command for these ids (cached: building strategies is slow)."""
    factor = st.sampled_from(FACTORS)
    kinds: st.SearchStrategy[Command] = st.one_of(
        st.builds(
            Forbid,
            robots=subsets(rids),
            tasks=subsets(tids),
            task_types=st.none() | st.lists(st.sampled_from(present), min_size=1, unique=True).map(tuple),
            hard=st.booleans(),
            factor=factor,
        ),
        st.builds(Prefer, robots=subsets(rids), tasks=subsets(tids), factor=factor),
        st.builds(
            Prefer,
            robots=subsets(rids),
            task_types=st.sampled_from(present).map(lambda t: (t,)),
            factor=factor,
        ),
        st.builds(Interrupt, robot=st.sampled_from(rids), hard=st.booleans(), factor=factor),
        st.builds(Resume, robot=st.sampled_from(rids)),
        st.builds(
            Assign,
            task=st.sampled_from(tids),
            robot=st.none() | st.sampled_from(rids),
            hard=st.booleans(),
            factor=factor,
        ),
        st.builds(Assign, task=st.sampled_from(tids), robot=st.sampled_from(rids)),
        st.builds(Assign, task=st.sampled_from(tids), robot=st.sampled_from(rids)),
        st.builds(Assign, task=st.sampled_from(tids)),
    )
    return kinds


@st.composite
def random_log(
    draw: st.DrawFn, max_robots: int = 4, max_tasks: int = 5, max_commands: int = 8
) -> tuple[Instance, list[Command], np.ndarray]:
    """A random instance (row-0 costs 1..20, some inf) and a random allocation command log."""
    n = draw(st.integers(1, max_robots))
    m = draw(st.integers(1, max_tasks))
    types = draw(st.lists(st.sampled_from(("a", "b")), min_size=m, max_size=m))
    vals = draw(st.lists(st.integers(1, 20), min_size=n * m, max_size=n * m))
    impossible = draw(st.lists(st.booleans(), min_size=n * m, max_size=n * m))
    C = np.array(vals, dtype=float).reshape(n, m)
    C[np.array(impossible).reshape(n, m) & (C > 17)] = INF
    K = np.ones((n, m + 1, m))
    K[:, 0, :] = C
    rids = [f"r{i}" for i in range(n)]
    tids = [f"t{j}" for j in range(m)]
    inst = Instance(
        robots=tuple(Robot(r) for r in rids),
        tasks=tuple(Task(t, types[k]) for k, t in enumerate(tids)),
        costs=K,
    )
    kinds = _commands(tuple(rids), tuple(tids), tuple(sorted(set(types))))
    commands = draw(st.lists(kinds, min_size=1, max_size=max_commands))
    return inst, commands, C


# --------------------------------------------------------------------------- tests

SETTINGS = settings(
    max_examples=300, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)


def line(n: int = 2, m: int = 3, types: tuple[str, ...] | None = None) -> Instance:
    """n robots, m tasks; row-0 cost of robot i for task j is 10 * (i + 1) + j + 1."""
    C = np.array([[10.0 * (i + 1) + j + 1 for j in range(m)] for i in range(n)])
    K = np.ones((n, m + 1, m))
    K[:, 0, :] = C
    ty = types or tuple("victim" if j % 2 else "explore" for j in range(m))
    return Instance(
        robots=tuple(Robot(f"r{i}") for i in range(n)),
        tasks=tuple(Task(f"t{j}", ty[j]) for j in range(m)),
        costs=K,
    )


def modified(inst: Instance, *cmds: Command, done: tuple[str, ...] = ()) -> tuple[ModifiedCosts, Directives]:
    d = CommandLog(cmds).resolve(inst, done)
    return modify_costs(instant_costs(inst), d), d


@SETTINGS
@given(random_log())
def test_modified_costs_equal_the_cell_by_cell_reference(case):
    inst, commands, C = case
    ref = reference_costs(inst, commands, C)
    d = CommandLog(tuple(commands)).resolve(inst)
    mc = modify_costs(C, d)
    assert mc.labels == ref.labels
    np.testing.assert_array_equal(mc.costs, ref.values)
    np.testing.assert_array_equal(mc.source, ref.source)
    assert sorted(d.labels.index(a.label) for a in d.assignments) == sorted(p for p, _, _ in ref.holding)
    for a in d.assignments:
        assert (d.labels.index(a.label), a.task, frozenset(a.robots)) in ref.holding
    assert len(d.lapsed) == len(ref.lapsed)
    # a conflict is reported exactly when the commanded tasks cannot all get their own robot
    forced = sorted({q for _, q, _ in ref.holding})
    assert bool(mc.conflicts) == (not feasible(ref.values, forced))
    for s in mc.conflict_sets:
        assert s and all(0 <= k < len(ref.labels) for k in s)


@settings(SETTINGS, max_examples=100)
@given(random_log())
def test_refuse_newest_is_oldest_first_greedy_and_leaves_no_conflict(case):
    inst, commands, C = case
    ref = reference_costs(inst, commands, C)
    kept: list[tuple[int, int, frozenset[int]]] = []
    expected: list[str] = []
    for a in ref.holding:
        trial = [*kept, a]
        if feasible(zero_cells(C, trial), sorted({q for _, q, _ in trial})):
            kept.append(a)
        else:
            expected.append(ref.labels[a[0]])
    log = CommandLog(tuple(commands))
    d = log.resolve(inst)
    assert refuse_newest(C, d) == tuple(expected)
    res = instant_pipeline(inst, log)
    assert res.refused == tuple(expected)
    assert res.modified.conflicts == ()
    assert bool(res.conflicts) == bool(expected)
    assert not set(res.refused) & {a.label for a in res.directives.assignments}


@settings(SETTINGS, max_examples=60)
@given(random_log())
def test_explain_names_the_deciding_command(case):
    inst, commands, C = case
    d = CommandLog(tuple(commands)).resolve(inst)
    mc = modify_costs(C, d)
    for i, j in itertools.product(range(inst.n), range(inst.m)):
        assert mc.source_of(i, j) == mc.source[i, j]  # the per-pair path agrees with the full array
        text = mc.explain(i, j)
        if mc.source[i, j] >= 0:
            assert text == d.labels[mc.source[i, j]]
        elif mc.costs[i, j] != C[i, j]:
            assert text == f"soft cost factor x{d.cost_factor[i, j]:g}"
        else:
            assert text is None or text.startswith("soft cost factor")


# ---- the recency examples of 5.3.3 and the command_log docstring


def test_forbid_then_prefer_means_prefer():
    inst = line()
    mc, _ = modified(
        inst, Forbid(robots=("r0",), tasks=("t1",)), Prefer(robots=("r0",), tasks=("t1",), factor=0.5)
    )
    assert mc.costs[0, 1] == 12 * 0.5
    assert mc.explain(0, 1) == "soft cost factor x0.5"


def test_prefer_then_forbid_means_forbid():
    inst = line()
    mc, d = modified(
        inst, Prefer(robots=("r0",), tasks=("t1",), factor=0.5), Forbid(robots=("r0",), tasks=("t1",))
    )
    assert mc.costs[0, 1] == INF
    assert mc.explain(0, 1) == d.labels[1]
    assert mc.costs[1, 1] == 22  # the other robot is untouched


def test_interrupt_then_assign_does_that_task_only_then_is_interrupted_again():
    inst = line(2, 3)
    cmds = (Interrupt(robot="r1"), Assign(task="t2", robot="r1"))
    mc, d = modified(inst, *cmds)
    assert mc.costs[1].tolist() == [INF, INF, 0.0]
    assert mc.costs[0].tolist() == [11.0, 12.0, INF]  # t2 belongs to r1
    assert mc.explain(1, 0) == "#0 interrupt r1"  # autonomy ranks first
    assert mc.explain(0, 2) == "#1 assign t2 to r1"
    for name in ALLOCATOR_NAMES:
        assert get_allocator(name).allocate(mc.costs).tasks[1] == 2
    after = inst.advance(["t2"], {"r1": "t2"}, 5.0)
    mc2, d2 = modified(after, *cmds, done=("t2",))
    assert np.all(np.isinf(mc2.costs[1]))
    assert mc2.explain(1, 0) == "#0 interrupt r1"
    assert d2.lapsed == ("#1 assign t2 to r1: task t2 is done",)
    for name in ALLOCATOR_NAMES:
        assert get_allocator(name).allocate(mc2.costs).tasks[1] == -1


def test_assign_then_interrupt_lapses_the_assignment():
    inst = line(2, 3)
    mc, d = modified(inst, Assign(task="t2", robot="r1"), Interrupt(robot="r1"))
    assert np.all(np.isinf(mc.costs[1]))
    assert d.assignments == ()
    assert any(s.startswith("#0 assign t2 to r1") for s in d.lapsed)
    assert mc.costs[0].tolist() == [11.0, 12.0, 13.0]  # the lapsed assignment no longer binds t2


def test_resume_gives_the_robot_back():
    mc, _ = modified(line(), Interrupt(robot="r0"), Resume(robot="r0"))
    assert np.array_equal(mc.costs, instant_costs(line()))
    assert (mc.source == -1).all()


def test_forbid_then_assign_holds_for_the_pair_only():
    inst = line(2, 3)
    mc, _ = modified(inst, Forbid(robots=("r0",)), Assign(task="t1", robot="r0"))
    assert mc.costs[0].tolist() == [INF, 0.0, INF]
    assert mc.explain(0, 0) == "#1 assign t1 to r0"  # fixed assignment ranks above forbidden
    assert mc.costs[1].tolist() == [21.0, INF, 23.0]


# ---- Figure 5.4 rules


def test_assignment_to_one_robot_sets_zero_and_blocks_row_and_column():
    inst = line(3, 4)
    mc, _ = modified(inst, Assign(task="t1", robot="r2"))
    assert mc.costs[2].tolist() == [INF, 0.0, INF, INF]
    assert mc.costs[:, 1].tolist() == [INF, INF, 0.0]
    assert mc.costs[0, 0] == 11 and mc.costs[1, 3] == 24


def test_assignment_to_any_robot_restricts_the_task_only():
    inst = line(3, 3)
    mc, _ = modified(inst, Forbid(robots=("r0",), tasks=("t1",)), Assign(task="t1"))
    assert mc.costs[:, 1].tolist() == [0.0, 0.0, 0.0]  # newer than the forbid: holds on r0 too
    mc, _ = modified(inst, Assign(task="t1"), Forbid(robots=("r0",), tasks=("t1",)))
    assert mc.costs[:, 1].tolist() == [INF, 0.0, 0.0]
    assert mc.costs[1].tolist() == [21.0, 0.0, 23.0]  # other tasks of the robots unaffected


def test_assignment_never_makes_an_impossible_pair_possible():
    K = np.ones((1, 3, 2))
    K[0, 0] = [INF, 5.0]
    inst = Instance(robots=(Robot("r0"),), tasks=(Task("t0"), Task("t1")), costs=K)
    mc, _ = modified(inst, Assign(task="t0", robot="r0"))
    assert mc.costs.tolist() == [[INF, INF]]
    assert mc.conflicts == (
        "'#0 assign t0 to r0' cannot hold: no allowed robot can do the task (infinite cost)",
    )


def test_preferences_multiply_per_type_and_soft_forms():
    inst = line(2, 4)
    mc, _ = modified(
        inst,
        Prefer(task_types=("victim",), factor=0.5),
        Forbid(robots=("r1",), tasks=("t0",), hard=False),
        Interrupt(robot="r0", hard=False, factor=3.0),
        Assign(task="t2", robot="r1", hard=False, factor=0.25),
    )
    assert mc.costs[0].tolist() == [11 * 3.0, 12 * 0.5 * 3.0, 13 * 3.0, 14 * 0.5 * 3.0]
    assert mc.costs[1].tolist() == [21 * 10.0, 22 * 0.5, 23 * 0.25, 24 * 0.5]
    assert (mc.source == -1).all() and mc.conflicts == ()


# ---- conflicts


def test_two_tasks_assigned_to_one_robot_conflict_and_the_newer_is_refused():
    inst = line(2, 3)
    log = CommandLog((Assign(task="t0", robot="r0"), Assign(task="t1", robot="r0")))
    d = log.resolve(inst)
    mc = modify_costs(instant_costs(inst), d)
    assert mc.conflict_sets == ((0, 1),)
    assert "'#0 assign t0 to r0', '#1 assign t1 to r0' cannot all hold" in mc.conflicts[0]
    res = instant_pipeline(inst, log)
    assert res.refused == ("#1 assign t1 to r0",)
    assert res.modified.costs[0].tolist() == [0.0, INF, INF]


def test_one_task_assigned_to_two_robots_conflicts():
    inst = line(2, 3)
    mc, _ = modified(inst, Assign(task="t0", robot="r0"), Assign(task="t0", robot="r1"))
    assert mc.conflicts == (
        "'#0 assign t0 to r0', '#1 assign t0 to r1' cannot all hold: they assign the task to disjoint robots",
    )
    mc, _ = modified(inst, Assign(task="t0", robot="r0"), Assign(task="t0", robot="r0"), Assign(task="t0"))
    assert mc.conflicts == () and mc.costs[:, 0].tolist() == [0.0, INF]


def test_more_any_robot_assignments_than_robots_conflict():
    inst = line(2, 4)
    cmds = (Assign(task="t0"), Assign(task="t1"), Assign(task="t2"))
    mc, _ = modified(inst, *cmds)
    assert mc.conflict_sets == ((0, 1, 2),)
    assert "3 assigned tasks need their own robots, only 2 can take them" in mc.conflicts[0]
    res = instant_pipeline(inst, cmds)
    assert res.refused == ("#2 assign t2 to any robot",)
    assert get_allocator("hungarian").allocate(res.modified.costs).tasks.tolist() in ([0, 1], [1, 0])


def test_refusing_an_assignment_restores_what_it_overrode():
    inst = line(2, 3)
    log = CommandLog((Assign(task="t0", robot="r0"), Interrupt(robot="r1"), Assign(task="t0", robot="r1")))
    res = instant_pipeline(inst, log)
    assert res.refused == ("#2 assign t0 to r1",)
    assert res.directives.forbidden[1].all()  # the interrupt covers (r1, t0) again
    assert res.modified.explain(1, 0) == "#1 interrupt r1"
    assert res.modified.costs[0].tolist() == [0.0, INF, INF]


def test_lapsed_commands_are_reported_not_conflicts():
    inst = line(2, 3)
    mc, d = modified(inst, Assign(task="t0", robot="r0"), Forbid(robots=("r0",), tasks=("t0",)))
    assert mc.conflicts == () and d.assignments == ()
    assert d.lapsed == ("#0 assign t0 to r0: overridden by a newer forbid or interrupt",)


# ---- input checks and helpers


def test_instant_costs_is_row_zero():
    inst = line(2, 3)
    C = instant_costs(inst)
    assert C.tolist() == [[11.0, 12.0, 13.0], [21.0, 22.0, 23.0]]
    C[0, 0] = 99.0  # a writable copy
    assert inst.costs[0, 0, 0] == 11.0


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (math.nan, r"costs\[1\]\[2\]: is NaN"),
        (-1.0, r"costs\[1\]\[2\]: is negative \(-1\)"),
        (0.0, r"costs\[1\]\[2\]: must be > 0"),
        (-INF, r"costs\[1\]\[2\]: is negative"),
    ],
)
def test_bad_costs_are_rejected_naming_the_cell(value, message):
    d = CommandLog().resolve(line())
    C = instant_costs(line())
    C[1, 2] = value
    with pytest.raises(ValueError, match=message):
        modify_costs(C, d)


def test_shape_and_type_errors():
    d = CommandLog().resolve(line())
    with pytest.raises(ValueError, match=r"costs: shape \(3, 2\) does not match"):
        modify_costs(np.ones((3, 2)), d)
    with pytest.raises(ValueError, match="costs: must be a 2-D"):
        modify_costs(np.ones(6), d)
    with pytest.raises(ValueError, match="costs: must be a numeric"):
        modify_costs([["a", "b", "c"], ["d", "e", "f"]], d)


def test_outputs_are_read_only():
    mc, _ = modified(line(), Assign(task="t0", robot="r0"))
    with pytest.raises(ValueError):
        mc.costs[0, 0] = 1.0
    with pytest.raises(ValueError):
        mc.source[0, 0] = 1


def test_violations_name_broken_commands():
    inst = line(2, 3)
    d = CommandLog((Forbid(robots=("r0",), tasks=("t1",)), Assign(task="t2", robot="r1"))).resolve(inst)
    ids = ([r.id for r in inst.robots], [t.id for t in inst.tasks])
    assert violations(np.array([0, 2]), d, *ids) == ()
    assert violations(np.array([1, -1]), d, *ids) == (
        "r0 does t1 against '#0 forbid r0 from tasks t1'",
        "'#1 assign t2 to r1' does not hold: t2 is not on an allowed robot",
    )
    assert violations([2, 0], d) == ("'#1 assign t2 to r1' does not hold: task 2 is not on an allowed robot",)
    with pytest.raises(ValueError, match="assignment: shape"):
        violations([0], d)


def test_large_instance_is_vectorized_and_consistent():
    rng = np.random.default_rng(7)
    n, m = 40, 120
    types = tuple(rng.choice(["a", "b", "c"], m).tolist())
    inst = line(n, m, types)
    C = rng.uniform(1, 100, (n, m))
    cmds: list[Command] = []
    for _ in range(60):
        k = rng.integers(5)
        r = f"r{rng.integers(n)}"
        t = f"t{rng.integers(m)}"
        if k == 0:
            cmds.append(Forbid(robots=(r,), task_types=(str(rng.choice(["a", "b"])),)))
        elif k == 1:
            cmds.append(Prefer(tasks=(t,), factor=float(rng.choice(FACTORS))))
        elif k == 2:
            cmds.append(Interrupt(robot=r))
        elif k == 3:
            cmds.append(Assign(task=t, robot=r))
        else:
            cmds.append(Assign(task=t))
    d = CommandLog(tuple(cmds)).resolve(inst)
    mc = modify_costs(C, d)
    assert mc.costs.shape == (n, m)
    for a in d.assignments:  # every commanded pair is 0 or inf, and nobody outside the set gets the task
        outside = np.setdiff1d(np.arange(n), a.robots)
        assert np.isinf(mc.costs[outside, a.task]).all()
    assert np.isinf(mc.costs[d.forbidden]).all()
