"""The per-type corrections of the cost product (``tasking.allocation.modifiers._scaled``).

``_scaled`` multiplies every row by the per-task factors in one pass and then redoes, in
cache, only the cells whose factor is another: for each (robot, type) entry of the per-type
layer the tasks of that type whose per-task command is older, and a soft-interrupted row
whole.  These tests put several types, per-task commands older and newer than the per-type
entries, and soft interrupts on the same rows, and compare with the dense oracle of
``tests/dense_reference.py`` to the bit, in every row blocking.  The factors are not powers of
two, so a product formed in another order (cost times factor times interrupt) differs.

Also the shortcut of the conflict search's matching (``_kuhn``: a task's lowest free robot
without a search), against the dense reference's search alone.
"""

from __future__ import annotations

import math
from unittest import mock

import numpy as np
from dense_reference import _kuhn as dense_kuhn
from dense_reference import modify_dense, resolve_dense
from hypothesis import given
from hypothesis import strategies as st

import tasking.allocation.modifiers as modifiers_module
from tasking.allocation.modifiers import modify_costs
from tasking.commands import Command, Forbid, Interrupt, Prefer, Resume
from tasking.commands.recency import CommandLog
from tasking.instance import Instance, Robot, Task
from tasking.testing.strategies import property_settings

TYPES = ("a", "b", "c")
FACTORS = (0.3, 0.7, 1.3, 3.1)  # not powers of two: the order of the products shows in the bits
BLOCKS = (1 << 16, 1, 7, 20)  # the default, one row a block, blocks splitting the rows


def _instance(C: np.ndarray, types: list[str]) -> Instance:
    n, m = C.shape
    K = np.ones((n, m + 1, m))
    K[:, 0, :] = C
    return Instance(
        robots=tuple(Robot(f"r{i}") for i in range(n)),
        tasks=tuple(Task(f"t{j}", types[j]) for j in range(m)),
        costs=K,
    )


def _same_as_dense(C: np.ndarray, inst: Instance, commands: list[Command]) -> np.ndarray:
    """The modified costs, checked against the dense oracle in every row blocking."""
    log = CommandLog(tuple(commands))
    want = modify_dense(C, resolve_dense(log, inst)).costs
    d = log.resolve(inst)
    for block in BLOCKS:
        with mock.patch.object(modifiers_module, "_BLOCK", block):
            got = modify_costs(C, d).costs
        np.testing.assert_array_equal(got, want, err_msg=f"_BLOCK = {block}")
    return want


def test_a_row_with_several_types_and_a_soft_interrupt_matches_the_dense_oracle() -> None:
    C = np.array([[3.0, 5.0, 7.0, 11.0, 13.0], [2.0, 4.0, 6.0, 8.0, 10.0], [9.0, 9.0, 9.0, 9.0, 9.0]])
    types = ["a", "a", "b", "b", "c"]
    inst = _instance(C, types)
    commands: list[Command] = [
        Prefer(task_types=("a",), factor=0.7),  # all robots, type a: older than r0's and r1's entries
        Prefer(robots=("r0", "r1"), task_types=("a", "b"), factor=1.3),  # per-type entries
        Prefer(tasks=("t1", "t3"), factor=3.1),  # all robots, newer than the entries on t1 and t3
        Forbid(robots=("r1",), task_types=("c",)),  # a hard forbid entry
        Interrupt(robot="r0", hard=False, factor=0.3),  # r0 is redone whole
        Interrupt(robot="r1", hard=False, factor=0.7),
        Resume(robot="r1"),  # r1 has entries and no soft interrupt
    ]
    got = _same_as_dense(C, inst, commands)
    # the factor of each pair formed first, then multiplied by the cost
    want = np.array(
        [
            [3.0 * (1.3 * 0.3), 5.0 * (3.1 * 0.3), 7.0 * (1.3 * 0.3), 11.0 * (3.1 * 0.3), 13.0 * 0.3],
            [2.0 * 1.3, 4.0 * 3.1, 6.0 * 1.3, 8.0 * 3.1, math.inf],
            [9.0 * 0.7, 9.0 * 3.1, 9.0, 9.0 * 3.1, 9.0],
        ]
    )
    np.testing.assert_array_equal(got, want)


