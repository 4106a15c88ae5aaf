"""SCIP through PySCIPOpt (extra ``scip``).

The model is built with one ``addMatrixVar`` call for all columns and one
``addCons`` call per row; each row's linear expression is made from its CSR
slice in C (``dict(zip(terms, values))``), so no Python code runs per nonzero.
Rows are named ``r{index}`` so that an IIS found by SCIP maps back to rows.

Settings: ``time_limit`` -> ``limits/time``, ``mip_rel_gap`` -> ``limits/gap``
(SCIP's own gap, ``|primal - dual| / min(|primal|, |dual|)``), ``seed`` ->
``randomization/randomseedshift``, ``verbose`` -> solver log.  ``threads`` is
not used: SCIP's branch and bound runs in one thread (its concurrent mode
would bypass the incumbent event handler), so every solve is sequential.
"""

from __future__ import annotations

import math
import re
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formulations.model import MilpModel
from tasking.plan import Status
from tasking.planning.backends.base import (
    CallbackGuard,
    Capabilities,
    IncumbentCallback,
    SolveOptions,
    SolverResult,
    require_milp,
)

__all__ = ["ScipBackend"]

_ROW_NAME = re.compile(r"^r(\d+)")

# SCIP status -> shared status; limit statuses depend on whether a solution exists
SCIP_FINAL = {
    "optimal": Status.OPTIMAL,
    "gaplimit": Status.OPTIMAL,  # optimal within mip_rel_gap, as HiGHS reports it
    "infeasible": Status.INFEASIBLE,
    "unbounded": Status.UNBOUNDED,
    "inforunbd": Status.UNBOUNDED,
}
SCIP_LIMITS = frozenset(
    {
        "timelimit",
        "userinterrupt",
        "nodelimit",
        "totalnodelimit",
        "stallnodelimit",
        "memlimit",
        "sollimit",
        "bestsollimit",
        "restartlimit",
        "primallimit",
        "duallimit",
    }
)


def _finite(value: float, infinity: float) -> float:
    """SCIP's ``+-infinity`` (1e20) as ``nan``."""
    return float(value) if abs(value) < infinity else math.nan


def _build(model: MilpModel, options: SolveOptions) -> tuple[Any, Any]:
    """Create the SCIP model and its column vector (a ``MatrixVariable``)."""
    from pyscipopt import Model
    from pyscipopt.scip import Expr, ExprCons, Term

    s = Model(model.name)
    if not options.verbose:
        s.hideOutput()
    inf = s.infinity()
    x = s.addMatrixVar(
        (model.num_cols,),  # a tuple shape: an int shape with array arguments fails (solver notes)
        name="x",
        vtype=np.where(model.integrality, "I", "C"),
        lb=np.clip(model.col_lo, -inf, inf),
        ub=np.clip(model.col_hi, -inf, inf),
        obj=model.c,
    )
    A = model.A.tocsr()
    if not A.has_canonical_format:
        A = A.copy()
        A.sum_duplicates()
    terms = np.empty(model.num_cols, dtype=object)
    terms[:] = [Term(v) for v in x.tolist()]
    row_terms = terms[A.indices].tolist()  # one term per nonzero, gathered by numpy
    values = A.data.tolist()
    ptr = A.indptr.tolist()
    lo = np.clip(model.row_lo, -inf, inf).tolist()
    hi = np.clip(model.row_hi, -inf, inf).tolist()
    for r in range(model.num_rows):
        a, b = ptr[r], ptr[r + 1]
        expr = Expr(dict(zip(row_terms[a:b], values[a:b], strict=True)))
        s.addCons(ExprCons(expr, lhs=lo[r], rhs=hi[r]), name=f"r{r}")
    if model.offset:
        s.addObjoffset(float(model.offset))
    s.setParam("limits/gap", float(options.mip_rel_gap))
    s.setParam("randomization/randomseedshift", int(options.seed))
    if options.time_limit is not None:
        s.setParam("limits/time", float(options.time_limit))
    return s, x


def _presolved_size(s: Any) -> tuple[int, int, int]:
    """Rows, columns and nonzeros of the transformed (presolved) problem."""
    nnz = 0
    for cons in s.getConss():
        try:
            nnz += int(s.getConsNVars(cons))
        except TypeError:  # a constraint handler without a variable count
            continue
    return int(s.getNConss()), int(s.getNVars()), nnz


def _watch_incumbents(s: Any, x: Any, guard: CallbackGuard) -> dict[str, Any]:
    """Attach a BESTSOLFOUND event handler that feeds ``guard``.

    Returns a dict that receives the incumbent shown when the solve was
    stopped (``"x"``, ``"objective"``).
    """
    from pyscipopt.scip import PY_SCIP_EVENTTYPE as SCIP_EVENTTYPE
    from pyscipopt.scip import Eventhdlr

    shown: dict[str, Any] = {}

    class BestSolution(Eventhdlr):
        def eventinit(self) -> None:
            self.model.catchEvent(SCIP_EVENTTYPE.BESTSOLFOUND, self)

        def eventexit(self) -> None:
            self.model.dropEvent(SCIP_EVENTTYPE.BESTSOLFOUND, self)

        def eventexec(self, event: Any) -> None:
            # An exception escaping here becomes a SCIP error that aborts the solve
            # (``Exception: SCIP: unspecified error!``), so nothing may escape.
            m = self.model
            try:
                if guard.stop:
                    return
                sol = m.getBestSol()
                objective = float(m.getSolObjVal(sol))
                values = np.asarray(m.getSolVal(sol, x), dtype=np.float64)
                bound = _finite(m.getDualbound(), m.infinity())
                if guard.offer(objective, bound, values):
                    shown["x"], shown["objective"] = values, objective
            except Exception as exc:
                if guard.error is None:
                    guard.error = f"{type(exc).__name__}: {exc}"
                guard.stop = True
            if guard.stop:
                m.interruptSolve()

    s.includeEventhdlr(BestSolution(), "tasking_incumbents", "reports improving solutions")
    return shown


