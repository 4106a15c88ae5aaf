"""``tasking mission``: run the rolling horizon to the end of the mission.

::

    tasking mission INSTANCE.json [--horizon P] [--commit K] [--commands FILE] [solver options]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from tasking.cli.common import (
    EXIT_INFEASIBLE,
    EXIT_NO_PLAN,
    EXIT_OK,
    add_solver_args,
    load_commands_arg,
    load_instance_arg,
    method_planner,
    positive_int,
)
from tasking.commands import CommandError
from tasking.commands.application import prepare
from tasking.errors import InputError
from tasking.plan import Status

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``mission``."""
    mi: argparse.ArgumentParser = subparsers.add_parser(
        "mission", help="run the rolling horizon to the end of the mission"
    )
    mi.add_argument("instance", type=Path)
    mi.add_argument("--horizon", type=positive_int, default=None, metavar="P")
    mi.add_argument(
        "--commit",
        type=positive_int,
        default=None,
        metavar="K",
        help="execute only the first K tasks of each plan (receding horizon)",
    )
    mi.add_argument("--commands", type=Path, default=None, metavar="FILE")
    add_solver_args(mi, "exact/highs")
    return mi


def run(args: argparse.Namespace) -> int:
    """Execute ``tasking mission``; prints the steps and returns the exit code."""
    from tasking.planning.mission import run_mission

    inst = load_instance_arg(args.instance)
    commands = load_commands_arg(args.commands)
    planner = method_planner(args)
    try:
        prepare(inst, commands)
        res = run_mission(inst, planner, horizon=args.horizon, commit=args.commit, commands=commands)
    except CommandError as exc:
        raise InputError(f"--commands {args.commands}: {exc}") from None
    if args.json:
        print(json.dumps(res.to_dict()))
    else:
        print(f"mission {inst.name}: horizon {res.horizon}, {len(res.steps)} steps, status {res.status}")
        print(
            f"mission time {res.mission_time:.6g}  travel cost {res.travel_cost:.6g}  "
            f"calculation {res.calc_seconds:.3f} s"
        )
        for s in res.steps:
            ex = "; ".join(f"{r}: {' '.join(ts) or '-'}" for r, ts in s.executed.items())
            print(
                f"  step {s.index} t={s.t_start:.4g}..{s.t_end:.4g} "
                f"({s.plan.build_seconds + s.plan.solve_seconds:.3f} s): {ex}"
            )
        if res.remaining:
            print(f"  not done: {' '.join(res.remaining)}")
    if res.status in ("complete", "stalled"):
        return EXIT_OK
    return EXIT_INFEASIBLE if res.status == Status.INFEASIBLE.value else EXIT_NO_PLAN
