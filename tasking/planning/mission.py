"""Rolling-horizon planning: the "incremental solving" of thesis 7.4.2.

Each step plans the remaining tasks with horizon p, executes the plan (all of
it, as 7.4.2 does, or only the first ``commit`` tasks of each robot for a
receding horizon), moves every robot into the configuration of the last task
it executed and advances the clock.  Steps are synchronous: the next plan is
made when every robot has finished its part, at the latest completion time of
the step.  The mission ends when no task remains or a plan assigns none.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Literal

from tasking.commands import Command
from tasking.commands.recency import CommandLog
from tasking.instance import Instance
from tasking.plan import Plan, evaluate
from tasking.planning import MethodPlanner, PlannerLike
from tasking.planning.greedy import greedy_plan

__all__ = ["MissionResult", "MissionStep", "run_mission", "sink_missed_deadlines"]


@dataclass(frozen=True)
class MissionStep:
    """One planning step of a mission.

    Attributes
    ----------
    index : int
        Step number, from 0.
    t_start : float
        Time at which the step was planned.
    plan : Plan
        The plan computed for the step.
    executed : dict of str -> tuple of str
        The tasks each robot executed from that plan.
    travel_cost : float
        Cost of the executed moves.
    t_end : float
        Time when the step's executed tasks were all complete.
    """

    index: int
    t_start: float
    plan: Plan
    executed: dict[str, tuple[str, ...]]
    travel_cost: float
    t_end: float


@dataclass(frozen=True)
class MissionResult:
    """Outcome of a rolling-horizon mission.

    Attributes
    ----------
    steps : tuple of MissionStep
        Every planning step.
    routes : dict of str -> tuple of str
        Every robot's executed sequence over the whole mission.
    mission_time : float
        Time at which the last executed task completed.
    travel_cost : float
        Total cost of all executed moves.
    calc_seconds : float
        Total model build and solve time.
    remaining : tuple of str
        Tasks left undone (none could be assigned, or a plan failed).
    horizon : int
        Planning horizon used.
    commit : int or None
        Tasks executed per robot and step (``None``: whole plans).
    status : str
        ``"complete"``, ``"stalled"`` (tasks remain that no plan assigns) or
        the failing plan's status.
    """

    steps: tuple[MissionStep, ...]
    routes: dict[str, tuple[str, ...]]
    mission_time: float
    travel_cost: float
    calc_seconds: float
    remaining: tuple[str, ...]
    status: str
    horizon: int = 1
    commit: int | None = None

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary."""
        return {
            "status": self.status,
            "horizon": self.horizon,
            "commit": self.commit,
            "mission_time": self.mission_time,
            "travel_cost": self.travel_cost,
            "calc_seconds": self.calc_seconds,
            "routes": {r: list(ts) for r, ts in self.routes.items()},
            "remaining": list(self.remaining),
            "steps": [
                {
                    "index": s.index,
                    "t_start": s.t_start,
                    "t_end": s.t_end,
                    "status": s.plan.status.value,
                    "objective": s.plan.objective if math.isfinite(s.plan.objective) else None,
                    "routes": {r: list(ts) for r, ts in s.plan.routes.items()},
                    "executed": {r: list(ts) for r, ts in s.executed.items()},
                    "travel_cost": s.travel_cost,
                    "model": {
                        "rows": s.plan.model.rows,
                        "cols": s.plan.model.cols,
                        "nnz": s.plan.model.nnz,
                    }
                    if s.plan.model
                    else None,
                    "calc_seconds": s.plan.build_seconds + s.plan.solve_seconds,
                    "refused": list(s.plan.refused),
                    "lapsed": list(s.plan.lapsed),
                    "explanation": list(s.plan.explanation),
                }
                for s in self.steps
            ],
        }


def sink_missed_deadlines(instance: Instance) -> Instance:
    """``instance`` with every soft deadline that no robot can still meet dropped (``t_max = inf``).

    Lateness already certain is sunk: charging it would make doing nothing
    optimal once any work delays the late task's estimated completion (the
    unscheduled-task estimate appends it to the route of the robot that
    reaches it soonest), and a rolling horizon would stall.  Hard deadlines
    are kept (their infeasibility is reported).  Returns ``instance`` itself
    when nothing is dropped.
    """
    if not instance.m or not instance.n:
        return instance
    earliest = instance.t_now + instance.times[:, 0, :].min(axis=0)
    tasks = list(instance.tasks)
    changed = False
    for j, t in enumerate(tasks):
        if math.isfinite(t.t_max) and not t.hard_deadline and earliest[j] > t.t_max + 1e-9:
            tasks[j] = replace(t, t_max=math.inf)
            changed = True
    return replace(instance, tasks=tuple(tasks)) if changed else instance


