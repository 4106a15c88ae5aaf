"""The simulated world: an arena, robots, tasks, hidden victims and the simulator settings."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tasking.arena import DELTA_L, DELTA_V, Arena, ArenaRobot, RobotType, Terrain
from tasking.instance import InstanceError, Task

__all__ = ["TASK_TYPES", "HiddenVictim", "SimConfig", "SimError", "SimRobot", "World"]

TASK_TYPES = ("explore", "victim")
"""Task types the simulator executes: explorations and victim supplies."""


class SimError(InstanceError):
    """Invalid simulator data or call; ``field`` names the offending field."""


def _number(value: Any, name: str, *, low: float = 0.0, strict: bool = False, inf: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise SimError(name, f"must be a number, got {value!r}")
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not inf):
        raise SimError(name, f"must be finite, got {v:g}")
    if v < low or (strict and v == low):
        raise SimError(name, f"must be {'>' if strict else '>='} {low:g}, got {v:g}")
    return v


@dataclass(frozen=True)
class SimRobot:
    """A simulated robot.

    Parameters
    ----------
    id : str
        Robot id.
    robot_type : RobotType
        Its kind: terrain speeds, flying, landing times.
    start : str or (float, float)
        A start label of the arena or a point in metres.
    sensor_radius : float
        Radius (m) within which the robot sees cells (path coverage), > 0.
    battery_life : float
        Seconds of motion a full battery lasts (linear model), > 0.
    idle_drain : float
        Drain while not moving, as a fraction of the motion drain (0..1).
    """

    id: str
    robot_type: RobotType
    start: str | tuple[float, float]
    sensor_radius: float = 1.0
    battery_life: float = 3600.0
    idle_drain: float = 0.1

    def __post_init__(self) -> None:
        ar = ArenaRobot(self.id, self.robot_type, self.start)  # validates id, type, start
        object.__setattr__(self, "start", ar.start)
        name = f"robot {self.id}"
        object.__setattr__(
            self, "sensor_radius", _number(self.sensor_radius, f"{name}.sensor_radius", strict=True)
        )
        object.__setattr__(
            self, "battery_life", _number(self.battery_life, f"{name}.battery_life", strict=True)
        )
        drain = _number(self.idle_drain, f"{name}.idle_drain")
        if drain > 1:
            raise SimError(f"{name}.idle_drain", f"must be <= 1, got {drain:g}")
        object.__setattr__(self, "idle_drain", drain)


@dataclass(frozen=True)
class HiddenVictim:
    """A victim hidden in the arena.

    Tied to an exploration task (``task`` given), it is revealed when that
    task is explored with a working sensor.  Free-standing (``task`` None,
    ``location`` required), it is revealed as soon as a robot with a working
    sensor passes within its sensor radius, as a camera would see it.

    Parameters
    ----------
    task : str, optional
        Id of the ``explore`` task whose exploration reveals the victim.
    location : (float, float), optional
        Where the victim lies; default the exploration task's location.
    """

    task: str | None = None
    location: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.task is not None and (not isinstance(self.task, str) or not self.task.strip()):
            raise SimError("victim.task", f"must be a non-empty string or null, got {self.task!r}")
        name = f"victim {self.task}" if self.task is not None else "victim"
        if self.location is None:
            if self.task is None:
                raise SimError("victim.location", "is required for a victim not tied to a task")
            return
        if isinstance(self.location, str) or len(self.location) != 2:
            raise SimError(f"{name}.location", "must be a point x y")
        xy = tuple(_number(v, f"{name}.location", low=-math.inf) for v in self.location)
        object.__setattr__(self, "location", (xy[0], xy[1]))


@dataclass(frozen=True)
class SimConfig:
    """Simulator settings.

    Parameters
    ----------
    revisit_interval : float
        Time after a victim is found until its follow-up supply is due: the
        victim task gets ``t_min = found time + revisit_interval`` (5.3.4).
    victim_service_time : float
        Time a robot stays at a victim to supply it (t_1^V).
    random_victims : int
        Extra victims hidden at explore tasks chosen at random from the seed.
    sign_of_life_period : float
        Period of the per-robot ``signOfLife`` events, > 0.
    battery_period : float
        Period of the per-robot ``battery.level`` events, > 0.
    battery_warning : float
        Battery level (0..1) below which ``battery.level`` is a warning.
    delta_l, delta_v : float
        Exploration and victim-supply tolerance radii (m), as in
        :func:`tasking.arena.arena_matrices`.
    victim_position_error : float
        Standard deviation (m) of the error in a found victim's modelled
        position (Figure 7.5); the victim task is placed there and a supply
        only succeeds within ``delta_v`` of the true position.
    """

    revisit_interval: float = 60.0
    victim_service_time: float = 10.0
    random_victims: int = 0
    sign_of_life_period: float = 5.0
    battery_period: float = 30.0
    battery_warning: float = 0.2
    delta_l: float = DELTA_L
    delta_v: float = DELTA_V
    victim_position_error: float = 0.0

    def __post_init__(self) -> None:
        for name in ("revisit_interval", "victim_service_time", "victim_position_error"):
            object.__setattr__(self, name, _number(getattr(self, name), name))
        for name in ("sign_of_life_period", "battery_period", "delta_l", "delta_v"):
            object.__setattr__(self, name, _number(getattr(self, name), name, strict=True))
        warn = _number(self.battery_warning, "battery_warning")
        if warn > 1:
            raise SimError("battery_warning", f"must be <= 1, got {warn:g}")
        object.__setattr__(self, "battery_warning", warn)
        rv = self.random_victims
        if isinstance(rv, bool) or not isinstance(rv, int | np.integer) or rv < 0:
            raise SimError("random_victims", f"must be an integer >= 0, got {rv!r}")
        object.__setattr__(self, "random_victims", int(rv))


@dataclass(frozen=True)
class World:
    """The initial world of a simulation.

    Parameters
    ----------
    arena : Arena
        The terrain grid.
    robots : sequence of SimRobot
        The team (stored as a tuple); ids unique, starts on passable terrain.
    tasks : sequence of Task
        Tasks of type ``explore`` or ``victim`` with a location inside the
        arena (stored as a tuple); ids unique.
    victims : sequence of HiddenVictim
        Victims hidden at explore tasks (at most one per task) or free-standing.
    """

    arena: Arena
    robots: Sequence[SimRobot]
    tasks: Sequence[Task]
    victims: Sequence[HiddenVictim] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.arena, Arena):
            raise SimError("arena", f"must be an Arena, got {type(self.arena).__name__}")
        robots = tuple(self.robots)
        tasks = tuple(self.tasks)
        victims = tuple(self.victims)
        ids: set[str] = set()
        for k, r in enumerate(robots):
            if not isinstance(r, SimRobot):
                raise SimError(f"robots[{k}]", f"must be a SimRobot, got {type(r).__name__}")
            if r.id in ids:
                raise SimError(f"robots[{k}].id", f"duplicate robot id {r.id!r}")
            ids.add(r.id)
            xy = ArenaRobot(r.id, r.robot_type, r.start).start_xy(self.arena)
            cell = int(self.arena.cells_of([xy])[0])
            terrain = Terrain(int(self.arena.grid.ravel()[cell]))
            if r.robot_type.speed(terrain) <= 0:
                raise SimError(
                    f"robot {r.id}.start", f"{terrain.name.lower()} is impassable for {r.robot_type.name}"
                )
        tids: set[str] = set()
        for k, t in enumerate(tasks):
            if not isinstance(t, Task):
                raise SimError(f"tasks[{k}]", f"must be a Task, got {type(t).__name__}")
            if t.id in tids:
                raise SimError(f"tasks[{k}].id", f"duplicate task id {t.id!r}")
            tids.add(t.id)
            if t.type not in TASK_TYPES:
                raise SimError(f"task {t.id}.type", f"must be one of {TASK_TYPES}, got {t.type!r}")
            if t.location is None:
                raise SimError(f"task {t.id}.location", "is required in a simulation")
            try:
                self.arena.cells_of([t.location[:2]])
            except InstanceError as exc:
                raise SimError(f"task {t.id}.location", exc.problem) from None
        by_id = {t.id: t for t in tasks}
        seen: set[str] = set()
        for k, v in enumerate(victims):
            if not isinstance(v, HiddenVictim):
                raise SimError(f"victims[{k}]", f"must be a HiddenVictim, got {type(v).__name__}")
            if v.task is not None:
                if v.task not in by_id or by_id[v.task].type != "explore":
                    raise SimError(f"victims[{k}].task", f"{v.task!r} is no explore task")
                if v.task in seen:
                    raise SimError(f"victims[{k}].task", f"a victim is already hidden at {v.task!r}")
                seen.add(v.task)
            if v.location is not None:
                try:
                    self.arena.cells_of([v.location])
                except InstanceError as exc:
                    raise SimError(f"victims[{k}].location", exc.problem) from None
        object.__setattr__(self, "robots", robots)
        object.__setattr__(self, "tasks", tasks)
        object.__setattr__(self, "victims", victims)
