"""The shared cost form (issue 15): CostModel lookups, instances, files, memory, identical plans."""

from __future__ import annotations

import itertools
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from formulations.costmodel import CostModel, CostModelError
from tasking.commands import Prefer
from tasking.commands.recency import CommandLog
from tasking.families import generate
from tasking.instance import Instance, InstanceError, Robot, Task
from tasking.io import instance_from_dict, instance_to_dict, load_instance, save_instance
from tasking.plan import evaluate, validate
from tasking.planning.greedy import greedy_plan
from tasking.planning.lns import lns_plan
from tasking.testing.strategies import instances, property_settings

INSTANCES = Path(__file__).resolve().parent.parent / "instances"


def _dense(rng: np.random.Generator, n: int, m: int, types: int) -> np.ndarray:
    """Per-robot (n, m+1, m) matrices whose rows after a task depend only on ``i % types``."""
    K = rng.integers(1, 20, (n, m + 1, m)).astype(np.float64)
    K[rng.random(K.shape) < 0.1] = np.inf
    K[:, 1:] = K[np.arange(n) % types, 1:]
    return K


def _pair(inst: Instance, types: int = 2) -> tuple[Instance, Instance]:
    """The same numbers twice: robots of a type sharing one matrix, and one class per robot."""
    n = inst.n
    K, E = np.asarray(inst.costs), np.asarray(inst.times)
    cls = np.arange(n) % types
    K[:, 1:] = K[cls, 1:]
    E[:, 1:] = E[cls, 1:]
    robots = tuple(replace(r, type=f"k{c}") for r, c in zip(inst.robots, cls, strict=True))
    same = inst.times is inst.costs

    def per_robot(A: np.ndarray) -> CostModel:
        return CostModel.from_parts(np.arange(n), A[:, 0], A[:, 1:])

    shared = replace(inst, robots=robots, costs=K, times=None if same else E)
    alone = replace(inst, robots=robots, costs=per_robot(K), times=None if same else per_robot(E))
    assert shared.costs.types <= types and alone.costs.types == n
    assert np.array_equal(np.asarray(shared.costs), np.asarray(alone.costs))
    return shared, alone


def _ticks(step: float = 0.01) -> object:
    """A deterministic clock: every call advances by ``step``."""
    counter = itertools.count()
    return lambda: next(counter) * step


# ---------------------------------------------------------------- CostModel


def test_indexing_follows_numpy_exactly() -> None:
    rng = np.random.default_rng(3)
    K = _dense(rng, 5, 6, 2)
    cm = CostModel.from_dense(K)
    assert cm.types == 2 and cm.shape == K.shape
    keys = [
        (slice(None), 0, slice(None)),
        (slice(None), slice(1, None), slice(None)),
        (np.arange(5), np.array([0, 3, 1, 6, 2]), slice(None)),
        (np.arange(5)[:, None], np.array([0, 2]), np.array([1, 4])),
        2,
        (slice(None), [0, 2]),
        np.isfinite(K),
        (4, 6, 5),
        (-1, -1, -1),
    ]
    for key in keys:
        assert np.array_equal(np.asarray(cm[key]), K[key]), key
    assert np.array_equal(np.asarray(cm), K)
    assert np.array_equal(cm * 2.0, K * 2.0)
    assert np.array_equal(cm.rows([0, 1, 2], [0, 1, 6]), [0, 5 + 1 * 6 + 0, 5 + 0 * 6 + 5])


def test_factors_and_pairs_apply_without_copying_the_table() -> None:
    rng = np.random.default_rng(4)
    K = _dense(rng, 4, 5, 2)
    cm = CostModel.from_dense(K)
    f = rng.uniform(0.5, 2.0, (4, 5))
    pairs = (np.array([1, 1]), np.array([2, 2]), np.array([3, 3]), np.array([2.0, 3.0]))
    scaled = cm.scaled(f, pairs)
    want = K * f[:, None, :]
    want[1, 2, 3] *= 6.0  # repeated pairs multiply
    assert np.allclose(np.asarray(scaled), want, equal_nan=False)
    assert scaled.table is cm.table
    assert cm.scaled(np.ones((4, 5))) is cm  # a factor of 1 keeps the plain model