def test_a_per_type_entry_at_log_position_zero_scales_the_tasks_without_a_per_task_command() -> None:
    # position 0 is a valid entry (type_win >= 0, not > 0): t0 and t1 have no per-task command
    C = np.array([[3.0, 5.0, 7.0], [2.0, 4.0, 6.0]])
    inst = _instance(C, ["a", "a", "b"])
    commands: list[Command] = [
        Prefer(robots=("r0",), task_types=("a",), factor=1.3),
        Prefer(tasks=("t1",), factor=0.7),
    ]
    want = np.array([[3.0 * 1.3, 5.0 * 0.7, 7.0], [2.0, 4.0 * 0.7, 6.0]])
    np.testing.assert_array_equal(_same_as_dense(C, inst, commands), want)


_Case = tuple[np.ndarray, Instance, list[Command]]


@st.composite
def _case(draw: st.DrawFn) -> _Case:
    """Costs (some inf), task types, and a log of per-type, per-task, sparse and soft-interrupt commands."""
    n = draw(st.integers(1, 6))
    m = draw(st.integers(1, 8))
    types = draw(st.lists(st.sampled_from(TYPES), min_size=m, max_size=m))
    vals = draw(st.lists(st.integers(1, 20), min_size=n * m, max_size=n * m))
    C = np.array(vals, dtype=float).reshape(n, m)
    C[C > 18] = math.inf
    rids = [f"r{i}" for i in range(n)]
    tids = [f"t{j}" for j in range(m)]
    present = sorted(set(types))
    robots = st.lists(st.sampled_from(rids), min_size=1, unique=True).map(tuple)
    tasks = st.lists(st.sampled_from(tids), min_size=1, unique=True).map(tuple)
    task_types = st.lists(st.sampled_from(present), min_size=1, unique=True).map(tuple)
    factor = st.sampled_from(FACTORS)
    command = st.one_of(
        st.builds(Prefer, robots=robots, task_types=task_types, factor=factor),  # per-type entries
        st.builds(Forbid, robots=robots, task_types=task_types, hard=st.booleans(), factor=factor),
        st.builds(Prefer, task_types=task_types, factor=factor),  # per-task, all robots
        st.builds(Prefer, tasks=tasks, factor=factor),
        st.builds(Forbid, tasks=tasks, hard=st.booleans(), factor=factor),
        st.builds(Prefer, robots=robots, tasks=tasks, factor=factor),  # sparse pairs
        st.builds(Interrupt, robot=st.sampled_from(rids), hard=st.just(False), factor=factor),
        st.builds(Resume, robot=st.sampled_from(rids)),
    )
    return C, _instance(C, types), draw(st.lists(command, max_size=12))


@property_settings(max_examples=80)
@given(_case())
def test_the_corrected_product_equals_the_dense_oracle(case: _Case) -> None:
    C, inst, commands = case
    _same_as_dense(C, inst, commands)


@property_settings(max_examples=150)
@given(
    st.integers(1, 7).flatmap(
        lambda nq: st.integers(1, 7).flatmap(
            lambda n: st.lists(st.booleans(), min_size=nq * n, max_size=nq * n).map(
                lambda bits: np.array(bits, dtype=bool).reshape(nq, n)
            )
        )
    )
)
def test_the_matching_of_the_conflict_search_equals_the_dense_reference(zero: np.ndarray) -> None:
    # _kuhn takes a task's lowest free robot without a search when it has one, and searches
    # augmenting paths otherwise: the same matching as the search alone (the dense reference)
    got, want = modifiers_module._kuhn(zero), dense_kuhn(zero)
    assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))


def test_the_free_end_of_an_augmenting_path_is_not_taken_again() -> None:
    # t0 takes r0; t1 (only r0) moves t0 to r1 by a search; t2 (only r1) then finds no free robot
    zero = np.array([[True, True], [True, False], [False, True]])
    task_robot, robot_task = modifiers_module._kuhn(zero)
    assert task_robot.tolist() == [1, 0, -1] and robot_task.tolist() == [1, 0]
