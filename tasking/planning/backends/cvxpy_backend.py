"""The same MILP through cvxpy's HiGHS and SCIP interfaces (extra ``cvxpy``).

Two registry entries, one class each: ``"cvxpy-highs"``
(:class:`CvxpyHighsBackend`) and ``"cvxpy-scip"`` (:class:`CvxpyScipBackend`,
which also needs PySCIPOpt: ``pip install 'tasking[cvxpy,scip]'``).  The module
is not called ``cvxpy`` so that it never shadows the package.

The model is built vectorized: one variable for the integer columns and one
for the continuous ones (bounds as variable bounds), and at most three
constraint expressions -- all equality rows, all finite upper row bounds, all
finite lower row bounds -- each a sparse block times a variable.  Building
rows one by one costs seconds per thousand rows in cvxpy (solver notes).

The solve runs through ``get_problem_data`` / ``solve_via_data`` /
``unpack_results`` rather than ``Problem.solve`` so that the raw solver result
is seen before cvxpy interprets it.  That matters for limits:

- HiGHS at a time limit reports ``user_limit`` and, without an incumbent, an
  all-zero vector that looks like a solution.  A solution is accepted only when
  HiGHS's primal solution status says feasible *and* the vector satisfies the
  model (:meth:`MilpModel.violations`); otherwise the status is
  ``NO_SOLUTION``.
- SCIP at a time limit reports ``optimal_inaccurate`` with an incumbent (and a
  ``nan`` value) and raises ``SolverError`` without one; the SCIP status is
  read from the raw result instead.

Capabilities: no incumbent callbacks, no IIS, no presolve statistics, and no
MIP start: cvxpy's ``warm_start`` only re-sends the previous solution of the
same problem object to HiGHS (and is ignored for SCIP), so a start cannot be
passed through it.
"""

from __future__ import annotations

import importlib.util
import math
import time
import warnings
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from formulations.model import MilpModel
from tasking.plan import Status
from tasking.planning.backends import BackendUnavailableError
from tasking.planning.backends.base import (
    Capabilities,
    IncumbentCallback,
    SolveOptions,
    SolverResult,
    require_milp,
)
from tasking.planning.backends.scip import SCIP_FINAL, SCIP_LIMITS

__all__ = ["CvxpyHighsBackend", "CvxpyScipBackend"]

_CAPABILITIES = Capabilities(mip=True, callbacks=False, iis=False, mip_start=False, presolve_stats=False)
_FEASIBILITY_TOL = 1e-5  # accepting a vector returned at a limit (solver tolerances are ~1e-6)


def _empty_result(model: MilpModel) -> SolverResult:
    """A model without columns: feasible iff every row admits activity 0 (cvxpy needs variables)."""
    ok = bool(np.all(model.row_lo <= 0.0) and np.all(model.row_hi >= 0.0))
    return SolverResult(
        Status.OPTIMAL if ok else Status.INFEASIBLE,
        np.zeros(0) if ok else None,
        objective=model.offset if ok else math.nan,
        bound=model.offset if ok else math.nan,
        message="empty model",
    )


def _problem(model: MilpModel) -> tuple[Any, list[tuple[NDArray[np.int64], Any]]]:
    """The cvxpy problem of ``model`` (objective without the offset) and its column blocks."""
    import cvxpy as cp

    A = model.A.tocsc()
    blocks: list[tuple[NDArray[np.int64], Any]] = []
    for integer in (True, False):
        idx = np.flatnonzero(model.integrality == integer).astype(np.int64)
        if idx.size:
            var = cp.Variable(
                idx.size,
                integer=integer,
                bounds=[model.col_lo[idx], model.col_hi[idx]],
                name="x_int" if integer else "x_cont",
            )
            blocks.append((idx, var))
    lo, hi = model.row_lo, model.row_hi
    eq = lo == hi
    masks = (eq, np.isfinite(hi) & ~eq, np.isfinite(lo) & ~eq)

    def activity(rows: NDArray[np.bool_]) -> Any:
        sub = A[np.flatnonzero(rows)]
        terms = [sub[:, idx] @ var for idx, var in blocks]
        return sum(terms[1:], start=terms[0])

    constraints = []
    if masks[0].any():
        constraints.append(activity(masks[0]) == lo[masks[0]])
    if masks[1].any():
        constraints.append(activity(masks[1]) <= hi[masks[1]])
    if masks[2].any():
        constraints.append(activity(masks[2]) >= lo[masks[2]])
    objective = [model.c[idx] @ var for idx, var in blocks]
    prob = cp.Problem(cp.Minimize(sum(objective[1:], start=objective[0])), constraints)
    return prob, blocks