def test_select_is_advance_restriction() -> None:
    rng = np.random.default_rng(5)
    K = _dense(rng, 4, 6, 2)
    cm = CostModel.from_dense(K).scaled(None, (np.array([2]), np.array([3]), np.array([4]), np.array([7.0])))
    dense = np.asarray(cm)
    keep, start = np.array([0, 2, 4, 5]), np.array([0, 2, 0, 4])
    rows = np.empty((4, keep.size + 1), dtype=np.int64)
    rows[:, 0], rows[:, 1:] = start, keep + 1
    want = dense[np.arange(4)[:, None, None], rows[:, :, None], keep[None, None, :]]
    assert np.array_equal(np.asarray(cm.select(keep, start)), want)


def test_invalid_models_name_the_field() -> None:
    with pytest.raises(CostModelError, match=r"between\[0\]\[1\]\[0\]: is negative"):
        CostModel.from_parts([0], [[1.0, 2.0]], [[[0.0, 1.0], [-1.0, 0.0]]])
    with pytest.raises(CostModelError, match="start.*NaN"):
        CostModel.from_parts([0], [[np.nan, 2.0]], [[[0.0, 1.0], [1.0, 0.0]]])
    with pytest.raises(CostModelError, match="type_of"):
        CostModel.from_parts([1], [[1.0, 2.0]], [[[0.0, 1.0], [1.0, 0.0]]])
    with pytest.raises(CostModelError, match="factor"):
        CostModel.from_parts([0], [[1.0, 2.0]], [[[0.0, 1.0], [1.0, 0.0]]]).scaled(np.full((2, 2), 2.0))


# ---------------------------------------------------------------- memory


@pytest.mark.parametrize(("n", "m", "speeds"), [(4, 10, 1), (8, 10, 1), (8, 20, 2), (16, 20, 2), (16, 40, 4)])
def test_memory_grows_as_types_m2_plus_n_m(n: int, m: int, speeds: int) -> None:
    rng = np.random.default_rng(n * m)
    robots = tuple(
        Robot(f"r{i}", location=tuple(rng.uniform(0, 9, 2)), speed=1.0 + i % speeds) for i in range(n)
    )
    tasks = tuple(Task(f"t{j}", location=tuple(rng.uniform(0, 9, 2))) for j in range(m))
    inst = Instance(robots, tasks)
    cm = inst.costs
    assert inst.times is cm and cm.types == speeds
    assert cm.table.size == speeds * m * m + n * m
    assert cm.nbytes == 8 * (speeds * m * m + n * m) + 8 * n  # the table plus type_of


def test_generated_families_share_matrices() -> None:
    inst = generate("uniform", 20, 30, 1)
    assert inst.costs.types == 1 and inst.costs.table.size == 30 * 30 + 20 * 30
    het = generate("heterogeneous", 6, 12, 2)
    assert het.costs.types == 3 and het.costs.table.size == 3 * 12 * 12 + 6 * 12


def test_commands_do_not_copy_the_shared_matrix() -> None:
    inst = generate("uniform", 4, 8, 0)
    log = CommandLog([Prefer(robots=("r1",), tasks=("t2",), factor=0.5)])
    applied = log.resolve(inst).apply(inst)
    assert applied.costs.table is inst.costs.table  # only the (n, m) factor is new
    want = np.asarray(inst.costs).copy()
    want[0, :, 1] *= 0.5
    assert np.allclose(np.asarray(applied.costs), want)


# ---------------------------------------------------------------- files


def test_old_per_robot_files_still_load() -> None:
    inst = load_instance(INSTANCES / "two_robots_explicit.json")
    raw = json.loads((INSTANCES / "two_robots_explicit.json").read_text(encoding="utf-8"))
    for i, r in enumerate(inst.robots):
        K = np.array(
            [[np.inf if v in (None, "inf") else v for v in row] for row in raw["costs"][r.id]], dtype=float
        )
        assert np.array_equal(inst.costs.robot(i), K)


def test_type_level_files_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    K = _dense(rng, 4, 5, 2)
    robots = tuple(Robot(f"r{i}", type=("uav", "ugv")[i % 2]) for i in range(4))
    tasks = tuple(Task(f"t{j}", revenue=10.0) for j in range(5))
    inst = Instance(robots, tasks, costs=K)
    d = instance_to_dict(inst)
    assert set(d["costs"]) == {"start", "between"}
    assert set(d["costs"]["between"]) == {"uav", "ugv"} and len(d["costs"]["start"]["r0"]) == 5
    path = tmp_path / "typed.json"
    save_instance(inst, path)
    back = load_instance(path)
    assert back == inst and back.costs.types == 2
    assert np.array_equal(np.asarray(back.costs), K)


