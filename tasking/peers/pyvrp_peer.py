"""PyVRP (0.14, hybrid genetic / iterated local search) as a peer solver.

Model mapping
-------------
Locations (:func:`tasking.peers.base.node_matrices`): tasks ``0 .. m-1``
(clients), robot ``r``'s start ``m + r`` (its own start depot), one dummy end
depot ``m + n``; every edge into the end depot costs 0 and takes 0 time, so
routes are open.  The :class:`pyvrp.ProblemData` is built directly from
numpy matrices.  All data are integers (:mod:`tasking.peers.base`: times x
1000, costs x ``1000 q``).

- **Per-robot costs**: one vehicle type per robot (``num_available = 1``,
  its start depot, the end depot) and one routing profile per distinct
  (distance, duration) matrix pair: robots whose task-to-task data agree
  share a profile.
- **Optional tasks with prizes**: ``required = False`` and ``prize`` =
  revenue (+ the lateness estimate from the starts, see
  :mod:`tasking.peers.base`); PyVRP's cost is then the library objective plus
  the constant total revenue.
- **At most p tasks**: capacity ``[p]`` per vehicle type, delivery ``[1]``
  per client.
- **Time**: the edge duration is ``E^r`` (execution included, service
  duration 0), so a client's service start is the task's completion time;
  vehicles leave at ``t_now`` (``tw_early = start_late = t_now``) and must be
  at the end depot by the bound ``H`` no feasible route exceeds.  ``t_min`` is
  the client's ``tw_early`` (waiting is allowed); a hard deadline (or a hard
  assignment deadline) its ``tw_late``.
- **Idle cost**: PyVRP charges ``unit_duration_cost`` per unit of route
  duration (travel + waiting).  With ``unit_duration_cost = alpha_idle`` and
  edge distances ``K - alpha_idle E`` the route cost is exactly travel cost +
  ``alpha_idle`` x idle; this needs ``K >= alpha_idle E`` on every possible
  move (e.g. geometric instances, where ``K = E``, with ``alpha_idle <= 1``).
  Otherwise the idle cost is left out (said in the plan's message).
- **Impossible moves** (``inf``) and moves a hard command rules out get a
  prohibitive distance *and* a duration longer than the whole shift, so a
  route using one has time warp and is infeasible: PyVRP's best *feasible*
  solution never uses them.

Hard supervisor commands (resolved by ``Planner().prepare`` exactly as for
the MILP):

- forbid / interrupt: every edge into the task is ruled out in that robot's
  profile;
- assign: the client is required, and ruled out for the other robots; with
  ``within_first = 1`` and one robot, every other edge out of that robot's
  start is ruled out; a deadline becomes the client's ``tw_late``;
- exclude sequence: the edge is ruled out in that robot's profile.

Search: ``pyvrp.solve`` with ``MaxRuntime`` = the time limit minus the build
time and the given ``seed`` (equal seeds give equal searches; under a
wall-clock limit the stopping point depends on the machine's speed).  A
``start`` is passed as ``initial_solution``.

What it cannot express
----------------------
- **Soft lateness** (a finite ``t_max`` without ``hard_deadline``, with
  ``alpha_late > 0``): PyVRP 0.14 has hard time windows only.  Such a
  ``t_max`` is passed as a hard ``tw_late`` (:data:`SOFT_DUE` = ``"hard"``):
  a task is then scheduled on time or dropped, never late.  On instances with
  soft deadlines (the ``time_windows`` family, ``robocup2009_deadline*``) the
  peer is therefore only approximate: it never trades lateness for revenue,
  which the library objective may prefer when ``alpha_late`` is small.
  With :data:`SOFT_DUE` = ``"ignore"`` lateness is left out instead.
- **Same-vehicle groups** (``Group``): PyVRP's client groups are mutually
  exclusive alternatives, not same-vehicle sets; listed as untranslated.
- **within_first** other than ``1`` for a single robot: the assignment's
  mandatory visit and allowed robots are translated, the slot bound is not;
  listed as untranslated.
- The idle cost when ``K < alpha_idle E`` on some move (above), and the
  estimated lateness of unscheduled tasks (approximated in the prize).

Constraint objects: a hard route limit is PyVRP's per-vehicle shift end
(``tw_late``: ``max_time``) and maximum distance (``max_cost``, when the
distance is the travel cost itself); precedences, same-robot and
different-robots sets and every soft constraint object are listed as
untranslated.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping, Sequence
from typing import Literal

import numpy as np

from formulations.requirements import AssignReq, ExcludeReq, ForbidReq, GroupReq, RouteLimitReq
from tasking.peers.base import (
    TIME_SCALE,
    PeerProblem,
    PeerResult,
    finish,
    node_matrices,
    start_indices,
    vehicle_classes,
)
from tasking.plan import Status

__all__ = ["NAME", "SOFT_DUE", "solve_pyvrp"]

NAME = "pyvrp"

SOFT_DUE: Literal["hard", "ignore"] = "hard"
"""How a soft ``t_max`` is passed to PyVRP, which has hard time windows only."""

_INT_MAX = np.iinfo(np.int64).max


def solve_pyvrp(
    prob: PeerProblem,
    *,
    time_limit: float,
    seed: int = 0,
    start: Mapping[str, Sequence[str]] | None = None,
    t0: float | None = None,
) -> PeerResult:
    """Solve the prepared problem with PyVRP.

    Parameters
    ----------
    prob : PeerProblem
        From :func:`tasking.peers.base.build_problem`.
    time_limit : float
        Seconds for build and search together.
    seed : int
        PyVRP's random seed.
    start : mapping robot id -> task ids, optional
        Initial routes (``initial_solution``).
    t0 : float, optional
        ``time.perf_counter()`` when the request started (default: now).
    """
    import pyvrp
    from pyvrp.stop import MaxRuntime

    t0 = time.perf_counter() if t0 is None else t0
    n, m, p = prob.n, prob.m, prob.p
    notes: list[str] = []
    start_idx = None
    if start is not None:
        start_idx, notes = start_indices(prob, start)
    translated: list[str] = []
    untranslated: list[tuple[str, str]] = []
    bad = ~prob.possible
    required = np.zeros(m, dtype=np.bool_)
    limits: list[RouteLimitReq] = []
    for req in prob.requirements:
        if isinstance(req, ForbidReq):
            bad[req.robots, :, req.tasks] = True
        elif isinstance(req, AssignReq):
            required[req.task] = True
            others = np.setdiff1d(np.arange(n), np.array(req.robots, dtype=np.int64))
            bad[others, :, req.task] = True
            w = req.within_first
            if w is not None and w < p:
                if w == 1 and len(req.robots) == 1:
                    r = req.robots[0]
                    keep = bad[r, 0, req.task]
                    bad[r, 0, :] = True
                    bad[r, 0, req.task] = keep
                else:
                    untranslated.append(
                        (
                            req.label,
                            f"within_first={w} over {len(req.robots)} robot(s) is not expressible "
                            "(the mandatory visit and the allowed robots are modelled)",
                        )
                    )
                    continue
        elif isinstance(req, ExcludeReq):
            bad[req.robots, req.a + 1, req.b] = True
        elif isinstance(req, GroupReq):
            untranslated.append((req.label, "PyVRP has no same-vehicle constraint"))
            continue
        elif isinstance(req, RouteLimitReq) and req.slack is None:
            limits.append(req)
            continue  # translated below, once the distance matrix is known
        else:
            why = "soft constraint objects have no PyVRP form" if req.slack is not None else None
            untranslated.append((req.label, why or f"PyVRP cannot express {type(req).__name__}"))
            continue
        translated.append(req.label)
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

    # time windows: tw_early = t_min, tw_late = hard deadline (and soft t_max if SOFT_DUE == "hard")
    late = np.where(prob.deadline >= 0, prob.deadline, _INT_MAX)
    if SOFT_DUE == "hard":
        late = np.where(prob.soft_due >= 0, np.minimum(late, prob.soft_due), late)
        if (prob.soft_due >= 0).any():
            notes.append("soft t_max passed as hard time windows (PyVRP has no soft lateness)")
    elif (prob.soft_due >= 0).any():
        notes.append("soft t_max left out (PyVRP has no soft lateness)")
    early = prob.t_min.copy()
    hopeless = early > late
    bad[:, :, hopeless] = True  # no completion time meets both bounds: the task cannot be done
    late = np.where(hopeless, early, late)

    duration_cost = 0
    distance = prob.cost
    if prob.waits and prob.idle_coef > 0:
        shifted = prob.cost - prob.idle_coef * prob.duration
        usable = prob.possible & ~bad
        if (shifted[usable] >= -prob.idle_coef).all():
            distance = np.maximum(shifted, 0)
            duration_cost = prob.idle_coef
        else:
            notes.append("idle cost left out: some move costs less than alpha_idle times its duration")
    H = prob.time_bound
    finite = distance[prob.possible]
    big_d = int(10 * (p + 1) * ((int(finite.max()) if finite.size else 0) + int(prob.prize.max()) + 1))
    big_t = 2 * H + 1
    dist = node_matrices(distance, bad, big_d)
    dur = node_matrices(prob.duration, bad, big_t)
    pairs, prof_of = vehicle_classes([np.stack([dist[r], dur[r]]) for r in range(n)])

    locations = [pyvrp.Location(0.0, 0.0) for _ in range(m + n + 1)]
    clients = [
        pyvrp.Client(
            location=j,
            delivery=[1],
            tw_early=int(early[j]),
            tw_late=int(late[j]),
            prize=int(prob.prize[j]),
            required=bool(required[j]),
            name=prob.instance.tasks[j].id,
        )
        for j in range(m)
    ]
    depots = [pyvrp.Depot(location=m + r, name=prob.instance.robots[r].id) for r in range(n)]
    depots.append(pyvrp.Depot(location=m + n, name="end"))
    # route limits: the shift end bounds the end depot's arrival (moves to it are free), and the
    # travel budget is PyVRP's maximum distance when the distance is the travel cost itself
    tw_late_of = [H] * n
    max_dist = [pyvrp.VehicleType().max_distance] * n
    for lim in limits:
        if lim.max_cost is not None and duration_cost:
            untranslated.append((lim.label, "max_cost with idle costs folded into the distance"))
            continue
        for r in lim.robots:
            if lim.max_time is not None:
                tw_late_of[r] = min(
                    tw_late_of[r], max(prob.t_now, math.floor(lim.max_time * TIME_SCALE + 1e-9))
                )
            if lim.max_cost is not None:
                max_dist[r] = min(max_dist[r], math.floor(lim.max_cost * prob.cost_scale + 1e-9))
        translated.append(lim.label)
    vehicle_types = [
        pyvrp.VehicleType(
            num_available=1,
            capacity=[p],
            start_depot=r,
            end_depot=n,
            tw_early=prob.t_now,
            tw_late=tw_late_of[r],
            max_distance=max_dist[r],
            start_late=prob.t_now,
            unit_distance_cost=1,
            unit_duration_cost=duration_cost,
            profile=prof_of[r],
            name=prob.instance.robots[r].id,
        )
        for r in range(n)
    ]
    data = pyvrp.ProblemData(
        locations=locations,
        clients=clients,
        depots=depots,
        vehicle_types=vehicle_types,
        distance_matrices=[a[0] for a in pairs],
        duration_matrices=[a[1] for a in pairs],
    )
    initial = None
    if start_idx is not None:
        routes0 = [pyvrp.Route(data, route, r) for r, route in enumerate(start_idx) if route]
        initial = pyvrp.Solution(data, routes0)
    remaining = max(0.05, time_limit - (time.perf_counter() - t0))
    ts = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter(
            "always"
        )  # PyVRP warns e.g. when a penalty hits its bound: keep it in the message
        res = pyvrp.solve(
            data,
            MaxRuntime(remaining),
            seed=seed,
            collect_stats=False,
            display=False,
            initial_solution=initial,
        )
    notes.extend(dict.fromkeys(f"pyvrp warning: {' '.join(str(w.message).split())}" for w in caught))
    solve_seconds = time.perf_counter() - ts
    notes.append(f"pyvrp {res.num_iterations} iterations")
    if not res.is_feasible():
        return finish(
            prob,
            NAME,
            None,
            status=Status.NO_SOLUTION,
            t0=t0,
            solve_seconds=solve_seconds,
            translated=translated,
            untranslated=untranslated,
            notes=notes,
        )
    routes: list[list[int]] = [[] for _ in range(n)]
    for route in res.best.routes():
        routes[route.vehicle_type()] = [a.idx for a in route.schedule() if a.is_client()]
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
