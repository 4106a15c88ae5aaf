"""Terrain-aware travel times (Dijkstra on the 8-connected grid) and the K^i / E^i matrices."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra

from tasking.arena.grid import Arena
from tasking.arena.terrain import _CONNECTORS, ArenaError, RobotType, Terrain, _number
from tasking.instance import CostModel, Instance, Robot, Task

__all__ = [
    "DELTA_L",
    "DELTA_V",
    "ArenaRobot",
    "arena_matrices",
    "clear_cache",
    "instance_from_arena",
    "path_between",
    "travel_times",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
DELTA_L = 1.0
"""Default exploration tolerance radius Delta^L (m)."""
DELTA_V = 0.3
"""Default victim-supply tolerance radius Delta^V (m), smaller than Delta^L."""

_GRAPHS: dict[tuple[Arena, RobotType], csr_matrix] = {}
_DISTANCES: dict[tuple[Arena, RobotType], dict[int, FloatArray]] = {}
_MAX_CACHED = 16


def clear_cache() -> None:
    """Forget all cached grid graphs and distance rows."""
    _GRAPHS.clear()
    _DISTANCES.clear()


def _graph(arena: Arena, rt: RobotType) -> csr_matrix:
    """The 8-connected travel-time graph (s) of ``arena`` for ``rt`` (cached)."""
    key = (arena, rt)
    if key in _GRAPHS:
        return _GRAPHS[key]
    rows, cols = arena.shape
    speed = np.asarray(rt.speeds, dtype=np.float64)[arena.grid.astype(np.int64)]
    passable = speed > 0
    inv = np.where(passable, 1.0 / np.where(passable, speed, 1.0), np.inf)
    level = arena.levels
    conn = _CONNECTORS[arena.grid.astype(np.int64)]
    idx = np.arange(rows * cols).reshape(rows, cols)
    src, dst, wgt = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = (slice(0, rows - dr), slice(max(0, -dc), cols - max(0, dc)))
        b = (slice(dr, rows), slice(max(0, dc), cols + min(0, dc)))
        ok = passable[a] & passable[b]
        if not rt.flies:
            ok &= (level[a] == level[b]) | conn[a] | conn[b]
        if dr and dc:  # no corner cutting: both orthogonal neighbours passable
            ok &= passable[a[0], b[1]] & passable[b[0], a[1]]
        length = arena.cell_size * (math.sqrt(2.0) if dr and dc else 1.0)
        src.append(idx[a][ok])
        dst.append(idx[b][ok])
        wgt.append(length * 0.5 * (inv[a][ok] + inv[b][ok]))
    n = rows * cols
    g = coo_matrix((np.concatenate(wgt), (np.concatenate(src), np.concatenate(dst))), shape=(n, n)).tocsr()
    if len(_GRAPHS) >= _MAX_CACHED:
        _GRAPHS.pop(next(iter(_GRAPHS)))
    _GRAPHS[key] = g
    return g


def _distances(arena: Arena, rt: RobotType, sources: NDArray[np.int64]) -> FloatArray:
    """Travel times (s) from each source cell to every cell, shape (len(sources), cells); cached rows."""
    cache = _DISTANCES.setdefault((arena, rt), {})
    missing = sorted({int(s) for s in sources} - set(cache))
    if missing:
        d = dijkstra(_graph(arena, rt), directed=False, indices=np.array(missing, dtype=np.int64))
        d = np.atleast_2d(np.asarray(d, dtype=np.float64))
        for s, row in zip(missing, d, strict=True):
            row.setflags(write=False)
            cache[s] = row
    n = arena.shape[0] * arena.shape[1]
    if len(sources) == 0:
        return np.zeros((0, n))
    return np.stack([cache[int(s)] for s in sources])


def _passable(arena: Arena, rt: RobotType) -> NDArray[np.bool_]:
    return np.asarray(np.asarray(rt.speeds)[arena.grid.astype(np.int64)].ravel() > 0)


def travel_times(arena: Arena, robot_type: RobotType, points: ArrayLike) -> FloatArray:
    """Shortest travel times (s) between the cells holding ``points`` (k, 2) in metres.

    Returns
    -------
    ndarray, shape (k, k)
        ``inf`` where the target cannot be reached (or a point lies on terrain
        impassable for ``robot_type``); the diagonal is 0 on passable cells.
    """
    cells = arena.cells_of(points)
    ok = _passable(arena, robot_type)[cells]
    d = _distances(arena, robot_type, cells)[:, cells]
    d[~ok, :] = np.inf
    d[:, ~ok] = np.inf
    return d


def path_between(arena: Arena, robot_type: RobotType, a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Cell centres (k, 2) of a fastest path from point ``a`` to point ``b``; empty if unreachable."""
    ca, cb = arena.cells_of(np.array([a, b], dtype=np.float64)[:, :2])
    _, pred = dijkstra(_graph(arena, robot_type), directed=False, indices=int(ca), return_predecessors=True)
    if not _passable(arena, robot_type)[ca] or (ca != cb and pred[cb] < 0):
        return np.zeros((0, 2))
    path = [int(cb)]
    while path[-1] != ca:
        path.append(int(pred[path[-1]]))
    return np.asarray(arena.centres()[path[::-1]], dtype=np.float64)