def test_geometric_costs_are_left_out_of_files(tmp_path: Path) -> None:
    inst = generate("uniform", 5, 9, 3)
    assert "costs" not in instance_to_dict(inst)
    save_instance(inst, tmp_path / "u.json")
    assert load_instance(tmp_path / "u.json") == inst


def test_type_level_errors_name_the_field() -> None:
    base = {
        "robots": [{"id": "a", "type": "uav"}, {"id": "b", "type": "ugv"}],
        "tasks": [{"id": "t1"}, {"id": "t2"}],
    }
    good = {
        "start": {"a": [1, 2], "b": [3, 4]},
        "between": {"uav": [[0, 1], [1, 0]], "ugv": [[0, 2], [2, 0]]},
    }
    assert instance_from_dict({**base, "costs": good}).costs.types == 2
    cases = [
        ({**good, "between": {"uav": [[0, 1], [1, 0]]}}, "costs.between.ugv: matrix missing"),
        ({**good, "start": {"a": [1, 2]}}, "costs.start.b: start row missing"),
        ({**good, "between": {**good["between"], "tank": [[0]]}}, "costs.between.tank: names no robot type"),
        ({**good, "start": {"a": [1, 2], "b": [3]}}, r"costs.start.b\[0\]: must be a list of m = 2"),
        (
            {**good, "between": {"uav": [[0, -1], [1, 0]], "ugv": [[0, 2], [2, 0]]}},
            r"costs.between.uav\[0\]\[1\]",
        ),
    ]
    for costs, msg in cases:
        with pytest.raises(InstanceError, match=msg):
            instance_from_dict({**base, "costs": costs})


# ---------------------------------------------------------------- identical plans


def _same_plans(shared: Instance, alone: Instance) -> None:
    g1, g2 = greedy_plan(shared), greedy_plan(alone)
    assert g1 == g2
    p1 = lns_plan(shared, time_limit=0.3, seed=1, clock=_ticks())
    p2 = lns_plan(alone, time_limit=0.3, seed=1, clock=_ticks())
    assert p1.routes == p2.routes and p1.objective == p2.objective
    assert not validate(shared, p1) and not validate(alone, p2)
    e1, e2 = evaluate(shared, g1), evaluate(alone, g2)
    assert e1.objective == e2.objective and e1.violations == e2.violations


@given(inst=instances(max_robots=4, max_tasks=6, max_horizon=3))
@property_settings(max_examples=25)
def test_shared_and_per_robot_forms_give_identical_plans(inst: Instance) -> None:
    _same_plans(*_pair(inst))


@given(inst=instances(max_robots=3, max_tasks=5, max_horizon=3), done=st.integers(0, 4))
@property_settings(max_examples=20)
def test_advance_agrees_between_forms(inst: Instance, done: int) -> None:
    shared, alone = _pair(inst)
    gone = [t.id for t in inst.tasks[:done]]
    moved = {inst.robots[0].id: gone[-1]} if gone else {}
    a, b = shared.advance(gone, moved, 1.0), alone.advance(gone, moved, 1.0)
    assert np.array_equal(np.asarray(a.costs), np.asarray(b.costs))
    assert a.costs.types <= 2


_METHODS = ["exact/highs", "circuit/cpsat", "colgen", "lns", "greedy"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_method_plans_identically_on_both_forms(seed: int) -> None:
    from tasking.planning import solve
    from tasking.planning.registry import is_available

    rng = np.random.default_rng(seed)
    n, m = 4, 6
    K = _dense(rng, n, m, 2)
    robots = tuple(Robot(f"r{i}", type=f"k{i % 2}") for i in range(n))
    tasks = tuple(Task(f"t{j}", revenue=float(rng.integers(10, 40))) for j in range(m))
    shared, alone = _pair(Instance(robots, tasks, costs=K, horizon=3))
    for name in _METHODS:
        if not is_available(name):
            continue
        limit = 0.2 if name == "lns" else 5.0  # the LNS searches until its limit (anytime)
        a = solve(shared, method=name, time_limit=limit, seed=0)
        b = solve(alone, method=name, time_limit=limit, seed=0)
        assert not validate(shared, a) and not validate(alone, b), name
        if name == "lns":  # wall-clock budget: compared with an injected clock in _same_plans
            continue
        assert a.objective == pytest.approx(b.objective, abs=1e-6), name
        if name in ("greedy", "exact/highs", "circuit/cpsat"):
            assert a.routes == b.routes, name
