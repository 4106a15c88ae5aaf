"""``tasking sim``: run a supervised mission on the simulator and print its metrics.

::

    tasking sim SCENARIO.json [--allocator NAME | --horizon P [--backend NAME] [--formulation F]
                              [--time-limit S] [--sync | --async]]
                              [--commands FILE] [--no-supervisor] [--seed S] [--until T]
                              [--render OUT.png] [--events OUT.jsonl] [--mcap OUT.mcap] [--json]

The scenario's own planner, commands, script and agent are the defaults.
``--commands FILE`` adds supervisor input: a JSON list of commands (in force
from the start) or of script entries (``{"at"|"on", ..., "command"}``).
``--json`` prints one object with ``mission_time``, ``travel_cost``,
``calc_seconds``, ``tasks_done``, ``victims_found``, ``victims_supplied``,
``coverage``, ``routes`` (tasks each robot completed, in order) and more
(:meth:`tasking.sim.SimResult.to_dict`).  ``--events`` writes every emitted
event in the stream format ``tasking events replay`` reads; ``--mcap`` writes
the mission for Foxglove (:func:`tasking.sim.mcap.write_mcap`, extra ``mcap``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tasking.cli.argtypes import integer, number
from tasking.commands import Command, CommandError, commands_from_json
from tasking.jsonfile import read_json
from tasking.sim.world import SimError

if TYPE_CHECKING:
    from tasking.sim import SimResult, World

__all__ = ["add_parser", "run"]


_nonneg = number(0.0, strict=False)
_pos_int = integer(1)
_seed = integer(0)


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register the ``sim`` subcommand."""
    help_ = "run a supervised mission in the simulator"
    p: argparse.ArgumentParser = subparsers.add_parser("sim", help=help_)
    p.add_argument("scenario", type=Path, help="scenario JSON file (instances/scenarios/)")
    how = p.add_mutually_exclusive_group()
    how.add_argument("--allocator", default=None, help="instantaneous allocator: greedy, hungarian, auction")
    how.add_argument(
        "--horizon", type=_pos_int, default=None, help="rolling horizon p of the time-extended planner"
    )
    p.add_argument(
        "--backend",
        default=None,
        help="planner backend (with --horizon; cpsat: CP-SAT); default the scenario's",
    )
    p.add_argument("--formulation", default=None, help="planner formulation (with --horizon)")
    p.add_argument("--time-limit", type=_nonneg, default=None, metavar="S", help="solver limit per re-plan")
    sync = p.add_mutually_exclusive_group()
    sync.add_argument("--sync", dest="sync", action="store_true", default=None, help="re-plan when all idle")
    sync.add_argument("--async", dest="sync", action="store_false", help="re-plan whenever a robot is idle")
    p.add_argument("--commands", type=Path, default=None, metavar="FILE", help="commands or a script")
    p.add_argument("--no-supervisor", action="store_true", help="drop the scenario's supervisor")
    p.add_argument("--seed", type=_seed, default=None, help="simulator seed (default: the scenario's)")
    p.add_argument("--until", type=_nonneg, default=None, metavar="T", help="stop at mission time T")
    p.add_argument("--render", type=Path, default=None, metavar="OUT.png", help="PNG of the driven paths")
    p.add_argument("--events", type=Path, default=None, metavar="OUT.jsonl", help="write the emitted events")
    p.add_argument(
        "--mcap", type=Path, default=None, metavar="OUT.mcap", help="write the mission for Foxglove"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    return p


def _write_mcap(path: Path, world: World, res: SimResult) -> None:
    from tasking.sim.mcap import McapUnavailableError, write_mcap

    try:
        write_mcap(path, world, res)
    except McapUnavailableError as exc:
        raise SimError("--mcap", str(exc)) from None
    except SimError as exc:
        raise SimError(f"--mcap {path}", exc.problem) from None


def _extra_input(path: Path) -> tuple[list[Command], Any]:
    """Commands in force from the start, and a script (or None), from ``--commands``."""
    from tasking.sim.supervisors import script_from_json

    data = read_json(path, SimError)
    if isinstance(data, list) and any(isinstance(e, dict) and ("at" in e or "on" in e) for e in data):
        try:
            return [], script_from_json(data)
        except (SimError, CommandError) as exc:
            raise SimError(f"--commands {path}: {exc.field}", exc.problem) from None
    try:
        return commands_from_json(data), None
    except CommandError as exc:
        raise SimError(f"--commands {path}: {exc.field}", exc.problem) from None


def run(args: argparse.Namespace) -> int:
    """Execute ``tasking sim``; returns the exit code (0 ok, 3 stalled with tasks left)."""
    from tasking.planning import MethodPlanner
    from tasking.planning.backends import SolveOptions
    from tasking.sim import load_scenario, run_sim

    sc = load_scenario(args.scenario)
    if args.mcap is not None and not args.mcap.parent.is_dir():  # fail before the mission runs
        raise SimError(f"--mcap {args.mcap}", f"cannot be written (no directory {args.mcap.parent})")
    if args.horizon is args.allocator is sc.planner.horizon is None and (args.backend or args.formulation):
        raise SimError("--backend", "needs --horizon (the scenario uses an instantaneous allocator)")
    if args.allocator is not None and (args.backend or args.formulation or args.time_limit is not None):
        raise SimError("--allocator", "cannot be combined with --backend, --formulation or --time-limit")
    spec = sc.planner
    use_milp = args.horizon is not None or (args.allocator is None and spec.horizon is not None)
    commands: list[Command] = [] if args.no_supervisor else list(sc.commands)
    supervisors = [] if args.no_supervisor else sc.supervisors()
    if args.commands is not None:
        more, script = _extra_input(args.commands)
        commands += more
        if script is not None:
            supervisors.append(script)
    seed = sc.seed if args.seed is None else args.seed
    until = sc.until if args.until is None else args.until
    if until <= 0:
        raise SimError("--until", "must be > 0")
    common: dict[str, Any] = dict(
        faults=sc.faults, config=sc.config, seed=seed, commands=commands, supervisors=supervisors, until=until
    )
    if use_milp:
        limit = args.time_limit if args.time_limit is not None else spec.time_limit
        planner = MethodPlanner.from_options(
            args.formulation or spec.formulation, args.backend or spec.backend, SolveOptions(time_limit=limit)
        )
        sync = spec.sync if args.sync is None else args.sync
        res = run_sim(sc.world, planner=planner, horizon=args.horizon or spec.horizon, sync=sync, **common)
    else:
        if args.sync:
            raise SimError("--sync", "applies to the time-extended planner (--horizon) only")
        res = run_sim(sc.world, allocator=args.allocator or spec.allocator, **common)
    if args.events is not None:
        from tasking.events.replay import write_stream

        write_stream(args.events, res.events)
    if args.mcap is not None:
        _write_mcap(args.mcap, sc.world, res)
    if args.render is not None:
        from tasking.arena import render_arena

        render_arena(sc.world.arena, args.render, tasks=sc.world.tasks, routes=dict(res.traces))
    out = res.to_dict()
    out["scenario"] = sc.name
    if args.json:
        print(json.dumps(out))
    else:
        print(f"scenario {sc.name}: {out['method']}, seed {seed}, {out['finished']}")
        print(
            f"mission time {out['mission_time']:.6g} s  travel cost {out['travel_cost']:.6g}  "
            f"calculation {out['calc_seconds']:.3f} s  re-plans {out['replans']}"
        )
        print(
            f"tasks done {out['tasks_done']}  victims found {out['victims_found']}  "
            f"supplied {out['victims_supplied']}  coverage {100 * out['coverage']:.1f} %"
        )
        for rid, route in out["routes"].items():
            print(f"  {rid}: {' '.join(route) or '-'}")
        if out["remaining"]:
            print(f"  not done: {' '.join(out['remaining'])}")
        for msg in out["rejected"]:
            print(f"  rejected: {msg}")
        if out["invalid_plans"]:
            print(f"  WARNING: {out['invalid_plans']} executed plans failed validation")
    return 0 if res.finished != "stalled" else 3
