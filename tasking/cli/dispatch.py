"""The ``tasking`` parser and :func:`main`, which hands each verb to its module.

Bad input of any verb (:class:`tasking.errors.InputError`) and a missing
extra (:class:`tasking.errors.MissingExtraError`) end in one line
``tasking: error: ...`` on stderr and exit code 1.  Any other exception is
a bug and keeps its traceback.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from tasking.cli import assign, console, events, mission, net, sim, solve, stats
from tasking.cli.common import EXIT_INPUT, EXIT_OK, Parser
from tasking.errors import InputError, MissingExtraError

__all__ = ["build_parser", "main"]


def build_parser() -> Parser:
    """The parser of every verb."""
    parser = Parser(prog="tasking", description="Supervised multi-robot task allocation")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    solve.add_parsers(sub)
    stats.add_parser(sub)
    mission.add_parser(sub)
    assign.add_parser(sub)
    events.add_parser(sub)
    sim.add_parser(sub)
    console.add_parser(sub)
    net.add_parsers(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
        handler = {
            "solve": solve.run_solve,
            "anytime": solve.run_anytime,
            "stats": stats.run,
            "mission": mission.run,
            "assign": assign.run,
            "events": events.run,
            "sim": sim.run,
            "console": console.run,
            "robot": net.run_robot,
            "supervise": net.run_supervise,
        }
        return handler[args.command](args)
    except (InputError, MissingExtraError) as exc:  # only these: any other exception is a bug
        print(f"tasking: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except BrokenPipeError:  # stdout closed early (e.g. piped into head)
        sys.stderr.close()
        return EXIT_OK
