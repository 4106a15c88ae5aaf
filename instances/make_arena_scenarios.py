"""Generate the heterogeneous RoboCup-2009 scenarios of thesis 7.4.2 (Table 7.3, Figure 7.13).

The arena is ``instances/arenas/robocup2009.txt`` (30 m x 20 m, 0.5 m cells)::

    y=20 +----------------------+--------+-------------------------+
         | upper level (lvl 1)  |        |   7      8      9  far_ |
         |                      | step-  |   4   #  5      6  upper|
         |                  14  | fields |                         |
    y=12 +--ss------^^----------+ light/ |   1      2      3       |
         |  stairs  steep ramp  | heavy/ +-----------------      --+
    y=8  +----------------------+ light  |                         |
         |  15  16  # 17   18   |        |  far_lower              |
         |  10  11  # 12   13   |        |                         |
         |  A B C    19    20   |        |                         |
    y=0  +----------------------+--------+-------------------------+
         x=0                  x=11     x=19                     x=30

- Tasks "1".."9", a 3 x 3 grid with 3.5 m spacing from (20.5, 10.5), lie on
  the far flat side beyond the stepfields: the wheeled robot cannot reach
  them, the tracked robot needs 90-110 s from its start, the UAV 15-20 s.
- Task "14" lies on the second level at (9.5, 16), reached by ground robots
  only over the stairs or the steep ramp (its 1 m tolerance disc stays on
  the second level): the tracked robot needs 64 s, the wheeled robot cannot,
  the UAV 13 s.
- Tasks 10-13 and 15-20 lie in the flat start area (two rows 3 m apart)
  around the starts A, B, C of the robots ``wheeled``, ``tracked`` and
  ``uav``.

All tasks are ``explore`` tasks (service 2 s, tolerance Delta^L = 1 m, so
the UAV does not land), ``revenue`` 25.  That pays for every task done by
the UAV from anywhere (its dearest move costs 24 s) and for nearly every
start-area move of a ground robot (the wheeled robot's dearest is 13 s),
but not for the tracked robot's crossing of the stepfields (69 s and more)
or its climb to task 14 (45 s and more), so the slow
robot never blocks a synchronous rolling-horizon step for a minute (with
revenue 200 it does and the supervisor input no longer shortens the
mission).  K^i = E^i come from :func:`tasking.arena.instance_from_arena`
(terrain-aware shortest paths), rounded to the millimetre.  Files written:

- ``robocup2009.json``: no timing constraint;
- ``robocup2009_deadline14.json``: ``t_max`` 25 s on task 14;
- ``robocup2009_deadline3_14.json``: ``t_max`` 40 s on task 3, 25 s on 14;
- ``commands/robocup2009_supervisor.json``: the supervisor input, assign
  task 7 to the UAV (in force until done, i.e. in its first schedule); in a
  subfolder because every ``instances/*.json`` is an instance.

Every deadline lies between the UAV's earliest completion time from its
start and the tracked robot's, and the wheeled robot cannot reach the task
at all, so only the UAV can meet it; :func:`check_deadlines` asserts this.

Rolling horizon, exact formulation on HiGHS, whole plans executed: at p = 1
the autonomous UAV first takes start-area tasks and then flies to 1-9 alone
(mission time 89.2 s, travel 122.1); with the supervisor input it flies to
7 at once while the ground robots clear the start area (73.9 s, travel
115.8), 17 % faster.  At p = 4 both take about the same time (65.6 s
autonomous, 68.4 s supervised).

Run ``python instances/make_arena_scenarios.py`` to rewrite the files; the
output is deterministic.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from tasking.arena import TRACKED, UAV, WHEELED, ArenaRobot, instance_from_arena, load_arena
from tasking.arena.grid import Arena
from tasking.instance import Instance, Task
from tasking.io import instance_to_dict

HERE = Path(__file__).parent
ARENA_FILE = HERE / "arenas" / "robocup2009.txt"
REVENUE = 25.0
SERVICE = 2.0
HORIZON = 4

FAR = {  # tasks 1-9: a 3 x 3 grid (3.5 m spacing) on the far flat side beyond the stepfields
    str(k + 1): (20.5 + 3.5 * (k % 3), 10.5 + 3.5 * (k // 3)) for k in range(9)
}
NEAR = {  # tasks 10-20: start area (two rows, 3 m spacing) and the second level (14)
    "10": (1.0, 2.0),
    "11": (4.0, 2.0),
    "12": (7.0, 2.0),
    "13": (10.0, 2.0),
    "14": (9.5, 16.0),
    "15": (1.0, 5.5),
    "16": (4.0, 5.5),
    "17": (7.0, 5.5),
    "18": (10.0, 5.5),
    "19": (6.5, 1.0),
    "20": (10.0, 1.0),
}
ROBOTS = (
    ArenaRobot("wheeled", WHEELED, "A"),
    ArenaRobot("tracked", TRACKED, "B"),
    ArenaRobot("uav", UAV, "C"),
)
DEADLINES = {  # t_max per variant; checked by check_deadlines
    "robocup2009": {},
    "robocup2009_deadline14": {"14": 25.0},
    "robocup2009_deadline3_14": {"3": 40.0, "14": 25.0},
}
SUPERVISOR: list[dict[str, Any]] = [{"kind": "assign", "task": "7", "robot": "uav"}]


def arena() -> Arena:
    """The RoboCup-2009 arena."""
    return load_arena(ARENA_FILE)


def tasks(deadlines: dict[str, float] | None = None) -> list[Task]:
    """The 20 exploration tasks, ``t_max`` from ``deadlines``."""
    deadlines = deadlines or {}
    return [
        Task(
            tid,
            "explore",
            revenue=REVENUE,
            location=xy,
            service_time=SERVICE,
            t_max=deadlines.get(tid, math.inf),
        )
        for tid, xy in {**FAR, **NEAR}.items()
    ]


def build(name: str = "robocup2009") -> Instance:
    """One scenario (a key of :data:`DEADLINES`) with explicit, rounded matrices."""
    raw = instance_from_arena(arena(), ROBOTS, tasks(DEADLINES[name]), horizon=HORIZON, name=name)
    K = np.round(np.asarray(raw.costs), 3)
    return Instance(
        raw.robots, raw.tasks, costs=K, horizon=HORIZON, alpha_idle=1.0, alpha_late=100.0, name=name
    )


def earliest_completion(inst: Instance, task: str) -> dict[str, float]:
    """Each robot's earliest completion time of ``task``, straight from its start."""
    j = inst.task_index(task)
    return {r.id: float(inst.times[i, 0, j]) for i, r in enumerate(inst.robots)}


