"""Pieces shared by the planning verbs (``solve``, ``anytime``, ``stats``, ``mission``).

Loading the instance and command files with one-line errors, the solver
options, the ``--method`` alias rules, and the plan printed as text or JSON.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any, NoReturn

from formulations import FORMULATION_NAMES
from tasking.cli import EXIT_INFEASIBLE, EXIT_INPUT, EXIT_NO_PLAN, EXIT_OK
from tasking.cli.argtypes import integer, number
from tasking.commands import Command, CommandError, load_commands
from tasking.errors import InputError
from tasking.instance import Instance, InstanceError
from tasking.io import load_instance
from tasking.plan import Plan, Status
from tasking.planning import METHODS, MethodPlanner, method_name
from tasking.planning.backends import BACKENDS, SolveOptions
from tasking.planning.milp import POLICIES

__all__ = [
    "EXIT_INFEASIBLE",
    "EXIT_INPUT",
    "EXIT_NO_PLAN",
    "EXIT_OK",
    "Parser",
    "add_solver_args",
    "exit_code",
    "load_commands_arg",
    "load_instance_arg",
    "method_of",
    "method_planner",
    "plan_json",
    "print_plan",
    "solver_options",
]


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are :class:`~tasking.errors.InputError` (exit 1, not argparse's 2)."""

    def error(self, message: str) -> NoReturn:  # argparse's default exit code 2 means "infeasible" here
        """Raise the message as bad input."""
        raise InputError(message)


positive_int = integer(1)
positive_float = number(0.0, strict=True)
seed_type = integer(0)


def _method(text: str) -> str:
    if text != "auto" and text not in METHODS:
        choices = ", ".join(METHODS)
        raise argparse.ArgumentTypeError(f"unknown method {text!r}; choose auto or one of {choices}")
    return text


def add_solver_args(p: argparse.ArgumentParser, default_method: str) -> None:
    """The solver options of ``solve`` and ``mission``."""
    p.add_argument(
        "--method",
        type=_method,
        default=None,
        metavar="NAME",
        help=f"planning method: auto or a registered one ({', '.join(METHODS)}); default {default_method}",
    )
    p.add_argument(
        "--formulation",
        default=None,
        choices=FORMULATION_NAMES,
        help="alias: --formulation F --backend B is --method F/B (default exact; circuit on cpsat)",
    )
    p.add_argument("--backend", default=None, choices=sorted(BACKENDS), help="backend (see --formulation)")
    p.add_argument(
        "--time-limit",
        type=positive_float,
        default=None,
        metavar="S",
        help="solver time limit per solve, seconds",
    )
    p.add_argument("--gap", type=float, default=1e-6, help="relative MIP gap (default 1e-6)")
    p.add_argument("--threads", type=positive_int, default=1, help="solver threads (default 1)")
    p.add_argument("--seed", type=int, default=0, help="solver random seed (default 0)")
    p.add_argument(
        "--on-infeasible",
        default="reject",
        choices=POLICIES,
        help="when hard commands conflict: refuse the newest (reject), name the conflict "
        "(explain) or violate at a price (slack)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def load_instance_arg(path: Path) -> Instance:
    """The instance file; an :class:`~tasking.instance.InstanceError` names the file."""
    try:
        return load_instance(path)
    except InstanceError as exc:
        text = str(exc)
        raise InputError(text if exc.field == str(path) else f"{path}: {text}") from None


def load_commands_arg(path: Path | None) -> list[Command]:
    """The ``--commands`` file (none: no commands); a :class:`~tasking.commands.CommandError` names it."""
    if path is None:
        return []
    try:
        return load_commands(path)
    except CommandError as exc:
        text = str(exc)
        raise InputError(text if exc.field == str(path) else f"--commands {path}: {text}") from None


def solver_options(args: argparse.Namespace, *, stats: bool = True) -> SolveOptions:
    """The :class:`SolveOptions` of the solver arguments."""
    return SolveOptions(  # its InputError names the option
        time_limit=args.time_limit,
        mip_rel_gap=args.gap,
        threads=args.threads,
        seed=args.seed,
        presolve_stats=stats,
    )


def method_of(args: argparse.Namespace, default: str) -> str:
    """The method the options name: --method, or its alias --formulation/--backend, or ``default``."""
    legacy = args.formulation is not None or args.backend is not None
    if args.method is not None and legacy:
        raise InputError("--method: give --method or --formulation/--backend, not both")
    return args.method or (method_name(args.formulation, args.backend) if legacy else default)


def method_planner(args: argparse.Namespace) -> MethodPlanner:
    """The planner of the solver arguments (default exact/highs)."""
    return MethodPlanner.from_options(  # a missing extra is reported as one line by the dispatcher
        options=solver_options(args, stats=False),
        on_infeasible=args.on_infeasible,
        method=method_of(args, "exact/highs"),
    )


def _fmt(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{v:.6g}"


def print_plan(plan: Plan, inst: Instance) -> None:
    """Print ``plan`` as readable lines."""
    print(f"instance {inst.name}: {inst.n} robots, {inst.m} tasks, horizon {plan.horizon}")
    print(
        f"status {plan.status.value} ({plan.message}); formulation {plan.formulation}, backend {plan.backend}"
    )
    if plan.method:
        print(f"method {plan.method}: {plan.reason}")
    print(f"objective {_fmt(plan.objective)}  bound {_fmt(plan.bound)}  gap {_fmt(plan.gap)}")
    for rid, route in plan.routes.items():
        times = ", ".join(f"{t}@{plan.completion_times[t]:.4g}" for t in route)
        print(f"  {rid}: {times or '(idle)'}")
    print(f"travel cost {_fmt(plan.travel_cost)}  revenue {_fmt(plan.revenue)}")
    if plan.model:
        m = plan.model
        print(
            f"model {m.rows} rows x {m.cols} cols, {m.nnz} nonzeros; presolved "
            f"{m.presolved_rows} x {m.presolved_cols}, {m.presolved_nnz}"
        )
    print(f"build {plan.build_seconds:.3f} s, solve {plan.solve_seconds:.3f} s")
    for line in plan.explanation:
        print(f"  infeasible: {line}")
    for line in plan.refused:
        print(f"  refused: {line}")
    for label, amount in plan.violated:
        print(f"  violated: {label} (by {amount:.6g})")
    for line in plan.lapsed:
        print(f"  lapsed: {line}")


def plan_json(plan: Plan) -> dict[str, Any]:
    """The object ``--json`` prints for ``plan``."""
    out = plan.to_dict()
    out["model"] = out["model"] or {"rows": 0, "cols": 0, "nnz": 0}
    return out


def exit_code(status: Status) -> int:
    """0 a plan, 2 infeasible, 3 no plan within the limits."""
    if status.has_plan:
        return EXIT_OK
    return EXIT_INFEASIBLE if status is Status.INFEASIBLE else EXIT_NO_PLAN
