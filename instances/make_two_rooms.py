"""Generate ``instances/two_rooms.json``, an analogue of the thesis's Figure 5.7.

Two UAVs explore two square rooms joined by a corridor (thesis section 7.4.2)::

      LEFT room (tasks 10-18)                         RIGHT room (tasks 1-9)
    +-------------------+                         +-------------------+
    | 16     17     18  |                         |  7      8      9  |
    |                   |                         | u2                |
    | 13     14     15  D=========================D  4      5      6  |
    |                   |     corridor 10 m       | u1                |
    | 10     11     12  |                         |  1      2      3  |
    +-------------------+                         +-------------------+
    x = 0 .. 6 m, y = 0 .. 6 m                    x = 16 .. 22 m

- Each room is 6 m x 6 m; its 9 targets form a 3 x 3 grid with 2 m spacing
  (1 m from the walls).  The right room holds tasks 1-9, the left room 10-18.
- The doors D are in the middle of the facing walls, at (6, 3) and (16, 3);
  the corridor between them is 10 m long.
- uav1 and uav2 (speed 1 m/s) start just inside the right room's door, at
  (16.5, 2.5) and (16.5, 3.5).
- Cost of a move = length of the shortest path (straight lines inside a
  room, rooms connected only door - corridor - door) / speed + the target's
  service time (2 s).  The times equal the costs.

Every task is an ``explore`` task with revenue 100 and no time window, so a
plan fills every slot of the horizon and only travel is minimised.  Any move
between the rooms costs at least 14 s, against at most 7.7 s inside a room.
With the rolling horizon (``tasking.mission.run_mission``, exact formulation
on HiGHS, whole plans executed) the total travel cost is 99-114 s for p <= 4,
where both robots first work the right room and then both cross, and 82-84 s
for p = 5..8, where one robot goes to each room; the p = 9 optimum (82.07 s,
objective -1717.93) is one robot per room.  Ties between equally good plans
move these totals a little (an independent subset-DP check gave 97-99 s and
83-86 s).

Run ``python instances/make_two_rooms.py`` to rewrite the JSON file; the
output is deterministic (costs are rounded to the millimetre).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import networkx as nx
import numpy as np

from tasking.instance import Instance, Robot, Task
from tasking.io import instance_to_dict

ROOM = 6.0  # side of a room (m)
SPACING = 2.0  # distance between neighbouring targets (m)
CORRIDOR = 10.0  # door-to-door length (m)
SPEED = 1.0  # UAV speed (m/s)
SERVICE = 2.0  # time spent at each target (s)
RIGHT_X0 = ROOM + CORRIDOR  # west wall of the right room
DOORS = {"left": (ROOM, ROOM / 2), "right": (RIGHT_X0, ROOM / 2)}
STARTS = {"uav1": (RIGHT_X0 + 0.5, 2.5), "uav2": (RIGHT_X0 + 0.5, 3.5)}
OUT = Path(__file__).with_name("two_rooms.json")


def targets(x0: float) -> list[tuple[float, float]]:
    """The 3 x 3 grid of a room whose west wall is at ``x0``, row by row from the south."""
    offsets = [1.0, 1.0 + SPACING, 1.0 + 2 * SPACING]
    return [(x0 + dx, dy) for dy in offsets for dx in offsets]


def layout() -> tuple[dict[str, tuple[float, float]], dict[str, str]]:
    """Positions of tasks ("1".."18") and robots, and the room of each."""
    points: dict[str, tuple[float, float]] = {}
    room: dict[str, str] = {}
    for k, xy in enumerate(targets(RIGHT_X0) + targets(0.0), start=1):
        points[str(k)] = xy
        room[str(k)] = "right" if k <= 9 else "left"
    for rid, xy in STARTS.items():
        points[rid] = xy
        room[rid] = "right"
    return points, room


def path_lengths() -> dict[str, dict[str, float]]:
    """Shortest-path distance between every pair of tasks and robot starts."""
    points, room = layout()
    graph = nx.Graph()
    for side in ("left", "right"):
        members = [*(p for p in points if room[p] == side), f"door {side}"]
        xy = {**points, f"door {side}": DOORS[side]}
        for a_idx, a in enumerate(members):
            for b in members[a_idx + 1 :]:
                graph.add_edge(a, b, weight=math.dist(xy[a], xy[b]))
    graph.add_edge("door left", "door right", weight=CORRIDOR)
    return {a: dict(d) for a, d in nx.all_pairs_dijkstra_path_length(graph)}


def build() -> Instance:
    """The two-rooms instance with explicit cost matrices."""
    points, _ = layout()
    dist = path_lengths()
    task_ids = [str(k) for k in range(1, 19)]
    robots = tuple(Robot(rid, "uav", location=xy, speed=SPEED) for rid, xy in STARTS.items())
    tasks = tuple(
        Task(t, "explore", revenue=100.0, location=points[t], service_time=SERVICE)
        for t in task_ids
    )
    costs = {
        r.id: [
            [round(dist[a][b] / r.speed + SERVICE, 3) for b in task_ids] for a in [r.id, *task_ids]
        ]
        for r in robots
    }
    return Instance(
        robots, tasks, costs=costs, horizon=9, alpha_idle=1.0, alpha_late=100.0, name="two_rooms"
    )


def to_json(inst: Instance) -> str:
    """The instance as JSON, one matrix row or coordinate list per line."""
    data = instance_to_dict(inst)
    data["meta"] = {
        "description": "Analogue of thesis Figure 5.7: two UAVs, two 6 m rooms with 9 targets "
        "each (tasks 1-9 right, 10-18 left), doors joined by a 10 m corridor; costs are "
        "shortest-path travel times through the doors plus 2 s service.  Generated by "
        "instances/make_two_rooms.py.",
        "corridor_length": CORRIDOR,
        "room_size": ROOM,
        "target_spacing": SPACING,
        "doors": {k: list(v) for k, v in DOORS.items()},
        "rooms": {"right": [str(k) for k in range(1, 10)], "left": [str(k) for k in range(10, 19)]},
        # found once by exact subset dynamic programming; update if the geometry changes
        "expected_optimum": {
            "horizon": 9,
            "objective": -1717.93,
            "routes": {
                "uav1": ["4", "7", "8", "9", "6", "5", "3", "2", "1"],
                "uav2": ["15", "12", "11", "14", "18", "17", "16", "13", "10"],
            },
            "unique": False,
        },
    }
    return re.sub(r"\[[^\[\]{}]*\]", _one_line, json.dumps(data, indent=1)) + "\n"


def _one_line(match: re.Match[str]) -> str:
    """Collapse an innermost JSON list (matrix row, coordinates) onto one line."""
    items = [item.strip() for item in match.group(0)[1:-1].split(",")]
    return "[" + ", ".join(item for item in items if item) + "]"


def main(path: str | Path = OUT) -> Path:
    """Write the instance to ``path`` and return the path."""
    out = Path(path)
    out.write_text(to_json(build()), encoding="utf-8")
    return out


if __name__ == "__main__":
    inst = build()
    dest = main()
    K = np.asarray(inst.costs)
    print(f"wrote {dest}: n={inst.n}, m={inst.m}, costs in [{K.min():g}, {K.max():g}]")
