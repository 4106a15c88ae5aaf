"""The instantaneous pipeline: exact outputs that kill mutmut survivors (issue 19, bench/results/mutation.md).

``tasking.costs`` (now ``tasking.allocation.modifiers``) was run under mutmut 3 at commit 58f5422
(``python -m bench.mutation costs``); each test here was seen failing on the mutant it names,
applied by hand in a scratch copy of that commit.  The last three tests cover public functions of
``tasking.command_log`` (now ``tasking.commands.recency``) that the fast selection did not reach.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
import pytest

import tasking.allocation.modifiers as modifiers_module
from tasking.allocation.allocators import Assignment
from tasking.allocation.modifiers import ZERO_COST, instant_costs, instant_pipeline, modify_costs, violations
from tasking.commands import Assign, CommandError, ExcludeSequence, Forbid, Interrupt, Prefer
from tasking.commands.recency import CommandLog
from tasking.constraints import Constraint, Precede
from tasking.instance import Instance, Robot, Task
from tasking.plan import evaluate


def line(n: int = 2, m: int = 3, row0: list[list[float]] | None = None) -> Instance:
    """n robots, m tasks; row-0 cost of robot i for task j is ``row0[i][j]`` (default 10 (i + 1) + j + 1)."""
    C = (
        np.array(row0)
        if row0 is not None
        else np.array([[10.0 * (i + 1) + j + 1 for j in range(m)] for i in range(n)])
    )
    K = np.ones((n, m + 1, m))
    K[:, 0, :] = C
    return Instance(
        robots=tuple(Robot(f"r{i}") for i in range(n)),
        tasks=tuple(Task(f"t{j}", "victim" if j % 2 else "explore") for j in range(m)),
        costs=K,
    )


# ---- instant_costs and the costs= / done= arguments of instant_pipeline


def test_instant_costs_lifts_a_zero_cost_only() -> None:
    """A task at the robot's position (cost 0) costs ZERO_COST; a cost of 1 stays 1 (mutants 7, 9)."""
    inst = line(2, 3, [[0.0, 1.0, 2.0], [3.0, 0.0, 1.0]])
    assert instant_costs(inst).tolist() == [[ZERO_COST, 1.0, 2.0], [3.0, ZERO_COST, 1.0]]


def test_instant_pipeline_uses_the_given_costs_lifting_zeros() -> None:
    """``costs=`` replaces the row 0, 0 raised to ZERO_COST (instant_pipeline 8, 11-15; _lift_zero 1-8)."""
    inst = line(2, 3)
    given = [[5.0, 0.0, 1.0], [2.0, 3.0, 4.0]]
    res = instant_pipeline(inst, [Assign(task="t2", robot="r1")], costs=given)
    assert res.modified.original.tolist() == [[5.0, ZERO_COST, 1.0], [2.0, 3.0, 4.0]]
    assert res.modified.costs.tolist() == [[5.0, ZERO_COST, np.inf], [np.inf, np.inf, 0.0]]
    assert given[0][1] == 0.0  # the input is not written to
    ints = instant_pipeline(inst, costs=[[5, 0, 1], [2, 3, 4]])  # integers: lifted in float (_lift_zero 3, 5)
    assert ints.modified.costs.tolist() == [[5.0, ZERO_COST, 1.0], [2.0, 3.0, 4.0]]
    with pytest.raises(ValueError, match="costs: must be a numeric"):
        instant_pipeline(inst, costs=[["a", "b", "c"], ["d", "e", "f"]])
    with pytest.raises(
        ValueError, match=r"costs: shape \(3, 2\) does not match the directives' \(n, m\) = \(2, 3\)"
    ):
        instant_pipeline(inst, costs=np.ones((3, 2)))
    with pytest.raises(ValueError, match=r"costs\[1\]\[0\]: is negative"):
        instant_pipeline(inst, costs=[[1.0, 1.0, 1.0], [-1.0, 1.0, 1.0]])


