"""PyVRP (0.14, hybrid genetic / iterated local search) as a peer solver.

Model mapping
-------------
Locations (:func:`tasking.planning.peers.base.node_matrix`): tasks ``0 .. m-1``
(clients), robot ``r``'s start ``m + r`` (its own start depot), one dummy end
depot ``m + n``; every edge into the end depot costs 0 and takes 0 time, so
routes are open.  The :class:`pyvrp.ProblemData` is built directly from
numpy matrices.  All data are integers (:mod:`tasking.planning.peers.base`: times x
1000, costs x ``1000 q``).

- **Per-robot costs, shared per class**: one vehicle type per robot
  (``num_available = 1``, its start depot, the end depot) and one routing
  profile per robot class (:class:`tasking.planning.peers.base.PeerProblem`: equal
  task-to-task costs and times) and set of bans after a task (forbid,
  exclude sequence).  A profile's ``(m + n + 1)^2`` distance and duration
  matrices hold every robot's start row, so the memory is ``profiles x (m +
  n)^2``, not ``robots x (m + n)^2``; the dense per-robot arrays are never
  built.
- **Optional tasks with prizes**: ``required = False`` and ``prize`` =
  revenue (+ the lateness estimate from the starts, see
  :mod:`tasking.planning.peers.base`); PyVRP's cost is then the library objective plus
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

Hard supervisor commands (resolved by ``tasking.commands.application.prepare`` exactly as for
the MILP):

- forbid / interrupt: every edge into the task is ruled out in that robot's
  profile;
- assign: the client is required, and ruled out for the other robots; with
  ``within_first = 1`` and one robot, every other edge out of that robot's
  start is ruled out; a deadline becomes the client's ``tw_late``;
- exclude sequence: the edge is ruled out in that robot's profile.

The solve runs in four steps, each a function: :func:`translate` (the
prepared problem to PyVRP's terms, :class:`Translation`), :func:`build` (the
:class:`pyvrp.ProblemData` and the initial solution), :func:`search`
(``pyvrp.solve``) and :func:`extract` (routes to a :class:`PeerResult`);
:mod:`tasking.planning.peers.ortools_routing` has the same four.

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
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from formulations.requirements import AssignReq, ExcludeReq, ForbidReq, GroupReq, RouteLimitReq
from tasking.plan import Status
from tasking.planning.peers.base import (
    TIME_SCALE,
    Bans,
    IntArray,
    PeerProblem,
    PeerResult,
    finish,
    node_matrix,
    profiles,
    start_indices,
    vehicle_classes,
)

__all__ = ["NAME", "SOFT_DUE", "Translation", "build", "extract", "search", "solve_pyvrp", "translate"]

NAME = "pyvrp"

SOFT_DUE: Literal["hard", "ignore"] = "hard"
"""How a soft ``t_max`` is passed to PyVRP, which has hard time windows only."""

_INT_MAX = np.iinfo(np.int64).max


@dataclass(frozen=True)
class Translation:
    """The prepared problem in PyVRP's terms (step 1 of 4).

    Attributes
    ----------
    prob : PeerProblem
        The problem translated.
    early, late : ndarray of int64, shape (m,)
        Clients' time windows.
    required : ndarray of bool, shape (m,)
        Clients that must be visited (assignments).
    distances, durations : tuple of ndarray of int64, each (m + n + 1, m + n + 1)
        One distance and one duration matrix per routing profile.
    profile_of : tuple of int
        Each robot's profile.
    tw_late, max_distance : tuple of int
        Each robot's shift end and travel budget.
    duration_cost : int
        PyVRP's cost per unit of route duration (the idle cost, when it folds in).
    start : list of list of int, optional
        Initial routes (task indices per robot).
    translated : tuple of str
        Hard commands expressed.
    untranslated : tuple of (str, str)
        Hard commands not expressed, with why.
    notes : tuple of str
        What the translation approximated.
    """

    prob: PeerProblem
    early: IntArray
    late: IntArray
    required: np.ndarray[Any, np.dtype[np.bool_]]
    distances: tuple[IntArray, ...]
    durations: tuple[IntArray, ...]
    profile_of: tuple[int, ...]
    tw_late: tuple[int, ...]
    max_distance: tuple[int, ...]
    duration_cost: int
    start: list[list[int]] | None
    translated: tuple[str, ...]
    untranslated: tuple[tuple[str, str], ...]
    notes: tuple[str, ...]


def solve_pyvrp(
    prob: PeerProblem,
    *,
    time_limit: float,
    seed: int = 0,
    start: Mapping[str, Sequence[str]] | None = None,
    t0: float | None = None,
) -> PeerResult:
    """Solve the prepared problem with PyVRP: translate, build, search, extract.

    Parameters
    ----------
    prob : PeerProblem
        From :func:`tasking.planning.peers.base.build_problem`.
    time_limit : float
        Seconds for build and search together.
    seed : int
        PyVRP's random seed.
    start : mapping robot id -> task ids, optional
        Initial routes (``initial_solution``).
    t0 : float, optional
        ``time.perf_counter()`` when the request started (default: now).
    """
    t0 = time.perf_counter() if t0 is None else t0
    tr = translate(prob, start)
    if prob.m == 0:
        return extract(tr, [[] for _ in range(prob.n)], t0=t0, solve_seconds=0.0)
    data, initial = build(tr)
    remaining = max(0.05, time_limit - (time.perf_counter() - t0))
    ts = time.perf_counter()
    routes, notes = search(data, initial, time_limit=remaining, seed=seed)
    return extract(tr, routes, t0=t0, solve_seconds=time.perf_counter() - ts, notes=notes)


def translate(prob: PeerProblem, start: Mapping[str, Sequence[str]] | None = None) -> Translation:
    """Step 1: the hard commands, time windows and matrices in PyVRP's terms (module docstring)."""
    n, m, p = prob.n, prob.m, prob.p
    notes: list[str] = []
    start_idx = None
    if start is not None:
        start_idx, notes = start_indices(prob, start)
    translated: list[str] = []
    untranslated: list[tuple[str, str]] = []
    bans = Bans.none(n, m)
    required = np.zeros(m, dtype=np.bool_)
    limits: list[RouteLimitReq] = []
    for req in prob.requirements:
        if isinstance(req, ForbidReq):
            bans.into[req.robots, req.tasks] = True  # pairs (robots[q], tasks[q])
        elif isinstance(req, AssignReq):
            required[req.task] = True
            others = np.setdiff1d(np.arange(n), np.array(req.robots, dtype=np.int64))
            bans.into[others, req.task] = True
            w = req.within_first
            if w is not None and w < p:
                if w == 1 and len(req.robots) == 1:
                    r = req.robots[0]
                    keep = bans.start[r, req.task]
                    bans.start[r, :] = True
                    bans.start[r, req.task] = keep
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
            for r, a, b in zip(
                np.atleast_1d(req.robots).tolist(),
                np.atleast_1d(req.a).tolist(),
                np.atleast_1d(req.b).tolist(),
                strict=True,
            ):
                bans.ban_move(r, a + 1, b)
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
    bans.into[:, hopeless] = True  # no completion time meets both bounds: the task cannot be done
    late = np.where(hopeless, early, late)
    of, rep = profiles(prob, bans)

    duration_cost = 0
    dist_start, dist_between = prob.cost_start, prob.cost_between
    if prob.waits and prob.idle_coef > 0:
        s_start = prob.cost_start - prob.idle_coef * prob.dur_start
        s_between = prob.cost_between - prob.idle_coef * prob.dur_between
        if _usable_min(prob, bans, rep, s_start, s_between) >= -prob.idle_coef:
            dist_start, dist_between = np.maximum(s_start, 0), np.maximum(s_between, 0)
            duration_cost = prob.idle_coef
        else:
            notes.append("idle cost left out: some move costs less than alpha_idle times its duration")
    H = prob.time_bound
    top = prob.finite_max(dist_start, dist_between)
    big_d = int(10 * (p + 1) * (top + int(prob.prize.max(initial=0)) + 1))
    big_t = 2 * H + 1
    pairs = [
        np.stack(
            [
                node_matrix(prob, bans, r, dist_start, dist_between, big_d),
                node_matrix(prob, bans, r, prob.dur_start, prob.dur_between, big_t),
            ]
        )
        for r in rep
    ]
    distinct, prof_of_rep = vehicle_classes(pairs)  # profiles with equal matrices share one
    del pairs
    # route limits: the shift end bounds the end depot's arrival (moves to it are free), and the
    # travel budget is PyVRP's maximum distance when the distance is the travel cost itself
    tw_late_of = [H] * n
    max_dist = [_MAX_DISTANCE] * n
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
    return Translation(
        prob=prob,
        early=early,
        late=late,
        required=required,
        distances=tuple(a[0] for a in distinct),
        durations=tuple(a[1] for a in distinct),
        profile_of=tuple(prof_of_rep[int(of[r])] for r in range(n)),
        tw_late=tuple(tw_late_of),
        max_distance=tuple(max_dist),
        duration_cost=duration_cost,
        start=start_idx,
        translated=tuple(translated),
        untranslated=tuple(untranslated),
        notes=tuple(notes),
    )


