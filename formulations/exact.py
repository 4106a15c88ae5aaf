r"""Exact layered arc-flow formulation (the library default, ``"exact"``).

Notation as in the thesis, section 5.3.4: robots :math:`i \in R`
(``0..n-1``), tasks :math:`j \in Q` (``0..m-1``), configuration ``0`` is a
robot's current one and configuration ``a + 1`` is "after task a";
:math:`\kappa_{i a b}` = ``K[i, a, b]``, :math:`\eta_{i a b}` = ``E[i, a, b]``
(``a`` a configuration), planning horizon ``p``.

Variables
---------
- ``f1[i, b]`` binary: task ``b`` is robot ``i``'s first task (layer 1).
- ``f[k, i, a, b]`` binary, ``k = 2..p`` (stored at ``k - 2``): robot ``i``
  does ``b`` as its k-th task right after task ``a`` (``a != b``).
- ``v[b]`` in [0, 1]: task ``b`` is scheduled (integral by (X1)).

A move that is impossible (infinite cost or time) and every self-move
``a -> a`` is a column fixed to zero with no coefficient in any row.

Assignment and sequencing (replace (5.1)-(5.9))
-----------------------------------------------
(X1) :math:`\sum_i f1_{ib} + \sum_{k,i,a} f_{kiab} - v_b = 0` for all b:
     each task at most once, on one robot, in one slot (fixes defect (c):
     (5.3) as ">=" with self-pairs :math:`z_{ijj}` let a task repeat).
(X2) :math:`\sum_b f1_{ib} \le 1` for all i: one first task per robot.
(X3) :math:`\sum_b f_{kiab} \le \text{in}_{k-1}(i, a)` for all k, i, a,
     where :math:`\text{in}_1(i,a) = f1_{ia}` and
     :math:`\text{in}_{k}(i,a) = \sum_{c} f_{kica}`: a robot leaves ``a`` in
     layer k only if it entered ``a`` in layer k-1.  Layers make subtours
     impossible and cap every route at p tasks ((5.2), (5.6), (5.7)).
(X4) symmetry breaking: for robots with identical K, E (in index order),
     task count of ``i`` >= task count of the next identical robot.

Objective (replaces (5.25))
---------------------------
:math:`\sum \kappa_{i0b} f1_{ib} + \sum \kappa_{i,a+1,b} f_{kiab}
- \sum_b \rho_b v_b + \alpha_1 \sum_b w_b + \alpha_2 \sum_b l_b`.

Timing (only built when the data make it matter)
------------------------------------------------
Completion times :math:`\bar t_b \in [t_{\min,b}, T_{hi}]` exist when a task
has a finite ``t_max`` (lateness, estimates or a hard deadline) or may have
to wait (idle).  Bounds derived from the data (fixes defect (b): the
thesis's :math:`M = t_{now} + \rho_j n p` is not a bound on times):
:math:`T_{ub} = \max(t_{now}, \max_j t_{\min,j}) + p\,\eta_{\max}` bounds
every completion of a schedule of at most p tasks in which every task
completes as early as it can (an optimal schedule can always be taken so),
and :math:`T_{hi} = T_{ub} + \eta_{\max}` also bounds the estimates below.

(T1) :math:`\bar t_b \ge \sum_i (t_{now} + \eta_{i0b}) f1_{ib}`.
(T2) :math:`\bar t_b \ge \bar t_a + \eta_{i,a+1,b} - M_{iab}(1 - z_{iab})`
     with :math:`z_{iab} = \sum_k f_{kiab}` and
     :math:`M_{iab} = T_{hi} + \eta_{i,a+1,b} - t_{\min,b}`.
     With the bound :math:`\bar t_b \ge t_{\min,b}` a task never completes
     before ``t_min`` (fixes defect (a): (5.11) with (5.15) allowed
     completion at (arrival + t_min)/2 and charged half the wait).
(W)  idle :math:`w_b \ge \bar t_b - \text{arrival}_b` through the same
     predecessor arcs, big-M relaxed when the arc is unused, so the whole
     wait is charged.  Built when :math:`\alpha_1 > 0` and some task has a
     ``t_min`` above its earliest possible arrival, and then for *every*
     task: completion times are only bounded below, so a wait that is free
     at one task could otherwise be hidden by completing its predecessor
     late.
(L)  lateness :math:`l_b \ge \bar t_b - t_{\max,b}`, :math:`l_b \ge 0` for
     finite ``t_max`` with :math:`\alpha_2 > 0`.
(H)  hard deadline :math:`\bar t_b \le t_{\max,b} + (T_{hi} - t_{\max,b})(1 - v_b)`,
     thesis (5.28).

Precedences (``PrecedeReq``, rows (P1)-(P2) of :mod:`formulations.requirements`)
couple completion times across schedules: the robot doing the later task
waits, and since its completion is only bounded below the wait shows in
(W), which is then built for every task whenever :math:`\alpha_1 > 0`; the
bounds :math:`T_{ub}, T_{hi}` grow to cover chains of waits
(:func:`time_bounds`).

Unscheduled tasks (defect (d): replaces (5.18)-(5.24))
-------------------------------------------------------
For a task ``b`` with finite ``t_max`` that is left out, :math:`\bar t_b`
is the time it would complete if appended to the route of the robot that
could reach it soonest, counting only robots whose last configuration has
a possible move to ``b`` (the thesis's estimate took a max over all of a
robot's tasks and 0 for a robot with an empty schedule).  With ``e[i, c]``
= 1 when robot i's route ends in configuration c (``e[i,0]`` for an empty
route):

(E1) :math:`e_{i0} + \sum_b f1_{ib} = 1`,
     :math:`e_{i,a+1} = \text{in}(i, a) - \text{out}(i, a)`.
(E2) :math:`\hat t_{ib} \ge \bar t_c + \eta_{icb} - M(1 - e_{ic})` for every
     possible move (c = 0 uses :math:`t_{now}` instead of a time variable).
(E3) :math:`\sum_i d_{ib} + u_b + v_b = 1`;
     :math:`d_{ib} \le \sum_{c \text{ reaches } b} e_{ic}`;
     :math:`u_b + \sum_{c \text{ reaches } b} e_{ic} \le 1` for every i
     (``u`` = no robot can reach b: nothing is charged).
(E4) :math:`\bar t_b \ge \hat t_{ib} - T_{hi}(1 - d_{ib})`; the lateness row
     (L) then charges the estimated lateness.

This equals the library's objective as documented in :mod:`tasking.plan`;
the tests check it against brute force.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from formulations.base import Routes
from formulations.model import MilpModel, ModelBuilder, ProblemArrays
from formulations.requirements import (
    Requirement,
    apply_requirements,
    dominant_tasks,
    precedence_arrays,
    touched_tasks,
)

__all__ = ["ExactFormulation", "time_bounds"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def time_bounds(data: ProblemArrays, requirements: Sequence[Requirement] = ()) -> tuple[float, float]:
    r"""Return :math:`(T_{ub}, T_{hi})`, the valid time bounds described above.

    With precedences among ``requirements`` (a robot waits for another's
    task) a completion is bounded by a chain of at most
    :math:`N = \min(m, n p)` scheduled tasks, each link a move or a lag:
    :math:`T_{ub} = t_0 + N \max(\eta_{\max}, \text{lag}_{\max})`.
    """
    finite = data.possible
    eta_max = float(data.E[finite].max()) if finite.any() else 0.0
    t0 = max(data.t_now, float(data.t_min.max()) if data.m else data.t_now)
    t_ub = t0 + data.horizon * eta_max
    _, _, lag = precedence_arrays(requirements)
    if lag.size:
        chain = min(data.m, data.n * data.horizon)
        t_ub = max(t_ub, t0 + chain * max(eta_max, float(lag.max())))
    return t_ub, t_ub + eta_max


class ExactFormulation:
    """Layered arc-flow MILP whose optimum equals the library objective.

    Attributes
    ----------
    name : str
        ``"exact"``.
    symmetry_breaking : bool
        Add (X4) for robots with identical matrices.
    dominance : bool
        Fix ``v_b = 1`` for tasks some optimal plan schedules
        (:func:`formulations.requirements.dominant_tasks`).
    fix_columns : bool
        Hard commands also fix the columns they rule out to zero (forbidden
        visits, excluded moves, the other robots' and the later slots'
        visits of an assigned task) and an assigned task's ``v`` to one;
        their labelled rows stay, so they are still named.
    """

    name = "exact"

    def __init__(
        self, *, symmetry_breaking: bool = True, dominance: bool = True, fix_columns: bool = True
    ) -> None:
        self.symmetry_breaking = symmetry_breaking
        self.dominance = dominance
        self.fix_columns = fix_columns

    def build(self, data: ProblemArrays, requirements: Sequence[Requirement] = ()) -> MilpModel:
        """Build the MILP for ``data`` (see the module docstring).

        Parameters
        ----------
        data : ProblemArrays
            The problem.
        requirements : sequence of Requirement
            Supervisor constraints, appended by :meth:`extend`; a deadline
            among them makes the model carry completion times.
        """
        n, m, p = data.n, data.m, data.horizon
        K, E, poss = data.K, data.E, data.possible
        mb = ModelBuilder(name="exact")
        first_ok = poss[:, 0, :]
        f1 = mb.add_cols(
            "f1",
            (n, m),
            ("i", "b"),
            ub=first_ok.astype(float),
            cost=np.where(first_ok, K[:, 0, :], 0.0),
            integer=True,
        )
        arc_ok = poss[:, 1:, :] & ~np.eye(m, dtype=bool)[None]
        ai, aa, ab = (x.astype(np.int64) for x in np.nonzero(arc_ok))
        L = p - 1
        f = mb.add_cols(
            "f",
            (L, n, m, m),
            ("k", "i", "a", "b"),
            ub=np.broadcast_to(arc_ok.astype(float), (L, n, m, m)),
            cost=np.broadcast_to(np.where(arc_ok, K[:, 1:, :], 0.0), (L, n, m, m)),
            integer=True,
        )
        v = mb.add_cols("v", (m,), ("b",), ub=1.0, cost=-data.revenue)
        fi, fb = (x.astype(np.int64) for x in np.nonzero(first_ok))
        A = ai.size
        layer = np.repeat(np.arange(L, dtype=np.int64), A)  # layer index of each (k, arc)
        arc_cols = f[layer, np.tile(ai, L), np.tile(aa, L), np.tile(ab, L)]
        arc_b, arc_a, arc_i = np.tile(ab, L), np.tile(aa, L), np.tile(ai, L)

        # (X1) each task at most once, v_b = number of entries.
        mb.add_rows(
            "(X1)",
            (m,),
            ("b",),
            [(fb, f1[fi, fb], 1.0), (arc_b, arc_cols, 1.0), (np.arange(m), v, -1.0)],
            lo=0.0,
            hi=0.0,
        )
        # (X2) one first task per robot.
        mb.add_rows("(X2)", (n,), ("i",), [(fi, f1[fi, fb], 1.0)], hi=1.0)
        # (X3) leave a in layer k only after entering it in layer k-1.
        if L > 0:
            out_rows = (layer * n + arc_i) * m + arc_a
            # entering b in layer index l feeds the row of leaving b in layer index l + 1
            nxt = layer < L - 1
            in_rows = ((layer[nxt] + 1) * n + arc_i[nxt]) * m + arc_b[nxt]
            f1_rows = (0 * n + fi) * m + fb
            mb.add_rows(
                "(X3)",
                (L, n, m),
                ("k", "i", "a"),
                [
                    (out_rows, arc_cols, 1.0),
                    (in_rows, arc_cols[nxt], -1.0),
                    (f1_rows, f1[fi, fb], -1.0),
                ],
                hi=0.0,
            )
        # (X4) symmetry breaking among identical robots.
        if self.symmetry_breaking and n > 1:
            pairs = [
                (i, i + 1)
                for i in range(n - 1)
                if np.array_equal(K[i], K[i + 1], equal_nan=True)
                and np.array_equal(E[i], E[i + 1], equal_nan=True)
            ]
            if pairs:
                pi = np.array([a for a, _ in pairs], dtype=np.int64)
                row_of_robot = np.full(n, -1, dtype=np.int64)
                row_of_next = np.full(n, -1, dtype=np.int64)
                row_of_robot[pi] = np.arange(pi.size)
                row_of_next[pi + 1] = np.arange(pi.size)
                terms = []
                for rows_of, sign in ((row_of_robot, 1.0), (row_of_next, -1.0)):
                    r1 = rows_of[fi]
                    terms.append((r1[r1 >= 0], f1[fi, fb][r1 >= 0], sign))
                    r2 = rows_of[arc_i]
                    terms.append((r2[r2 >= 0], arc_cols[r2 >= 0], sign))
                mb.add_rows("(X4)", (pi.size,), ("pair",), terms, lo=0.0)

        force = any(r.needs_timing() for r in requirements)
        self._add_timing(mb, data, f1, fi, fb, arc_cols, arc_i, arc_a, arc_b, v, force, requirements)
        model = self.extend(data, mb.build(), requirements)
        if self.dominance:
            fix = dominant_tasks(data, requirements) & poss[:, 0, :].any(axis=0)
            vb = model.col_block("v")
            lo = model.col_lo.copy()
            lo[vb.start : vb.stop] = np.maximum(lo[vb.start : vb.stop], fix)
            model = replace(model, col_lo=lo)
        return model

    def extend(self, data: ProblemArrays, model: MilpModel, requirements: Sequence[Requirement]) -> MilpModel:
        """Append supervisor requirements to a built model (:mod:`formulations.requirements`).

        A requirement that treats identical robots differently (forbid,
        exclude, or an assignment to some robots only) makes the symmetry
        breaking rows (X4) invalid, so they are freed (lower bound -inf).
        """
        if requirements:  # new commands may undo dominance (requirements.dominant_tasks)
            vb = model.col_block("v")
            lo = model.col_lo.copy()
            lo[vb.start : vb.stop][touched_tasks(requirements, data.m)] = 0.0
            model = replace(model, col_lo=lo)
        if any(not r.symmetric(data.n) for r in requirements):
            for b in model.row_blocks:
                if b.name == "(X4)":
                    lo = model.row_lo.copy()
                    lo[b.start : b.stop] = -np.inf
                    model = replace(model, row_lo=lo)
        model = apply_requirements(model, requirements, _ExactIndex(data, model), data.n)
        return _fix_columns(data, model, requirements) if self.fix_columns else model

    def _add_timing(
        self,
        mb: ModelBuilder,
        data: ProblemArrays,
        f1: IntArray,
        fi: IntArray,
        fb: IntArray,
        arc_cols: IntArray,
        arc_i: IntArray,
        arc_a: IntArray,
        arc_b: IntArray,
        v: IntArray,
        force: bool = False,
        requirements: Sequence[Requirement] = (),
    ) -> None:
        m = data.m
        E = data.E
        t_now = data.t_now
        finite_max = np.isfinite(data.t_max)
        late_set = finite_max & (data.alpha_late > 0)
        hard_set = data.hard_deadline & finite_max
        # Earliest possible arrival at b: t_now plus its cheapest possible incoming move.
        e_in = np.where(data.possible, E, np.inf)
        e_in[:, 1:, :][:, np.eye(m, dtype=bool)] = np.inf
        earliest = t_now + (e_in.min(axis=(0, 1)) if m else np.zeros(0))
        wait_set = (data.t_min > earliest + 1e-9) & np.isfinite(earliest) & (data.alpha_idle > 0)
        if precedence_arrays(requirements)[0].size and data.alpha_idle > 0:
            wait_set = np.ones(m, dtype=bool)  # a robot may wait for another's task: charge it
        if not (late_set.any() or hard_set.any() or wait_set.any() or force):
            return
        _, t_hi = time_bounds(data, requirements)
        tbar = mb.add_cols("tbar", (m,), ("b",), lb=data.t_min, ub=np.maximum(t_hi, data.t_min))
        e1 = E[fi, 0, fb]
        # (T1) first task: tbar_b >= (t_now + eta_i0b) f1_ib
        mb.add_rows(
            "(T1)",
            (m,),
            ("b",),
            [(np.arange(m), tbar, 1.0), (fb, f1[fi, fb], -(t_now + e1))],
            lo=0.0,
        )
        # (T2) successor arcs, aggregated over layers through the shared row.
        L = data.horizon - 1
        A = arc_cols.size // L if L > 0 else 0  # distinct robot arcs; arc_* repeat per layer
        eta = E[arc_i, arc_a + 1, arc_b]
        arc_id = np.arange(arc_cols.size) % A if A else np.zeros(0, dtype=np.int64)
        ua = arc_id[:A]
        big = t_hi + eta[:A] - data.t_min[arc_b[:A]]
        mb.add_rows(
            "(T2)",
            (A,),
            ("arc",),
            [
                (ua, tbar[arc_b[:A]], 1.0),
                (ua, tbar[arc_a[:A]], -1.0),
                (arc_id, arc_cols, -big[arc_id]),
            ],
            lo=eta[:A] - big,
        )
        if wait_set.any():
            wait_set = np.ones(m, dtype=bool)  # every task: see (W) in the module docstring
            w = mb.add_cols("w", (m,), ("b",), ub=np.where(wait_set, np.inf, 0.0), cost=data.alpha_idle)
            sel = wait_set[fb]
            b1, i1 = fb[sel], fi[sel]
            M1 = np.maximum(t_hi - t_now - E[i1, 0, b1], 0.0)
            r1 = np.arange(b1.size)
            mb.add_rows(
                "(W1)",
                (b1.size,),
                ("first_arc",),
                [(r1, w[b1], 1.0), (r1, tbar[b1], -1.0), (r1, f1[i1, b1], -M1)],
                lo=-t_now - E[i1, 0, b1] - M1,
            )
            sel2 = np.flatnonzero(wait_set[arc_b[:A]])
            r2 = np.arange(sel2.size)
            M2 = np.maximum(t_hi - data.t_min[arc_a[sel2]] - eta[sel2], 0.0)
            row_of_arc = np.full(A, -1, dtype=np.int64)
            row_of_arc[sel2] = r2
            rr = row_of_arc[arc_id]
            keep = rr >= 0
            mb.add_rows(
                "(W2)",
                (sel2.size,),
                ("arc",),
                [
                    (r2, w[arc_b[sel2]], 1.0),
                    (r2, tbar[arc_b[sel2]], -1.0),
                    (r2, tbar[arc_a[sel2]], 1.0),
                    (rr[keep], arc_cols[keep], -M2[rr[keep]]),
                ],
                lo=-eta[sel2] - M2,
            )
        if late_set.any():
            lt = mb.add_cols("l", (m,), ("b",), ub=np.where(late_set, np.inf, 0.0), cost=data.alpha_late)
            jl = np.flatnonzero(late_set)
            rl = np.arange(jl.size)
            mb.add_rows(
                "(L)",
                (jl.size,),
                ("late_task",),
                [(rl, lt[jl], 1.0), (rl, tbar[jl], -1.0)],
                lo=-data.t_max[jl],
            )
            self._add_estimates(mb, data, jl, tbar, f1, fi, fb, arc_cols, arc_i, arc_a, arc_b, v, t_hi)
        if hard_set.any():
            jh = np.flatnonzero(hard_set)
            Mh = np.maximum(t_hi - data.t_max[jh], 0.0)
            rh = np.arange(jh.size)
            mb.add_rows(
                "(H)",
                (jh.size,),
                ("hard_task",),
                [(rh, tbar[jh], 1.0), (rh, v[jh], Mh)],
                hi=data.t_max[jh] + Mh,
                label="(5.28)",
            )

    def _add_estimates(
        self,
        mb: ModelBuilder,
        data: ProblemArrays,
        jl: IntArray,
        tbar: IntArray,
        f1: IntArray,
        fi: IntArray,
        fb: IntArray,
        arc_cols: IntArray,
        arc_i: IntArray,
        arc_a: IntArray,
        arc_b: IntArray,
        v: IntArray,
        t_hi: float,
    ) -> None:
        n, m = data.n, data.m
        E, poss = data.E, data.possible
        D = jl.size
        # (E1) end-configuration indicators e[i, c].
        e = mb.add_cols("e", (n, m + 1), ("i", "c"), ub=1.0)
        f1_in = fi * (m + 1) + fb + 1
        mb.add_rows(
            "(E1)",
            (n, m + 1),
            ("i", "c"),
            [
                (np.arange(n * (m + 1)), e.reshape(-1), 1.0),
                (fi * (m + 1), f1[fi, fb], 1.0),  # e_i0 + sum_b f1_ib = 1
                (f1_in, f1[fi, fb], -1.0),  # entering b first
                (arc_i * (m + 1) + arc_b + 1, arc_cols, -1.0),  # entering b later
                (arc_i * (m + 1) + arc_a + 1, arc_cols, 1.0),  # leaving a
            ],
            lo=np.where(np.arange(n * (m + 1)) % (m + 1) == 0, 1.0, 0.0),
            hi=np.where(np.arange(n * (m + 1)) % (m + 1) == 0, 1.0, 0.0),
        )
        that = mb.add_cols("that", (n, D), ("i", "d"), ub=t_hi)
        d = mb.add_cols("d", (n, D), ("i", "d"), ub=1.0, integer=True)
        u = mb.add_cols("u", (D,), ("d",), ub=1.0, integer=True)
        # reach[i, c, dd]: configuration c of robot i has a possible move to task jl[dd].
        reach = poss[:, :, jl].copy()
        reach[:, jl + 1, np.arange(D)] = False  # ending at the task itself means it is scheduled
        ri, rc, rd = (x.astype(np.int64) for x in np.nonzero(reach))
        eta = E[ri, rc, jl[rd]]
        # (E2) that_{i,dd} >= tbar_c + eta - M (1 - e_ic); c = 0 uses t_now.
        start = rc == 0
        r = np.arange(ri.size)
        big = t_hi + eta
        terms = [
            (r, that[ri, rd], 1.0),
            (r[~start], tbar[rc[~start] - 1], -1.0),
            (r[~start], e[ri[~start], rc[~start]], -big[~start]),
            (r[start], e[ri[start], 0], -(data.t_now + eta[start])),
        ]
        lo = np.where(start, 0.0, eta - big)
        mb.add_rows("(E2)", (ri.size,), ("move",), terms, lo=lo)
        # (E3) choose a robot that can reach the task, or none when no robot can.
        rr = np.arange(D)
        mb.add_rows(
            "(E3a)",
            (D,),
            ("d",),
            [(np.repeat(rr, n), d.T.reshape(-1), 1.0), (rr, u, 1.0), (rr, v[jl], 1.0)],
            lo=1.0,
            hi=1.0,
        )
        pair = ri * D + rd
        mb.add_rows(
            "(E3b)",
            (n * D,),
            ("i_d",),
            [(np.arange(n * D), d.reshape(-1), 1.0), (pair, e[ri, rc], -1.0)],
            hi=0.0,
        )
        mb.add_rows(
            "(E3c)",
            (n * D,),
            ("i_d",),
            [(np.arange(n * D), np.tile(u, n), 1.0), (pair, e[ri, rc], 1.0)],
            hi=1.0,
        )
        # (E4) the chosen robot's append time lower-bounds tbar.
        mb.add_rows(
            "(E4)",
            (n * D,),
            ("i_d",),
            [
                (np.arange(n * D), np.tile(tbar[jl], n), 1.0),
                (np.arange(n * D), that.reshape(-1), -1.0),
                (np.arange(n * D), d.reshape(-1), -t_hi),
            ],
            lo=-t_hi,
        )

    def decode(self, data: ProblemArrays, model: MilpModel, x: FloatArray) -> Routes:
        """Follow each robot's layers from its first task."""
        f1 = model.block_values(x, "f1") > 0.5
        f = model.block_values(x, "f") > 0.5
        routes: Routes = []
        for i in range(data.n):
            firsts = np.flatnonzero(f1[i])
            route: list[int] = []
            if firsts.size:
                cur = int(firsts[0])
                route.append(cur)
                for k in range(data.horizon - 1):
                    nxt = np.flatnonzero(f[k, i, cur])
                    if not nxt.size:
                        break
                    cur = int(nxt[0])
                    route.append(cur)
            routes.append(route)
        return routes

    def encode(self, data: ProblemArrays, model: MilpModel, routes: Routes) -> FloatArray:
        """Binary columns for ``routes``; continuous columns are ``nan`` (unknown)."""
        x = np.full(model.num_cols, np.nan)
        x[model.integrality] = 0.0
        f1 = model.col_block("f1")
        f = model.col_block("f")
        vb = model.col_block("v")
        n, m = data.n, data.m
        x[vb.start : vb.stop] = 0.0
        for i, route in enumerate(routes):
            if not route:
                continue
            x[f1.start + i * m + route[0]] = 1.0
            for k, (a, b) in enumerate(zip(route[:-1], route[1:], strict=True)):
                x[f.start + ((k * n + i) * m + a) * m + b] = 1.0
            for b in route:
                x[vb.start + b] = 1.0
        return x


