"""Plans, their evaluation from routes alone, and the independent validator.

Schedule semantics (the library's objective; the exact formulation optimises
exactly this, the brute-force search in the tests enumerates it):

- Robot ``i`` starts in configuration 0 at ``t_now``.  Along its route
  ``j_1, j_2, ...`` the *arrival* at ``j_k`` is the completion of ``j_{k-1}``
  (or ``t_now``) plus ``E^i[j_{k-1}, j_k]``; the move costs ``K^i[j_{k-1}, j_k]``.
- A task cannot complete before ``t_min``: completion ``= max(arrival, t_min)``
  and the whole wait ``completion - arrival`` is idle time.
- Lateness is ``max(0, completion - t_max)``.  With ``hard_deadline`` a
  positive lateness is a violation.
- An unscheduled task with a finite ``t_max`` is charged the lateness it would
  have if appended to the cheapest-in-time robot's route: ``min_i`` over robots
  that can reach it of (end of the robot's route, or ``t_now`` if empty) +
  ``E^i[last, j]``.  This is the corrected form of (5.18)-(5.24).
- objective = travel cost + alpha_idle * sum(idle)
  + alpha_late * (sum(lateness) + sum(estimated lateness)) - revenue of the
  scheduled tasks.
- Precedences ``(before, after, lag)`` (supervisor ``precede`` commands):
  when both tasks are scheduled, ``after`` completes no earlier than
  ``lag`` after ``before`` completes; the robot doing ``after`` waits (the
  wait is idle time and delays its later tasks).  Completion times are the
  least fixed point of ``completion = max(arrival, t_min, release)``, found
  by repeated passes over the robots; if it does not settle after as many
  passes as there are scheduled tasks, the waits are cyclic (a violation).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tasking.instance import Instance

__all__ = [
    "Evaluation",
    "ModelStats",
    "Plan",
    "Precedence",
    "Status",
    "evaluate",
    "plan_from_routes",
    "relative_gap",
    "validate",
]

_TOL = 1e-6

Precedence = tuple[str, str, float]
"""``(before, after, lag)``: task ids and the least time from one completion to the other."""


OPTIMAL_GAP = 1e-6
"""Largest :func:`relative_gap` a plan reported as ``optimal`` may have (else it is ``feasible``)."""


def relative_gap(objective: float, bound: float) -> float:
    """``|objective - bound| / max(1, |objective|)`` (``nan`` if either is unknown)."""
    if not (math.isfinite(objective) and math.isfinite(bound)):
        return math.nan
    return abs(objective - bound) / max(1.0, abs(objective))


class Status(enum.Enum):
    """Outcome of a solve, shared by every backend."""

    OPTIMAL = "optimal"
    FEASIBLE = "feasible"  # a plan, stopped at a limit before proving optimality
    INFEASIBLE = "infeasible"
    UNBOUNDED = "unbounded"
    NO_SOLUTION = "no_solution"  # stopped at a limit with no plan
    STOPPED = "stopped"  # stopped by the user (incumbent callback) with a feasible plan
    ERROR = "error"

    @property
    def has_plan(self) -> bool:
        """True when the result carries a feasible plan."""
        return self in (Status.OPTIMAL, Status.FEASIBLE, Status.STOPPED)


@dataclass(frozen=True)
class ModelStats:
    """Size of the model handed to the solver, before and after presolve."""

    rows: int
    cols: int
    nnz: int
    presolved_rows: int | None = None
    presolved_cols: int | None = None
    presolved_nnz: int | None = None


@dataclass(frozen=True)
class Evaluation:
    """Every figure of a set of routes, recomputed from the instance."""

    routes: Mapping[str, tuple[str, ...]]
    arrival: Mapping[str, float]
    completion_times: Mapping[str, float]
    idle: Mapping[str, float]
    lateness: Mapping[str, float]
    estimated_lateness: Mapping[str, float]
    travel_cost: float
    revenue: float
    objective: float
    violations: tuple[str, ...]

    @property
    def makespan(self) -> float:
        """Latest completion time (``nan`` when nothing is scheduled)."""
        return max(self.completion_times.values(), default=math.nan)


def evaluate(
    instance: Instance,
    routes: Mapping[str, Sequence[str]],
    horizon: int | None = None,
    *,
    precedences: Sequence[Precedence] = (),
) -> Evaluation:
    """Compute all figures of ``routes`` and list what is wrong with them.

    Parameters
    ----------
    instance : Instance
        The problem the routes are for.
    routes : mapping robot id -> sequence of task ids
        Execution order per robot; robots may be missing (empty route).
    horizon : int, optional
        Most tasks per robot; default ``instance.horizon``.
    precedences : sequence of (before, after, lag)
        Completion-time couplings across schedules (module docstring); a
        pair whose tasks are not both scheduled imposes no wait.
    """
    p = instance.horizon if horizon is None else horizon
    violations: list[str] = []
    K, E = instance.costs, instance.times
    travel = 0.0
    seen: dict[str, str] = {}
    clean: dict[str, tuple[str, ...]] = {}
    # the routes in indices: (robot id, robot index, [(task id, task index, cost, time)])
    legs: list[tuple[str, int, list[tuple[str, int, float, float]]]] = []
    for rid, route in routes.items():
        try:
            i = instance.robot_index(rid)
        except KeyError:
            violations.append(f"unknown robot {rid!r}")
            continue
        route = tuple(route)
        clean[rid] = route
        if len(route) > p:
            violations.append(f"robot {rid} has {len(route)} tasks, more than the horizon p = {p}")
        row = 0
        steps: list[tuple[str, int, float, float]] = []
        for tid in route:
            try:
                j = instance.task_index(tid)
            except KeyError:
                violations.append(f"robot {rid}: unknown task {tid!r}")
                continue
            if tid in seen:
                violations.append(f"task {tid} is scheduled twice (robots {seen[tid]} and {rid})")
                continue
            seen[tid] = rid
            k, e = K[i, row, j], E[i, row, j]
            where = "its start" if row == 0 else f"task {instance.tasks[row - 1].id}"
            if not (math.isfinite(k) and math.isfinite(e)):
                violations.append(f"robot {rid} cannot move from {where} to task {tid}")
                k = e = 0.0
            travel += float(k)
            steps.append((tid, j, float(k), float(e)))
            row = j + 1
        legs.append((rid, i, steps))
    waits = [(a, b, float(lag)) for a, b, lag in precedences if a in seen and b in seen]
    release: dict[str, float] = {}

    def schedule() -> tuple[dict[str, float], dict[str, float], dict[int, tuple[int, float]]]:
        arr: dict[str, float] = {}
        done: dict[str, float] = {}
        end: dict[int, tuple[int, float]] = {}
        for _rid, i, steps in legs:
            row, t = 0, instance.t_now
            for tid, j, _k, e in steps:
                a = t + e
                arr[tid] = a
                t = max(a, instance.tasks[j].t_min, release.get(tid, -math.inf))
                done[tid] = t
                row = j + 1
            end[i] = (row, t)
        return arr, done, end

    arrival, completion, ends = schedule()
    for _ in range(len(seen) + 1 if waits else 0):
        new: dict[str, float] = {}
        for a, b, lag in waits:
            new[b] = max(new.get(b, -math.inf), completion[a] + lag)
        if all(v <= release.get(b, -math.inf) for b, v in new.items()):
            break
        release = new
        arrival, completion, ends = schedule()
    else:
        if waits:
            late_pairs = [f"{a}->{b}" for a, b, lag in waits if completion[b] < completion[a] + lag - _TOL]
            violations.append("cyclic waits: " + ", ".join(late_pairs or [f"{a}->{b}" for a, b, _ in waits]))
    idle: dict[str, float] = {}
    late: dict[str, float] = {}
    for _rid, _i, steps in legs:
        for tid, j, _k, _e in steps:
            task = instance.tasks[j]
            done = completion[tid]
            idle[tid] = done - arrival[tid]
            late[tid] = max(0.0, done - task.t_max)
            if task.hard_deadline and late[tid] > _TOL:
                violations.append(
                    f"task {tid} misses its hard deadline {task.t_max:g} (completes at {done:g})"
                )
    est: dict[str, float] = {}
    for j, task in enumerate(instance.tasks):
        if task.id in seen or math.isinf(task.t_max):
            continue
        rows = np.array([ends.get(i, (0, instance.t_now))[0] for i in range(instance.n)])
        starts = np.array([ends.get(i, (0, instance.t_now))[1] for i in range(instance.n)])
        ok = np.isfinite(E[np.arange(instance.n), rows, j]) & np.isfinite(K[np.arange(instance.n), rows, j])
        if ok.any():
            soonest = float(np.min((starts + E[np.arange(instance.n), rows, j])[ok]))
            est[task.id] = max(0.0, soonest - task.t_max)
    revenue = float(sum(instance.tasks[instance.task_index(t)].revenue for t in seen))
    objective = (
        travel
        + instance.alpha_idle * sum(idle.values())
        + instance.alpha_late * (sum(late.values()) + sum(est.values()))
        - revenue
    )
    return Evaluation(
        routes=clean,
        arrival=arrival,
        completion_times=completion,
        idle=idle,
        lateness=late,
        estimated_lateness=est,
        travel_cost=travel,
        revenue=revenue,
        objective=objective,
        violations=tuple(violations),
    )


@dataclass(frozen=True)
class Plan:
    """The result of planning one horizon.

    Attributes
    ----------
    status : Status
        Solver outcome.
    routes : mapping robot id -> tuple of task ids
        Execution order per robot (every robot present, possibly empty).
    completion_times, idle, lateness : mapping task id -> float
        Per scheduled task, recomputed from the routes.
    travel_cost, revenue : float
        Sum of move costs and of collected revenue.
    objective : float
        Objective the solver reported for the plan (``nan`` without a plan).
    bound : float
        Best proven lower bound (``nan`` if unknown).
    gap : float
        Relative gap ``|objective - bound| / max(1, |objective|)``.
    horizon : int
        Planning horizon p used.
    formulation, backend : str
        What built and what solved the model.
    model : ModelStats
        Model size before and after presolve.
    build_seconds, solve_seconds : float
        Time to build the model and to solve it.
    explanation : tuple of str
        Why no plan exists, when infeasible: the conflicting supervisor
        commands, or the rows of the infeasible subsystem.
    message : str
        Solver's own status text.
    refused : tuple of str
        Commands refused by the ``reject`` policy, with what they conflict with.
    violated : tuple of (str, float)
        Commands violated under the ``slack`` policy, with the total violation.
    lapsed : tuple of str
        Commands that no longer apply (overridden, or about done tasks).
    precedences : tuple of (before, after, lag)
        The completion-time couplings the plan was scheduled with (supervisor
        ``precede`` commands); :func:`validate` recomputes with them.
    method, reason : str
        The planning method that produced the plan (:mod:`tasking.planning`,
        e.g. ``circuit/cpsat``) and why it was chosen; empty when a method's
        function was called directly.
    """

    status: Status
    routes: Mapping[str, tuple[str, ...]]
    completion_times: Mapping[str, float] = field(default_factory=dict)
    idle: Mapping[str, float] = field(default_factory=dict)
    lateness: Mapping[str, float] = field(default_factory=dict)
    estimated_lateness: Mapping[str, float] = field(default_factory=dict)
    travel_cost: float = 0.0
    revenue: float = 0.0
    objective: float = math.nan
    bound: float = math.nan
    gap: float = math.nan
    horizon: int = 1
    formulation: str = ""
    backend: str = ""
    model: ModelStats | None = None
    build_seconds: float = 0.0
    solve_seconds: float = 0.0
    explanation: tuple[str, ...] = ()
    message: str = ""
    refused: tuple[str, ...] = ()
    violated: tuple[tuple[str, float], ...] = ()
    lapsed: tuple[str, ...] = ()
    precedences: tuple[Precedence, ...] = ()
    method: str = ""
    reason: str = ""

    def __post_init__(self) -> None:
        # a proof of optimality leaves no gap: figures that disagree (a solver's tolerance, an
        # objective beyond its precision) make the plan feasible, never optimal with a gap
        if self.status is Status.OPTIMAL and self.gap > OPTIMAL_GAP:
            object.__setattr__(self, "status", Status.FEASIBLE)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready dictionary (``inf``/``nan`` become ``None``)."""

        def num(v: float) -> float | None:
            return None if not math.isfinite(v) else float(v)

        model = self.model
        return {
            "status": self.status.value,
            "objective": num(self.objective),
            "bound": num(self.bound),
            "gap": num(self.gap),
            "routes": {r: list(ts) for r, ts in self.routes.items()},
            "completion_times": {t: num(v) for t, v in self.completion_times.items()},
            "idle": {t: num(v) for t, v in self.idle.items()},
            "lateness": {t: num(v) for t, v in self.lateness.items()},
            "travel_cost": num(self.travel_cost),
            "revenue": num(self.revenue),
            "horizon": self.horizon,
            "formulation": self.formulation,
            "backend": self.backend,
            "model": None
            if model is None
            else {
                "rows": model.rows,
                "cols": model.cols,
                "nnz": model.nnz,
                "presolved_rows": model.presolved_rows,
                "presolved_cols": model.presolved_cols,
                "presolved_nnz": model.presolved_nnz,
            },
            "build_seconds": self.build_seconds,
            "solve_seconds": self.solve_seconds,
            "explanation": list(self.explanation),
            "refused": list(self.refused),
            "violated": [{"command": c, "amount": v} for c, v in self.violated],
            "lapsed": list(self.lapsed),
            "message": self.message,
            "method": self.method,
            "reason": self.reason,
        }


