"""Mission edits and resolved-command checks of `tasking.commands.recency`, exactly (issue 19).

The fast selection of the `command_log` mutation preset (`bench/mutation.py`) reached these
functions only through a few happy paths; mutmut 3 left their messages, error branches and the
assembled cost matrix of an added task unasserted.  Each test states the documented outcome: the
new instance, the locks, the exact error text.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np
import pytest

from tasking.commands import (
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
from tasking.commands.recency import CommandLog, MissionState
from tasking.constraints import Constraint, Precede
from tasking.instance import Instance, Robot, Task, geometric_costs


def geo() -> Instance:
    """Two robots and three tasks on a line, costs from the geometry."""
    robots = (Robot("r0", location=(0.0, 0.0)), Robot("r1", location=(5.0, 0.0), speed=2.0))
    tasks = (
        Task("a", "victim", revenue=10, location=(1.0, 0.0)),
        Task("b", "explore", revenue=10, location=(2.0, 0.0), service_time=0.5),
        Task("c", "victim", revenue=10, location=(3.0, 0.0)),
    )
    return Instance(robots=robots, tasks=tasks, horizon=2)


def explicit() -> Instance:
    """Two robots, one task, explicit costs (no locations): K[i, 0, 0] start, K[i, 1, 0] = 0."""
    return Instance(
        robots=(Robot("r0"), Robot("r1")), tasks=(Task("a"),), costs=[[[3.0], [0.0]], [[5.0], [0.0]]]
    )


def _error(state: MissionState, cmd: object) -> str:
    with pytest.raises(CommandError) as exc:
        state.apply(cmd)  # type: ignore[arg-type]
    return str(exc.value)


# ------------------------------------------------------------------------------------ add task


def test_add_task_on_a_geometric_instance_recomputes_the_geometry() -> None:
    base = geo()
    d = Task("d", "explore", revenue=5, location=(4.0, 0.0))
    st = MissionState(base, deleted=frozenset({"d", "x"})).apply(AddTask(task=d))
    assert [t.id for t in st.instance.tasks] == ["a", "b", "c", "d"]
    want = geometric_costs(base.robots, (*base.tasks, d))
    np.testing.assert_allclose(np.asarray(st.instance.costs), np.asarray(want))
    np.testing.assert_allclose(np.asarray(st.instance.times), np.asarray(want))
    assert st.deleted == frozenset({"x"})  # a re-added task is no longer deleted
    assert st.locks == {}


def test_add_task_with_both_tables_assembles_the_cost_matrix() -> None:
    base = explicit()
    cmd = AddTask(
        task=Task("n"),
        costs_from={"r0": [4.0, 2.0], "r1": [None, 6.0]},
        costs_to={"r0": [1.0], "r1": [7.0]},
    )
    st = MissionState(base).apply(cmd)
    K = np.asarray(st.instance.costs)
    inf = math.inf
    assert K.tolist() == [
        [[3.0, 4.0], [0.0, 2.0], [1.0, 0.0]],
        [[5.0, inf], [0.0, 6.0], [7.0, 0.0]],
    ]
    np.testing.assert_array_equal(np.asarray(st.instance.times), K)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({}, "'add task n': needs costs_from and costs_to, or locations everywhere"),
        (
            {"costs_from": {"r0": [1.0, 1.0], "r1": [1.0, 1.0]}},
            "'add task n': give both costs_from and costs_to",
        ),
        ({"costs_to": {"r0": [1.0], "r1": [1.0]}}, "'add task n': give both costs_from and costs_to"),
        (
            {"costs_from": {"r0": [1.0, 1.0], "zz": [1.0, 1.0]}, "costs_to": {"r0": [1.0], "r1": [1.0]}},
            "'add task n'.costs_from: unknown robot 'zz'",
        ),
        (
            {"costs_from": {"r0": [1.0, 1.0], "r1": [1.0, 1.0]}, "costs_to": {"r0": [1.0], "zz": [1.0]}},
            "'add task n'.costs_to: unknown robot 'zz'",
        ),
        (
            {"costs_from": {"r0": [1.0, 1.0]}, "costs_to": {"r0": [1.0], "r1": [1.0]}},
            "'add task n'.costs_from: missing robot 'r1'",
        ),
        (
            {"costs_from": {"r0": [1.0, 1.0], "r1": [1.0, 1.0]}, "costs_to": {"r1": [1.0]}},
            "'add task n'.costs_to: missing robot 'r0'",
        ),
        (
            {"costs_from": {"r0": [1.0, 1.0], "r1": [1.0]}, "costs_to": {"r0": [1.0], "r1": [1.0]}},
            "'add task n'.costs_from.r1: needs 2 numbers, got 1",
        ),
        (
            {"costs_from": {"r0": [1.0, 1.0], "r1": [1.0, 1.0]}, "costs_to": {"r0": [1.0, 2.0], "r1": [1.0]}},
            "'add task n'.costs_to.r0: needs 1 numbers, got 2",
        ),
    ],
)
def test_add_task_errors_name_the_table_and_robot(kwargs: dict[str, object], message: str) -> None:
    assert _error(MissionState(explicit()), AddTask(task=Task("n"), **kwargs)) == message  # type: ignore[arg-type]


def test_add_task_refuses_an_existing_id_and_a_missing_location() -> None:
    assert _error(MissionState(geo()), AddTask(task=Task("b"))) == "'add task b': task 'b' already exists"
    # a geometric instance, but the new task has no location
    assert (
        _error(MissionState(geo()), AddTask(task=Task("n")))
        == "'add task n': needs costs_from and costs_to, or locations everywhere"
    )


def test_add_task_refuses_an_instance_with_separate_times() -> None:
    base = explicit()
    timed = replace(base, times=[[[1.0], [0.0]], [[1.0], [0.0]]])
    cmd = AddTask(
        task=Task("n"), costs_from={"r0": [1.0, 1.0], "r1": [1.0, 1.0]}, costs_to={"r0": [1.0], "r1": [1.0]}
    )
    assert _error(MissionState(timed), cmd) == (
        "'add task n': the instance has separate times; adding tasks to it is not supported"
    )
    # times given separately but equal to the costs are not separate
    same = replace(base, times=[[[3.0], [0.0]], [[5.0], [0.0]]])
    assert MissionState(same).apply(cmd).instance.m == 2


# --------------------------------------------------------------------- delete, modify, unlock


def test_delete_task_drops_its_locks_only() -> None:
    st = MissionState(geo(), locks={"a": frozenset({"revenue"}), "b": frozenset({"t_max"})})
    out = st.apply(DeleteTask(task="a"))
    assert [t.id for t in out.instance.tasks] == ["b", "c"]
    assert out.locks == {"b": frozenset({"t_max"})} and out.deleted == frozenset({"a"})


@pytest.mark.parametrize(
    "cmd",
    [DeleteTask(task="zz"), ModifyTask(task="zz", set={"revenue": 1.0}), UnlockTask(task="zz")],
)
def test_an_edit_of_an_unknown_task_is_named(cmd: object) -> None:
    assert _error(MissionState(geo()), cmd) == f"'{cmd.label}': unknown task 'zz'"  # type: ignore[attr-defined]


def test_a_command_that_is_not_a_mission_edit_is_refused() -> None:
    cmd = Forbid(robots=("r0",), tasks=("a",))
    assert _error(MissionState(geo()), cmd) == f"'{cmd.label}': is not a mission edit"


def test_modify_locks_accumulate_and_none_deadline_means_none() -> None:
    st = MissionState(geo(), locks={"c": frozenset({"revenue"})}, deleted=frozenset({"x"}))
    st = st.apply(ModifyTask(task="b", set={"t_max": 12.0}))
    st = st.apply(ModifyTask(task="b", set={"revenue": 3.0}))
    assert st.locks == {"b": frozenset({"t_max", "revenue"}), "c": frozenset({"revenue"})}
    st = st.apply(ModifyTask(task="b", set={"t_max": None}))
    b = st.instance.tasks[1]
    assert b.t_max == math.inf and b.revenue == 3.0
    assert st.locks == {"b": frozenset({"t_max", "revenue"}), "c": frozenset({"revenue"})}
    assert st.deleted == frozenset({"x"})
    # geometry untouched: neither location nor service time changed
    np.testing.assert_array_equal(np.asarray(st.instance.costs), np.asarray(geo().costs))


@pytest.mark.parametrize("field", ["location", "service_time"])
def test_moving_a_task_recomputes_geometric_costs_only(field: str) -> None:
    value = (2.0, 2.0) if field == "location" else 3.0
    st = MissionState(geo()).apply(ModifyTask(task="b", set={field: value}))
    want = geometric_costs(st.instance.robots, st.instance.tasks)
    np.testing.assert_allclose(np.asarray(st.instance.costs), np.asarray(want))
    np.testing.assert_allclose(np.asarray(st.instance.times), np.asarray(want))
    assert not np.allclose(np.asarray(want), np.asarray(geo().costs))
    # explicit (non-geometric) costs are kept as they are
    base = replace(
        geo(), costs=np.asarray(geo().costs) * 2.0, times=None
    )  # locations everywhere, costs not the geometric ones
    kept = MissionState(base).apply(ModifyTask(task="b", set={field: value}))
    np.testing.assert_array_equal(np.asarray(kept.instance.costs), np.asarray(base.costs))


def test_geometry_needs_every_location() -> None:
    """A robot (or a task) without a location: moving a task keeps the costs as they are."""
    base = geo()
    no_robot = replace(
        base, robots=(replace(base.robots[0], location=None), base.robots[1]), costs=base.costs
    )
    no_task = replace(
        base, tasks=(base.tasks[0], base.tasks[1], replace(base.tasks[2], location=None)), costs=base.costs
    )
    for inst in (no_robot, no_task):
        st = MissionState(inst).apply(ModifyTask(task="b", set={"location": (2.0, 2.0)}))
        np.testing.assert_array_equal(np.asarray(st.instance.costs), np.asarray(inst.costs))


def test_a_bad_value_names_the_edit() -> None:
    msg = _error(MissionState(geo()), ModifyTask(task="b", set={"t_min": 50.0, "t_max": 10.0}))
    assert msg == "'modify task b: t_min=50.0, t_max=10.0': task b.t_min: t_min 50 exceeds t_max 10"
    st = MissionState(geo())
    with pytest.raises(CommandError) as exc:
        st.robot_update("b", {"revenue": -1.0})
    assert str(exc.value) == "'robot update of b': task b.revenue: must be >= 0, got -1"


def test_unlock_some_or_all_fields() -> None:
    st = MissionState(
        geo(),
        locks={"b": frozenset({"t_max", "revenue", "location"}), "c": frozenset({"t_max"})},
        deleted=frozenset({"x"}),
    )
    some = st.apply(UnlockTask(task="b", fields=("t_max", "revenue")))
    assert some.locks == {"b": frozenset({"location"}), "c": frozenset({"t_max"})}
    assert some.instance is st.instance and some.deleted == st.deleted
    every = st.apply(UnlockTask(task="b"))
    assert every.locks == {"b": frozenset(), "c": frozenset({"t_max"})}
    assert every.deleted == frozenset({"x"})
    none = st.apply(UnlockTask(task="a", fields=("t_max",)))  # a task without locks
    assert none.locks["a"] == frozenset()


def test_a_robot_update_of_locked_fields_only_changes_nothing() -> None:
    st = MissionState(geo(), locks={"b": frozenset({"revenue"})}, deleted=frozenset({"x"}))
    same, refused = st.robot_update("b", {"revenue": 99.0})
    assert same is st and refused == ("revenue",)
    new, refused = st.robot_update("b", {"revenue": 99.0, "t_max": 7.0})
    assert refused == ("revenue",)
    assert new.instance.tasks[1].t_max == 7.0 and new.instance.tasks[1].revenue == 10
    assert new.locks == st.locks and new.deleted == frozenset({"x"})


# ------------------------------------------------------------------ the log and its resolution


def test_append_stamps_the_next_position_unless_stamped() -> None:
    empty = CommandLog(())
    first = empty.append(Forbid(robots=("r0",), tasks=("a",)))
    assert [c.stamp for c in first.commands] == [0]
    assert first.append(Forbid(robots=("r1",), tasks=("a",))).commands[-1].stamp == 1  # after stamp 0
    log = CommandLog(
        (replace(Forbid(robots=("r0",), tasks=("a",)), stamp=4), Forbid(robots=("r1",), tasks=("b",)))
    )
    nxt = log.append(Forbid(robots=("r1",), tasks=("c",)))
    assert [c.stamp for c in nxt.commands][-1] == 5  # one past the largest stamp
    own = log.append(replace(Forbid(robots=("r1",), tasks=("c",)), stamp=9))
    assert own.commands[-1].stamp == 9 and own.commands[-1].label.startswith("#9 ")
    assert len(own) == 3 and len(log) == 2


def test_hard_labels_are_the_hard_allocation_commands_oldest_first() -> None:
    log = CommandLog(
        (
            Forbid(robots=("r0",), tasks=("a",)),
            Forbid(robots=("r1",), tasks=("a",), hard=False, factor=2.0),
            DeleteTask(task="c"),
            Group(tasks=("a", "b")),
        )
    )
    assert log.hard_labels() == [log.commands[0].label, log.commands[3].label]


def test_violations_name_each_broken_hard_command() -> None:
    base = geo()
    log = CommandLog(
        (
            Assign(task="a", robot="r0", within_first=1),
            Assign(task="b", deadline=2.0),  # r1 reaches b at 1.5, done at 2.0; r0 via b first at 2.5
            Group(tasks=("a", "c")),
            ExcludeSequence(pairs=(("b", "c"),)),
            Forbid(robots=("r1",), tasks=("c",)),
        )
    )
    d = log.resolve(base)
    a, b, g, x, f = (f"'{c.label}'" for c in log.commands)
    assert d.violations(base, {"r0": ("b", "a"), "r1": ("c",)}) == [
        f"{a} does not hold: a is task 2",
        f"{b} does not hold: b completes at 2.5",
        f"{g} does not hold: no robot has 2 of the tasks",
        f"r1 does c against {f}",
    ]
    assert d.violations(base, {"r0": ("a",), "r1": ("b", "c")}) == [
        f"{g} does not hold: no robot has 2 of the tasks",
        f"r1 does b then c against {x}",
        f"r1 does c against {f}",
    ]
    assert d.violations(base, {"r0": (), "r1": ("a",)}) == [
        f"{a} does not hold: a is not on an allowed robot",
        f"{b} does not hold: b is not on an allowed robot",
        f"{g} does not hold: no robot has 2 of the tasks",
    ]
    assert d.violations(base, {"r0": ("a", "c"), "r1": ("b",)}) == []  # b done at exactly 2.0
    # the excluded move as a route's second move, not its first
    assert d.violations(base, {"r0": ("a",), "r1": ("a", "b", "c")})[-2:] == [
        f"r1 does b then c against {x}",
        f"r1 does c against {f}",
    ]
    # no routes at all: every assignment and the group are broken
    assert d.violations(base, {}) == [
        f"{a} does not hold: a is not on an allowed robot",
        f"{b} does not hold: b is not on an allowed robot",
        f"{g} does not hold: no robot has 2 of the tasks",
    ]


def test_violations_schedule_with_the_constraints_precedences() -> None:
    """b waits 5 after a (Precede with a lag), so it misses a deadline it would meet alone."""
    base = geo()
    log = CommandLog((Precede(before="a", after="b", lag=5.0), Assign(task="b", deadline=3.0)))
    d = log.resolve(base)
    lab = log.commands[1].label
    got = d.violations(base, {"r0": ("a",), "r1": ("b",)})  # a done at 1, b at 2.0 alone, at 6.0 waiting
    assert got == [f"'{lab}' does not hold: b completes at 6"]


def test_a_deadline_met_within_the_tolerance_holds() -> None:
    """b completes at 2.0; a deadline 1e-6 earlier still holds (``> deadline + 1e-6``, not ``>=``)."""
    base = geo()
    deadline = 2.0 - 1e-6
    assert deadline + 1e-6 == 2.0  # exactly, in floating point
    log = CommandLog((Assign(task="b", deadline=deadline),))
    assert log.resolve(base).violations(base, {"r1": ("b",)}) == []


def test_soft_group_and_exclude_become_move_factors_and_lapse_when_done() -> None:
    base = geo()
    d = CommandLog(
        (
            Group(tasks=("a", "c"), hard=False, factor=0.5),
            ExcludeSequence(pairs=(("b", "c"), ("a", "b")), robots=("r1",), hard=False, factor=3.0),
        )
    ).resolve(base)
    got = [(r.tolist(), a.tolist(), b.tolist(), fac) for r, a, b, fac in d.pair_factors]
    assert got == [
        ([0, 0], [0, 2], [2, 0], 0.5),  # robot 0: a -> c and c -> a
        ([1, 1], [0, 2], [2, 0], 0.5),
        ([1, 1], [1, 0], [2, 1], 3.0),  # r1: b -> c, a -> b
    ]
    assert d.groups == () and d.exclusions == ()
    # applied to the instance: each move a -> b of robot r costs its factor times more
    want = np.asarray(base.costs).copy()
    for r, a, b, fac in got:
        for i, x, y in zip(r, a, b, strict=True):
            want[i, x + 1, y] *= fac
    applied = d.apply(base)
    np.testing.assert_allclose(np.asarray(applied.costs), want)
    np.testing.assert_array_equal(np.asarray(applied.times), np.asarray(base.times))  # times unscaled
    hard = CommandLog((ExcludeSequence(pairs=(("b", "c"), ("a", "b"))),)).resolve(base)
    (e,) = hard.exclusions
    assert (e.robots.tolist(), e.a.tolist(), e.b.tolist()) == ([0, 0, 1, 1], [1, 0, 1, 0], [2, 1, 2, 1])
    done = CommandLog(
        (
            Group(tasks=("a", "c")),
            ExcludeSequence(pairs=(("a", "b"),)),
            ExcludeSequence(pairs=(("a", "b"), ("b", "c"))),
        )
    ).resolve(Instance(robots=base.robots, tasks=base.tasks[1:], horizon=2), done=("a",))
    assert done.lapsed == (
        "#0 group a, c (one robot takes 2): some grouped tasks are done",
        "#1 exclude a->b: its tasks are done",
    )
    (kept,) = done.exclusions  # the second exclusion keeps its live pair b -> c
    assert (kept.a.tolist(), kept.b.tolist()) == ([0, 0], [1, 1])


def test_an_exclusion_naming_an_unknown_robot_or_task_is_named() -> None:
    base = geo()
    bad_robot = ExcludeSequence(pairs=(("a", "b"),), robots=("zz",))
    with pytest.raises(CommandError) as exc:
        CommandLog((bad_robot,)).resolve(base)
    assert str(exc.value) == "'#0 exclude a->b': unknown robot 'zz'"
    with pytest.raises(CommandError) as exc:
        CommandLog((Forbid(robots=("r0",), tasks=("a",)), ExcludeSequence(pairs=(("zz", "b"),)))).resolve(
            base
        )
    assert str(exc.value) == "'#1 exclude zz->b': unknown task 'zz'"


def test_precedences_default_to_the_resolved_instance() -> None:
    base = geo()
    d = CommandLog((Precede(before="a", after="b", lag=5.0),)).resolve(base)
    assert d.precedences() == d.precedences(base) == (("a", "b", 5.0),)


@dataclass(frozen=True)
class _FirstTwo(Constraint):
    """A user's constraint whose precedence depends on the instance: its second task waits for its first."""

    kind: ClassVar[str] = "guard_first_two"

    def check(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> list[str]:
        return []

    def schedule_precedences(self, instance: Instance) -> tuple[tuple[str, str, float], ...]:
        return ((instance.tasks[0].id, instance.tasks[1].id, 1.0),)


def test_precedences_are_asked_of_the_instance_given() -> None:
    base = geo()
    d = CommandLog((_FirstTwo(),)).resolve(base)
    assert d.precedences() == (("a", "b", 1.0),)  # the resolved instance
    other = Instance(robots=base.robots, tasks=(base.tasks[2], *base.tasks[:2]), horizon=2)
    assert d.precedences(other) == (("c", "a", 1.0),)


def test_apply_scales_by_the_cost_factors_and_moves_the_soft_deadlines() -> None:
    """A soft preference scales every move into its task; a soft deadline lowers t_max (and t_min)."""
    base = geo()
    late = replace(base, tasks=(base.tasks[0], replace(base.tasks[1], t_min=4.0, t_max=9.0), base.tasks[2]))
    d = CommandLog(
        (
            Prefer(robots=("r1",), tasks=("c",), factor=0.5),
            Assign(task="b", deadline=1.5, hard=False, factor=0.8),
        )
    ).resolve(late)
    applied = d.apply(late)
    want = np.asarray(late.costs) * d.cost_factor[:, None, :]
    np.testing.assert_allclose(np.asarray(applied.costs), want)
    assert np.asarray(applied.costs)[1, 0, 2] == pytest.approx(0.5 * np.asarray(late.costs)[1, 0, 2])
    b = applied.tasks[1]
    assert (b.t_min, b.t_max) == (1.5, 1.5)  # both capped by the soft deadline
    assert applied.tasks[0] == late.tasks[0] and applied.tasks[2] == late.tasks[2]
    np.testing.assert_array_equal(np.asarray(applied.times), np.asarray(late.times))


def test_requirements_carry_the_forbidden_pairs_and_excluded_moves() -> None:
    from formulations.requirements import ExcludeReq, ForbidReq

    base = geo()
    log = CommandLog(
        (Forbid(robots=("r0",), tasks=("a", "b")), ExcludeSequence(pairs=(("a", "b"),), robots=("r1",)))
    )
    forbid, exclude = log.resolve(base).requirements()
    assert isinstance(forbid, ForbidReq) and isinstance(exclude, ExcludeReq)
    assert forbid.label == log.commands[0].label and exclude.label == log.commands[1].label
    assert (forbid.robots.tolist(), forbid.tasks.tolist()) == ([0, 0], [0, 1])
    assert (exclude.robots.tolist(), exclude.a.tolist(), exclude.b.tolist()) == ([1], [0], [1])


@pytest.mark.parametrize(
    ("cmd", "message"),
    [
        (Forbid(robots=("zz",), tasks=("a",)), "unknown robot 'zz'"),
        (Forbid(robots=("r0",), tasks=("zz",)), "unknown task 'zz'"),
        (Prefer(robots=("r0",), task_types=("cargo",), factor=2.0), "no task has type 'cargo'"),
        (Interrupt(robot="zz"), "unknown robot 'zz'"),
        (Resume(robot="zz"), "unknown robot 'zz'"),
        (Assign(task="a", robot="zz"), "unknown robot 'zz'"),
    ],
)
def test_an_unknown_id_is_named_with_the_command(cmd: Any, message: str) -> None:
    log = CommandLog((Prefer(robots=("r0",), tasks=("a",), factor=2.0), cmd))
    with pytest.raises(CommandError) as exc:
        log.resolve(geo())
    assert str(exc.value) == f"'{log.commands[1].label}': {message}"


def test_requirements_of_constraint_objects_need_an_instance() -> None:
    from formulations.requirements import PrecedeReq

    base = geo()
    log = CommandLog((Precede(before="a", after="b", lag=2.0), _FirstTwo()))  # _FirstTwo: no model form
    d = log.resolve(base)
    for reqs in (d.requirements(), d.requirements(base)):
        assert [type(r) for r in reqs] == [PrecedeReq]
        p: Any = reqs[0]
        assert (p.label, p.before, p.after, p.lag) == (log.commands[0].label, 0, 1, 2.0)
    with pytest.raises(ValueError, match=r"^these directives hold constraint objects: pass the instance$"):
        replace(d, instance=None).requirements()
    forbid: Any = CommandLog((Forbid(robots=("r0",), tasks=("a", "b")),)).resolve(base).requirements()[0]
    assert forbid.robots.dtype == np.int64 and forbid.tasks.dtype == np.int64


def test_the_log_refuses_non_commands_and_shared_stamps_and_sorts_by_stamp() -> None:
    f = Forbid(robots=("r0",), tasks=("a",))
    with pytest.raises(CommandError) as exc:
        CommandLog((f, "forbid r1"))  # type: ignore[arg-type]
    assert str(exc.value) == "commands[1]: must be a Command, got str"
    with pytest.raises(CommandError) as exc:
        CommandLog((replace(f, stamp=3), replace(Resume(robot="r0"), stamp=3)))
    assert str(exc.value) == "commands: two commands share a stamp"
    later, first = replace(Resume(robot="r0"), stamp=1), replace(f, stamp=0)
    assert CommandLog((later, first)).commands == (first, later)  # stamp 0 sorts before stamp 1


def test_the_first_unknown_robot_of_several_is_named() -> None:
    log = CommandLog((Forbid(robots=("r0", "zz", "yy"), tasks=("a",)),))
    with pytest.raises(CommandError) as exc:
        log.resolve(geo())
    assert str(exc.value) == f"'{log.commands[0].label}': unknown robot 'zz'"


def test_the_resolved_layers_are_read_only() -> None:
    d = CommandLog((Forbid(robots=("r0",), tasks=("a",)), Prefer(tasks=("b",), factor=2.0))).resolve(geo())
    p = d.pairs
    for arr in (p.is_forbid, p.factor_of, p.task_type, p.task_win, p.task_forbid, p.type_win, p.type_forbid):
        assert not arr.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        p.task_win[0] = 5


@dataclass(frozen=True)
class _Unnamed(Command):
    """A command kind without a name and without a resolution rule."""

    kind: ClassVar[str] = ""


def test_a_kind_without_a_rule_is_named_by_its_class() -> None:
    with pytest.raises(CommandError, match=r"kind '_Unnamed' has no resolution rule in the command log$"):
        CommandLog((_Unnamed(),)).resolve(geo())


def test_a_forbid_of_done_tasks_only_forbids_nothing() -> None:
    rest = Instance(robots=geo().robots, tasks=geo().tasks[1:], horizon=2)
    for robots in (None, ("r0",)):
        d = CommandLog((Forbid(robots=robots, tasks=("a",)),)).resolve(rest, done=("a",))
        assert not d.forbidden.any() and d.lapsed == ()


@dataclass(frozen=True)
class _OneForm(Constraint):
    """A user's constraint with one model form; its requirement groups the first and last task."""

    kind: ClassVar[str] = "guard_one_form"
    form: str = "milp"

    def check(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> list[str]:
        return []

    def forms(self) -> frozenset[str]:
        return frozenset({"check", self.form})

    def requirements(self, instance: Instance) -> list[Any]:
        from formulations.requirements import GroupReq

        return [GroupReq(self.label, tasks=(0, instance.m - 1))]


def test_requirements_take_a_constraint_with_either_model_form_measured_on_the_instance_given() -> None:
    base = geo()
    for form in ("milp", "circuit"):
        log = CommandLog((_OneForm(form=form),))
        d = log.resolve(base)
        (req,) = d.requirements()
        assert req.tasks == (0, 2)  # type: ignore[attr-defined]
        two = Instance(robots=base.robots, tasks=base.tasks[:2], horizon=2)
        (req,) = d.requirements(two)
        assert req.tasks == (0, 1)  # type: ignore[attr-defined]
