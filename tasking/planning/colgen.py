"""Exact planning by column generation and route enumeration (:mod:`formulations.routes`).

The strongest exact method here when time windows matter: the
set-partitioning LP over whole routes sees time, the arc models' relaxations
do not.  On the random 3 x 25 ``time_windows`` family it proves optima that
CP-SAT on the circuit model does not reach in 60 s (``bench/results/random_small.md``).

It plans the instance after soft commands (cost factors, deadlines) are
applied.  Hard forbids and interrupts, assignments (robots, first slots,
deadline) and excluded successors become route rules of
:mod:`formulations.routes` (pricing drops the routes that break them, an
assigned task's row must be covered); constraint objects with the
``routes`` form translate themselves (:meth:`Constraint.route_rules`):
same robot (a master row per set, or the home-robot columns when soft),
different robots and route limits (pricing resources, or per-route
penalties when soft).  Precedences (they couple the schedules of different
robots), hard groups and constraint objects without the form are refused
before solving, naming the methods that can.  No plan meeting the hard
rules is reported as ``INFEASIBLE`` (proven by enumerating every route).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

from formulations.requirements import AssignReq, ExcludeReq, ForbidReq, Requirement
from formulations.routes import (
    MAX_TASKS,
    ExcludeRule,
    ForbidRule,
    RequireRule,
    RouteRule,
    route_cost,
    solve_routes,
)
from tasking.commands import Command
from tasking.commands.application import prepare
from tasking.commands.recency import CommandLog, Directives
from tasking.errors import UnsupportedError
from tasking.instance import Instance
from tasking.plan import Plan, Status, plan_from_routes, relative_gap
from tasking.planning.lns import UnsupportedCommandError, lns_plan

__all__ = ["colgen_plan", "route_rules"]

_START_CALLS = 4000  # most clock readings the deterministic starting local search may take
_START_SHARE = 0.2  # most share of the time limit that starting local search may take


class _CallClock:
    """A clock that advances a fixed step per reading, and jumps to the end past a real deadline.

    A seeded local search under it runs a fixed number of iterations, whatever the machine, unless
    it would take longer than ``wall`` seconds on ``real`` (then it stops at its next reading).
    """

    def __init__(
        self, step: float, wall: float = math.inf, real: Callable[[], float] = time.perf_counter
    ) -> None:
        self.step, self.now = step, 0.0
        self.real = real
        self.end = real() + wall if math.isfinite(wall) else math.inf

    def __call__(self) -> float:
        self.now += self.step
        if self.end < math.inf and self.real() > self.end:
            self.now = max(self.now, 1.0)  # the search's whole limit: it stops
        return self.now


def _thesis_rule(req: Requirement) -> RouteRule:
    """The route rule of a hard thesis command's requirement (forbid, assign, exclude)."""
    if isinstance(req, ForbidReq):
        return ForbidRule(req.label, robots=tuple(map(int, req.robots)), tasks=tuple(map(int, req.tasks)))
    if isinstance(req, AssignReq):
        return RequireRule(
            req.label, task=req.task, robots=req.robots, within_first=req.within_first, deadline=req.deadline
        )
    if isinstance(req, ExcludeReq):
        return ExcludeRule(
            req.label, robots=tuple(map(int, req.robots)), a=tuple(map(int, req.a)), b=tuple(map(int, req.b))
        )
    raise UnsupportedCommandError(
        f"the routes method does not model hard commands of this kind: '{req.label}' "
        "(a hard group couples the routes' counts); "
        "use Planner('circuit', 'cpsat') or Planner('exact', 'highs')"
    )


def route_rules(
    directives: Directives, requirements: Sequence[Requirement], instance: Instance
) -> list[RouteRule]:
    """The route rules of the commands in force, or the refusal of the first one colgen cannot enforce.

    Parameters
    ----------
    directives : Directives
        The resolved commands.
    requirements : sequence of Requirement
        Their index-level requirements (:meth:`Directives.requirements`).
    instance : Instance
        The prepared instance.

    Raises
    ------
    tasking.constraints.UnsupportedConstraintError
        A constraint object without the ``routes`` form (a precedence, a
        user's constraint), naming it and the methods that can.
    UnsupportedCommandError
        A hard group.
    """
    from tasking.constraints import Precede, UnsupportedConstraintError, methods_for

    rules: list[RouteRule] = []
    for c in directives.constraints:
        if "routes" not in c.forms():
            why = (
                " (a precedence couples the schedules of different robots;"
                " the route method prices each route alone)"
                if isinstance(c, Precede)
                else " (it has no route rules: Constraint.route_rules)"
            )
            raise UnsupportedConstraintError(
                c.label, "colgen", [m for m in methods_for(c) if m != "colgen"], why
            )
        rules.extend(c.route_rules(instance))
    objects = {c.label for c in directives.constraints}
    rules.extend(_thesis_rule(req) for req in requirements if req.label not in objects)
    return rules


