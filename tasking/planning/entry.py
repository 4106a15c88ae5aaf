"""The one planning entry point: :func:`solve`, and :class:`MethodPlanner`, its reusable form.

``solve`` prepares the commands once, picks the method (``auto``:
:mod:`tasking.planning.auto`; or the one named), runs it, and makes sure the
result holds a valid plan whenever one exists:

- an exact MILP with a time limit starts from the greedy plan (HiGHS, SCIP;
  CP-SAT hints itself), so the limit does not leave it without an incumbent;
  ``auto`` starts it from an LNS plan instead on instances of at least
  :data:`WARM_MIN_TASKS` tasks, and keeps that plan (with the exact method's
  bound) if the exact search ends worse;
- a method that raises, ends without a plan (``no_solution``, ``error``) or
  returns a plan that breaks a hard rule falls back to the next method of
  the chain (the LNS with a short budget, then greedy); the failure is in
  ``Plan.message``;
- the best proven bound of any exact method that ran is reported with the
  plan, and the gap recomputed; a plan is ``optimal`` only when its gap is
  within the requested ``gap``.

``infeasible`` is a proof and is returned as it is (no fallback can help).
"""

from __future__ import annotations

import math
import time
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from tasking.commands.application import Prepared, as_log, prepare
from tasking.errors import UnsupportedError
from tasking.planning.auto import Features, _can, choose, features
from tasking.planning.base import Request
from tasking.planning.methods import MilpMethod
from tasking.planning.registry import METHODS, get_method, is_available, method_name

if TYPE_CHECKING:
    from tasking.commands import Command
    from tasking.commands.recency import CommandLog
    from tasking.instance import Instance
    from tasking.plan import Plan
    from tasking.planning.backends import SolveOptions
    from tasking.planning.milp import PlanCallback, Policy

__all__ = ["FALLBACKS", "WARM_MIN_TASKS", "WARM_SHARE", "MethodPlanner", "solve"]

FALLBACKS: tuple[str, ...] = ("lns", "greedy")
"""The chain tried, in order, after the chosen method fails."""

WARM_MIN_TASKS = 30
"""From this many tasks, ``auto`` starts an exact MILP with a time limit from an LNS plan.

On random 5 x 50 (60 s) the LNS's plans were 0.05-4.6 % better than the plan
circuit/CP-SAT ended with (bench/results/solve_entry_medium.md); on 3 x 25
CP-SAT proves the optimum within seconds and needs no start.
"""
WARM_SHARE = 0.1
"""Share of the time limit the starting LNS gets."""

_FALLBACK_SHARE = 0.1  # of the time limit given to the fallback LNS (at least 0.2 s, at most 2 s)


def _input_errors() -> tuple[type[Exception], ...]:
    from tasking.commands import CommandError
    from tasking.constraints import UnsupportedConstraintError
    from tasking.planning.lns import UnsupportedCommandError
    from tasking.planning.peers.base import PeerError

    return (CommandError, UnsupportedConstraintError, UnsupportedCommandError, PeerError)


def _problems(prep: Prepared, plan: Plan) -> list[str]:
    """Why ``plan`` is not a valid plan of the prepared problem (empty: valid)."""
    from tasking.plan import evaluate

    if not plan.status.has_plan:
        return []
    ev = evaluate(prep.instance, plan.routes, plan.horizon, precedences=plan.precedences)
    out = list(ev.violations)
    if not plan.refused and not plan.violated:  # a refused or paid-for command is broken on purpose
        out += prep.directives.violations(prep.instance, plan.routes)
    return out


def _check_named(name: str, feats: Features) -> None:
    caps = METHODS[name].capabilities
    if caps.max_tasks is not None and feats.m > caps.max_tasks:
        raise UnsupportedError(f"method {name!r} handles at most {caps.max_tasks} tasks, got {feats.m}")


