r"""Set partitioning over robot routes: column generation and route enumeration (``"routes"``).

The time-extended problem of :mod:`formulations.exact` written over whole
routes instead of arcs.  A *route* ``r`` of robot ``i`` is a sequence of
distinct tasks (at most ``p``) the robot can execute in that order (finite
moves, hard deadlines met); its cost is the plan objective of that robot
alone,

.. math::

    c_r = \sum_{(a, b) \in r} K_{i a b} + \alpha_1 \sum_{b \in r} \mathrm{idle}_b
          + \alpha_2 \sum_{b \in r} \mathrm{late}_b - \sum_{b \in r} \rho_b ,

with completion times, idle and lateness as in (5.19)-(5.25) (completion
``max(arrival, t_min)``, the whole wait is idle).  With :math:`\lambda_r \in
\{0, 1\}`, :math:`a_{rb} = 1` when route ``r`` contains task ``b``:

.. math::

    \min \sum_r c_r \lambda_r \quad \text{s.t.} \quad
    \sum_r a_{rb} \lambda_r \le 1 \;\; (b = 1..m), \qquad
    \sum_{r \text{ of } i} \lambda_r \le 1 \;\; (i = 1..n)

(the empty route costs 0, so a robot may take none).  This is the MILP's
problem without the estimated lateness of *unscheduled* tasks (the thesis's
extension that charges a task no robot does as if the soonest robot took it
next): that term couples the robots' route ends and is not a sum over
routes.  It is non-negative, so the set-partitioning optimum :math:`z^*` is a
lower bound on the plan optimum, and when the plan that attains it charges
no estimate, the plan is optimal.

Algorithm (all in arrays; :func:`solve_routes`)
-----------------------------------------------
1. **Column generation** on the LP relaxation (HiGHS through
   :func:`scipy.optimize.linprog`).  With duals :math:`\pi_b \le 0` of the
   task rows and :math:`\mu_i \le 0` of the robot rows, the reduced cost of a
   route is :math:`\bar c_r = c_r - \sum_b \pi_b a_{rb} - \mu_i`; pricing looks
   for :math:`\bar c_r < 0` robot by robot with a forward labelling over
   route length (layer ``q`` holds routes of ``q`` tasks).  A label is (node,
   completion time ``t``, reduced cost so far ``c``, task bitmask); a label
   dominates another at the same node and length when its mask is a subset,
   ``t`` is not later and :math:`c - \alpha_1 t` is not larger (starting
   :math:`\delta` earlier costs at most :math:`\alpha_1 \delta` more idle
   later, and never more lateness).  Cheap heuristic rounds (dominance that
   ignores the masks, a few labels per node) run first; an *exact* round
   (dominance only between equal masks, pruned by the completion bound
   below) ends the loop: when it finds no negative route the LP value
   :math:`z_{LP}` is a proven lower bound.
2. **Completion bound** :math:`G_r(a, k)`: a lower bound on the reduced cost
   of at most ``r`` more tasks from node ``a`` starting in time bucket ``k``,
   by dynamic programming over (tasks left, node, time bucket) with
   revisits allowed (no masks) but moves ``b -> b`` excluded; each step's
   idle is bounded with the bucket's end, its lateness with its start.  A
   label with :math:`c + G < \mu_i` can still be extended into a negative
   route; the others are dropped.
3. **Upper bound**: the best of the initial routes and the restricted master
   solved as a MIP over the generated columns (``scipy.optimize.milp``).
4. **Route enumeration** (Baldacci, Christofides and Mingozzi 2008): every
   plan with objective at most ``UB`` uses only routes with
   :math:`\bar c_r \le UB - z_{LP}` (reduced costs are non-negative at the
   LP optimum and sum to at least ``obj - z_LP``).  They are enumerated with
   the same labelling (dominance between equal masks only, the cheapest
   route kept per robot and task set) and the set-partitioning MIP over them
   is solved exactly: its optimum is :math:`z^*`.

Limits: at most 62 tasks (masks are int64); supervisor requirements are not
modelled (the caller refuses them); a label layer above ``max_labels`` or the
time limit stops the proof and returns the incumbent with the best bound.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from formulations.circuit import route_objective
from formulations.model import ProblemArrays

__all__ = ["MAX_TASKS", "RoutesResult", "route_cost", "solve_routes"]

MAX_TASKS = 62
"""Most tasks :func:`solve_routes` accepts (route masks are int64 bitsets)."""

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]
Routes = list[list[int]]

_EPS = 1e-7
_BUCKETS = 200  # time buckets of the completion bound
_HEURISTIC_KEEP = (8, 64)  # labels per node in the heuristic rounds, in order
_COLUMNS_PER_LAYER = 20  # negative routes taken from one layer of one pricing
_EXACT_STOP = 20  # an exact round that already found this many routes stops early
_PRESOLVE_COLUMNS = 10_000  # HiGHS presolve for MIPs up to this many columns (see _Master.mip)
_FIRST_MIP_S = 10.0  # at most this long for the first MIP over the enumerated routes


@dataclass(frozen=True)
class RoutesResult:
    """What :func:`solve_routes` found.

    Attributes
    ----------
    routes : list of list of int
        Task indices per robot of the best plan (by the full objective).
    objective : float
        Its objective (:func:`formulations.circuit.route_objective`,
        including the estimated lateness of unscheduled tasks).
    bound : float or None
        Proven lower bound on the optimum (``None`` when column generation
        did not finish).
    proven : bool
        ``objective`` is optimal (within 1e-9 relative).
    lp_bound : float or None
        :math:`z_{LP}`, the LP value once column generation proved it.
    stats : dict
        Counts and seconds per phase (``columns``, ``iterations``,
        ``enumerated``, ``cg_s``, ``enum_s``, ``mip_s``, ``stopped``).
    """

    routes: Routes
    objective: float
    bound: float | None
    proven: bool
    lp_bound: float | None
    stats: dict[str, float | int | str] = field(default_factory=dict)


def route_cost(data: ProblemArrays, robot: int, route: Sequence[int]) -> float:
    """Cost :math:`c_r` of one route (module docstring); ``inf`` if it is infeasible.

    Parameters
    ----------
    data : ProblemArrays
        The problem.
    robot : int
        Robot index.
    route : sequence of int
        Task indices in execution order.

    Returns
    -------
    float
        Travel + idle and lateness penalties - revenue of the route alone.
    """
    t, prev, total = float(data.t_now), 0, 0.0
    for b in route:
        if not (math.isfinite(data.K[robot, prev, b]) and math.isfinite(data.E[robot, prev, b])):
            return math.inf
        arrival = t + float(data.E[robot, prev, b])
        done = max(arrival, float(data.t_min[b]))
        late = max(0.0, done - float(data.t_max[b]))
        if late > 1e-9 and data.hard_deadline[b]:
            return math.inf
        total += float(data.K[robot, prev, b]) + data.alpha_idle * (done - arrival) - float(data.revenue[b])
        if late > 0.0:
            total += data.alpha_late * late
        t, prev = done, b + 1
    return total


class _BudgetError(Exception):
    """Time limit or label limit reached inside a pricing round."""


def _bits(mask: IntArray, m: int) -> BoolArray:
    return ((mask[:, None] >> np.arange(m, dtype=np.int64)[None, :]) & 1).astype(bool)


def _pareto_equal_masks(node: IntArray, t: FloatArray, g: FloatArray, mask: IntArray) -> BoolArray:
    """Keep flags: per (node, mask), the labels no other beats in both ``t`` and ``g``."""
    keep = np.zeros(len(node), dtype=bool)
    if len(node) == 0:
        return keep
    order = np.lexsort((g, t, mask, node))
    ns, ms = node[order], mask[order]
    first = np.r_[True, (ns[1:] != ns[:-1]) | (ms[1:] != ms[:-1])]
    # a running minimum of g that restarts per group, exact: on integer ranks of
    # g, each group shifted below the previous one (ties count as dominated)
    rank = np.unique(g[order], return_inverse=True)[1].astype(np.int64).ravel()
    shifted = rank - np.cumsum(first) * (len(rank) + 1)
    running = np.minimum.accumulate(shifted)
    kept = first.copy()
    kept[1:] |= shifted[1:] < running[:-1]
    keep[order[kept]] = True
    return keep


def _pareto_any_mask(node: IntArray, t: FloatArray, g: FloatArray, c: FloatArray, per_node: int) -> BoolArray:
    """Heuristic keep flags: per node a ``(t, g)`` Pareto front ignoring masks, the ``per_node`` cheapest."""
    keep = np.zeros(len(node), dtype=bool)
    if len(node) == 0:
        return keep
    front = _pareto_equal_masks(node, t, g, np.zeros(len(node), dtype=np.int64))
    idx = np.flatnonzero(front)
    idx = idx[np.lexsort((c[idx], node[idx]))]
    nn = node[idx]
    starts = np.r_[True, nn[1:] != nn[:-1]]
    rank = np.arange(len(idx)) - np.maximum.accumulate(np.where(starts, np.arange(len(idx)), 0))
    keep[idx[rank < per_node]] = True
    return keep


class _Robot:
    """Per-robot arrays of the labelling."""

    def __init__(self, data: ProblemArrays, i: int) -> None:
        m = data.m
        self.data, self.index, self.m, self.p = data, i, m, data.horizon
        possible = data.possible[i].copy()
        possible[np.arange(1, m + 1), np.arange(m)] = False  # b -> b is never a move
        self.possible = possible
        self.K = np.where(possible, data.K[i], np.inf)
        self.E = np.where(possible, data.E[i], np.inf)
        finite_max = np.isfinite(data.t_max)
        self.hard = data.hard_deadline & finite_max
        self.tmax = np.where(finite_max, data.t_max, np.inf)

    def extend(
        self, node: IntArray, t: FloatArray, c: FloatArray, tc: FloatArray, mask: IntArray, prof: FloatArray
    ) -> tuple[IntArray, IntArray, FloatArray, FloatArray, FloatArray, IntArray]:
        """Every feasible one-task extension: (parent, task, done, reduced, true cost, mask)."""
        d = self.data
        li, b = np.nonzero(self.possible[node] & ~_bits(mask, self.m))
        arrival = t[li] + self.E[node[li], b]
        done = np.maximum(arrival, d.t_min[b])
        late = np.maximum(0.0, done - self.tmax[b])
        ok = ~(self.hard[b] & (late > 1e-9))
        step = self.K[node[li], b] + d.alpha_idle * (done - arrival) + d.alpha_late * late
        li, b, done, step = li[ok], b[ok], done[ok], step[ok]
        new_mask = mask[li] | (np.int64(1) << b.astype(np.int64))
        return li, b, done, c[li] + step - prof[b], tc[li] + step - d.revenue[b], new_mask

    def completion_bound(self, prof: FloatArray) -> tuple[FloatArray, float, float]:
        """``G[r, a, k]`` of the module docstring, with the buckets' origin and width."""
        d, m, p = self.data, self.m, self.p
        fin_e = self.E[np.isfinite(self.E)]
        span = p * (float(fin_e.max()) if fin_e.size else 1.0) + float(
            np.max(d.t_min, initial=d.t_now) - d.t_now
        )
        width = max(span / _BUCKETS, 1e-6)
        nb = _BUCKETS + 1
        lo = d.t_now + width * np.arange(nb)
        hi = lo + width
        hi[-1] = np.inf
        arr_lo = lo[None, :, None] + self.E[:, None, :]  # (m + 1, nb, m)
        arr_hi = hi[None, :, None] + self.E[:, None, :]
        with np.errstate(invalid="ignore"):
            idle = np.where(np.isfinite(arr_hi), np.maximum(0.0, d.t_min[None, None, :] - arr_hi), 0.0)
            done_lo = np.maximum(arr_lo, d.t_min[None, None, :])
            late = np.where(
                np.isfinite(self.tmax)[None, None, :] & np.isfinite(done_lo),
                np.maximum(0.0, done_lo - np.where(np.isfinite(self.tmax), self.tmax, 0.0)[None, None, :]),
                0.0,
            )
        step = self.K[:, None, :] + d.alpha_idle * idle + d.alpha_late * late - prof[None, None, :]
        step = np.where(self.hard[None, None, :] & (late > 1e-9), np.inf, step)
        with np.errstate(invalid="ignore"):
            k0 = np.where(np.isfinite(done_lo), np.floor((done_lo - d.t_now) / width), nb - 1)
        k0 = np.clip(k0, 0, nb - 1).astype(np.int64)
        k1 = np.minimum(k0 + 1, nb - 1)
        heads = np.broadcast_to(np.arange(1, m + 1)[None, None, :], k0.shape)
        G = np.zeros((p + 1, m + 1, nb))
        for r in range(1, p + 1):
            prev = G[r - 1]
            nxt = np.minimum(prev[heads, k0], prev[heads, k1])
            G[r] = np.minimum(0.0, np.min(step + nxt, axis=2, initial=0.0))
        return G, float(d.t_now), width

    def label(
        self,
        prof: FloatArray,
        mu: float,
        *,
        mode: str,
        per_node: int = 8,
        gap: float = 0.0,
        bound: tuple[FloatArray, float, float] | None = None,
        max_labels: int,
        deadline: float,
        clock: Callable[[], float],
    ) -> tuple[Routes, FloatArray]:
        """Run one labelling; returns routes and their true costs.

        ``mode``: ``"heuristic"`` (negative routes, mask-blind dominance),
        ``"exact"`` (negative routes, complete unless it stops early after
        finding enough) or ``"enumerate"`` (every route with reduced cost
        ``<= gap``, the cheapest per task set).
        """
        node = np.zeros(1, dtype=np.int64)
        t = np.full(1, float(self.data.t_now))
        c = np.zeros(1)
        tc = np.zeros(1)
        mask = np.zeros(1, dtype=np.int64)
        layers: list[tuple[IntArray, IntArray]] = []
        costs_by_layer: list[FloatArray] = []
        masks_by_layer: list[IntArray] = []
        found: list[tuple[int, IntArray]] = []
        n_found = 0
        limit = gap if mode == "enumerate" else -_EPS
        for q in range(self.p):
            if clock() > deadline:
                raise _BudgetError("time limit")
            li, b, done, nc, ntc, nmask = self.extend(node, t, c, tc, mask, prof)
            if bound is not None:
                G, origin, width = bound
                k = np.clip(np.floor((done - origin) / width), 0, G.shape[2] - 1).astype(np.int64)
                alive = nc + G[self.p - q - 1, b + 1, k] - mu <= limit + (
                    _EPS if mode == "enumerate" else 0.0
                )
                li, b, done, nc, ntc, nmask = (
                    li[alive],
                    b[alive],
                    done[alive],
                    nc[alive],
                    ntc[alive],
                    nmask[alive],
                )
            if len(li) > max_labels:
                raise _BudgetError(f"{len(li)} labels in one layer")
            if clock() > deadline:
                raise _BudgetError("time limit")
            nnode = b + 1
            g = nc - self.data.alpha_idle * done
            if mode == "heuristic":
                keep = _pareto_any_mask(nnode, done, g, nc, per_node)
            else:
                keep = _pareto_equal_masks(nnode, done, g, nmask)
            node, t, c, tc, mask, parent = nnode[keep], done[keep], nc[keep], ntc[keep], nmask[keep], li[keep]
            layers.append((node, parent))
            costs_by_layer.append(tc)
            masks_by_layer.append(mask)
            if mode == "enumerate":
                sel = np.flatnonzero(c - mu <= gap + _EPS)
            else:
                neg = np.flatnonzero(c - mu < -_EPS)
                sel = neg[np.argsort(c[neg], kind="stable")][:_COLUMNS_PER_LAYER]
            found.append((q, sel))
            n_found += len(sel)
            if len(node) == 0 or (mode == "exact" and n_found >= _EXACT_STOP):
                break
        # the true cost and mask of each found label, then back to task sequences
        picks = [(q, j) for q, sel in found for j in sel.tolist()]
        if mode == "enumerate" and picks:  # the cheapest route per task set
            q_of = np.concatenate([np.full(len(sel), q) for q, sel in found])
            j_of = np.concatenate([sel for _, sel in found])
            cost = np.concatenate(
                [tc_layer[sel] for (_, sel), tc_layer in zip(found, costs_by_layer, strict=True)]
            )
            msk = np.concatenate(
                [m_layer[sel] for (_, sel), m_layer in zip(found, masks_by_layer, strict=True)]
            )
            order = np.lexsort((cost, msk))
            first = np.r_[True, msk[order][1:] != msk[order][:-1]]
            chosen = order[first]
            picks = list(zip(q_of[chosen].tolist(), j_of[chosen].tolist(), strict=True))
        routes: Routes = []
        for q, j in picks:
            seq, qq, jj = [], q, j
            while qq >= 0:
                nd, par = layers[qq]
                seq.append(int(nd[jj]) - 1)
                jj, qq = int(par[jj]), qq - 1
            routes.append(seq[::-1])
        # the cost recomputed per route (not the label's running sum) keeps one float association
        return routes, np.array([route_cost(self.data, self.index, r) for r in routes], dtype=np.float64)