class _CvxpyBackend:
    """Shared implementation; subclasses fix the cvxpy solver name."""

    name: ClassVar[str]
    solver: ClassVar[str]
    capabilities: ClassVar[Capabilities] = _CAPABILITIES

    def _solver_options(self, options: SolveOptions) -> dict[str, Any]:
        raise NotImplementedError

    def _raw_status(self, raw: dict[str, Any]) -> tuple[Status, bool, str]:
        """Shared status, whether the solver claims a solution, the solver's status text."""
        raise NotImplementedError

    def _bound_nodes(self, raw: dict[str, Any], integer: bool) -> tuple[float, int | None]:
        raise NotImplementedError

    def _with_solution(self, raw: dict[str, Any]) -> dict[str, Any]:
        """``raw`` relabelled so that cvxpy unpacks its vector (the solver has one)."""
        return raw

    def _prepare(self, options: SolveOptions) -> None:
        """Process-wide preparation before a solve (none by default)."""

    def solve(
        self,
        model: MilpModel,
        options: SolveOptions,
        *,
        callback: IncumbentCallback | None = None,
        start: NDArray[np.float64] | None = None,
    ) -> SolverResult:
        """Solve ``model`` through cvxpy (see :meth:`Backend.solve`).

        ``callback`` and ``start`` are ignored (capabilities false).
        """
        model = require_milp(model, self.name)
        if model.num_cols == 0:
            return _empty_result(model)
        t0 = time.perf_counter()
        try:
            prob, blocks = _problem(model)
            data, chain, inverse = prob.get_problem_data(self.solver)
            self._prepare(options)
            raw = chain.solve_via_data(prob, data, False, options.verbose, self._solver_options(options))
        except Exception as exc:  # solver-side failure, reported not raised
            return SolverResult(Status.ERROR, None, message=f"cvxpy/{self.solver} failed: {exc}")
        elapsed = time.perf_counter() - t0
        status, claims_solution, text = self._raw_status(raw)
        x: NDArray[np.float64] | None = None
        if claims_solution:
            try:
                with warnings.catch_warnings():  # "solution may be inaccurate" at limits
                    warnings.simplefilter("ignore")
                    prob.unpack_results(self._with_solution(raw), chain, inverse)
                x = np.full(model.num_cols, np.nan)
                for idx, var in blocks:
                    if var.value is None:
                        raise ValueError("no value for a variable")
                    x[idx] = np.asarray(var.value, dtype=np.float64).reshape(-1)
            except Exception:
                x = None
            if status is Status.FEASIBLE and x is not None and model.violations(x, tol=_FEASIBILITY_TOL):
                x = None  # a vector at a limit must be a real solution, not a placeholder
        if status.has_plan and x is None:
            status = Status.NO_SOLUTION if status is Status.FEASIBLE else Status.ERROR
        if not status.has_plan:
            x = None
        objective = float(model.c @ x + model.offset) if x is not None else math.nan
        bound, nodes = self._bound_nodes(raw, bool(model.integrality.any()))
        solver_inverse = inverse[-1] if inverse else None
        shift = model.offset  # cvxpy keeps its own constant out of the solver's objective
        if isinstance(solver_inverse, dict):
            shift += float(solver_inverse.get("offset", 0.0))
        bound = bound + shift if math.isfinite(bound) else math.nan
        if not model.integrality.any():
            bound = objective if status is Status.OPTIMAL else math.nan
        return SolverResult(
            status=status,
            x=x,
            objective=objective,
            bound=bound,
            solve_seconds=elapsed,
            message=text,
            nodes=nodes,
        )


