from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tasking.arena import (
    TRACKED,
    UAV,
    WHEELED,
    Arena,
    ArenaError,
    ArenaRobot,
    RobotType,
    Terrain,
    arena_from_dict,
    arena_matrices,
    arena_to_dict,
    instance_from_arena,
    load_arena,
    parse_arena,
    path_between,
    render_arena,
    travel_times,
)
from tasking.instance import Instance, Task
from tasking.io import load_instance

ROOT = Path(__file__).resolve().parents[1]
ARENAS = ROOT / "instances" / "arenas"
SQRT2 = math.sqrt(2.0)


def grid(*rows: str, levels: tuple[str, ...] | None = None, cell: float = 1.0) -> Arena:
    text = f"cell: {cell}\ngrid:\n" + "\n".join(rows) + "\n"
    if levels:
        text += "levels:\n" + "\n".join(levels) + "\n"
    return parse_arena(text, source="test")


def centre(arena: Arena, r: int, c: int) -> tuple[float, float]:
    xy = arena.centres()[r * arena.shape[1] + c]
    return (float(xy[0]), float(xy[1]))


def tt(arena: Arena, rt: RobotType, a: tuple[int, int], b: tuple[int, int]) -> float:
    return float(travel_times(arena, rt, [centre(arena, *a), centre(arena, *b)])[0, 1])


# ----------------------------------------------------------------------------- path costs


def test_straight_line() -> None:
    a = grid(".....")
    assert tt(a, WHEELED, (0, 0), (0, 4)) == pytest.approx(4.0)
    assert tt(a, TRACKED, (0, 0), (0, 4)) == pytest.approx(4.0 / 0.4)
    assert tt(a, UAV, (0, 0), (0, 4)) == pytest.approx(4.0 / 1.5)


def test_cell_size_scales_lengths() -> None:
    assert tt(grid(".....", cell=0.5), WHEELED, (0, 0), (0, 4)) == pytest.approx(2.0)


def test_diagonal() -> None:
    a = grid("...", "...", "...")
    assert tt(a, WHEELED, (0, 0), (2, 2)) == pytest.approx(2 * SQRT2)
    assert tt(a, WHEELED, (0, 0), (1, 2)) == pytest.approx(SQRT2 + 1)


def test_detour_around_wall_without_corner_cutting() -> None:
    a = grid("...", ".#.", "...")
    assert tt(a, WHEELED, (1, 0), (1, 2)) == pytest.approx(4.0)
    assert tt(a, UAV, (1, 0), (1, 2)) == pytest.approx(4.0 / 1.5)


def test_slower_terrain_is_mean_of_inverse_speeds() -> None:
    a = grid("./.")
    # each edge: length 1 x (1/1 + 1/0.5) / 2 = 1.5
    assert tt(a, WHEELED, (0, 0), (0, 2)) == pytest.approx(3.0)
    b = grid(".s.")
    assert tt(b, TRACKED, (0, 0), (0, 2)) == pytest.approx(2 * (1 / 0.4 + 1 / 0.1) / 2)


@pytest.mark.parametrize("row", [".s.", ".^.", ".l.", ".h.", ".#."])
def test_wheeled_blocked(row: str) -> None:
    assert tt(grid(row), WHEELED, (0, 0), (0, 2)) == math.inf


@pytest.mark.parametrize("row", [".s.", ".^.", ".l.", ".h.", "./."])
def test_tracked_passes_all_but_walls(row: str) -> None:
    assert math.isfinite(tt(grid(row), TRACKED, (0, 0), (0, 2)))


def test_walls_block_everyone() -> None:
    a = grid(".#.")
    for rt in (WHEELED, TRACKED, UAV):
        assert tt(a, rt, (0, 0), (0, 2)) == math.inf
    t = travel_times(a, TRACKED, [centre(a, 0, 0), centre(a, 0, 1)])
    assert t[0, 1] == math.inf and t[1, 1] == math.inf and t[0, 0] == 0.0


def test_levels_need_a_connector_for_ground_robots() -> None:
    a = grid("...", levels=("011",))
    assert tt(a, TRACKED, (0, 0), (0, 2)) == math.inf
    assert tt(a, UAV, (0, 0), (0, 2)) == pytest.approx(2 / 1.5)
    b = grid(".s.", levels=("011",))
    assert math.isfinite(tt(b, TRACKED, (0, 0), (0, 2)))