class _Master:
    """The restricted master: columns, their LP and MIP (HiGHS via scipy)."""

    def __init__(self, data: ProblemArrays) -> None:
        self.n, self.m = data.n, data.m
        self.robot: list[int] = []
        self.routes: Routes = []
        self.cost: list[float] = []
        self._index: dict[tuple[int, tuple[int, ...]], int] = {}

    def add(self, robot: int, route: Sequence[int], cost: float) -> bool:
        """Add a column; False when it is empty, infeasible or already there."""
        key = (robot, tuple(route))
        if not route or key in self._index or not math.isfinite(cost):
            return False
        self._index[key] = len(self.cost)
        self.robot.append(robot)
        self.routes.append(list(route))
        self.cost.append(cost)
        return True

    def column(self, robot: int, route: Sequence[int], cost: float) -> int | None:
        """Index of the column (added if new), or None for an empty or infeasible route."""
        self.add(robot, route, cost)
        return self._index.get((robot, tuple(route)))

    def _matrix(self, cols: Sequence[int]) -> object:
        from scipy.sparse import csc_matrix

        rows = np.concatenate([np.r_[self.routes[k], self.m + self.robot[k]] for k in cols]).astype(np.int64)
        lens = np.array([len(self.routes[k]) + 1 for k in cols], dtype=np.int64)
        idx = np.repeat(np.arange(len(cols)), lens)
        return csc_matrix((np.ones(len(rows)), (rows, idx)), shape=(self.m + self.n, len(cols)))

    def lp(self) -> tuple[float, FloatArray, FloatArray, FloatArray]:
        """LP value, task duals, robot duals (all <= 0) and the column values."""
        from scipy.optimize import linprog

        cols = list(range(len(self.cost)))
        if not cols:
            return 0.0, np.zeros(self.m), np.zeros(self.n), np.zeros(0)
        res = linprog(
            np.asarray(self.cost),
            A_ub=self._matrix(cols),
            b_ub=np.ones(self.m + self.n),
            bounds=(0, None),
            method="highs",
        )
        if res.status != 0:
            raise RuntimeError(f"restricted master LP failed: {res.message}")
        duals = np.minimum(0.0, np.asarray(res.ineqlin.marginals, dtype=np.float64))
        return float(res.fun), duals[: self.m], duals[self.m :], np.asarray(res.x, dtype=np.float64)

    def mip(self, cols: Sequence[int], time_limit: float | None) -> tuple[list[int], float, bool] | None:
        """Best 0/1 choice among ``cols``: (chosen columns, value, proven), or None."""
        from scipy.optimize import Bounds, LinearConstraint, milp

        if not cols:
            return [], 0.0, True
        # HiGHS 1.16 can stall for minutes, past its time limit, right after
        # presolving a wide set-packing model (28k columns); on a few thousand
        # columns its presolve makes the proof several times faster
        options: dict[str, float | bool] = {"presolve": len(cols) <= _PRESOLVE_COLUMNS}
        if time_limit is not None:
            options["time_limit"] = max(0.01, time_limit)
        res = milp(
            np.asarray([self.cost[k] for k in cols]),
            constraints=LinearConstraint(self._matrix(cols), -np.inf, 1.0),
            integrality=np.ones(len(cols)),
            bounds=Bounds(0, 1),
            options=options,
        )
        if res.x is None:
            return None
        chosen = [cols[k] for k in np.flatnonzero(res.x > 0.5).tolist()]
        return chosen, float(res.fun), bool(res.status == 0)

    def reduced_costs(self, cols: Sequence[int], pi: FloatArray, mu: FloatArray) -> FloatArray:
        """Reduced cost of each column in ``cols`` under the duals."""
        if not cols:
            return np.zeros(0)
        A = self._matrix(cols)
        duals = np.r_[pi, mu]
        priced = np.asarray(A.T @ duals, dtype=np.float64).ravel()  # type: ignore[attr-defined]
        return np.asarray([self.cost[k] for k in cols], dtype=np.float64) - priced

    def plan(self, chosen: Sequence[int]) -> Routes:
        routes: Routes = [[] for _ in range(self.n)]
        for k in chosen:
            routes[self.robot[k]] = list(self.routes[k])
        return routes


