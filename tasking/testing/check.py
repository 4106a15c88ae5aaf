"""Check a constraint's translations against the exact reference, with shrinking.

:func:`check_constraint` draws small instances, asks the user's factory for
commands (their own constraint objects, possibly mixed with built-in
commands), solves with each method named and compares with the brute force
(:func:`tasking.testing.reference`):

- an exact method (``highs``, ``scip``: the exact MILP; ``cpsat``: the
  circuit model) must be infeasible exactly when the reference is, and
  otherwise reach the reference's value (objective plus soft penalties);
- a heuristic (``lns``) must return a plan no better than the reference
  and meeting every hard constraint, or report that it found none;
- every plan must pass :func:`tasking.plan.validate` with every constraint
  in force.

A failure is shrunk by hypothesis to a minimal instance and command set,
reported in the ``AssertionError``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tasking.commands import Command
from tasking.instance import Instance

__all__ = ["EXACT_METHODS", "METHODS", "check_constraint", "solve_with"]

EXACT_METHODS = ("highs", "scip", "cpsat")
METHODS = (*EXACT_METHODS, "lns")
"""Method names :func:`check_constraint` understands."""

Factory = Callable[..., Sequence[Command]]


def solve_with(
    method: str, instance: Instance, commands: Sequence[Command], *, time_limit: float = 20.0
) -> Any:
    """Plan ``instance`` under ``commands`` with one of :data:`METHODS` (a :class:`~tasking.plan.Plan`)."""
    from tasking.planning.backends import SolveOptions
    from tasking.planning.milp import Planner

    if method in EXACT_METHODS:
        opts = SolveOptions(time_limit=time_limit, mip_rel_gap=0.0, threads=1, seed=0)
        return Planner(backend=method, options=opts, on_infeasible="explain").solve(
            instance, commands=commands
        )
    if method == "lns":
        from tasking.planning.lns import lns_plan

        return lns_plan(instance, commands=commands, time_limit=0.0, seed=0)
    raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")


def _problems(method: str, instance: Instance, commands: Sequence[Command], tol: float) -> list[str]:
    from tasking.plan import Status, validate
    from tasking.testing.brute_force import reference

    ref = reference(instance, None, commands)
    out: list[str] = []
    from tasking.constraints import UnsupportedConstraintError
    from tasking.planning.lns import UnsupportedCommandError

    try:
        plan = solve_with(method, instance, commands)
    except (UnsupportedCommandError, UnsupportedConstraintError):
        return []  # declared before solving: the method does not claim this command
    except ValueError as exc:
        if method == "lns" and "no plan meeting" in str(exc):
            return []  # a heuristic may miss a feasible plan; it must not return a wrong one
        raise
    if method in EXACT_METHODS:
        if plan.status is Status.INFEASIBLE:
            if ref.feasible:
                out.append(f"{method}: infeasible, the reference finds {ref.value:g} with {ref.routes}")
            return out
        if not plan.status.has_plan:
            return [f"{method}: status {plan.status.value} ({plan.message})"]
        if not ref.feasible:
            out.append(f"{method}: a plan {dict(plan.routes)} where the reference finds none")
    elif not ref.feasible:
        out.append(f"lns: a plan {dict(plan.routes)} where the reference finds none")
    problems = validate(ref.prepared, plan, constraints=ref.constraints)
    out.extend(f"{method}: {p}" for p in problems)
    if ref.feasible and not problems:
        value = plan.objective + ref.penalty(plan.routes)
        slack = tol * max(1.0, abs(ref.value)) + 1e-5  # the validator's tolerance for solver objectives
        if method in EXACT_METHODS and abs(value - ref.value) > slack:
            got = dict(plan.routes)
            out.append(f"{method}: value {value:.9g}, the reference {ref.value:.9g} ({ref.routes} vs {got})")
        if value < ref.value - slack:
            out.append(f"{method}: value {value:.9g} beats the exact reference {ref.value:.9g}")
    return out


def check_constraint(
    factory: Factory,
    methods: Sequence[str] = METHODS,
    *,
    instances: st.SearchStrategy[Instance] | None = None,
    max_examples: int = 25,
    tol: float = 1e-6,
) -> None:
    """Check ``factory``'s commands on ``methods`` against the brute force and the validator.

    Parameters
    ----------
    factory : callable
        ``factory(instance)`` or ``factory(instance, draw)`` returning the
        commands to test (``draw`` is hypothesis's, to draw random
        arguments: ``draw(st.sampled_from([t.id for t in instance.tasks]))``).
    methods : sequence of str
        Any of :data:`METHODS`.
    instances : hypothesis strategy, optional
        Instances to draw (default
        :func:`tasking.testing.strategies.small_instances` with at least 2
        tasks).  Keep them small: the reference enumerates every plan.
    max_examples : int
        Examples hypothesis tries (derandomized).
    tol : float
        Relative tolerance of value comparisons (plus ``1e-5`` absolute, as
        :func:`tasking.plan.validate` allows solver objectives).

    Raises
    ------
    AssertionError
        With the minimal failing instance and commands (hypothesis's
        "Falsifying example") and what went wrong on which method.
    """
    from tasking.testing.strategies import small_instances

    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise ValueError(f"unknown method {bad[0]!r}; choose from {', '.join(METHODS)}")
    two_args = len(inspect.signature(factory).parameters) >= 2
    inst_strategy = instances if instances is not None else small_instances(min_tasks=2)

    @settings(
        max_examples=max_examples,
        derandomize=True,
        database=None,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(inst_strategy, st.data())
    def run(instance: Instance, data: st.DataObject) -> None:
        commands = list(factory(instance, data.draw) if two_args else factory(instance))
        problems: list[str] = []
        for method in methods:
            problems.extend(_problems(method, instance, commands, tol))
        assert not problems, "\n".join(problems)

    run()