@dataclass(frozen=True)
class ArenaRobot:
    """A robot placed in an arena.

    Parameters
    ----------
    id : str
        Robot id.
    robot_type : RobotType
        Its kind (speeds, flying, landing).
    start : str or (float, float)
        A start label of the arena (``"A"``) or a point in metres.
    """

    id: str
    robot_type: RobotType
    start: str | tuple[float, float]

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not self.id.strip():
            raise ArenaError("robot.id", f"must be a non-empty string, got {self.id!r}")
        if not isinstance(self.robot_type, RobotType):
            raise ArenaError(f"robot {self.id}.robot_type", "must be a RobotType")
        if not isinstance(self.start, str):
            if len(self.start) != 2:
                raise ArenaError(f"robot {self.id}.start", "must be a start label or a point x y")
            xy = (
                _number(self.start[0], f"robot {self.id}.start.x"),
                _number(self.start[1], f"robot {self.id}.start.y"),
            )
            object.__setattr__(self, "start", xy)

    def start_xy(self, arena: Arena) -> tuple[float, float]:
        """The start point in metres."""
        if isinstance(self.start, str):
            try:
                return arena.start_xy(self.start)
            except ArenaError as exc:
                raise ArenaError(f"robot {self.id}.start", exc.problem) from None
        return (float(self.start[0]), float(self.start[1]))