def check_deadlines(inst: Instance) -> None:
    """Assert that every finite ``t_max`` can be met by the UAV only.

    Raises
    ------
    AssertionError
        If the UAV cannot complete a deadline task in time, the tracked robot
        can, or the wheeled robot can reach it at all.
    """
    for t in inst.tasks:
        if math.isinf(t.t_max):
            continue
        e = earliest_completion(inst, t.id)
        if not (e["uav"] < t.t_max < e["tracked"] and math.isinf(e["wheeled"])):
            raise AssertionError(f"{inst.name}: deadline {t.t_max:g} on task {t.id} vs {e}")


def to_json(inst: Instance) -> str:
    """The instance as JSON with a ``meta`` block, one matrix row per line."""
    data = instance_to_dict(inst)
    data["meta"] = {
        "description": "Heterogeneous RoboCup-2009 arena of thesis 7.4.2 (Figure 7.13): robots "
        "wheeled, tracked and uav at starts A, B, C; 20 explore tasks, 1-9 on the far side "
        "beyond the stepfields, 14 and 16 on the second level (stairs / steep ramp), the rest "
        "in the start area.  Costs = times: terrain-aware shortest paths plus 2 s service.  "
        "Generated by instances/make_arena_scenarios.py.",
        "arena": "arenas/robocup2009.txt",
        "starts": {r.id: r.start for r in ROBOTS},
        "deadlines": DEADLINES[inst.name],
        "supervisor": "commands/robocup2009_supervisor.json",
    }
    return re.sub(r"\[[^\[\]{}]*\]", _one_line, json.dumps(data, indent=1)) + "\n"


def _one_line(match: re.Match[str]) -> str:
    """Collapse an innermost JSON list (matrix row, coordinates) onto one line."""
    items = [item.strip() for item in match.group(0)[1:-1].split(",")]
    return "[" + ", ".join(item for item in items if item) + "]"


def outputs() -> dict[str, str]:
    """Path relative to ``instances/`` -> content of every generated file."""
    out: dict[str, str] = {}
    for name in DEADLINES:
        inst = build(name)
        check_deadlines(inst)
        out[f"{name}.json"] = to_json(inst)
    out["commands/robocup2009_supervisor.json"] = json.dumps(SUPERVISOR, indent=1) + "\n"
    return out


def main(directory: str | Path = HERE) -> list[Path]:
    """Write every file into ``directory`` and return the paths."""
    paths = []
    for fname, text in outputs().items():
        path = Path(directory) / fname
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        paths.append(path)
    return paths


if __name__ == "__main__":
    for p in main():
        print(f"wrote {p}")
    base = build()
    for tid in ("3", "7", "14"):
        print(f"earliest completion of {tid}: {earliest_completion(base, tid)}")