def test_instant_pipeline_without_conflicts_returns_empty_tuples() -> None:
    """No conflict: ``conflicts`` and ``refused`` are empty tuples (mutant 29)."""
    res = instant_pipeline(line(2, 3), [Assign(task="t0", robot="r0")])
    assert res.conflicts == () and isinstance(res.conflicts, tuple)
    assert res.refused == ()


def test_done_tasks_lapse_in_both_resolutions() -> None:
    """A command about a done task lapses, also in the second resolution after a refusal (mutants 20, 44)."""
    inst = line(2, 3)
    gone = Assign(task="gone", robot="r1")
    res = instant_pipeline(inst, [gone], done=("gone",))
    assert res.directives.lapsed == ("#0 assign gone to r1: task gone is done",)
    with pytest.raises(CommandError, match="unknown task 'gone'"):
        instant_pipeline(inst, [gone])
    log = CommandLog((Assign(task="t0", robot="r0"), Assign(task="t1", robot="r0"), gone))
    res = instant_pipeline(inst, log, done=("gone",))
    assert res.refused == ("#1 assign t1 to r0",)
    assert res.directives.lapsed == ("#2 assign gone to r1: task gone is done",)
    assert [a.label for a in res.directives.assignments] == ["#0 assign t0 to r0"]


# ---- violations


def test_violations_reads_an_assignment_object() -> None:
    """An object with ``.tasks`` (an allocator's ``Assignment``) is read through it (mutants 6, 12, 13)."""
    inst = line(2, 3)
    d = CommandLog((Forbid(robots=("r0",), tasks=("t1",)), Assign(task="t2", robot="r1"))).resolve(inst)
    assert violations(Assignment(np.array([0, 2])), d) == ()
    assert violations(Assignment(np.array([1, -1])), d) == (
        "robot 0 does task 1 against '#0 forbid r0 from tasks t1'",
        "'#1 assign t2 to r1' does not hold: task 2 is not on an allowed robot",
    )


def test_violations_schedule_the_one_task_routes_with_the_precedences() -> None:
    """A hard precedence's lag is met by waiting: the check must see the wait (violations 78)."""
    inst = line(2, 3)  # r0 completes t0 at 11, r1 completes t1 at 22 when neither waits
    d = CommandLog((Precede(before="t0", after="t1", lag=20.0),)).resolve(inst)
    assert violations([0, 1], d) == ()  # t1 waits for t0 + 20 = 31
    assert violations([-1, 1], d) == (f"'{d.labels[0]}' does not hold: t1 is planned without t0",)


# ---- input checks


def test_the_first_cell_not_above_zero_is_named_not_a_small_one() -> None:
    """A cost below 1 is valid; the error names the bad cell after it (_check_positive 9)."""
    inst = line(2, 3)
    C = instant_costs(inst)
    C[0, 0], C[1, 2] = 0.5, -1.0
    with pytest.raises(ValueError, match=r"^costs\[1\]\[2\]: is negative \(-1\)$"):
        modify_costs(C, CommandLog().resolve(inst))


# ---- conflicts: the matching that finds the Hall violator


def test_a_conflict_found_after_an_augmenting_path_names_only_its_violator() -> None:
    """Task order t0, t1, t2, t3: t1 gets r0 only by moving t0 to r1 (an augmenting path of length 3).

    Only {t2, t3} (both need r2) conflicts; a matching that does not augment leaves t1 out as
    well and reports a second, false conflict (_kuhn 24, 34, 38, 41, 43).
    """
    inf = np.inf
    inst = line(3, 4)
    C = np.array([[1.0, 1.0, inf, inf], [1.0, inf, inf, inf], [inf, inf, 1.0, 1.0]])
    d = CommandLog(tuple(Assign(task=f"t{j}") for j in range(4))).resolve(inst)
    mc = modify_costs(C, d)
    assert mc.conflict_sets == ((2, 3),)
    assert mc.conflicts == (
        f"'{d.labels[2]}', '{d.labels[3]}' cannot all hold: "
        "2 assigned tasks need their own robots, only 1 can take them",
    )