def run_mission(
    instance: Instance,
    planner: PlannerLike | None = None,
    *,
    horizon: int | None = None,
    commit: int | None = None,
    max_steps: int = 10_000,
    commands: CommandLog | Sequence[Command] | None = None,
    prepare: Callable[[Instance, int], Instance] | None = None,
    start: Literal["previous", "greedy", "none"] = "previous",
    sink_missed: bool = True,
) -> MissionResult:
    """Run the rolling horizon until no task remains or none can be assigned.

    Parameters
    ----------
    instance : Instance
        The mission at its start.
    planner : PlannerLike, optional
        A :class:`tasking.planning.MethodPlanner` (any registered method, or
        ``auto``) or a :class:`tasking.planning.milp.Planner` (default: exact on
        HiGHS through :func:`tasking.planning.solve`).
    horizon : int, optional
        Planning horizon p (default ``instance.horizon``).
    commit : int, optional
        Execute only the first ``commit`` tasks of each robot's plan
        (receding horizon); default: the whole plan.
    max_steps : int
        Safety cap on the number of steps.
    commands : CommandLog or sequence of Command, optional
        Supervisor commands, in force from the start: mission edits are
        applied once, allocation commands at every step; a command about a
        task that is already done lapses (thesis 7.4.2 assigns task 13 in
        the first step this way).
    prepare : callable, optional
        ``prepare(instance, step)`` returns the instance to plan at a step
        (a hook for scripted changes between steps).
    start : {"previous", "greedy", "none"}
        MIP start of each step: the part of the previous plan that was not
        executed (with ``commit``), a greedy plan, or none.
    sink_missed : bool
        Plan each step with the soft deadlines nobody can still meet dropped
        (:func:`sink_missed_deadlines`); the mission's figures are unchanged.
    """
    if commit is not None and commit < 1:
        raise ValueError(f"commit must be >= 1, got {commit}")
    if start not in ("previous", "greedy", "none"):
        raise ValueError(f"start must be 'previous', 'greedy' or 'none', got {start!r}")
    planner = planner or MethodPlanner()
    p = instance.horizon if horizon is None else horizon
    log = commands if isinstance(commands, CommandLog) else CommandLog(tuple(commands or ()))
    edited = log.apply_edits(instance)
    instance = edited.instance
    allocation = CommandLog(log.allocation_commands)
    done_all: list[str] = list(edited.deleted)  # commands about deleted tasks lapse like done ones
    current = instance
    executed_all: dict[str, list[str]] = {r.id: [] for r in instance.robots}
    steps: list[MissionStep] = []
    travel = calc = 0.0
    status = "complete"
    while current.m and len(steps) < max_steps:
        to_plan = prepare(current, len(steps)) if prepare else current
        if sink_missed:
            to_plan = sink_missed_deadlines(to_plan)
        hint = None
        if start == "greedy":
            hint = greedy_plan(to_plan, p)
        elif start == "previous" and steps and commit:
            prev = steps[-1]
            hint = {r: ts[len(prev.executed.get(r, ())) :] for r, ts in prev.plan.routes.items()}
        plan = planner.solve(to_plan, p, commands=allocation, done=done_all, start=hint)
        calc += plan.build_seconds + plan.solve_seconds
        if not plan.status.has_plan:
            steps.append(MissionStep(len(steps), current.t_now, plan, {}, 0.0, current.t_now))
            status = plan.status.value
            break
        executed = {r: ts[:commit] if commit else ts for r, ts in plan.routes.items()}
        ev = evaluate(current, executed, p)
        done = [t for ts in executed.values() for t in ts]
        if not done:
            steps.append(MissionStep(len(steps), current.t_now, plan, executed, 0.0, current.t_now))
            status = "stalled"
            break
        t_end = max(ev.completion_times.values())
        steps.append(MissionStep(len(steps), current.t_now, plan, executed, ev.travel_cost, t_end))
        travel += ev.travel_cost
        for r, ts in executed.items():
            executed_all[r].extend(ts)
        done_all.extend(done)
        positions = {r: ts[-1] for r, ts in executed.items() if ts}
        current = current.advance(done, positions, t_end)
    if current.m and status == "complete":
        status = "stalled"
    return MissionResult(
        steps=tuple(steps),
        routes={r: tuple(ts) for r, ts in executed_all.items()},
        mission_time=current.t_now,
        travel_cost=travel,
        calc_seconds=calc,
        remaining=tuple(t.id for t in current.tasks),
        status=status,
        horizon=p,
        commit=commit,
    )
