"""Solver adapters: one call per job, every optional import lazy.

Every adapter takes ``(spec, instance, horizon, commands, time_limit, seed)``
and returns an :class:`Outcome`.  A solver whose code or package is missing
raises :class:`UnavailableError`, which the runner turns into an ``unavailable``
row; nothing here crashes a sweep.

Route solvers (``lns``, peers, ``custom``) may return a
:class:`tasking.plan.Plan`, an object with a ``.plan`` attribute (e.g.
``tasking.planning.peers.PeerResult``) or a mapping robot -> task ids; an optional
``time_to_best`` attribute (seconds to the final incumbent) is reported when
present.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from bench.harness.specs import SolverSpec
from tasking.commands import Command
from tasking.errors import MissingExtraError
from tasking.instance import Instance
from tasking.plan import Plan, plan_from_routes

PEER_PACKAGES = {"ortools": "ortools", "pyvrp": "pyvrp"}
"""The Python package each peer needs."""


class UnavailableError(MissingExtraError):
    """The solver cannot run here (module, function or package missing)."""


@dataclass(frozen=True)
class Outcome:
    """What one solve produced.

    Attributes
    ----------
    plan : Plan
        The plan (any status).
    time_to_best : float
        Seconds from the start of the solve to the final incumbent (``nan``
        when the solver does not report it).
    """

    plan: Plan
    time_to_best: float = math.nan


def solve(
    spec: SolverSpec,
    instance: Instance,
    horizon: int,
    commands: Sequence[Command],
    time_limit: float,
    seed: int,
) -> Outcome:
    """Run ``spec`` on one instance.

    Raises
    ------
    UnavailableError
        When the solver's module, function or package is missing.
    """
    if spec.kind == "planner":
        return _planner(spec, instance, horizon, commands, time_limit, seed)
    fn = _route_solver(spec)
    kwargs: dict[str, Any] = {"time_limit": time_limit, "seed": seed}
    found: list[float] = []
    t0 = time.perf_counter()
    if spec.kind == "lns":  # lns_plan reports each improving plan: time to the last one

        def on_improvement(_plan: Plan) -> bool:
            found.append(time.perf_counter() - t0)
            return False

        kwargs["callback"] = on_improvement
    result = fn(instance, horizon, list(commands), **kwargs)
    wall = time.perf_counter() - t0
    out = _as_outcome(result, instance, horizon, spec.label, wall)
    return Outcome(out.plan, found[-1]) if found else out


WARM_MODULES = {
    "highs": ("highspy",),
    "scip": ("pyscipopt",),
    "cpsat": ("ortools.sat.python.cp_model",),
    "cvxpy-highs": ("cvxpy",),
    "cvxpy-scip": ("cvxpy", "pyscipopt"),
    "ortools": ("tasking.planning.peers", "ortools.constraint_solver.pywrapcp"),
    "pyvrp": ("tasking.planning.peers", "pyvrp"),
    "lns": ("tasking.planning.lns",),
    "tasking.planning.portfolio:portfolio_plan": (
        "tasking.planning.portfolio",
        "tasking.planning.lns",
        "pyvrp",
    ),
    "tasking.planning.colgen:colgen_plan": (
        "tasking.planning.colgen",
        "formulations.routes",
        "scipy.optimize",
    ),
}
"""Modules imported before the clock starts, so a worker's first solve does not pay the import."""


def warm(spec: SolverSpec) -> None:
    """Import what ``spec`` needs (ignoring what is missing: the solve reports it)."""
    key = spec.backend if spec.kind == "planner" else ("lns" if spec.kind == "lns" else spec.name)
    for module in WARM_MODULES.get(key, ()):
        with contextlib.suppress(ImportError):
            importlib.import_module(module)


def _planner(
    spec: SolverSpec,
    instance: Instance,
    horizon: int,
    commands: Sequence[Command],
    time_limit: float,
    seed: int,
) -> Outcome:
    from tasking.planning.backends import SolveOptions, available_backends
    from tasking.planning.milp import PlanIncumbent, Planner

    if spec.backend not in available_backends():
        raise UnavailableError(f"backend {spec.backend!r} is not installed")
    options = SolveOptions(time_limit=time_limit, threads=1, seed=seed, presolve_stats=False)
    best: list[float] = []

    def on_incumbent(inc: PlanIncumbent) -> None:
        best.append(inc.elapsed)

    planner = Planner(spec.formulation, spec.backend, options)
    plan = planner.solve(instance, horizon, list(commands), callback=on_incumbent)
    return Outcome(plan, best[-1] if best else math.nan)


def _route_solver(spec: SolverSpec) -> Callable[..., Any]:
    if spec.kind == "lns":
        module, attr = "tasking.planning.lns", "lns_plan"
    elif spec.kind == "peer":
        package = PEER_PACKAGES.get(spec.name)
        if package is not None and importlib.util.find_spec(package) is None:
            raise UnavailableError(f"peer {spec.name!r} needs the package {package!r}, not installed")
        module, attr = "tasking.planning.peers", "solve_peer"
    else:
        module, attr = spec.name.rsplit(":", 1)
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise UnavailableError(f"{module} cannot be imported: {exc}") from exc
    fn = getattr(mod, attr, None)
    if not callable(fn):
        raise UnavailableError(f"{module}.{attr} does not exist")
    if spec.kind == "peer":
        name = spec.name

        def run_peer(instance: Instance, horizon: int, commands: list[Command], **kw: Any) -> Any:
            return fn(name, instance, horizon, commands, **kw)

        return run_peer
    return fn  # type: ignore[no-any-return]


def _as_outcome(result: Any, instance: Instance, horizon: int, label: str, wall: float) -> Outcome:
    ttb = getattr(result, "time_to_best", math.nan)
    ttb = float(ttb) if isinstance(ttb, int | float) else math.nan
    if isinstance(result, Plan):
        plan = result
    elif isinstance(getattr(result, "plan", None), Plan):
        plan = result.plan
    elif isinstance(result, Mapping):
        plan = plan_from_routes(instance, result, horizon, backend=label, solve_seconds=wall)
    else:
        raise TypeError(
            f"{label} returned {type(result).__name__}, not a Plan, a result with .plan or routes"
        )
    return Outcome(plan, ttb)
