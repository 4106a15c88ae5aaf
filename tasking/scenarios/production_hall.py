"""Production hall logistics (thesis 2.1.1, Figure 2.6): transport robots supplying the chairs C1-C4.

Figure 2.6: out of 4 raw materials (wood, cushion, plastic, metal), 4 chairs
are made: a wooden chair (C1), a cushioned wooden chair (C2), a cushioned
plastic chair with metal legs (C3) and a plastic chair with metal legs
(C4).  C1 and C2 compete for wood, C2 and C3 for cushion, C3 and C4 for
plastic and metal.  Only the coordination of the transport robots is
modelled (thesis 5.3.4: "the costs model the time required to pick up,
transport, and place the material"; a material expected later is a
``t_min``; a delivery deadline is a ``t_max``).

Hall (the thesis gives the product structure, not a floor plan; this layout
is illustrative), 30 m x 20 m, robots drive along the aisles (Manhattan
distances), 1 m/s::

      y
     20 +--------------------------------------------------+
        |                                                  |
     16 | [metal]                         [C4]             |
        |                                                  |
     12 | [plastic]                       [C3]             |
        |                                          [LOAD]  | 10
      8 | [cushion]                       [C2]             |
        |                                                  |
      4 | [wood]                          [C1]             |
        |              r1 r2 r3                            |
      0 +--------------------------------------------------+ x
        0  2          9 10 11              20          28 30

- Storage bays for the raw material on the west wall (x = 2): wood (2, 4),
  cushion (2, 8), plastic (2, 12), metal (2, 16).
- Workstations C1-C4 (x = 20, y = 4, 8, 12, 16) assemble the chairs; each
  needs its materials delivered: C1 two loads of wood (seat, legs); C2 wood
  and cushion; C3 plastic, cushion and metal; C4 plastic and metal.
- The loading zone LOAD (28, 10) takes the finished C1 and C4 chairs.
- Three robots r1-r3 wait at the charging spot (9..11, 1).

Tasks (one per transport, id ``<station>.<load>``): a material delivery
picks the load up at its bay and drops it at the workstation; a chair
pickup takes the chair from its workstation to LOAD.  The cost (= time) of
a move from configuration ``a`` (the robot's start, or the drop point of
task ``a``) into task ``b`` is ``|a -> pickup_b| + |pickup_b -> drop_b|``
(Manhattan, 1 m/s) plus 10 s of handling (5 s to load, 5 s to unload).

Times.  A load that arrives in storage at time ``A`` cannot be delivered
before ``A`` plus its direct storage -> station leg: that is the task's
``t_min`` (:data:`ARRIVALS`).  A delivery due at ``D`` is ``t_max = D``;
the deliveries C4 needs and both chair pickups are hard (:data:`DUE`).
Competition for material shows in the arrivals: one cushion load is in
storage at the start, the second comes at 90 s (C2's or C3's seat waits);
one plastic load at 0 s and one at 30 s.  Revenue 500 per task, so every
task is worth doing; idle (waiting for material) costs 1 per second,
lateness 100 per second.

:func:`production_hall` builds the instance (``instances/production_hall.json``
is its dump, rewritten by ``python -m tasking.scenarios.production_hall``);
:func:`reduced` keeps the first tasks and robots for brute-force checks.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tasking.instance import Instance, Robot, Task
from tasking.io import instance_to_dict

__all__ = [
    "ARRIVALS",
    "BAYS",
    "DUE",
    "HANDLING",
    "LOADING_ZONE",
    "SPEED",
    "STATIONS",
    "TRANSPORTS",
    "production_hall",
    "reduced",
    "write_json",
]

SPEED = 1.0
"""Robot speed (m/s)."""
HANDLING = 10.0
"""Load + unload time per transport (s)."""
BAYS: Mapping[str, tuple[float, float]] = {
    "wood": (2.0, 4.0),
    "cushion": (2.0, 8.0),
    "plastic": (2.0, 12.0),
    "metal": (2.0, 16.0),
}
"""Storage bay of each raw material."""
STATIONS: Mapping[str, tuple[float, float]] = {
    "C1": (20.0, 4.0),
    "C2": (20.0, 8.0),
    "C3": (20.0, 12.0),
    "C4": (20.0, 16.0),
}
"""Workstation of each chair."""
LOADING_ZONE = (28.0, 10.0)
ROBOT_STARTS: Mapping[str, tuple[float, float]] = {"r1": (9.0, 1.0), "r2": (10.0, 1.0), "r3": (11.0, 1.0)}

TRANSPORTS: tuple[tuple[str, str, str], ...] = (
    ("C1.wood_seat", "wood", "C1"),
    ("C1.wood_legs", "wood", "C1"),
    ("C2.wood", "wood", "C2"),
    ("C2.cushion", "cushion", "C2"),
    ("C3.plastic", "plastic", "C3"),
    ("C3.cushion", "cushion", "C3"),
    ("C3.metal", "metal", "C3"),
    ("C4.plastic", "plastic", "C4"),
    ("C4.metal", "metal", "C4"),
    ("C1.chair", "C1", "LOAD"),
    ("C4.chair", "C4", "LOAD"),
)
"""(task id, pickup, drop): material bay or workstation -> workstation or the loading zone."""

ARRIVALS: Mapping[str, float] = {
    "C1.wood_seat": 0.0,
    "C1.wood_legs": 60.0,
    "C2.wood": 0.0,
    "C2.cushion": 0.0,
    "C3.plastic": 30.0,
    "C3.cushion": 90.0,
    "C3.metal": 20.0,
    "C4.plastic": 0.0,
    "C4.metal": 20.0,
    "C1.chair": 150.0,
    "C4.chair": 120.0,
}
"""Time the load is available at its pickup (raw material in storage, chair assembled)."""

DUE: Mapping[str, tuple[float, bool]] = {
    "C1.wood_seat": (150.0, False),
    "C1.wood_legs": (150.0, False),
    "C2.cushion": (160.0, False),
    "C4.plastic": (100.0, True),
    "C4.metal": (100.0, True),
    "C1.chair": (260.0, True),
    "C4.chair": (220.0, True),
}
"""Delivery due times (t_max) and whether they are hard."""

REVENUE = 500.0


def _where(name: str) -> tuple[float, float]:
    if name in BAYS:
        return BAYS[name]
    if name in STATIONS:
        return STATIONS[name]
    if name == "LOAD":
        return LOADING_ZONE
    raise ValueError(f"location: unknown {name!r}")


def _manhattan(a: tuple[float, float], b: tuple[float, float]) -> float:
    return abs(a[0] - b[0]) + abs(a[1] - b[1])


def production_hall(
    transports: Sequence[tuple[str, str, str]] = TRANSPORTS,
    robots: Sequence[str] = tuple(ROBOT_STARTS),
    horizon: int = 4,
) -> Instance:
    """The production hall instance (module docstring): robots x transport tasks.

    Parameters
    ----------
    transports : sequence of (id, pickup, drop)
        The transport tasks (default: all of :data:`TRANSPORTS`).
    robots : sequence of str
        Robot ids among ``r1``, ``r2``, ``r3``.
    horizon : int
        Default planning horizon.

    Returns
    -------
    Instance
        Costs = times: aisle distance from the configuration to the pickup,
        then to the drop, at :data:`SPEED`, plus :data:`HANDLING`.
    """
    for r in robots:
        if r not in ROBOT_STARTS:
            raise ValueError(f"robots: unknown {r!r}; valid: {', '.join(ROBOT_STARTS)}")
    pick = [_where(p) for _, p, _ in transports]
    drop = [_where(d) for _, _, d in transports]
    tasks = []
    for (tid, p, _), a, b in zip(transports, pick, drop, strict=True):
        leg = _manhattan(a, b) / SPEED + HANDLING
        due, hard = DUE.get(tid, (math.inf, False))
        tasks.append(
            Task(
                tid,
                type="chair" if tid.endswith(".chair") else p,
                revenue=REVENUE,
                t_min=ARRIVALS.get(tid, 0.0) + leg,
                t_max=due,
                location=b,
                hard_deadline=hard,
            )
        )
    m = len(tasks)
    K: NDArray[np.float64] = np.empty((len(robots), m + 1, m))
    for i, r in enumerate(robots):
        origins = [ROBOT_STARTS[r], *drop]
        for row, o in enumerate(origins):
            for col in range(m):
                dist = _manhattan(o, pick[col]) + _manhattan(pick[col], drop[col])
                K[i, row, col] = dist / SPEED + HANDLING
    return Instance(
        robots=tuple(Robot(r, "transport", location=ROBOT_STARTS[r], speed=SPEED) for r in robots),
        tasks=tuple(tasks),
        costs=K,
        alpha_idle=1.0,
        alpha_late=100.0,
        horizon=horizon,
        name="production_hall",
    )


def reduced(m: int = 5, robots: Sequence[str] = ("r1", "r2"), horizon: int = 3) -> Instance:
    """The first ``m`` transports (their due times kept) on ``robots``, for brute force."""
    if not 1 <= m <= len(TRANSPORTS):
        raise ValueError(f"m: must be in 1..{len(TRANSPORTS)}, got {m}")
    return production_hall(TRANSPORTS[:m], robots, horizon)


def _meta() -> dict[str, Any]:
    return {
        "description": (
            "Production hall logistics (thesis 2.1.1, Figure 2.6): 3 transport robots supply the chair "
            "workstations C1-C4 with wood, cushion, plastic and metal and take the finished C1 and C4 "
            "chairs to the loading zone. t_min = material arrival + storage-to-station leg; t_max = due "
            "delivery (hard for C4's material and both chairs). Built by "
            "tasking.scenarios.production_hall.production_hall()."
        ),
        "units": {"distance": "m (Manhattan, along the aisles)", "time": "s", "speed": SPEED},
        "handling_s": HANDLING,
        "bays": {k: list(v) for k, v in BAYS.items()},
        "stations": {k: list(v) for k, v in STATIONS.items()},
        "loading_zone": list(LOADING_ZONE),
        "transports": [{"task": t, "from": p, "to": d} for t, p, d in TRANSPORTS],
        "arrivals": dict(ARRIVALS),
        "due": {k: {"t_max": v[0], "hard": v[1]} for k, v in DUE.items()},
    }


def write_json(path: str | Path) -> None:
    """Write :func:`production_hall` with its geometry in ``meta`` to ``path``."""
    d = instance_to_dict(production_hall())
    d["meta"] = _meta()
    Path(path).write_text(json.dumps(d, indent=1) + "\n", encoding="utf-8")


def main(argv: Sequence[str] | None = None) -> Path:
    """``python -m tasking.scenarios.production_hall [PATH]``: rewrite the shipped instance (its path)."""
    args = list(sys.argv[1:] if argv is None else argv)
    out = (
        Path(args[0]) if args else Path(__file__).resolve().parents[2] / "instances" / "production_hall.json"
    )
    write_json(out)
    return out


if __name__ == "__main__":
    print("wrote", main())  # the script's output; the library does not print
