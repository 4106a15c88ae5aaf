"""Exact planning by column generation and route enumeration (:mod:`formulations.routes`).

The strongest exact method here when time windows matter: the
set-partitioning LP over whole routes sees time, the arc models' relaxations
do not.  On the random 3 x 25 ``time_windows`` family it proves optima that
CP-SAT on the circuit model does not reach in 60 s (``bench/results/random_small.md``).

It plans the instance after soft commands (cost factors, deadlines) are
applied; hard commands (assignments, forbidden tasks, groups, excluded
successors) are not modelled, so they are refused with the method to use
instead.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

from formulations.routes import MAX_TASKS, solve_routes
from tasking.command_log import CommandLog
from tasking.commands import Command
from tasking.instance import Instance
from tasking.local_search import UnsupportedCommandError, anytime_plan
from tasking.plan import Plan, Status, plan_from_routes

__all__ = ["colgen_plan"]

_START_CALLS = 4000  # most clock readings the deterministic starting local search may take


class _CallClock:
    """A clock that advances a fixed step per reading.

    A seeded local search under it runs a fixed number of iterations, whatever the machine.
    """

    def __init__(self, step: float) -> None:
        self.step, self.now = step, 0.0

    def __call__(self) -> float:
        self.now += self.step
        return self.now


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
        Supervisor commands; only soft ones (no MILP rows) are accepted.
    time_limit : float, optional
        Seconds on ``clock`` for the whole call (``None``: until proven).
    seed : int
        Seed of the starting local search (it runs a fixed number of steps,
        so the result does not depend on the machine's speed unless the time
        limit cuts the proof short).
    start : mapping robot id -> task ids, optional
        Starting routes for that local search (see
        :func:`tasking.local_search.anytime_plan`).
    clock : callable
        Time source in seconds.

    Returns
    -------
    Plan
        Status ``OPTIMAL`` with the proven optimum as bound, or ``FEASIBLE``
        with the best plan and the best proven bound (``nan`` when column
        generation did not finish); backend ``"colgen"``, formulation
        ``"routes"``; figures recomputed from the routes.  The message names
        the phase that stopped the proof, if any.

    Raises
    ------
    UnsupportedCommandError
        For hard commands (use ``Planner("circuit", "cpsat")``).
    ValueError
        More than 62 tasks, or a non-positive ``time_limit``.
    """
    from tasking.planner import Planner

    if time_limit is not None and not (isinstance(time_limit, int | float) and time_limit > 0):
        raise ValueError(f"time_limit must be a number > 0 or None, got {time_limit!r}")
    t0 = clock()
    prep = Planner().prepare(instance, commands)
    if prep.directives.constraints:
        from tasking.constraints import Precede, UnsupportedConstraintError, methods_for

        c = prep.directives.constraints[0]
        why = (
            " (a precedence couples the schedules of different robots;"
            " the route method prices each route alone)"
            if isinstance(c, Precede)
            else " (the route method models no constraint object yet)"
        )
        raise UnsupportedConstraintError(c.label, "colgen", [m for m in methods_for(c) if m != "colgen"], why)
    if prep.requirements:
        labels = sorted({req.label for req in prep.requirements})
        raise UnsupportedCommandError(
            f"the routes method does not model hard commands ({', '.join(labels)}); "
            "use Planner('circuit', 'cpsat') or Planner('exact', 'highs')"
        )
    inst = prep.instance
    p = inst.horizon if horizon is None else horizon
    if len(inst.tasks) > MAX_TASKS:
        raise ValueError(f"the routes method handles at most {MAX_TASKS} tasks, got {len(inst.tasks)}")
    calls = min(_START_CALLS, 160 * max(1, len(inst.tasks)))  # ample for small instances
    first = anytime_plan(inst, p, time_limit=1.0, seed=seed, start=start, clock=_CallClock(1.0 / calls))
    ids = {t.id: j for j, t in enumerate(inst.tasks)}
    initial = [[ids[t] for t in first.routes.get(r.id, ())] for r in inst.robots]
    left = None if time_limit is None else max(1e-3, time_limit - (clock() - t0))
    res = solve_routes(inst.arrays(p), initial=initial, time_limit=left, clock=clock)
    named = {r.id: tuple(inst.tasks[j].id for j in res.routes[i]) for i, r in enumerate(inst.robots)}
    stats = res.stats
    if res.proven:
        msg = (
            f"proven optimal: {stats['columns']} columns, {stats['iterations']} LP rounds, "
            f"{stats['enumerated']} routes enumerated within the gap"
        )
    else:
        msg = f"not proven: stopped in {stats['stopped'] or 'the proof'}"
        if res.lp_bound is None:
            msg += "; no bound yet"
    plan = plan_from_routes(
        inst,
        named,
        p,
        status=Status.OPTIMAL if res.proven else Status.FEASIBLE,
        backend="colgen",
        formulation="routes",
        solve_seconds=clock() - t0,
        bound=float("nan") if res.bound is None else res.bound,
        message=msg,
    )
    return replace(plan, lapsed=prep.directives.lapsed)