def solve(
    instance: Instance,
    horizon: int | None = None,
    commands: CommandLog | Sequence[Command] | None = (),
    *,
    method: str = "auto",
    time_limit: float | None = None,
    seed: int | None = None,
    threads: int | None = None,
    gap: float | None = None,
    on_infeasible: Policy = "reject",
    done: Collection[str] = (),
    start: Mapping[str, Sequence[str]] | None = None,
    callback: PlanCallback | None = None,
    formulation: str | None = None,
    backend: str | None = None,
    options: SolveOptions | None = None,
) -> Plan:
    """Plan one horizon with any registered method, or the one ``auto`` picks.

    Parameters
    ----------
    instance : Instance
        The problem.
    horizon : int, optional
        Most tasks per robot (default: the instance's).
    commands : CommandLog or sequence of Command, optional
        Supervisor commands in force.
    method : str
        ``"auto"`` (default: chosen by :data:`tasking.planning.auto.RULES`) or
        a name of :data:`tasking.planning.METHODS` (``exact/highs``,
        ``circuit/cpsat``, ``colgen``, ``lns``, ``portfolio``, ``greedy``,
        ``ortools``, ``pyvrp``, ...).
    time_limit : float, optional
        Seconds for the method (``None``: exact methods run to the proof,
        search heuristics run 10 s).
    seed, threads, gap : optional
        Random seed (0), solver threads (1), relative MIP gap (1e-6).
    on_infeasible : {"reject", "explain", "slack"}
        When hard commands conflict (:mod:`tasking.planning.milp`).
    done : collection of str
        Tasks already completed (commands about them lapse).
    start : mapping robot id -> task ids, optional
        Starting routes for methods that take them.
    callback : PlanCallback, optional
        Receives each incumbent of the methods with callbacks.
    formulation, backend : str, optional
        The former way to name a MILP method (``formulation/backend``);
        kept working, not combinable with ``method``.
    options : SolveOptions, optional
        The former options object; its values apply where the keyword
        arguments above are not given, and its ``presolve_stats`` asks a
        MILP method for the presolved model size (as do ``formulation=`` or
        ``backend=`` without ``options``, as before).

    Returns
    -------
    Plan
        ``Plan.method`` is the method that produced the plan and
        ``Plan.reason`` why it ran; ``backend``/``formulation`` are filled as
        by the method itself.  Failures of methods tried first are in
        ``message``.

    Raises
    ------
    ValueError
        An unknown method, a method that cannot take the commands, the size
        or the options (the message names it), or bad commands.

    Examples
    --------
    >>> from tasking import load_instance
    >>> plan = solve(load_instance("instances/time_windows.json"), 2, method="exact/highs")
    >>> plan.status.value, plan.objective, dict(plan.routes)
    ('optimal', -67.0, {'r1': ('w2', 'w1'), 'r2': ('w3', 'w4')})
    """
    legacy = formulation is not None or backend is not None
    if legacy:
        if method != "auto":
            raise ValueError("method: give method= or formulation=/backend=, not both")
        method = method_name(formulation, backend)
    opt_limit = options.time_limit if options is not None else None
    request = Request(
        horizon=horizon,
        commands=as_log(commands),
        done=tuple(done),
        time_limit=time_limit if time_limit is not None else opt_limit,
        seed=seed if seed is not None else (options.seed if options is not None else 0),
        threads=threads if threads is not None else (options.threads if options is not None else 1),
        mip_rel_gap=gap if gap is not None else (options.mip_rel_gap if options is not None else 1e-6),
        on_infeasible=on_infeasible,
        start=start,
        callback=callback,
    )
    # the former default SolveOptions() reported presolved sizes (one extra presolve): kept for those callers
    presolve = bool(options.presolve_stats) if options is not None else legacy
    return _run(instance, request, method, presolve)


