"""``python -m bench``: run a benchmark suite, or list the suites.

::

    python -m bench list
    python -m bench run SUITE [--quick] [--repeats N] [--workers K] [--dask ADDRESS]
                              [--time-limit S] [--baseline NAME] [--solvers LABELS] [--seeds LIST]
                              [--out DIR] [--no-progress]

Writes ``DIR/SUITE.md`` (``SUITE_quick.md`` with ``--quick``), ``SUITE.csv``
(one row per solve), ``SUITE_summary.csv`` and ``SUITE.png``; ``DIR`` defaults
to ``bench/results``.  Exit codes: 0 the suite ran (whatever the
solvers did), 2 bad input (one line on stderr naming the problem).  See
``bench/README.md``.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path
from typing import NoReturn

from bench._common import RESULTS

DEFAULT_OUT = RESULTS


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(2, f"python -m bench: error: {message}\n")


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="python -m bench", description="Benchmark suites of the tasking library.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sub.add_parser("list", help="list the suites")
    run = sub.add_parser("run", help="run a suite")
    run.add_argument("suite", help="suite name (python -m bench list)")
    run.add_argument("--quick", action="store_true", help="the minutes-long CI variant")
    run.add_argument("--repeats", type=int, default=None, help="runs of each case x solver")
    run.add_argument(
        "--workers",
        type=int,
        default=1,
        help="worker processes (default 1: timings need an idle core; 0: in this process)",
    )
    run.add_argument(
        "--dask", default=None, metavar="ADDRESS", help="tcp://host:8786, or 'local' for a LocalCluster"
    )
    run.add_argument("--time-limit", type=float, default=None, metavar="S", help="seconds per solve")
    run.add_argument("--baseline", default=None, metavar="NAME", help="solver label the ratios are against")
    run.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="DIR", help="output directory")
    run.add_argument(
        "--solvers",
        default=None,
        metavar="LABELS",
        help="comma-separated solver labels to keep (e.g. lns,pyvrp)",
    )
    run.add_argument(
        "--seeds",
        default=None,
        metavar="LIST",
        help="seeds of the random instances, e.g. 0-4 or 3,4 (suites of seeded random instances)",
    )
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


def _seed_list(text: str) -> list[int]:
    """``"0-4"`` or ``"3,4"`` as a list of ints (a malformed list is a SpecError naming --seeds)."""
    from bench.harness.specs import SpecError

    try:
        if "-" in text.strip("-") and "," not in text:
            lo, hi = (int(p) for p in text.split("-"))
            return list(range(lo, hi + 1))
        return [int(p) for p in text.split(",")]
    except ValueError:
        raise SpecError("seeds", f"expected e.g. 0-4 or 3,4, got {text!r}") from None


def _fail(message: str) -> int:
    print(f"python -m bench: error: {message}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark CLI; returns the exit code."""
    try:
        return _main(argv)
    except BrokenPipeError:  # stdout closed early (e.g. piped into head)
        sys.stderr.close()
        return 0


def _main(argv: list[str] | None) -> int:
    args = _parser().parse_args(argv)
    from bench.harness.specs import SpecError
    from bench.harness.suites import ALIASES, SUITES, get_suite

    if args.command == "list":
        for name, (build, text) in SUITES.items():
            full, quick = build(False), build(True)
            print(f"{name:13s} {text} [{len(full.jobs())} runs; --quick {len(quick.jobs())}]")
        for alias, target in ALIASES.items():
            print(f"{alias:13s} alias of {target}")
        return 0
    if args.workers < 0:
        return _fail(f"--workers: must be >= 0, got {args.workers}")
    if args.repeats is not None and args.repeats < 1:
        return _fail(f"--repeats: must be >= 1, got {args.repeats}")
    try:
        suite = get_suite(
            args.suite,
            args.quick,
            repeats=args.repeats,
            time_limit=args.time_limit,
            baseline=args.baseline,
            solvers=args.solvers.split(",") if args.solvers else None,
            seeds=_seed_list(args.seeds) if args.seeds is not None else None,
        )
    except SpecError as exc:
        return _fail(str(exc))
    from bench.harness.executor import make_executor
    from bench.harness.sweep import run_suite

    if args.dask and importlib.util.find_spec("distributed") is None:  # one line, not a traceback
        return _fail(
            f"--dask {args.dask}: needs dask.distributed, which is not installed: pip install 'tasking[dask]'"
        )
    try:
        executor = make_executor(args.workers, args.dask)
    except (OSError, ValueError, TimeoutError) as exc:
        return _fail(f"--dask {args.dask}: {exc}" if args.dask else str(exc))
    try:
        result = run_suite(suite, executor, args.out, progress=not args.no_progress)
    finally:
        executor.close()
    print(result.paths["md"].read_text(encoding="utf-8").split("## All runs")[0].rstrip())
    return 0


if __name__ == "__main__":
    sys.exit(main())
