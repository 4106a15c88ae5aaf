r"""The thesis formulation: equations (5.1)-(5.25), exactly as printed.

This module reproduces the MILP of section 5.3.4 of the thesis (published
in the author's paper [99]) so that its model sizes (Table 7.1) and its
behaviour, defects included, can be studied.  It is *not* the library's
default model (see :mod:`formulations.exact`): the equations are kept as
written, with one deliberate deviation, (5.12), explained below.

Notation
--------
Robots ``i in R = {0..n-1}``, tasks ``j in Q``; in arrays a task is
``0..m-1``.  ``p`` is the planning horizon.  ``K[i, a, j2]`` and
``E[i, a, j2]`` (shape ``(n, m+1, m)``) are the cost kappa and time eta of
executing task ``j2`` after ``a``, where ``a = 0`` is the robot's current
configuration (the thesis's pseudo task 0) and ``a = j1 + 1`` means "after
task j1".  ``rho_j`` is the revenue, ``alpha_1``/``alpha_2`` the idle and
lateness penalty factors, ``t_now`` the current time.

Columns (block order; names of the column blocks in quotes)
-------------------------------------------------------------
``"x"``      x[i, j]        shape (n, m),           binary.
``"y"``      y[i, a, k]     shape (n, m+1, p+1),    binary; ``a = 0`` is the
             empty/start pseudo task, ``a = j + 1`` is task ``j``; slots
             ``k = 0..p``.
``"z"``      z[i, a, j2]    shape (n, m+1, m),      binary; ``a`` as in ``K``
             (0 = start, ``j1 + 1`` = after task j1).  The self pairs
             ``a = j2 + 1`` are included, as the thesis's index sets say.
``"tbar"``   tbar[j]        shape (m,),  continuous, ``>= 0`` (second line of
             (5.17)).
``"p1"``     p1[j]          shape (m,),  continuous, free (its sign is a row).
``"p2"``     p2[j]          shape (m,),  continuous, free (its sign is a row).
``"ttilde"`` ttilde[j]      shape (m,),  continuous, free.
``"that"``   that[i, j]     shape (n, m), continuous, ``>= 0`` ((5.19)).
``"d"``      d[i, j]        shape (n, m), binary.

For ``n = 2, m = 18`` this is ``940 + 38 (p - 1)`` columns, exactly the
column counts of Table 7.1.

Impossible moves (``data.possible`` false, i.e. ``K`` or ``E`` infinite)
keep their ``z`` column, so the column count does not depend on the data,
but the column gets upper bound 0 and objective coefficient 0; no ``inf`` or
substitute big number ever enters the matrix or the objective.

Objective (5.25)
----------------
.. math::

    \min \sum_{i} \sum_{j_1 \in Q \cup \{0\}} \sum_{j_2 \in Q}
        z_{ij_1j_2} \kappa_{ij_1j_2} - \sum_i \sum_j x_{ij} \rho_j
        + \sum_j (\alpha_1 p_{1j} + \alpha_2 p_{2j})            \quad (5.25)

Rows (every constraint is a row, in this order; row block names in quotes)
----------------------------------------------------------------------------
Big-M: wherever the thesis writes ``M`` it is ``M = t_now + rho_j2 n p``
(for (5.17), (5.19)) or ``M_j = t_now + rho_j n p`` (for (5.22), (5.24);
the thesis gives no M for (5.24), the one of (5.22) is used).

``"(5.1)"``  (j):   sum_i x[i,j] <= 1                             m rows
``"(5.2)"``  (i):   sum_j x[i,j] <= p                             n rows
``"(5.3)"``  (i,j): sum_{k=1..p} y[i,j+1,k] - x[i,j] >= 0         n m rows
``"(5.4)"``  (i):   y[i,0,0] = 1                                  n rows
``"(5.5)"``  (i,km1): y[i,0,k] = 0, k = 1..p                      n p rows
``"(5.6)"``  (i,k): sum_{a in Q u {0}} y[i,a,k] <= 1, k = 0..p    n (p+1) rows
``"(5.7)"``  (i,km1): sum_{a in Q u {0}} y[i,a,k-1]
                      - sum_{j in Q} y[i,j+1,k] >= 0, k = 1..p    n p rows
``"(5.9)"``  (i,km1,a,j2): z[i,a,j2] - y[i,a,k-1] - y[i,j2+1,k] >= -1,
                      k = 1..p, a in {0} u Q, j2 in Q              n p (m+1) m rows
``"(5.11)"`` (j):   p1[j] + tbar[j] >= t_min[j]                   m rows
``"(5.12)"`` (j):   p1[j] >= 0                                    m rows
``"(5.13)"`` (j):   p2[j] - tbar[j] >= -t_max[j]                  m rows
``"(5.14)"`` (j):   p2[j] >= 0                                    m rows
``"(5.15)"`` (i,j): tbar[j] - eta[i,0,j] z[i,0,j] - p1[j] >= t_now       n m rows
``"(5.17)"`` (i,j1,j2): tbar[j2] - tbar[j1] - p1[j2] - M z[i,j1+1,j2]
                      >= eta[i,j1+1,j2] - M, all ordered j1, j2 in Q
                      including j1 = j2                            n m m rows
``"(5.19)"`` (i,j1,j2): that[i,j2] - tbar[j1] - M x[i,j1]
                      >= eta[i,j1+1,j2] - M, including j1 = j2     n m m rows
``"(5.21)"`` (i,j): ttilde[j] - that[i,j] <= 0                    n m rows
``"(5.22)"`` (i,j): ttilde[j] - that[i,j] - M_j d[i,j] >= -M_j    n m rows
``"(5.23)"`` (j):   sum_i d[i,j] = 1                              m rows
``"(5.24)"`` (j):   tbar[j] - ttilde[j] + M_j sum_i x[i,j] >= 0   m rows
``"(5.28)"`` (j):   tbar[j] <= t_max[j], only for tasks with ``hard_deadline``
                      (thesis (5.28), not part of (5.1)-(5.25))

(5.8), (5.10), (5.16), (5.18) and (5.20) are the non-linear forms the thesis
linearises into the rows above; they have no rows of their own.  The
linearisations are, as printed:

- (5.9) ``z >= y[k-1] + y[k] - 1`` for (5.8)'s product ``y y``;
- (5.17) ``tbar_j2 >= tbar_j1 + p1_j2 + eta - M (1 - z)`` for (5.16)
  ``tbar_j2 >= (tbar_j1 + p1_j2 + eta) z``;
- (5.19) ``that_ij2 >= tbar_j1 + eta - M (1 - x_ij1)`` and (5.21)-(5.24)
  for (5.18)/(5.20) ``tbar_j >= min_i that_ij - M sum_i x_ij``.

Conventions (decisions where the printed text is ambiguous or broken)
----------------------------------------------------------------------
1. **(5.12) is read as** ``p1_j >= 0``.  The thesis prints ``p2_j >= 0``
   twice, (5.12) and (5.14), an evident typo: read literally, ``p1`` has no
   lower bound, ``alpha_1 p1`` can be driven to ``-inf`` and the model is
   unbounded whenever ``t_max = inf`` leaves ``tbar`` free to grow.  This is
   the one deliberate deviation from the printed equations.
2. (5.6) sums over ``a in Q u {0}`` although the thesis writes ``j in Q``:
   with ``j in Q`` a task could sit in slot 0 next to ``y_i00 = 1``.  Summing
   over ``Q u {0}`` is also what makes the nonzeros grow by Table 7.1's
   2202 per horizon step.
3. (5.9) is written for ``0 <= k <= p`` but ``k = 0`` references slot
   ``-1``; rows exist for ``k = 1..p`` only.
4. (5.13) with ``t_max = inf``: the row is kept with lower bound ``-inf``
   (a free row), so row counts do not depend on the deadlines.
5. (5.17) and (5.19) run over all ordered pairs ``j1, j2 in Q`` including
   ``j1 = j2``.  In (5.17) with ``j1 = j2`` the two ``tbar`` terms cancel;
   the builder sums duplicate entries and drops the resulting zero.
6. Rows of (5.15), (5.17) and (5.19) whose ``eta`` is infinite are dropped
   (they would need an infinite coefficient or bound).  When rows are
   dropped, the block becomes one-dimensional with axis ``"kept"``: the
   rows are the kept entries of the full ``(i, j)`` or ``(i, j1, j2)``
   index in C order (``np.argwhere(np.isfinite(eta))``).  On instances with
   every move finite, the blocks keep their full shapes and the counts
   match Table 7.1.
7. Axis names: ``km1`` is ``k - 1`` (blocks (5.5), (5.7), (5.9) are written
   for ``k = 1..p``, stored at local index ``k - 1``).  In (5.9) and in the
   ``z``/``y`` columns, ``a``-type axes use the ``K`` layout (0 = start,
   ``j + 1`` = task j); in (5.17)/(5.19) ``j1``, ``j2`` are plain task
   indices.
8. Coefficients that are exactly zero (e.g. ``eta[i,0,j] = 0`` in (5.15), or
   ``M = 0``) are dropped by the builder, so such data lowers the nonzero
   count.

Size versus Table 7.1 (``n = 2``, ``m = 18``, every move finite)
-----------------------------------------------------------------
=========  ===================  ==================  ===================
           rows                 columns             nonzeros
=========  ===================  ==================  ===================
this       2262 + 690 (p-1)     940 + 38 (p-1)      7318 + 2202 (p-1)
Table 7.1  2262 + 690 (p-1)     940 + 38 (p-1)      7930 + 2202 (p-1)
=========  ===================  ==================  ===================

Rows, columns and the nonzero growth per horizon step match exactly.  The
nonzeros differ by a constant 612 = n m (m - 1), the number of ordered
pairs ``j1 != j2`` over the robots; the printed equations do not explain it
(no printed term gives those rows one more entry), so it is left open.

Known defects reproduced on purpose
-----------------------------------
- Idle time is never charged: ``p1`` only enters lower bounds of ``tbar``
  ((5.15), (5.17)) and (5.11) is met by raising ``tbar`` to ``t_min`` with
  ``p1 = 0``.
- Nothing stops a task from occupying two slots, or from appearing in two
  robots' schedules (``x`` only bounds the revenue); :meth:`decode` reports
  such schedules faithfully and the library's validator flags them.
- Self pairs ``z[i, j+1, j]`` exist; with ``eta_jj = 0`` they may be 1.
- The big-M values depend on the revenue, not on the times: with small
  revenues they cut off feasible schedules.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from formulations.base import Routes
from formulations.model import MilpModel, ModelBuilder, ProblemArrays
from formulations.requirements import Requirement, apply_requirements

__all__ = ["ThesisFormulation"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]
Term = tuple[ArrayLike, ArrayLike, ArrayLike]


def _local(shape: tuple[int, ...]) -> IntArray:
    """Local row numbers ``0..prod(shape)-1`` laid out in ``shape``."""
    return np.arange(int(np.prod(shape)), dtype=np.int64).reshape(shape)


def _add_masked_rows(
    builder: ModelBuilder,
    name: str,
    shape: tuple[int, ...],
    axes: tuple[str, ...],
    mask: BoolArray,
    terms: list[Term],
    *,
    lo: ArrayLike = -np.inf,
    hi: ArrayLike = np.inf,
) -> None:
    """Add the rows of a full-shape block, keeping only the rows where ``mask``.

    ``terms`` use local row numbers of the *full* block (see :func:`_local`);
    they are remapped to the kept rows.  Without dropped rows the block keeps
    its full shape and axes, otherwise it is one-dimensional (axis ``kept``).
    """
    keep = np.broadcast_to(mask, shape).reshape(-1)
    lo_full = np.broadcast_to(np.asarray(lo, dtype=np.float64), shape).reshape(-1)
    hi_full = np.broadcast_to(np.asarray(hi, dtype=np.float64), shape).reshape(-1)
    if keep.all():
        lo_s, hi_s = lo_full.reshape(shape), hi_full.reshape(shape)
        builder.add_rows(name, shape, axes, terms, lo=lo_s, hi=hi_s)
        return
    count = int(keep.sum())
    if count == 0:
        return
    remap = np.full(keep.size, -1, dtype=np.int64)
    remap[keep] = np.arange(count, dtype=np.int64)
    kept_terms: list[Term] = []
    for r, c, v in terms:
        rb, cb, vb = np.broadcast_arrays(
            np.asarray(r, dtype=np.int64),
            np.asarray(c, dtype=np.int64),
            np.asarray(v, dtype=np.float64),
        )
        lr = remap[rb.reshape(-1)]
        sel = lr >= 0
        kept_terms.append((lr[sel], cb.reshape(-1)[sel], vb.reshape(-1)[sel]))
    builder.add_rows(name, (count,), ("kept",), kept_terms, lo=lo_full[keep], hi=hi_full[keep])


class ThesisFormulation:
    """Equations (5.1)-(5.25) of the thesis, as printed (see module docstring).

    Attributes
    ----------
    name : str
        Registry name, ``"thesis"``.

    """

    name: str = "thesis"

    def build(self, data: ProblemArrays, requirements: Sequence[Requirement] = ()) -> MilpModel:
        """Build the MILP (5.1)-(5.25) (plus (5.28) for hard deadlines).

        Parameters
        ----------
        data : ProblemArrays
            The problem; ``K`` and ``E`` may contain ``inf`` (impossible moves).
        requirements : sequence of Requirement
            Supervisor constraints (5.26)-(5.34), appended by :meth:`extend`.

        Returns
        -------
        MilpModel
            The model, with column blocks ``x, y, z, tbar, p1, p2, ttilde,
            that, d`` and one row block per equation.

        """
        n, m, p = data.n, data.m, int(data.horizon)
        if p < 1:
            raise ValueError(f"horizon must be >= 1, got {p}")
        rho = np.asarray(data.revenue, dtype=np.float64)
        t_min = np.asarray(data.t_min, dtype=np.float64)
        t_max = np.asarray(data.t_max, dtype=np.float64)
        t_now = float(data.t_now)
        possible = data.possible
        eta_ok = np.isfinite(data.E)
        eta = np.where(eta_ok, data.E, 0.0)
        kappa = np.where(possible, data.K, 0.0)
        big_m = t_now + rho * n * p  # M for task j (or j2), shape (m,)

        b = ModelBuilder(name="thesis")
        # ---- columns -----------------------------------------------------
        X = b.add_cols("x", (n, m), ("i", "j"), lb=0.0, ub=1.0, cost=-rho[None, :], integer=True)
        Y = b.add_cols("y", (n, m + 1, p + 1), ("i", "j", "k"), lb=0.0, ub=1.0, integer=True)
        Z = b.add_cols(
            "z",
            (n, m + 1, m),
            ("i", "j1", "j2"),
            lb=0.0,
            ub=possible.astype(np.float64),
            cost=kappa,
            integer=True,
        )
        TBAR = b.add_cols("tbar", (m,), ("j",), lb=0.0)
        P1 = b.add_cols("p1", (m,), ("j",), lb=-np.inf, cost=float(data.alpha_idle))
        P2 = b.add_cols("p2", (m,), ("j",), lb=-np.inf, cost=float(data.alpha_late))
        TT = b.add_cols("ttilde", (m,), ("j",), lb=-np.inf)
        THAT = b.add_cols("that", (n, m), ("i", "j"), lb=0.0)
        D = b.add_cols("d", (n, m), ("i", "j"), lb=0.0, ub=1.0, integer=True)

        Yq = Y[:, 1:, :]  # y over tasks only, (n, m, p+1)
        rj = _local((m,))
        ri = _local((n,))

        # ---- (5.1)-(5.7): assignment and slots ----------------------------
        b.add_rows("(5.1)", (m,), ("j",), [(rj[None, :], X, 1.0)], hi=1.0)
        b.add_rows("(5.2)", (n,), ("i",), [(ri[:, None], X, 1.0)], hi=float(p))
        r = _local((n, m))
        b.add_rows(
            "(5.3)",
            (n, m),
            ("i", "j"),
            [(r[:, :, None], Yq[:, :, 1:], 1.0), (r, X, -1.0)],
            lo=0.0,
        )
        b.add_rows("(5.4)", (n,), ("i",), [(ri, Y[:, 0, 0], 1.0)], lo=1.0, hi=1.0)
        r = _local((n, p))
        b.add_rows("(5.5)", (n, p), ("i", "km1"), [(r, Y[:, 0, 1:], 1.0)], lo=0.0, hi=0.0)
        r = _local((n, p + 1))
        b.add_rows("(5.6)", (n, p + 1), ("i", "k"), [(r[:, None, :], Y, 1.0)], hi=1.0)
        r = _local((n, p))
        b.add_rows(
            "(5.7)",
            (n, p),
            ("i", "km1"),
            [(r[:, None, :], Y[:, :, :-1], 1.0), (r[:, None, :], Yq[:, :, 1:], -1.0)],
            lo=0.0,
        )
        # ---- (5.9): z >= y[k-1] + y[k] - 1 --------------------------------
        r = _local((n, p, m + 1, m))
        prev = Y[:, :, :-1].transpose(0, 2, 1)  # (n, p, m+1): y[i, a, k-1]
        curr = Yq[:, :, 1:].transpose(0, 2, 1)  # (n, p, m):   y[i, j2+1, k]
        b.add_rows(
            "(5.9)",
            (n, p, m + 1, m),
            ("i", "km1", "j1", "j2"),
            [
                (r, Z[:, None, :, :], 1.0),
                (r, prev[:, :, :, None], -1.0),
                (r, curr[:, :, None, :], -1.0),
            ],
            lo=-1.0,
        )
        # ---- (5.11)-(5.14): early / late ---------------------------------
        b.add_rows("(5.11)", (m,), ("j",), [(rj, P1, 1.0), (rj, TBAR, 1.0)], lo=t_min)
        b.add_rows("(5.12)", (m,), ("j",), [(rj, P1, 1.0)], lo=0.0)
        b.add_rows("(5.13)", (m,), ("j",), [(rj, P2, 1.0), (rj, TBAR, -1.0)], lo=-t_max)
        b.add_rows("(5.14)", (m,), ("j",), [(rj, P2, 1.0)], lo=0.0)
        # ---- (5.15): first task ------------------------------------------
        r = _local((n, m))
        _add_masked_rows(
            b,
            "(5.15)",
            (n, m),
            ("i", "j"),
            eta_ok[:, 0, :],
            [(r, TBAR[None, :], 1.0), (r, Z[:, 0, :], -eta[:, 0, :]), (r, P1[None, :], -1.0)],
            lo=t_now,
        )
        # ---- (5.17): successor times -------------------------------------
        r = _local((n, m, m))
        e_pair = eta[:, 1:, :]  # (n, m, m): eta[i, j1+1, j2]
        m_j2 = np.broadcast_to(big_m[None, None, :], (n, m, m))
        _add_masked_rows(
            b,
            "(5.17)",
            (n, m, m),
            ("i", "j1", "j2"),
            eta_ok[:, 1:, :],
            [
                (r, TBAR[None, None, :], 1.0),
                (r, TBAR[None, :, None], -1.0),
                (r, P1[None, None, :], -1.0),
                (r, Z[:, 1:, :], -m_j2),
            ],
            lo=e_pair - m_j2,
        )
        # ---- (5.19): time if appended to robot i -------------------------
        _add_masked_rows(
            b,
            "(5.19)",
            (n, m, m),
            ("i", "j1", "j2"),
            eta_ok[:, 1:, :],
            [
                (r, THAT[:, None, :], 1.0),
                (r, TBAR[None, :, None], -1.0),
                (r, X[:, :, None], -m_j2),
            ],
            lo=e_pair - m_j2,
        )
        # ---- (5.21)-(5.24): minimum over robots for unscheduled tasks -----
        r = _local((n, m))
        m_j = np.broadcast_to(big_m[None, :], (n, m))
        b.add_rows("(5.21)", (n, m), ("i", "j"), [(r, TT[None, :], 1.0), (r, THAT, -1.0)], hi=0.0)
        b.add_rows(
            "(5.22)",
            (n, m),
            ("i", "j"),
            [(r, TT[None, :], 1.0), (r, THAT, -1.0), (r, D, -m_j)],
            lo=-m_j,
        )
        b.add_rows("(5.23)", (m,), ("j",), [(rj[None, :], D, 1.0)], lo=1.0, hi=1.0)
        b.add_rows(
            "(5.24)",
            (m,),
            ("j",),
            [(rj, TBAR, 1.0), (rj, TT, -1.0), (rj[None, :], X, m_j)],
            lo=0.0,
        )
        # ---- (5.28): hard deadlines (outside (5.1)-(5.25)) ----------------
        hard = np.flatnonzero(np.asarray(data.hard_deadline, dtype=np.bool_))
        if hard.size:
            b.add_rows(
                "(5.28)",
                (int(hard.size),),
                ("h",),
                [(_local((int(hard.size),)), TBAR[hard], 1.0)],
                hi=t_max[hard],
            )
        return self.extend(data, b.build(), requirements)

    def extend(self, data: ProblemArrays, model: MilpModel, requirements: Sequence[Requirement]) -> MilpModel:
        """Append supervisor requirements (5.26)-(5.34) to a built model."""
        return apply_requirements(model, requirements, _ThesisIndex(data, model), data.n)

    def decode(self, data: ProblemArrays, model: MilpModel, x: NDArray[np.float64]) -> Routes:
        """Read the routes from the slot variables ``y``.

        Parameters
        ----------
        data : ProblemArrays
            The problem the model was built for.
        model : MilpModel
            The model built by :meth:`build`.
        x : ndarray
            A solution vector of ``model``.

        Returns
        -------
        list of list of int
            For each robot, the tasks ``j`` with ``y[i, j+1, k] > 0.5`` for
            slots ``k = 1..p`` in order (several tasks in one slot in index
            order).  A task in two slots appears twice, faithfully.

        """
        y = model.block_values(x, "y") > 0.5  # (n, m+1, p+1)
        routes: Routes = []
        for i in range(y.shape[0]):
            _, tasks = np.nonzero(y[i, 1:, 1:].T)  # sorted by slot, then task
            routes.append([int(j) for j in tasks])
        return routes

    def encode(self, data: ProblemArrays, model: MilpModel, routes: Routes) -> NDArray[np.float64]:
        """Build a full solution vector of ``model`` for the given routes.

        Binary columns follow the routes; continuous ones come from a forward
        simulation: along a route, ``tbar = max(t_now, t_min, previous tbar +
        eta)`` with ``p1 = 0`` (the thesis model never needs ``p1 > 0``, see
        the module docstring), ``p2 = max(0, tbar - t_max)``, ``that`` the
        smallest value (5.19) allows, ``ttilde = min_i that`` with ``d`` the
        arg-min robot, and unscheduled tasks ``tbar = max(t_now, t_min,
        ttilde)`` (iterated to a fixed point, since ``that`` depends on every
        ``tbar`` through big-M terms).

        Parameters
        ----------
        data : ProblemArrays
            The problem the model was built for.
        model : MilpModel
            The model built by :meth:`build`.
        routes : list of list of int
            Task indices in execution order, one list per robot.

        Returns
        -------
        ndarray
            A vector of length ``model.num_cols``.  It satisfies every row
            for ordinary data (big-M values loose, moves possible); for
            pathological data it may not, it is meant as a MIP start.

        Raises
        ------
        ValueError
            If there is not one route per robot, a route is longer than the
            horizon, or a task index is out of range.

        """
        n, m, p = data.n, data.m, int(data.horizon)
        _check_routes(routes, n, m, p)
        t_now = float(data.t_now)
        t_min = np.asarray(data.t_min, dtype=np.float64)
        t_max = np.asarray(data.t_max, dtype=np.float64)
        eta_ok = np.isfinite(data.E)
        eta = np.where(eta_ok, data.E, 0.0)
        big_m = t_now + np.asarray(data.revenue, dtype=np.float64) * n * p

        x = np.zeros((n, m))
        y = np.zeros((n, m + 1, p + 1))
        z = np.zeros((n, m + 1, m))
        tbar = np.maximum(t_now, t_min)
        y[:, 0, 0] = 1.0
        for i, route in enumerate(routes):
            prev, t = 0, t_now
            for k, task in enumerate(route, start=1):
                j = int(task)
                x[i, j] = 1.0
                y[i, j + 1, k] = 1.0
                z[i, prev, j] = 1.0
                t = max(t + float(eta[i, prev, j]), t_now, float(t_min[j]))
                tbar[j] = t
                prev = j + 1
        scheduled = x.sum(axis=0) > 0.5
        e_pair = np.where(eta_ok[:, 1:, :], eta[:, 1:, :], -np.inf)  # (n, j1, j2)
        floor = np.maximum(t_now, t_min)
        for _ in range(m + 2):
            bound = tbar[None, :, None] + e_pair - big_m[None, None, :] * (1.0 - x[:, :, None])
            that = np.maximum(bound.max(axis=1, initial=-np.inf), 0.0)
            ttilde = that.min(axis=0, initial=np.inf)
            new = np.where(scheduled, tbar, np.maximum(floor, ttilde))
            if np.array_equal(new, tbar):
                break
            tbar = new
        d = np.zeros((n, m))
        d[np.argmin(that, axis=0), np.arange(m)] = 1.0
        p1 = np.zeros(m)
        p2 = np.maximum(tbar - t_max, 0.0)

        out = np.zeros(model.num_cols)
        for name, values in (
            ("x", x),
            ("y", y),
            ("z", z),
            ("tbar", tbar),
            ("p1", p1),
            ("p2", p2),
            ("ttilde", ttilde),
            ("that", that),
            ("d", d),
        ):
            blk = model.col_block(name)
            out[blk.start : blk.stop] = np.asarray(values, dtype=np.float64).reshape(-1)
        return out


def _check_routes(routes: Sequence[Sequence[int]], n: int, m: int, p: int) -> None:
    if len(routes) != n:
        raise ValueError(f"expected {n} routes (one per robot), got {len(routes)}")
    for i, route in enumerate(routes):
        if len(route) > p:
            raise ValueError(f"route of robot {i} has {len(route)} tasks, horizon is {p}")
        for j in route:
            if not 0 <= int(j) < m:
                raise ValueError(f"route of robot {i}: task index {j} out of range 0..{m - 1}")


class _ThesisIndex:
    """x, y and z of the thesis model, for the requirements of (5.26)-(5.34)."""

    def __init__(self, data: ProblemArrays, model: MilpModel) -> None:
        self.n, self.m, self.p = data.n, data.m, data.horizon
        self.x = model.col_block("x").start
        self.y = model.col_block("y").start
        self.z = model.col_block("z").start
        self.tbar = model.col_block("tbar").start

    def visit(self, robots: IntArray, tasks: IntArray, within: int | None) -> tuple[IntArray, IntArray]:
        q = np.arange(robots.size, dtype=np.int64)
        if within is None:
            return q, self.x + robots * self.m + tasks
        k = np.arange(1, min(within, self.p) + 1, dtype=np.int64)
        cols = self.y + (robots[:, None] * (self.m + 1) + tasks[:, None] + 1) * (self.p + 1) + k[None, :]
        return np.repeat(q, k.size), cols.reshape(-1)

    def arc(self, robots: IntArray, a: IntArray, b: IntArray) -> tuple[IntArray, IntArray]:
        return np.arange(robots.size, dtype=np.int64), self.z + (robots * (self.m + 1) + a + 1) * self.m + b

    def group_count(self, robots: IntArray, tasks: tuple[int, ...]) -> tuple[IntArray, IntArray]:
        # (5.32) as written: all ordered pairs of J, self pairs included
        J = np.array(tasks, dtype=np.int64)
        j1, j2 = (g.reshape(-1) for g in np.meshgrid(J, J, indexing="ij"))
        q = np.repeat(np.arange(robots.size, dtype=np.int64), j1.size)
        cols = self.z + (np.repeat(robots, j1.size) * (self.m + 1) + np.tile(j1, robots.size) + 1) * self.m
        return q, cols + np.tile(j2, robots.size)

    def completion(self, task: int) -> int | None:
        return self.tbar + task
