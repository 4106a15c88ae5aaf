r"""Per-robot circuit formulation for constraint programming (``"circuit"``).

The same problem as :mod:`formulations.exact`, with the same optimum, written
for a CP solver with a circuit global constraint (CP-SAT, see
:mod:`tasking.planning.backends.cpsat`) instead of as a MILP matrix.  The module is
solver-neutral: :class:`CircuitFormulation` describes the model in arrays (a
:class:`CircuitModel`), and a backend turns the arrays into its own model.
The model's entries are allocated by the shared
:class:`~formulations.model.ModelBuilder`; plans are priced by
:mod:`formulations.schedule` (:func:`route_objective`, re-exported here), and
the route local search that gives CP-SAT its hints is
:mod:`formulations.circuit_search` (:func:`heuristic_routes`, re-exported).

Scaling
-------
CP solvers need integers.  Every time (``E``, ``t_now``, ``t_min``,
``t_max``, command deadlines) is multiplied by ``scale`` (default 1000) and
rounded; the model's time variables count ``1/scale`` time units.  The
objective is an integer in units of ``1/obj_scale``, ``obj_scale = scale * r``
with ``r`` the smallest of 1, 10, 100, 1000 that makes every objective
coefficient integral (the penalty factors ``alpha`` multiply times, so
``alpha_idle = 0.5`` needs ``r = 10``), else the largest that keeps the
coefficients below 2**50; each coefficient is rounded to that unit.
When every datum is a multiple of ``1/scale`` (integer data in
particular) and the coefficients are integral, the scaled model is exact
(:attr:`CircuitModel.exact`): its optimum equals the exact MILP's.

Otherwise rounding moves a plan's objective by at most

.. math::

    \delta = \epsilon_{\mathrm{coef}}
    + \alpha_1 \frac{n (p + 1)}{\mathrm{scale}}
    + \alpha_2 \frac{m_{\mathrm{late}} (p + 3)}{2\,\mathrm{scale}}
    + \sum_{\text{deadline rows with slack}} \sigma \frac{p + 2}{2\,\mathrm{scale}}

(the idle term only when idle can occur, ``m_late`` the tasks charged
lateness), where :math:`\epsilon_{\mathrm{coef}}` is the objective coefficients'
rounding: at most ``n p`` arcs and ``min(m, n p)`` revenues of a plan, each
off by at most ``1 / (2 obj_scale)``, plus, for a penalty or slack price
that is not integral in that unit, its rounding error times the range of
its entry.  The other terms: a completion time is a max-plus expression of
at most ``p + 1`` rounded times, idle telescopes per route, a lateness or an
estimate adds a rounded ``t_max`` and one move, a deadline slack a rounded
deadline.  So the plan the solver proves optimal is within ``2 delta`` of the
true optimum (:attr:`CircuitModel.objective_error_bound`; relative error
``2 delta / max(1, |optimum|)``), and a hard deadline may be judged met or
missed within ``(p + 2) / (2 scale)``.  The reported objective is always
recomputed in floats from the routes (:meth:`CircuitModel.objective_of`).
For example two-rooms (costs with three decimals) is exact at the default
scale; with arbitrary floats, ``n = 2, m = 18, p = 9`` and no time windows,
``2 delta <= 36 / 10**6``.

Variables (the solution vector ``x``, in this block order)
---------------------------------------------------------
Nodes of robot ``i``'s circuit: ``0`` is its start (and open end), ``b + 1``
is task ``b``.

- ``arc[k]`` literal, one per arc of some robot (:attr:`CircuitModel.arc_robot`,
  ``arc_tail``, ``arc_head``), per robot in this order: the empty-route loop
  ``0 -> 0``, first moves ``0 -> b+1``, successor moves ``a+1 -> b+1``
  (``a != b``), and route ends ``a+1 -> 0`` (cost 0: routes are open).
  Impossible moves and tasks a robot cannot reach within ``p`` moves have
  no arc.
- ``y[i, b]`` literal: robot ``i`` does task ``b``; ``~y[i, b]`` is the
  self-loop of node ``b + 1`` in robot ``i``'s circuit.
- ``v[b]`` literal: task ``b`` is scheduled (revenue ``-rho_b``).
- ``pos[b]`` in ``0..p`` (only with position requirements, or on request):
  the slot of ``b`` in its route, 0 when unscheduled.  The cap needs no
  positions (``(P)`` counts tasks), and CP-SAT proves optima several times
  slower with them, so they are left out unless a command needs a slot.
- ``tbar[b]`` completion time, ``w[b]`` idle, ``l[b]`` lateness (in time
  units in ``x``, ``scale`` per unit in the solver; only when the data make
  timing matter, exactly as in the exact MILP).
- requirement blocks: ``g`` (group choice), ``ok`` (assign-within literal)
  and ``slack`` (violation per relaxed row), see below.

Auxiliary solver variables not in ``x``: arrivals ``A[b]``; for lateness
tasks the append times ``H[i, b]``, their minimum ``S[b]`` and the literal
``r[b]`` "some robot can reach b".

Constraints (row blocks, in order)
----------------------------------
- ``circuit[i]``: one circuit per robot over its arcs and the loops
  ``(b+1, b+1, ~y[i, b])``; an all-loop circuit is the empty route.
- ``(X1)`` :math:`v_b = \sum_i y_{ib}`: each task at most once.
- ``(P)`` :math:`\sum_b y_{ib} + K_i\,e_i \le K_i` with
  :math:`K_i = \min(p, \text{tasks robot i can reach})` and ``e_i`` the
  empty-route loop ``0 -> 0``: the slot counter's cap, and an empty route
  has no tasks (CP-SAT would otherwise accept a loop at the start together
  with a cycle through tasks alone).  One row per robot that can reach a task.
- ``(S1)`` ``arc(a -> b) => pos[b] = pos[a] + 1`` (``pos[b] = 1`` from the
  start); ``(S0)`` ``~v[b] => pos[b] = 0``.
- ``(T1)`` ``arc(c -> b) => A[b] = tbar[c] + E`` (``t_now + E`` from the
  start); ``(T0)`` ``~v[b] => A[b] = t_min[b]`` (for a lateness task: when
  also ``~r[b]``);
  ``(PT)`` for each precedence ``a -> b`` with lag ``L``: a release ``P``
  with ``v[a] & v[b] => P = tbar[a] + L``, ``~v[a] => P = 0``,
  ``~v[b] => P = 0``;
  ``(T2)`` :math:`\bar t_b = \max(A_b, t_{\min,b}, P \ldots)`: completion waits for
  ``t_min`` and for the tasks that must precede it;
  ``(W)`` ``v[b] => w[b] = tbar[b] - A[b]`` (the whole wait is idle),
  ``~v[b] => w[b] = 0``.
- ``(H)`` (label ``(5.28)``) ``v[b] => tbar[b] <= t_max[b]`` for hard deadlines.
- lateness (finite ``t_max`` and :math:`\alpha_2 > 0`):
  ``(E1)`` for every end configuration ``c`` of robot ``i`` (the empty loop,
  or the end arc after task ``a``): ``end(c) => H[i, b] = time(c) + E[i, c, b]``
  when the move is possible, else ``H[i, b] = BIG``;
  ``(E2)`` :math:`S_b = \min_i H_{ib}`;
  ``(E3)`` ``r[b] <=> S[b] < BIG``;
  ``(L2)`` ``~v[b] & r[b] => A[b] = S[b]``: an unscheduled task "arrives"
  when appended to the robot that reaches it soonest;
  ``(L)`` :math:`l_b = \max(0, \bar t_b - t_{\max,b})`.
  This is the estimate of :mod:`tasking.plan` (nothing is charged when no
  robot can reach the task), and ``tbar`` of an unscheduled task is what the
  exact MILP's is at its optimum, so a command deadline on it costs the same
  slack.
- requirements (rows labelled with the command), each a linear row over
  ``x`` with integer coefficients (:attr:`CircuitModel.req_lo` ``<= row <=``
  ``req_hi``):

  - assign (5.26) :math:`\sum_{i \in R'} y_{ij} = 1`; within the first N slots
    (5.27): ``ok`` with ``pos[j] + (p - N) ok <= p`` and
    ``ok <= sum_{i in R'} y[i, j]`` (defining rows) and ``ok = 1``;
    deadline (5.28) ``tbar[j] <= deadline``;
  - forbid (5.29) ``y[i, j] = 0``; exclude (5.34) ``arc(a+1 -> b+1) of i = 0``;
  - group (5.33) :math:`\sum_i g_i = 1`, (5.32)
    :math:`\sum_{j \in J} y_{ij} - k g_i \ge 0` (tasks counted, as in the
    exact formulation).

  With a requirement's ``slack`` set, each of its rows (not the defining
  ones) gets a ``slack`` entry equal to its violation
  ``max(0, lo - row, row - hi)``, costing ``slack`` per unit.

Objective: ``c @ x + offset`` with ``c`` = move costs on arcs, ``-rho`` on
``v``, :math:`\alpha_1` on ``w``, :math:`\alpha_2` on ``l`` and the slack
prices; every solution's values are exact (completion, idle and lateness are
equalities, not bounds), so any incumbent's objective is its plan's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from formulations.base import Routes
from formulations.circuit_search import heuristic_routes
from formulations.model import Block, BlockLookup, ModelBuilder, ProblemArrays
from formulations.requirements import (
    Requirement,
    dominant_tasks,
    precedence_arrays,
    touched_tasks,
)
from formulations.schedule import route_objective

__all__ = ["DEFAULT_SCALE", "CircuitFormulation", "CircuitModel", "heuristic_routes", "route_objective"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

DEFAULT_SCALE = 1000
"""Default number of integer units per time and cost unit."""

_MAX_COEF = 2**50  # keep objective coefficients far below CP-SAT's int64 limits


def _i64(values: ArrayLike) -> IntArray:
    return np.asarray(values, dtype=np.int64)


def _integral(values: FloatArray) -> bool:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    return bool(np.all(np.abs(v - np.rint(v)) <= 1e-9 * np.maximum(1.0, np.abs(v))))


@dataclass(frozen=True)
class CircuitModel(BlockLookup):
    """An immutable circuit model in solver-neutral arrays (module docstring).

    Attributes
    ----------
    data : ProblemArrays
        The problem (float data, for recomputing objectives).
    scale, obj_scale : int
        Integer units per time unit and per objective unit.
    c : ndarray, shape (num_x,)
        Objective per entry of ``x`` in float units; all zero asks for a
        feasibility solve (no objective).
    x_lo, x_hi : ndarray of int, shape (num_x,)
        Integer domain of each entry of ``x`` (solver units).
    x_scale : ndarray of int, shape (num_x,)
        Solver units per unit of each entry (``scale`` for times, else 1):
        ``x = X / x_scale``.
    col_blocks : tuple of Block
        Named ranges of ``x``; ``slack`` blocks carry their command's label.
    arc_robot, arc_tail, arc_head : ndarray of int, shape (num_arcs,)
        The arcs, per robot in the order of the module docstring; entry
        ``k`` is ``x[arc_start + k]``.
    arc_time : ndarray of int, shape (num_arcs,)
        Scaled execution time of each arc (0 for end and empty arcs).
    move_time : ndarray of int, shape (n, m + 1, m)
        Scaled ``E`` (0 where the move is impossible), for the estimates.
    can_visit : ndarray of bool, shape (n, m)
        Robot ``i`` has a route of at most ``p`` possible moves to ``b``.
    t_now : int
        Scaled current time.
    t_min, t_max : ndarray of int, shape (m,)
        Scaled windows (``t_max`` only meaningful where ``finite_max``).
    finite_max, hard, late : ndarray of bool, shape (m,)
        Finite ``t_max``; hard deadline; lateness charged (finite ``t_max``
        and ``alpha_late > 0``).
    t_hi : int
        Scaled upper bound on every completion and append time
        (:func:`formulations.exact.time_bounds`); ``t_hi + 1`` means "no robot".
    timing, wait, positions : bool
        Whether completion times, idle times and slot positions exist.
    cap : ndarray of bool, shape (n,)
        Robots that get the ``(P)`` cap row (those that can reach a task).
    req_indptr, req_index, req_coef : ndarray of int
        Requirement rows in CSR form over ``x`` (integer coefficients on the
        solver's integer values).
    req_lo, req_hi : ndarray of float
        Row bounds in solver units (``-inf``/``inf`` where open).
    req_relax : ndarray of bool
        Rows that carry the requirement (may get slack or an assumption
        literal); the others define auxiliary literals.
    req_slack_col : ndarray of int
        Index in ``x`` of each row's slack entry (-1 when hard).
    row_blocks : tuple of Block
        Named constraint ranges, structural ones first.
    struct_rows, struct_nnz, aux_vars : int
        Number of structural constraints, their variable occurrences, and
        auxiliary solver variables not in ``x``.
    exact : bool
        Scaling is exact (module docstring).
    prec_before, prec_after, prec_lag : ndarray of int
        Precedences (scaled lags): ``(PT)`` rows make the robot doing
        ``after`` wait, ``tbar[after] = max(A, t_min, tbar[before] + lag)``
        when both are scheduled.
    prec_lag_value : ndarray of float
        The same lags unscaled, as given: :meth:`objective_of` schedules with
        them (``prec_lag / scale`` is rounded to the scale's grid).
    offset : float
        Constant added to the objective.
    name : str
        Model name.
    """

    data: ProblemArrays
    scale: int
    obj_scale: int
    c: FloatArray
    x_lo: IntArray
    x_hi: IntArray
    x_scale: IntArray
    col_blocks: tuple[Block, ...]
    arc_robot: IntArray
    arc_tail: IntArray
    arc_head: IntArray
    arc_time: IntArray
    move_time: IntArray
    can_visit: BoolArray
    t_now: int
    t_min: IntArray
    t_max: IntArray
    finite_max: BoolArray
    hard: BoolArray
    late: BoolArray
    t_hi: int
    timing: bool
    wait: bool
    positions: bool
    cap: BoolArray
    req_indptr: IntArray
    req_index: IntArray
    req_coef: IntArray
    req_lo: FloatArray
    req_hi: FloatArray
    req_relax: BoolArray
    req_slack_col: IntArray
    row_blocks: tuple[Block, ...]
    struct_rows: int
    struct_nnz: int
    aux_vars: int
    exact: bool
    offset: float = 0.0
    name: str = "circuit"
    prec_before: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    prec_after: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    prec_lag: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    prec_lag_value: FloatArray = field(default_factory=lambda: np.zeros(0))

    # ------------------------------------------------------------------ sizes

    @property
    def num_x(self) -> int:
        """Length of the solution vector ``x``."""
        return int(self.c.size)

    @property
    def num_rows(self) -> int:
        """Number of solver constraints (structural and requirement rows)."""
        return self.struct_rows + self.num_req_rows

    @property
    def num_cols(self) -> int:
        """Number of solver variables: ``x`` plus the auxiliary ones."""
        return self.num_x + self.aux_vars

    @property
    def nnz(self) -> int:
        """Variable occurrences in all constraints (literals and linear terms)."""
        slack_terms = int(np.count_nonzero(self.req_slack_col >= 0))
        lengths = np.diff(self.req_indptr)
        two_sided = (self.req_slack_col >= 0) & np.isfinite(self.req_lo) & np.isfinite(self.req_hi)
        # a relaxed row is "slack = max(0, lo - row, row - hi)": the row appears once per finite side
        extra = int(lengths[two_sided].sum())
        return self.struct_nnz + int(self.req_index.size) + slack_terms + extra

    @property
    def num_req_rows(self) -> int:
        """Number of requirement rows."""
        return int(self.req_lo.size)

    @property
    def arc_start(self) -> int:
        """Index in ``x`` of the first arc literal."""
        return self.col_block("arc").start

    # ------------------------------------------------------------------ names

    def col_name(self, index: int) -> str:
        """Readable name of entry ``index`` of ``x``."""
        arc = self.col_block("arc")
        if arc.start <= index < arc.stop:
            k = index - arc.start
            return f"arc[i={self.arc_robot[k]}, from={self.arc_tail[k]}, to={self.arc_head[k]}]"
        return super().col_name(index)

    # -------------------------------------------------------------- objective

    def integer_objective(self) -> IntArray:
        """Integer objective coefficient of each entry of ``x`` (units of ``1/obj_scale``)."""
        return _i64(np.rint(self.c * self.obj_scale / self.x_scale))

    def without_objective(self) -> CircuitModel:
        """The same constraints with ``c = 0``: a feasibility model (any solution is optimal)."""
        return replace(self, c=np.zeros_like(self.c))

    @property
    def has_objective(self) -> bool:
        """False when ``c`` is all zero: any feasible solution is optimal."""
        return bool(np.any(self.c != 0.0))

    @property
    def objective_error_bound(self) -> float:
        """Most a proven optimum can exceed the float optimum: ``2 delta`` (0 when :attr:`exact`)."""
        if self.exact:
            return 0.0
        d = self.data
        n, m, p = d.n, d.m, d.horizon
        unit = self.x_scale / self.obj_scale
        err = np.abs(self.c - np.rint(self.c / unit) * unit)  # per unit of each entry, float units
        arc, v = self.col_block("arc"), self.col_block("v")
        rest = np.ones(self.num_x, dtype=bool)
        rest[arc.start : arc.stop] = rest[v.start : v.stop] = False
        span = np.maximum(np.abs(self.x_lo), np.abs(self.x_hi)) / self.x_scale
        delta = n * p * float(err[arc.start : arc.stop].max(initial=0.0))
        delta += min(m, n * p) * float(err[v.start : v.stop].max(initial=0.0))
        delta += float((err * span)[rest].sum())
        if self.wait:  # idle is charged only then
            delta += abs(d.alpha_idle) * n * (p + 1) / self.scale
        delta += abs(d.alpha_late) * int(self.late.sum()) * (p + 3) / (2.0 * self.scale)
        timed = (self.req_slack_col >= 0) & (self.x_scale[np.maximum(self.req_slack_col, 0)] > 1)
        prices = np.abs(self.c[self.req_slack_col[timed]])
        delta += float(prices.sum()) * (p + 2) / (2.0 * self.scale)
        return 2.0 * delta

    def routes_of(self, x: ArrayLike) -> Routes:
        """Follow each robot's arcs from its start (``x`` as in the module docstring)."""
        xv = np.asarray(x, dtype=np.float64)
        a0 = self.arc_start
        used = np.flatnonzero(xv[a0 : a0 + self.arc_robot.size] > 0.5)
        succ: list[dict[int, int]] = [{} for _ in range(self.data.n)]
        for k in used.tolist():
            succ[int(self.arc_robot[k])][int(self.arc_tail[k])] = int(self.arc_head[k])
        routes: Routes = []
        for i in range(self.data.n):
            route: list[int] = []
            node = succ[i].get(0, 0)
            while node != 0 and len(route) <= self.data.m:
                route.append(node - 1)
                node = succ[i].get(node, 0)
            routes.append(route)
        return routes

    def objective_of(self, x: ArrayLike) -> float:
        """Objective of solution ``x`` recomputed in floats.

        The routes' library objective (:func:`route_objective`) plus the slack
        cost; 0 for a feasibility model (``c`` all zero).
        """
        if not self.has_objective:
            return 0.0
        xv = np.asarray(x, dtype=np.float64)
        prec = (self.prec_before, self.prec_after, self.prec_lag_value)
        value = route_objective(self.data, self.routes_of(xv), prec) + self.offset
        for b in self.col_blocks:
            if b.name.startswith("slack"):
                value += float(self.c[b.start : b.stop] @ xv[b.start : b.stop])
        return value


# ---------------------------------------------------------------------- building


class _Layout:
    """The entries of ``x`` while a model is built: the shared builder's columns and their scales.

    Columns are integer (the bounds are the solver's integer domains); ``size`` is where
    the first new entry goes (after a built model's, when requirements extend it).
    """

    def __init__(self, size: int = 0) -> None:
        self.cols = ModelBuilder(first_col=size)
        self.sc: list[IntArray] = []

    def add(
        self,
        name: str,
        shape: tuple[int, ...],
        axes: tuple[str, ...],
        *,
        lo: ArrayLike = 0,
        hi: ArrayLike = 1,
        cost: ArrayLike = 0.0,
        scale: int = 1,
        label: str | None = None,
    ) -> IntArray:
        out = self.cols.add_cols(
            name, shape, axes, lb=_i64(lo), ub=_i64(hi), cost=cost, integer=True, label=label
        )
        self.sc.append(np.full(out.size, scale, dtype=np.int64))
        return out

    @property
    def blocks(self) -> tuple[Block, ...]:
        return self.cols.col_arrays()[4]

    def arrays(self) -> tuple[FloatArray, IntArray, IntArray, IntArray]:
        """Cost, integer bounds and scale of every entry added."""
        c, lo, hi, _, _ = self.cols.col_arrays()
        sc = np.concatenate(self.sc) if self.sc else np.zeros(0, dtype=np.int64)
        return c, _i64(lo), _i64(hi), _i64(sc)


@dataclass
class _Rows:
    """Accumulates requirement rows and their blocks."""

    first: int
    terms: list[tuple[IntArray, IntArray]] = field(default_factory=list)
    lo: list[float] = field(default_factory=list)
    hi: list[float] = field(default_factory=list)
    relax: list[bool] = field(default_factory=list)
    blocks: list[Block] = field(default_factory=list)
    slack: list[float | None] = field(default_factory=list)
    units: list[int] = field(default_factory=list)

    def block(
        self,
        name: str,
        label: str,
        rows: Sequence[tuple[ArrayLike, ArrayLike, float, float]],
        *,
        relax: bool = True,
        slack: float | None = None,
        axes: tuple[str, ...] = ("cmd",),
        unit: int = 1,
    ) -> None:
        """Append rows ``lo <= coefs @ x[cols] <= hi``; ``unit``: solver units per unit of violation."""
        self.units.append(unit)
        start = self.first + len(self.lo)
        for cols, coefs, lo, hi in rows:
            cc, vv = np.broadcast_arrays(_i64(cols), _i64(coefs))
            self.terms.append((cc.reshape(-1).copy(), vv.reshape(-1).copy()))
            self.lo.append(float(lo))
            self.hi.append(float(hi))
            self.relax.append(relax)
            self.slack.append(slack if relax else None)
        self.blocks.append(Block(name, start, start + len(rows), (len(rows),), axes, label))


def _reachable(poss: BoolArray, p: int) -> BoolArray:
    """Tasks robot ``i`` can reach from its start within ``p`` possible moves."""
    n, _, m = poss.shape
    out = np.zeros((n, m), dtype=bool)
    for i in range(n):
        moves = poss[i, 1:, :] & ~np.eye(m, dtype=bool)
        seen = poss[i, 0, :].copy()
        frontier = seen.copy()
        for _ in range(p - 1):
            if not frontier.any():
                break
            nxt = moves[frontier].any(axis=0) & ~seen
            seen |= nxt
            frontier = nxt
        out[i] = seen
    return out


def _time_bounds_scaled(data: ProblemArrays, E_s: IntArray, tmin_s: IntArray, tnow_s: int) -> int:
    finite = data.possible
    e_max = int(E_s[finite].max()) if finite.any() else 0
    t0 = max(tnow_s, int(tmin_s.max()) if data.m else tnow_s)
    return t0 + (data.horizon + 1) * e_max


class CircuitFormulation:
    """Per-robot circuits with a slot counter, for CP solvers (module docstring).

    Parameters
    ----------
    scale : int
        Integer units per time and cost unit (default :data:`DEFAULT_SCALE`).
    positions : bool, optional
        Add the slot positions ``pos`` even without a command that needs
        them (``None``, the default: only when needed).
    dominance : bool
        Fix ``v[b] = 1`` for tasks some optimal plan schedules
        (:func:`formulations.requirements.dominant_tasks`).

    Attributes
    ----------
    name : str
        ``"circuit"``.
    """

    name = "circuit"

    def __init__(
        self, *, scale: int = DEFAULT_SCALE, positions: bool | None = None, dominance: bool = True
    ) -> None:
        if int(scale) < 1:
            raise ValueError(f"scale must be a positive integer, got {scale!r}")
        self.scale = int(scale)
        self.positions = positions
        self.dominance = dominance

    def build(self, data: ProblemArrays, requirements: Sequence[Requirement] = ()) -> CircuitModel:
        """Build the circuit model for ``data`` with supervisor ``requirements``.

        Parameters
        ----------
        data : ProblemArrays
            The problem.
        requirements : sequence of Requirement
            Supervisor constraints, appended by :meth:`extend`; a deadline
            among them makes the model carry completion times, a
            ``within_first`` makes it carry slot positions.
        """
        n, m, p, s = data.n, data.m, data.horizon, self.scale
        poss = data.possible
        can = _reachable(poss, p)
        scaled = np.where(poss, data.E * s, 0.0)
        E_s = _i64(np.rint(scaled))
        K_f = np.where(poss, data.K, 0.0)
        tmin_s = _i64(np.rint(data.t_min * s))
        finite_max = np.isfinite(data.t_max)
        tmax_s = _i64(np.rint(np.where(finite_max, data.t_max, 0.0) * s))
        tnow_s = int(round(data.t_now * s))
        # times exact here; the objective's integrality is checked by _with_objective_scale
        exact = (
            _integral(scaled[poss])
            and _integral(data.t_min * s)
            and _integral(data.t_max[finite_max] * s)
            and _integral(np.array([data.t_now * s]))
        )

        # ---- arcs, robot by robot: empty loop, first moves, successor moves, ends
        robots: list[IntArray] = []
        tails: list[IntArray] = []
        heads: list[IntArray] = []
        costs: list[FloatArray] = []
        times: list[IntArray] = []
        for i in range(n):
            first = np.flatnonzero(poss[i, 0, :] & can[i])
            succ = poss[i, 1:, :] & can[i][:, None] & can[i][None, :] & ~np.eye(m, dtype=bool)
            sa, sb = (x.astype(np.int64) for x in np.nonzero(succ))
            ends = np.flatnonzero(can[i])
            t = np.concatenate([[0], np.zeros(first.size, np.int64), sa + 1, ends + 1])
            h = np.concatenate([[0], first + 1, sb + 1, np.zeros(ends.size, np.int64)])
            robots.append(np.full(t.size, i, dtype=np.int64))
            tails.append(_i64(t))
            heads.append(_i64(h))
            costs.append(np.concatenate([[0.0], K_f[i, 0, first], K_f[i, sa + 1, sb], np.zeros(ends.size)]))
            times.append(
                _i64(np.concatenate([[0], E_s[i, 0, first], E_s[i, sa + 1, sb], np.zeros(ends.size)]))
            )
        arc_robot = np.concatenate(robots) if robots else np.zeros(0, np.int64)
        arc_tail = np.concatenate(tails) if tails else np.zeros(0, np.int64)
        arc_head = np.concatenate(heads) if heads else np.zeros(0, np.int64)
        arc_cost = np.concatenate(costs) if costs else np.zeros(0)
        arc_time = np.concatenate(times) if times else np.zeros(0, np.int64)

        # ---- which timing families the data need (as in the exact MILP)
        late = finite_max & (data.alpha_late > 0)
        hard = data.hard_deadline & finite_max
        e_in = np.where(poss, data.E, np.inf)
        if m:
            e_in[:, 1:, :][:, np.eye(m, dtype=bool)] = np.inf
        earliest = data.t_now + (e_in.min(axis=(0, 1)) if m else np.zeros(0))
        wait_set = (data.t_min > earliest + 1e-9) & np.isfinite(earliest) & (data.alpha_idle > 0)
        pb, pa, plag = precedence_arrays(requirements)
        if pb.size and data.alpha_idle > 0:
            wait_set = np.ones(m, dtype=bool)  # a robot may wait for another's task
        plag_s = _i64(np.rint(plag * s))
        exact = exact and _integral(plag * s)
        deadline_req = any(r.needs_timing() for r in requirements)
        timing = bool(late.any() or hard.any() or wait_set.any() or deadline_req)
        wait = bool(timing and wait_set.any())
        within_req = any(r.needs_positions(p) for r in requirements)
        positions = bool(within_req if self.positions is None else self.positions or within_req)
        t_hi = _time_bounds_scaled(data, E_s, tmin_s, tnow_s)
        if pb.size:
            e_max = int(E_s[poss].max()) if poss.any() else 0
            t0 = max(tnow_s, int(tmin_s.max()) if m else tnow_s)
            t_hi = max(t_hi, t0 + (min(m, n * p) + 1) * max(e_max, int(plag_s.max())))
        cap = can.sum(axis=1) > 0

        # ---- x
        lay = _Layout()
        lay.add("arc", (arc_robot.size,), ("arc",), cost=arc_cost)
        lay.add("y", (n, m), ("i", "b"), hi=can.astype(np.int64))
        lay.add("v", (m,), ("b",), hi=can.any(axis=0).astype(np.int64), cost=-data.revenue)
        if positions:
            lay.add("pos", (m,), ("b",), hi=np.where(can.any(axis=0), p, 0))
        if timing:
            lay.add("tbar", (m,), ("b",), lo=tmin_s, hi=np.maximum(t_hi, tmin_s), scale=s)
            if wait:
                lay.add("w", (m,), ("b",), hi=t_hi, cost=data.alpha_idle, scale=s)
            if late.any():
                lay.add("l", (m,), ("b",), hi=np.where(late, t_hi, 0), cost=data.alpha_late, scale=s)
        c, x_lo, x_hi, x_scale = lay.arrays()

        blocks, nnz, aux = _structure(
            n,
            m,
            arc_robot,
            arc_tail,
            arc_head,
            can,
            cap,
            positions,
            timing,
            wait,
            hard,
            late,
            poss,
            int(pb.size),
        )
        struct_rows = blocks[-1].stop if blocks else 0
        model = CircuitModel(
            data=data,
            scale=s,
            obj_scale=s,
            c=c,
            x_lo=x_lo,
            x_hi=x_hi,
            x_scale=x_scale,
            col_blocks=tuple(lay.blocks),
            arc_robot=arc_robot,
            arc_tail=arc_tail,
            arc_head=arc_head,
            arc_time=arc_time,
            move_time=E_s,
            can_visit=can,
            t_now=tnow_s,
            t_min=tmin_s,
            t_max=tmax_s,
            finite_max=finite_max,
            hard=hard,
            late=late,
            t_hi=t_hi,
            timing=timing,
            wait=wait,
            positions=positions,
            cap=cap,
            req_indptr=np.zeros(1, dtype=np.int64),
            req_index=np.zeros(0, dtype=np.int64),
            req_coef=np.zeros(0, dtype=np.int64),
            req_lo=np.zeros(0),
            req_hi=np.zeros(0),
            req_relax=np.zeros(0, dtype=bool),
            req_slack_col=np.zeros(0, dtype=np.int64),
            row_blocks=tuple(blocks),
            struct_rows=struct_rows,
            struct_nnz=nnz,
            aux_vars=aux,
            exact=exact,
            prec_before=pb,
            prec_after=pa,
            prec_lag=plag_s,
            prec_lag_value=np.asarray(plag, dtype=np.float64),
        )
        out = self.extend(data, _with_objective_scale(model), requirements)
        if self.dominance:
            fix = dominant_tasks(data, requirements, can) & can.any(axis=0)
            v = out.col_block("v")
            lo = out.x_lo.copy()
            lo[v.start : v.stop] = np.maximum(lo[v.start : v.stop], fix)
            out = replace(out, x_lo=lo)
        return out

    def extend(
        self, data: ProblemArrays, model: CircuitModel, requirements: Sequence[Requirement]
    ) -> CircuitModel:
        """Append supervisor requirements to a built model (module docstring).

        Raises
        ------
        ValueError
            A requirement names a robot or task out of range, or needs
            completion times or slot positions that ``model`` lacks (rebuild
            it with the requirement).
        """
        if not requirements:
            return model
        m, s = data.m, model.scale
        # new commands may undo the dominance of tasks fixed as scheduled (requirements.dominant_tasks)
        v_blk = model.col_block("v")
        lo_v = model.x_lo.copy()
        lo_v[v_blk.start : v_blk.stop][touched_tasks(requirements, m)] = 0
        model = replace(model, x_lo=lo_v)
        lay = _Layout(size=model.num_x)
        rows = _Rows(first=model.num_rows)
        cidx = _CircuitIndex(model, lay, rows)
        for req in requirements:
            cidx.current = req
            req.circuit(cidx)
        exact = model.exact and cidx.exact

        # slack entries, one block per requirement block with slack (bounded by the row's range)
        _, lo_req, hi_req, _ = lay.arrays()
        x_lo_all = np.concatenate([model.x_lo, lo_req])
        x_hi_all = np.concatenate([model.x_hi, hi_req])
        slack_col = np.full(len(rows.lo), -1, dtype=np.int64)
        base = rows.first
        for blk in rows.blocks:
            local = range(blk.start - base, blk.stop - base)
            price = [rows.slack[r] for r in local]
            if not local or price[0] is None:
                continue
            his = []
            unit = rows.units[rows.blocks.index(blk)]
            for r in local:
                cols, coefs = rows.terms[r]
                lo_e = float(np.sum(np.where(coefs > 0, coefs * x_lo_all[cols], coefs * x_hi_all[cols])))
                hi_e = float(np.sum(np.where(coefs > 0, coefs * x_hi_all[cols], coefs * x_lo_all[cols])))
                his.append(max(0.0, rows.lo[r] - lo_e, hi_e - rows.hi[r]))
                if cols.size and model.timing and int(cols[0]) in _range(model, "tbar"):
                    unit = s
            cost = float(price[0] or 0.0)
            cols_new = lay.add(
                "slack",
                (len(local),),
                ("row",),
                hi=_i64(np.ceil(his)),
                cost=cost,
                scale=unit,
                label=blk.label,
            )
            slack_col[list(local)] = cols_new
        c_new, lo_new, hi_new, sc_new = lay.arrays()
        lengths = np.array([t[0].size for t in rows.terms], dtype=np.int64)
        indptr = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
        index = np.concatenate([t[0] for t in rows.terms]) if rows.terms else np.zeros(0, np.int64)
        coef = np.concatenate([t[1] for t in rows.terms]) if rows.terms else np.zeros(0, np.int64)
        old_len = model.req_index.size
        out_model = replace(
            model,
            c=np.concatenate([model.c, c_new]),
            x_lo=np.concatenate([model.x_lo, lo_new]),
            x_hi=np.concatenate([model.x_hi, hi_new]),
            x_scale=np.concatenate([model.x_scale, sc_new]),
            col_blocks=model.col_blocks + tuple(lay.blocks),
            req_indptr=np.concatenate([model.req_indptr, indptr[1:] + old_len]),
            req_index=np.concatenate([model.req_index, _i64(index)]),
            req_coef=np.concatenate([model.req_coef, _i64(coef)]),
            req_lo=np.concatenate([model.req_lo, np.array(rows.lo, dtype=np.float64)]),
            req_hi=np.concatenate([model.req_hi, np.array(rows.hi, dtype=np.float64)]),
            req_relax=np.concatenate([model.req_relax, np.array(rows.relax, dtype=bool)]),
            req_slack_col=np.concatenate([model.req_slack_col, slack_col]),
            row_blocks=model.row_blocks + tuple(rows.blocks),
            exact=exact,
        )
        return _with_objective_scale(out_model)

    def decode(self, data: ProblemArrays, model: CircuitModel, x: NDArray[np.float64]) -> Routes:
        """Routes of solution ``x`` (see :meth:`CircuitModel.routes_of`)."""
        return model.routes_of(x)

    def encode(self, data: ProblemArrays, model: CircuitModel, routes: Routes) -> FloatArray:
        """Arc, visit and position entries of ``x`` for ``routes``; other entries ``nan``.

        A move the model has no arc for leaves that robot's arcs unknown.
        """
        x = np.full(model.num_x, np.nan)
        a0 = model.arc_start
        arcs = {
            (int(i), int(a), int(b)): a0 + k
            for k, (i, a, b) in enumerate(zip(model.arc_robot, model.arc_tail, model.arc_head, strict=True))
        }
        y = model.col_block("y")
        v = model.col_block("v")
        pos = model.col_block("pos") if model.has_col_block("pos") else None
        x[y.start : y.stop] = 0.0
        x[v.start : v.stop] = 0.0
        if pos is not None:
            x[pos.start : pos.stop] = 0.0
        for i in range(data.n):
            route = list(routes[i]) if i < len(routes) else []
            nodes = [0, *(j + 1 for j in route), 0] if route else [0, 0]
            cols = [arcs.get((i, a, b)) for a, b in zip(nodes[:-1], nodes[1:], strict=True)]
            mine = model.arc_robot == i
            if all(k is not None for k in cols):
                x[a0 : a0 + model.arc_robot.size][mine] = 0.0
                x[[k for k in cols if k is not None]] = 1.0
            for slot, j in enumerate(route, start=1):
                x[y.start + i * data.m + j] = 1.0
                x[v.start + j] = 1.0
                if pos is not None:
                    x[pos.start + j] = float(slot)
        return x


class _CircuitIndex:
    """The circuit model's variables, for :meth:`Requirement.circuit` (:class:`CircuitIndex`)."""

    def __init__(self, model: CircuitModel, lay: _Layout, rows: _Rows) -> None:
        d = model.data
        self.model, self.lay, self.rows = model, lay, rows
        self.K = d.K
        self.n, self.m, self.p, self.scale, self.t_hi = d.n, d.m, d.horizon, model.scale, model.t_hi
        self.y0 = model.col_block("y").start
        self.v0 = model.col_block("v").start
        self.arc_of = {
            (int(i), int(a), int(b)): model.arc_start + k
            for k, (i, a, b) in enumerate(zip(model.arc_robot, model.arc_tail, model.arc_head, strict=True))
        }
        self.exact = True
        self.current: Requirement | None = None

    @property
    def _label(self) -> str:
        return self.current.label if self.current is not None else "requirement"

    def y(self, robots: IntArray, tasks: IntArray) -> IntArray:
        return _i64(self.y0 + _i64(robots) * self.m + _i64(tasks))

    def v(self, tasks: IntArray) -> IntArray:
        return _i64(self.v0 + _i64(tasks))

    def arc(self, robot: int, a: int, b: int) -> int | None:
        return self.arc_of.get((int(robot), int(a) + 1, int(b) + 1))

    def moves(self, robots: IntArray) -> tuple[IntArray, IntArray, IntArray, IntArray]:
        md = self.model
        into = md.arc_head != 0
        q_all, c_all, conf_all, t_all = [], [], [], []
        for q, i in enumerate(_i64(robots).tolist()):
            sel = np.flatnonzero(into & (md.arc_robot == i))
            q_all.append(np.full(sel.size, q, dtype=np.int64))
            c_all.append(md.arc_start + sel)
            conf_all.append(md.arc_tail[sel])
            t_all.append(md.arc_head[sel] - 1)

        def cat(parts: list[IntArray]) -> IntArray:
            return _i64(np.concatenate(parts)) if parts else np.zeros(0, dtype=np.int64)

        return cat(q_all), cat(c_all), cat(conf_all), cat(t_all)

    def tbar(self, task: int) -> int:
        if not self.model.timing:
            raise ValueError(
                f"{self._label}: the model has no completion times; rebuild it with this requirement"
            )
        return int(self.model.col_block("tbar").start + task)

    def pos(self, task: int) -> int:
        if not self.model.has_col_block("pos"):
            raise ValueError(
                f"{self._label}: the model has no slot positions; rebuild it with this requirement"
            )
        return int(self.model.col_block("pos").start + task)

    def add_var(
        self, name: str, shape: tuple[int, ...], axes: tuple[str, ...], *, lo: int, hi: int
    ) -> IntArray:
        return self.lay.add(name, shape, axes, lo=lo, hi=hi, label=self._label)

    def add_rows(
        self,
        name: str,
        rows: Sequence[tuple[Sequence[int] | IntArray, Sequence[int] | IntArray, float, float]],
        *,
        relax: bool = True,
        axes: tuple[str, ...] = ("cmd",),
        unit: int = 1,
    ) -> None:
        slack = self.current.slack if self.current is not None else None
        self.rows.block(name, self._label, list(rows), relax=relax, slack=slack, axes=axes, unit=unit)

    def inexact(self) -> None:
        self.exact = False


def _range(model: CircuitModel, name: str) -> range:
    if not model.has_col_block(name):
        return range(0)
    b = model.col_block(name)
    return range(b.start, b.stop)


def _with_objective_scale(model: CircuitModel) -> CircuitModel:
    """Choose ``obj_scale = scale * r`` (module docstring) and refresh :attr:`CircuitModel.exact`."""
    base = model.c * model.scale / model.x_scale
    big = float(np.abs(base).max()) if base.size else 0.0
    chosen = None
    for r in (1, 10, 100, 1000):
        if big * r > _MAX_COEF:
            break
        chosen = r
        if _integral(base * r):
            return replace(model, obj_scale=model.scale * r)
    r = chosen or 1
    return replace(model, obj_scale=model.scale * r, exact=False)


def _structure(
    n: int,
    m: int,
    arc_robot: IntArray,
    arc_tail: IntArray,
    arc_head: IntArray,
    can: BoolArray,
    cap: BoolArray,
    positions: bool,
    timing: bool,
    wait: bool,
    hard: BoolArray,
    late: BoolArray,
    poss: BoolArray,
    n_prec: int = 0,
) -> tuple[list[Block], int, int]:
    """Row blocks, variable occurrences and auxiliary variables of the structural constraints.

    The backend adds exactly these constraints in this order.
    """
    blocks: list[Block] = []
    nnz = 0
    aux = 0

    def add(
        name: str, shape: tuple[int, ...], axes: tuple[str, ...], terms: int, label: str | None = None
    ) -> None:
        nonlocal nnz
        start = blocks[-1].stop if blocks else 0
        size = int(np.prod(shape)) if shape else 1
        if size == 0:
            return
        blocks.append(Block(name, start, start + size, shape, axes, label or name))
        nnz += terms

    into = arc_head != 0
    from_start = into & (arc_tail == 0)
    add("circuit", (n,), ("i",), int(arc_robot.size) + n * m)
    add("(X1)", (m,), ("b",), m + int(can.sum()))
    add("(P)", (int(cap.sum()),), ("robot",), int(can[cap].sum()) + int(cap.sum()))
    if positions:
        k_in = int(into.sum())
        add("(S1)", (k_in,), ("arc",), 3 * k_in - int(from_start.sum()))
        add("(S0)", (m,), ("b",), 2 * m)
    if timing:
        jl = np.flatnonzero(late)
        nl = int(jl.size)
        aux += m + nl * (n + 2)  # arrivals A; H[i], S, r per lateness task
        k_in = int(into.sum())
        add("(T1)", (k_in,), ("arc",), 3 * k_in - int(from_start.sum()))
        add("(T0)", (m,), ("b",), 2 * m + nl)
        if n_prec:
            aux += n_prec  # release time of each precedence
            add("(PT)", (n_prec, 3), ("prec", "case"), 7 * n_prec)
        add("(T2)", (m,), ("b",), 2 * m + n_prec)
        if wait:
            add("(W)", (m, 2), ("b", "case"), 6 * m)
        nh = int(hard.sum())
        add("(H)", (nh,), ("hard_task",), 2 * nh, label="(5.28)")
        if nl:
            e1 = 0
            terms = 0
            for b in jl.tolist():
                for i in range(n):
                    ends = np.flatnonzero(can[i])
                    e1 += 1 + ends.size
                    terms += 2  # empty route: H = t_now + E or BIG
                    movable = poss[i, ends + 1, b] & (ends != b)
                    terms += 3 * int(movable.sum()) + 2 * int((~movable).sum())
            add("(E1)", (e1,), ("end",), terms)
            add("(E2)", (nl,), ("late_task",), nl * (1 + n))
            add("(E3)", (nl, 2), ("late_task", "side"), 4 * nl)
            add("(L2)", (nl,), ("late_task",), 4 * nl)
            add("(L)", (nl,), ("late_task",), 2 * nl)
    return blocks, nnz, aux
