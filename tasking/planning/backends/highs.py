"""HiGHS through highspy (core dependency)."""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formulations.model import MilpModel
from tasking.errors import InputError
from tasking.plan import Status
from tasking.planning.backends.base import (
    CallbackGuard,
    Capabilities,
    IncumbentCallback,
    SolveOptions,
    SolverResult,
    require_milp,
)

__all__ = ["HighsBackend", "write_model"]

class HighsFactory:
    """New ``Highs`` objects for one backend: quiet, on a scheduler with the wanted thread count.

    Held by each backend instance (no module state).  Older highspy releases
    print a banner to C-level stdout when the process's first ``Highs`` is
    created, which would corrupt ``--json`` output (current ones print
    nothing): the factory's first object is created with stdout redirected.
    HiGHS's global scheduler keeps the thread count of the process's first
    run, and a run with another count returns kError ("scheduler has already
    been initialized"): the count is asked of HiGHS and the scheduler is
    restarted only when it differs.
    """

    def __init__(self) -> None:
        self._silenced = False

    def new(self, threads: int) -> Any:
        """A ``Highs`` object whose runs may use ``threads`` threads."""
        import highspy

        if self._silenced:
            h = highspy.Highs()
        else:
            sys.stdout.flush()
            saved = os.dup(1)
            try:
                with open(os.devnull, "w") as null:
                    os.dup2(null.fileno(), 1)
                    h = highspy.Highs()
            finally:
                os.dup2(saved, 1)
                os.close(saved)
            self._silenced = True
        running = int(h.getThreadSchedulerNumThreads())  # 0: not started in this process yet
        if running and running != threads:
            h.resetGlobalScheduler(True)
        return h


def _lp(model: MilpModel, *, names: bool = False) -> Any:
    import highspy

    csc = model.A.tocsc()
    lp = highspy.HighsLp()
    lp.num_col_ = model.num_cols
    lp.num_row_ = model.num_rows
    lp.col_cost_ = model.c
    lp.col_lower_ = model.col_lo
    lp.col_upper_ = model.col_hi
    lp.row_lower_ = model.row_lo
    lp.row_upper_ = model.row_hi
    lp.offset_ = model.offset
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.num_col_ = model.num_cols
    lp.a_matrix_.num_row_ = model.num_rows
    lp.a_matrix_.start_ = csc.indptr
    lp.a_matrix_.index_ = csc.indices
    lp.a_matrix_.value_ = csc.data
    if model.integrality.any():
        kint, kcont = highspy.HighsVarType.kInteger, highspy.HighsVarType.kContinuous
        lp.integrality_ = [kint if t else kcont for t in model.integrality.tolist()]
    if names:
        lp.col_names_ = model.col_names()
        lp.row_names_ = model.row_names()
    return lp


def _new_highs(factory: HighsFactory, options: SolveOptions) -> Any:
    h = factory.new(options.threads)
    h.setOptionValue("output_flag", bool(options.verbose))
    h.setOptionValue("threads", int(options.threads))
    h.setOptionValue("random_seed", int(options.seed))
    h.setOptionValue("mip_rel_gap", float(options.mip_rel_gap))
    if options.time_limit is not None:
        h.setOptionValue("time_limit", float(options.time_limit))
    return h


def write_model(model: MilpModel, path: str | Path) -> None:
    """Write ``model`` as MPS or LP (by the file suffix) through HiGHS, with names."""
    import highspy

    p = Path(path)
    if p.suffix.lower() not in (".mps", ".lp"):
        raise InputError(f"model file {p} must end in .mps or .lp")
    h = HighsFactory().new(1)
    h.setOptionValue("output_flag", False)
    h.passModel(_lp(model, names=True))
    status = h.writeModel(str(p))
    if status == highspy.HighsStatus.kError:
        raise OSError(f"HiGHS could not write {p}")