class CvxpyHighsBackend(_CvxpyBackend):
    """MILP solving with HiGHS through cvxpy.

    Attributes
    ----------
    name : str
        ``"cvxpy-highs"``.
    capabilities : Capabilities
        MIP only (no callbacks, IIS, MIP start or presolve statistics).
    """

    name = "cvxpy-highs"
    solver = "HIGHS"

    _FINAL: ClassVar[dict[str, Status]] = {
        "kOptimal": Status.OPTIMAL,
        "kInfeasible": Status.INFEASIBLE,
        "kUnbounded": Status.UNBOUNDED,
        "kUnboundedOrInfeasible": Status.UNBOUNDED,
    }
    _LIMITS = frozenset(
        {
            "kTimeLimit",
            "kIterationLimit",
            "kSolutionLimit",
            "kInterrupt",
            "kObjectiveBound",
            "kObjectiveTarget",
            "kMemoryLimit",
        }
    )

    def _prepare(self, options: SolveOptions) -> None:
        # cvxpy creates its own Highs objects: silence the process's first banner
        # (C-level stdout) and keep HiGHS's global thread scheduler consistent.
        from tasking.planning.backends import highs

        highs.HighsFactory().new(options.threads)

    def _solver_options(self, options: SolveOptions) -> dict[str, Any]:
        opts: dict[str, Any] = {
            "mip_rel_gap": float(options.mip_rel_gap),
            "threads": int(options.threads),
            "random_seed": int(options.seed),
        }
        if options.time_limit is not None:
            opts["time_limit"] = float(options.time_limit)
        return opts

    def _raw_status(self, raw: dict[str, Any]) -> tuple[Status, bool, str]:
        ms = str(raw.get("model_status", "kNotset"))
        info = raw.get("info")
        # primal_solution_status 2 = kSolutionStatusFeasible; the column values are
        # all zero (not a solution) when HiGHS stopped without one
        feasible = info is not None and int(info.primal_solution_status) == 2
        if ms in self._FINAL:
            status = self._FINAL[ms]
        elif ms in self._LIMITS:
            status = Status.FEASIBLE if feasible else Status.NO_SOLUTION
        else:
            status = Status.ERROR
        return status, feasible and status.has_plan, ms.removeprefix("k")

    def _with_solution(self, raw: dict[str, Any]) -> dict[str, Any]:
        # cvxpy maps e.g. kInterrupt or kMemoryLimit to "unknown" and drops the vector
        return {**raw, "model_status": "kTimeLimit"} if raw.get("model_status") in self._LIMITS else raw

    def _bound_nodes(self, raw: dict[str, Any], integer: bool) -> tuple[float, int | None]:
        info = raw.get("info")
        if info is None or not integer:
            return math.nan, None
        bound = float(info.mip_dual_bound)
        return (bound if math.isfinite(bound) else math.nan), int(info.mip_node_count)


class CvxpyScipBackend(_CvxpyBackend):
    """MILP solving with SCIP through cvxpy.

    cvxpy's SCIP interface adds variables and rows one at a time, so its
    build is slower than :class:`tasking.planning.backends.scip.ScipBackend`'s.

    Attributes
    ----------
    name : str
        ``"cvxpy-scip"``.
    capabilities : Capabilities
        MIP only (no callbacks, IIS, MIP start or presolve statistics).

    Raises
    ------
    BackendUnavailableError
        On construction, when PySCIPOpt (needed by cvxpy's SCIP interface)
        is missing.
    """

    name = "cvxpy-scip"
    solver = "SCIP"

    # the same status texts as the native SCIP backend (shared tables)
    _FINAL: ClassVar[dict[str, Status]] = SCIP_FINAL
    _LIMITS = SCIP_LIMITS

    def __init__(self) -> None:
        if importlib.util.find_spec("pyscipopt") is None:
            raise BackendUnavailableError(
                "backend 'cvxpy-scip' needs the packages 'cvxpy' and 'pyscipopt': "
                "pip install 'tasking[cvxpy,scip]'"
            )

    def _solver_options(self, options: SolveOptions) -> dict[str, Any]:
        # SCIP solves in one thread: options.threads is not used
        params: dict[str, Any] = {
            "limits/gap": float(options.mip_rel_gap),
            "randomization/randomseedshift": int(options.seed),
        }
        if options.time_limit is not None:
            params["limits/time"] = float(options.time_limit)
        return {"scip_params": params}

    def _raw_status(self, raw: dict[str, Any]) -> tuple[Status, bool, str]:
        text = str(raw.get("scip_status", "unknown"))
        scip = raw.get("model")
        has_sol = scip is not None and int(scip.getNSols()) > 0 and "primal" in raw
        if text in self._FINAL:
            status = self._FINAL[text]
        elif text in self._LIMITS:
            status = Status.FEASIBLE if has_sol else Status.NO_SOLUTION
        else:
            status = Status.ERROR
        return status, has_sol and status.has_plan, text

    def _with_solution(self, raw: dict[str, Any]) -> dict[str, Any]:
        # cvxpy calls e.g. a stop at a solution limit a solver error and drops the vector
        return {**raw, "status": "optimal_inaccurate"} if raw.get("status") == "solver_error" else raw

    def _bound_nodes(self, raw: dict[str, Any], integer: bool) -> tuple[float, int | None]:
        scip = raw.get("model")
        if scip is None or not integer:
            return math.nan, None
        bound = float(scip.getDualbound())
        return (bound if abs(bound) < float(scip.infinity()) else math.nan), int(scip.getNNodes())