def arena_matrices(
    arena: Arena,
    robots: Sequence[ArenaRobot],
    tasks: Sequence[Task],
    *,
    delta_l: float = DELTA_L,
    delta_v: float = DELTA_V,
    victim_types: Sequence[str] = ("victim",),
) -> tuple[CostModel, CostModel]:
    """Cost and time matrices K^i, E^i (n, m+1, m) from terrain-aware paths.

    A task whose type is in ``victim_types`` is a supply task: the robot must
    reach a cell within ``delta_v`` of it on the same level, a flying robot
    must land there (landing time by terrain, ``inf`` = impossible), and then
    stays the task's ``service_time`` (t_1^V).  Any other task is explored:
    reaching a cell within ``delta_l`` suffices, flying robots do not land.
    After task j a robot continues from the usable cell of the task's
    tolerance area nearest to its location.  Row 0 starts from the robot's
    start cell; ``inf`` marks an impossible move.  Costs are expected times
    (5.3.4), so K^i equals E^i (one :class:`~tasking.instance.CostModel`, returned twice:
    robots of one type share the rows after a task, so memory grows as ``types * m**2 + n * m``).

    Raises
    ------
    ArenaError
        If a task has no location, a point lies outside the arena, a robot
        starts on terrain it cannot stand on, or a tolerance is not > 0.
    """
    for name, v in (("delta_l", delta_l), ("delta_v", delta_v)):
        if _number(v, name) <= 0:
            raise ArenaError(name, f"must be > 0, got {v:g}")
    n, m = len(robots), len(tasks)
    cells_xy = arena.centres()
    ncell = len(cells_xy)
    for t in tasks:
        if t.location is None:
            raise ArenaError(f"task {t.id}.location", "is required on an arena")
    task_xy = np.array([t.location[:2] for t in tasks if t.location], dtype=np.float64).reshape(m, 2)
    task_cell = arena.cells_of(task_xy) if m else np.zeros(0, dtype=np.int64)
    victim = np.array([t.type in victim_types for t in tasks], dtype=bool)
    service = np.array([t.service_time for t in tasks], dtype=np.float64)
    dist = np.linalg.norm(cells_xy[None, :, :] - task_xy[:, None, :], axis=-1)  # (m, cells)
    radius = np.where(victim, delta_v, delta_l)
    region = (dist <= radius[:, None]) | (np.arange(ncell)[None, :] == task_cell[:, None])
    level = arena.levels.ravel()
    region[victim] &= level[None, :] == level[task_cell[victim]][:, None]
    terrain = arena.grid.ravel().astype(np.int64)
    # rows after a task depend only on the robot type: one (m, m) block per type, one start row per robot
    start_rows = np.full((n, m), np.inf)
    blocks: list[FloatArray] = []
    type_of = np.zeros(n, dtype=np.int64)
    per_type: dict[Any, tuple[int, FloatArray, BoolArray]] = {}
    for i, robot in enumerate(robots):
        rt = robot.robot_type
        start = arena.cells_of([robot.start_xy(arena)])[0]
        passable = _passable(arena, rt)
        if not passable[start]:
            raise ArenaError(
                f"robot {robot.id}.start",
                f"{Terrain(terrain[start]).name.lower()} is impassable for {rt.name}",
            )
        if rt not in per_type:
            landing = np.asarray(rt.landing)[terrain] if rt.flies else np.zeros(ncell)
            add = np.where(
                region & passable[None, :], np.where(victim[:, None], landing[None, :], 0.0), np.inf
            )
            usable = np.isfinite(add)
            anchor = np.argmin(np.where(usable, dist, np.inf), axis=1) if m else np.zeros(0, dtype=np.int64)
            has_anchor = usable[np.arange(m), anchor] if m else np.zeros(0, dtype=bool)
            block = _rows_to_tasks(_distances(arena, rt, anchor.astype(np.int64)), add, usable, service)
            block[~has_anchor, :] = np.inf
            per_type[rt] = (len(blocks), add, usable)
            blocks.append(block)
        type_of[i], add, usable = per_type[rt]
        D0 = _distances(arena, rt, np.array([start], dtype=np.int64))
        start_rows[i] = _rows_to_tasks(D0, add, usable, service)[0]
    between = np.stack(blocks) if blocks else np.zeros((0, m, m))
    K = CostModel.from_parts(type_of, start_rows, between)
    return K, K


def _rows_to_tasks(D: FloatArray, add: FloatArray, usable: BoolArray, service: FloatArray) -> FloatArray:
    """Cheapest time from each origin (rows of ``D``) into each task's usable cells, plus its service."""
    out = np.full((D.shape[0], add.shape[0]), np.inf)
    for j in range(add.shape[0]):
        cells = np.flatnonzero(usable[j])
        if cells.size:
            out[:, j] = (D[:, cells] + add[j, cells][None, :]).min(axis=1) + service[j]
    return out


def instance_from_arena(
    arena: Arena,
    robots: Sequence[ArenaRobot],
    tasks: Sequence[Task],
    *,
    delta_l: float = DELTA_L,
    delta_v: float = DELTA_V,
    **kwargs: Any,
) -> Instance:
    """An :class:`~tasking.instance.Instance` whose K^i/E^i come from :func:`arena_matrices`.

    Robots become :class:`~tasking.instance.Robot` with their type name, start
    point and fastest speed; ``kwargs`` go to ``Instance`` (``horizon``, ``name``...).
    """
    K, E = arena_matrices(arena, robots, tasks, delta_l=delta_l, delta_v=delta_v)
    team = tuple(
        Robot(id=r.id, type=r.robot_type.name, location=r.start_xy(arena), speed=r.robot_type.max_speed)
        for r in robots
    )
    kwargs.setdefault("name", arena.name)
    return Instance(robots=team, tasks=tuple(tasks), costs=K, times=E, **kwargs)