def _set_start(s: Any, x: Any, start: NDArray[np.float64]) -> None:
    """Pass ``start`` as a partial solution (``nan`` = unknown; SCIP completes it)."""
    sol = s.createPartialSol()
    cols = x.tolist()
    start = np.asarray(start, dtype=np.float64)
    for j in np.flatnonzero(np.isfinite(start)).tolist():
        s.setSolVal(sol, cols[j], float(start[j]))
    s.addSol(sol)


def _iis_rows(s: Any, options: SolveOptions) -> tuple[int, ...]:
    """Rows of an irreducible infeasible subsystem (SCIP >= 10), mapped by row name."""
    if not hasattr(s, "generateIIS"):  # PySCIPOpt < 6
        return ()
    try:
        s.setParam("iis/silent", not options.verbose)
        s.setParam("iis/time", 5.0 if options.time_limit is None else min(5.0, options.time_limit))
        sub = s.generateIIS().getSubscip()
        names = [c.name for c in sub.getConss()]
    except Exception:  # no IIS; the infeasible status stands
        return ()
    rows = {int(m.group(1)) for m in map(_ROW_NAME.match, names) if m is not None}
    return tuple(sorted(rows))


class ScipBackend:
    """MILP solving with SCIP.

    Attributes
    ----------
    name : str
        ``"scip"``.
    capabilities : Capabilities
        MIP, incumbent callbacks (BESTSOLFOUND events), IIS (SCIP 10's
        ``generateIIS``, which also covers integer infeasibility), MIP start
        (partial solution) and presolve statistics (the transformed problem).
    """

    name = "scip"
    capabilities = Capabilities(mip=True, callbacks=True, iis=True, mip_start=True, presolve_stats=True)

    def solve(
        self,
        model: MilpModel,
        options: SolveOptions,
        *,
        callback: IncumbentCallback | None = None,
        start: NDArray[np.float64] | None = None,
    ) -> SolverResult:
        """Solve ``model`` with SCIP (see :meth:`Backend.solve`)."""
        model = require_milp(model, self.name)
        guard = CallbackGuard(callback)
        t0 = time.perf_counter()
        presolved: tuple[int, int, int] | None = None
        try:
            s, x = _build(model, options)
            shown = _watch_incumbents(s, x, guard) if callback is not None else {}
            if start is not None:
                _set_start(s, x, start)
            if options.presolve_stats:
                s.presolve()  # optimize() continues from the presolved problem: no extra work
                presolved = _presolved_size(s)
            # an interrupt during presolve() leaves status userinterrupt, but a following
            # optimize() would run on regardless, so it is only called when not stopped
            if not guard.stop:
                s.optimize()
            raw = str(s.getStatus())
        except Exception as exc:  # solver-side failure, reported not raised
            return SolverResult(Status.ERROR, None, message=f"SCIP failed: {exc}", presolved=presolved)
        elapsed = time.perf_counter() - t0
        inf = s.infinity()
        has_sol = s.getNSols() > 0
        if raw in SCIP_FINAL:
            status = SCIP_FINAL[raw]
            if status is Status.OPTIMAL and not has_sol:
                status = Status.ERROR
        elif raw in SCIP_LIMITS:
            status = Status.FEASIBLE if has_sol else Status.NO_SOLUTION
        else:
            status = Status.ERROR
        if guard.stop and has_sol and status in (Status.FEASIBLE, Status.ERROR):
            status = Status.STOPPED
        message = raw
        if guard.error:
            message = f"{message}; incumbent callback raised {guard.error}"
        x_val: NDArray[np.float64] | None = None
        objective = math.nan
        if status.has_plan:
            if status is Status.STOPPED and "x" in shown:  # the incumbent the callback saw
                x_val, objective = shown["x"], float(shown["objective"])
            else:
                best = s.getBestSol()
                x_val = np.asarray(s.getSolVal(best, x), dtype=np.float64)
                objective = float(s.getSolObjVal(best))
        bound = _finite(s.getDualbound(), inf) if status is not Status.INFEASIBLE else math.nan
        nodes = int(s.getNNodes()) if model.integrality.any() else None
        iis = _iis_rows(s, options) if status is Status.INFEASIBLE else ()
        return SolverResult(
            status=status,
            x=x_val,
            objective=objective,
            bound=bound,
            solve_seconds=elapsed,
            message=message,
            presolved=presolved,
            nodes=nodes,
            iis_rows=iis,
            incumbents=guard.count,
            callback_error=guard.error,
        )
