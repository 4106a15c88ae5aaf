"""Route local search over a circuit model, for CP-SAT solution hints.

:func:`heuristic_routes` builds routes for a :class:`~formulations.circuit.CircuitModel`
by iterated first-improvement descent.  It reads the model's variable domains (moves,
reachable tasks and visits fixed by hard commands) and prices routes with the library
objective through :mod:`formulations.schedule` (:class:`~formulations.schedule.RouteTiming`:
its walk route by route, its estimate for the tasks left out).
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from formulations.base import Routes
from formulations.schedule import RouteTiming

if TYPE_CHECKING:  # the model module imports this one (heuristic_routes) at run time
    from formulations.circuit import CircuitModel

__all__ = ["heuristic_routes"]

IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


class _RouteSearch:
    """Local search over routes for solution hints (:func:`heuristic_routes`).

    Moves: insert, drop, relocate and swap tasks (also against unscheduled
    ones), reverse a segment, exchange two routes' tails, move a segment of
    two or three tasks.  The moves respect the model's variable domains (possible moves, reachable
    tasks, arcs and visits fixed to zero or one by hard commands), the cap
    ``p`` and hard deadlines; tasks whose ``v`` is fixed to 1 are pursued
    with a large penalty until they are scheduled.  The objective is the
    library objective (:mod:`formulations.schedule`), evaluated route by route.
    """

    def __init__(self, model: CircuitModel, budget: int, deadline: float = math.inf) -> None:
        self.budget = budget  # move evaluations left
        self.deadline = deadline  # time.perf_counter() value
        d = model.data
        n, m = d.n, d.m
        self.n, self.m, self.p = n, m, d.horizon
        lo, hi = _fixed_by_rows(model)
        ok = np.zeros((n, m + 1, m), dtype=bool)
        a0 = model.arc_start
        live = hi[a0 : a0 + model.arc_robot.size] >= 1
        into = live & (model.arc_head > 0)
        ok[model.arc_robot[into], model.arc_tail[into], model.arc_head[into] - 1] = True
        y = model.col_block("y")
        ok &= (hi[y.start : y.stop].reshape(n, m) >= 1)[:, None, :]
        v = model.col_block("v")
        must = lo[v.start : v.stop] >= 1
        given: BoolArray = lo[y.start : y.stop].reshape(n, m) >= 1  # a task fixed to a robot is no other's
        taken = np.asarray(given.any(axis=0), dtype=bool)
        ok &= (~taken[None, :] | given)[:, None, :]
        self.must = np.flatnonzero(must | taken).tolist()
        self.K = np.where(ok, d.K, np.inf).tolist()
        self.E = np.where(d.possible, d.E, 0.0).tolist()
        self.Ea = np.where(d.possible, d.E, np.inf).tolist()
        self.timing = RouteTiming.of(d)
        self.late = np.flatnonzero(np.isfinite(d.t_max)).tolist() if d.alpha_late != 0.0 else []
        finite = d.K[d.possible]
        self.big = 1e3 * (1.0 + float(np.abs(finite).sum()) + float(np.abs(d.revenue).sum()))

    def route(self, i: int, route: Sequence[int]) -> tuple[float, int, float]:
        """``(cost, end row, end time)`` of robot ``i``'s route; cost ``inf`` if not allowed."""
        return self.timing.walk(self.K[i], self.E[i], route, stop=True)

    def extra(self, info: list[tuple[float, int, float]], scheduled: set[int]) -> float:
        """Estimated lateness of unscheduled tasks plus the penalty of missing fixed ones."""
        out = self.big * sum(1 for j in self.must if j not in scheduled)
        todo = [j for j in self.late if j not in scheduled]
        if todo:
            rows = [r for _, r, _ in info]
            ends = [t for _, _, t in info]
            out += self.timing.estimate(self.Ea, rows, ends, todo)
        return out

    def total(self, routes: list[list[int]]) -> tuple[float, list[tuple[float, int, float]]]:
        info = [self.route(i, r) for i, r in enumerate(routes)]
        sched = {j for r in routes for j in r}
        return sum(c for c, _, _ in info) + self.extra(info, sched), info

    def descend(self, routes: list[list[int]]) -> tuple[list[list[int]], float]:
        """First-improvement descent over the moves of the class docstring.

        A move changes one or two routes; only those are re-evaluated.
        """
        best, info = self.total(routes)
        timed = bool(self.late) or bool(self.must)
        improved = True
        while improved:
            improved = False
            base = sum(c for c, _, _ in info)
            for change in self._moves(routes):
                self.budget -= 1
                if self.budget < 0 or (self.budget % 1024 == 0 and time.perf_counter() > self.deadline):
                    self.budget = -1
                    return routes, best
                val = base
                new = {}
                for i, r in change.items():
                    new[i] = self.route(i, r)
                    val += new[i][0] - info[i][0]
                if val == math.inf:
                    continue
                if timed:
                    inf2 = [new.get(i, info[i]) for i in range(self.n)]
                    cand = [change.get(i, routes[i]) for i in range(self.n)]
                    val += self.extra(inf2, {j for r in cand for j in r})
                if val < best - 1e-9:
                    for i, r in change.items():
                        routes[i] = r
                        info[i] = new[i]
                    best = val
                    improved = True
                    break
        return routes, best

    def _moves(self, routes: list[list[int]]) -> Iterator[dict[int, list[int]]]:
        n, p = self.n, self.p
        sched = {j for r in routes for j in r}
        free = [j for j in range(self.m) if j not in sched]
        for j in free:  # insert an unscheduled task
            for i in range(n):
                r = routes[i]
                if len(r) < p:
                    for k in range(len(r) + 1):
                        yield {i: r[:k] + [j] + r[k:]}
        for i in range(n):  # drop, relocate
            r = routes[i]
            for k in range(len(r)):
                j = r[k]
                rest = r[:k] + r[k + 1 :]
                yield {i: rest}
                for k2 in range(len(rest) + 1):
                    if k2 != k:
                        yield {i: rest[:k2] + [j] + rest[k2:]}
                for i2 in range(n):
                    r2 = routes[i2]
                    if i2 != i and len(r2) < p:
                        for k2 in range(len(r2) + 1):
                            yield {i: rest, i2: r2[:k2] + [j] + r2[k2:]}
        for i in range(n):  # swap two scheduled tasks, or a scheduled one with an unscheduled one
            r = routes[i]
            for k in range(len(r)):
                for k2 in range(k + 1, len(r)):
                    out = list(r)
                    out[k], out[k2] = out[k2], out[k]
                    yield {i: out}
                for i2 in range(i + 1, n):
                    r2 = routes[i2]
                    for k2 in range(len(r2)):
                        yield {i: r[:k] + [r2[k2]] + r[k + 1 :], i2: r2[:k2] + [r[k]] + r2[k2 + 1 :]}
                for j in free:
                    yield {i: r[:k] + [j] + r[k + 1 :]}
        for i in range(n):  # reverse a segment of one route
            r = routes[i]
            for a in range(len(r)):
                for b in range(a + 2, len(r) + 1):
                    yield {i: r[:a] + r[a:b][::-1] + r[b:]}
        for i in range(n):  # exchange route tails (2-opt*)
            r = routes[i]
            for i2 in range(i + 1, n):
                r2 = routes[i2]
                for a in range(len(r) + 1):
                    for b in range(len(r2) + 1):
                        if (a, b) != (len(r), len(r2)) and a + len(r2) - b <= p and b + len(r) - a <= p:
                            yield {i: r[:a] + r2[b:], i2: r2[:b] + r[a:]}
        for i in range(n):  # move a segment of two or three tasks
            r = routes[i]
            for length in (2, 3):
                for a in range(len(r) - length + 1):
                    seg = r[a : a + length]
                    rest = r[:a] + r[a + length :]
                    for i2 in range(n):
                        r2 = rest if i2 == i else routes[i2]
                        if i2 != i and len(r2) + length > p:
                            continue
                        for k in range(len(r2) + 1):
                            if i2 == i:
                                if k != a:
                                    yield {i: r2[:k] + seg + r2[k:]}
                            else:
                                yield {i: rest, i2: r2[:k] + seg + r2[k:]}