class HighsBackend:
    """MILP solving with HiGHS.

    Attributes
    ----------
    name : str
        ``"highs"``.
    capabilities : Capabilities
        MIP, IIS (LP-infeasibility only) and presolve statistics.
    """

    name = "highs"
    capabilities = Capabilities(mip=True, callbacks=True, iis=True, mip_start=True, presolve_stats=True)

    def __init__(self) -> None:
        self._factory = HighsFactory()

    def presolved_size(self, model: MilpModel, options: SolveOptions) -> tuple[int, int, int]:
        """Model size ``(rows, cols, nnz)`` after HiGHS presolve."""
        import highspy

        h = _new_highs(self._factory, options)
        h.passModel(_lp(model))
        status = h.presolve()
        if (
            h.getModelPresolveStatus() == highspy.HighsPresolveStatus.kNotReduced
            or status == highspy.HighsStatus.kError
        ):
            return model.num_rows, model.num_cols, model.nnz
        plp = h.getPresolvedLp()
        return int(plp.num_row_), int(plp.num_col_), len(plp.a_matrix_.value_)

    def solve(
        self,
        model: MilpModel,
        options: SolveOptions,
        *,
        callback: IncumbentCallback | None = None,
        start: NDArray[np.float64] | None = None,
    ) -> SolverResult:
        """Solve ``model`` with HiGHS (see :meth:`Backend.solve`)."""
        import highspy

        model = require_milp(model, self.name)

        if model.num_cols == 0:  # HiGHS answers "Empty" without a status; decide it here
            ok = bool(np.all(model.row_lo <= 0.0) and np.all(model.row_hi >= 0.0))
            status = Status.OPTIMAL if ok else Status.INFEASIBLE
            return SolverResult(
                status,
                np.zeros(0) if ok else None,
                objective=model.offset if ok else math.nan,
                bound=model.offset if ok else math.nan,
                message="empty model",
                presolved=(0, 0, 0),
            )
        presolved = self.presolved_size(model, options) if options.presolve_stats else None
        h = _new_highs(self._factory, options)
        guard = CallbackGuard(callback)
        t0 = time.perf_counter()
        try:
            h.passModel(_lp(model))
            if start is not None:
                known = np.flatnonzero(np.isfinite(start))
                h.setSolution(int(known.size), known.astype(np.int32), start[known].astype(np.float64))
            if callback is not None:

                def improving(e: Any) -> None:
                    out = e.data_out
                    sol = np.asarray(out.mip_solution, dtype=np.float64)
                    guard.offer(float(model.c @ sol) + model.offset, float(out.mip_dual_bound), sol)

                def interrupt(e: Any) -> None:
                    # an interrupt asked for inside the improving-solution callback is ignored
                    # by HiGHS (solver notes), so the stop is delivered here
                    if guard.should_stop():
                        e.interrupt()

                h.cbMipImprovingSolution.subscribe(improving)
                # cbMipInterrupt only runs in the tree search; the LP interrupt hooks also reach a
                # stop asked for during presolve and the root node
                h.cbMipInterrupt.subscribe(interrupt)
                h.cbSimplexInterrupt.subscribe(interrupt)
                h.cbIpmInterrupt.subscribe(interrupt)
            run_status = h.run()
        except Exception as exc:  # solver-side failure, reported not raised
            return SolverResult(Status.ERROR, None, message=f"HiGHS failed: {exc}", presolved=presolved)
        elapsed = time.perf_counter() - t0
        ms = h.getModelStatus()
        info = h.getInfo()
        has_sol = int(info.primal_solution_status) == 2  # kSolutionStatusFeasible
        S = highspy.HighsModelStatus
        if run_status == highspy.HighsStatus.kError and not has_sol:
            status = Status.ERROR
        elif ms == S.kOptimal:
            status = Status.OPTIMAL
        elif ms == S.kInfeasible:
            status = Status.INFEASIBLE
        elif ms in (S.kUnbounded, S.kUnboundedOrInfeasible):
            status = Status.UNBOUNDED
        elif ms in (
            S.kTimeLimit,
            S.kIterationLimit,
            S.kSolutionLimit,
            S.kInterrupt,
            S.kObjectiveBound,
            S.kObjectiveTarget,
            S.kMemoryLimit,
        ):
            status = Status.FEASIBLE if has_sol else Status.NO_SOLUTION
        else:
            status = Status.ERROR
        if guard.stop and has_sol and status in (Status.FEASIBLE, Status.OPTIMAL, Status.ERROR):
            # the plan stopped on is the one returned, even if HiGHS reached its optimum before
            # an interrupt hook ran (a solve that ends in presolve or at the root node)
            status = Status.STOPPED if (ms != S.kOptimal or guard.stop_x is not None) else Status.OPTIMAL
        message = h.modelStatusToString(ms)
        if guard.error:
            message = f"{message}; incumbent callback raised {guard.error}"
        x = np.asarray(h.getSolution().col_value, dtype=np.float64) if status.has_plan else None
        if status is Status.STOPPED and guard.stop_x is not None:
            x = guard.stop_x
        # c @ x, not HiGHS's objective_function_value: after setSolution (a MIP start) HiGHS 1.16
        # was seen to report an objective 1 below that of the solution it returned
        objective = float(model.c @ x) + model.offset if x is not None else math.nan
        if model.integrality.any():
            bound = float(info.mip_dual_bound)
            nodes: int | None = int(info.mip_node_count)
        else:
            bound = objective if status is Status.OPTIMAL else math.nan
            nodes = None
        if not math.isfinite(bound):
            bound = math.nan
        iis: tuple[int, ...] = ()
        if status is Status.INFEASIBLE:
            iis = self._iis(h)
        return SolverResult(
            status=status,
            x=x,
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

    @staticmethod
    def _iis(h: Any) -> tuple[int, ...]:
        import highspy

        # iis_strategy 0 returns an empty IIS; FromLp | Irreducible finds the LP conflict.
        h.setOptionValue("iis_strategy", 2 | 4)
        h.setOptionValue("iis_time_limit", 5.0)
        try:
            st, iis = h.getIis()
        except Exception:  # pragma: no cover - older highspy without IIS
            return ()
        if st == highspy.HighsStatus.kError or not getattr(iis, "valid_", False):
            return ()
        return tuple(int(r) for r in iis.row_index_)
