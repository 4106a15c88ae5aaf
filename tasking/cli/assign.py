"""The ``tasking assign`` subcommand: one task per robot, now (thesis 5.3.3).

::

    tasking assign INSTANCE.json [--commands FILE]
                   [--allocator greedy|hungarian|auction|priority] [--json]

Loads the instance and the command file, applies the mission edits
(add/delete/modify), resolves the allocation commands on the edited
instance (commands about a deleted task lapse, like those about a done
task), takes each robot's costs from its current configuration (row 0 of
its cost matrix), modifies them with the Figure 5.4 hierarchy
(:func:`tasking.allocation.modifiers.modify_costs`) and allocates with the chosen method.

Conflicting hard commands follow the ``reject`` policy: the newest
conflicting commands are refused (listed under ``refused``, with the
conflicts under ``conflicts``), the log is resolved again without them and
allocated; the exit code is then 2.  No allocation is ever made from
conflicting data.

Exit codes: 0 allocated; 2 hard commands conflicted and some were refused
(the output is still printed); 1 bad input (one line ``tasking: error:
...`` on stderr naming the problem).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from tasking.allocation.allocators import ALLOCATOR_NAMES, Assignment, get_allocator
from tasking.allocation.modifiers import InstantCosts, instant_costs, instant_pipeline, violations
from tasking.commands import CommandError, load_commands
from tasking.commands.recency import CommandLog
from tasking.instance import Instance, InstanceError
from tasking.io import load_instance

__all__ = [
    "DEFAULT_ALLOCATOR",
    "EXIT_CONFLICT",
    "EXIT_INPUT",
    "EXIT_OK",
    "add_parser",
    "assignment_report",
    "run",
]

EXIT_OK, EXIT_INPUT, EXIT_CONFLICT = 0, 1, 2
DEFAULT_ALLOCATOR = "hungarian"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``assign`` subcommand to an ``add_subparsers()`` object.

    The subcommand's parser gets ``handler=run`` as a default.
    """
    p: argparse.ArgumentParser = subparsers.add_parser(
        "assign",
        help="assign one task to each robot from its current configuration",
        description=(
            "Instantaneous assignment (thesis 5.3.3): row 0 of each robot's cost matrix, modified by the "
            "supervisor commands, allocated with the chosen method."
        ),
    )
    p.add_argument("instance", type=Path, help="instance JSON file")
    p.add_argument("--commands", type=Path, default=None, metavar="FILE", help="JSON list of commands")
    p.add_argument(
        "--allocator",
        default=DEFAULT_ALLOCATOR,
        choices=ALLOCATOR_NAMES,
        help=f"allocation method (default: {DEFAULT_ALLOCATOR})",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(handler=run)
    return p


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def assignment_report(
    instance: Instance, log: CommandLog, allocator: str = DEFAULT_ALLOCATOR
) -> tuple[dict[str, Any], InstantCosts, Assignment]:
    """Run the whole ``assign`` pipeline on an (unedited) instance.

    Returns
    -------
    (dict, InstantCosts, Assignment)
        The JSON object printed by ``--json``, the pipeline result and the
        allocation.

    Raises
    ------
    InstanceError, CommandError
        Bad input, naming the problem (a row-0 cost of 0, a task at the
        robot's position, counts as ``tasking.allocation.modifiers.ZERO_COST``).
    """
    edited = log.apply_edits(instance).instance
    row0 = instant_costs(edited)
    kept_ids = {t.id for t in edited.tasks}
    deleted = [t.id for t in instance.tasks if t.id not in kept_ids]
    pipe = instant_pipeline(edited, log, done=deleted, costs=row0)
    alloc = get_allocator(allocator)
    assignment = alloc.allocate(pipe.modified.costs)
    rids = [r.id for r in edited.robots]
    tids = [t.id for t in edited.tasks]
    mod = pipe.modified
    explain: dict[str, dict[str, str]] = {}
    for i, rid in enumerate(rids):
        row = {tid: text for j, tid in enumerate(tids) if (text := mod.explain(i, j)) is not None}
        if row:
            explain[rid] = row
    out: dict[str, Any] = {
        "instance": edited.name,
        "allocator": alloc.name,
        "robots": rids,
        "tasks": tids,
        "assignment": assignment.to_ids(rids, tids),
        "total_cost": assignment.total_cost(mod.costs),
        "calculated_cost": assignment.total_cost(mod.original),
        "costs": [[_num(v) for v in row] for row in mod.costs.tolist()],
        "conflicts": list(pipe.conflicts),
        "refused": list(pipe.refused),
        "lapsed": list(pipe.directives.lapsed),
        "unmet": list(violations(assignment, pipe.directives, rids, tids)),
        "explain": explain,
    }
    return out, pipe, assignment


def _print_text(out: dict[str, Any]) -> None:
    rids, tids = out["robots"], out["tasks"]
    print(f"instance {out['instance']}: {len(rids)} robots, {len(tids)} tasks; allocator {out['allocator']}")
    for i, rid in enumerate(rids):
        tid = out["assignment"][rid]
        if tid is None:
            print(f"  {rid} -> (none)")
            continue
        cost = out["costs"][i][tids.index(tid)]
        why = out["explain"].get(rid, {}).get(tid)
        print(f"  {rid} -> {tid}  cost {cost:.6g}" + (f"  ({why})" if why else ""))
    done = sum(1 for v in out["assignment"].values() if v is not None)
    print(f"assigned {done} of {len(rids)} robots, modified cost {out['total_cost']:.6g}")
    for key, word in (
        ("conflicts", "conflict"),
        ("refused", "refused"),
        ("lapsed", "lapsed"),
        ("unmet", "not met"),
    ):
        for line in out[key]:
            print(f"  {word}: {line}")


def run(args: argparse.Namespace) -> int:
    """Execute ``tasking assign``; prints the result and returns the exit code."""
    try:
        instance = load_instance(args.instance)
        commands = load_commands(args.commands) if args.commands is not None else []
        out, pipe, _ = assignment_report(instance, CommandLog(tuple(commands)), args.allocator)
    except (InstanceError, CommandError) as exc:
        text = str(exc)
        where = str(args.commands) if isinstance(exc, CommandError) else str(args.instance)
        if exc.field != where and not text.startswith(where):
            text = f"{where}: {text}"
        print(f"tasking: error: {text}", file=sys.stderr)
        return EXIT_INPUT
    if args.json:
        print(json.dumps(out, allow_nan=False))
    else:
        _print_text(out)
    return EXIT_CONFLICT if pipe.refused else EXIT_OK
