"""Run one job and turn what happened into one result row.

:func:`run_job` is what executors ship to workers: it builds the instance
and the commands from the job's specs, calls the solver adapter, validates
the plan and never raises (an error becomes a row with status ``error``).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any

from bench.harness import solvers
from bench.harness.specs import Job
from tasking.commands.application import prepare
from tasking.errors import MissingExtraError, UnsupportedError
from tasking.plan import Status, validate

UNAVAILABLE = "unavailable"
UNSUPPORTED = "unsupported"
ERROR = "error"
NOT_RUN = (UNAVAILABLE, UNSUPPORTED, ERROR)
"""Statuses of rows without a solver result."""


@dataclass(frozen=True)
class Row:
    """One solve's result (one CSV line).

    Attributes
    ----------
    suite, case, base, variant : str
        Suite, case name, the instance label shared by command variants, and
        the commands' label (``none``).
    family, size : str
        Instance family (or scenario file stem) and ``NxM`` (``file``).
    n, m, horizon, commands : int
        Robots, tasks, horizon p, number of supervisor commands.
    solver : str
        Solver label.
    repeat, seed : int
        Repeat index and the solver seed.
    time_limit : float
        Seconds allowed.
    status : str
        The plan's status (``optimal``, ``feasible``, ...), ``unavailable``
        (solver, module or package missing), ``unsupported`` (the solver
        raised an ``Unsupported...`` exception, e.g. for a command it cannot
        model) or ``error``.
    objective, bound, gap : float
        As the solver reports them (``nan`` when unknown).
    proven : bool
        Status ``optimal``.
    time_to_best : float
        Seconds to the final incumbent (``nan`` if not reported).
    wall_s, solve_s : float
        Seconds around the solver call (build + solve), and the solver's own
        solve seconds.
    valid : bool
        A plan exists and :func:`tasking.plan.validate` and the hard-command
        check found nothing; ``False`` for every row without a valid plan.
    problems, message : str
        Validation problems (``; `` separated) and the solver's message or
        the error.
    revenue_total : float
        Sum of the case's task revenues (for the cost-to-collect quality ratio).
    index : int
        Position in the suite expansion.
    """

    suite: str
    case: str
    base: str
    variant: str
    family: str
    size: str
    n: int
    m: int
    horizon: int
    commands: int
    solver: str
    repeat: int
    seed: int
    time_limit: float
    status: str
    objective: float
    bound: float
    gap: float
    proven: bool
    time_to_best: float
    wall_s: float
    solve_s: float
    valid: bool
    problems: str
    message: str
    index: int
    revenue_total: float = 0.0

    @property
    def has_plan(self) -> bool:
        """A plan was returned and is valid (the row counts in objective figures)."""
        return self.valid and math.isfinite(self.objective)

    def to_dict(self) -> dict[str, Any]:
        """The row as CSV-ready fields."""
        return asdict(self)


def _one_line(text: str, limit: int = 300) -> str:
    line = " ".join(str(text).split())
    return line if len(line) <= limit else line[: limit - 3] + "..."


def run_job(job: Job) -> Row:
    """Run one job; never raises."""
    spec = job.case.instance
    fields: dict[str, Any] = {
        "suite": job.suite,
        "case": job.case.name,
        "base": job.case.base,
        "variant": job.case.variant,
        "family": spec.group,
        "size": spec.size,
        "n": spec.n,
        "m": spec.m,
        "horizon": spec.horizon or 0,
        "commands": 0,
        "solver": job.solver.label,
        "repeat": job.repeat,
        "seed": job.seed,
        "time_limit": job.time_limit,
        "index": job.index,
    }
    nan = math.nan
    empty: dict[str, Any] = {"objective": nan, "bound": nan, "gap": nan, "proven": False, "time_to_best": nan}
    empty |= {"wall_s": nan, "solve_s": nan, "valid": False, "problems": ""}
    try:
        instance = spec.build()
        horizon = instance.horizon
        commands = job.case.commands.build(instance) if job.case.commands else []
        fields |= {"n": instance.n, "m": instance.m, "horizon": horizon, "commands": len(commands)}
        fields["revenue_total"] = float(sum(t.revenue for t in instance.tasks))
    except Exception as exc:  # a bad spec is a reported failure, not a crash of the sweep
        return Row(
            **fields, **empty, status=ERROR, message=_one_line(f"instance: {type(exc).__name__}: {exc}")
        )
    solvers.warm(job.solver)
    t0 = time.perf_counter()
    try:
        out = solvers.solve(job.solver, instance, horizon, commands, job.time_limit, job.seed)
    except MissingExtraError as exc:  # bench's UnavailableError, a backend, method or peer not installed
        return Row(**fields, **empty, status=UNAVAILABLE, message=_one_line(str(exc)))
    except ImportError as exc:  # a module the solver needs is missing: unavailable here, not a failure
        return Row(**fields, **empty, status=UNAVAILABLE, message=_one_line(f"{type(exc).__name__}: {exc}"))
    except UnsupportedError as exc:  # a command or constraint the solver cannot model
        wall = time.perf_counter() - t0
        return Row(**fields, **(empty | {"wall_s": wall}), status=UNSUPPORTED, message=_one_line(str(exc)))
    except Exception as exc:  # any other solver failure becomes an error row
        wall = time.perf_counter() - t0
        return Row(
            **fields,
            **(empty | {"wall_s": wall}),
            status=ERROR,
            message=_one_line(f"{type(exc).__name__}: {exc}"),
        )
    wall = time.perf_counter() - t0
    plan = out.plan
    problems = check_plan(instance, horizon, commands, plan)
    message = plan.message
    if plan.refused:
        message = f"{message}; refused: {' | '.join(plan.refused)}".strip("; ")
    return Row(
        **fields,
        status=plan.status.value,
        objective=float(plan.objective),
        bound=float(plan.bound),
        gap=float(plan.gap),
        proven=plan.status is Status.OPTIMAL and not problems,
        time_to_best=out.time_to_best,
        wall_s=wall,
        solve_s=float(plan.solve_seconds),
        valid=plan.status.has_plan and not problems,
        problems=_one_line("; ".join(problems), 500),
        message=_one_line(message),
    )


def check_plan(instance: Any, horizon: int, commands: list[Any], plan: Any) -> list[str]:
    """Everything wrong with ``plan``: validator findings, a horizon above p, broken hard commands.

    The plan is checked against the instance the planner plans (soft command
    factors applied, :meth:`tasking.planning.milp.Planner.prepare`).  Commands the
    planner refused (listed in ``plan.refused``) are not held against it.
    """

    prep = prepare(instance, commands)
    problems = list(validate(prep.instance, plan))
    if not plan.status.has_plan:
        return problems
    if plan.horizon > horizon:
        problems.append(f"plan horizon {plan.horizon} > p = {horizon}")
    if commands and not plan.refused:
        routes = {r.id: tuple(plan.routes.get(r.id, ())) for r in instance.robots}
        try:
            problems += prep.directives.violations(prep.instance, routes)
        except (KeyError, ValueError) as exc:  # unknown ids are already reported by validate
            problems.append(f"commands not checkable: {exc}")
    return problems
