"""The small interface every solver backend implements."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from formulations.model import MilpModel
from tasking.errors import InputError
from tasking.plan import Status, relative_gap

__all__ = [
    "Backend",
    "CallbackGuard",
    "Capabilities",
    "Incumbent",
    "IncumbentCallback",
    "PollingCallback",
    "SolveOptions",
    "SolverResult",
    "relative_gap",
    "require_milp",
]


@dataclass(frozen=True)
class Capabilities:
    """What a backend can do, declared as data (tests are generated from it)."""

    mip: bool = True
    callbacks: bool = False
    iis: bool = False
    mip_start: bool = False
    presolve_stats: bool = False
    model: str = "milp"  # "milp": any MilpModel formulation; "circuit": formulations.circuit only


@dataclass(frozen=True)
class SolveOptions:
    """Solver-independent options.

    Parameters
    ----------
    time_limit : float, optional
        Wall-clock limit in seconds (``None``: no limit).
    mip_rel_gap : float
        Relative optimality gap at which the solver stops.
    threads : int
        Solver threads.
    seed : int
        Random seed, for reproducible search paths.
    presolve_stats : bool
        Also report the model size after presolve (costs one extra presolve).
    verbose : bool
        Let the solver print its log.
    """

    time_limit: float | None = None
    mip_rel_gap: float = 1e-6
    threads: int = 1
    seed: int = 0
    presolve_stats: bool = True
    verbose: bool = False

    def __post_init__(self) -> None:
        if self.time_limit is not None and not (self.time_limit > 0):
            raise InputError(f"time_limit must be > 0 seconds, got {self.time_limit!r}")
        if not (0 <= self.mip_rel_gap < 1):
            raise InputError(f"mip_rel_gap must be in [0, 1), got {self.mip_rel_gap!r}")
        if self.threads < 1:
            raise InputError(f"threads must be >= 1, got {self.threads!r}")

    def left_after(self, spent: float) -> float | None:
        """The time limit less ``spent`` seconds already used of it (at least 1 % of it; ``None``: no limit).

        The limit is the whole call's: what a model's build or a hint took is not the search's.
        """
        if self.time_limit is None:
            return None
        return max(0.01 * self.time_limit, self.time_limit - spent)


@dataclass(frozen=True)
class SolverResult:
    """What a backend returns for one model.

    Attributes
    ----------
    status : Status
        Mapped status.
    x : ndarray or None
        Best solution vector (``None`` without a feasible one).
    objective, bound : float
        Objective of ``x`` (offset included) and best bound (``nan`` where unknown).
    solve_seconds : float
        Wall time inside the solver.
    message : str
        The solver's own status text.
    presolved : tuple of int, optional
        ``(rows, cols, nnz)`` after presolve.
    nodes : int, optional
        Branch-and-bound nodes.
    iis_rows : tuple of int
        Rows of an irreducible infeasible subsystem, when infeasible and the
        backend can compute one.
    incumbents : int
        Improving solutions reported to the callback.
    callback_error : str, optional
        The exception the incumbent callback raised (the solve was stopped).
    """

    status: Status
    x: NDArray[np.float64] | None
    objective: float = math.nan
    bound: float = math.nan
    solve_seconds: float = 0.0
    message: str = ""
    presolved: tuple[int, int, int] | None = None
    nodes: int | None = None
    iis_rows: tuple[int, ...] = ()
    incumbents: int = 0
    callback_error: str | None = None

    @property
    def gap(self) -> float:
        """Relative gap of objective and bound (:func:`tasking.plan.relative_gap`)."""
        return relative_gap(self.objective, self.bound)


@dataclass(frozen=True)
class Incumbent:
    """An improving solution found during a solve.

    Attributes
    ----------
    elapsed : float
        Seconds since the solve started.
    objective, bound, gap : float
        Objective of ``x`` (offset included), best bound, relative gap.
    x : ndarray
        The solution vector, in the model's columns.
    """

    elapsed: float
    objective: float
    bound: float
    gap: float
    x: NDArray[np.float64]


IncumbentCallback = Callable[[Incumbent], "bool | None"]
"""Called with each new incumbent; return ``True`` to stop the solve."""


@runtime_checkable
class PollingCallback(Protocol):
    """An incumbent callback that can also be asked, between incumbents, whether to stop.

    E.g. a supervisor who answers a query while the solver searches on; the
    backends' periodic interrupt hooks call :meth:`poll`.
    """

    def __call__(self, inc: Incumbent, /) -> bool | None:
        """Receive an incumbent; ``True`` to stop."""

    def poll(self) -> bool:
        """Tell whether to stop now."""


@dataclass
class CallbackGuard:
    """Runs the user's incumbent callback for a backend.

    It records whether the user asked to stop, and catches any exception so
    that it is reported in the result instead of being lost inside the
    solver (the solve is then stopped too).
    """

    callback: IncumbentCallback | None
    start: float = field(default_factory=time.perf_counter)
    stop: bool = False
    count: int = 0
    error: str | None = None
    best: float = math.inf
    stop_x: NDArray[np.float64] | None = None  # the incumbent the stop was asked on

    def should_stop(self) -> bool:
        """Tell a solver's periodic interrupt hook whether to stop now.

        Besides a stop returned by the callback, a :class:`PollingCallback`
        is polled (e.g. a supervisor who answers a query between two
        incumbents); an exception there stops the solve and is reported.
        """
        if self.stop or self.callback is None:
            return self.stop
        if isinstance(self.callback, PollingCallback):
            try:
                self.stop = bool(self.callback.poll())
            except Exception as exc:
                self.error = f"{type(exc).__name__}: {exc}"
                self.stop = True
        return self.stop

    def offer(self, objective: float, bound: float, x: NDArray[np.float64]) -> bool:
        """Report a solution; only improving ones reach the callback.  Returns ``stop``."""
        if self.callback is None or self.stop or not objective < self.best - 1e-9:
            return self.stop
        self.best = objective
        self.count += 1
        inc = Incumbent(
            time.perf_counter() - self.start,
            objective,
            bound,
            relative_gap(objective, bound),
            np.asarray(x, dtype=np.float64).copy(),
        )
        try:
            self.stop = bool(self.callback(inc))
        except Exception as exc:  # reported in the result, never swallowed by the solver
            self.error = f"{type(exc).__name__}: {exc}"
            self.stop = True
        if self.stop:
            self.stop_x = inc.x  # the solver may find more before it stops: return what was shown
        return self.stop


def require_milp(model: Any, backend: str) -> MilpModel:
    """Return ``model`` if it is a :class:`MilpModel`, else raise a clear TypeError."""
    if not isinstance(model, MilpModel):
        raise TypeError(
            f"backend {backend!r} solves MILP models (formulations exact, thesis), not {type(model).__name__}"
        )
    return model


class Backend(Protocol):
    """A MILP solver behind one small interface.

    Attributes
    ----------
    name : str
        Registry name.
    capabilities : Capabilities
        What it supports.
    """

    name: str
    capabilities: Capabilities

    def solve(
        self,
        model: Any,
        options: SolveOptions,
        *,
        callback: IncumbentCallback | None = None,
        start: NDArray[np.float64] | None = None,
    ) -> SolverResult:
        """Solve ``model``; never raises for solver-side failures (status ERROR).

        Parameters
        ----------
        model : MilpModel or CircuitModel
            The model, of the kind ``capabilities.model`` names.
        options : SolveOptions
            Limits and settings.
        callback : callable, optional
            Receives each improving :class:`Incumbent`; returning ``True``
            stops the solve with status ``STOPPED``.  Ignored by backends
            without the ``callbacks`` capability.
        start : ndarray, optional
            A MIP start in the model's columns; ``nan`` marks unknown values.
            Ignored by backends without the ``mip_start`` capability.
        """
        ...
