"""Seeded random instance families for benchmarks and tests.

Every family is generated deterministically from ``(family, n_robots,
n_tasks, seed)`` with one :func:`numpy.random.default_rng` stream, so the
same call returns an equal instance on every machine.  Coordinates are in
metres, speeds in m/s; costs and times are rounded to the millimetre so
that JSON round trips are exact.

Families
--------
``uniform``
    Robots and tasks uniform in a square of side ``4·sqrt(m)`` (neighbouring
    tasks about 2 m apart); speed 1, service time 1 s, revenue an integer in
    [5, 30], so a far-away task may not be worth its detour.
``clustered``
    Tasks in ``ceil(m / 9)`` rooms whose centres are spread over the square;
    inside a room tasks scatter with sigma 1.5 m.  Robots start together near
    one corner (a depot), as in the two-rooms scenario.  Revenue 100 (every
    reachable task is wanted; only travel is minimised).
``heterogeneous``
    Robots of three kinds cycling uav (2 m/s), ugv (1 m/s) and tracked
    (0.5 m/s); every task has a terrain class (flat 60 %, rough 25 %, stairs
    15 %): rough doubles the ugv's cost, stairs are impossible (``inf``) for
    the ugv and make the uav's landing slow (+5 s).  Per-robot matrices, so the
    costs are asymmetric and robot dependent.  Revenue integer in [10, 40].
``time_windows``
    As ``uniform`` with windows: ``t_min`` uniform in [0, T/2] for 40 % of the
    tasks and ``t_max = t_min + w`` with ``w`` uniform in [T/4, T] for 60 %,
    where T is the time a single robot needs to sweep the square; soft
    deadlines (lateness weighted by ``alpha_late``).

The default horizon is ``ceil(1.25 · m / n)``: the team has a little more
capacity than tasks, so the "at most p tasks" limit matters without making
the instance over-constrained.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from tasking.instance import CostModel, Instance, InstanceError, Robot, Task

__all__ = ["FAMILIES", "default_horizon", "generate"]

FAMILIES = ("uniform", "clustered", "heterogeneous", "time_windows")
"""Names of the random families :func:`generate` builds."""

_KINDS = (("uav", 2.0), ("ugv", 1.0), ("tracked", 0.5))
_STAIRS_LANDING = 5.0  # extra seconds a UAV needs to land near stairs


def default_horizon(n_robots: int, n_tasks: int) -> int:
    """The families' default horizon ``ceil(1.25 m / n)`` (at least 1)."""
    return max(1, math.ceil(1.25 * n_tasks / max(1, n_robots)))


def _side(m: int) -> float:
    return 4.0 * math.sqrt(max(m, 1))


def _robots(xy: np.ndarray, kinds: list[tuple[str, float]]) -> tuple[Robot, ...]:
    return tuple(
        Robot(f"r{i + 1}", kind, (round(float(p[0]), 3), round(float(p[1]), 3)), speed)
        for i, (p, (kind, speed)) in enumerate(zip(xy, kinds, strict=True))
    )


def _tasks(xy: np.ndarray, revenue: np.ndarray, **extra: np.ndarray) -> tuple[Task, ...]:
    out = []
    for j, p in enumerate(xy):
        kw = {k: float(v[j]) for k, v in extra.items()}
        out.append(
            Task(
                f"t{j + 1}",
                "explore",
                revenue=float(revenue[j]),
                location=(round(float(p[0]), 3), round(float(p[1]), 3)),
                service_time=1.0,
                **kw,  # type: ignore[arg-type]
            )
        )
    return tuple(out)


def _uniform(rng: np.random.Generator, n: int, m: int) -> tuple[tuple[Robot, ...], tuple[Task, ...]]:
    side = _side(m)
    robots = _robots(rng.uniform(0, side, (n, 2)), [("robot", 1.0)] * n)
    tasks = _tasks(rng.uniform(0, side, (m, 2)), rng.integers(5, 31, m))
    return robots, tasks


def _clustered(rng: np.random.Generator, n: int, m: int) -> Instance:
    side = _side(m)
    rooms = math.ceil(m / 9)
    centres = rng.uniform(0.15 * side, 0.85 * side, (rooms, 2))
    room_of = np.arange(m) % rooms
    xy = np.clip(centres[room_of] + rng.normal(0.0, 1.5, (m, 2)), 0.0, side)
    robots = _robots(rng.uniform(0.0, 1.0, (n, 2)), [("robot", 1.0)] * n)
    tasks = _tasks(xy, np.full(m, 100))
    return Instance(robots, tasks)


