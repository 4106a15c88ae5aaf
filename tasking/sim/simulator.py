"""The kinematic, event-driven, deterministic mission simulator."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tasking.arena import ArenaRobot, Terrain, instance_from_arena, path_between, travel_times
from tasking.events.event import Criticality, Event
from tasking.instance import Instance, Task
from tasking.sim.faults import Fault, RobotLost, RobotStuck, SensorFailure
from tasking.sim.world import HiddenVictim, SimConfig, SimError, SimRobot, World

__all__ = ["START", "Metrics", "RobotState", "SimState", "Simulator"]

FloatArray = NDArray[np.float64]
START = "start"
"""The configuration of a robot that has completed no task yet."""
_EPS = 1e-9


@dataclass(frozen=True)
class RobotState:
    """The state of one robot in a :class:`SimState`.

    Attributes
    ----------
    id : str
        Robot id.
    type : str
        Robot type name.
    position : (float, float)
        Current position (m).
    configuration : str
        The last task completed, or :data:`START`.
    route : tuple of str
        Tasks still to do, the current one first.
    phase : str
        ``idle``, ``moving``, ``serving`` (landing and service) or ``waiting`` (for t_min).
    battery : float
        Battery level 0..1.
    stuck : bool
        Stuck at the snapshot time (ground truth).
    lost : bool
        Lost (ground truth; a supervisor only sees missing signs of life).
    sensor_ok : bool
        Sensor working (ground truth).
    """

    id: str
    type: str
    position: tuple[float, float]
    configuration: str
    route: tuple[str, ...]
    phase: str
    battery: float
    stuck: bool
    lost: bool
    sensor_ok: bool


@dataclass(frozen=True)
class SimState:
    """A snapshot for re-planning.

    Attributes
    ----------
    time : float
        Simulation time.
    robots : tuple of RobotState
        Per robot, in world order.
    done : tuple of str
        Completed tasks in completion order.
    remaining : tuple of Task
        Known tasks not completed yet (revealed victims included, hidden ones not).
    """

    time: float
    robots: tuple[RobotState, ...]
    done: tuple[str, ...]
    remaining: tuple[Task, ...]

    def robot(self, robot_id: str) -> RobotState:
        """The state of ``robot_id``."""
        for r in self.robots:
            if r.id == robot_id:
                return r
        raise SimError("robot", f"no robot {robot_id!r}")


@dataclass(frozen=True)
class Metrics:
    """Mission metrics.

    Attributes
    ----------
    time : float
        Current simulation time.
    mission_time : float
        Time of the last task completion (0 if none).
    travel_distance, travel_time : dict str -> float
        Per robot: metres travelled and seconds spent moving.
    tasks_done : int
        Completed tasks (explorations and supplies).
    victims_found, victims_supplied : int
        Victims revealed, and victims supplied (a victim task completed
        within ``delta_v`` of the victim's true position).
    coverage : float
        Fraction of free (non-wall) cells seen within a robot's sensor radius
        along its travelled path while its sensor worked.
    """

    time: float
    mission_time: float
    travel_distance: dict[str, float] = field(default_factory=dict)
    travel_time: dict[str, float] = field(default_factory=dict)
    tasks_done: int = 0
    victims_found: int = 0
    victims_supplied: int = 0
    coverage: float = 0.0

    @property
    def total_distance(self) -> float:
        """Sum of the robots' travel distances."""
        return float(sum(self.travel_distance.values()))

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {
            "time": self.time,
            "mission_time": self.mission_time,
            "travel_distance": dict(self.travel_distance),
            "travel_time": dict(self.travel_time),
            "total_distance": self.total_distance,
            "tasks_done": self.tasks_done,
            "victims_found": self.victims_found,
            "victims_supplied": self.victims_supplied,
            "coverage": self.coverage,
        }


class _Robot:
    """Mutable run-time state of one robot (private)."""

    def __init__(self, spec: SimRobot, xy: tuple[float, float]) -> None:
        self.spec = spec
        self.pos = np.array(xy, dtype=np.float64)
        self.route: list[str] = []
        self.legs: list[tuple[FloatArray, float]] = []  # (target point, duration)
        self.leg_from = self.pos.copy()
        self.leg_t = 0.0
        self.phase = "idle"
        self.serve_left = 0.0
        self.wait_until = 0.0
        self.stuck_until = -math.inf
        self.lost = False
        self.sensor_ok = True
        self.configuration = START
        self.distance = 0.0
        self.moving_time = 0.0
        self.trace: list[tuple[float, float]] = [(float(xy[0]), float(xy[1]))]

    def stuck(self, now: float) -> bool:
        return self.stuck_until > now + _EPS

    def next_time(self, now: float) -> float:
        if self.lost:
            return math.inf
        if self.stuck(now):
            return self.stuck_until
        if self.phase == "moving":
            return now + max(0.0, self.legs[0][1] - self.leg_t)
        if self.phase == "serving":
            return now + max(0.0, self.serve_left)
        if self.phase == "waiting":
            return self.wait_until
        return now if self.route else math.inf


class Simulator:
    """A kinematic, event-driven simulation of a robot team on an arena.

    Robots follow fastest terrain-aware paths (:func:`tasking.arena.path_between`)
    cell centre to cell centre; a move between neighbouring cells takes its
    length times the mean of the inverse speeds of both cells, so that a
    path's duration equals :func:`tasking.arena.travel_times`.  A robot
    heads to the cell of a task's tolerance area (``delta_l`` for
    explorations, ``delta_v`` and the same level for victims) it reaches
    first, as :func:`tasking.arena.arena_matrices` assumes.  There a task
    takes its service time; a flying robot supplying a victim lands first
    (landing time by terrain) and a task completes no earlier than its
    ``t_min``.  Exploring a task that hides a victim with a working sensor
    reveals it: a ``victim`` task with ``t_min = found time +
    revisit_interval`` (5.3.4).

    Events (:class:`tasking.events.Event`, time = simulation time) are
    appended to :attr:`events` and passed to subscribers: ``task.started``,
    ``task.done``, ``task.unreachable``, ``victim.found``, ``victim.missed``
    (a supply at a modelled position too far from the victim),
    ``robot.stuck``, ``battery.level``, ``battery.empty`` (the robot stops
    for good, like a lost one) and ``signOfLife`` (every
    ``sign_of_life_period``, not from a lost robot).  Events of one time come in a fixed order:
    faults, then robots in world order, then periodic reports.

    Parameters
    ----------
    world : World
        The initial world.
    faults : iterable of Fault
        Faults to inject, each at its time.
    config : SimConfig
        Settings.
    seed : int
        Seeds the numpy Generator that places ``config.random_victims``.
    """

    def __init__(
        self,
        world: World,
        faults: Iterable[Fault] = (),
        *,
        config: SimConfig | None = None,
        seed: int = 0,
    ) -> None:
        if not isinstance(world, World):
            raise SimError("world", f"must be a World, got {type(world).__name__}")
        self.world = world
        self.config = SimConfig() if config is None else config
        if not isinstance(self.config, SimConfig):
            raise SimError("config", f"must be a SimConfig, got {type(self.config).__name__}")
        self.rng = np.random.default_rng(seed)
        self.arena = world.arena
        self.time = 0.0
        self.events: list[Event] = []
        self._subscribers: list[Callable[[Event], None]] = []
        self._robots: dict[str, _Robot] = {}
        for r in world.robots:
            self._robots[r.id] = _Robot(r, ArenaRobot(r.id, r.robot_type, r.start).start_xy(self.arena))
        self.tasks: dict[str, Task] = {t.id: t for t in world.tasks}
        self._hidden: dict[str, HiddenVictim] = {v.task: v for v in world.victims if v.task is not None}
        self._place_random_victims()
        self._free_victims: list[HiddenVictim] = [v for v in world.victims if v.task is None]
        self.hidden_victims: tuple[HiddenVictim, ...] = (*self._hidden.values(), *self._free_victims)
        self._noise = np.random.default_rng([seed, 1])  # victim position errors; placement keeps its stream
        self.done: dict[str, float] = {}
        self.deleted: set[str] = set()
        self.victims_found: dict[str, str] = {}  # victim task id -> explore task id ("" when seen)
        self.victim_truth: dict[str, tuple[float, float]] = {
            t.id: (float(t.location[0]), float(t.location[1]))
            for t in world.tasks
            if t.type == "victim" and t.location is not None
        }
        self.supplied: set[str] = set()
        faults = list(faults)
        for k, f in enumerate(faults):
            if not isinstance(f, SensorFailure | RobotStuck | RobotLost):
                raise SimError(f"faults[{k}]", f"must be a fault, got {type(f).__name__}")
            if f.robot not in self._robots:
                raise SimError(f"faults[{k}].robot", f"no robot {f.robot!r}")
        self._faults = sorted(faults, key=lambda f: f.time)  # stable: ties keep their order
        self._next_fault = 0
        self._next_sol = self.config.sign_of_life_period
        self._next_battery = self.config.battery_period
        grid = self.arena.grid.ravel().astype(np.int64)
        self._terrain = grid
        self._free = grid != int(Terrain.WALL)
        self._centres = self.arena.centres()
        self._seen = np.zeros(len(grid), dtype=bool)
        for rob in self._robots.values():
            self._see(rob, rob.pos, rob.pos)

    # ------------------------------------------------------------------ setup

    def _place_random_victims(self) -> None:
        free = sorted(t.id for t in self.world.tasks if t.type == "explore" and t.id not in self._hidden)
        count = self.config.random_victims
        if count > len(free):
            raise SimError(
                "random_victims", f"{count} victims but only {len(free)} explore tasks without one"
            )
        if count:
            chosen = self.rng.choice(len(free), size=count, replace=False)
            for k in sorted(int(c) for c in chosen):
                self._hidden[free[k]] = HiddenVictim(free[k])

    # ------------------------------------------------------------------ public API

    def subscribe(self, callback: Callable[[Event], None]) -> None:
        """Call ``callback(event)`` for every event emitted from now on."""
        self._subscribers.append(callback)

    @property
    def robot_ids(self) -> tuple[str, ...]:
        """Robot ids in world order."""
        return tuple(self._robots)

    def assign(self, robot_id: str, route: Sequence[str]) -> None:
        """Give ``robot_id`` the route ``route`` (task ids), replacing its old one.

        The robot heads for the first task from where it is now.  If it is
        serving the first task of the new route, the service continues;
        otherwise any ongoing service is abandoned.  Completed tasks are
        skipped when their turn comes.

        Raises
        ------
        SimError
            If the robot or a task is unknown (hidden victims are unknown), or
            a task is listed twice.
        """
        rob = self._robot(robot_id)
        if isinstance(route, str):
            raise SimError("route", "must be a sequence of task ids, not a string")
        route = list(route)
        for k, tid in enumerate(route):
            if tid not in self.tasks:
                raise SimError(f"route[{k}]", f"no known task {tid!r}")
        if len(set(route)) != len(route):
            raise SimError("route", "lists a task twice")
        keep = (
            rob.phase in ("serving", "waiting")
            and bool(route)
            and bool(rob.route)
            and route[0] == rob.route[0]
        )
        rob.route = route
        if not keep:
            if rob.phase == "moving":
                rob.trace.append((float(rob.pos[0]), float(rob.pos[1])))
            rob.phase = "idle"
            rob.legs = []
            rob.leg_t = 0.0
            rob.leg_from = rob.pos.copy()
        self._process_robots()

    def add_task(self, task: Task) -> None:
        """Add a task (a supervisor's AddTask); robots do it once a route lists it.

        Raises
        ------
        SimError
            If the id is taken, the type is not simulated or the location is
            missing or outside the arena.
        """
        if not isinstance(task, Task):
            raise SimError("task", f"must be a Task, got {type(task).__name__}")
        if task.id in self.tasks:
            raise SimError("task.id", f"task {task.id!r} exists already")
        World(self.arena, (), (task,))  # validates type and location
        self.tasks[task.id] = task
        if task.type == "victim" and task.location is not None:
            self.victim_truth[task.id] = (float(task.location[0]), float(task.location[1]))

    def modify_task(self, task_id: str, **values: Any) -> Task:
        """Change fields of a known, unfinished task (a supervisor's ModifyTask); the new task.

        A victim task moved by the supervisor keeps its true position, so a
        correction helps only if it moves the task close enough to it.
        """
        if task_id not in self.tasks or task_id in self.done:
            raise SimError("task", f"no open task {task_id!r}")
        try:
            task = replace(self.tasks[task_id], **values)
        except TypeError as exc:
            raise SimError("set", str(exc)) from None
        World(self.arena, (), (task,))
        moved = task.location != self.tasks[task_id].location
        self.tasks[task_id] = task
        if moved:  # a robot heading for or working at the old place starts over towards the new one
            for rob in self._robots.values():
                if rob.route and rob.route[0] == task_id and rob.phase != "idle":
                    if rob.phase == "moving":
                        rob.trace.append((float(rob.pos[0]), float(rob.pos[1])))
                    rob.phase, rob.legs, rob.leg_t = "idle", [], 0.0
                    rob.leg_from = rob.pos.copy()
            self._process_robots()
        return task

    def delete_task(self, task_id: str) -> None:
        """Withdraw an unfinished task (a supervisor's DeleteTask); routes skip it from now on."""
        if task_id not in self.tasks or task_id in self.done:
            raise SimError("task", f"no open task {task_id!r}")
        del self.tasks[task_id]
        self.deleted.add(task_id)
        for rob in self._robots.values():
            if rob.route and rob.route[0] == task_id:
                rob.route.pop(0)
                rob.phase, rob.legs, rob.leg_t = "idle", [], 0.0
                rob.leg_from = rob.pos.copy()
            elif task_id in rob.route:
                rob.route.remove(task_id)
        self._process_robots()

    def busy_until(self, robot_id: str) -> float:
        """When ``robot_id`` finishes the task it is serving or waiting at (now if neither)."""
        rob = self._robot(robot_id)
        if rob.phase not in ("serving", "waiting") or not rob.route:
            return self.time
        t_min = self.tasks[rob.route[0]].t_min
        if rob.phase == "waiting":
            return max(self.time, rob.wait_until)
        return max(self.time + max(0.0, rob.serve_left), t_min)

    def seen_cells(self) -> NDArray[np.bool_]:
        """Per cell (row-major, as ``arena.grid.ravel()``), whether a working sensor has seen it."""
        return self._seen.copy()

    def traces(self) -> dict[str, FloatArray]:
        """Per robot, the polyline (k, 2) it has driven so far, ending at its position."""
        out = {}
        for rid, rob in self._robots.items():
            pts = [*rob.trace]
            if np.linalg.norm(rob.pos - np.asarray(pts[-1])) > _EPS:
                pts.append((float(rob.pos[0]), float(rob.pos[1])))
            out[rid] = np.asarray(pts, dtype=np.float64)
        return out

    def next_event_time(self) -> float:
        """The time of the next scheduled change (arrival, completion, fault, periodic report)."""
        t = min((r.next_time(self.time) for r in self._robots.values()), default=math.inf)
        t = min([t, *(self._empty_time(r) for r in self._robots.values())])
        if self._next_fault < len(self._faults):
            t = min(t, self._faults[self._next_fault].time)
        if any(not r.lost for r in self._robots.values()):
            t = min(t, self._next_sol, self._next_battery)
        return max(t, self.time)

    def run_until(self, t: float) -> list[Event]:
        """Advance to time ``t``, handling everything due up to and including ``t``; the new events."""
        if isinstance(t, bool) or not isinstance(t, int | float) or math.isnan(t):
            raise SimError("t", f"must be a number, got {t!r}")
        if t < self.time:
            raise SimError("t", f"{t:g} is before the current time {self.time:g}")
        first = len(self.events)
        self._process_due()
        while True:
            nxt = min(self.next_event_time(), float(t))
            if math.isinf(nxt):
                break
            self._move_all(nxt - self.time)
            self.time = nxt
            self._process_due()
            if nxt >= t:
                break
        return self.events[first:]

    def step(self, dt: float) -> list[Event]:
        """Advance by ``dt`` >= 0 seconds; the new events."""
        if isinstance(dt, bool) or not isinstance(dt, int | float) or not dt >= 0:
            raise SimError("dt", f"must be a number >= 0, got {dt!r}")
        return self.run_until(self.time + dt)

    def advance_to_next_event(self) -> list[Event]:
        """Advance until at least one event is emitted (or nothing is scheduled); the new events."""
        first = len(self.events)
        while len(self.events) == first:
            t = self.next_event_time()
            if math.isinf(t):
                break
            self.run_until(t)
        return self.events[first:]

    def busy(self) -> bool:
        """Whether a robot that is not lost still has work (a route, motion or service)."""
        return any(not r.lost and (r.route or r.phase != "idle") for r in self._robots.values())

    def run_until_idle(self, limit: float = math.inf) -> list[Event]:
        """Advance until no robot has work left (or time ``limit``); the new events."""
        first = len(self.events)
        while self.busy() and self.time < limit:
            work = min(
                (
                    r.next_time(self.time)
                    for r in self._robots.values()
                    if not r.lost and (r.route or r.phase != "idle")
                ),
                default=math.inf,
            )
            if math.isinf(work):
                break
            self.run_until(min(work, limit))
        return self.events[first:]

    def state(self) -> SimState:
        """A snapshot of the current state."""
        robots = tuple(
            RobotState(
                id=r.spec.id,
                type=r.spec.robot_type.name,
                position=(float(r.pos[0]), float(r.pos[1])),
                configuration=r.configuration,
                route=tuple(r.route),
                phase=r.phase,
                battery=self._battery(r),
                stuck=r.stuck(self.time),
                lost=r.lost,
                sensor_ok=r.sensor_ok,
            )
            for r in self._robots.values()
        )
        remaining = tuple(t for tid, t in self.tasks.items() if tid not in self.done)
        return SimState(time=self.time, robots=robots, done=tuple(self.done), remaining=remaining)

    def remaining_instance(
        self, *, relative: bool = True, exclude_lost: bool = False, **kwargs: Any
    ) -> Instance:
        """An Instance of the remaining tasks with each robot starting at its current position.

        Built by :func:`tasking.arena.instance_from_arena` with the simulator's
        tolerances; ``kwargs`` go to :class:`~tasking.instance.Instance`.

        Parameters
        ----------
        relative : bool
            Shift ``t_min`` / ``t_max`` so that the snapshot time is 0
            (clamped at 0), as a re-planning step starting now expects.
        exclude_lost : bool
            Leave out robots known (ground truth) to be lost.
        """
        tasks = []
        for t in self.state().remaining:
            if relative:
                t_min = max(0.0, t.t_min - self.time)
                t_max = max(t_min, t.t_max - self.time)
                t = replace(t, t_min=t_min, t_max=t_max)
            tasks.append(t)
        robots = [
            ArenaRobot(r.spec.id, r.spec.robot_type, (float(r.pos[0]), float(r.pos[1])))
            for r in self._robots.values()
            if not (exclude_lost and r.lost)
        ]
        return instance_from_arena(
            self.arena, robots, tasks, delta_l=self.config.delta_l, delta_v=self.config.delta_v, **kwargs
        )

    def metrics(self) -> Metrics:
        """The mission metrics so far."""
        supplied = len(self.supplied)
        free = int(self._free.sum())
        return Metrics(
            time=self.time,
            mission_time=max(self.done.values(), default=0.0),
            travel_distance={r.spec.id: r.distance for r in self._robots.values()},
            travel_time={r.spec.id: r.moving_time for r in self._robots.values()},
            tasks_done=len(self.done),
            victims_found=len(self.victims_found),
            victims_supplied=supplied,
            coverage=float((self._seen & self._free).sum() / free) if free else 0.0,
        )

    # ------------------------------------------------------------------ internals

    def _robot(self, robot_id: str) -> _Robot:
        if robot_id not in self._robots:
            raise SimError("robot", f"no robot {robot_id!r}")
        return self._robots[robot_id]

    def _emit(self, type_: str, rob: _Robot, **kw: Any) -> None:
        ev = Event(type_, self.time, rob.spec.id, **kw)
        self.events.append(ev)
        for cb in self._subscribers:
            cb(ev)

    def _empty_time(self, rob: _Robot) -> float:
        """When ``rob``'s battery runs out at its current drain (inf if it is lost or never)."""
        if rob.lost:
            return math.inf
        used = rob.moving_time + rob.spec.idle_drain * (self.time - rob.moving_time)
        left = rob.spec.battery_life - used
        moving = rob.phase == "moving" and not rob.stuck(self.time)
        rate = 1.0 if moving else rob.spec.idle_drain
        return math.inf if rate <= 0 else self.time + max(0.0, left) / rate

    def _battery(self, rob: _Robot) -> float:
        used = rob.moving_time + rob.spec.idle_drain * (self.time - rob.moving_time)
        return float(min(1.0, max(0.0, 1.0 - used / rob.spec.battery_life)))

    def _see(self, rob: _Robot, a: FloatArray, b: FloatArray) -> None:
        """Mark the cells within the sensor radius of segment a-b as seen."""
        if not rob.sensor_ok:
            return
        ab = b - a
        denom = float(ab @ ab)
        rel = self._centres - a
        s = np.clip(rel @ ab / denom, 0.0, 1.0) if denom > 0 else np.zeros(len(rel))
        d = np.linalg.norm(rel - s[:, None] * ab[None, :], axis=1)
        self._seen |= d <= rob.spec.sensor_radius
        if self._free_victims:
            pts = np.array([v.location for v in self._free_victims], dtype=np.float64)
            relv = pts - a
            sv = np.clip(relv @ ab / denom, 0.0, 1.0) if denom > 0 else np.zeros(len(pts))
            dv = np.linalg.norm(relv - sv[:, None] * ab[None, :], axis=1)
            seen = dv <= rob.spec.sensor_radius
            for k in np.flatnonzero(seen):
                v = self._free_victims[int(k)]
                assert v.location is not None
                self._reveal(rob, v.location, "")
            self._free_victims = [v for v, hit in zip(self._free_victims, seen, strict=True) if not hit]

    def _move_all(self, dt: float) -> None:
        if dt <= 0:
            return
        for rob in self._robots.values():
            if rob.lost or rob.stuck(self.time):
                continue
            if rob.phase == "moving":
                target, dur = rob.legs[0]
                rob.leg_t = min(dur, rob.leg_t + dt)
                new = rob.leg_from + (target - rob.leg_from) * (rob.leg_t / dur)
                rob.distance += float(np.linalg.norm(new - rob.pos))
                rob.moving_time += dt
                self._see(rob, rob.pos, new)
                rob.pos = new
            elif rob.phase == "serving":
                rob.serve_left -= dt

    def _process_due(self) -> None:
        for rob in self._robots.values():  # an empty battery stops the robot for good
            if not rob.lost and self._empty_time(rob) <= self.time + _EPS:
                rob.lost = True
                rob.phase, rob.legs = "idle", []
                self._emit(
                    "battery.empty",
                    rob,
                    criticality=Criticality.ERROR,
                    location=(float(rob.pos[0]), float(rob.pos[1])),
                )
        while (
            self._next_fault < len(self._faults) and self._faults[self._next_fault].time <= self.time + _EPS
        ):
            self._apply(self._faults[self._next_fault])
            self._next_fault += 1
        self._process_robots()
        if self._next_sol <= self.time + _EPS:
            for rob in self._robots.values():
                if not rob.lost:
                    self._emit("signOfLife", rob, location=(float(rob.pos[0]), float(rob.pos[1])))
            self._next_sol += self.config.sign_of_life_period
        if self._next_battery <= self.time + _EPS:
            for rob in self._robots.values():
                if not rob.lost:
                    level = self._battery(rob)
                    low = level < self.config.battery_warning
                    self._emit(
                        "battery.level",
                        rob,
                        criticality=Criticality.WARNING if low else Criticality.INFORMATION,
                        params={"level": round(level, 6)},
                    )
            self._next_battery += self.config.battery_period

    def _apply(self, fault: Fault) -> None:
        rob = self._robots[fault.robot]
        if rob.lost:
            return
        if isinstance(fault, SensorFailure):
            rob.sensor_ok = False
        elif isinstance(fault, RobotLost):
            rob.lost = True
        else:
            rob.stuck_until = max(rob.stuck_until, fault.time + fault.duration)
            self._emit(
                "robot.stuck",
                rob,
                criticality=Criticality.WARNING,
                location=(float(rob.pos[0]), float(rob.pos[1])),
                params={"duration": fault.duration},
            )

    def _process_robots(self) -> None:
        for rob in self._robots.values():
            self._process(rob)

    def _process(self, rob: _Robot) -> None:
        """Handle every transition of ``rob`` due now (zero-time transitions chain)."""
        for _ in range(10 * len(self.tasks) + 10 * (len(rob.legs) + 10)):
            if rob.lost or rob.stuck(self.time):
                return
            if rob.phase == "moving":
                target, dur = rob.legs[0]
                if dur - rob.leg_t > _EPS:
                    return
                rob.pos = target.copy()
                rob.trace.append((float(target[0]), float(target[1])))
                rob.legs.pop(0)
                rob.leg_from = rob.pos.copy()
                rob.leg_t = 0.0
                if not rob.legs:
                    self._arrive(rob)
            elif rob.phase == "serving":
                if rob.serve_left > _EPS:
                    return
                task = self.tasks[rob.route[0]]
                if task.t_min > self.time + _EPS:
                    rob.phase, rob.wait_until = "waiting", task.t_min
                else:
                    self._complete(rob)
            elif rob.phase == "waiting":
                if rob.wait_until > self.time + _EPS:
                    return
                self._complete(rob)
            elif rob.route:
                self._start_next(rob)
            else:
                return
        raise AssertionError("simulator made no progress")  # pragma: no cover

    def _target(self, rob: _Robot, task: Task) -> tuple[int, float] | None:
        """The cell of ``task``'s tolerance area ``rob`` reaches first, and the landing time there."""
        assert task.location is not None
        rt = rob.spec.robot_type
        victim = task.type == "victim"
        loc = np.asarray(task.location[:2], dtype=np.float64)
        tcell = int(self.arena.cells_of([loc])[0])
        radius = self.config.delta_v if victim else self.config.delta_l
        region = np.linalg.norm(self._centres - loc, axis=1) <= radius
        region[tcell] = True
        if victim:
            levels = self.arena.levels.ravel()
            region &= levels == levels[tcell]
        speeds = np.asarray(rt.speeds)[self._terrain]
        region &= speeds > 0
        land = np.asarray(rt.landing)[self._terrain] if (rt.flies and victim) else np.zeros(len(speeds))
        region &= np.isfinite(land)
        cells = np.flatnonzero(region)
        if cells.size == 0:
            return None
        pts = np.vstack([rob.pos[None, :], self._centres[cells]])
        total = travel_times(self.arena, rt, pts)[0, 1:] + land[cells]
        k = int(np.argmin(total))
        if not np.isfinite(total[k]):
            return None
        return int(cells[k]), float(land[cells[k]])

    def _start_next(self, rob: _Robot) -> None:
        tid = rob.route[0]
        if tid in self.done:
            rob.route.pop(0)
            return
        task = self.tasks[tid]
        found = self._target(rob, task)
        if found is None:
            rob.route.pop(0)
            self._emit(
                "task.unreachable",
                rob,
                criticality=Criticality.WARNING,
                location=task.location,
                params={"task": tid},
            )
            return
        cell, landing = found
        rt = rob.spec.robot_type
        path = path_between(self.arena, rt, rob.pos, self._centres[cell])
        cells = self.arena.cells_of(path)
        inv = 1.0 / np.asarray(rt.speeds)[self._terrain[cells]]
        legs: list[tuple[FloatArray, float]] = []
        first = float(np.linalg.norm(path[0] - rob.pos))
        if first > _EPS:
            legs.append((path[0].copy(), first * inv[0]))
        for k in range(1, len(path)):
            length = float(np.linalg.norm(path[k] - path[k - 1]))
            legs.append((path[k].copy(), length * 0.5 * (inv[k - 1] + inv[k])))
        rob.legs = legs
        rob.leg_from = rob.pos.copy()
        rob.leg_t = 0.0
        rob.serve_left = landing  # remembered until arrival
        if legs:
            rob.phase = "moving"
        else:
            self._arrive(rob)

    def _arrive(self, rob: _Robot) -> None:
        tid = rob.route[0]
        if tid in self.done:
            rob.route.pop(0)
            rob.phase = "idle"
            return
        task = self.tasks[tid]
        landing = rob.serve_left
        rob.phase = "serving"
        rob.serve_left = landing + task.service_time
        self._emit(
            "task.started",
            rob,
            location=task.location,
            params={"task": tid, "task_type": task.type, "landing": landing},
        )

    def _complete(self, rob: _Robot) -> None:
        tid = rob.route.pop(0)
        rob.phase = "idle"
        if tid in self.done:
            return
        task = self.tasks[tid]
        self.done[tid] = self.time
        rob.configuration = tid
        params: dict[str, Any] = {"task": tid, "task_type": task.type}
        if task.type == "victim":
            truth = self.victim_truth.get(tid)
            reach = max(self.config.delta_v, self.arena.cell_size * math.sqrt(0.5)) + 1e-6
            ok = truth is None or float(np.linalg.norm(rob.pos - np.asarray(truth))) <= reach
            params["supplied"] = ok
            if ok:
                self.supplied.add(tid)
        self._emit("task.done", rob, location=task.location, params=params)
        if task.type == "victim" and not params["supplied"]:
            self._emit(
                "victim.missed",
                rob,
                criticality=Criticality.WARNING,
                location=task.location,
                params={"task": tid},
            )
        hidden = self._hidden.get(tid)
        if task.type == "explore" and hidden is not None and rob.sensor_ok:
            del self._hidden[tid]
            loc = hidden.location if hidden.location is not None else task.location[:2]  # type: ignore[index]
            self._reveal(rob, (float(loc[0]), float(loc[1])), tid)

    def _reported(self, truth: tuple[float, float]) -> tuple[float, float]:
        """The modelled position of a victim at ``truth``: with the configured error, on a free cell."""
        sigma = self.config.victim_position_error
        if sigma <= 0:
            return truth
        xy = np.asarray(truth) + self._noise.normal(0.0, sigma, 2)
        lo = np.asarray(self.arena.origin, dtype=np.float64) + 1e-6
        hi = lo + np.array([self.arena.grid.shape[1], self.arena.grid.shape[0]]) * self.arena.cell_size - 2e-6
        xy = np.clip(xy, lo, hi)
        cell = int(self.arena.cells_of([xy])[0])
        if not self._free[cell]:  # a modelled position inside a wall: the nearest free cell centre
            free = np.flatnonzero(self._free)
            cell = int(free[np.argmin(np.linalg.norm(self._centres[free] - xy, axis=1))])
            xy = self._centres[cell]
        return (float(xy[0]), float(xy[1]))

    def _reveal(self, rob: _Robot, truth: tuple[float, float], explored: str) -> None:
        vid = self._victim_id(explored or "seen")
        loc = self._reported(truth)
        t_min = self.time + self.config.revisit_interval
        self.tasks[vid] = Task(
            id=vid,
            type="victim",
            t_min=t_min,
            location=loc,
            service_time=self.config.victim_service_time,
        )
        self.victims_found[vid] = explored
        self.victim_truth[vid] = truth
        self._emit(
            "victim.found",
            rob,
            criticality=Criticality.WARNING,
            location=loc,
            params={"task": vid, "explored": explored, "t_min": t_min},
        )

    def _victim_id(self, explore_id: str) -> str:
        vid, k = f"victim-{explore_id}", 1
        while vid in self.tasks:
            k += 1
            vid = f"victim-{explore_id}-{k}"
        return vid
