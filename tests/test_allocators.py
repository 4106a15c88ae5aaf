"""Allocators (greedy, hungarian, auction, priority roles) and invariance to the TA method."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_costs import line, random_log

from tasking.allocation.allocators import (
    ALLOCATOR_NAMES,
    Allocator,
    Assignment,
    Auction,
    Greedy,
    Hungarian,
    PriorityRoles,
    RoleState,
    check_costs,
    get_allocator,
)
from tasking.allocation.modifiers import instant_costs, instant_pipeline, modify_costs, violations
from tasking.commands import Assign, Forbid, Interrupt, Prefer, Resume
from tasking.commands.recency import CommandLog

INF = math.inf
SETTINGS = settings(
    max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
ALL = [get_allocator(name) for name in ALLOCATOR_NAMES]


@st.composite
def cost_matrices(draw: st.DrawFn, max_n: int = 4, max_m: int = 4, zeros: bool = True) -> np.ndarray:
    """(n, m) costs: integers 0..9 (ties likely), some inf, sometimes whole rows/columns of inf."""
    n = draw(st.integers(0, max_n))
    m = draw(st.integers(0, max_m))
    vals = draw(st.lists(st.integers(0 if zeros else 1, 9), min_size=n * m, max_size=n * m))
    inf = draw(st.lists(st.booleans(), min_size=n * m, max_size=n * m))
    C = np.array(vals, dtype=float).reshape(n, m)
    C[np.array(inf, dtype=bool).reshape(n, m)] = INF
    return C


def brute_force(C: np.ndarray) -> tuple[int, float]:
    """(most finite pairs, least total cost among those) over all injective partial maps robots -> tasks."""
    n, m = C.shape
    best = (0, 0.0)
    for choice in itertools.product(range(-1, m), repeat=n):
        used = [j for j in choice if j >= 0]
        if len(used) != len(set(used)):
            continue
        if any(j >= 0 and not math.isfinite(C[i, j]) for i, j in enumerate(choice)):
            continue
        k = len(used)
        cost = float(sum(C[i, j] for i, j in enumerate(choice) if j >= 0))
        if k > best[0] or (k == best[0] and cost < best[1]):
            best = (k, cost)
    return best


def assert_valid(a: Assignment, C: np.ndarray) -> None:
    assert a.tasks.shape == (C.shape[0],)
    taken = a.tasks[a.tasks >= 0]
    assert len(set(taken.tolist())) == taken.size
    assert taken.size == 0 or taken.max() < C.shape[1]
    for i, j in a.pairs():
        assert math.isfinite(C[i, j]), f"{i}->{j} has infinite cost"


# ---- generic properties


@SETTINGS
@given(cost_matrices())
def test_hungarian_is_optimal_against_brute_force(C):
    a = Hungarian().allocate(C)
    assert_valid(a, C)
    k, cost = brute_force(C)
    assert a.count == k
    assert a.total_cost(C) == pytest.approx(cost)


@SETTINGS
@given(cost_matrices(max_n=5, max_m=5))
def test_no_allocator_assigns_an_infinite_pair(C):
    for alloc in ALL:
        a = alloc.allocate(C)
        assert_valid(a, C)
        # every allocator is maximal: no free robot is left with a finite free task
        free_rows = np.flatnonzero(a.tasks < 0)
        free_cols = np.setdiff1d(np.arange(C.shape[1]), a.tasks[a.tasks >= 0])
        assert not np.isfinite(C[np.ix_(free_rows, free_cols)]).any()


@SETTINGS
@given(cost_matrices(max_n=5, max_m=6))
def test_allocators_are_deterministic(C):
    for alloc in ALL:
        assert alloc.allocate(C) == alloc.allocate(C.copy())


@SETTINGS
@given(cost_matrices(max_n=4, max_m=5))
def test_greedy_matches_a_reference_greedy(C):
    n, m = C.shape
    out = [-1] * n
    pairs = sorted((C[i, j], i, j) for i in range(n) for j in range(m) if math.isfinite(C[i, j]))
    for _, i, j in pairs:
        if out[i] < 0 and j not in out:
            out[i] = j
    assert Greedy().allocate(C).tasks.tolist() == out


@SETTINGS
@given(cost_matrices(max_n=4, max_m=5))
def test_auction_matches_a_reference_auction(C):
    n, m = C.shape
    out = [-1] * n
    opening = [min((C[i, j] for i in range(n)), default=INF) for j in range(m)]
    for j in sorted(range(m), key=lambda j: (opening[j], j)):
        bids = [(C[i, j], i) for i in range(n) if out[i] < 0 and math.isfinite(C[i, j])]
        if bids:
            out[min(bids)[1]] = j
    assert Auction().allocate(C).tasks.tolist() == out


def test_greedy_and_auction_differ_from_the_optimum():
    C = np.array([[1.0, 2.0], [2.0, 100.0]])
    assert Greedy().allocate(C).tasks.tolist() == [0, 1]  # 1 + 100
    assert Hungarian().allocate(C).tasks.tolist() == [1, 0]  # 2 + 2
    # auction order by opening bid: task 0 (1), task 1 (3), task 2 (4); task 1 is sold to the only
    # free robot at 9 before task 2 comes up, where greedy takes the cheaper 4
    C = np.array([[1.0, 3.0, 9.0], [2.0, 9.0, 4.0]])
    assert Auction().allocate(C).tasks.tolist() == [0, 1]
    assert Greedy().allocate(C).tasks.tolist() == [0, 2]
    assert Hungarian().allocate(C).tasks.tolist() == [0, 2]
    C = np.array([[5.0, 1.0], [4.0, 8.0], [3.0, 9.0]])
    assert Auction().allocate(C).tasks.tolist() == [1, -1, 0]


def test_rectangular_empty_and_all_inf():
    for alloc in ALL:
        assert alloc.allocate(np.zeros((3, 0))).tasks.tolist() == [-1, -1, -1]
        assert alloc.allocate(np.zeros((0, 2))).tasks.tolist() == []
        assert alloc.allocate(np.full((2, 3), INF)).tasks.tolist() == [-1, -1]
        C = np.array([[INF, 5.0, INF], [INF, INF, INF], [INF, 1.0, 2.0]])
        a = alloc.allocate(C)
        assert_valid(a, C)
        assert a.tasks[1] == -1
    C = np.array([[INF, 5.0, INF], [INF, INF, INF], [INF, 1.0, 2.0]])
    assert Hungarian().allocate(C).tasks.tolist() == [1, -1, 2]


def test_hungarian_prefers_more_pairs_over_cheaper_ones():
    C = np.array([[1.0, 1000.0], [2.0, INF]])
    assert Hungarian().allocate(C).tasks.tolist() == [1, 0]
    assert Greedy().allocate(C).tasks.tolist() == [0, -1]


def test_hungarian_handles_huge_and_tiny_costs():
    assert Hungarian().allocate(np.array([[1e300, 1e-300], [1e-300, INF]])).tasks.tolist() == [1, 0]
    assert Hungarian().allocate(np.array([[1e300, 1e300], [1e-300, INF]])).tasks.tolist() == [1, 0]
    assert Hungarian().allocate(np.array([[1e-300, 2e-300], [2e-300, 1e300]])).tasks.tolist() == [1, 0]


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (np.array([[1.0, math.nan]]), r"costs\[0\]\[1\]: is NaN"),
        (np.array([[1.0], [-2.0]]), r"costs\[1\]\[0\]: is negative"),
        (np.ones(3), "must be a 2-D"),
        ([["x"]], "must be a numeric"),
    ],
)
def test_bad_costs_are_rejected(bad, message):
    for alloc in ALL:
        with pytest.raises(ValueError, match=message):
            alloc.allocate(bad)
    with pytest.raises(ValueError, match=message):
        check_costs(bad)


def test_assignment_value_object():
    a = Assignment(np.array([2, -1, 0]))
    assert a.count == 2 and a.n == 3 and a.pairs() == [(0, 2), (2, 0)]
    assert a.total_cost(np.array([[1.0, 2.0, 3.0], [0, 0, 0], [4.0, 5.0, 6.0]])) == 7.0
    assert a.to_ids(["r0", "r1", "r2"], ["a", "b", "c"]) == {"r0": "c", "r1": None, "r2": "a"}
    assert a == Assignment([2, -1, 0]) and hash(a) == hash(Assignment([2, -1, 0]))
    with pytest.raises(ValueError):
        a.tasks[0] = 1
    with pytest.raises(ValueError, match="task 1 is assigned to more than one robot"):
        Assignment([1, 1])
    with pytest.raises(ValueError, match=r"tasks\[0\]: must be a task index or -1"):
        Assignment([-2, 0])
    with pytest.raises(ValueError, match="robot_ids"):
        a.to_ids(["r0"], ["a", "b", "c"])
    assert Assignment.none(2).tasks.tolist() == [-1, -1]


def test_registry():
    assert ALLOCATOR_NAMES == ("greedy", "hungarian", "auction", "priority")
    for name in ALLOCATOR_NAMES:
        alloc = get_allocator(name)
        assert alloc.name == name
        assert isinstance(alloc, Allocator)
    with pytest.raises(
        ValueError, match="allocator: unknown name 'optimal'; valid: greedy, hungarian, auction, priority"
    ):
        get_allocator("optimal")


# ---- priority roles (thesis 7.4.4)


def test_roles_go_in_priority_order_not_globally_optimal():
    # role 0 (striker) goes to its cheapest robot even though the total would be lower otherwise
    C = np.array([[1.0, 2.0], [2.0, 100.0]])
    assert PriorityRoles().allocate(C).tasks.tolist() == [0, 1]
    assert PriorityRoles(priority=(1, 0)).allocate(C).tasks.tolist() == [1, 0]
    # one role more than players: the lowest-priority role stays free
    C = np.array([[3.0, 1.0, 1.0], [1.0, 3.0, 1.0]])
    assert PriorityRoles().allocate(C).tasks.tolist() == [1, 0]
    assert PriorityRoles(priority=(2.0, 1.0, 0.0)).allocate(C).tasks.tolist() == [2, 1]


def test_hysteresis_keeps_the_current_role_unless_clearly_worse():
    roles = PriorityRoles(alpha=0.5)
    state = RoleState(np.array([1, 0]), np.array([0.0, 0.0]))
    C = np.array([[8.0, 10.0], [10.0, 8.0]])  # without hysteresis they would swap
    step = roles.step(C, state, now=1.0)
    assert step.assignment.tasks.tolist() == [1, 0]
    assert step.state.since.tolist() == [0.0, 0.0]  # kept roles keep their since
    assert step.effective_costs.tolist() == [[8.0, 5.0], [5.0, 8.0]]
    C = np.array([[1.0, 10.0], [10.0, 1.0]])  # now clearly better to swap (1 < 0.5 * 10)
    step = roles.step(C, state, now=2.0)
    assert step.assignment.tasks.tolist() == [0, 1]
    assert step.state.since.tolist() == [2.0, 2.0]
    assert PriorityRoles(alpha=1.0).step(
        np.array([[8.0, 10.0], [10.0, 8.0]]), state
    ).assignment.tasks.tolist() == [
        0,
        1,
    ]


def test_minimum_hold_time_with_an_injected_clock():
    roles = PriorityRoles(alpha=0.9, beta=2.0)
    C_bad = np.array([[1.0, 100.0], [100.0, 1.0]])  # both would rather swap
    first = roles.step(np.array([[100.0, 1.0], [1.0, 100.0]]), None, now=10.0)
    assert first.assignment.tasks.tolist() == [1, 0]
    state = first.state
    assert state.since.tolist() == [10.0, 10.0]
    held = roles.step(C_bad, state, now=11.5)  # 1.5 < beta: keep
    assert held.assignment.tasks.tolist() == [1, 0]
    assert held.effective_costs.tolist() == [[INF, 0.0], [0.0, INF]]
    assert held.state.since.tolist() == [10.0, 10.0]
    free = roles.step(C_bad, held.state, now=12.0)  # 2.0 == beta: the hold is over
    assert free.assignment.tasks.tolist() == [0, 1]
    assert free.state.since.tolist() == [12.0, 12.0]
    again = roles.step(np.array([[100.0, 1.0], [1.0, 100.0]]), free.state, now=13.0)  # held again
    assert again.assignment.tasks.tolist() == [0, 1]


def test_a_supervisor_command_breaks_a_hold():
    roles = PriorityRoles(beta=5.0)
    state = RoleState(np.array([0, 1]), np.array([0.0, 0.0]))
    C = np.array([[INF, 3.0], [2.0, 4.0]])  # robot 0 was forbidden its role 0
    step = roles.step(C, state, now=1.0)
    assert step.assignment.tasks.tolist() == [-1, 1]  # robot 1 still holds role 1; nobody else can take 0
    # an assignment of role 1 to robot 0 (column 1 inf elsewhere) wins over robot 1's hold
    C = np.array([[INF, 0.0], [2.0, INF]])
    step = roles.step(C, state, now=1.0)
    assert step.assignment.tasks.tolist() == [1, 0]


def test_ties_favour_the_holder():
    state = RoleState(np.array([-1, 0]), np.array([-INF, 0.0]))
    C = np.array([[0.0, 5.0], [0.0, 5.0]])  # both 0 on role 0 (e.g. an any-robot assignment)
    assert PriorityRoles(alpha=1.0).step(C, state).assignment.tasks.tolist() == [1, 0]


def test_priority_roles_validation():
    for kwargs, message in (
        ({"alpha": 0.0}, "alpha"),
        ({"alpha": 1.5}, "alpha"),
        ({"beta": -1.0}, "beta"),
        ({"beta": INF}, "beta"),
        ({"priority": (0.0, math.nan)}, r"priority\[1\]"),
    ):
        with pytest.raises(ValueError, match=message):
            PriorityRoles(**kwargs)
    with pytest.raises(ValueError, match="priority: 1 ranks for 2 roles"):
        PriorityRoles(priority=(0,)).allocate(np.ones((2, 2)))
    with pytest.raises(ValueError, match="state.roles: 1 robots"):
        PriorityRoles().step(np.ones((2, 2)), RoleState([0], [0.0]))
    with pytest.raises(ValueError, match=r"state.roles\[0\]: role 5 does not exist"):
        PriorityRoles().step(np.ones((2, 2)), RoleState([5, -1], [0.0, 0.0]))
    with pytest.raises(ValueError, match="now"):
        PriorityRoles().step(np.ones((2, 2)), None, now=math.nan)
    with pytest.raises(ValueError, match="roles: a role is held by more than one robot"):
        RoleState([1, 1], [0.0, 0.0])
    with pytest.raises(ValueError, match="since"):
        RoleState([1, 0], [0.0])


def test_soccer_supervisor_examples():
    """Thesis 7.4.4: a fixed goalkeeper, and the clearing action forbidding the striker role."""
    # roles in priority order: striker, goalkeeper, supporter, defender (one more than players)
    roles = ("striker", "goalkeeper", "supporter", "defender")
    inst = line(3, 4, roles)
    C = np.array([[1.0, 5.0, 2.0, 3.0], [2.0, 4.0, 1.0, 2.0], [3.0, 1.0, 3.0, 1.5]])
    keeper = Assign(task="t1", robot="r0")  # r0 is the dedicated goalkeeper
    clearing = Forbid(robots=("r1", "r2"), tasks=("t0",))  # only the keeper may play the ball
    pr = PriorityRoles(alpha=0.8, beta=0.5)
    d = CommandLog((keeper,)).resolve(inst)
    first = pr.step(modify_costs(C, d).costs, None, now=0.0)
    assert first.assignment.tasks.tolist() == [1, 0, 2]  # striker to r1, the cheapest field player
    d = CommandLog((keeper, clearing)).resolve(inst)
    during = pr.step(modify_costs(C, d).costs, first.state, now=1.0)
    assert during.assignment.tasks.tolist() == [1, 2, 3]  # nobody plays the striker role meanwhile
    after = pr.step(modify_costs(C, CommandLog((keeper,)).resolve(inst)).costs, during.state, now=2.0)
    assert after.assignment.tasks[1] == 0  # clearing over: a field player approaches the ball again
    # the keeper is the last robot on the field: the fixed allocation is cancelled
    alone = pr.step(modify_costs(C[:1], CommandLog(()).resolve(line(1, 4, roles))).costs, None, now=3.0)
    assert alone.assignment.tasks.tolist() == [0]  # the goalkeeper robot takes the striker role


# ---- invariance to the task-allocation method (thesis 5.3.1, 5.3.3)


def test_one_command_log_drives_every_allocator_unchanged():
    inst = line(4, 6)
    C = instant_costs(inst)
    log = CommandLog(
        (
            Forbid(robots=("r0",), task_types=("victim",)),
            Prefer(robots=("r0",), tasks=("t3",), factor=0.25),  # forbid, then prefer: prefer on (r0, t3)
            Interrupt(robot="r1"),
            Assign(task="t4", robot="r1"),  # r1 does t4 only
            Assign(task="t1", robot="r2"),
            Prefer(task_types=("explore",), factor=2.0),
            Interrupt(robot="r3"),
            Resume(robot="r3"),
        )
    )
    d = log.resolve(inst)
    mc = modify_costs(C, d)
    assert mc.conflicts == ()
    results = {}
    for alloc in ALL:
        a = alloc.allocate(mc.costs)  # the same modified costs, no allocator-specific handling
        assert_valid(a, mc.costs)
        assert violations(a, d) == (), alloc.name
        assert a.tasks[1] == 4 and a.tasks[2] == 1
        assert a.tasks[0] in (0, 2, 3, -1) and a.tasks[0] != 5
        results[alloc.name] = a.tasks.tolist()
    assert results["hungarian"] == [3, 4, 1, 5]


@SETTINGS
@given(random_log(max_robots=4, max_tasks=5, max_commands=8))
def test_every_allocator_respects_every_hard_command(case):
    inst, commands, C = case
    res = instant_pipeline(inst, commands, costs=C)  # conflicting commands refused (reject policy)
    d, mc = res.directives, res.modified
    assert mc.conflicts == ()
    for alloc in ALL:
        a = alloc.allocate(mc.costs)
        assert_valid(a, mc.costs)
        for i, j in a.pairs():
            assert not d.forbidden[i, j]
        for i in np.flatnonzero(d.interrupted):
            held = [x.task for x in d.assignments if i in x.robots]
            assert a.tasks[i] == -1 or a.tasks[i] in held  # an interrupted robot only does newer assignments
        for x in d.assignments:
            holders = np.flatnonzero(a.tasks == x.task)
            if len(x.robots) == 1:
                assert holders.tolist() == [x.robots[0]], (alloc.name, x.label)  # always met
            elif holders.size:
                assert holders[0] in x.robots
        unmet = violations(a, d)
        if alloc.name == "hungarian":
            assert unmet == ()  # maximum cardinality, then least cost: meets every assignment
        else:
            assert all("does not hold" in u for u in unmet)  # only competing any-robot assignments
