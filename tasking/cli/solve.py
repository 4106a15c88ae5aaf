"""``tasking solve`` (plan one horizon) and its alias ``tasking anytime``.

::

    tasking solve INSTANCE.json [--commands FILE] [--horizon P] [--method NAME]
                  [--incumbents DIR] [--stop-when RULE] [--supervise] [--t-veto S]
                  [--write-model PATH] [--time-limit S] [--gap G] [--threads N] [--seed S]
                  [--on-infeasible reject|explain|slack] [--json]
    tasking anytime INSTANCE.json [--method portfolio|lns|colgen|PEER] [--time-limit S] ...

Exit codes (:mod:`tasking.cli.common`): 0 a plan was found; 2 the problem is
infeasible (the JSON is still printed, with an ``explanation``); 3 no plan
within the limits or a solver error; 1 bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from tasking.cli.common import (
    add_solver_args,
    exit_code,
    load_commands_arg,
    load_instance_arg,
    method_of,
    plan_json,
    positive_float,
    positive_int,
    print_plan,
    seed_type,
    solver_options,
)
from tasking.commands import CommandError
from tasking.commands.application import prepare
from tasking.errors import InputError, MissingExtraError, UnsupportedCommandError
from tasking.planning import MethodUnavailableError
from tasking.planning import solve as plan_solve
from tasking.planning.milp import Planner
from tasking.planning.peers import PEERS

__all__ = ["ANYTIME_METHODS", "add_parsers", "run_anytime", "run_solve"]

ANYTIME_METHODS = ("portfolio", "lns", "colgen", *PEERS)
"""Planners of ``tasking anytime``: this library's three and the peers.

See :data:`tasking.planning.peers.PEERS`.
"""


def add_parsers(subparsers: Any) -> None:
    """Register ``solve`` and ``anytime``."""
    s: argparse.ArgumentParser = subparsers.add_parser("solve", help="plan one horizon and print the plan")
    s.add_argument("instance", type=Path)
    s.add_argument(
        "--commands",
        type=Path,
        default=None,
        metavar="FILE",
        help="JSON list of supervisor commands",
    )
    s.add_argument(
        "--horizon",
        type=positive_int,
        default=None,
        metavar="P",
        help="planning horizon (default: the instance's)",
    )
    s.add_argument(
        "--incumbents",
        type=Path,
        default=None,
        metavar="DIR",
        help="write each incumbent as JSON + PNG into DIR (needs the plot extra)",
    )
    s.add_argument(
        "--stop-when",
        default=None,
        metavar="RULE",
        help="stop on the first incumbent a rule accepts: gap<X (e.g. gap<0.01, gap<1%%) or rooms-separated",
    )
    s.add_argument(
        "--supervise",
        action="store_true",
        help="show each incumbent and read stop/continue from standard input",
    )
    s.add_argument(
        "--t-veto",
        type=positive_float,
        default=10.0,
        metavar="S",
        help="seconds before an unanswered incumbent query continues (default 10)",
    )
    s.add_argument(
        "--write-model",
        type=Path,
        default=None,
        metavar="PATH",
        help="also write the MILP to PATH (.mps or .lp)",
    )
    add_solver_args(s, "auto")

    an: argparse.ArgumentParser = subparsers.add_parser(
        "anytime", help="alias of solve --method portfolio|lns|colgen|ortools|pyvrp (10 s by default)"
    )
    an.add_argument("instance", type=Path)
    an.add_argument(
        "--method",
        default="portfolio",
        choices=ANYTIME_METHODS,
        help=(
            "portfolio (LNS + PyVRP cooperating, default), lns (one core), colgen (exact over "
            "routes, up to 62 tasks: optimal or the best plan with a bound at the limit) or a peer"
        ),
    )
    an.add_argument(
        "--time-limit",
        type=positive_float,
        default=10.0,
        metavar="S",
        help="wall-clock seconds (default 10)",
    )
    an.add_argument(
        "--commands", type=Path, default=None, metavar="FILE", help="JSON list of supervisor commands"
    )
    an.add_argument("--horizon", type=positive_int, default=None, metavar="P", help="planning horizon")
    an.add_argument("--seed", type=seed_type, default=0, help="random seed (default 0)")
    an.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def run_solve(args: argparse.Namespace) -> int:
    """Execute ``tasking solve``; prints the plan and returns the exit code."""
    inst = load_instance_arg(args.instance)
    commands = load_commands_arg(args.commands)
    method = method_of(args, "auto")
    legacy = args.formulation is not None or args.backend is not None
    try:
        prepare(inst, commands)
    except CommandError as exc:
        raise InputError(f"--commands {args.commands}: {exc}") from None
    if args.write_model is not None:  # the named MILP method's model, else exact's
        from tasking.planning.backends.highs import write_model

        form, _, back = method.partition("/") if "/" in method else ("exact", "", "highs")
        try:
            write_model(Planner(form, back).build(inst, args.horizon, commands), args.write_model)
        except (OSError, InputError, MissingExtraError) as exc:
            raise InputError(f"--write-model: {exc}") from None
    from tasking.cli.incumbent_watch import build_watch

    watch, cleanup = build_watch(  # its InputError names the option
        inst,
        incumbents=args.incumbents,
        stop_when=args.stop_when,
        supervise=args.supervise,
        t_veto=args.t_veto,
        show=sys.stderr if args.json else sys.stdout,
        answers=sys.stdin if args.supervise else None,
    )
    try:
        plan = plan_solve(
            inst,
            args.horizon,
            commands,
            method=method,
            options=solver_options(args, stats=legacy),  # presolved sizes as before when a MILP is named
            on_infeasible=args.on_infeasible,
            callback=watch,
        )
    except MethodUnavailableError as exc:
        raise InputError(f"--method {method}: {exc}") from None
    finally:
        cleanup()
    if args.json:
        print(json.dumps(plan_json(plan)))
    else:
        print_plan(plan, inst)
    return exit_code(plan.status)


def run_anytime(args: argparse.Namespace) -> int:
    """Execute ``tasking anytime``; prints the plan and returns the exit code."""
    inst = load_instance_arg(args.instance)
    commands = load_commands_arg(args.commands)
    try:
        prepare(inst, commands)
    except CommandError as exc:
        raise InputError(f"--commands {args.commands}: {exc}") from None
    untranslated: tuple[str, ...] = ()
    if args.method in ("lns", "portfolio", "colgen"):  # an alias of solve --method
        try:
            plan = plan_solve(
                inst, args.horizon, commands, method=args.method, time_limit=args.time_limit, seed=args.seed
            )
        except UnsupportedCommandError as exc:
            other = (
                "or tasking solve --method circuit/cpsat"
                if args.method == "colgen"
                else "or --method ortools"
            )
            raise InputError(f"--method {args.method}: {exc}, {other}") from None
        except InputError as exc:  # constraint objects, or too many tasks for colgen
            raise InputError(f"--method {args.method}: {exc}") from None
    else:
        from tasking.planning.peers import peer_available, solve_peer

        if not peer_available(args.method):
            raise InputError(f"--method {args.method}: not installed (pip install 'tasking[peers]')")
        res = solve_peer(
            args.method, inst, args.horizon, commands, time_limit=args.time_limit, seed=args.seed
        )
        plan, untranslated = res.plan, res.untranslated
    if args.json:
        out = plan_json(plan)
        out["untranslated"] = list(untranslated)
        print(json.dumps(out))
    else:
        print_plan(plan, inst)
        for line in untranslated:
            print(f"  untranslated: {line}")
    return exit_code(plan.status)