def solve_routes(
    data: ProblemArrays,
    *,
    initial: Sequence[Sequence[int]] = (),
    time_limit: float | None = None,
    max_labels: int = 400_000,
    clock: Callable[[], float] = time.perf_counter,
) -> RoutesResult:
    """Prove the optimum by column generation and route enumeration (module docstring).

    Parameters
    ----------
    data : ProblemArrays
        The problem (at most :data:`MAX_TASKS` tasks).
    initial : sequence of sequence of int
        Initial routes per robot (a feasible plan, e.g. from the local
        search); the first upper bound and the first columns.
    time_limit : float, optional
        Seconds on ``clock``; when it runs out the best plan so far is
        returned with the best proven bound (``None`` before the LP bound).
    max_labels : int
        Most labels one layer of a labelling may hold; beyond it the proof
        stops as on the time limit (a guard on memory and on the time
        between clock readings: the next layer's candidates are ``m`` times
        as many).
    clock : callable
        Time source in seconds.

    Returns
    -------
    RoutesResult
        The best plan, its objective, the bound and per-phase statistics.

    Raises
    ------
    ValueError
        More than :data:`MAX_TASKS` tasks, ``initial`` of the wrong length or
        with an infeasible route.
    """
    n, m = data.n, data.m
    if m > MAX_TASKS:
        raise ValueError(f"the routes method handles at most {MAX_TASKS} tasks, got {m}")
    start = [list(map(int, r)) for r in initial] if initial else [[] for _ in range(n)]
    if len(start) != n:
        raise ValueError(f"initial has {len(start)} routes for {n} robots")
    t0 = clock()
    deadline = math.inf if time_limit is None else t0 + time_limit
    stats: dict[str, float | int | str] = {"columns": 0, "iterations": 0, "enumerated": 0, "stopped": ""}
    robots = [_Robot(data, i) for i in range(n)]
    master = _Master(data)
    for i, r in enumerate(start):
        cost = route_cost(data, i, r)
        if not math.isfinite(cost):
            raise ValueError(f"initial route of robot {i} is infeasible: {r}")
        master.add(i, r, cost)
    for i in range(n):
        for b in np.flatnonzero(robots[i].possible[0]).tolist():
            master.add(i, [b], route_cost(data, i, [b]))

    best_routes = start
    best_obj = route_objective(data, start)
    bound: float | None = None
    lp_bound: float | None = None

    def result(proven: bool) -> RoutesResult:
        stats["columns"] = len(master.cost)
        return RoutesResult(best_routes, best_obj, bound, proven, lp_bound, dict(stats))

    def consider(routes: Routes) -> None:
        nonlocal best_routes, best_obj
        obj = route_objective(data, routes)
        if obj < best_obj - 1e-12:
            best_routes, best_obj = routes, obj

    def gap_to_incumbent() -> float:
        """UB - z_LP with UB the incumbent's set-partitioning value (no estimates)."""
        incumbent = sum(route_cost(data, i, r) for i, r in enumerate(best_routes))
        return incumbent - z + 1e-9 * max(1.0, abs(z))

    # 1. column generation: heuristic rounds, then exact rounds until none is negative
    modes = [*(("heuristic", k) for k in _HEURISTIC_KEEP), ("exact", 0)]
    level = 0
    try:
        while True:
            stats["iterations"] = int(stats["iterations"]) + 1
            z, pi, mu, _ = master.lp()
            prof = data.revenue + pi
            mode, keep = modes[level]
            added = 0
            bounds = [rb.completion_bound(prof) if mode == "exact" else None for rb in robots]
            for i, rb in enumerate(robots):
                routes, costs = rb.label(
                    prof,
                    float(mu[i]),
                    mode=mode,
                    per_node=keep,
                    bound=bounds[i],
                    max_labels=max_labels,
                    deadline=deadline,
                    clock=clock,
                )
                added += sum(master.add(i, r, float(cst)) for r, cst in zip(routes, costs, strict=True))
            if added:
                level = 0
            elif mode == "exact":
                break
            else:
                level += 1
    except _BudgetError as stop:
        stats["stopped"] = f"column generation: {stop}"
        stats["cg_s"] = clock() - t0
        return result(False)
    lp_bound = bound = z
    stats["cg_s"] = clock() - t0

    # 2. an upper bound from the generated columns
    left = deadline - clock()
    share = None if time_limit is None else max(0.01, min(0.1 * time_limit, left / 2))
    got = master.mip(list(range(len(master.cost))), share)
    if got is not None:
        consider(master.plan(got[0]))
    if best_obj <= z + 1e-9 * max(1.0, abs(z)):
        bound = best_obj
        return result(True)

    # 3. every route within the gap, then the exact MIP over them
    gap = gap_to_incumbent()
    t1 = clock()
    try:
        cols: list[int] = []
        for i, rb in enumerate(robots):  # the duals of the last (exact) round, and its bounds
            routes, costs = rb.label(
                prof,
                float(mu[i]),
                mode="enumerate",
                gap=gap,
                bound=bounds[i],
                max_labels=max_labels,
                deadline=deadline,
                clock=clock,
            )
            cols += [
                k
                for r, cst in zip(routes, costs, strict=True)
                if (k := master.column(i, r, float(cst))) is not None
            ]
    except _BudgetError as stop:
        stats["stopped"] = f"enumeration: {stop}"
        stats["enum_s"] = clock() - t1
        return result(False)
    # the incumbent stays representable
    incumbent_cols = [master.column(i, r, route_cost(data, i, r)) for i, r in enumerate(best_routes)]
    cols = sorted(set(cols) | {k for k in incumbent_cols if k is not None})
    stats["enumerated"] = len(cols)
    stats["enum_s"] = clock() - t1
    # 4. the MIP over the enumerated routes: a short first run finds a better
    # plan (it usually finds the optimum), the routes beyond the smaller gap go,
    # and the final run proves it
    t2 = clock()
    red = master.reduced_costs(cols, pi, mu)
    for stage in ("first", "final"):
        left = deadline - clock()
        if left <= 0:
            stats["stopped"] = "MIP: time limit"
            return result(False)
        gap = gap_to_incumbent()
        within = {k for k, rc in zip(cols, red.tolist(), strict=True) if rc <= gap + _EPS}
        incumbent_cols = [master.column(i, r, route_cost(data, i, r)) for i, r in enumerate(best_routes)]
        subset = sorted(within | {k for k in incumbent_cols if k is not None})
        share = min(left / 3, _FIRST_MIP_S) if stage == "first" else (None if time_limit is None else left)
        got = master.mip(subset, share)
        if got is not None:
            consider(master.plan(got[0]))
        if stage == "final":
            stats["mip_s"] = clock() - t2
            stats["final_columns"] = len(subset)
            if got is None or not got[2]:
                stats["stopped"] = "final MIP: time limit"
                return result(False)
            bound = max(z, got[1])
    return result(best_obj <= bound + 1e-9 * max(1.0, abs(bound)))
