"""The instance files in instances/: they load, hold what they claim, and bad ones fail clearly."""

from __future__ import annotations

import importlib.util
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from tasking.instance import Instance, InstanceError, Robot, Task, geometric_costs
from tasking.io import instance_from_dict, instance_to_dict, load_instance
from tasking.plan import evaluate

INSTANCES = Path(__file__).resolve().parent.parent / "instances"
GOOD = sorted(INSTANCES.glob("*.json"))
SMALL = ["tiny_line.json", "two_robots_explicit.json", "time_windows.json", "heterogeneous.json"]


def _generator():
    spec = importlib.util.spec_from_file_location("make_two_rooms", INSTANCES / "make_two_rooms.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _meta(name: str) -> dict:
    return json.loads((INSTANCES / name).read_text(encoding="utf-8"))["meta"]


def _assert_same(a: Instance, b: Instance) -> None:
    assert a.robots == b.robots
    assert a.tasks == b.tasks
    assert np.array_equal(a.costs, b.costs)
    assert np.array_equal(a.times, b.times)
    for attr in ("t_now", "alpha_idle", "alpha_late", "horizon", "name"):
        assert getattr(a, attr) == getattr(b, attr), attr


# --- every good file ------------------------------------------------------------------------


def test_expected_files_present() -> None:
    names = {p.name for p in GOOD}
    assert {"two_rooms.json", *SMALL} <= names


@pytest.mark.parametrize("path", GOOD, ids=lambda p: p.name)
def test_good_file_loads(path: Path) -> None:
    inst = load_instance(path)
    assert inst.n >= 1 and inst.m >= 1
    assert inst.costs.shape == (inst.n, inst.m + 1, inst.m)
    meta = json.loads(path.read_text(encoding="utf-8"))["meta"]
    assert meta["description"]


@pytest.mark.parametrize("path", GOOD, ids=lambda p: p.name)
def test_roundtrip_preserves_everything(path: Path) -> None:
    inst = load_instance(path)
    text = json.dumps(instance_to_dict(inst), allow_nan=False)  # inf must become null
    _assert_same(instance_from_dict(json.loads(text)), inst)


def test_roundtrip_keeps_impossible_moves() -> None:
    inst = load_instance(INSTANCES / "two_robots_explicit.json")
    assert np.isinf(inst.costs[0, 0, 3])  # null
    assert np.isinf(inst.costs[1, 1, 3])  # "inf"
    assert np.isfinite(inst.costs).sum() == inst.costs.size - 2
    back = instance_from_dict(json.loads(json.dumps(instance_to_dict(inst))))
    assert np.isinf(back.costs[0, 0, 3]) and np.isinf(back.costs[1, 1, 3])
    assert np.array_equal(back.costs, inst.costs)


# --- expected optima of the small files -----------------------------------------------------


def _brute_force(inst: Instance, p: int) -> tuple[float, list[dict[str, tuple[str, ...]]]]:
    ids = [t.id for t in inst.tasks]
    seqs = [r for k in range(p + 1) for r in itertools.permutations(ids, k)]
    best, sols = math.inf, []
    for combo in itertools.product(seqs, repeat=inst.n):
        flat = [t for r in combo for t in r]
        if len(flat) != len(set(flat)):
            continue
        routes = {r.id: seq for r, seq in zip(inst.robots, combo, strict=True)}
        ev = evaluate(inst, routes, p)
        if ev.violations:
            continue
        if ev.objective < best - 1e-9:
            best, sols = ev.objective, [routes]
        elif abs(ev.objective - best) <= 1e-9:
            sols.append(routes)
    return best, sols


@pytest.mark.parametrize("name", SMALL)
def test_expected_optimum(name: str) -> None:
    inst = load_instance(INSTANCES / name)
    opt = _meta(name)["expected_optimum"]
    p = opt["horizon"]
    ev = evaluate(inst, opt["routes"], p)
    assert ev.violations == ()
    assert ev.objective == pytest.approx(opt["objective"], abs=1e-9)
    best, sols = _brute_force(inst, p)
    assert best == pytest.approx(opt["objective"], abs=1e-9)
    if opt["unique"]:
        assert sols == [{r: tuple(ts) for r, ts in opt["routes"].items()}]


def test_two_rooms_expected_optimum_is_consistent() -> None:
    inst = load_instance(INSTANCES / "two_rooms.json")
    opt = _meta("two_rooms.json")["expected_optimum"]
    ev = evaluate(inst, opt["routes"], opt["horizon"])
    assert ev.violations == ()
    assert ev.objective == pytest.approx(opt["objective"], abs=1e-6)
    rooms = _meta("two_rooms.json")["rooms"]
    assert {
        set(ts) == set(rooms["right"]) or set(ts) == set(rooms["left"]) for ts in opt["routes"].values()
    } == {True}


# --- two rooms ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def two_rooms() -> Instance:
    return load_instance(INSTANCES / "two_rooms.json")


def test_two_rooms_shape(two_rooms: Instance) -> None:
    assert (two_rooms.n, two_rooms.m) == (2, 18)
    assert [r.id for r in two_rooms.robots] == ["uav1", "uav2"]
    assert {r.type for r in two_rooms.robots} == {"uav"}
    assert [t.id for t in two_rooms.tasks] == [str(k) for k in range(1, 19)]
    assert all(t.type == "explore" and t.revenue == 100 and math.isinf(t.t_max) for t in two_rooms.tasks)
    assert two_rooms.horizon == 9
    assert (two_rooms.alpha_idle, two_rooms.alpha_late, two_rooms.t_now) == (1.0, 100.0, 0.0)
    assert np.isfinite(two_rooms.costs).all()
    assert two_rooms.times is two_rooms.costs or np.array_equal(two_rooms.times, two_rooms.costs)


def test_two_rooms_geometry(two_rooms: Instance) -> None:
    meta = _meta("two_rooms.json")
    right, left = (set(meta["rooms"][k]) for k in ("right", "left"))
    assert right == {str(k) for k in range(1, 10)} and "13" in left
    size = meta["room_size"]
    right_x0 = size + meta["corridor_length"]
    for t in two_rooms.tasks:
        x, y = t.location
        lo = right_x0 if t.id in right else 0.0
        assert lo < x < lo + size and 0 < y < size, t.id
    assert two_rooms.tasks[two_rooms.task_index("13")].location[0] < size
    door = meta["doors"]["right"]
    for r in two_rooms.robots:
        assert math.dist(r.location, door) <= 1.0  # near the right room's door
        assert r.location[0] >= right_x0  # inside the right room


def test_two_rooms_costs(two_rooms: Instance) -> None:
    meta = _meta("two_rooms.json")
    corridor = meta["corridor_length"]
    right = [two_rooms.task_index(t) for t in meta["rooms"]["right"]]
    left = [two_rooms.task_index(t) for t in meta["rooms"]["left"]]
    service = np.array([t.service_time for t in two_rooms.tasks])
    for i, robot in enumerate(two_rooms.robots):
        K = two_rooms.costs[i]
        moves = K[1:]  # task -> task
        assert np.allclose(np.diag(moves), service)
        travel = moves - service[None, :]
        assert np.allclose(travel, travel.T, atol=2e-3)  # symmetric up to the rounding
        within = [moves[a, b] for room in (right, left) for a in room for b in room if a != b]
        pairs = [(a, b) for a in right for b in left]
        across = [moves[a, b] for a, b in pairs] + [moves[b, a] for a, b in pairs]
        gap = corridor / robot.speed
        assert min(across) > max(within)
        assert min(across) >= min(within) + gap - 1e-9
        assert all(c >= gap + service.max() for c in across)
        # from the start, every right-room task is cheaper than every left-room task
        assert K[0, right].max() < K[0, left].min()
        assert K[0, left].min() >= gap
    assert np.array_equal(two_rooms.costs[0, 1:], two_rooms.costs[1, 1:])


def test_two_rooms_regenerates_exactly(tmp_path: Path) -> None:
    gen = _generator()
    out = gen.main(tmp_path / "two_rooms.json")
    committed = (INSTANCES / "two_rooms.json").read_text(encoding="utf-8")
    assert out.read_text(encoding="utf-8") == committed
    _assert_same(gen.build(), load_instance(out))


# --- bad files ------------------------------------------------------------------------------

BAD = [
    ("nan_cost.json", "costs.r1[1][0]", "NaN"),
    ("negative_cost.json", "costs.r1[0][1]", "negative"),
    ("wrong_row_count.json", "costs.r1", "rows"),
    ("wrong_row_length.json", "costs.r1[1]", "m = 2"),
    ("duplicate_robot.json", "robots[1].id", "duplicate"),
    ("duplicate_task.json", "tasks[1].id", "duplicate"),
    ("unknown_robot_costs.json", "costs.ghost", "no robot"),
    ("tmin_gt_tmax.json", "task a.t_min", "exceeds t_max"),
    ("horizon_zero.json", "horizon", ">= 1"),
    ("not_json.json", "not_json.json", "not valid JSON"),
    ("missing_robots.json", "robots", "required"),
    ("unknown_field.json", "horizn", "unknown field"),
]


def test_every_bad_file_is_covered() -> None:
    assert {p.name for p in (INSTANCES / "bad").iterdir()} == {name for name, _, _ in BAD}


@pytest.mark.parametrize(("name", "field", "problem"), BAD, ids=[b[0] for b in BAD])
def test_bad_file_names_the_field(name: str, field: str, problem: str) -> None:
    with pytest.raises(InstanceError) as info:
        load_instance(INSTANCES / "bad" / name)
    assert field in info.value.field
    assert field in str(info.value) and problem in str(info.value)


# --- direct construction errors -------------------------------------------------------------


def test_task_t_min_after_t_max() -> None:
    with pytest.raises(InstanceError) as info:
        Task("x", t_min=5, t_max=3)
    assert "t_min" in info.value.field


def test_horizon_zero() -> None:
    with pytest.raises(InstanceError) as info:
        Instance((Robot("r"),), (Task("x"),), costs=[[[1.0], [0.0]]], horizon=0)
    assert info.value.field == "horizon"


def test_costs_wrong_shape() -> None:
    with pytest.raises(InstanceError) as info:
        Instance((Robot("r"),), (Task("x"),), costs=np.zeros((1, 2, 2)))
    assert info.value.field == "costs"
    assert "(1, 2, 1)" in str(info.value)


def test_nan_cost_names_the_cell() -> None:
    with pytest.raises(InstanceError) as info:
        Instance((Robot("r"),), (Task("x"), Task("y")), costs=[[[1, 2], [0, math.nan], [3, 0]]])
    assert info.value.field == "costs.r[1][1]"
    assert "NaN" in str(info.value)


# --- geometry and advance -------------------------------------------------------------------


def test_geometric_costs_tiny_line() -> None:
    inst = load_instance(INSTANCES / "tiny_line.json")
    expected = [[1, 3, 7], [0, 2, 6], [2, 0, 4], [5, 3, 1]]  # c has 1 s service time
    assert np.allclose(geometric_costs(inst.robots, inst.tasks), [expected])
    assert np.allclose(inst.costs, [expected])


def test_advance_moves_rows() -> None:
    inst = load_instance(INSTANCES / "two_robots_explicit.json")
    after = inst.advance(["t1"], {"a": "t1"}, t_now=2.0)
    assert [t.id for t in after.tasks] == ["t2", "t3", "t4"]
    assert after.t_now == 2.0
    # robot a is now at t1: its old row "after t1" becomes row 0
    assert after.costs[0].tolist() == [[5, 4, 5], [0, 2, 4], [4, 0, 4], [2, 4, 0]]
    # robot b did not move: row 0 is still its start, column t1 dropped
    assert after.costs[1].tolist() == [[2, 6, 5], [0, 6, 4], [5, 0, 2], [3, 5, 0]]
    assert np.array_equal(after.times, after.costs)
    again = after.advance(["t2", "t4"], {"a": "t4", "b": "t2"}, t_now=5.0)
    assert [t.id for t in again.tasks] == ["t3"]
    assert again.costs.tolist() == [[[4], [0]], [[6], [0]]]


def test_instances_compare_and_hash_by_value():
    a = load_instance(INSTANCES / "two_robots_explicit.json")
    b = load_instance(INSTANCES / "two_robots_explicit.json")
    assert a == b and hash(a) == hash(b)
    assert a != a.advance(["t1"], {}, 0.0)


def test_zero_tasks_from_geometry():
    inst = Instance(robots=(Robot("a", location=(0.0, 0.0)),), tasks=())
    assert inst.costs.shape == (1, 1, 0)


def test_array_form_costs_accept_none_as_impossible_and_name_ragged_rows():
    inst = Instance(robots=(Robot("a"),), tasks=(Task("t"),), costs=[[[None], [1.0]]])
    assert np.isinf(inst.costs[0, 0, 0])
    with pytest.raises(InstanceError, match=r"costs\.a\[1\]"):
        Instance(robots=(Robot("a"),), tasks=(Task("t"),), costs=[[[1.0], [1.0, 2.0]]])
    with pytest.raises(InstanceError, match="one \\(m\\+1\\) x m matrix per robot"):
        Instance(robots=(Robot("a"),), tasks=(Task("t"),), costs=[])


def test_top_level_must_be_an_object():
    with pytest.raises(InstanceError, match="^instance: must be a JSON object"):
        instance_from_dict([])


def test_arrays_accept_numpy_integer_horizon():
    inst = load_instance(INSTANCES / "two_robots_explicit.json")
    assert inst.arrays(np.int64(3)).horizon == 3
    with pytest.raises(InstanceError, match="horizon"):
        inst.arrays(0)


def test_large_file_is_the_seeded_family_instance() -> None:
    from tasking.families import generate

    _assert_same(load_instance(INSTANCES / "uniform_10x100.json"), generate("uniform", 10, 100, 0))