def validate(
    instance: Instance,
    plan: Plan,
    *,
    rel_tol: float = 1e-6,
    abs_tol: float = 1e-5,
    constraints: Sequence[Any] = (),
) -> list[str]:
    """Check a plan against the instance, recomputing every figure from its routes.

    Parameters
    ----------
    instance : Instance
        The instance the plan was made for (for a planner's result, its
        prepared instance: :func:`tasking.commands.application.prepare`).
    plan : Plan
        The plan; its ``precedences`` shape the recomputed schedule.
    rel_tol, abs_tol : float
        Tolerance of the figure comparisons.
    constraints : sequence of constraint objects, optional
        Hard constraints to check as well (anything with ``hard``, ``label``
        and ``check(instance, routes, evaluation)``, e.g.
        :meth:`tasking.commands.recency.Directives.constraints`).

    Returns
    -------
    list of str
        Every violation found; empty when the plan is valid.  Checks: unknown
        ids, a task scheduled twice, more than p tasks on a robot, impossible
        moves, missed hard deadlines, cyclic waits, every hard constraint
        given, and any reported figure (completion times, idle, lateness,
        travel cost, revenue, objective) that does not match the
        recomputation (within ``rel_tol`` relative plus ``abs_tol`` absolute).

    Examples
    --------
    >>> from tasking import load_instance, solve
    >>> inst = load_instance("instances/tiny_line.json")
    >>> plan = solve(inst, method="greedy")
    >>> validate(inst, plan)
    []
    """
    if not plan.status.has_plan:
        return [] if not any(plan.routes.values()) else [f"status {plan.status.value} but routes given"]
    ev = evaluate(instance, plan.routes, plan.horizon, precedences=plan.precedences)
    out = list(ev.violations)
    for c in constraints:
        if c.hard:
            out.extend(c.check(instance, ev.routes, ev))

    def close(a: float, b: float) -> bool:
        # abs_tol absorbs the solver's feasibility tolerance (~1e-6 per row) times penalty factors
        return abs(a - b) <= rel_tol * max(1.0, abs(a), abs(b)) + abs_tol

    for name, reported, actual in (
        ("completion time", plan.completion_times, ev.completion_times),
        ("idle time", plan.idle, ev.idle),
        ("lateness", plan.lateness, ev.lateness),
    ):
        for tid in sorted(set(reported) | set(actual)):
            a, b = reported.get(tid), actual.get(tid)
            if a is None or b is None or not close(a, b):
                out.append(f"{name} of task {tid}: reported {a}, recomputed {b}")
    for name, a, b in (
        ("travel cost", plan.travel_cost, ev.travel_cost),
        ("revenue", plan.revenue, ev.revenue),
        ("objective", plan.objective, ev.objective),
    ):
        if not close(a, b):
            out.append(f"{name}: reported {a:.6g}, recomputed {b:.6g}")
    return out