def test_the_source_array_stays_integer_with_a_constraint_object() -> None:
    """A constraint object's impossible pairs keep an integer source array (_Provenance.array 10)."""
    inst = line(2, 3)
    d = CommandLog((Precede(before="t0", after="t1"), Forbid(robots=("r0",), tasks=("t2",)))).resolve(inst)
    mc = modify_costs(instant_costs(inst), d)
    assert mc.source.dtype == np.int64
    assert mc.source.tolist() == [[-1, 0, 1], [-1, 0, -1]]
    assert [mc.source_of(i, j) for i in range(2) for j in range(3)] == [-1, 0, 1, -1, 0, -1]
    assert mc.explain(1, 1) == d.labels[0]


# ---- tasking.command_log: public functions the fast selection left uncovered (coverage)


def test_log_length_append_and_hard_labels() -> None:
    """``len``, ``append`` (stamps the next position) and ``hard_labels`` (hard commands only)."""
    log = CommandLog(
        (Forbid(robots=("r0",), tasks=("t1",)), Prefer(robots=("r0",), tasks=("t1",), factor=0.5))
    )
    assert len(log) == 2
    assert log.hard_labels() == ["#0 forbid r0 from tasks t1"]
    longer = log.append(Assign(task="t2", robot="r1"))
    assert len(log) == 2 and len(longer) == 3  # a new log; the old one is unchanged
    assert [c.stamp for c in longer.commands] == [0, 1, 2]
    assert longer.hard_labels() == ["#0 forbid r0 from tasks t1", "#2 assign t2 to r1"]


def test_newest_at_and_newest_forbid_at() -> None:
    """A prefer newer than a forbid is the newest command; the forbid stays the newest forbid."""
    log = CommandLog(
        (Forbid(robots=("r0",), tasks=("t1",)), Prefer(robots=("r0",), tasks=("t1",), factor=0.5))
    )
    pairs = log.resolve(line(2, 3)).pairs
    assert pairs.newest_at([0, 0, 1], [1, 0, 1]).tolist() == [1, -1, -1]
    assert pairs.newest_forbid_at([0, 0, 1], [1, 0, 1]).tolist() == [0, -1, -1]


def test_a_resolved_exclusion_checks_itself() -> None:
    """``ResolvedExclude``: the protocol's ``check``, ``violation``, ``penalty``, no precedences."""
    inst = line(2, 3)
    d = CommandLog((ExcludeSequence(pairs=(("t0", "t1"),)),)).resolve(inst)
    (x,) = d.exclusions
    routes = {"r0": ("t0", "t1"), "r1": ()}
    ev = evaluate(inst, routes, 2)
    assert x.check(inst, routes, ev) == ["r0 does t0 then t1 against '#0 exclude t0->t1'"]
    assert x.violation(inst, routes, ev) == 1.0
    assert x.check(inst, {"r0": ("t1", "t0"), "r1": ()}, ev) == []
    assert (x.hard, x.penalty, x.schedule_precedences(inst)) == (True, 0.0, ())
    assert d.violations(inst, routes) == ["r0 does t0 then t1 against '#0 exclude t0->t1'"]


def test_a_task_whose_free_robots_cannot_do_it_names_both_reasons() -> None:
    """t0 to any robot: r0 is bound to t1, r1 has an infinite cost for t0 (_conflicts 4th reason)."""
    inst = line(2, 3)
    C = instant_costs(inst)
    C[1, 0] = np.inf
    d = CommandLog((Assign(task="t0"), Assign(task="t1", robot="r0"))).resolve(inst)
    mc = modify_costs(C, d)
    assert mc.conflict_sets == ((0, 1),)
    assert mc.conflicts == (
        f"'{d.labels[0]}', '{d.labels[1]}' cannot all hold: "
        "the allowed robots are bound to other tasks or cannot do the task (infinite cost)",
    )


# ---- the second run (commit fbc92ec, tasking/allocation/modifiers.py): the functions not run before


