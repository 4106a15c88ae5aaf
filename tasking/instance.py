"""Robots, tasks and problem instances: immutable and validated on construction."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formulations.costmodel import CostModel, CostModelError
from formulations.model import ProblemArrays
from tasking.errors import InputError

__all__ = ["CostModel", "Instance", "InstanceError", "Robot", "Task"]

FloatArray = NDArray[np.float64]


class InstanceError(InputError):
    """Invalid instance data.

    Attributes
    ----------
    field : str
        Path of the offending field, e.g. ``"tasks[2].t_min"``.
    """

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


def _finite_number(value: Any, name: str, *, allow_inf: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise InstanceError(name, f"must be a number, got {value!r}")
    v = float(value)
    if math.isnan(v):
        raise InstanceError(name, "is NaN")
    if math.isinf(v) and not allow_inf:
        raise InstanceError(name, "must be finite")
    return v


def _location(value: Any, name: str) -> tuple[float, ...] | None:
    if value is None:
        return None
    if isinstance(value, str) or not isinstance(value, Sequence) or len(value) not in (2, 3):
        raise InstanceError(name, f"must be a list of 2 or 3 coordinates, got {value!r}")
    return tuple(_finite_number(v, f"{name}[{k}]") for k, v in enumerate(value))


def _ident(value: Any, name: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise InstanceError(name, f"must be a non-empty string, got {value!r}")
    return value


@dataclass(frozen=True)
class Robot:
    """A robot of the team.

    Parameters
    ----------
    id : str
        Unique identifier.
    type : str
        Robot type (``"uav"``, ``"ugv"``, ...), targeted by supervisor commands.
    location : tuple of float, optional
        Current position (2-D or 3-D), used when costs come from geometry.
    speed : float
        Travel speed (distance units per time unit), > 0.
    """

    id: str
    type: str = "robot"
    location: tuple[float, ...] | None = None
    speed: float = 1.0

    def __post_init__(self) -> None:
        _ident(self.id, "robot.id")
        _ident(self.type, f"robot {self.id}.type")
        object.__setattr__(self, "location", _location(self.location, f"robot {self.id}.location"))
        speed = _finite_number(self.speed, f"robot {self.id}.speed")
        if speed <= 0:
            raise InstanceError(f"robot {self.id}.speed", f"must be > 0, got {speed:g}")
        object.__setattr__(self, "speed", speed)


@dataclass(frozen=True)
class Task:
    """A task of the mission.

    Parameters
    ----------
    id : str
        Unique identifier.
    type : str
        Task type (``"explore"``, ``"victim"``, ...).
    revenue : float
        Revenue rho_j paid when the task is completed (>= 0).
    t_min : float
        Earliest completion time; finishing earlier means idle waiting (>= 0).
    t_max : float
        Latest completion time without lateness penalty (``inf`` for none).
    location : tuple of float, optional
        Position, used when costs come from geometry.
    service_time : float
        Time spent at the task, added to every move into it when costs come
        from geometry (>= 0).
    hard_deadline : bool
        If true, a plan that schedules this task must complete it by ``t_max``.
    """

    id: str
    type: str = "task"
    revenue: float = 0.0
    t_min: float = 0.0
    t_max: float = math.inf
    location: tuple[float, ...] | None = None
    service_time: float = 0.0
    hard_deadline: bool = False

    def __post_init__(self) -> None:
        _ident(self.id, "task.id")
        name = f"task {self.id}"
        _ident(self.type, f"{name}.type")
        revenue = _finite_number(self.revenue, f"{name}.revenue")
        if revenue < 0:
            raise InstanceError(f"{name}.revenue", f"must be >= 0, got {revenue:g}")
        t_min = _finite_number(self.t_min, f"{name}.t_min")
        if t_min < 0:
            raise InstanceError(f"{name}.t_min", f"must be >= 0, got {t_min:g}")
        t_max = _finite_number(self.t_max, f"{name}.t_max", allow_inf=True)
        if t_max < 0:
            raise InstanceError(f"{name}.t_max", f"must be >= 0, got {t_max:g}")
        if t_min > t_max:
            raise InstanceError(f"{name}.t_min", f"t_min {t_min:g} exceeds t_max {t_max:g}")
        service = _finite_number(self.service_time, f"{name}.service_time")
        if service < 0:
            raise InstanceError(f"{name}.service_time", f"must be >= 0, got {service:g}")
        if not isinstance(self.hard_deadline, bool):
            raise InstanceError(f"{name}.hard_deadline", "must be true or false")
        if self.hard_deadline and math.isinf(t_max):
            raise InstanceError(f"{name}.hard_deadline", "a hard deadline needs a finite t_max")
        for attr, v in (("revenue", revenue), ("t_min", t_min), ("t_max", t_max)):
            object.__setattr__(self, attr, v)
        object.__setattr__(self, "service_time", service)
        object.__setattr__(self, "location", _location(self.location, f"{name}.location"))


def _matrices(value: Any, name: str, robots: tuple[Robot, ...], m: int) -> CostModel:
    """Normalise costs or times to a validated :class:`CostModel` (shared per robot class).

    Accepted: a :class:`CostModel`; a mapping robot id -> (m+1) x m matrix or an (n, m+1, m)
    array (per-robot matrices, identical (m, m) parts shared); or the type-level mapping
    ``{"start": {robot id: m numbers}, "between": {robot type: m x m matrix}}``.
    """
    n = len(robots)
    try:
        if isinstance(value, CostModel):
            if value.shape != (n, m + 1, m):
                raise InstanceError(name, f"shape {value.shape} is not (n, m+1, m) = {(n, m + 1, m)}")
            return value
        if isinstance(value, Mapping) and set(value) == {"start", "between"} and not (
            {"start", "between"} <= {r.id for r in robots}
        ):
            return _type_level(value, name, robots, m)
        if isinstance(value, Mapping):
            ids = [r.id for r in robots]
            unknown = sorted(set(value) - set(ids))
            if unknown:
                raise InstanceError(f"{name}.{unknown[0]}", "names no robot of the instance")
            missing = [i for i in ids if i not in value]
            if missing:
                raise InstanceError(f"{name}.{missing[0]}", "matrix missing for this robot")
            mats = [_one_matrix(value[rid], f"{name}.{rid}", m) for rid in ids]
            arr = np.stack(mats) if mats else np.zeros((0, m + 1, m))
        else:
            if not isinstance(value, np.ndarray):
                if isinstance(value, str) or not isinstance(value, Sequence) or len(value) != n:
                    raise InstanceError(name, f"must hold one (m+1) x m matrix per robot ({n} robots)")
                value = np.stack(
                    [_one_matrix(v, f"{name}.{r.id}", m) for v, r in zip(value, robots, strict=True)]
                )
            arr = np.asarray(value, dtype=np.float64)
            if arr.shape != (n, m + 1, m):
                raise InstanceError(name, f"shape {arr.shape} is not (n, m+1, m) = {(n, m + 1, m)}")
            for i, r in enumerate(robots):
                _check_values(arr[i], f"{name}.{r.id}")
        return CostModel.from_dense(arr)
    except CostModelError as exc:
        raise InstanceError(f"{name}.{exc.field}", exc.problem) from None


def _type_level(value: Mapping[str, Any], name: str, robots: tuple[Robot, ...], m: int) -> CostModel:
    """The type-level form: one start row per robot, one (m, m) matrix per robot type."""
    start_raw, between_raw = value["start"], value["between"]
    if not isinstance(start_raw, Mapping):
        raise InstanceError(f"{name}.start", "must be an object mapping robot id to m numbers")
    if not isinstance(between_raw, Mapping):
        raise InstanceError(f"{name}.between", "must be an object mapping robot type to an m x m matrix")
    ids = {r.id for r in robots}
    for rid in start_raw:
        if rid not in ids:
            raise InstanceError(f"{name}.start.{rid}", "names no robot of the instance")
    types = sorted({r.type for r in robots})
    for t in between_raw:
        if t not in types:
            raise InstanceError(f"{name}.between.{t}", "names no robot type of the instance")
    start = np.empty((len(robots), m), dtype=np.float64)
    for i, r in enumerate(robots):
        if r.id not in start_raw:
            raise InstanceError(f"{name}.start.{r.id}", "start row missing for this robot")
        start[i] = _one_matrix([start_raw[r.id]], f"{name}.start.{r.id}", 0, rows=1, cols=m)[0]
    between = np.empty((len(types), m, m), dtype=np.float64)
    for k, t in enumerate(types):
        if t not in between_raw:
            raise InstanceError(f"{name}.between.{t}", "matrix missing for this robot type")
        between[k] = _one_matrix(between_raw[t], f"{name}.between.{t}", 0, rows=m, cols=m)
    type_of = np.array([types.index(r.type) for r in robots], dtype=np.int64)
    return CostModel.from_parts(type_of, start, between)


def _one_matrix(
    raw: Any, name: str, m: int, *, rows: int | None = None, cols: int | None = None
) -> FloatArray:
    nr = m + 1 if rows is None else rows
    nc = m if cols is None else cols
    if isinstance(raw, np.ndarray):
        arr = raw.astype(np.float64)
    else:
        if not isinstance(raw, Sequence) or isinstance(raw, str):
            raise InstanceError(name, "must be a list of rows")
        if len(raw) != nr:
            what = f"m+1 = {nr}" if rows is None else str(nr)
            raise InstanceError(name, f"has {len(raw)} rows, expected {what}")
        arr = np.empty((nr, nc), dtype=np.float64)
        for a, row in enumerate(raw):
            if not isinstance(row, Sequence) or isinstance(row, str) or len(row) != nc:
                got = len(row) if isinstance(row, Sequence) and not isinstance(row, str) else row
                raise InstanceError(f"{name}[{a}]", f"must be a list of m = {nc} numbers, got {got!r}")
            for b, v in enumerate(row):
                if v is None or v == "inf":
                    arr[a, b] = np.inf
                elif isinstance(v, bool) or not isinstance(v, int | float):
                    raise InstanceError(f"{name}[{a}][{b}]", f'must be a number, null or "inf", got {v!r}')
                else:
                    arr[a, b] = float(v)
    if arr.shape != (nr, nc):
        raise InstanceError(name, f"shape {arr.shape} is not {(nr, nc)}")
    _check_values(arr, name)
    return arr


def _check_values(arr: FloatArray, name: str) -> None:
    nan = np.argwhere(np.isnan(arr))
    if nan.size:
        a, b = nan[0]
        raise InstanceError(f"{name}[{a}][{b}]", "is NaN")
    neg = np.argwhere(arr < 0)
    if neg.size:
        a, b = neg[0]
        raise InstanceError(f"{name}[{a}][{b}]", f"is negative ({arr[a, b]:g})")
    if np.isneginf(arr).any():  # pragma: no cover - caught as negative above
        raise InstanceError(name, "contains -inf")


def geometric_costs(robots: Sequence[Robot], tasks: Sequence[Task]) -> CostModel:
    """Travel time (Euclidean distance / speed) plus the target's service time.

    Returns
    -------
    CostModel
        Dense shape (n, m + 1, m): row 0 starts from the robot's location, row ``j + 1`` from
        task ``j``.  Robots of one speed share the task-to-task matrix, so memory grows as
        ``speeds * m**2 + n * m``.
    """
    for r in robots:
        if r.location is None:
            raise InstanceError(f"robot {r.id}.location", "needed when no costs are given")
    for t in tasks:
        if t.location is None:
            raise InstanceError(f"task {t.id}.location", "needed when no costs are given")
    speed = np.array([r.speed for r in robots], dtype=np.float64)
    if not tasks:
        return CostModel(np.unique(speed, return_inverse=True)[1], np.zeros((len(robots), 0)), 0)
    dims = {len(r.location or ()) for r in robots} | {len(t.location or ()) for t in tasks}
    if len(dims) > 1:
        raise InstanceError("location", "robots and tasks mix 2-D and 3-D coordinates")
    task_xy = np.array([t.location for t in tasks], dtype=np.float64).reshape(len(tasks), -1)
    robot_xy = np.array([r.location for r in robots], dtype=np.float64).reshape(len(robots), -1)
    service = np.array([t.service_time for t in tasks], dtype=np.float64)
    return CostModel.geometric(robot_xy, speed, task_xy, service)


@dataclass(frozen=True, eq=False)
class Instance:
    """One time-extended assignment problem.

    Parameters
    ----------
    robots : sequence of Robot
        The team, ``n >= 1`` robots with unique ids.
    tasks : sequence of Task
        The ``m >= 0`` tasks, unique ids.
    costs : CostModel, array (n, m+1, m), mapping robot id -> (m+1, m) matrix, or type-level mapping, optional
        Cost matrices K^i; row 0 is the robot's current configuration, row
        ``j + 1`` "after task j"; ``inf`` marks an impossible move.  Computed
        from locations (:func:`geometric_costs`) when omitted.  Stored as a
        :class:`CostModel`: robots whose (m, m) task-to-task parts are equal
        share one matrix, so memory grows as ``types * m**2 + n * m``; the type-level
        mapping is ``{"start": {robot id: [m numbers]}, "between": {robot type: m x m}}``.
    times : same as ``costs``, optional
        Execution-time matrices E^i; default ``costs``.
    t_now : float
        Current time (>= 0).
    alpha_idle, alpha_late : float
        Penalties alpha_1 (idle time) and alpha_2 (lateness), >= 0.
    horizon : int
        Default planning horizon p (>= 1).
    name : str
        Instance name.
    """

    robots: tuple[Robot, ...]
    tasks: tuple[Task, ...]
    costs: Any = None
    times: Any = None
    t_now: float = 0.0
    alpha_idle: float = 1.0
    alpha_late: float = 100.0
    horizon: int = 3
    name: str = "instance"
    _index: dict[str, dict[str, int]] = field(init=False, default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        robots = tuple(self.robots)
        tasks = tuple(self.tasks)
        for k, r in enumerate(robots):
            if not isinstance(r, Robot):
                raise InstanceError(f"robots[{k}]", f"must be a Robot, got {type(r).__name__}")
        for k, t in enumerate(tasks):
            if not isinstance(t, Task):
                raise InstanceError(f"tasks[{k}]", f"must be a Task, got {type(t).__name__}")
        if not robots:
            raise InstanceError("robots", "at least one robot is needed")
        _unique([r.id for r in robots], "robots")
        _unique([t.id for t in tasks], "tasks")
        object.__setattr__(self, "robots", robots)
        object.__setattr__(self, "tasks", tasks)
        m = len(tasks)
        costs = geometric_costs(robots, tasks) if self.costs is None else self.costs
        K = _matrices(costs, "costs", robots, m)
        E = K if self.times is None else _matrices(self.times, "times", robots, m)
        object.__setattr__(self, "costs", K)
        object.__setattr__(self, "times", E)
        t_now = _finite_number(self.t_now, "t_now")
        if t_now < 0:
            raise InstanceError("t_now", f"must be >= 0, got {t_now:g}")
        object.__setattr__(self, "t_now", t_now)
        for attr, label in (("alpha_idle", "penalties.idle"), ("alpha_late", "penalties.late")):
            v = _finite_number(getattr(self, attr), label)
            if v < 0:
                raise InstanceError(label, f"must be >= 0, got {v:g}")
            object.__setattr__(self, attr, v)
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, int | np.integer):
            raise InstanceError("horizon", f"must be an integer, got {self.horizon!r}")
        if self.horizon < 1:
            raise InstanceError("horizon", f"must be >= 1, got {self.horizon}")
        object.__setattr__(self, "horizon", int(self.horizon))
        if not isinstance(self.name, str):
            raise InstanceError("name", "must be a string")
        object.__setattr__(
            self,
            "_index",
            {
                "robots": {r.id: k for k, r in enumerate(robots)},
                "tasks": {t.id: k for k, t in enumerate(tasks)},
            },
        )

    def _scalars(self) -> tuple[object, ...]:
        return (
            self.robots,
            self.tasks,
            self.t_now,
            self.alpha_idle,
            self.alpha_late,
            self.horizon,
            self.name,
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Instance):
            return NotImplemented
        return (
            self._scalars() == other._scalars()
            and self.costs.equals(other.costs)
            and self.times.equals(other.times)
        )

    def __hash__(self) -> int:
        return hash(self._scalars())

    @property
    def n(self) -> int:
        """Number of robots."""
        return len(self.robots)

    @property
    def m(self) -> int:
        """Number of tasks."""
        return len(self.tasks)

    def robot_index(self, robot_id: str) -> int:
        """Index of the robot called ``robot_id``."""
        try:
            return self._index["robots"][robot_id]
        except KeyError:
            raise KeyError(f"unknown robot {robot_id!r}") from None

    def task_index(self, task_id: str) -> int:
        """Index of the task called ``task_id``."""
        try:
            return self._index["tasks"][task_id]
        except KeyError:
            raise KeyError(f"unknown task {task_id!r}") from None

    def arrays(self, horizon: int | None = None) -> ProblemArrays:
        """Return the index-only data the formulations consume."""
        p = self.horizon if horizon is None else horizon
        if isinstance(p, bool) or not isinstance(p, int | np.integer) or p < 1:
            raise InstanceError("horizon", f"must be an integer >= 1, got {p!r}")

        def vec(attr: str) -> FloatArray:
            return np.array([getattr(t, attr) for t in self.tasks], dtype=np.float64)

        return ProblemArrays(
            K=self.costs,
            E=self.times,
            revenue=vec("revenue"),
            t_min=vec("t_min"),
            t_max=vec("t_max"),
            hard_deadline=np.array([t.hard_deadline for t in self.tasks], dtype=np.bool_),
            t_now=self.t_now,
            alpha_idle=self.alpha_idle,
            alpha_late=self.alpha_late,
            horizon=int(p),
        )

    def advance(self, done: Sequence[str], positions: Mapping[str, str], t_now: float) -> Instance:
        """Return the instance left after some tasks were executed.

        Parameters
        ----------
        done : sequence of str
            Ids of completed tasks; they are removed.
        positions : mapping robot id -> task id
            Robots that moved, and the task whose configuration they are now
            in (row ``j + 1`` of their matrices becomes row 0).
        t_now : float
            The new current time.
        """
        done_set = set(done)
        for tid in done_set:
            self.task_index(tid)
        keep = np.array([k for k, t in enumerate(self.tasks) if t.id not in done_set], dtype=np.int64)
        start = np.zeros(self.n, dtype=np.int64)
        for rid, tid in positions.items():
            start[self.robot_index(rid)] = self.task_index(tid) + 1
        K = self.costs.select(keep, start)
        E = K if self.times is self.costs else self.times.select(keep, start)
        return replace(
            self,
            tasks=tuple(self.tasks[k] for k in keep),
            costs=K,
            times=E,
            t_now=float(t_now),
        )


def _unique(ids: list[str], name: str) -> None:
    seen: set[str] = set()
    for k, i in enumerate(ids):
        if i in seen:
            raise InstanceError(f"{name}[{k}].id", f"duplicate id {i!r}")
        seen.add(i)