def colgen_plan(
    instance: Instance,
    horizon: int | None = None,
    commands: CommandLog | Sequence[Command] | None = None,
    *,
    time_limit: float | None = None,
    seed: int = 0,
    start: Mapping[str, Sequence[str]] | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> Plan:
    """Plan an instance to proven optimality over routes (set partitioning).

    Parameters
    ----------
    instance : Instance
        The problem (at most 62 tasks).
    horizon : int, optional
        Most tasks per robot (default ``instance.horizon``).
    commands : CommandLog or sequence of Command, optional
        Supervisor commands: soft ones as cost factors, hard forbids,
        assignments and exclusions, and the constraint objects with route
        rules (same robot, different robots, route limits; hard or soft).
    time_limit : float, optional
        Seconds on ``clock`` for the whole call (``None``: until proven).
    seed : int
        Seed of the starting local search (it runs a fixed number of steps,
        so the result does not depend on the machine's speed unless the time
        limit cuts the proof short, or those steps would take more than a
        fifth of the time limit: then it stops there).
    start : mapping robot id -> task ids, optional
        Starting routes for that local search (see
        :func:`tasking.planning.lns.lns_plan`).
    clock : callable
        Time source in seconds.

    Returns
    -------
    Plan
        Status ``OPTIMAL`` with the proven optimum as bound, ``FEASIBLE``
        with the best plan and the best proven bound (when column generation
        stops before proving the LP bound, the best Lagrangian bound of its
        LP rounds, :mod:`formulations.routes` (L3); ``nan`` only before the
        first LP), or ``INFEASIBLE`` (empty routes) when no
        plan meets the hard commands; backend ``"colgen"``, formulation
        ``"routes"``; figures recomputed from the routes.  As for the exact
        MILP, ``objective`` leaves the soft constraints' penalties out (they
        are in ``violated``) and ``bound`` bounds the objective plus them.
        The message names the phase that stopped the proof, if any.

    Raises
    ------
    tasking.constraints.UnsupportedConstraintError
        For a precedence or a constraint object without route rules.
    UnsupportedCommandError
        For a hard group (use ``Planner("circuit", "cpsat")``).
    ValueError
        More than 62 tasks, or a non-positive ``time_limit``.
    """
    if time_limit is not None and not (isinstance(time_limit, int | float) and time_limit > 0):
        raise ValueError(f"time_limit must be a number > 0 or None, got {time_limit!r}")
    t0 = clock()
    prep = prepare(instance, commands)
    inst = prep.instance
    rules = route_rules(prep.directives, prep.requirements, inst)
    p = inst.horizon if horizon is None else horizon
    if len(inst.tasks) > MAX_TASKS:
        raise UnsupportedError(f"the routes method handles at most {MAX_TASKS} tasks, got {len(inst.tasks)}")
    data = inst.arrays(p)
    calls = min(_START_CALLS, 60 * max(1, len(inst.tasks)))  # ample for small instances (an upper bound)
    try:
        # the local search prepares the same instance from the same commands, and honours them all
        wall = math.inf if time_limit is None else _START_SHARE * time_limit
        first = lns_plan(
            instance,
            p,
            commands,
            time_limit=1.0,
            seed=seed,
            start=start,
            clock=_CallClock(1.0 / calls, wall, clock),
        )
        ids = {t.id: j for j, t in enumerate(inst.tasks)}
        initial = [[ids[t] for t in first.routes.get(r.id, ())] for r in inst.robots]
    except ValueError:  # the local search found no plan meeting the hard commands
        initial = []
    if any(not math.isfinite(route_cost(data, i, r, rules)) for i, r in enumerate(initial)):
        initial = []  # a start the rules do not accept (tolerances) is only a lost upper bound
    left = None if time_limit is None else max(1e-3, time_limit - (clock() - t0))
    res = solve_routes(data, initial=initial, rules=rules, time_limit=left, clock=clock)
    stats = res.stats
    if not res.feasible:
        return Plan(
            Status.INFEASIBLE,
            {r.id: () for r in inst.robots},
            horizon=p,
            formulation="routes",
            backend="colgen",
            bound=math.inf,
            solve_seconds=clock() - t0,
            lapsed=prep.directives.lapsed,
            message=(
                "proven infeasible: no plan meets the hard commands "
                f"({stats['enumerated']} routes enumerated)"
            ),
        )
    named = {r.id: tuple(inst.tasks[j].id for j in res.routes[i]) for i, r in enumerate(inst.robots)}
    if res.proven:
        msg = (
            f"proven optimal: {stats['columns']} columns, {stats['iterations']} LP rounds, "
            f"{stats['enumerated']} routes enumerated within the gap"
        )
    else:
        msg = f"not proven: stopped in {stats['stopped'] or 'the proof'}"
        if res.bound is None:
            msg += "; no bound yet"
        elif res.lp_bound is None:  # column generation stopped before proving z_LP
            msg += f"; Lagrangian bound of {stats['iterations']} LP rounds"
    plan = plan_from_routes(
        inst,
        named,
        p,
        backend="colgen",
        formulation="routes",
        solve_seconds=clock() - t0,
        bound=float("nan") if res.bound is None else res.bound,
        message=msg,
    )
    # the bound bounds the objective plus the soft penalties (res.objective), so the gap compares those
    return replace(
        plan,
        status=Status.OPTIMAL if res.proven else Status.FEASIBLE,
        gap=relative_gap(res.objective, plan.bound),
        lapsed=prep.directives.lapsed,
        violated=_violated(prep.directives, inst, named, p),
    )


def _violated(
    directives: Directives, instance: Instance, routes: Mapping[str, Sequence[str]], horizon: int
) -> tuple[tuple[str, float], ...]:
    """Soft constraint objects the plan violates, with the amount."""
    soft = [c for c in directives.constraints if not c.hard]
    if not soft:
        return ()
    from tasking.plan import evaluate

    ev = evaluate(instance, routes, horizon)
    out = ((c.label, float(c.violation(instance, routes, ev))) for c in soft)
    return tuple((lab, v) for lab, v in out if v > 1e-9)
