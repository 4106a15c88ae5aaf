"""The built-in constraint kinds beyond the thesis: precede, same robot, different robots, route limit.

Each has a hard form and a soft form (``hard=False``) that costs
``penalty`` per unit of violation:

============================  ====================================================  ===============
kind                          unit of violation (soft)                              default penalty
============================  ====================================================  ===============
``precede``                   ``after`` planned without ``before`` (1 per plan)     100
``same_robot``                a scheduled task of the set off the robot that        50
                              holds most of them
``different_robots``          a robot's second, third ... task of the set           50
``route_limit``               one unit of travel cost over ``max_cost`` and one     10
                              time unit of the route's end over ``max_time``, per
                              robot
============================  ====================================================  ===============

The ordering and lag of a precedence are part of the schedule in both forms
(the robot doing ``after`` waits whenever both tasks are planned); only
planning ``after`` without ``before`` is softened.  Route limits are
measured on the instance as planned (soft cost factors included, as
``Plan.travel_cost`` is).

One task per robot (:func:`tasking.allocation.modifiers.instant_pipeline`): different
robots always hold; same robot lets at most one task of the set be
assigned; a route limit makes the pairs whose cost (or completion) exceeds
it impossible; a precedence makes ``after`` impossible while ``before`` is
not done (assigning both at once cannot keep the order).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from tasking.commands import CommandError
from tasking.constraints.base import Constraint

if TYPE_CHECKING:
    from formulations.requirements import Requirement
    from tasking.instance import Instance
    from tasking.plan import Evaluation, Precedence

__all__ = ["KINDS", "DifferentRobots", "Precede", "RouteLimit", "SameRobot"]

Routes = Mapping[str, Sequence[str]]
_TOL = 1e-6


def _task_set(value: Any, name: str = "tasks") -> tuple[str, ...]:
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise CommandError(name, f"must be a list of task ids, got {value!r}")
    out = tuple(value)
    for k, v in enumerate(out):
        if not isinstance(v, str) or not v:
            raise CommandError(f"{name}[{k}]", f"must be a non-empty string, got {v!r}")
    if len(out) < 2:
        raise CommandError(name, "needs at least 2 tasks")
    if len(set(out)) != len(out):
        raise CommandError(name, "names a task twice")
    return out


def _number(value: Any, name: str, kind: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise CommandError(name, f"must be a finite number, got {value!r}")
    v = float(value)
    if v < 0 or (positive and v == 0):
        raise CommandError(name, f"must be {'> 0' if positive else '>= 0'}, got {v:g}")
    from tasking.ranges import check_number

    check_number(v, kind, name, CommandError)  # the documented range (README)
    return v


def _where(routes: Routes) -> dict[str, str]:
    return {t: r for r, ts in routes.items() for t in ts}


def _live(instance: Instance, tasks: Sequence[str]) -> list[str]:
    ids = {t.id for t in instance.tasks}
    return [t for t in tasks if t in ids]


@dataclass(frozen=True)
class Precede(Constraint):
    """``before`` precedes ``after``, by at least ``lag``.

    If ``after`` is planned, so is ``before``, and ``after`` completes at
    least ``lag`` after ``before`` completes (the waiting robot idles).

    Lapses when either task is done.  Orderings that make a cycle are
    infeasible (a conflict of the commands on the cycle).
    """

    kind: ClassVar[str] = "precede"
    default_penalty: ClassVar[float] = 100.0
    before: str = ""
    after: str = ""
    lag: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("before", "after"):
            v = getattr(self, name)
            if not isinstance(v, str) or not v:
                raise CommandError(name, f"must be a task id, got {v!r}")
        if self.before == self.after:
            raise CommandError("after", "must differ from before")
        object.__setattr__(self, "lag", _number(self.lag, "lag", "time"))

    def describe(self) -> str:
        lag = f" by at least {self.lag:g}" if self.lag else ""
        return f"{self.before} before {self.after}{lag}" + ("" if self.hard else " (soft)")

    def task_ids(self) -> tuple[str, ...]:
        return (self.before, self.after)

    def check(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> list[str]:
        on = _where(routes)
        if self.after not in on:
            return []
        if self.before not in on:
            return [f"'{self.label}' does not hold: {self.after} is planned without {self.before}"]
        ta, tb = evaluation.completion_times[self.before], evaluation.completion_times[self.after]
        if tb < ta + self.lag - _TOL:
            return [
                f"'{self.label}' does not hold: {self.after} completes at {tb:g}, {self.before} at {ta:g}"
            ]
        return []

    def violation(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> float:
        on = _where(routes)
        return 1.0 if self.after in on and self.before not in on else 0.0

    def requirements(self, instance: Instance) -> Sequence[Requirement]:
        from formulations.requirements import PrecedeReq

        return [
            PrecedeReq(
                label=self.label,
                before=instance.task_index(self.before),
                after=instance.task_index(self.after),
                lag=self.lag,
                slack=self.slack,
            )
        ]

    def schedule_precedences(self, instance: Instance) -> tuple[Precedence, ...]:
        return ((self.before, self.after, self.lag),)

    def instant(self, instance: Instance, costs: Any) -> Any:
        # one task per robot, now: `after` must wait for `before`, which is not done yet
        out = np.zeros((instance.n, instance.m))
        out[:, instance.task_index(self.after)] = math.inf if self.hard else self.penalty
        return out


@dataclass(frozen=True)
class _TaskSet(Constraint):
    """A constraint over a set of at least two tasks (done ones drop out; it lapses below two)."""

    tasks: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "tasks", _task_set(self.tasks))

    def task_ids(self) -> tuple[str, ...]:
        return self.tasks

    def lapse(self, instance: Instance, done: Collection[str]) -> str | None:
        live = _live(instance, self.tasks)
        for t in self.tasks:
            if t not in live and t not in done:
                raise CommandError(f"'{self.label}'", f"unknown task {t!r}")
        return f"{self.label}: fewer than two of its tasks remain" if len(live) < 2 else None

    def _live_indices(self, instance: Instance) -> tuple[int, ...]:
        return tuple(instance.task_index(t) for t in _live(instance, self.tasks))


@dataclass(frozen=True)
class SameRobot(_TaskSet):
    """The scheduled tasks of ``tasks`` are all on one robot.

    Done tasks are dropped from the set; it lapses when fewer than two remain.
    """

    kind: ClassVar[str] = "same_robot"
    default_penalty: ClassVar[float] = 50.0

    def describe(self) -> str:
        return f"{', '.join(self.tasks)} on one robot" + ("" if self.hard else " (soft)")

    def _counts(self, routes: Routes) -> list[int]:
        on = _where(routes)
        per: dict[str, int] = {}
        for t in self.tasks:
            if t in on:
                per[on[t]] = per.get(on[t], 0) + 1
        return list(per.values())

    def check(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> list[str]:
        counts = self._counts(routes)
        if len(counts) > 1:
            return [f"'{self.label}' does not hold: its tasks are on {len(counts)} robots"]
        return []

    def violation(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> float:
        counts = self._counts(routes)
        return float(sum(counts) - max(counts, default=0))

    def requirements(self, instance: Instance) -> Sequence[Requirement]:
        from formulations.requirements import SameRobotReq

        live = self._live_indices(instance)
        return [SameRobotReq(label=self.label, tasks=live, slack=self.slack)]

    def route_rules(self, instance: Instance) -> Sequence[Any]:
        from formulations.routes import SameRouteRule

        live = self._live_indices(instance)
        return [SameRouteRule(label=self.label, tasks=live, slack=self.slack)]


@dataclass(frozen=True)
class DifferentRobots(_TaskSet):
    """No robot does two tasks of ``tasks``.

    Done tasks are dropped from the set; it lapses when fewer than two remain.
    """

    kind: ClassVar[str] = "different_robots"
    default_penalty: ClassVar[float] = 50.0

    def describe(self) -> str:
        return f"{', '.join(self.tasks)} on different robots" + ("" if self.hard else " (soft)")

    def _extra(self, routes: Routes) -> dict[str, int]:
        mine = set(self.tasks)
        out = {}
        for r, ts in routes.items():
            c = sum(1 for t in ts if t in mine)
            if c > 1:
                out[r] = c - 1
        return out

    def check(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> list[str]:
        return [
            f"'{self.label}' does not hold: {r} does {c + 1} of its tasks"
            for r, c in self._extra(routes).items()
        ]

    def violation(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> float:
        return float(sum(self._extra(routes).values()))

    def requirements(self, instance: Instance) -> Sequence[Requirement]:
        from formulations.requirements import DifferentRobotsReq

        live = self._live_indices(instance)
        return [DifferentRobotsReq(label=self.label, tasks=live, slack=self.slack)]

    def route_rules(self, instance: Instance) -> Sequence[Any]:
        from formulations.routes import OnePerRouteRule

        live = self._live_indices(instance)
        return [OnePerRouteRule(label=self.label, tasks=live, slack=self.slack)]

    def route_ok(self, instance: Instance, robot: str, route: Sequence[str]) -> bool | None:
        mine = set(self.tasks)
        return sum(1 for t in route if t in mine) <= 1


@dataclass(frozen=True)
class RouteLimit(Constraint):
    """Each robot of ``robots`` (default all) travels at most ``max_cost`` and finishes by ``max_time``.

    At least one limit is required.  ``max_time`` bounds the completion of
    the robot's last task (battery, shift end).
    """

    kind: ClassVar[str] = "route_limit"
    default_penalty: ClassVar[float] = 10.0
    robots: tuple[str, ...] | None = None
    max_cost: float | None = None
    max_time: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.max_cost is None and self.max_time is None:
            raise CommandError("max_cost", "a route limit needs max_cost, max_time or both")
        if self.max_cost is not None:
            object.__setattr__(self, "max_cost", _number(self.max_cost, "max_cost", "route_cost"))
        if self.max_time is not None:
            object.__setattr__(self, "max_time", _number(self.max_time, "max_time", "clock"))
        if self.robots is not None:
            if isinstance(self.robots, str) or not isinstance(self.robots, Sequence) or not self.robots:
                raise CommandError("robots", f"must be a non-empty list of robot ids, got {self.robots!r}")
            for k, r in enumerate(self.robots):
                if not isinstance(r, str) or not r:
                    raise CommandError(f"robots[{k}]", f"must be a non-empty string, got {r!r}")
            object.__setattr__(self, "robots", tuple(self.robots))

    def describe(self) -> str:
        who = ", ".join(self.robots) if self.robots else "every robot"
        parts = []
        if self.max_cost is not None:
            parts.append(f"travel <= {self.max_cost:g}")
        if self.max_time is not None:
            parts.append(f"done by t={self.max_time:g}")
        return f"limit {who}: {' and '.join(parts)}" + ("" if self.hard else " (soft)")

    def robot_ids(self) -> tuple[str, ...]:
        return self.robots or ()

    def _robots(self, instance: Instance) -> list[str]:
        return list(self.robots) if self.robots else [r.id for r in instance.robots]

    def _over(
        self, instance: Instance, robot: str, route: Sequence[str], end: float | None
    ) -> tuple[float, float]:
        i = instance.robot_index(robot)
        cost, row = 0.0, 0
        for t in route:
            j = instance.task_index(t)
            k = float(instance.costs[i, row, j])
            cost += k if math.isfinite(k) else 0.0
            row = j + 1
        over_c = max(0.0, cost - self.max_cost) if self.max_cost is not None else 0.0
        over_t = max(0.0, end - self.max_time) if self.max_time is not None and end is not None else 0.0
        return over_c, over_t

    def _ends(self, routes: Routes, evaluation: Evaluation) -> dict[str, float | None]:
        return {r: (evaluation.completion_times[ts[-1]] if ts else None) for r, ts in routes.items()}

    def check(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> list[str]:
        ends = self._ends(routes, evaluation)
        out = []
        for r in self._robots(instance):
            oc, ot = self._over(instance, r, routes.get(r, ()), ends.get(r))
            if oc > _TOL:
                out.append(f"'{self.label}' does not hold: {r} travels {oc:g} over {self.max_cost:g}")
            if ot > _TOL:
                out.append(f"'{self.label}' does not hold: {r} finishes {ot:g} after t={self.max_time:g}")
        return out

    def violation(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> float:
        ends = self._ends(routes, evaluation)
        return float(
            sum(sum(self._over(instance, r, routes.get(r, ()), ends.get(r))) for r in self._robots(instance))
        )

    def requirements(self, instance: Instance) -> Sequence[Requirement]:
        from formulations.requirements import RouteLimitReq

        robots = tuple(instance.robot_index(r) for r in self._robots(instance))
        return [
            RouteLimitReq(
                label=self.label,
                robots=robots,
                max_cost=self.max_cost,
                max_time=self.max_time,
                slack=self.slack,
            )
        ]

    def route_rules(self, instance: Instance) -> Sequence[Any]:
        from formulations.routes import RouteLimitRule

        robots = tuple(instance.robot_index(r) for r in self._robots(instance))
        return [
            RouteLimitRule(
                label=self.label,
                robots=robots,
                max_cost=self.max_cost,
                max_time=self.max_time,
                slack=self.slack,
            )
        ]

    def route_ok(self, instance: Instance, robot: str, route: Sequence[str]) -> bool | None:
        """A route alone (no waits for other robots) meets the limits."""
        if robot not in self._robots(instance):
            return True
        from tasking.plan import evaluate

        ev = evaluate(instance, {robot: tuple(route)}, max(1, len(route)))
        oc, ot = self._over(instance, robot, route, ev.completion_times[route[-1]] if route else None)
        return oc <= _TOL and ot <= _TOL

    def instant(self, instance: Instance, costs: Any) -> Any:
        over = self.pair_over(instance, np.asarray(costs, dtype=np.float64))
        if self.hard:
            return np.where(over > _TOL, math.inf, 0.0)
        return self.penalty * over

    def pair_over(self, instance: Instance, costs: np.ndarray) -> np.ndarray:
        """``(n, m)`` amount by which a one-task route over each pair breaks the limits (0: within)."""
        out = np.zeros((instance.n, instance.m))
        t_min = np.array([t.t_min for t in instance.tasks], dtype=np.float64)
        for r in self._robots(instance):
            i = instance.robot_index(r)
            with np.errstate(invalid="ignore"):
                if self.max_cost is not None:
                    out[i] += np.where(np.isfinite(costs[i]), np.maximum(0.0, costs[i] - self.max_cost), 0.0)
                if self.max_time is not None:
                    done = np.maximum(instance.t_now + instance.times[i, 0, :], t_min)
                    out[i] += np.where(np.isfinite(done), np.maximum(0.0, done - self.max_time), 0.0)
        return out

    def pair_limits(self, instance: Instance) -> np.ndarray:
        """``(n, m)`` mask of the robot-task pairs a one-task route breaks (the instantaneous meaning)."""
        out = np.zeros((instance.n, instance.m), dtype=bool)
        for r in self._robots(instance):
            i = instance.robot_index(r)
            k = instance.costs[i, 0, :]
            if self.max_cost is not None:
                out[i] |= k > self.max_cost + _TOL
            if self.max_time is not None:
                done = np.maximum(instance.t_now + instance.times[i, 0, :], [t.t_min for t in instance.tasks])
                out[i] |= done > self.max_time + _TOL
        return out


KINDS: dict[str, type[Constraint]] = {c.kind: c for c in (Precede, SameRobot, DifferentRobots, RouteLimit)}
"""Built-in constraint kinds by their command-file name."""
