"""OR-Tools routing (``pywrapcp.RoutingModel``, guided local search) as a peer solver.

Model mapping
-------------
Nodes (:func:`tasking.peers.base.node_matrices`): tasks ``0 .. m-1``, robot
``r``'s start ``m + r``, one dummy end ``m + n``; vehicle ``r`` runs from
``m + r`` to the end node, and every move into the end node is free, so
routes are open.  All data are integers (:mod:`tasking.peers.base`: times x
1000, costs x ``1000 q``).

- **Per-robot costs**: one arc-cost matrix per vehicle
  (``RegisterTransitMatrix`` + ``SetArcCostEvaluatorOfVehicle``), ``K^r``
  with row 0 for the start; robots with equal matrices share one evaluator
  (one vehicle class).
- **Optional tasks with prizes**: a one-node disjunction per task with the
  penalty ``revenue`` (+ the lateness estimate from the starts, see
  :mod:`tasking.peers.base`); the routing objective is then the library
  objective plus the constant total revenue.
- **At most p tasks**: a ``Count`` dimension (transit 1 into a task,
  capacity ``p``); its cumul at a task is the task's 1-based slot.
- **Impossible moves** (``inf``) are never used: a robot that cannot enter a
  task from anywhere has that vehicle removed from the task's
  ``VehicleVar``; a remaining impossible move gets the transit ``p + 1`` in
  the ``Count`` dimension, which no route can carry (hard, per vehicle).
- **Time windows** (only when something depends on time): a ``Time``
  dimension with per-vehicle transits ``E^r`` and waiting slack; the cumul of
  a task is its completion time, start cumuls fixed to ``t_now``; ``t_min``
  is a hard lower bound (the slack before it is the idle time); a soft
  ``t_max`` is a soft upper bound with coefficient ``alpha_late``; a
  ``hard_deadline`` task, or a hard assignment deadline, is a hard upper
  bound; idle time costs ``alpha_idle`` per unit through the slack cost
  (``SetSlackCostCoefficientForAllVehicles``), so all three terms of the
  objective are expressed exactly.

Hard supervisor commands (resolved by ``Planner().prepare`` exactly as for
the MILP):

- forbid / interrupt (``ForbidReq``): the vehicle is removed from the task's
  ``VehicleVar``;
- assign (``AssignReq``): the task is mandatory (no disjunction) and only the
  allowed robots stay in its ``VehicleVar``; ``within_first = N`` bounds the
  task's ``Count`` cumul by ``N``; a deadline bounds its ``Time`` cumul;
- group (``GroupReq``, one robot takes at least ``k`` of ``J``): with
  ``k = |J|`` every task of ``J`` is mandatory and their ``VehicleVar`` are
  equal; otherwise ``max_v sum_{j in J} [VehicleVar(j) = v] >= k`` is posted
  on the routing solver;
- exclude sequence (``ExcludeReq``): the move gets the transit ``p + 1`` in
  that robot's ``Count`` matrix (the successor is impossible for it).
- same robot / different robots (hard ``SameRobotReq``, ``DifferentRobotsReq``):
  for each pair of the set, both active implies equal (unequal) ``VehicleVar``;
- precede (hard ``PrecedeReq``): ``after`` active implies ``before`` active,
  and through the ``Time`` dimension (built for it) the completion cumul of
  ``after`` is at least ``before``'s plus the lag when both are active; the
  wait is slack, charged as idle;
- route limit (hard ``RouteLimitReq``): ``max_time`` bounds the end cumul of
  the vehicle's ``Time`` dimension, ``max_cost`` is the capacity of a travel
  dimension with the scaled move costs as transits.

Soft constraint objects are listed as untranslated.

Search: ``PATH_CHEAPEST_ARC`` first solution, ``GUIDED_LOCAL_SEARCH``, the
time limit minus the build time.  Routing search is single-threaded and has
no random seed: for a given instance and a search that runs to the same
point it is deterministic, but under a wall-clock limit the point where it
stops depends on the machine's speed.  ``start`` routes are loaded with
``ReadAssignmentFromRoutes`` and the search starts from them
(``SolveFromAssignmentWithParameters``); routes the model rejects fall back to
the first-solution heuristic (said in the plan's message).

What it cannot express
----------------------
- The estimated lateness of *unscheduled* tasks (it depends on where the
  other routes end): approximated in the drop penalty, as for every peer.
- Non-integral data beyond the scaling: costs are rounded to ``1 / (1000 q)``,
  times conservatively to 1/1000 (so a plan never misses a hard deadline it
  appears to meet).
- Infeasibility is not proven: with no solution found by the limit the
  status is ``NO_SOLUTION`` (``INFEASIBLE`` only when routing reports it).
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from formulations.requirements import (
    AssignReq,
    DifferentRobotsReq,
    ExcludeReq,
    ForbidReq,
    GroupReq,
    PrecedeReq,
    RouteLimitReq,
    SameRobotReq,
)
from tasking.peers.base import (
    PeerProblem,
    PeerResult,
    finish,
    node_matrices,
    start_indices,
    vehicle_classes,
)
from tasking.plan import Status

__all__ = ["NAME", "solve_ortools"]

NAME = "ortools"


def solve_ortools(
    prob: PeerProblem,
    *,
    time_limit: float,
    seed: int = 0,
    start: Mapping[str, Sequence[str]] | None = None,
    t0: float | None = None,
) -> PeerResult:
    """Solve the prepared problem with OR-Tools routing.

    Parameters
    ----------
    prob : PeerProblem
        From :func:`tasking.peers.base.build_problem`.
    time_limit : float
        Seconds for build and search together.
    seed : int
        Unused: routing search has no random seed (module docstring).
    start : mapping robot id -> task ids, optional
        Initial routes.
    t0 : float, optional
        ``time.perf_counter()`` when the request started (default: now).
    """
    from ortools.constraint_solver import (  # type: ignore[import-untyped]
        pywrapcp,
        routing_enums_pb2,
    )

    t0 = time.perf_counter() if t0 is None else t0
    del seed  # no seed in routing search; kept for a uniform signature
    n, m, p = prob.n, prob.m, prob.p
    notes: list[str] = []
    start_idx = None
    if start is not None:
        start_idx, notes = start_indices(prob, start)
    translated: list[str] = []
    untranslated: list[tuple[str, str]] = []
    if m == 0:
        return finish(
            prob,
            NAME,
            [[] for _ in range(n)],
            status=Status.FEASIBLE,
            t0=t0,
            solve_seconds=0.0,
            translated=translated,
            untranslated=untranslated,
            notes=notes,
        )

    forbidden = np.zeros((n, m), dtype=np.bool_)
    bad = ~prob.possible
    mandatory = np.zeros(m, dtype=np.bool_)
    allowed = np.ones((n, m), dtype=np.bool_)
    within = np.full(m, p, dtype=np.int64)
    same: list[list[int]] = []
    at_least: list[tuple[list[int], int]] = []
    objects: list[Any] = []
    for req in prob.requirements:
        if isinstance(req, ForbidReq):
            forbidden[req.robots, req.tasks] = True
        elif isinstance(req, AssignReq):
            mandatory[req.task] = True
            keep = np.zeros(n, dtype=np.bool_)
            keep[list(req.robots)] = True
            allowed[~keep, req.task] = False
            if req.within_first is not None:
                within[req.task] = min(within[req.task], req.within_first)
        elif isinstance(req, GroupReq):
            tasks = list(req.tasks)
            if req.min_tasks == len(tasks):
                mandatory[tasks] = True
                same.append(tasks)
            elif req.min_tasks > 0:
                at_least.append((tasks, req.min_tasks))
        elif isinstance(req, ExcludeReq):
            bad[req.robots, req.a + 1, req.b] = True
        elif req.slack is None and isinstance(
            req, SameRobotReq | DifferentRobotsReq | PrecedeReq | RouteLimitReq
        ):
            objects.append(req)  # posted on the routing model below
        else:
            why = "soft constraint objects have no routing form" if req.slack is not None else None
            untranslated.append((req.label, why or f"OR-Tools routing cannot express {type(req).__name__}"))
            continue
        translated.append(req.label)
    unreachable = ~prob.possible.any(axis=1)  # (n, m): robot r cannot enter task j from anywhere
    banned = forbidden | unreachable | ~allowed

    starts = [m + r for r in range(n)]
    mgr = pywrapcp.RoutingIndexManager(m + n + 1, n, starts, [m + n] * n)
    rt = pywrapcp.RoutingModel(mgr)
    idx = [mgr.NodeToIndex(j) for j in range(m)]

    def register(mats: Any) -> list[int]:
        distinct, of = vehicle_classes(list(mats))
        cbs = [rt.RegisterTransitMatrix(a.tolist()) for a in distinct]
        return [cbs[of[v]] for v in range(n)]

    finite = prob.cost[prob.possible]
    big = int(10 * (int(finite.max()) if finite.size else 1) + 10)
    for v, cb in enumerate(register(node_matrices(prob.cost, bad, big))):
        rt.SetArcCostEvaluatorOfVehicle(cb, v)
    count_cbs = register(node_matrices(np.ones_like(prob.cost), bad, p + 1))
    rt.AddDimensionWithVehicleTransits(count_cbs, 0, p, True, "Count")
    count = rt.GetDimensionOrDie("Count")
    for j in range(m):
        if within[j] < p:
            count.CumulVar(idx[j]).SetMax(int(within[j]))
        vv = rt.VehicleVar(idx[j])
        for veh in np.flatnonzero(banned[:, j]).tolist():
            vv.RemoveValue(veh)

    needs_time = any(
        isinstance(r, PrecedeReq) or (isinstance(r, RouteLimitReq) and r.max_time is not None)
        for r in objects
    )
    if prob.timed or needs_time:
        H = prob.time_bound + sum(round(r.lag * 1000) for r in objects if isinstance(r, PrecedeReq))
        H += m * int(prob.duration.max(initial=0))  # waits for other robots lengthen schedules
        time_cbs = register(node_matrices(prob.duration, bad, 0))  # bad moves are barred by Count
        rt.AddDimensionWithVehicleTransits(time_cbs, H, H, False, "Time")
        tdim = rt.GetDimensionOrDie("Time")
        for v in range(n):
            tdim.CumulVar(rt.Start(v)).SetRange(prob.t_now, prob.t_now)
        for j in range(m):
            lo = int(prob.t_min[j])
            hi = int(prob.deadline[j]) if prob.deadline[j] >= 0 else H
            if lo > hi:  # no completion time can meet both bounds: the task cannot be done
                for v in range(n):
                    rt.VehicleVar(idx[j]).RemoveValue(v)
                continue
            tdim.CumulVar(idx[j]).SetRange(lo, hi)
            if prob.soft_due[j] >= 0 and prob.late_coef > 0:
                tdim.SetCumulVarSoftUpperBound(idx[j], int(prob.soft_due[j]), prob.late_coef)
        if prob.waits and prob.idle_coef > 0:
            tdim.SetSlackCostCoefficientForAllVehicles(prob.idle_coef)

    for j in range(m):
        if not mandatory[j]:
            rt.AddDisjunction([idx[j]], int(prob.prize[j]))
    slv = rt.solver()
    for tasks in same:
        for a, b in zip(tasks[:-1], tasks[1:], strict=True):
            slv.Add(rt.VehicleVar(idx[a]) == rt.VehicleVar(idx[b]))
    for tasks, k in at_least:
        per_vehicle = [
            slv.Sum([slv.IsEqualCstVar(rt.VehicleVar(idx[j]), v) for j in tasks]) for v in range(n)
        ]
        slv.Add(slv.Max(per_vehicle) >= k)
    for req in objects:  # constraint objects: same vehicle, different vehicles, precedence, route limits
        _post_object(rt, slv, req, idx, n, prob)

    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    remaining = max(0.05, time_limit - (time.perf_counter() - t0))
    params.time_limit.FromMilliseconds(max(1, round(remaining * 1000)))
    rt.CloseModelWithParameters(params)
    initial = None
    if start_idx is not None:
        initial = rt.ReadAssignmentFromRoutes([[idx[j] for j in route] for route in start_idx], True)
        if initial is None:
            notes.append("start routes rejected by the routing model; first-solution heuristic used")
    ts = time.perf_counter()
    sol = (
        rt.SolveFromAssignmentWithParameters(initial, params)
        if initial is not None
        else rt.SolveWithParameters(params)
    )
    solve_seconds = time.perf_counter() - ts
    status_name = routing_enums_pb2.RoutingSearchStatus.Value.Name(rt.status())
    notes.append(f"routing status {status_name}")
    if sol is None:
        infeasible = status_name == "ROUTING_INFEASIBLE"
        return finish(
            prob,
            NAME,
            None,
            status=Status.INFEASIBLE if infeasible else Status.NO_SOLUTION,
            t0=t0,
            solve_seconds=solve_seconds,
            translated=translated,
            untranslated=untranslated,
            notes=notes,
        )
    routes: list[list[int]] = []
    for v in range(n):
        route: list[int] = []
        i = sol.Value(rt.NextVar(rt.Start(v)))
        while not rt.IsEnd(i):
            route.append(mgr.IndexToNode(i))
            i = sol.Value(rt.NextVar(i))
        routes.append(route)
    return finish(
        prob,
        NAME,
        routes,
        status=Status.FEASIBLE,
        t0=t0,
        solve_seconds=solve_seconds,
        translated=translated,
        untranslated=untranslated,
        notes=notes,
    )


def _post_object(rt: Any, slv: Any, req: Any, idx: list[int], n: int, prob: PeerProblem) -> None:
    """Post one hard constraint object on the routing model (module docstring)."""
    act = rt.ActiveVar
    veh = rt.VehicleVar
    if isinstance(req, SameRobotReq | DifferentRobotsReq):
        J = list(req.tasks)
        for x, a in enumerate(J):
            for b in J[x + 1 :]:
                both = act(idx[a]) * act(idx[b])
                if isinstance(req, SameRobotReq):  # both planned => one vehicle
                    slv.Add(both * (veh(idx[a]) - veh(idx[b])) == 0)
                else:  # both planned => two vehicles
                    slv.Add(slv.IsDifferentVar(veh(idx[a]), veh(idx[b])) + (1 - both) >= 1)
    elif isinstance(req, PrecedeReq):
        tdim = rt.GetDimensionOrDie("Time")
        a, b = idx[req.before], idx[req.after]
        lag = round(req.lag * 1000)
        big = prob.time_bound * 4 + lag
        slv.Add(act(b) <= act(a))
        slv.Add(tdim.CumulVar(b) - tdim.CumulVar(a) + big * (2 - act(a) - act(b)) >= lag)
    elif isinstance(req, RouteLimitReq):
        if req.max_time is not None:
            tdim = rt.GetDimensionOrDie("Time")
            limit = max(prob.t_now, int(req.max_time * 1000 + 1e-9))
            for v in req.robots:
                tdim.CumulVar(rt.End(v)).SetMax(limit)
        if req.max_cost is not None:
            cs = prob.cost_scale
            budget = int(req.max_cost * cs + 1e-9)
            cost = np.where(prob.possible, prob.cost, 0)
            cbs = [
                rt.RegisterTransitMatrix(node_matrices(cost, ~prob.possible, 0)[v].tolist()) for v in range(n)
            ]
            big = int(cost.sum()) + 1
            caps = [budget if v in req.robots else big for v in range(n)]
            rt.AddDimensionWithVehicleTransitAndCapacity(cbs, 0, caps, True, f"Travel {req.label}")