def _heterogeneous(rng: np.random.Generator, n: int, m: int) -> Instance:
    side = _side(m)
    kinds = [_KINDS[i % len(_KINDS)] for i in range(n)]
    robots = _robots(rng.uniform(0, side, (n, 2)), kinds)
    task_xy = rng.uniform(0, side, (m, 2))
    tasks = _tasks(task_xy, rng.integers(10, 41, m))
    terrain = rng.choice(3, size=m, p=[0.6, 0.25, 0.15])  # 0 flat, 1 rough, 2 stairs
    robot_xy = np.array([r.location for r in robots], dtype=np.float64)
    # one (m, m) matrix per robot kind, one start row per robot (memory kinds * m**2 + n * m)
    names = sorted({k for k, _ in kinds})
    type_of = np.array([names.index(k) for k, _ in kinds], dtype=np.int64)
    kind_speed = np.array([dict(kinds)[k] for k in names])
    speed = np.array([s for _, s in kinds])
    start = np.linalg.norm(robot_xy[:, None, :] - task_xy[None], axis=-1) / speed[:, None] + 1.0
    d = np.linalg.norm(task_xy[:, None, :] - task_xy[None], axis=-1)
    between = d[None] / kind_speed[:, None, None] + 1.0
    rough = terrain == 1
    stairs = terrain == 2
    for t, kind in enumerate(names):
        sel = type_of == t
        rows = start[sel]
        for block in (between[t], rows):
            if kind == "ugv":
                block[..., rough] *= 2.0
                block[..., stairs] = np.inf
            elif kind == "uav":
                block[..., stairs] += _STAIRS_LANDING
        start[sel] = rows
    costs = CostModel.from_parts(type_of, np.round(start, 3), np.round(between, 3))
    return Instance(robots, tasks, costs=costs, times=costs)


def _time_windows(rng: np.random.Generator, n: int, m: int) -> Instance:
    robots, tasks = _uniform(rng, n, m)
    side = _side(m)
    sweep = 2.0 * m + side  # one robot, ~2 m between tasks plus crossing the square
    t_min = np.where(rng.random(m) < 0.4, rng.uniform(0, sweep / 2, m), 0.0)
    width = rng.uniform(sweep / 4, sweep, m)
    t_max = np.where(rng.random(m) < 0.6, t_min + width, np.inf)
    windowed = tuple(
        Task(
            t.id,
            t.type,
            revenue=t.revenue,
            location=t.location,
            service_time=t.service_time,
            t_min=round(float(lo), 3),
            t_max=float(hi) if math.isinf(hi) else round(float(hi), 3),
        )
        for t, lo, hi in zip(tasks, t_min, t_max, strict=True)
    )
    return Instance(robots, windowed)


_BUILDERS: dict[str, Callable[[np.random.Generator, int, int], Instance]] = {
    "uniform": lambda rng, n, m: Instance(*_uniform(rng, n, m)),
    "clustered": _clustered,
    "heterogeneous": _heterogeneous,
    "time_windows": _time_windows,
}


def generate(
    family: str, n_robots: int, n_tasks: int, seed: int = 0, *, horizon: int | None = None
) -> Instance:
    """One instance of a seeded random family.

    Parameters
    ----------
    family : str
        One of :data:`FAMILIES`.
    n_robots, n_tasks : int
        Team size (>= 1) and number of tasks (>= 1).
    seed : int
        Seed (>= 0); equal arguments give equal instances.
    horizon : int, optional
        Planning horizon p; default :func:`default_horizon`.

    Returns
    -------
    Instance
        Named ``"{family}-{n}x{m}-s{seed}"``.

    Raises
    ------
    InstanceError
        On an unknown family or a bad size, seed or horizon (the field is named).

    Examples
    --------
    >>> inst = generate("clustered", 3, 20, seed=7)
    >>> inst.name, inst.n, inst.m
    ('clustered-3x20-s7', 3, 20)
    >>> generate("clustered", 3, 20, seed=7) == inst
    True
    """
    if family not in _BUILDERS:
        raise InstanceError("family", f"unknown family {family!r}; choose from {', '.join(FAMILIES)}")
    for name, value, low in (("n_robots", n_robots, 1), ("n_tasks", n_tasks, 1), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
            raise InstanceError(name, f"must be an integer >= {low}, got {value!r}")
    p = default_horizon(n_robots, n_tasks) if horizon is None else horizon
    if isinstance(p, bool) or not isinstance(p, int | np.integer) or p < 1:
        raise InstanceError("horizon", f"must be an integer >= 1, got {p!r}")
    # one stream per (family, size, seed): families do not share draws
    key = [FAMILIES.index(family), int(n_robots), int(n_tasks), int(seed)]
    rng = np.random.default_rng(key)
    inst = _BUILDERS[family](rng, int(n_robots), int(n_tasks))
    return Instance(
        inst.robots,
        inst.tasks,
        costs=inst.costs if family == "heterogeneous" else None,
        times=inst.times if family == "heterogeneous" else None,
        horizon=int(p),
        name=f"{family}-{n_robots}x{n_tasks}-s{seed}",
    )