def test_travel_times_cached_and_deterministic() -> None:
    a = grid("..../", ".##..", ".....")
    pts = [centre(a, r, c) for r, c in ((0, 0), (2, 4), (0, 4), (1, 0))]
    t1 = travel_times(a, WHEELED, pts)
    t2 = travel_times(grid("..../", ".##..", "....."), WHEELED, pts)
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_allclose(t1, t1.T)
    assert hash(a) == hash(grid("..../", ".##..", "....."))


def test_path_between_follows_detour() -> None:
    a = grid("...", ".#.", "...")
    p = path_between(a, WHEELED, centre(a, 1, 0), centre(a, 1, 2))
    assert len(p) == 5
    assert tuple(p[0]) == centre(a, 1, 0) and tuple(p[-1]) == centre(a, 1, 2)
    assert len(path_between(grid(".#."), WHEELED, (0.5, 0.5), (2.5, 0.5))) == 0


def test_speed_table_overridable() -> None:
    climber = WHEELED.with_speeds("climber", stairs=0.5)
    assert climber.speed(Terrain.STAIRS) == 0.5 and climber.speed(Terrain.FLAT) == 1.0
    assert tt(grid(".s."), climber, (0, 0), (0, 2)) == pytest.approx(2 * (1 / 1.0 + 1 / 0.5) / 2)
    assert tt(grid(".s."), WHEELED, (0, 0), (0, 2)) == math.inf
    with pytest.raises(ArenaError, match="speeds.lava"):
        WHEELED.with_speeds(lava=1.0)
    with pytest.raises(ArenaError, match="speeds.flat"):
        RobotType("bad", {"flat": -1, **{t.name: 1.0 for t in Terrain if t is not Terrain.FLAT}})
    with pytest.raises(ArenaError, match="speeds.wall"):
        RobotType("bad", {t.name: 1.0 for t in Terrain if t is not Terrain.WALL})


# ----------------------------------------------------------------------------- matrices


def explore(tid: str, xy: tuple[float, float], service: float = 1.0) -> Task:
    return Task(id=tid, type="explore", location=xy, service_time=service)


def victim(tid: str, xy: tuple[float, float], service: float = 5.0) -> Task:
    return Task(id=tid, type="victim", location=xy, service_time=service)


def test_matrix_layout_row0_from_start() -> None:
    a = grid("A....")
    tasks = [explore("1", centre(a, 0, 2)), explore("2", centre(a, 0, 4))]
    K, E = arena_matrices(a, [ArenaRobot("w", WHEELED, "A")], tasks, delta_l=0.4)
    assert K.shape == (1, 3, 2)
    np.testing.assert_allclose(K[0], [[3.0, 5.0], [1.0, 3.0], [3.0, 1.0]])
    np.testing.assert_array_equal(K, E)


def test_explore_tolerance_reaches_nearest_cell() -> None:
    a = grid(".....")
    K, _ = arena_matrices(
        a, [ArenaRobot("w", WHEELED, (0.5, 0.5))], [explore("1", (4.5, 0.5), 0.0)], delta_l=2.0
    )
    assert K[0, 0, 0] == pytest.approx(2.0)


def test_uav_cannot_land_on_stairs_for_victim_but_explores() -> None:
    a = grid("A.s")
    uav = [ArenaRobot("u", UAV, "A")]
    K, _ = arena_matrices(a, uav, [victim("v", centre(a, 0, 2)), explore("e", centre(a, 0, 2))], delta_l=0.4)
    assert np.isinf(K[0, :, 0]).all()
    assert K[0, 0, 1] == pytest.approx(2 / 1.5 + 1.0)
    assert K[0, 2, 1] == pytest.approx(1.0)
    assert np.isinf(K[0, 1, :]).all()  # after an impossible victim there is no configuration