def _fixed_by_rows(model: CircuitModel) -> tuple[IntArray, IntArray]:
    """Domains of ``x`` with hard one-entry requirement rows (forbid, exclude, assign) applied."""
    lo, hi = model.x_lo.copy(), model.x_hi.copy()
    lengths = np.diff(model.req_indptr)
    for r in np.flatnonzero((lengths == 1) & (model.req_slack_col < 0)).tolist():
        k = int(model.req_indptr[r])
        col, coef = int(model.req_index[k]), int(model.req_coef[k])
        if coef != 1 or model.x_scale[col] != 1:
            continue
        if math.isfinite(model.req_lo[r]):
            lo[col] = max(lo[col], int(math.ceil(model.req_lo[r])))
        if math.isfinite(model.req_hi[r]):
            hi[col] = min(hi[col], int(math.floor(model.req_hi[r])))
    return lo, hi


def heuristic_routes(
    model: CircuitModel,
    *,
    seed: int = 0,
    kicks: int = 0,
    budget: int = 200_000,
    seconds: float | None = None,
) -> Routes:
    """A good plan for ``model`` by iterated local search, for solution hints.

    Parameters
    ----------
    model : CircuitModel
        The model; its variable domains (commands fixed as bounds) are respected.
    seed : int
        Seed of the perturbations (the result is deterministic).
    kicks : int
        Perturbation rounds after the first descent (each removes three
        random tasks and descends again).
    budget : int
        Most move evaluations in all (a deterministic work limit).
    seconds : float, optional
        Wall-clock limit as well (the result then depends on the machine's speed).

    Returns
    -------
    list of list of int
        Routes per robot (possibly violating commands the search does not model,
        such as groups or slot limits; a hint need not be feasible).
    """
    limit = math.inf if seconds is None else time.perf_counter() + seconds
    search = _RouteSearch(model, budget, limit)
    routes, best = search.descend([[] for _ in range(search.n)])
    rng = np.random.default_rng(seed)
    for _ in range(kicks):
        if search.budget <= 0:
            break
        trial = [list(r) for r in routes]
        sched = [(i, k) for i, r in enumerate(trial) for k in range(len(r))]
        if not sched:
            break
        picks = rng.choice(len(sched), size=min(len(sched), 3), replace=False)
        for q in sorted(picks.tolist(), key=lambda q: -sched[q][1]):
            i, k = sched[q]
            del trial[i][k]
        trial, val = search.descend(trial)
        if val < best - 1e-9:
            routes, best = trial, val
    return routes
