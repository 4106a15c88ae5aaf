"""OR-Tools CP-SAT on the circuit formulation (extra ``ortools``).

CP-SAT solves a :class:`formulations.circuit.CircuitModel`, not a MILP
matrix: one ``add_circuit`` per robot (start node, task nodes with
self-loops when skipped, end arcs for open routes), the slot counter, exact
completion/idle/lateness equalities and the requirement rows, all in the
integers the formulation scaled (its module docstring).  ``ortools`` is only
imported inside the methods.

Options map to CP-SAT parameters: ``time_limit`` -> ``max_time_in_seconds``
(less what the translation and the hint's local search took: the limit is the call's),
``mip_rel_gap`` -> ``relative_gap_limit``, ``threads`` -> ``num_workers``
(default 1: with one worker and a fixed ``seed`` -> ``random_seed`` the
search, its incumbents and the result are reproducible), ``verbose`` ->
``log_search_progress``.

Results: the objective is recomputed in floats from the solution's routes
(:meth:`CircuitModel.objective_of`), the bound is CP-SAT's integer bound
divided by ``obj_scale`` (exact for exactly scaled models; otherwise it is
within the model's rounding bound and is clipped to the objective).  An
infeasible model with supervisor rows gets an irreducible set of them in
``iis_rows``: the rows are re-solved without objective under one assumption
literal each (CP-SAT only returns useful cores without an objective), and
the core is shrunk by a deletion filter.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from formulations.circuit import CircuitFormulation, CircuitModel, heuristic_routes
from formulations.model import MilpModel
from tasking.plan import Status
from tasking.planning.backends.base import (
    CallbackGuard,
    Capabilities,
    IncumbentCallback,
    SolveOptions,
    SolverResult,
)

if TYPE_CHECKING:
    from ortools.sat.python import cp_model

__all__ = ["DEFAULT_PARAMETERS", "CpSatBackend", "CpSatModel", "check_parameters", "to_cp_model"]

_BOOL_BLOCKS = frozenset({"arc", "y", "v", "g", "ok"})
_HINT_SHARE = 0.1  # most of a time limit spent on the hint's local search
_HINT_KICKS = 8  # perturbation rounds of the hint's local search
_CORE_SECONDS = 10.0  # budget of the infeasible-core search when the solve has no time limit


@dataclass
class CpSatModel:
    """A CircuitModel translated to CP-SAT.

    Attributes
    ----------
    model : cp_model.CpModel
        The CP-SAT model.
    x : list of cp_model.IntVar
        One variable per entry of the circuit model's ``x``; they are the
        first variables of ``model`` (solution index = entry index).
    assumptions : list of (int, cp_model.IntVar)
        Requirement row (global index) and its assumption literal, when built
        with ``assume=True``.
    """

    model: cp_model.CpModel
    x: list[cp_model.IntVar]
    assumptions: list[tuple[int, cp_model.IntVar]] = field(default_factory=list)


def to_cp_model(model: CircuitModel, *, objective: bool = True, assume: bool = False) -> CpSatModel:
    """Translate ``model`` into a CP-SAT model.

    Parameters
    ----------
    model : CircuitModel
        The arrays (:mod:`formulations.circuit`).
    objective : bool
        Minimise the integer objective (else a feasibility model).
    assume : bool
        Enforce each hard requirement row through its own assumption literal
        (for infeasibility cores).

    Returns
    -------
    CpSatModel
        Without ``assume``, the model has exactly ``model.num_rows``
        constraints and ``model.num_cols`` variables, in the order of
        :attr:`CircuitModel.row_blocks`.
    """
    from ortools.sat.python import cp_model as cpm

    cp = cpm.CpModel()
    d = model.data
    n, m = d.n, d.m
    xs: list[cpm.IntVar] = []
    for blk in model.col_blocks:
        lo, hi = model.x_lo[blk.start : blk.stop].tolist(), model.x_hi[blk.start : blk.stop].tolist()
        if blk.name in _BOOL_BLOCKS:
            xs.extend(
                cp.new_bool_var("") if lo_ < 1 <= h else cp.new_int_var(min(lo_, 1), min(h, 1), "")
                for lo_, h in zip(lo, hi, strict=True)
            )
        else:
            xs.extend(cp.new_int_var(lo_, hi_, "") for lo_, hi_ in zip(lo, hi, strict=True))
    a0 = model.arc_start
    y0 = model.col_block("y").start
    v0 = model.col_block("v").start
    robot, tail, head = model.arc_robot.tolist(), model.arc_tail.tolist(), model.arc_head.tolist()
    can = model.can_visit

    def y(i: int, b: int) -> cpm.IntVar:
        return xs[y0 + i * m + b]

    v = xs[v0 : v0 + m]
    # circuit[i]
    per_robot: list[list[tuple[int, int, Any]]] = [[] for _ in range(n)]
    for k in range(len(robot)):
        per_robot[robot[k]].append((tail[k], head[k], xs[a0 + k]))
    for i in range(n):
        loops = [(b + 1, b + 1, ~y(i, b)) for b in range(m)]
        cp.add_circuit(per_robot[i] + loops)
    # (X1)
    for b in range(m):
        ys = [y(i, b) for i in range(n) if can[i, b]]
        cp.add_linear_constraint(cpm.LinearExpr.sum(ys) - v[b], 0, 0)
    # (P)
    p = d.horizon
    for i in np.flatnonzero(model.cap).tolist():
        mine = [y(i, b) for b in range(m) if can[i, b]]
        cap = min(p, len(mine))
        empty = per_robot[i][0][2]  # the loop 0 -> 0 comes first
        cp.add_linear_constraint(cpm.LinearExpr.sum(mine) + cap * empty, 0, cap)
    into = [k for k in range(len(robot)) if head[k] != 0]
    if model.positions:
        pos = xs[model.col_block("pos").start :][:m]
        for k in into:
            h, t = head[k] - 1, tail[k] - 1
            ex = pos[h] if t < 0 else pos[h] - pos[t]
            cp.add_linear_constraint(ex, 1, 1).only_enforce_if(xs[a0 + k])
        for b in range(m):
            cp.add_linear_constraint(pos[b], 0, 0).only_enforce_if(~v[b])
    if model.timing:
        tb = xs[model.col_block("tbar").start :][:m]
        tmin = model.t_min.tolist()
        top = max([model.t_hi, *tmin])
        A = [cp.new_int_var(0, top, "") for _ in range(m)]
        jl = np.flatnonzero(model.late).tolist()
        big = model.t_hi + 1
        H = {(i, b): cp.new_int_var(0, big, "") for b in jl for i in range(n)}
        S = {b: cp.new_int_var(0, big, "") for b in jl}
        R = {b: cp.new_bool_var("") for b in jl}
        times = model.arc_time.tolist()
        for k in into:  # (T1)
            h, t = head[k] - 1, tail[k] - 1
            if t < 0:
                val = model.t_now + times[k]
                cp.add_linear_constraint(A[h], val, val).only_enforce_if(xs[a0 + k])
            else:
                cp.add_linear_constraint(A[h] - tb[t], times[k], times[k]).only_enforce_if(xs[a0 + k])
        for b in range(m):  # (T0)
            when = [~v[b], ~R[b]] if b in R else [~v[b]]
            cp.add_linear_constraint(A[b], tmin[b], tmin[b]).only_enforce_if(when)
        waits: list[list[Any]] = [[] for _ in range(m)]
        n_prec = int(model.prec_before.size)
        if n_prec:  # (PT): release P = tbar[before] + lag when both are scheduled, else 0
            for a_, b_, lag in zip(
                model.prec_before.tolist(), model.prec_after.tolist(), model.prec_lag.tolist(), strict=True
            ):
                P = cp.new_int_var(0, top + max(0, lag), "")
                cp.add_linear_constraint(P - tb[a_], lag, lag).only_enforce_if([v[a_], v[b_]])
                cp.add_linear_constraint(P, 0, 0).only_enforce_if(~v[a_])
                cp.add_linear_constraint(P, 0, 0).only_enforce_if(~v[b_])
                waits[b_].append(P)
        for b in range(m):  # (T2)
            cp.add_max_equality(tb[b], [A[b], tmin[b], *waits[b]])
        if model.wait:  # (W)
            w = xs[model.col_block("w").start :][:m]
            for b in range(m):
                cp.add_linear_constraint(w[b] - tb[b] + A[b], 0, 0).only_enforce_if(v[b])
                cp.add_linear_constraint(w[b], 0, 0).only_enforce_if(~v[b])
        tmax = model.t_max.tolist()
        for b in np.flatnonzero(model.hard).tolist():  # (H)
            cp.add_linear_constraint(tb[b], cpm.INT_MIN, tmax[b]).only_enforce_if(v[b])
        if jl:
            _add_lateness(cp, model, xs, v, tb, A, H, S, R, jl)
    # requirement rows
    out = CpSatModel(cp, xs)
    ptr, idx, coef = model.req_indptr, model.req_index.tolist(), model.req_coef.tolist()
    for r in range(model.num_req_rows):
        a, b_ = int(ptr[r]), int(ptr[r + 1])
        ex = cpm.LinearExpr.weighted_sum([xs[j] for j in idx[a:b_]], coef[a:b_])
        lo, hi = float(model.req_lo[r]), float(model.req_hi[r])
        sc = int(model.req_slack_col[r])
        if sc >= 0:
            parts: list[Any] = [0]
            if math.isfinite(lo):
                parts.append(int(lo) - ex)
            if math.isfinite(hi):
                parts.append(ex - int(hi))
            cp.add_max_equality(xs[sc], parts)
            continue
        ct = cp.add_linear_constraint(
            ex, int(lo) if math.isfinite(lo) else cpm.INT_MIN, int(hi) if math.isfinite(hi) else cpm.INT_MAX
        )
        if assume and model.req_relax[r]:
            lit = cp.new_bool_var("")
            ct.only_enforce_if(lit)
            out.assumptions.append((model.struct_rows + r, lit))
    if out.assumptions:
        cp.add_assumptions([lit for _, lit in out.assumptions])
    if objective and model.has_objective:
        cf = model.integer_objective()
        nz = np.flatnonzero(cf).tolist()
        cp.minimize(cpm.LinearExpr.weighted_sum([xs[j] for j in nz], cf[nz].tolist()))
    return out


def _add_lateness(
    cp: cp_model.CpModel,
    model: CircuitModel,
    xs: list[cp_model.IntVar],
    v: list[cp_model.IntVar],
    tb: list[cp_model.IntVar],
    A: list[cp_model.IntVar],
    H: dict[tuple[int, int], cp_model.IntVar],
    S: dict[int, cp_model.IntVar],
    R: dict[int, cp_model.IntVar],
    jl: list[int],
) -> None:
    """Lateness rows (E1)-(E3), (L2), (L) of :mod:`formulations.circuit`."""
    d = model.data
    n = d.n
    big = model.t_hi + 1
    poss = d.possible
    et = model.move_time
    a0 = model.arc_start
    # end configuration literals of each robot: the empty loop, then its end arcs in task order
    ends: list[list[tuple[int, Any]]] = [[] for _ in range(n)]
    for k in range(model.arc_robot.size):
        i, t, h = int(model.arc_robot[k]), int(model.arc_tail[k]), int(model.arc_head[k])
        if h == 0:
            ends[i].append((t, xs[a0 + k]))
    for b in jl:  # (E1)
        for i in range(n):
            for c, lit in ends[i]:
                if c == 0 and poss[i, 0, b]:
                    val = model.t_now + int(et[i, 0, b])
                    cp.add_linear_constraint(H[i, b], val, val).only_enforce_if(lit)
                elif c != 0 and c - 1 != b and poss[i, c, b]:
                    e = int(et[i, c, b])
                    cp.add_linear_constraint(H[i, b] - tb[c - 1], e, e).only_enforce_if(lit)
                else:
                    cp.add_linear_constraint(H[i, b], big, big).only_enforce_if(lit)
    for b in jl:  # (E2)
        cp.add_min_equality(S[b], [H[i, b] for i in range(n)])
    for b in jl:  # (E3)
        cp.add_linear_constraint(S[b], 0, big - 1).only_enforce_if(R[b])
        cp.add_linear_constraint(S[b], big, big).only_enforce_if(~R[b])
    for b in jl:  # (L2)
        cp.add_linear_constraint(A[b] - S[b], 0, 0).only_enforce_if([~v[b], R[b]])
    lt = xs[model.col_block("l").start :][: d.m]
    for b in jl:  # (L)
        cp.add_max_equality(lt[b], [0, tb[b] - int(model.t_max[b])])


DEFAULT_PARAMETERS: dict[str, Any] = {"linearization_level": 2}
"""CP-SAT parameters set before the options: level 2 adds the circuits' LP cuts
(two-rooms at p = 9 in well under a second instead of several)."""


_OWNED_BY_OPTIONS = {
    "max_time_in_seconds": "time_limit",
    "relative_gap_limit": "mip_rel_gap",
    "num_workers": "threads",
    "random_seed": "seed",
    "log_search_progress": "verbose",
}
"""CP-SAT parameters that :class:`SolveOptions` sets on every solve."""


def _set_parameter(prm: Any, key: str, value: Any) -> None:
    """Set one ``SatParameters`` field (a list for a repeated one, a name or number for an enum)."""
    current = getattr(prm, key)
    if isinstance(value, (list, tuple)):
        current.clear()
        current.extend(list(value))
    elif hasattr(type(current), "__members__") and not isinstance(value, type(current)):
        members = type(current).__members__  # a pybind11 enum
        setattr(prm, key, members[value] if isinstance(value, str) else type(current)(value))
    else:
        setattr(prm, key, value)


def check_parameters(parameters: dict[str, Any]) -> None:
    """Raise ``ValueError`` naming the first parameter CP-SAT would not accept.

    Checks the names against ``SatParameters``, the values by setting them
    on a scratch copy, and refuses the fields :class:`SolveOptions` owns
    (they would be overwritten silently).  Names and values are not checked
    when ``ortools`` is not installed (the backend is then unavailable).
    """
    for key in parameters:
        if key in _OWNED_BY_OPTIONS:
            raise ValueError(
                f"CP-SAT parameter {key!r} is set by SolveOptions.{_OWNED_BY_OPTIONS[key]}; pass it there"
            )
    try:
        from ortools.sat import sat_parameters_pb2
        from ortools.sat.python import cp_model_helper
    except ImportError:
        return
    fields = sat_parameters_pb2.SatParameters.DESCRIPTOR.fields_by_name
    scratch = cp_model_helper.SatParameters()
    for key, value in parameters.items():
        if key not in fields:
            raise ValueError(f"unknown CP-SAT parameter {key!r} (not a SatParameters field)")
        fd = fields[key]  # protobuf >= 5.29 has is_repeated and deprecates label
        repeated = fd.is_repeated if hasattr(fd, "is_repeated") else fd.label == fd.LABEL_REPEATED
        if repeated != isinstance(value, (list, tuple)):
            kind = "a list" if repeated else "a single value"
            raise ValueError(f"CP-SAT parameter {key!r} takes {kind}, got {value!r}")
        try:
            _set_parameter(scratch, key, value)
        except (TypeError, ValueError, KeyError):
            raise ValueError(f"CP-SAT parameter {key!r} cannot be {value!r}") from None


def _solver(
    options: SolveOptions, parameters: dict[str, Any], time_limit: float | None = None
) -> cp_model.CpSolver:
    from ortools.sat.python import cp_model as cpm

    solver = cpm.CpSolver()
    prm = solver.parameters
    for key, value in parameters.items():
        _set_parameter(prm, key, value)
    prm.num_workers = int(options.threads)
    prm.random_seed = int(options.seed)
    prm.relative_gap_limit = float(options.mip_rel_gap)
    prm.log_search_progress = bool(options.verbose)
    limit = options.time_limit if time_limit is None else time_limit
    if limit is not None:
        prm.max_time_in_seconds = float(limit)
    return solver


class CpSatBackend:
    """Constraint programming with OR-Tools CP-SAT, on the ``"circuit"`` formulation.

    Parameters
    ----------
    parameters : dict, optional
        Extra CP-SAT parameters (``SatParameters`` field names; a list for a
        repeated field such as ``subsolvers``), applied over
        :data:`DEFAULT_PARAMETERS`.  The fields :class:`SolveOptions` sets
        (``num_workers``, ``random_seed``, ``max_time_in_seconds``,
        ``relative_gap_limit``, ``log_search_progress``) are refused.

    Raises
    ------
    ValueError
        A parameter name is not a ``SatParameters`` field, its value does not
        fit the field, or :class:`SolveOptions` owns it.
    auto_hint : bool
        Without a MIP start, hint the plan of a local search
        (:func:`formulations.circuit.heuristic_routes`, seeded by
        ``SolveOptions.seed``, so the solve stays reproducible).

    Attributes
    ----------
    name : str
        ``"cpsat"``.
    capabilities : Capabilities
        MIP, incumbent callbacks, infeasible cores of the supervisor rows
        (IIS), solution hints (MIP start); no presolve statistics.
    formulations : tuple of str
        The formulations whose models it solves (``"circuit"``).
    """

    name = "cpsat"
    capabilities = Capabilities(
        mip=True, callbacks=True, iis=True, mip_start=True, presolve_stats=False, model="circuit"
    )
    formulations = ("circuit",)

    def __init__(self, parameters: dict[str, Any] | None = None, *, auto_hint: bool = True) -> None:
        if parameters:
            check_parameters(parameters)
        self.parameters = {**DEFAULT_PARAMETERS, **(parameters or {})}
        self.auto_hint = auto_hint

    def solve(
        self,
        model: CircuitModel | MilpModel,
        options: SolveOptions,
        *,
        callback: IncumbentCallback | None = None,
        start: NDArray[np.float64] | None = None,
    ) -> SolverResult:
        """Solve a circuit model with CP-SAT (see :meth:`Backend.solve`).

        Raises
        ------
        TypeError
            ``model`` is not a :class:`CircuitModel` (CP-SAT needs the
            ``"circuit"`` formulation).
        """
        if not isinstance(model, CircuitModel):
            raise TypeError(
                f"the cpsat backend solves circuit models, got {type(model).__name__}; "
                "use formulation 'circuit' with backend 'cpsat'"
            )
        from ortools.sat.python import cp_model as cpm

        cm: CircuitModel = model  # narrowed, also inside the callback class
        t_call = time.perf_counter()  # the limit covers the model's translation and hint too
        try:
            built = to_cp_model(cm)
            if start is None and self.auto_hint and cm.has_objective:
                share = None if options.time_limit is None else _HINT_SHARE * options.time_limit
                routes = heuristic_routes(cm, seed=int(options.seed), kicks=_HINT_KICKS, seconds=share)
                start = CircuitFormulation().encode(cm.data, cm, routes)
            if start is not None:
                _hint(built, cm, start)
        except Exception as exc:  # solver-side failure, reported not raised
            return SolverResult(Status.ERROR, None, message=f"CP-SAT model construction failed: {exc}")
        guard = CallbackGuard(callback)
        nx = cm.num_x
        shown: list[NDArray[np.float64]] = []

        class _Incumbents(cpm.CpSolverSolutionCallback):
            def on_solution_callback(self) -> None:
                try:
                    X = np.fromiter(self.response_proto.solution, dtype=np.int64)[:nx]
                    x = X / cm.x_scale
                    bound = self.best_objective_bound / cm.obj_scale + cm.offset
                    before = guard.count
                    guard.offer(cm.objective_of(x), bound, x)
                    if guard.count > before:
                        shown[:] = [x]
                except Exception as exc:  # never lost inside the solver
                    guard.error = f"{type(exc).__name__}: {exc}"
                    guard.stop = True
                if guard.stop:
                    self.stop_search()

        # what the translation and the hint's local search left of the limit
        solver = _solver(options, self.parameters, options.left_after(time.perf_counter() - t_call))
        t0 = time.perf_counter()
        try:
            code = solver.solve(built.model, _Incumbents() if callback is not None else None)
        except Exception as exc:  # pragma: no cover - solver-side failure
            return SolverResult(Status.ERROR, None, message=f"CP-SAT failed: {exc}")
        elapsed = time.perf_counter() - t0
        has_sol = code in (cpm.OPTIMAL, cpm.FEASIBLE)
        if code == cpm.OPTIMAL:
            # a stop asked on an incumbent returns that incumbent, even if the search then closed
            status = Status.STOPPED if (guard.stop and shown) else Status.OPTIMAL
        elif code == cpm.FEASIBLE:
            status = Status.STOPPED if guard.stop else Status.FEASIBLE
        elif code == cpm.INFEASIBLE:
            status = Status.INFEASIBLE
        elif code == cpm.UNKNOWN:
            status = Status.NO_SOLUTION
        else:  # MODEL_INVALID
            status = Status.ERROR
        message = solver.status_name(code)
        if code == cpm.MODEL_INVALID:
            message = f"{message}: {built.model.validate()}"
        if guard.error:
            message = f"{message}; incumbent callback raised {guard.error}"
        x: NDArray[np.float64] | None = None
        if has_sol:
            if status is Status.STOPPED and guard.error is None and shown:
                x = shown[0]  # the incumbent the user stopped on
            else:
                X = np.fromiter(solver.response_proto.solution, dtype=np.int64)[:nx]
                x = X / cm.x_scale
        objective = cm.objective_of(x) if x is not None else math.nan
        if not (has_sol or code == cpm.UNKNOWN):
            bound = math.nan
        elif cm.has_objective:
            bound = float(solver.best_objective_bound) / cm.obj_scale + cm.offset
            if not math.isfinite(bound):
                bound = math.nan
            elif x is not None and bound > objective:
                bound = objective  # rounding of an inexactly scaled model (module docstring)
        else:
            bound = objective
        iis: tuple[int, ...] = ()
        if status is Status.INFEASIBLE:
            iis = self._core(cm, options)
        return SolverResult(
            status=status,
            x=x,
            objective=objective,
            bound=bound,
            solve_seconds=elapsed,
            message=message,
            nodes=int(solver.num_branches),
            iis_rows=iis,
            incumbents=guard.count,
            callback_error=guard.error,
        )

    def _core(self, model: CircuitModel, options: SolveOptions) -> tuple[int, ...]:
        """An irreducible set of infeasible requirement rows (empty if none is found in time)."""
        from ortools.sat.python import cp_model as cpm

        built = to_cp_model(model, objective=False, assume=True)
        if not built.assumptions:
            return ()
        budget = options.time_limit if options.time_limit is not None else _CORE_SECONDS
        deadline = time.perf_counter() + budget
        row_of = {lit.index: row for row, lit in built.assumptions}
        lit_of = dict(built.assumptions)

        core_hint: list[int] = []

        def infeasible(rows: list[int]) -> bool | None:
            left = deadline - time.perf_counter()
            if left <= 0:
                return None
            built.model.clear_assumptions()
            built.model.add_assumptions([lit_of[r] for r in rows])
            solver = _solver(options, self.parameters, left)
            code = solver.solve(built.model)
            if code == cpm.INFEASIBLE:
                nonlocal core_hint
                core_hint = [
                    row_of[i] for i in solver.sufficient_assumptions_for_infeasibility() if i in row_of
                ]
                return True
            return False if code in (cpm.OPTIMAL, cpm.FEASIBLE) else None

        if not infeasible([r for r, _ in built.assumptions]):
            return ()
        core = sorted(core_hint) or [r for r, _ in built.assumptions]
        for r in list(core):  # deletion filter
            trial = [q for q in core if q != r]
            if r not in core or not trial:
                continue
            found = infeasible(trial)
            if found is None:
                break  # out of time: the core is sufficient, perhaps not irreducible
            if found:
                core = sorted(set(core_hint) & set(trial)) or trial
        return tuple(core)


def _hint(built: CpSatModel, model: CircuitModel, start: NDArray[np.float64]) -> None:
    """Hint the known (finite) entries of ``start``, in ``x`` units."""
    vals = np.asarray(start, dtype=np.float64)[: model.num_x]
    known = np.flatnonzero(np.isfinite(vals))
    ints = np.clip(np.rint(vals[known] * model.x_scale[known]), model.x_lo[known], model.x_hi[known])
    for j, val in zip(known.tolist(), ints.astype(np.int64).tolist(), strict=True):
        built.model.add_hint(built.x[j], val)