def plan_from_routes(
    instance: Instance,
    routes: Mapping[str, Sequence[str]],
    horizon: int | None = None,
    *,
    status: Status = Status.FEASIBLE,
    backend: str = "",
    formulation: str = "",
    solve_seconds: float = 0.0,
    bound: float = math.nan,
    message: str = "",
    precedences: Sequence[Precedence] = (),
) -> Plan:
    """A :class:`Plan` whose figures are all recomputed from ``routes``.

    For planners that produce routes rather than a model solution
    (heuristics, peer solvers): the objective is the library's, so their
    plans compare one to one with the MILP's.  Robots missing from
    ``routes`` get an empty route; the routes are not checked here (pass
    the result to :func:`validate`).

    Parameters
    ----------
    instance : Instance
        The problem.
    routes : mapping robot id -> sequence of task ids
        Execution order per robot.
    horizon : int, optional
        Most tasks per robot; default ``instance.horizon``.
    status, backend, formulation, solve_seconds, bound, message
        Reported as given; the gap is :func:`relative_gap` of the objective and ``bound``.
    precedences : sequence of (before, after, lag)
        Completion-time couplings (supervisor ``precede`` commands) the
        schedule waits for; kept in the plan for :func:`validate`.
    """
    p = instance.horizon if horizon is None else horizon
    full = {r.id: tuple(routes.get(r.id, ())) for r in instance.robots}
    prec = tuple((str(a), str(b), float(lag)) for a, b, lag in precedences)
    ev = evaluate(instance, full, p, precedences=prec)
    return Plan(
        status=status,
        routes=full,
        completion_times=ev.completion_times,
        idle=ev.idle,
        lateness=ev.lateness,
        estimated_lateness=ev.estimated_lateness,
        travel_cost=ev.travel_cost,
        revenue=ev.revenue,
        objective=ev.objective,
        bound=bound,
        gap=relative_gap(ev.objective, bound),
        horizon=p,
        formulation=formulation,
        backend=backend,
        solve_seconds=solve_seconds,
        message=message,
        precedences=prec,
    )