_MAX_DISTANCE = np.iinfo(np.int64).max
"""PyVRP's default (unbounded) ``max_distance``."""


def _usable_min(prob: PeerProblem, bans: Bans, rep: list[int], start: IntArray, between: IntArray) -> int:
    """Smallest value over the moves some robot may use (possible and not banned); 0 if none."""
    out = 0
    bad_s = ~prob.ok_start | bans.into | bans.start
    if (~bad_s).any():
        out = min(out, int(start[~bad_s].min()))
    for r in rep:
        c = int(prob.class_of[r])
        ok = prob.ok_between[c] & ~bans.into[r][None, :]
        for a, b in bans.moves.get(r, ()):
            if a > 0:
                ok[a - 1, b] = False
        if ok.any():
            out = min(out, int(between[c][ok].min()))
    return out


def build(tr: Translation) -> tuple[Any, Any]:
    """Step 2: the :class:`pyvrp.ProblemData` and the initial solution (``None`` without a start)."""
    import pyvrp

    prob = tr.prob
    n, m, p = prob.n, prob.m, prob.p
    locations = [pyvrp.Location(0.0, 0.0) for _ in range(m + n + 1)]
    clients = [
        pyvrp.Client(
            location=j,
            delivery=[1],
            tw_early=int(tr.early[j]),
            tw_late=int(tr.late[j]),
            prize=int(prob.prize[j]),
            required=bool(tr.required[j]),
            name=prob.instance.tasks[j].id,
        )
        for j in range(m)
    ]
    depots = [pyvrp.Depot(location=m + r, name=prob.instance.robots[r].id) for r in range(n)]
    depots.append(pyvrp.Depot(location=m + n, name="end"))
    vehicle_types = [
        pyvrp.VehicleType(
            num_available=1,
            capacity=[p],
            start_depot=r,
            end_depot=n,
            tw_early=prob.t_now,
            tw_late=tr.tw_late[r],
            max_distance=tr.max_distance[r],
            start_late=prob.t_now,
            unit_distance_cost=1,
            unit_duration_cost=tr.duration_cost,
            profile=tr.profile_of[r],
            name=prob.instance.robots[r].id,
        )
        for r in range(n)
    ]
    matrices: tuple[Any, Any] = (list(tr.distances), list(tr.durations))
    data = pyvrp.ProblemData(
        locations=locations,
        clients=clients,
        depots=depots,
        vehicle_types=vehicle_types,
        distance_matrices=matrices[0],
        duration_matrices=matrices[1],
    )
    initial = None
    if tr.start is not None:
        routes0 = [pyvrp.Route(data, route, r) for r, route in enumerate(tr.start) if route]
        initial = pyvrp.Solution(data, routes0)
    return data, initial


