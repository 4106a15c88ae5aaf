"""Solver backends: registry and availability checks that never import a solver."""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass

from tasking.errors import MissingExtraError
from tasking.planning.backends.base import Backend, Capabilities, SolveOptions, SolverResult

__all__ = [
    "BACKENDS",
    "Backend",
    "BackendUnavailableError",
    "Capabilities",
    "SolveOptions",
    "SolverResult",
    "available_backends",
    "get_backend",
    "is_available",
]


@dataclass(frozen=True)
class BackendSpec:
    """Where a backend lives and what it needs."""

    module: str
    cls: str
    package: str  # import name of the native package
    extra: str | None  # pip extra that installs it (None: core dependency)


_CVXPY = "tasking.planning.backends.cvxpy_backend"

BACKENDS: dict[str, BackendSpec] = {
    "highs": BackendSpec("tasking.planning.backends.highs", "HighsBackend", "highspy", None),
    "cpsat": BackendSpec("tasking.planning.backends.cpsat", "CpSatBackend", "ortools", "ortools"),
    "scip": BackendSpec("tasking.planning.backends.scip", "ScipBackend", "pyscipopt", "scip"),
    "cvxpy-highs": BackendSpec(_CVXPY, "CvxpyHighsBackend", "cvxpy", "cvxpy"),
    "cvxpy-scip": BackendSpec(_CVXPY, "CvxpyScipBackend", "cvxpy", "cvxpy"),
}


class BackendUnavailableError(MissingExtraError, RuntimeError):
    """The chosen backend's solver package is not installed."""


def is_available(name: str) -> bool:
    """Tell whether backend ``name`` exists and its package is installed, without importing it."""
    spec = BACKENDS.get(name)
    return spec is not None and importlib.util.find_spec(spec.package) is not None


def available_backends() -> list[str]:
    """Names of the installed backends."""
    return [n for n in BACKENDS if is_available(n)]


def get_backend(name: str) -> Backend:
    """Instantiate backend ``name``.

    Raises
    ------
    ValueError
        Unknown name.
    BackendUnavailableError
        The solver package is missing; the message names the extra to install.
    """
    spec = BACKENDS.get(name)
    if spec is None:
        raise ValueError(f"unknown backend {name!r}; choose one of {', '.join(BACKENDS)}")
    if not is_available(name):
        how = f"pip install 'tasking[{spec.extra}]'" if spec.extra else f"pip install {spec.package}"
        raise BackendUnavailableError(f"backend {name!r} needs the package {spec.package!r}: {how}")
    module = importlib.import_module(spec.module)
    backend: Backend = getattr(module, spec.cls)()
    return backend
