"""Planning one horizon: instance + commands -> formulation -> backend -> plan.

Supervisor commands enter in two ways (thesis Figure 5.6): soft ones change
costs and deadlines of the instance that is planned
(:meth:`Directives.apply`), hard ones become labelled rows of the MILP
(:mod:`formulations.requirements`).  When the hard commands cannot all hold,
the ``on_infeasible`` policy decides:

- ``"reject"`` (default): find a minimal set of conflicting commands, refuse
  the newest of them, and repeat until a plan exists; the refused commands
  are listed in :attr:`Plan.refused`.
- ``"explain"``: return the infeasible result with a minimal set of
  conflicting commands in :attr:`Plan.explanation`, in the supervisor's
  words.  The solver's IIS narrows the candidates where it has one;
  deletion filtering over the commands (feasibility re-solves) makes the set
  minimal and covers integer infeasibility that an LP IIS cannot see.
- ``"slack"``: every hard row gets a penalised slack; the plan reports which
  commands were violated and by how much in :attr:`Plan.violated`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal, Protocol, runtime_checkable

import numpy as np

from formulations import MODEL_KIND, get_formulation
from formulations.model import MilpModel
from formulations.requirements import Requirement
from tasking.commands import Command
from tasking.commands.application import Prepared, prepare
from tasking.commands.recency import CommandLog, Directives
from tasking.instance import Instance
from tasking.plan import ModelStats, Plan, Status, evaluate, plan_from_routes
from tasking.planning.backends import SolveOptions, get_backend
from tasking.planning.backends.base import Incumbent, PollingCallback, SolverResult

__all__ = ["POLICIES", "PlanCallback", "PlanIncumbent", "Planner", "Prepared", "SupervisedCallback", "solve"]

Policy = Literal["reject", "explain", "slack"]
Model = Any  # MilpModel, or formulations.circuit.CircuitModel for the CP-SAT backend
POLICIES: tuple[Policy, ...] = ("reject", "explain", "slack")


@dataclass(frozen=True)
class PlanIncumbent:
    """An improving plan found while solving, as the incumbent callback sees it.

    Attributes
    ----------
    elapsed : float
        Seconds since the solve started.
    objective, bound, gap : float
        The incumbent's objective, the best bound, the relative gap.
    routes : dict of str -> tuple of str
        The incumbent decoded into routes.
    """

    elapsed: float
    objective: float
    bound: float
    gap: float
    routes: dict[str, tuple[str, ...]]


PlanCallback = Callable[[PlanIncumbent], "bool | None"]
"""Receives each improving plan; return ``True`` to stop and keep it."""


@runtime_checkable
class SupervisedCallback(Protocol):
    """A plan callback that is also polled between incumbents and may choose an earlier one.

    :class:`tasking.queries.IncumbentSupervisor` is one: its supervisor may
    stop on an incumbent shown before the solver's last one.
    """

    def __call__(self, inc: PlanIncumbent, /) -> bool | None:
        """Receive an improving plan; ``True`` to stop."""

    def poll(self) -> bool:
        """Tell, between incumbents, whether to stop now."""

    @property
    def chosen(self) -> Any:
        """The incumbent stopped on (a :class:`PlanIncumbent`), or ``None``."""


def _describe_row(model: MilpModel, row: int) -> str:
    name, label = model.row_name(row), model.row_label(row)
    return name if name.startswith(label) else f"{name} (from {label})"


@dataclass(frozen=True)
class Planner:
    """A reusable planning configuration.

    Parameters
    ----------
    formulation : str, optional
        ``"exact"``, ``"thesis"`` or ``"circuit"``; default: ``"exact"`` for
        MILP backends and ``"circuit"`` for CP-SAT.
    backend : str
        Solver backend name (``"highs"``).
    options : SolveOptions
        Time limit, gap, threads, seed.
    on_infeasible : {"reject", "explain", "slack"}
        What to do when hard commands conflict (module docstring).
    """

    formulation: str | None = None
    backend: str = "highs"
    options: SolveOptions = SolveOptions()
    on_infeasible: Policy = "reject"

    def __post_init__(self) -> None:
        kind = get_backend(self.backend).capabilities.model
        if self.formulation is None:  # the backend's natural formulation
            object.__setattr__(self, "formulation", "exact" if kind == "milp" else kind)
        get_formulation(self.formulation or "")  # fail early on a bad name
        if MODEL_KIND[self.formulation or ""] != kind:
            fits = [f for f, k in MODEL_KIND.items() if k == kind]
            raise ValueError(
                f"backend {self.backend!r} solves formulation {' or '.join(repr(f) for f in fits)}, "
                f"not {self.formulation!r}"
            )
        if self.on_infeasible not in POLICIES:
            raise ValueError(
                f"on_infeasible must be one of {', '.join(POLICIES)}, got {self.on_infeasible!r}"
            )

    @property
    def _form(self) -> str:
        assert self.formulation is not None  # set in __post_init__
        return self.formulation

    def prepare(
        self,
        instance: Instance,
        commands: CommandLog | Sequence[Command] | None = None,
        done: Collection[str] = (),
    ) -> Prepared:
        """Apply mission edits, resolve recency and translate the commands.

        The same as :func:`tasking.commands.application.prepare`.
        """
        return prepare(instance, commands, done)

    def check_constraints(self, prep: Prepared) -> None:
        """Raise before solving when this planner's formulation cannot enforce a constraint.

        Raises
        ------
        tasking.constraints.UnsupportedConstraintError
            Naming the constraint and the methods that can enforce it.
        """
        from formulations.requirements import supported_forms
        from tasking.constraints import UnsupportedConstraintError, check_methods, methods_for

        check_methods(prep.directives.constraints, self._form)
        kind = MODEL_KIND[self._form]
        objects = {c.label: c for c in prep.directives.constraints}
        for req in prep.requirements:
            if kind not in supported_forms(req):
                owner = objects.get(req.label)
                able = methods_for(owner) if owner is not None else ["exact"]
                able = [m for m in able if MODEL_KIND.get(m, "") != kind]
                raise UnsupportedConstraintError(
                    req.label,
                    f"the {self._form!r} formulation",
                    able,
                    f" ({type(req).__name__} has no {kind} form)",
                )

    def build(
        self,
        instance: Instance,
        horizon: int | None = None,
        commands: CommandLog | Sequence[Command] | None = None,
    ) -> Model:
        """Build (without solving) the model for ``instance`` and ``commands``."""
        prep = prepare(instance, commands)
        return get_formulation(self._form).build(prep.instance.arrays(horizon), prep.requirements)

    def solve(
        self,
        instance: Instance,
        horizon: int | None = None,
        commands: CommandLog | Sequence[Command] | None = None,
        done: Collection[str] = (),
        *,
        callback: PlanCallback | None = None,
        start: Mapping[str, Sequence[str]] | None = None,
    ) -> Plan:
        """Plan ``instance`` over ``horizon`` (default: the instance's).

        Parameters
        ----------
        instance : Instance
            The problem.
        horizon : int, optional
            Planning horizon p.
        commands : CommandLog or sequence of Command, optional
            Supervisor commands in force.
        done : collection of str
            Tasks already completed (commands about them lapse).
        callback : callable, optional
            Receives each improving :class:`PlanIncumbent` (backends with the
            ``callbacks`` capability); returning ``True`` stops the solve and
            returns that plan with status ``STOPPED``.  An exception it raises
            stops the solve and is reported in ``Plan.message``.
        start : mapping robot id -> task ids, optional
            A MIP start, e.g. the previous rolling-horizon step or a greedy
            plan (backends with the ``mip_start`` capability).

        Returns
        -------
        Plan
            Routes and figures recomputed from them on the prepared instance
            (:meth:`prepare`), the solver's objective and bound, model size,
            timings, and what the infeasibility policy did.
        """
        prep = prepare(instance, commands, done)
        self.check_constraints(prep)
        lapsed = prep.directives.lapsed
        refused: list[str] = []
        reqs = list(prep.requirements)
        cycle = _cycle(prep, reqs)
        if cycle and self.on_infeasible == "explain":
            empty = {r.id: () for r in prep.instance.robots}
            words = tuple(f"conflicting command: {c}" for c in cycle)
            return Plan(
                Status.INFEASIBLE,
                empty,
                horizon=prep.instance.horizon if horizon is None else horizon,
                formulation=self._form,
                backend=self.backend,
                explanation=words,
                lapsed=lapsed,
                message="the precedences make a cycle",
            )
        while cycle and self.on_infeasible == "reject":  # a cycle of orderings is a conflict by definition
            newest = max(cycle, key=lambda lab: _stamp_of(prep.directives, lab))
            refused.append(_refusal(newest, cycle))
            reqs = [r for r in reqs if r.label != newest]
            cycle = _cycle(prep, reqs)
        plan = self._solve_prepared(prep, horizon, reqs, callback, start)
        if plan.status is not Status.INFEASIBLE or not reqs:
            return replace(plan, lapsed=lapsed, refused=tuple(refused))
        if self.on_infeasible == "slack":
            penalty = _slack_penalty(prep.instance, plan.horizon)
            soft = [r if r.slack is not None else replace(r, slack=penalty) for r in reqs]
            return replace(self._solve_prepared(prep, horizon, soft), lapsed=lapsed)
        conflict = self._conflict(prep, horizon, reqs)
        if self.on_infeasible == "explain":
            words = tuple(f"conflicting command: {c}" for c in conflict) or plan.explanation
            return replace(plan, explanation=words, lapsed=lapsed)
        while conflict:
            newest = max(conflict, key=lambda lab: _stamp_of(prep.directives, lab))
            refused.append(_refusal(newest, conflict))
            reqs = [r for r in reqs if r.label != newest]
            plan = self._solve_prepared(prep, horizon, reqs)
            if plan.status is not Status.INFEASIBLE:
                break
            conflict = self._minimal_conflict(prep, horizon, reqs, {r.label for r in reqs})
        return replace(plan, refused=tuple(refused), lapsed=lapsed)

    def conflict(self, prep: Prepared, horizon: int | None = None) -> list[str]:
        """A minimal set of command labels whose hard forms cannot all hold."""
        cycle = _cycle(prep, prep.requirements)
        return cycle or self._conflict(prep, horizon, list(prep.requirements))

    def _conflict(self, prep: Prepared, horizon: int | None, reqs: list[Requirement]) -> list[str]:
        candidates = {r.label for r in reqs if r.slack is None}
        model = self._model(prep, horizon, reqs)
        res = get_backend(self.backend).solve(
            _feasibility(model), replace(self.options, presolve_stats=False)
        )
        if res.status is not Status.INFEASIBLE:
            return []
        in_iis = {model.row_label(r) for r in res.iis_rows} & candidates
        if in_iis and self._infeasible(
            prep, horizon, [r for r in reqs if r.label in in_iis or r.slack is not None]
        ):
            candidates = in_iis  # the LP conflict already explains it
        return self._minimal_conflict(prep, horizon, reqs, candidates)

    def _minimal_conflict(
        self, prep: Prepared, horizon: int | None, reqs: list[Requirement], candidates: set[str]
    ) -> list[str]:
        # deletion filter, newest first, so the oldest commands explain the conflict
        keep = sorted(candidates, key=lambda lab: _stamp_of(prep.directives, lab), reverse=True)
        soft = [r for r in reqs if r.slack is not None]  # soft rows never conflict; they stay in
        for lab in list(keep):
            trial = [r for r in reqs if r.label in keep and r.label != lab and r.slack is None] + soft
            if self._infeasible(prep, horizon, trial):
                keep.remove(lab)
        return sorted(keep, key=lambda lab: _stamp_of(prep.directives, lab))

    def _infeasible(self, prep: Prepared, horizon: int | None, reqs: list[Requirement]) -> bool:
        model = _feasibility(self._model(prep, horizon, reqs))
        res = get_backend(self.backend).solve(model, replace(self.options, presolve_stats=False))
        return res.status is Status.INFEASIBLE

    def _model(self, prep: Prepared, horizon: int | None, reqs: Sequence[Requirement]) -> Model:
        return get_formulation(self._form).build(prep.instance.arrays(horizon), reqs)

    def _solve_prepared(
        self,
        prep: Prepared,
        horizon: int | None,
        reqs: Sequence[Requirement],
        callback: PlanCallback | None = None,
        start: Mapping[str, Sequence[str]] | None = None,
    ) -> Plan:
        instance = prep.instance
        form = get_formulation(self._form)
        backend = get_backend(self.backend)
        data = instance.arrays(horizon)
        t0 = time.perf_counter()
        model = form.build(data, reqs)
        build_seconds = time.perf_counter() - t0

        def routes_of(x: np.ndarray) -> dict[str, tuple[str, ...]]:
            idx = form.decode(data, model, x)
            return {r.id: tuple(instance.tasks[j].id for j in idx[i]) for i, r in enumerate(instance.robots)}

        class _Relay:
            """Decode incumbents for the user's callback; forward its ``poll``."""

            def __call__(self, inc: Incumbent) -> bool | None:
                assert callback is not None
                return callback(
                    PlanIncumbent(inc.elapsed, inc.objective, inc.bound, inc.gap, routes_of(inc.x))
                )

            def poll(self) -> bool:
                return bool(callback.poll()) if isinstance(callback, PollingCallback) else False

        x0 = None
        if start is not None:
            idx_start = [
                [instance.task_index(t) for t in start.get(r.id, ()) if t in instance._index["tasks"]]
                for r in instance.robots
            ]
            x0 = form.encode(data, model, idx_start)
        # the limit is the whole solve's: the build took a part of it
        options = replace(self.options, time_limit=self.options.left_after(time.perf_counter() - t0))
        res = backend.solve(model, options, callback=_Relay() if callback else None, start=x0)
        chosen = callback.chosen if isinstance(callback, SupervisedCallback) else None
        live = {r.label for r in reqs}  # a refused precedence no longer makes anyone wait
        prec = tuple(
            pr
            for c in prep.directives.constraints
            if c.label in live
            for pr in c.schedule_precedences(instance)
        )
        if res.status is Status.STOPPED and isinstance(chosen, PlanIncumbent):
            # the supervisor stopped on an earlier incumbent than the solver's last one
            idx = [[instance.task_index(t) for t in chosen.routes.get(r.id, ())] for r in instance.robots]
            plan = _plan_from(
                instance, data.horizon, form.name, backend.name, model, res, build_seconds, idx, prec
            )
            ev = evaluate(instance, chosen.routes, data.horizon, precedences=prec)
            return replace(plan, objective=ev.objective)
        return _plan_from(
            instance,
            data.horizon,
            form.name,
            backend.name,
            model,
            res,
            build_seconds,
            form.decode(data, model, res.x) if res.x is not None and res.status.has_plan else None,
            prec,
        )


def _refusal(newest: str, conflict: Sequence[str]) -> str:
    """Why ``newest`` is refused: the others of its minimal conflict, or that it cannot hold alone."""
    others = [c for c in conflict if c != newest]
    if not others:
        return f"{newest}: cannot be met on this instance, even alone"
    return f"{newest}: conflicts with {', '.join(others)}"


def _plan_from(
    instance: Instance,
    horizon: int,
    formulation: str,
    backend: str,
    model: MilpModel,
    res: SolverResult,
    build_seconds: float,
    idx_routes: list[list[int]] | None,
    precedences: Sequence[tuple[str, str, float]] = (),
) -> Plan:
    pres = res.presolved
    stats = ModelStats(
        model.num_rows, model.num_cols, model.nnz, *(pres if pres is not None else (None, None, None))
    )
    common = dict(
        status=res.status,
        bound=res.bound,
        gap=res.gap,
        horizon=horizon,
        formulation=formulation,
        backend=backend,
        model=stats,
        build_seconds=build_seconds,
        solve_seconds=res.solve_seconds,
        message=res.message,
    )
    if idx_routes is None or res.x is None:
        explanation = tuple(dict.fromkeys(_describe_row(model, r) for r in res.iis_rows))
        empty = {r.id: () for r in instance.robots}
        return Plan(routes=empty, explanation=explanation, **common)  # type: ignore[arg-type]
    routes = {r.id: tuple(instance.tasks[j].id for j in idx_routes[i]) for i, r in enumerate(instance.robots)}
    plan = plan_from_routes(instance, routes, horizon, precedences=precedences)
    return replace(
        plan,
        objective=res.objective - _slack_cost(model, res.x),  # the solver's, which validate checks
        violated=_slack_violations(model, res.x),
        **common,  # type: ignore[arg-type]
    )


def _slack_blocks(model: MilpModel) -> list[tuple[str, int, int]]:
    return [(b.label, b.start, b.stop) for b in model.col_blocks if b.name.startswith("slack")]


def _slack_cost(model: MilpModel, x: np.ndarray) -> float:
    return float(sum(model.c[a:b] @ x[a:b] for _, a, b in _slack_blocks(model)))


def _slack_violations(model: MilpModel, x: np.ndarray) -> tuple[tuple[str, float], ...]:
    by_label: dict[str, float] = {}
    for label, a, b in _slack_blocks(model):
        by_label[label] = by_label.get(label, 0.0) + float(np.abs(x[a:b]).sum())
    return tuple((lab, v) for lab, v in by_label.items() if v > 1e-6)


def _slack_penalty(instance: Instance, horizon: int) -> float:
    """A price per unit of violation above any objective a plan can reach."""
    top = instance.costs.finite_max()  # the shared form, never expanded per robot
    scale = 1.0 if top is None else top
    revenue = float(sum(t.revenue for t in instance.tasks))
    return 1e3 * (1.0 + scale * horizon * instance.n + revenue)


def _feasibility(model: MilpModel) -> MilpModel:
    """The same constraints with a zero objective: any feasible point is optimal."""
    return replace(model, c=np.zeros_like(model.c))


def _cycle(prep: Prepared, reqs: Sequence[Requirement]) -> list[str]:
    """Labels of a cycle among the hard precedences still in ``reqs`` (empty: none)."""
    from tasking.constraints import precedence_cycle

    live = {r.label for r in reqs if r.slack is None}
    objs = [c for c in prep.directives.constraints if c.label in live]
    return precedence_cycle(objs, prep.instance) if objs else []


def _stamp_of(directives: Directives, label: str) -> int:
    return directives.labels.index(label) if label in directives.labels else -1


def solve(
    instance: Instance,
    *,
    horizon: int | None = None,
    commands: CommandLog | Sequence[Command] | None = None,
    formulation: str | None = None,
    backend: str = "highs",
    options: SolveOptions | None = None,
    on_infeasible: Policy = "reject",
) -> Plan:
    """Plan one horizon; shorthand for ``Planner(...).solve(instance, horizon, commands)``."""
    return Planner(formulation, backend, options or SolveOptions(), on_infeasible).solve(
        instance, horizon, commands
    )
