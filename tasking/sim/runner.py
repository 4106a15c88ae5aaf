"""Supervised missions on the simulator: any allocator, re-planning on state changes.

:func:`run_sim` drives a :class:`~tasking.sim.Simulator` with

- an **instantaneous** allocator (greedy, Hungarian, auction — one task per
  robot, costs through the supervisor cost pipeline
  :func:`tasking.allocation.modifiers.instant_pipeline`), re-allocated whenever the state
  changes; or
- the **time-extended** planner (:class:`tasking.planning.milp.Planner`: a MILP, or the CP-SAT circuit model)
  with rolling horizon ``p``: each re-plan schedules up to ``p`` tasks per
  robot from where the robots are now.

Re-planning happens at the start and on state changes: a robot runs out of
work, a task is done (instantaneous only) or unreachable, a victim is found
or missed, a robot gets stuck or free again, a robot stops sending signs of
life (counted lost after ``lost_after`` seconds of silence — the runner
knows only what the events say), and whenever a supervisor issues a
command.  With ``sync=True`` the time-extended planner re-plans only when
every robot has finished its schedule, which is how thesis 7.4.2 executes
whole plans, or at once when a supervisor issues a command during the
mission (commands in force from the start only shape the first plan).

Supervisors (:mod:`tasking.sim.supervisors`) are polled after every
advance; mission edits (AddTask, ModifyTask, DeleteTask) change the
simulated world, allocation commands join the command log the allocator
sees.

Planning instances (:meth:`Simulator.remaining_instance`) hold every robot
and the open tasks, times relative to now.  A robot that is stuck or lost
gets impossible moves; a robot serving a task keeps it (the task is left out
of the planning instance and the robot becomes available when it finishes,
which its start times are shifted by).  A soft deadline no robot can still
meet is dropped from the planning instance (the lateness is sunk; without
this an empty plan can be optimal because any work delays the late task's
estimated completion, and the mission would stall).  Every executed plan is
checked with :func:`tasking.plan.validate` (and instantaneous allocations
against the hard commands with :func:`tasking.allocation.modifiers.violations`); the
findings are kept in :attr:`SimStep.violations`.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tasking.allocation.allocators import Allocator, get_allocator
from tasking.allocation.modifiers import instant_pipeline, violations
from tasking.commands import AddTask, Command, DeleteTask, ModifyTask, UnlockTask
from tasking.commands.recency import CommandLog
from tasking.events.event import Event
from tasking.instance import Instance
from tasking.plan import plan_from_routes, validate
from tasking.planning.base import PlannerLike
from tasking.planning.milp import PlanCallback
from tasking.planning.mission import sink_missed_deadlines
from tasking.sim.faults import Fault
from tasking.sim.simulator import Metrics, Simulator
from tasking.sim.supervisors import Supervisor
from tasking.sim.world import SimConfig, SimError, World

__all__ = ["SimResult", "SimStep", "prepare_mission", "run_sim"]

FloatArray = NDArray[np.float64]
_EPS = 1e-9
_LastPlan = tuple[Instance, dict[str, tuple[str, float]], dict[str, tuple[str, ...]]]
"""A re-plan's planning instance, the tasks kept by robots serving them, and the planned routes."""
_REPLAN_EVENTS = frozenset({"victim.found", "victim.missed", "task.unreachable", "robot.stuck"})


@dataclass(frozen=True)
class SimStep:
    """One (re-)allocation.

    Attributes
    ----------
    time : float
        Simulation time of the decision.
    trigger : str
        What caused it (``start``, an event type, ``command``, ``idle``, ...).
    routes : mapping robot id -> tuple of task ids
        The routes given to the robots (the task being served first, when kept).
    status : str
        Planner status (``optimal``, ``feasible``...) or ``allocated``.
    objective : float
        The plan's objective on the planning instance (instantaneous: the cost sum).
    calc_seconds : float
        Time spent deciding (injected clock).
    violations : tuple of str
        What :func:`tasking.plan.validate` / the hard-command check found (empty = valid).
    refused : tuple of str
        Commands refused because they conflicted.
    """

    time: float
    trigger: str
    routes: Mapping[str, tuple[str, ...]]
    status: str
    objective: float
    calc_seconds: float
    violations: tuple[str, ...] = ()
    refused: tuple[str, ...] = ()


