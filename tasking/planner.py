"""Planning one horizon: instance -> formulation -> backend -> validated plan."""

from __future__ import annotations

import time
from dataclasses import dataclass

from formulations import get_formulation
from formulations.model import MilpModel
from tasking.backends import SolveOptions, get_backend
from tasking.instance import Instance
from tasking.plan import ModelStats, Plan, evaluate

__all__ = ["Planner", "solve"]


@dataclass(frozen=True)
class Planner:
    """A reusable planning configuration.

    Parameters
    ----------
    formulation : str
        ``"exact"`` (default) or ``"thesis"``.
    backend : str
        Solver backend name (``"highs"``).
    options : SolveOptions
        Time limit, gap, threads, seed.
    """

    formulation: str = "exact"
    backend: str = "highs"
    options: SolveOptions = SolveOptions()

    def __post_init__(self) -> None:
        get_formulation(self.formulation)  # fail early on a bad name
        get_backend(self.backend)

    def build(self, instance: Instance, horizon: int | None = None) -> MilpModel:
        """Build (without solving) the model for ``instance``."""
        return get_formulation(self.formulation).build(instance.arrays(horizon))

    def solve(self, instance: Instance, horizon: int | None = None) -> Plan:
        """Plan ``instance`` over ``horizon`` (default: the instance's).

        Returns
        -------
        Plan
            Routes, figures recomputed from the routes, the solver's objective
            and bound, model size and timings.  ``objective`` is what the solver
            reported, so :func:`tasking.plan.validate` can compare it with the
            recomputation.
        """
        form = get_formulation(self.formulation)
        backend = get_backend(self.backend)
        data = instance.arrays(horizon)
        t0 = time.perf_counter()
        model = form.build(data)
        build_seconds = time.perf_counter() - t0
        res = backend.solve(model, self.options)
        pres = res.presolved
        stats = ModelStats(
            model.num_rows,
            model.num_cols,
            model.nnz,
            *(pres if pres is not None else (None, None, None)),
        )
        empty = {r.id: () for r in instance.robots}
        common = dict(
            status=res.status,
            bound=res.bound,
            gap=res.gap,
            horizon=data.horizon,
            formulation=form.name,
            backend=backend.name,
            model=stats,
            build_seconds=build_seconds,
            solve_seconds=res.solve_seconds,
            message=res.message,
        )
        if res.x is None or not res.status.has_plan:
            explanation = tuple(dict.fromkeys(_describe_row(model, r) for r in res.iis_rows))
            return Plan(routes=empty, explanation=explanation, **common)  # type: ignore[arg-type]
        idx_routes = form.decode(data, model, res.x)
        routes = {
            r.id: tuple(instance.tasks[j].id for j in idx_routes[i]) for i, r in enumerate(instance.robots)
        }
        ev = evaluate(instance, routes, data.horizon)
        return Plan(
            routes=routes,
            completion_times=ev.completion_times,
            idle=ev.idle,
            lateness=ev.lateness,
            estimated_lateness=ev.estimated_lateness,
            travel_cost=ev.travel_cost,
            revenue=ev.revenue,
            objective=res.objective,
            **common,  # type: ignore[arg-type]
        )


def _describe_row(model: MilpModel, row: int) -> str:
    name, label = model.row_name(row), model.row_label(row)
    return name if name.startswith(label) else f"{name} (from {label})"


def solve(
    instance: Instance,
    *,
    horizon: int | None = None,
    formulation: str = "exact",
    backend: str = "highs",
    options: SolveOptions | None = None,
) -> Plan:
    """Plan one horizon; shorthand for ``Planner(...).solve(instance, horizon)``."""
    return Planner(formulation, backend, options or SolveOptions()).solve(instance, horizon)
