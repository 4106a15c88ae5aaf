"""Exhaustive search over every plan of a small instance: the exact reference.

This is deliberately independent of the MILP code: it never imports
``formulations``.  Every candidate plan (disjoint ordered routes, each robot a
sequence of distinct tasks of length at most the horizon, tasks possibly left
out) is scored with :func:`tasking.plan.evaluate`, the library's definition of
the objective; plans with violations (impossible moves, missed hard deadlines)
are infeasible and skipped.

Two search modes:

- *separable*: when no unscheduled task can be charged an estimated lateness
  (no finite ``t_max``, or ``alpha_late == 0``), the objective is a sum of one
  term per robot.  Every robot's routes are enumerated and scored once, the
  best route per (robot, set of tasks) is kept, and a DP over task bitmasks
  combines the robots: ``best[r][U]`` is the best objective of robots
  ``0..r`` using exactly the task set ``U``.
- *coupled*: otherwise the estimate of an unscheduled task depends on where
  every robot's route ends, so every combination of per-robot feasible routes
  is scored as a whole.  Keep such instances small (``m <= 5``).

With constraint objects (:func:`brute_force` ``constraints=``, or
:func:`reference` with commands) the search is always coupled: a plan is
feasible when :func:`tasking.plan.evaluate` (with the constraints'
precedences) finds no violation and every hard constraint's ``check`` is
empty, and its value is the objective plus ``penalty * violation`` of every
soft constraint.  Hard precedences that make a cycle are infeasible.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from tasking.commands.application import prepare
from tasking.instance import Instance
from tasking.plan import evaluate

__all__ = ["Reference", "brute_force", "brute_force_routes", "feasible_routes", "is_separable", "reference"]

Routes = dict[str, tuple[str, ...]]


def is_separable(instance: Instance) -> bool:
    """True when the objective is a sum of independent per-robot terms."""
    return instance.alpha_late == 0 or all(math.isinf(t.t_max) for t in instance.tasks)


def feasible_routes(
    instance: Instance, robot_id: str, horizon: int
) -> Iterator[tuple[tuple[str, ...], float]]:
    """Yield ``(route, objective of that robot alone)`` for every feasible route.

    Routes are grown task by task; a prefix with a violation is not extended
    (an impossible move or a missed hard deadline stays in every extension).
    The empty route comes first.
    """
    ids = [t.id for t in instance.tasks]

    def grow(prefix: tuple[str, ...]) -> Iterator[tuple[tuple[str, ...], float]]:
        ev = evaluate(instance, {robot_id: prefix}, horizon)
        if ev.violations:
            return
        yield prefix, ev.objective
        if len(prefix) == horizon:
            return
        for tid in ids:
            if tid not in prefix:
                yield from grow((*prefix, tid))

    yield from grow(())


def _mask(instance: Instance, route: tuple[str, ...]) -> int:
    out = 0
    for tid in route:
        out |= 1 << instance.task_index(tid)
    return out


def _separable(instance: Instance, horizon: int) -> tuple[float, Routes]:
    robots = [r.id for r in instance.robots]
    # Best route of each robot for each exact set of tasks; cache keyed by (robot, route).
    cache: dict[tuple[str, tuple[str, ...]], float] = {}
    per_set: list[dict[int, tuple[float, tuple[str, ...]]]] = []
    for rid in robots:
        table: dict[int, tuple[float, tuple[str, ...]]] = {}
        for route, obj in feasible_routes(instance, rid, horizon):
            cache[(rid, route)] = obj
            key = _mask(instance, route)
            if key not in table or obj < table[key][0]:
                table[key] = (obj, route)
        per_set.append(table)
    # best[U] over robots seen so far: (objective, routes of those robots), U = exact used set.
    best: dict[int, tuple[float, tuple[tuple[str, ...], ...]]] = {0: (0.0, ())}
    for table in per_set:
        nxt: dict[int, tuple[float, tuple[tuple[str, ...], ...]]] = {}
        for used, (acc, chosen) in best.items():
            for s, (obj, route) in table.items():
                if used & s:
                    continue
                u = used | s
                val = acc + obj
                if u not in nxt or val < nxt[u][0]:
                    nxt[u] = (val, (*chosen, route))
        best = nxt
    value, chosen = min(best.values(), key=lambda vc: vc[0])
    routes = dict(zip(robots, chosen, strict=True))
    # Sanity: the combined plan scores the same as the sum of its parts.
    check = evaluate(instance, routes, horizon)
    assert not check.violations, check.violations
    assert math.isclose(check.objective, value, rel_tol=1e-9, abs_tol=1e-9), (
        check.objective,
        value,
    )
    return value, routes


def _coupled(instance: Instance, horizon: int) -> tuple[float, Routes]:
    robots = [r.id for r in instance.robots]
    options = [
        [(route, _mask(instance, route)) for route, _ in feasible_routes(instance, rid, horizon)]
        for rid in robots
    ]
    best_value = math.inf
    best_routes: Routes = {rid: () for rid in robots}
    chosen: list[tuple[str, ...]] = []

    def search(r: int, used: int) -> None:
        nonlocal best_value, best_routes
        if r == len(robots):
            routes = dict(zip(robots, chosen, strict=True))
            ev = evaluate(instance, routes, horizon)
            if not ev.violations and ev.objective < best_value:
                best_value, best_routes = ev.objective, routes
            return
        for route, mask in options[r]:
            if used & mask:
                continue
            chosen.append(route)
            search(r + 1, used | mask)
            chosen.pop()

    search(0, 0)
    return best_value, best_routes


def _constrained(instance: Instance, horizon: int, constraints: Sequence[Any]) -> tuple[float, Routes]:
    from tasking.constraints import precedence_cycle

    empty: Routes = {r.id: () for r in instance.robots}
    if precedence_cycle(list(constraints), instance):
        return math.inf, empty
    robots = [r.id for r in instance.robots]
    prec = [pr for c in constraints for pr in c.schedule_precedences(instance)]
    hard = [c for c in constraints if c.hard]
    soft = [c for c in constraints if not c.hard]
    options = [
        [(route, _mask(instance, route)) for route, _ in feasible_routes(instance, rid, horizon)]
        for rid in robots
    ]
    best_value = math.inf
    best_routes: Routes = empty
    chosen: list[tuple[str, ...]] = []

    def search(r: int, used: int) -> None:
        nonlocal best_value, best_routes
        if r == len(robots):
            routes = dict(zip(robots, chosen, strict=True))
            ev = evaluate(instance, routes, horizon, precedences=prec)
            if ev.violations or any(c.check(instance, routes, ev) for c in hard):
                return
            value = ev.objective + sum(c.penalty * c.violation(instance, routes, ev) for c in soft)
            if value < best_value - 1e-9:
                best_value, best_routes = value, routes
            return
        for route, mask in options[r]:
            if used & mask:
                continue
            chosen.append(route)
            search(r + 1, used | mask)
            chosen.pop()

    search(0, 0)
    return best_value, best_routes


def brute_force(
    instance: Instance, horizon: int | None = None, constraints: Sequence[Any] = ()
) -> tuple[float, Routes]:
    """Return ``(best value, best routes)`` over every feasible plan.

    Parameters
    ----------
    instance : Instance
        The problem (for commands, the prepared instance:
        :meth:`tasking.planning.milp.Planner.prepare`).
    horizon : int, optional
        Most tasks per robot; default ``instance.horizon``.
    constraints : sequence of constraint objects, optional
        Objects of the constraint protocol (``label``, ``hard``, ``penalty``,
        ``check``, ``violation``, ``schedule_precedences``), e.g.
        :attr:`tasking.commands.recency.Directives.all_constraints`.

    Returns
    -------
    tuple
        The optimal value (the objective as :func:`tasking.plan.evaluate`
        computes it, plus the soft constraints' penalties) and one optimal
        plan, robot id -> tuple of task ids (every robot present).  Without
        hard constraints the empty plan is feasible, so a value always
        exists; with them the value is ``inf`` when no plan meets them.
    """
    p = instance.horizon if horizon is None else horizon
    if constraints:
        return _constrained(instance, p, constraints)
    if is_separable(instance):
        return _separable(instance, p)
    return _coupled(instance, p)


@dataclass(frozen=True)
class Reference:
    """The exact reference for an instance and a command set.

    Attributes
    ----------
    feasible : bool
        Some plan meets every hard command.
    value : float
        Best objective plus soft penalties (``inf`` when infeasible).
    routes : dict
        One best plan.
    prepared : Instance
        The prepared instance the plans are evaluated on.
    constraints : tuple
        Every constraint in force (the thesis's commands resolved, and the
        constraint objects).
    precedences : tuple
        The completion-time couplings of the schedule.
    """

    feasible: bool
    value: float
    routes: Routes
    prepared: Instance
    constraints: tuple[Any, ...]
    precedences: tuple[tuple[str, str, float], ...]

    def penalty(self, routes: Routes) -> float:
        """Soft penalties of ``routes`` (what a plan's ``objective`` leaves out)."""
        ev = evaluate(self.prepared, routes, None, precedences=self.precedences)
        return float(
            sum(c.penalty * c.violation(self.prepared, routes, ev) for c in self.constraints if not c.hard)
        )

    def feasible_with(self, labels: Collection[str], horizon: int | None = None) -> bool:
        """Whether the hard constraints labelled ``labels`` (and every soft one) can hold together."""
        keep = [c for c in self.constraints if c.label in labels or not c.hard]
        return math.isfinite(brute_force(self.prepared, horizon, keep)[0]) if keep else True


def reference(
    instance: Instance, horizon: int | None = None, commands: Sequence[Any] = (), done: Collection[str] = ()
) -> Reference:
    """Brute-force ``instance`` under ``commands`` exactly as the planners see them.

    The commands are prepared as :meth:`tasking.planning.milp.Planner.prepare`
    does (mission edits, recency, soft cost factors), then every plan of the
    prepared instance is searched (:func:`brute_force`).
    """
    prep = prepare(instance, list(commands), done)
    cons = prep.directives.all_constraints
    prec = prep.directives.precedences(prep.instance)
    p = prep.instance.horizon if horizon is None else horizon
    value, routes = brute_force(prep.instance, p, cons) if cons else brute_force(prep.instance, p)
    return Reference(math.isfinite(value), value, routes, prep.instance, cons, prec)


def brute_force_routes(instance: Instance, horizon: int | None = None) -> Routes:
    """One optimal plan's routes (see :func:`brute_force`)."""
    return brute_force(instance, horizon)[1]