def search(
    data: Any, initial: Any, *, time_limit: float, seed: int
) -> tuple[list[list[int]] | None, list[str]]:
    """Step 3: ``pyvrp.solve`` for ``time_limit`` seconds; routes per vehicle (``None`` if infeasible)."""
    import pyvrp
    from pyvrp.stop import MaxRuntime

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # PyVRP warns e.g. when a penalty hits its bound: keep it
        res = pyvrp.solve(
            data,
            MaxRuntime(time_limit),
            seed=seed,
            collect_stats=False,
            display=False,
            initial_solution=initial,
        )
    notes = list(dict.fromkeys(f"pyvrp warning: {' '.join(str(w.message).split())}" for w in caught))
    notes.append(f"pyvrp {res.num_iterations} iterations")
    if not res.is_feasible():
        return None, notes
    routes: list[list[int]] = [[] for _ in range(data.num_vehicle_types)]
    for route in res.best.routes():
        routes[route.vehicle_type()] = [a.idx for a in route.schedule() if a.is_client()]
    return routes, notes


def extract(
    tr: Translation,
    routes: list[list[int]] | None,
    *,
    t0: float,
    solve_seconds: float,
    notes: Sequence[str] = (),
) -> PeerResult:
    """Step 4: the routes (task indices per robot; ``None``: none feasible) as a :class:`PeerResult`."""
    return finish(
        tr.prob,
        NAME,
        routes,
        status=Status.FEASIBLE if routes is not None else Status.NO_SOLUTION,
        t0=t0,
        solve_seconds=solve_seconds,
        translated=tr.translated,
        untranslated=tr.untranslated,
        notes=[*tr.notes, *notes],
    )