@dataclass(frozen=True)
class SimResult:
    """The outcome of :func:`run_sim`.

    Attributes
    ----------
    method : str
        Allocator name, or ``milp:<formulation>/<backend>/p=<p>``.
    seed : int
        Simulator seed.
    metrics : Metrics
        Mission time, travel, tasks done, victims found and supplied, coverage.
    calc_seconds : float
        Total decision time.
    executed : mapping robot id -> tuple of task ids
        The tasks each robot completed, in order.
    steps : tuple of SimStep
        Every decision.
    events : tuple of Event
        Every event the simulator emitted.
    commands : tuple of str
        Labels of the commands the supervisors issued, in order.
    rejected : tuple of str
        Supervisor commands the world could not take (e.g. ModifyTask of a done task), with the reason.
    finished : str
        ``complete`` (no open task), ``stalled`` (open tasks nobody can or will do),
        or ``time limit``.
    remaining : tuple of str
        Open tasks at the end.
    traces : mapping robot id -> ndarray (k, 2)
        Driven polylines.
    """

    method: str
    seed: int
    metrics: Metrics
    calc_seconds: float
    executed: Mapping[str, tuple[str, ...]]
    steps: tuple[SimStep, ...]
    events: tuple[Event, ...]
    commands: tuple[str, ...]
    rejected: tuple[str, ...]
    finished: str
    remaining: tuple[str, ...]
    traces: Mapping[str, FloatArray] = field(repr=False, default_factory=dict)

    @property
    def travel_cost(self) -> float:
        """Total time spent moving (costs are expected times, 5.3.4)."""
        return float(sum(self.metrics.travel_time.values()))

    @property
    def invalid_steps(self) -> tuple[SimStep, ...]:
        """Steps whose plan did not pass the validator."""
        return tuple(s for s in self.steps if s.violations)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the keys of ``tasking sim --json``)."""
        m = self.metrics
        return {
            "method": self.method,
            "seed": self.seed,
            "finished": self.finished,
            "mission_time": m.mission_time,
            "time": m.time,
            "travel_cost": self.travel_cost,
            "travel_distance": m.total_distance,
            "calc_seconds": self.calc_seconds,
            "tasks_done": m.tasks_done,
            "victims_found": m.victims_found,
            "victims_supplied": m.victims_supplied,
            "coverage": m.coverage,
            "routes": {r: list(t) for r, t in self.executed.items()},
            "remaining": list(self.remaining),
            "replans": len(self.steps),
            "invalid_plans": len(self.invalid_steps),
            "commands": list(self.commands),
            "rejected": list(self.rejected),
            "refused": sorted({lab for s in self.steps for lab in s.refused}),
        }


def _check_time(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value) or value < 0:
        raise SimError(name, f"must be a number >= 0, got {value!r}")
    return float(value)


class _Mission:
    """Mutable state of one run (private)."""

    def __init__(
        self,
        sim: Simulator,
        *,
        allocator: Allocator | None,
        planner: PlannerLike | None,
        horizon: int,
        commands: Sequence[Command],
        supervisors: Sequence[Supervisor],
        sync: bool,
        lost_after: float,
        clock: Callable[[], float],
        plan_callback: Callable[[Instance], PlanCallback | None] | None = None,
    ) -> None:
        self.sim = sim
        self.allocator = allocator
        self.planner = planner
        self.horizon = horizon
        self.log = CommandLog(())
        self.supervisors = tuple(supervisors)
        self.sync = sync
        self.lost_after = lost_after
        self.clock = clock
        self.steps: list[SimStep] = []
        self.issued: list[str] = []
        self.rejected: list[str] = []
        self.calc = 0.0
        self.stuck_until: dict[str, float] = {}
        self.last_life = {r: 0.0 for r in sim.robot_ids}
        self.lost: set[str] = set()
        self.seen = 0
        self.idle_key: tuple[frozenset[str], frozenset[str]] = (frozenset(), frozenset())
        self.plan_callback = plan_callback
        # the last re-plan's instance, kept tasks and routes (estimates for a live view)
        self.last_plan: _LastPlan | None = None
        self.trigger: str | None = "start"  # the re-plan the next pass makes, if any
        self.external: list[Event] = []  # events from outside the simulator, seen by the next pass
        self.pending_triggers: set[str] = set()  # e.g. "command" for commands issued between passes
        for c in commands:
            self._issue(c)

    # ------------------------------------------------------------------ commands

    def _issue(self, c: Command) -> bool:
        """Apply one command; whether it changed anything the allocator sees."""
        sim = self.sim
        if c.stamp is None:  # one order over edits and allocation commands: recency needs it
            c = replace(c, stamp=len(self.issued) + len(self.rejected))
        try:
            if isinstance(c, AddTask):
                sim.add_task(c.task)
            elif isinstance(c, ModifyTask):
                values = dict(c.set)
                if "location" in values and values["location"] is not None:
                    values["location"] = tuple(float(v) for v in values["location"])
                sim.modify_task(c.task, **values)
            elif isinstance(c, DeleteTask):
                sim.delete_task(c.task)
            elif isinstance(c, UnlockTask):
                pass  # the simulated world keeps no robot-side updates to unlock
            else:
                self.log = self.log.append(c)
        except (SimError, ValueError) as exc:
            self.rejected.append(f"{c.label}: {exc}")
            return False
        self.issued.append(c.label)
        return True

    # ------------------------------------------------------------------ availability

    def _watch(self, events: Sequence[Event]) -> set[str]:
        """Update stuck/lost knowledge from events; the triggers seen."""
        triggers: set[str] = set()
        now = self.sim.time
        for ev in events:
            if ev.type == "signOfLife":
                self.last_life[ev.robot] = ev.time
                if ev.robot in self.lost:
                    self.lost.discard(ev.robot)
                    triggers.add("signOfLife")
            elif ev.type == "robot.stuck":
                self.stuck_until[ev.robot] = ev.time + float(ev.params.get("duration", 0.0))  # type: ignore[arg-type]
                triggers.add(ev.type)
            elif ev.type == "battery.empty":
                self.lost.add(ev.robot)  # it said so itself: no need to wait for the silence
                triggers.add(ev.type)
            elif ev.type in _REPLAN_EVENTS or ev.type == "task.done" and self.allocator is not None:
                triggers.add(ev.type)
        for rid, t in list(self.stuck_until.items()):
            if t <= now + _EPS:
                del self.stuck_until[rid]
                triggers.add("robot.free")
        for rid, t in self.last_life.items():
            if rid not in self.lost and now - t > self.lost_after + _EPS:
                self.lost.add(rid)
                triggers.add("robot.lost")
        return triggers

    def _unavailable(self) -> set[str]:
        return set(self.stuck_until) | self.lost

    # ------------------------------------------------------------------ planning

    def _in_service(self) -> dict[str, tuple[str, float]]:
        """Robots serving or waiting at their first task: robot -> (task, time until free)."""
        out = {}
        st = self.sim.state()
        for r in st.robots:
            if r.phase in ("serving", "waiting") and r.route and r.id not in self._unavailable():
                out[r.id] = (r.route[0], max(0.0, self.sim.busy_until(r.id) - st.time))
        return out

    def _instance(self, keep: Mapping[str, tuple[str, float]]) -> Instance:
        inst = self.sim.remaining_instance(relative=True, horizon=self.horizon)
        served = {t for t, _ in keep.values()}
        tasks = [t for t in inst.tasks if t.id not in served]
        cols = np.array([inst.task_index(t.id) for t in tasks], dtype=np.int64)
        # the shared form (one matrix per robot type): only the start rows change per robot
        K0, E0 = inst.costs.select(cols), inst.times.select(cols)
        k0, e0 = np.array(K0.start), np.array(E0.start)
        down = self._unavailable()
        for i, r in enumerate(inst.robots):
            if r.id in down:
                k0[i, :] = np.inf
                e0[i, :] = np.inf
            elif r.id in keep:
                e0[i, :] += keep[r.id][1]
        K, E = K0.with_start(k0), E0.with_start(e0)
        planned = Instance(
            inst.robots,
            tuple(tasks),
            costs=K,
            times=E,
            alpha_idle=inst.alpha_idle,
            alpha_late=inst.alpha_late,
            horizon=self.horizon,
            name=f"{inst.name}@{self.sim.time:g}",
        )
        return sink_missed_deadlines(planned)  # lateness already certain is sunk (module docstring)

    def _log_for(self, inst: Instance) -> CommandLog:
        """The log restricted to task types that exist now (a type may have no open task yet or any more)."""
        types = {t.type for t in inst.tasks}
        out = []
        for c in self.log.commands:
            tps = getattr(c, "task_types", None)
            if tps is not None and not set(tps) <= types:
                kept = tuple(tp for tp in tps if tp in types)
                if not kept and getattr(c, "tasks", None) is None:
                    continue  # about no open task at all
                c = replace(c, task_types=kept or None)  # type: ignore[call-arg]
            out.append(c)
        return CommandLog(tuple(out))

    def _done(self, keep: Mapping[str, tuple[str, float]]) -> set[str]:
        return {*self.sim.done, *self.sim.deleted, *(t for t, _ in keep.values())}

    def plan(self, trigger: str) -> None:
        keep = self._in_service()
        inst = self._instance(keep)
        done = self._done(keep)
        t0 = self.clock()
        if self.allocator is not None:
            routes, status, objective, problems, refused = self._allocate(inst, keep, done)
        else:
            routes, status, objective, problems, refused = self._milp(inst, done)
        spent = self.clock() - t0
        self.calc += spent
        self.last_plan = (inst, dict(keep), {r: tuple(t) for r, t in routes.items()})
        given: dict[str, tuple[str, ...]] = {}
        for rid in self.sim.robot_ids:
            route = tuple(routes.get(rid, ()))
            if rid in keep:
                route = (keep[rid][0], *(t for t in route if t != keep[rid][0]))
            if rid in self.lost:
                continue  # nothing reaches a lost robot
            self.sim.assign(rid, route)
            given[rid] = route
        self.steps.append(SimStep(self.sim.time, trigger, given, status, objective, spent, problems, refused))

    def _allocate(
        self, inst: Instance, keep: Mapping[str, tuple[str, float]], done: set[str]
    ) -> tuple[dict[str, tuple[str, ...]], str, float, tuple[str, ...], tuple[str, ...]]:
        assert self.allocator is not None
        if inst.m == 0:
            return {}, "allocated", 0.0, (), ()
        # cost of a task now: travel plus the wait for its t_min (a revisit is not worth rushing to)
        wait = np.maximum(0.0, np.array([t.t_min for t in inst.tasks])[None, :] - inst.times[:, 0, :])
        C = np.array(inst.costs[:, 0, :] + inst.alpha_idle * wait, dtype=np.float64)
        for i, r in enumerate(inst.robots):
            if r.id in keep:
                C[i, :] = np.inf  # busy until its task is done
        pipe = instant_pipeline(inst, self._log_for(inst), done=done, costs=C)
        assignment = self.allocator.allocate(pipe.modified.costs)
        rids = [r.id for r in inst.robots]
        tids = [t.id for t in inst.tasks]
        routes: dict[str, tuple[str, ...]] = {
            rid: ((tid,) if tid is not None else ()) for rid, tid in assignment.to_ids(rids, tids).items()
        }
        plan = plan_from_routes(inst, routes, 1, backend=self.allocator.name)
        # hard commands that cannot hold now (e.g. an assignment to a busy robot) were refused above
        problems = (*validate(inst, plan), *violations(assignment, pipe.directives, rids, tids))
        return routes, "allocated", assignment.total_cost(C), problems, pipe.refused

    def _milp(
        self, inst: Instance, done: set[str]
    ) -> tuple[dict[str, tuple[str, ...]], str, float, tuple[str, ...], tuple[str, ...]]:
        assert self.planner is not None
        if inst.m == 0:
            return {}, "optimal", 0.0, (), ()
        callback = self.plan_callback(inst) if self.plan_callback is not None else None
        plan = self.planner.solve(inst, self.horizon, self._log_for(inst), done=done, callback=callback)
        close = getattr(callback, "close", None)
        if close is not None:
            close()  # withdraw what the supervisor was still asked about this solve
        problems = tuple(validate(inst, plan)) if plan.status.has_plan else ()
        routes = {r: tuple(t) for r, t in plan.routes.items()}
        return routes, plan.status.value, float(plan.objective), problems, tuple(plan.refused)

    # ------------------------------------------------------------------ loop

    def next_time(self, until: float) -> float:
        t = min([until, self.sim.next_event_time(), *(s.next_time() for s in self.supervisors)])
        t = min([t, *self.stuck_until.values()])
        return max(t, self.sim.time)

    def decide(self, until: float) -> tuple[str | None, float | None]:
        """One pass of the mission loop at the current time: take in what happened, re-plan if needed.

        Returns ``(finished, target)``: ``finished`` is ``complete``,
        ``stalled`` or ``until`` (the time limit is reached) when the mission
        ends here, else ``None``; ``target`` is the time to run the simulator
        to before the next pass (``None``: decide again at once, without
        running it).  :func:`run_sim` and :class:`tasking.sim.live.LiveMission`
        both drive the mission with this one method.
        """
        sim = self.sim
        new = [*sim.events[self.seen :], *self.external]
        self.seen = len(sim.events)
        self.external = []
        triggers = self._watch(new)
        triggers |= self.pending_triggers
        self.pending_triggers = set()
        for sup in self.supervisors:
            for c in sup.observe(sim.time, new, sim):
                if self._issue(c):
                    triggers.add("command")
        st = sim.state()
        idle = frozenset(
            r.id for r in st.robots if not r.route and r.phase == "idle" and r.id not in self._unavailable()
        )
        unplanned = frozenset(t.id for t in st.remaining if not any(t.id in r.route for r in st.robots))
        if idle and unplanned and (idle, unplanned) != self.idle_key:
            triggers.add("idle")  # only when who is idle or what is open changed: no re-plan storm
        self.idle_key = (idle, unplanned)
        if self.sync:
            all_idle = all(not r.route and r.phase == "idle" for r in st.robots if r.id not in self.lost)
            if self.trigger is None and "command" in triggers:
                # a supervisor's command is not held back until the whole plan is done: a forbid on a
                # planned task must take effect before the robot does it
                self.trigger = "command"
            elif self.trigger is None and all_idle and triggers:
                self.trigger = "all idle"
        elif triggers and self.trigger is None:
            self.trigger = sorted(triggers)[0]
        if self.trigger is not None and st.remaining:
            self.plan(self.trigger)
            st = sim.state()
        planned = self.trigger
        self.trigger = None
        if sim.time >= until - _EPS:
            return "until", None
        if not sim.busy():
            # robots that hold work but say nothing: wait until the watchdog can tell whether they are lost
            silent = [
                self.last_life[r.id] + self.lost_after + 1e-6
                for r in st.robots
                if r.route and r.id not in self.lost
            ]
            pending = min(
                [*(s.next_time() for s in self.supervisors), *self.stuck_until.values(), *silent, math.inf]
            )
            if not st.remaining and math.isinf(pending):
                return "complete", None
            if math.isinf(pending) and (planned is not None or not st.remaining):
                return ("stalled" if st.remaining else "complete"), None
            if math.isinf(pending):
                self.trigger = "idle"  # robots idle with open tasks: try once more, then stall
                return None, None
            return None, min(pending, until)
        return None, self.next_time(until)

    def result(self, method: str, seed: int, finished: str) -> SimResult:
        """The :class:`SimResult` of the mission so far."""
        sim = self.sim
        executed: dict[str, list[str]] = {r: [] for r in sim.robot_ids}
        for ev in sim.events:
            if ev.type == "task.done":
                executed[ev.robot].append(str(ev.params["task"]))
        return SimResult(
            method=method,
            seed=seed,
            metrics=sim.metrics(),
            calc_seconds=self.calc,
            executed={r: tuple(t) for r, t in executed.items()},
            steps=tuple(self.steps),
            events=tuple(sim.events),
            commands=tuple(self.issued),
            rejected=tuple(self.rejected),
            finished=finished,
            remaining=tuple(t.id for t in sim.state().remaining),
            traces=sim.traces(),
        )


def prepare_mission(
    world: World,
    *,
    allocator: str | Allocator | None = None,
    planner: PlannerLike | None = None,
    horizon: int | None = None,
    faults: Iterable[Fault] = (),
    config: SimConfig | None = None,
    seed: int = 0,
    commands: Sequence[Command] = (),
    supervisors: Sequence[Supervisor] = (),
    until: float = math.inf,
    sync: bool = False,
    lost_after: float | None = None,
    clock: Callable[[], float] = _time.perf_counter,
    plan_callback: Callable[[Instance], PlanCallback | None] | None = None,
    fleet: Simulator | None = None,
) -> tuple[_Mission, str, float]:
    """Validate :func:`run_sim`'s arguments; the mission, its method name and the checked ``until``.

    Shared by :func:`run_sim` and :class:`tasking.sim.live.LiveMission` (not public API).
    ``fleet`` replaces the simulator built from ``world`` (remote robots:
    :class:`tasking.net.fleet.RemoteFleet`; no ``faults`` then).
    """
    if allocator is not None and planner is not None:
        raise SimError("allocator", "give an allocator or a planner, not both")
    if planner is not None:
        if horizon is None:
            raise SimError("horizon", "is required with a planner")
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
            raise SimError("horizon", f"must be an integer >= 1, got {horizon!r}")
        alloc: Allocator | None = None
        p = horizon
        method = f"milp:{planner.formulation}/{planner.backend}/p={p}"
    else:
        if horizon is not None:
            raise SimError("horizon", "applies to the time-extended planner only")
        if sync:
            raise SimError("sync", "applies to the time-extended planner only")
        try:
            alloc = get_allocator(allocator or "greedy") if isinstance(allocator, str | None) else allocator
        except (KeyError, ValueError) as exc:
            raise SimError("allocator", str(exc).strip("'\"").removeprefix("allocator: ")) from None
        p = 1
        method = alloc.name
    until = _check_time(until, "until")
    cfg = config if config is not None else SimConfig()
    if fleet is not None and list(faults):
        raise SimError("faults", "are injected into simulated robots, not into a remote fleet")
    sim = fleet if fleet is not None else Simulator(world, faults, config=cfg, seed=seed)
    silence = 2.5 * cfg.sign_of_life_period if lost_after is None else _check_time(lost_after, "lost_after")
    ms = _Mission(
        sim,
        allocator=alloc,
        planner=planner,
        horizon=p,
        commands=commands,
        supervisors=supervisors,
        sync=sync,
        lost_after=silence,
        clock=clock,
        plan_callback=plan_callback,
    )
    return ms, method, until


def run_sim(
    world: World,
    *,
    allocator: str | Allocator | None = None,
    planner: PlannerLike | None = None,
    horizon: int | None = None,
    faults: Iterable[Fault] = (),
    config: SimConfig | None = None,
    seed: int = 0,
    commands: Sequence[Command] = (),
    supervisors: Sequence[Supervisor] = (),
    until: float = math.inf,
    sync: bool = False,
    lost_after: float | None = None,
    clock: Callable[[], float] = _time.perf_counter,
    max_steps: int = 100_000,
) -> SimResult:
    """Run a mission on the simulator with re-planning on state changes.

    Parameters
    ----------
    world : World
        Arena, robots, tasks and hidden victims.
    allocator : str or Allocator, optional
        Instantaneous method (``greedy``, ``hungarian``, ``auction``); the
        default when no ``planner`` is given is ``greedy``.
    planner : Planner, optional
        Time-extended planning with rolling horizon ``horizon`` (required then).
    horizon : int, optional
        Most tasks per robot per plan, >= 1 (time-extended only).
    faults : iterable of Fault
        Injected faults.
    config : SimConfig, optional
        Simulator settings.
    seed : int
        Simulator seed (random victims, position errors).
    commands : sequence of Command
        Supervisor commands in force from the start.
    supervisors : sequence of Supervisor
        Scripted supervisors and supervision agents, polled after every advance.
    until : float
        Stop at this mission time (default: when nothing is left to do).
    sync : bool
        Time-extended only: re-plan only when every robot has finished its plan (7.4.2).
    lost_after : float, optional
        Silence (s) after which a robot counts as lost; default 2.5 sign-of-life periods.
    clock : callable
        Measures decision time (inject a fake clock for reproducible figures).
    max_steps : int
        Safety bound on the number of advances.

    Returns
    -------
    SimResult

    Raises
    ------
    SimError
        On contradictory or invalid arguments (the parameter is named).
    """
    ms, method, until = prepare_mission(
        world,
        allocator=allocator,
        planner=planner,
        horizon=horizon,
        faults=faults,
        config=config,
        seed=seed,
        commands=commands,
        supervisors=supervisors,
        until=until,
        sync=sync,
        lost_after=lost_after,
        clock=clock,
    )
    finished = "time limit"
    for _ in range(max_steps):
        status, target = ms.decide(until)
        if status is not None:
            finished = "time limit" if status == "until" else status
            break
        if target is not None:
            ms.sim.run_until(target)
    return ms.result(method, seed, finished)