def _fix_columns(data: ProblemArrays, model: MilpModel, requirements: Sequence[Requirement]) -> MilpModel:
    """Fix the columns hard requirements rule out (``fix_columns`` in :class:`ExactFormulation`)."""
    hard = [r for r in requirements if r.slack is None]
    if not hard:
        return model
    index = _ExactIndex(data, model)
    lo, hi = model.col_lo.copy(), model.col_hi.copy()
    for req in hard:
        zero, one = req.fixed_zero(index)
        hi[zero] = 0.0
        lo[one] = np.maximum(lo[one], 1.0)
    clash = lo > hi  # an impossible command: leave its infeasibility to the labelled rows
    lo[clash], hi[clash] = model.col_lo[clash], model.col_hi[clash]
    return replace(model, col_lo=lo, col_hi=hi)


class _ExactIndex:
    """Visits, arcs and completion times of the layered model, for requirements."""

    def __init__(self, data: ProblemArrays, model: MilpModel) -> None:
        self.n, self.m, self.L = data.n, data.m, data.horizon - 1
        self.K = data.K
        self.f1 = model.col_block("f1").start
        self.f = model.col_block("f").start
        self.v = model.col_block("v").start
        self.hi = model.col_hi
        self.tbar = model.col_block("tbar").start if model.has_col_block("tbar") else None
        self.t_hi = (
            float(model.col_hi[self.tbar : self.tbar + self.m].max(initial=0.0))
            if self.tbar is not None
            else 0.0
        )

    def scheduled(self, tasks: IntArray) -> IntArray:
        return (self.v + np.asarray(tasks, dtype=np.int64)).astype(np.int64)

    def moves(self, robots: IntArray) -> tuple[IntArray, IntArray, IntArray, IntArray]:
        n, m = self.n, self.m
        R = robots.size
        q0 = np.repeat(np.arange(R, dtype=np.int64), m)
        b0 = np.tile(np.arange(m, dtype=np.int64), R)
        c0 = self.f1 + robots[q0] * m + b0
        lay, qq, aa, bb = (
            x.reshape(-1)
            for x in np.meshgrid(
                np.arange(max(self.L, 0)), np.arange(R), np.arange(m), np.arange(m), indexing="ij"
            )
        )
        cols = self.f + ((lay * n + robots[qq]) * m + aa) * m + bb
        q = np.concatenate([q0, qq]).astype(np.int64)
        c = np.concatenate([c0, cols]).astype(np.int64)
        conf = np.concatenate([np.zeros(q0.size, dtype=np.int64), aa + 1]).astype(np.int64)
        task = np.concatenate([b0, bb]).astype(np.int64)
        keep = self.hi[c] > 0
        return q[keep], c[keep], conf[keep], task[keep]

    def time_bound(self) -> float:
        return self.t_hi

    def _live(self, q: IntArray, cols: IntArray) -> tuple[IntArray, IntArray]:
        keep = self.hi[cols] > 0  # fixed-to-zero columns (impossible moves) add nothing
        return q[keep], cols[keep]

    def visit(self, robots: IntArray, tasks: IntArray, within: int | None) -> tuple[IntArray, IntArray]:
        n, m = self.n, self.m
        q = np.arange(robots.size, dtype=np.int64)
        layers = self.L if within is None else min(self.L, within - 1)
        lay = np.arange(max(layers, 0), dtype=np.int64)
        a = np.arange(m, dtype=np.int64)
        cols = self.f + ((lay[None, :, None] * n + robots[:, None, None]) * m + a[None, None, :]) * m
        cols = cols + tasks[:, None, None]
        qq = np.broadcast_to(q[:, None, None], cols.shape)
        return self._live(
            np.concatenate([q, qq.reshape(-1)]),
            np.concatenate([self.f1 + robots * m + tasks, cols.reshape(-1)]),
        )

    def arc(self, robots: IntArray, a: IntArray, b: IntArray) -> tuple[IntArray, IntArray]:
        n, m = self.n, self.m
        lay = np.arange(self.L, dtype=np.int64)
        cols = self.f + ((lay[None, :] * n + robots[:, None]) * m + a[:, None]) * m + b[:, None]
        q = np.broadcast_to(np.arange(robots.size, dtype=np.int64)[:, None], cols.shape)
        return self._live(q.reshape(-1), cols.reshape(-1))

    def group_count(self, robots: IntArray, tasks: tuple[int, ...]) -> tuple[IntArray, IntArray]:
        # tasks of J on robot i (the thesis's (5.32) counts transitions instead)
        J = np.array(tasks, dtype=np.int64)
        rr = np.repeat(robots, J.size)
        q, cols = self.visit(rr, np.tile(J, robots.size), None)
        return np.repeat(np.arange(robots.size, dtype=np.int64), J.size)[q], cols

    def completion(self, task: int) -> int | None:
        return None if self.tbar is None else self.tbar + task