def test_the_hall_violator_follows_every_robot_of_a_reached_task() -> None:
    """t0 (r0 or r1) holds r0, t1 holds r1, t2 needs r0: all three conflict (_conflicts 18).

    Reaching t0 through r0 (already seen), the search must go on to t0's other robot r1 and t1.
    """
    inf = np.inf
    C = np.array([[1.0, inf, 1.0], [1.0, 1.0, inf]])
    d = CommandLog(tuple(Assign(task=f"t{j}") for j in range(3))).resolve(line(2, 3))
    mc = modify_costs(C, d)
    assert mc.conflict_sets == ((0, 1, 2),)
    assert mc.conflicts == (
        f"'{d.labels[0]}', '{d.labels[1]}', '{d.labels[2]}' cannot all hold: "
        "3 assigned tasks need their own robots, only 2 can take them",
    )


def test_a_repeated_conflict_does_not_hide_the_next_one() -> None:
    """t0 and t1 both bind r0 alone, t2 and t3 both bind r1 alone (_conflicts 40).

    Each pair of tasks blocks the other's robot, so t1 finds the same conflict as t0; the search
    must go on to t2 and t3.
    """
    d = CommandLog(tuple(Assign(task=f"t{j}", robot=f"r{j // 2}") for j in range(4))).resolve(line(2, 4))
    mc = modify_costs(np.ones((2, 4)), d)
    assert mc.conflict_sets == ((0, 1), (2, 3))
    assert len(mc.conflicts) == 2


def test_non_numeric_costs_are_refused_by_name() -> None:
    d = CommandLog(()).resolve(line(2, 3))
    with pytest.raises(ValueError, match=r"^costs: must be a numeric \(n, m\) array$"):
        modify_costs([["a", "b", "c"], ["d", "e", "f"]], d)  # _as_costs 7


def test_a_soft_interrupt_of_factor_two_scales_its_row_in_any_block(monkeypatch: pytest.MonkeyPatch) -> None:
    """Factor exactly 2 (_scaled 26: ``s != 2.0``), one task column, blocks of 4 rows (_scaled 73)."""
    inst = line(5, 1)
    C = np.arange(1.0, 6.0).reshape(5, 1)
    d = CommandLog((Interrupt(robot="r0", hard=False, factor=2.0),)).resolve(inst)
    want = C.copy()
    want[0] *= 2.0
    np.testing.assert_array_equal(modify_costs(C, d).costs, want)
    for block in (4, 1):  # 4 rows a block; each row its own block (r0's: no other special row)
        monkeypatch.setattr(modifiers_module, "_BLOCK", block)
        np.testing.assert_array_equal(modify_costs(C, d).costs, want)


@dataclasses.dataclass(frozen=True)
class _CheckOnly(Constraint):
    """A user's constraint with a plan check only (no instant cost form)."""

    kind: ClassVar[str] = "guard_check_only"

    def check(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> list[str]:
        return []


def test_a_constraint_without_a_cost_form_does_not_stop_the_next_ones() -> None:
    """A Precede after a check-only constraint still makes its pairs impossible (_constraint_costs 22)."""
    inst = line(2, 3)
    alone = modify_costs(instant_costs(inst), CommandLog((Precede(before="t0", after="t1"),)).resolve(inst))
    d = CommandLog((_CheckOnly(), Precede(before="t0", after="t1"))).resolve(inst)
    mc = modify_costs(instant_costs(inst), d)
    np.testing.assert_array_equal(mc.costs, alone.costs)
    assert np.isinf(mc.costs[:, 1]).all()
    assert mc.source.tolist() == [[-1, 1, -1], [-1, 1, -1]]


def test_directives_without_an_instance_leave_out_the_constraint_costs() -> None:
    """Constraint objects are measured against ``Directives.instance``; without it they add no cost.

    (_constraint_costs 2 would call ``instant`` with no instance.)  This pins the present behaviour.
    """
    inst = line(2, 3)
    d = CommandLog((Precede(before="t0", after="t1"),)).resolve(inst)
    mc = modify_costs(instant_costs(inst), dataclasses.replace(d, instance=None))
    np.testing.assert_array_equal(mc.costs, instant_costs(inst))
