"""The peers read the shared cost form: their translation equals the old per-robot translation.

The reference below is the per-robot translation the peers used before they read the shared
form: dense ``(n, m + 1, m)`` integer arrays, the bans applied per robot, one
``(m + n + 1)^2`` node matrix per robot, deduplicated.  Every robot's matrix in the new
translation (its PyVRP profile, its OR-Tools transit matrices) must equal the reference, and
the number of distinct matrices must agree: the peers then build the same model and, with the
same seed and stopping point, return the same plan.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from formulations.costmodel import CostModel
from formulations.requirements import AssignReq, ExcludeReq, ForbidReq
from tasking.commands import Assign, Command, ExcludeSequence, Forbid, Prefer
from tasking.families import generate
from tasking.instance import Instance, Robot, Task
from tasking.plan import validate
from tasking.planning.peers import solve_peer
from tasking.planning.peers.base import TIME_SCALE, PeerProblem, build_problem, node_matrix, vehicle_classes
from tasking.testing.strategies import command_sets, property_settings, small_instances

# ------------------------------------------------------------------ the old per-robot reference


def _dense(prob: PeerProblem) -> tuple[Any, Any, Any]:
    """Possible moves, scaled costs and times as dense per-robot arrays (the old build_problem)."""
    K = np.asarray(prob.data.K)
    E = np.asarray(prob.data.E)
    possible = np.isfinite(K) & np.isfinite(E)
    cost = np.rint(np.where(possible, K, 0.0) * prob.cost_scale).astype(np.int64)
    dur = np.maximum(np.ceil(np.where(possible, E, 0.0) * TIME_SCALE - 1e-9).astype(np.int64), 0)
    return possible, cost, dur


def _old_node_matrices(values: Any, bad: Any, bad_value: int) -> Any:
    n, _, m = values.shape
    size = m + n + 1
    v = np.where(bad, bad_value, values).astype(np.int64)
    out = np.zeros((n, size, size), dtype=np.int64)
    out[:, :m, :m] = v[:, 1:, :]
    out[:, m : m + n, :m] = v[:, 0, :][None, :, :]
    idx = np.arange(m)
    out[:, idx, idx] = 0
    return out


def _old_pyvrp(prob: PeerProblem) -> tuple[Any, Any]:
    """The old PyVRP distance and duration matrices, one per robot."""
    n, p = prob.n, prob.p
    possible, cost, duration = _dense(prob)
    bad = ~possible
    for req in prob.requirements:
        if isinstance(req, ForbidReq):
            bad[req.robots, :, req.tasks] = True
        elif isinstance(req, AssignReq):
            others = np.setdiff1d(np.arange(n), np.array(req.robots, dtype=np.int64))
            bad[others, :, req.task] = True
            w = req.within_first
            if w is not None and w < p and w == 1 and len(req.robots) == 1:
                r = req.robots[0]
                keep = bad[r, 0, req.task]
                bad[r, 0, :] = True
                bad[r, 0, req.task] = keep
        elif isinstance(req, ExcludeReq):
            bad[req.robots, req.a + 1, req.b] = True
    late = np.where(prob.deadline >= 0, prob.deadline, np.iinfo(np.int64).max)
    late = np.where(prob.soft_due >= 0, np.minimum(late, prob.soft_due), late)
    bad[:, :, prob.t_min > late] = True
    distance = cost
    if prob.waits and prob.idle_coef > 0:
        shifted = cost - prob.idle_coef * duration
        if (shifted[possible & ~bad] >= -prob.idle_coef).all():
            distance = np.maximum(shifted, 0)
    finite = distance[possible]
    big_d = int(10 * (p + 1) * ((int(finite.max()) if finite.size else 0) + int(prob.prize.max()) + 1))
    big_t = 2 * prob.time_bound + 1
    return _old_node_matrices(distance, bad, big_d), _old_node_matrices(duration, bad, big_t)


def _old_ortools(prob: PeerProblem) -> tuple[Any, Any, Any]:
    """The old OR-Tools arc-cost, count and time matrices, one per robot."""
    possible, cost, duration = _dense(prob)
    bad = ~possible
    for req in prob.requirements:
        if isinstance(req, ExcludeReq):
            bad[req.robots, req.a + 1, req.b] = True
    finite = cost[possible]
    big = int(10 * (int(finite.max()) if finite.size else 1) + 10)
    return (
        _old_node_matrices(cost, bad, big),
        _old_node_matrices(np.ones_like(cost), bad, prob.p + 1),
        _old_node_matrices(duration, bad, 0),
    )


# ------------------------------------------------------------------------------- the checks


def _check_pyvrp(prob: PeerProblem) -> None:
    from tasking.planning.peers.pyvrp_peer import translate

    tr = translate(prob)
    dist, dur = _old_pyvrp(prob)
    for r in range(prob.n):
        k = tr.profile_of[r]
        np.testing.assert_array_equal(tr.distances[k], dist[r], err_msg=f"distance of robot {r}")
        np.testing.assert_array_equal(tr.durations[k], dur[r], err_msg=f"duration of robot {r}")
    distinct, _ = vehicle_classes([np.stack([dist[r], dur[r]]) for r in range(prob.n)])
    assert len(tr.distances) == len(distinct)


def _check_ortools(prob: PeerProblem) -> None:
    from tasking.planning.peers.ortools_routing import translate

    tr = translate(prob)
    cost, count, dur = _old_ortools(prob)
    ones_s, ones_b = np.ones_like(prob.cost_start), np.ones_like(prob.cost_between)
    for r in range(prob.n):
        new = {
            "cost": node_matrix(prob, tr.bans, r, prob.cost_start, prob.cost_between, _old_big(prob)),
            "count": node_matrix(prob, tr.bans, r, ones_s, ones_b, prob.p + 1),
            "time": node_matrix(prob, tr.bans, r, prob.dur_start, prob.dur_between, 0),
        }
        for name, old in (("cost", cost), ("count", count), ("time", dur)):
            np.testing.assert_array_equal(new[name], old[r], err_msg=f"{name} of robot {r}")
    # vehicles removed from a task: forbidden, assigned elsewhere, or no move into it
    possible, _, _ = _dense(prob)
    banned = ~possible.any(axis=1)
    for req in prob.requirements:
        if isinstance(req, ForbidReq):
            banned[req.robots, req.tasks] = True
        elif isinstance(req, AssignReq):
            others = np.setdiff1d(np.arange(prob.n), np.array(req.robots, dtype=np.int64))
            banned[others, req.task] = True
    np.testing.assert_array_equal(tr.banned, banned)


def _old_big(prob: PeerProblem) -> int:
    possible, cost, _ = _dense(prob)
    finite = cost[possible]
    return int(10 * (int(finite.max()) if finite.size else 1) + 10)


def _check_both(prob: PeerProblem) -> None:
    _check_pyvrp(prob)
    _check_ortools(prob)


def _two_types(n: int, m: int, seed: int) -> Instance:
    """Robots of two classes sharing task-to-task costs (CostModel.from_parts), own start rows."""
    rng = np.random.default_rng(seed)
    start = rng.integers(1, 20, size=(n, m)).astype(float)
    between = rng.integers(1, 20, size=(2, m, m)).astype(float)
    between[1, 0, 1] = math.inf  # an impossible move of class 1
    type_of = np.arange(n) % 2
    times = CostModel.from_parts(type_of, start / 2, between / 2)
    return Instance(
        robots=tuple(Robot(f"r{i + 1}") for i in range(n)),
        tasks=tuple(
            Task(f"t{j + 1}", revenue=40.0, t_min=3.0 if j == 2 else 0.0, t_max=12.0 if j == 3 else math.inf)
            for j in range(m)
        ),
        costs=CostModel.from_parts(type_of, start, between),
        times=times,
        alpha_idle=1.0,
        alpha_late=2.5,
        horizon=3,
        name="two-types",
    )


COMMANDS: list[Command] = [
    Forbid(robots=("r1",), tasks=("t2",)),
    Assign(task="t4", robot="r3", within_first=1),
    ExcludeSequence(pairs=(("t1", "t5"),), robots=("r2",)),
    Prefer(robots=("r4",), tasks=("t6",), factor=0.5),  # a per-robot factor: r4 leaves its class
]


@pytest.mark.parametrize("commands", [[], COMMANDS], ids=["plain", "commands"])
def test_two_type_instance_matches_the_per_robot_translation(commands: list[Command]) -> None:
    prob = build_problem(_two_types(6, 7, 3), None, commands)
    assert prob.cost_between.shape[0] == (2 if not commands else 3)  # per class, never per robot
    possible, cost, dur = _dense(prob)
    for r in range(prob.n):
        c = prob.class_of[r]
        np.testing.assert_array_equal(prob.cost_between[c], cost[r, 1:])
        np.testing.assert_array_equal(prob.dur_between[c], dur[r, 1:])
        np.testing.assert_array_equal(prob.ok_between[c], possible[r, 1:])
    np.testing.assert_array_equal(prob.cost_start, cost[:, 0])
    _check_both(prob)


@pytest.mark.parametrize("family", ["heterogeneous", "time_windows"])
def test_families_match_the_per_robot_translation(family: str) -> None:
    inst = generate(family, 5, 8, 4)
    prob = build_problem(inst, None, COMMANDS[:3])
    assert prob.classes <= inst.costs.types + 1
    _check_both(prob)


@property_settings(max_examples=40)
@given(st.data())
def test_random_instances_and_commands_match_the_per_robot_translation(data: st.DataObject) -> None:
    inst = data.draw(small_instances(max_robots=3, max_tasks=5, min_tasks=2))
    cmds = data.draw(command_sets(inst))
    try:
        prob = build_problem(inst, None, cmds)
    except ValueError:  # commands that do not prepare (conflicts the planner refuses)
        return
    _check_both(prob)


@pytest.mark.parametrize("peer", ["pyvrp", "ortools"])
def test_shared_and_per_robot_instances_plan_alike_and_validate(peer: str) -> None:
    pytest.importorskip("ortools" if peer == "ortools" else "pyvrp")
    shared = _two_types(4, 6, 5)
    dense = Instance(
        robots=shared.robots,
        tasks=shared.tasks,
        costs=np.asarray(shared.costs),
        times=np.asarray(shared.times),
        alpha_idle=shared.alpha_idle,
        alpha_late=shared.alpha_late,
        horizon=shared.horizon,
    )
    a = build_problem(shared, None, COMMANDS[:3])
    b = build_problem(dense, None, COMMANDS[:3])
    for field in ("class_of", "cost_start", "cost_between", "dur_start", "dur_between", "prize"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    res = solve_peer(peer, shared, None, COMMANDS[:3], time_limit=0.3, seed=1)
    assert res.plan.status.has_plan
    assert validate(a.instance, res.plan) == []