def _run(instance: Instance, request: Request, method: str, presolve_stats: bool = False) -> Plan:
    from tasking.planning.milp import POLICIES

    if request.on_infeasible not in POLICIES:
        raise ValueError(f"on_infeasible must be one of {', '.join(POLICIES)}, got {request.on_infeasible!r}")
    prep = prepare(instance, request.commands, request.done)
    feats = features(prep, request.done, request.on_infeasible)
    if method == "auto":
        choice = choose(feats)
        name, reason = choice.method, f"auto ({choice.rule}): {choice.reason}"
    else:
        get_method(method)  # unknown or not installed: the error names it
        _check_named(method, feats)
        name, reason = method, "named by the caller"
    t0 = time.perf_counter()
    notes: list[str] = []
    bounds: list[float] = []
    warm = None
    if method == "auto" and _warm_up(name, feats, request):
        warm, request = _lns_start(name, instance, request, notes)
        if warm is not None:
            reason += f"; started from an LNS plan ({WARM_SHARE:.0%} of the limit)"
    chain = [name, *(f for f in FALLBACKS if f != name)]
    for k, current in enumerate(chain):
        if k and not (is_available(current) and _can(current, replace(feats, done=False))):
            continue
        m = get_method(current)
        if isinstance(m, MilpMethod) and presolve_stats:
            m = replace(m, presolve_stats=True)
        req = request if k == 0 else _fallback_request(request, t0)
        try:
            plan = m.plan(instance, req)
        except _input_errors():
            if k == 0 and method != "auto":
                raise  # the caller named a method that cannot take this input
            notes.append(f"{current} refused the input")
            continue
        except Exception as exc:  # a crash of one method must not lose the plan: the next one plans
            notes.append(f"{current} failed: {type(exc).__name__}: {exc}")
            continue
        # CP-SAT reports 0 as its bound when it ends without a solution: not a proof
        if (
            m.capabilities.exact
            and math.isfinite(plan.bound)
            and (plan.status.has_plan or plan.backend != "cpsat")
        ):
            bounds.append(plan.bound)
        problems = _problems(prep, plan)
        if problems:
            notes.append(f"{current} returned an invalid plan: {problems[0]}")
            continue
        if not plan.status.has_plan and plan.status.value in ("no_solution", "error"):
            notes.append(f"{current} ended with {plan.status.value}: {plan.message or 'no plan'}")
            if k == 0 and warm is not None:  # the LNS start is the plan, with the bound proven
                return _finish(warm, current, reason, notes, bounds, request.mip_rel_gap)
            continue
        why = reason if k == 0 else f"fallback after {name}: {'; '.join(notes)}"
        if warm is not None and (not plan.status.has_plan or warm.objective < plan.objective - 1e-9):
            notes.append(f"the plan is the LNS start ({current} ended at {plan.objective:.6g})")
            plan = warm  # the exact search did not improve on its start: keep it, with the bound
        return _finish(plan, current, why, notes, bounds, request.mip_rel_gap)
    from tasking.plan import Plan, Status

    p = prep.instance.horizon if request.horizon is None else request.horizon
    return Plan(
        Status.NO_SOLUTION,
        {r.id: () for r in prep.instance.robots},
        horizon=p,
        bound=max(bounds) if bounds else math.nan,
        method=name,
        reason=reason,
        message="; ".join(notes) or "no method found a plan",
        lapsed=prep.directives.lapsed,
    )


def _warm_up(name: str, feats: Features, request: Request) -> bool:
    """Whether ``auto`` starts the exact MILP ``name`` from an LNS plan (the instance is mid-sized)."""
    return (
        METHODS[name].factory is MilpMethod
        and METHODS[name].capabilities.exact
        and feats.m >= WARM_MIN_TASKS
        and request.time_limit is not None
        and request.start is None
        and not request.done
        and _can("lns", feats)
    )


def _lns_start(
    name: str, instance: Instance, request: Request, notes: list[str]
) -> tuple[Plan | None, Request]:
    """Run the LNS for a share of the limit; the request for the rest, starting from its plan."""
    assert request.time_limit is not None
    budget = WARM_SHARE * request.time_limit
    t0 = time.perf_counter()
    try:
        warm = get_method("lns").plan(instance, replace(request, time_limit=budget, callback=None))
    except Exception as exc:  # the exact method then starts from nothing, as without the warm-up
        notes.append(f"LNS start failed: {type(exc).__name__}: {exc}")
        return None, request
    if not warm.status.has_plan:
        return None, request
    left = max(0.1 * request.time_limit, request.time_limit - (time.perf_counter() - t0))
    # HiGHS and SCIP take it as a MIP start; CP-SAT keeps its own route hint (measured: given the
    # LNS plan as its hint on 5 x 50 it ended without a solution) and the better plan is kept
    start = dict(warm.routes) if METHODS[name].args[1] != "cpsat" else None
    return warm, replace(request, start=start, time_limit=left)