def test_uav_victim_lands_slowly_on_stepfield_and_stays() -> None:
    a = grid("A.l")
    K, _ = arena_matrices(a, [ArenaRobot("u", UAV, "A")], [victim("v", centre(a, 0, 2), 5.0)])
    assert K[0, 0, 0] == pytest.approx(2 / 1.5 + 15.0 + 5.0)
    K2, _ = arena_matrices(a, [ArenaRobot("u", UAV, "A")], [explore("e", centre(a, 0, 2), 5.0)], delta_l=0.4)
    assert K2[0, 0, 0] == pytest.approx(2 / 1.5 + 5.0)


def test_ground_robot_victim_needs_same_level() -> None:
    a = grid("As..", levels=("0011",))
    rob = [ArenaRobot("t", TRACKED, "A")]
    K, _ = arena_matrices(a, rob, [victim("v", (2.9, 0.5), 0.0)], delta_v=0.5)
    direct = tt(a, TRACKED, (0, 0), (0, 2))
    assert K[0, 0, 0] == pytest.approx(direct)


def test_start_on_impassable_terrain_is_an_error() -> None:
    a = grid(".s.")
    with pytest.raises(ArenaError, match="robot w.start"):
        arena_matrices(a, [ArenaRobot("w", WHEELED, (1.5, 0.5))], [explore("1", (0.5, 0.5))])
    with pytest.raises(ArenaError, match="robot w.start"):
        arena_matrices(a, [ArenaRobot("w", WHEELED, "Z")], [])
    with pytest.raises(ArenaError, match="task 1.location"):
        arena_matrices(a, [ArenaRobot("w", WHEELED, (0.5, 0.5))], [Task("1")])


def test_instance_from_arena() -> None:
    a = grid("A...B")
    robots = [ArenaRobot("w", WHEELED, "A"), ArenaRobot("u", UAV, "B")]
    inst = instance_from_arena(a, robots, [explore("1", (2.5, 0.5))], horizon=1, delta_l=0.4)
    assert isinstance(inst, Instance)
    assert [r.type for r in inst.robots] == ["wheeled", "uav"]
    assert inst.costs[0, 0, 0] == pytest.approx(3.0)
    assert inst.costs[1, 0, 0] == pytest.approx(2 / 1.5 + 1.0)


# ----------------------------------------------------------------------------- loading


def test_text_format_roundtrip_and_coordinates() -> None:
    text = "; c\nname: t\ncell: 0.5\norigin: 1 2\nroom r: 1 2 3 3\ngrid:\n#A/\n^lh\nlevels:\n000\n010\n"
    a = parse_arena(text)
    assert a.name == "t" and a.cell_size == 0.5 and a.origin == (1.0, 2.0)
    assert a.grid.tolist() == [[6, 0, 1], [2, 4, 5]]
    assert not a.grid.flags.writeable
    assert dict(a.starts) == {"A": (0, 1)}
    assert a.start_xy("A") == (1.75, 2.75)
    assert dict(a.rooms) == {"r": (1.0, 2.0, 3.0, 3.0)}
    assert a.levels[1, 1] == 1
    again = arena_from_dict(json.loads(json.dumps(arena_to_dict(a))))
    assert again == a


@pytest.mark.parametrize(
    ("text", "where"),
    [
        ("cell: 1\ngrid:\n..\n.x\n", "test:4:2"),
        ("cell: 1\ngrid:\n...\n..\n", "test:4:3"),
        ("cell: 1\nsize: 3\ngrid:\n..\n", "test:2:1"),
        ("cell: abc\ngrid:\n..\n", "test:1:7 cell"),
        ("cell: 1\nroom a: 0 0 1\ngrid:\n..\n", "test:2:9 room a"),
        ("grid:\n..\n", "test cell"),
        ("cell: 1\n", "test grid"),
        ("cell: 1\ngrid:\n..\nlevels:\n0a\n", "test:5:2"),
        ("cell: 1\ngrid:\n.A\nA.\n", "test:4:1"),
        ("cell: -1\ngrid:\n..\n", "test cell_size"),
        ("cell: 1\nroom a: 2 0 1 1\ngrid:\n..\n", "test rooms.a"),
    ],
)
def test_text_errors_name_line_and_column(text: str, where: str) -> None:
    with pytest.raises(ArenaError) as exc:
        parse_arena(text, source="test")
    assert exc.value.field == where


