"""Thin adapters: each existing planning function behind :class:`~tasking.planning.base.Method`.

The functions stay where they are (:mod:`tasking.planning.milp`, :mod:`tasking.planning.colgen`,
:mod:`tasking.planning.lns`, :mod:`tasking.planning.portfolio`, :mod:`tasking.planning.greedy`,
:mod:`tasking.planning.peers`); an adapter only maps a :class:`Request` onto their
arguments.  Their modules are imported inside ``plan``, so building the
registry imports no solver.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from tasking.commands.application import prepare
from tasking.planning.base import MethodCapabilities, Request

if TYPE_CHECKING:
    from tasking.instance import Instance
    from tasking.plan import Plan

__all__ = [
    "ColgenMethod",
    "GreedyMethod",
    "LnsMethod",
    "MilpMethod",
    "PeerMethod",
    "PortfolioMethod",
    "HEURISTIC_TIME_LIMIT",
]

HEURISTIC_TIME_LIMIT = 10.0
"""Seconds a search-until-the-limit method runs when the request gives no limit."""


def _limit(request: Request) -> float:
    return HEURISTIC_TIME_LIMIT if request.time_limit is None else float(request.time_limit)


@dataclass(frozen=True)
class MilpMethod:
    """A formulation on a backend, through :class:`tasking.planning.milp.Planner`.

    With a time limit and no start of the caller's, a backend that takes MIP
    starts (other than CP-SAT, which hints itself with a route local search)
    gets the greedy plan as a start when it meets the hard commands, so the
    limit never leaves it without an incumbent.
    """

    name: str
    capabilities: MethodCapabilities
    formulation: str
    backend: str
    presolve_stats: bool = False

    def plan(self, instance: Instance, request: Request) -> Plan:
        """Plan ``instance`` as ``request`` asks."""
        from tasking.planning.backends import SolveOptions
        from tasking.planning.milp import Planner

        options = SolveOptions(
            time_limit=request.time_limit,
            mip_rel_gap=request.mip_rel_gap,
            threads=request.threads,
            seed=request.seed,
            presolve_stats=self.presolve_stats,
        )
        planner = Planner(self.formulation, self.backend, options, request.on_infeasible)
        start = request.start
        if start is None and request.time_limit is not None and self.backend in ("highs", "scip"):
            start = _greedy_start(planner, instance, request)
        return planner.solve(
            instance, request.horizon, request.commands, request.done, callback=request.callback, start=start
        )


def _greedy_start(planner: object, instance: Instance, request: Request) -> dict[str, tuple[str, ...]] | None:
    from tasking.planning.greedy import greedy_plan
    from tasking.planning.milp import Planner

    assert isinstance(planner, Planner)
    prep = prepare(instance, request.commands, request.done)
    routes = greedy_plan(prep.instance, request.horizon)
    if not any(routes.values()) or prep.directives.violations(prep.instance, routes):
        return None
    return routes


@dataclass(frozen=True)
class ColgenMethod:
    """Column generation over routes (:func:`tasking.planning.colgen.colgen_plan`)."""

    name: str
    capabilities: MethodCapabilities

    def plan(self, instance: Instance, request: Request) -> Plan:
        """Plan ``instance`` as ``request`` asks."""
        from tasking.planning.colgen import colgen_plan

        return colgen_plan(
            instance,
            request.horizon,
            request.commands,
            time_limit=request.time_limit,
            seed=request.seed,
            start=request.start,
        )


@dataclass(frozen=True)
class LnsMethod:
    """The ruin-and-recreate LNS (:func:`tasking.planning.lns.lns_plan`), one core."""

    name: str
    capabilities: MethodCapabilities

    def plan(self, instance: Instance, request: Request) -> Plan:
        """Plan ``instance`` as ``request`` asks."""
        from tasking.planning.lns import lns_plan

        return lns_plan(
            instance,
            request.horizon,
            request.commands,
            time_limit=_limit(request),
            seed=request.seed,
            start=request.start,
        )


@dataclass(frozen=True)
class PortfolioMethod:
    """The LNS and PyVRP restarted from their best (:func:`tasking.planning.portfolio.portfolio_plan`)."""

    name: str
    capabilities: MethodCapabilities

    def plan(self, instance: Instance, request: Request) -> Plan:
        """Plan ``instance`` as ``request`` asks."""
        from tasking.planning.portfolio import portfolio_plan

        return portfolio_plan(
            instance,
            request.horizon,
            request.commands,
            time_limit=_limit(request),
            seed=request.seed,
            start=request.start,
        )


@dataclass(frozen=True)
class GreedyMethod:
    """Best marginal append (:func:`tasking.planning.greedy.greedy_plan`) on the instance the commands shape.

    Greedy enforces no hard command itself: a plan that breaks one is
    returned as ``no_solution`` with the broken commands in ``message``.
    """

    name: str
    capabilities: MethodCapabilities

    def plan(self, instance: Instance, request: Request) -> Plan:
        """Plan ``instance`` as ``request`` asks."""
        import time

        from tasking.plan import Plan, Status, plan_from_routes
        from tasking.planning.greedy import greedy_plan

        t0 = time.perf_counter()
        prep = prepare(instance, request.commands, request.done)
        inst = prep.instance
        p = inst.horizon if request.horizon is None else request.horizon
        routes = greedy_plan(inst, p)
        broken = prep.directives.violations(inst, routes)
        if broken:
            return Plan(
                Status.NO_SOLUTION,
                {r.id: () for r in inst.robots},
                horizon=p,
                backend="greedy",
                formulation="greedy",
                message=f"the greedy plan breaks {broken[0]}",
                lapsed=prep.directives.lapsed,
            )
        plan = plan_from_routes(
            inst,
            routes,
            p,
            backend="greedy",
            formulation="greedy",
            solve_seconds=time.perf_counter() - t0,
            precedences=prep.directives.precedences(inst),
        )
        return replace(plan, lapsed=prep.directives.lapsed)


@dataclass(frozen=True)
class PeerMethod:
    """A peer solver (:func:`tasking.planning.peers.solve_peer`).

    Untranslated commands are named in ``message``.
    """

    name: str
    capabilities: MethodCapabilities

    def plan(self, instance: Instance, request: Request) -> Plan:
        """Plan ``instance`` as ``request`` asks."""
        from tasking.planning.peers import solve_peer

        res = solve_peer(
            self.name,
            instance,
            request.horizon,
            request.commands,
            time_limit=_limit(request),
            seed=request.seed,
            start=request.start,
        )
        if not res.untranslated:
            return res.plan
        note = f"untranslated: {'; '.join(res.untranslated)}"
        return replace(res.plan, message="; ".join(x for x in (res.plan.message, note) if x))