def _fallback_request(request: Request, t0: float) -> Request:
    limit = request.time_limit
    budget = 2.0 if limit is None else min(2.0, max(0.2, _FALLBACK_SHARE * limit))
    return replace(request, time_limit=budget, callback=None)


def _finish(
    plan: Plan, name: str, reason: str, notes: list[str], bounds: list[float], gap_tol: float
) -> Plan:
    from tasking.plan import Status, relative_gap

    bound = max([*bounds, plan.bound] if math.isfinite(plan.bound) else bounds, default=math.nan)
    status = plan.status
    gap = plan.gap
    if math.isfinite(bound) and math.isfinite(plan.objective):
        if bound > plan.objective + 1e-6 * max(1.0, abs(plan.objective)):
            notes = [*notes, f"bound {bound:.6g} above a valid plan's objective: discarded"]
            bound = (
                plan.bound
                if plan.bound <= plan.objective + 1e-6 * max(1.0, abs(plan.objective))
                else math.nan
            )
        else:
            bound = min(bound, plan.objective)  # within the tolerance: rounding noise
        gap = relative_gap(plan.objective, bound)
    if status is Status.OPTIMAL and math.isfinite(gap) and gap > gap_tol + 1e-12:
        status = Status.FEASIBLE  # never optimal with a gap the caller did not accept
    elif status is Status.FEASIBLE and notes and math.isfinite(gap) and gap <= gap_tol:
        status = Status.OPTIMAL  # the fallback's plan meets a bound another method proved
    message = "; ".join(x for x in (plan.message, *notes) if x)
    return replace(plan, status=status, bound=bound, gap=gap, method=name, reason=reason, message=message)


@dataclass(frozen=True)
class MethodPlanner:
    """A reusable planning configuration over the registry.

    The rolling horizon, the simulator and the console plan with it.

    Parameters
    ----------
    method : str
        ``"auto"`` or a registered method name (default ``exact/highs``, as
        :class:`tasking.planning.milp.Planner`).
    time_limit : float, optional
        Seconds per plan.
    seed, threads : int
        Random seed and solver threads.
    gap : float
        Relative MIP gap.
    on_infeasible : {"reject", "explain", "slack"}
        When hard commands conflict.
    """

    method: str = "exact/highs"
    time_limit: float | None = None
    seed: int = 0
    threads: int = 1
    gap: float = 1e-6
    on_infeasible: Policy = "reject"

    def __post_init__(self) -> None:
        if self.method != "auto":
            get_method(self.method)  # fail early on a bad or missing method
        Request(time_limit=self.time_limit, seed=self.seed, threads=self.threads)

    @classmethod
    def from_options(
        cls,
        formulation: str | None = None,
        backend: str | None = None,
        options: SolveOptions | None = None,
        on_infeasible: Policy = "reject",
        method: str | None = None,
    ) -> MethodPlanner:
        """The planner the former ``Planner(formulation, backend, options)`` arguments describe."""
        name = method or method_name(formulation, backend)
        if options is None:
            return cls(name, on_infeasible=on_infeasible)
        return cls(
            name, options.time_limit, options.seed, options.threads, options.mip_rel_gap, on_infeasible
        )

    @property
    def formulation(self) -> str:
        """The formulation part of a MILP method's name (else the method name)."""
        return self.method.split("/", 1)[0]

    @property
    def backend(self) -> str:
        """The backend part of a MILP method's name (else the method name)."""
        return self.method.split("/", 1)[-1]

    def prepare(
        self,
        instance: Instance,
        commands: CommandLog | Sequence[Command] | None = None,
        done: Collection[str] = (),
    ) -> Prepared:
        """Apply the commands as every method does (:func:`tasking.commands.application.prepare`)."""
        return prepare(instance, commands, done)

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
        """Plan through :func:`solve` with this configuration."""
        return solve(
            instance,
            horizon,
            commands,
            method=self.method,
            time_limit=self.time_limit,
            seed=self.seed,
            threads=self.threads,
            gap=self.gap,
            on_infeasible=self.on_infeasible,
            done=done,
            start=start,
            callback=callback,
        )
