"""OR-Tools routing (``pywrapcp.RoutingModel``, guided local search) as a peer solver.

Model mapping
-------------
Nodes (:func:`tasking.planning.peers.base.node_matrix`): tasks ``0 .. m-1``, robot
``r``'s start ``m + r``, one dummy end ``m + n``; vehicle ``r`` runs from
``m + r`` to the end node, and every move into the end node is free, so
routes are open.  All data are integers (:mod:`tasking.planning.peers.base`: times x
1000, costs x ``1000 q``).

- **Per-robot costs, shared per class**: one arc-cost transit matrix per
  robot class (:class:`tasking.planning.peers.base.PeerProblem`) and set of excluded
  sequences (``RegisterTransitMatrix``, then
  ``SetArcCostEvaluatorOfVehicle`` for each of its robots); the matrix holds
  every robot's start row, so robots of one class share one evaluator (one
  vehicle class) and the dense per-robot arrays are never built.  The
  ``Count``, ``Time`` and travel dimensions are registered the same way.
- **Optional tasks with prizes**: a one-node disjunction per task with the
  penalty ``revenue`` (+ the lateness estimate from the starts, see
  :mod:`tasking.planning.peers.base`); the routing objective is then the library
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

Hard supervisor commands (resolved by ``tasking.commands.application.prepare`` exactly as for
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

The solve runs in four steps, each a function: :func:`translate` (the
prepared problem to routing terms, :class:`Translation`), :func:`build` (the
index manager and routing model), :func:`search` (the routing search) and
:func:`extract` (routes to a :class:`PeerResult`), as in
:mod:`tasking.planning.peers.pyvrp_peer`.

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
from dataclasses import dataclass, field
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
from tasking.plan import Status
from tasking.planning.peers.base import (
    Bans,
    BoolArray,
    IntArray,
    PeerProblem,
    PeerResult,
    finish,
    node_matrix,
    profiles,
    start_indices,
    vehicle_classes,
)

__all__ = ["NAME", "Translation", "build", "extract", "search", "solve_ortools", "translate"]

NAME = "ortools"


@dataclass(frozen=True)
class Translation:
    """The prepared problem in routing terms (step 1 of 4).

    Attributes
    ----------
    prob : PeerProblem
        The problem translated.
    bans : Bans
        Moves barred through the ``Count`` dimension (impossible moves always are).
    rep : list of int
        A representative robot per profile (robots with equal matrices).
    profile_of : ndarray of int64, shape (n,)
        Each robot's profile.
    banned : ndarray of bool, shape (n, m)
        Vehicles removed from each task's ``VehicleVar``.
    mandatory : ndarray of bool, shape (m,)
        Tasks without a disjunction.
    within : ndarray of int64, shape (m,)
        Largest slot (``Count`` cumul) of each task.
    same, at_least : list
        Same-vehicle groups, and "one vehicle takes at least k of J" groups.
    objects : list
        Hard constraint objects posted on the routing model.
    start : list of list of int, optional
        Initial routes (task indices per robot).
    translated : tuple of str
        Hard commands expressed.
    untranslated : tuple of (str, str)
        Hard commands not expressed, with why.
    notes : tuple of str
        Notes for the plan's message.
    """

    prob: PeerProblem
    bans: Bans
    rep: list[int]
    profile_of: IntArray
    banned: BoolArray
    mandatory: BoolArray
    within: IntArray
    same: list[list[int]] = field(default_factory=list)
    at_least: list[tuple[list[int], int]] = field(default_factory=list)
    objects: list[Any] = field(default_factory=list)
    start: list[list[int]] | None = None
    translated: tuple[str, ...] = ()
    untranslated: tuple[tuple[str, str], ...] = ()
    notes: tuple[str, ...] = ()


def solve_ortools(
    prob: PeerProblem,
    *,
    time_limit: float,
    seed: int = 0,
    start: Mapping[str, Sequence[str]] | None = None,
    t0: float | None = None,
) -> PeerResult:
    """Solve the prepared problem with OR-Tools routing: translate, build, search, extract.

    Parameters
    ----------
    prob : PeerProblem
        From :func:`tasking.planning.peers.base.build_problem`.
    time_limit : float
        Seconds for build and search together.
    seed : int
        Unused: routing search has no random seed (module docstring).
    start : mapping robot id -> task ids, optional
        Initial routes.
    t0 : float, optional
        ``time.perf_counter()`` when the request started (default: now).
    """
    t0 = time.perf_counter() if t0 is None else t0
    del seed  # no seed in routing search; kept for a uniform signature
    tr = translate(prob, start)
    if prob.m == 0:
        return extract(tr, [[] for _ in range(prob.n)], t0=t0, solve_seconds=0.0)
    mgr, rt = build(tr)
    remaining = max(0.05, time_limit - (time.perf_counter() - t0))
    ts = time.perf_counter()
    routes, infeasible, notes = search(tr, mgr, rt, time_limit=remaining)
    return extract(
        tr, routes, t0=t0, solve_seconds=time.perf_counter() - ts, infeasible=infeasible, notes=notes
    )


def translate(prob: PeerProblem, start: Mapping[str, Sequence[str]] | None = None) -> Translation:
    """Step 1: the hard commands in routing terms (module docstring)."""
    n, m, p = prob.n, prob.m, prob.p
    notes: list[str] = []
    start_idx = None
    if start is not None:
        start_idx, notes = start_indices(prob, start)
    translated: list[str] = []
    untranslated: list[tuple[str, str]] = []
    forbidden = np.zeros((n, m), dtype=np.bool_)
    bans = Bans.none(n, m)
    mandatory = np.zeros(m, dtype=np.bool_)
    allowed = np.ones((n, m), dtype=np.bool_)
    within = np.full(m, p, dtype=np.int64)
    same: list[list[int]] = []
    at_least: list[tuple[list[int], int]] = []
    objects: list[Any] = []
    for req in prob.requirements:
        if isinstance(req, ForbidReq):
            forbidden[req.robots, req.tasks] = True  # pairs (robots[q], tasks[q])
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
            for r, a, b in zip(
                np.atleast_1d(req.robots).tolist(),
                np.atleast_1d(req.a).tolist(),
                np.atleast_1d(req.b).tolist(),
                strict=True,
            ):
                bans.ban_move(r, a + 1, b)
        elif req.slack is None and isinstance(
            req, SameRobotReq | DifferentRobotsReq | PrecedeReq | RouteLimitReq
        ):
            objects.append(req)  # posted on the routing model below
        else:
            why = "soft constraint objects have no routing form" if req.slack is not None else None
            untranslated.append((req.label, why or f"OR-Tools routing cannot express {type(req).__name__}"))
            continue
        translated.append(req.label)
    # robot r cannot enter task j from anywhere (start row and its class's column)
    after_task = np.asarray(prob.ok_between.any(axis=1), dtype=np.bool_)  # (C, m)
    reachable = prob.ok_start | after_task[prob.class_of]
    banned = forbidden | ~reachable | ~allowed
    of, rep = profiles(prob, bans)
    return Translation(
        prob=prob,
        bans=bans,
        rep=rep,
        profile_of=of,
        banned=banned,
        mandatory=mandatory,
        within=within,
        same=same,
        at_least=at_least,
        objects=objects,
        start=start_idx,
        translated=tuple(translated),
        untranslated=tuple(untranslated),
        notes=tuple(notes),
    )


def _register(
    tr: Translation, rt: Any, start: IntArray, between: IntArray, bad_value: int, bans: Bans | None = None
) -> list[int]:
    """One transit matrix per distinct profile matrix; the callback index of each vehicle."""
    use = tr.bans if bans is None else bans
    mats = [node_matrix(tr.prob, use, r, start, between, bad_value) for r in tr.rep]
    distinct, of = vehicle_classes(mats)
    del mats
    cbs = [rt.RegisterTransitMatrix(a.tolist()) for a in distinct]
    return [cbs[of[int(tr.profile_of[v])]] for v in range(tr.prob.n)]


def build(tr: Translation) -> tuple[Any, Any]:
    """Step 2: the index manager and the routing model with its dimensions and constraints."""
    from ortools.constraint_solver import pywrapcp  # type: ignore[import-untyped]

    prob = tr.prob
    n, m, p = prob.n, prob.m, prob.p
    starts = [m + r for r in range(n)]
    mgr = pywrapcp.RoutingIndexManager(m + n + 1, n, starts, [m + n] * n)
    rt = pywrapcp.RoutingModel(mgr)
    idx = [mgr.NodeToIndex(j) for j in range(m)]

    top = prob.finite_max(prob.cost_start, prob.cost_between)
    big = int(10 * (top if (prob.ok_start.any() or prob.ok_between.any()) else 1) + 10)
    for v, cb in enumerate(_register(tr, rt, prob.cost_start, prob.cost_between, big)):
        rt.SetArcCostEvaluatorOfVehicle(cb, v)
    ones_s = np.ones_like(prob.cost_start)
    ones_b = np.ones_like(prob.cost_between)
    count_cbs = _register(tr, rt, ones_s, ones_b, p + 1)
    rt.AddDimensionWithVehicleTransits(count_cbs, 0, p, True, "Count")
    count = rt.GetDimensionOrDie("Count")
    for j in range(m):
        if tr.within[j] < p:
            count.CumulVar(idx[j]).SetMax(int(tr.within[j]))
        vv = rt.VehicleVar(idx[j])
        for veh in np.flatnonzero(tr.banned[:, j]).tolist():
            vv.RemoveValue(veh)

    objects = tr.objects
    needs_time = any(
        isinstance(r, PrecedeReq) or (isinstance(r, RouteLimitReq) and r.max_time is not None)
        for r in objects
    )
    if prob.timed or needs_time:
        H = prob.time_bound + sum(round(r.lag * 1000) for r in objects if isinstance(r, PrecedeReq))
        # waits for other robots lengthen schedules
        H += m * max(int(prob.dur_start.max(initial=0)), int(prob.dur_between.max(initial=0)))
        time_cbs = _register(tr, rt, prob.dur_start, prob.dur_between, 0)  # bad moves are barred by Count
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
        if not tr.mandatory[j]:
            rt.AddDisjunction([idx[j]], int(prob.prize[j]))
    slv = rt.solver()
    for tasks in tr.same:
        for a, b in zip(tasks[:-1], tasks[1:], strict=True):
            slv.Add(rt.VehicleVar(idx[a]) == rt.VehicleVar(idx[b]))
    for tasks, k in tr.at_least:
        per_vehicle = [
            slv.Sum([slv.IsEqualCstVar(rt.VehicleVar(idx[j]), v) for j in tasks]) for v in range(n)
        ]
        slv.Add(slv.Max(per_vehicle) >= k)
    for req in objects:  # constraint objects: same vehicle, different vehicles, precedence, route limits
        _post_object(rt, slv, req, idx, tr)
    return mgr, rt


def search(
    tr: Translation, mgr: Any, rt: Any, *, time_limit: float
) -> tuple[list[list[int]] | None, bool, list[str]]:
    """Step 3: guided local search for ``time_limit`` seconds, from the start routes if any.

    Returns the routes per vehicle (``None`` without a solution), whether routing reported
    the model infeasible, and notes.
    """
    from ortools.constraint_solver import (
        pywrapcp,
        routing_enums_pb2,
    )

    notes: list[str] = []
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(max(1, round(time_limit * 1000)))
    rt.CloseModelWithParameters(params)
    initial = None
    if tr.start is not None:
        idx = [mgr.NodeToIndex(j) for j in range(tr.prob.m)]
        initial = rt.ReadAssignmentFromRoutes([[idx[j] for j in route] for route in tr.start], True)
        if initial is None:
            notes.append("start routes rejected by the routing model; first-solution heuristic used")
    sol = (
        rt.SolveFromAssignmentWithParameters(initial, params)
        if initial is not None
        else rt.SolveWithParameters(params)
    )
    status_name = routing_enums_pb2.RoutingSearchStatus.Value.Name(rt.status())
    notes.append(f"routing status {status_name}")
    if sol is None:
        return None, status_name == "ROUTING_INFEASIBLE", notes
    routes: list[list[int]] = []
    for v in range(tr.prob.n):
        route: list[int] = []
        i = sol.Value(rt.NextVar(rt.Start(v)))
        while not rt.IsEnd(i):
            route.append(mgr.IndexToNode(i))
            i = sol.Value(rt.NextVar(i))
        routes.append(route)
    return routes, False, notes


def extract(
    tr: Translation,
    routes: list[list[int]] | None,
    *,
    t0: float,
    solve_seconds: float,
    infeasible: bool = False,
    notes: Sequence[str] = (),
) -> PeerResult:
    """Step 4: the routes (task indices per robot, ``None``: no solution) as a :class:`PeerResult`."""
    status = Status.FEASIBLE
    if routes is None:
        status = Status.INFEASIBLE if infeasible else Status.NO_SOLUTION
    return finish(
        tr.prob,
        NAME,
        routes,
        status=status,
        t0=t0,
        solve_seconds=solve_seconds,
        translated=tr.translated,
        untranslated=tr.untranslated,
        notes=[*tr.notes, *notes],
    )


def _post_object(rt: Any, slv: Any, req: Any, idx: list[int], tr: Translation) -> None:
    """Post one hard constraint object on the routing model (module docstring)."""
    prob, n = tr.prob, tr.prob.n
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
            # impossible moves are 0 here (barred by Count); the costs per class, not per robot
            cbs = _register(tr, rt, prob.cost_start, prob.cost_between, 0, Bans.none(n, prob.m))
            big = _total_cost(prob) + 1
            caps = [budget if v in req.robots else big for v in range(n)]
            rt.AddDimensionWithVehicleTransitAndCapacity(cbs, 0, caps, True, f"Travel {req.label}")


def _total_cost(prob: PeerProblem) -> int:
    """Sum of every robot's possible move costs (a travel bound no route reaches), per class."""
    per_class = prob.cost_between.reshape(prob.classes, -1).sum(axis=1)
    return int(prob.cost_start.sum()) + int(per_class[prob.class_of].sum())