@pytest.mark.parametrize(
    ("data", "where"),
    [
        ({"cell_size": 1, "grid": ["..", ".?"]}, "grid[1][1]"),
        ({"cell_size": 1, "grid": [".."], "levels": ["0x"]}, "levels[0][1]"),
        ({"grid": [".."]}, "cell_size"),
        ({"cell_size": 1, "grid": [".."], "colour": 1}, "colour"),
        ({"cell_size": 1, "grid": [".."], "rooms": {"a": [0, 0]}}, "rooms.a"),
        ({"cell_size": 1, "grid": "..."}, "grid"),
    ],
)
def test_json_errors_name_field(data: dict[str, object], where: str) -> None:
    with pytest.raises(ArenaError) as exc:
        arena_from_dict(data)
    assert exc.value.field == where


def test_load_json_and_missing_file(tmp_path: Path) -> None:
    a = load_arena(ARENAS / "two_rooms.txt")
    p = tmp_path / "a.json"
    p.write_text(json.dumps(arena_to_dict(a)))
    assert load_arena(p) == a
    with pytest.raises(ArenaError, match="cannot be read"):
        load_arena(tmp_path / "none.txt")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ArenaError, match="not valid JSON"):
        load_arena(tmp_path / "bad.json")


# ----------------------------------------------------------------------------- shipped arenas


def test_two_rooms_arena_matches_instance() -> None:
    arena = load_arena(ARENAS / "two_rooms.txt")
    assert {n for n, _ in arena.rooms} == {"left", "right", "corridor"}
    ref = load_instance(ROOT / "instances" / "two_rooms.json")
    robots = [ArenaRobot("uav1", UAV, "A"), ArenaRobot("uav2", UAV, "B")]
    inst = instance_from_arena(arena, robots, ref.tasks, horizon=ref.horizon)
    assert np.isfinite(inst.costs).all()
    right = [k for k, t in enumerate(ref.tasks) if t.location is not None and t.location[0] > 10]
    left = [k for k, t in enumerate(ref.tasks) if t.location is not None and t.location[0] < 10]
    service = ref.tasks[0].service_time
    cross = inst.costs[0][np.ix_([k + 1 for k in right], left)]
    assert (cross - service >= 10.0 / UAV.max_speed - 1e-9).all()
    assert (inst.costs[0, 0, left] - service >= 10.0 / UAV.max_speed).all()
    within = inst.costs[0][np.ix_([k + 1 for k in right], right)]
    assert within.max() < cross.min()


def test_robocup2009_arena_capabilities() -> None:
    arena = load_arena(ARENAS / "robocup2009.txt")
    assert [label for label, _ in arena.starts] == ["A", "B", "C"]
    assert {Terrain(v) for v in np.unique(arena.grid)} == set(Terrain)
    assert arena.levels.max() == 1
    near, far, upper = (4.0, 4.0), (26.0, 16.0), (8.0, 16.0)
    pts = [arena.start_xy("A"), near, far, upper]
    w = travel_times(arena, WHEELED, pts)
    t = travel_times(arena, TRACKED, pts)
    u = travel_times(arena, UAV, pts)
    assert math.isfinite(w[0, 1]) and w[0, 2] == math.inf and w[0, 3] == math.inf
    assert np.isfinite(t).all() and np.isfinite(u).all()
    assert u[0, 2] < t[0, 2]
    robots = [ArenaRobot("w", WHEELED, "A"), ArenaRobot("t", TRACKED, "B"), ArenaRobot("u", UAV, "C")]
    tasks = [explore(str(k), p) for k, p in enumerate([near, far, upper], start=1)]
    K, _ = arena_matrices(arena, robots, tasks)
    assert np.isinf(K[0, 0, 1:]).all() and np.isfinite(K[1:]).all()


# ----------------------------------------------------------------------------- rendering


def test_render_png(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    arena = load_arena(ARENAS / "robocup2009.txt")
    route = path_between(arena, TRACKED, arena.start_xy("A"), (26.0, 16.0))
    out = tmp_path / "a.png"
    png = render_arena(
        arena, out, tasks=[explore("1", (26.0, 16.0)), victim("2", (4.0, 4.0))], routes={"t": route}
    )
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.read_bytes() == png
