"""Mutation testing of core modules with mutmut 3, in a scratch copy of the tree (issue 19).

``python -m bench.mutation [PRESET ...] [--modules PATH ...] [--tests PATH ...] [--workdir DIR]
[--rev COMMIT] [--only PATTERN ...] [--max-children N]``

copies ``tasking/``, ``formulations/``, ``tests/``, ``instances/``, ``docs/``, ``bench/``,
``README.md``, ``.ci/`` and ``pyproject.toml`` (``COPY``: everything at the top level that a test
reads) into ``--workdir`` (default ``/tmp/tasking-mutation``, emptied first; the
working tree is never touched; ``--rev COMMIT`` copies that commit instead, which keeps other
sessions' unfinished edits in the shared tree out; a commit git does not know is refused with one
line on stderr and exit code 2), writes mutmut's ``setup.cfg`` there, runs
``mutmut run`` on the selected modules with only the selected (fast) test files, and prints the
command, the wall time, the counts per outcome and every mutant not killed with its diff (Markdown, for
``bench/results/mutation.md``).  It is a maintained report, not a CI gate: the exit code is 0
whenever mutmut ran.

mutmut runs with ``HYPOTHESIS_PROFILE=mutation`` (the profile of ``tests/conftest.py``: at most 25
examples, also where a test sets its own number, derandomized, no database, no deadline and no shrinking),
so a killed mutant costs its first failing example rather than a shrunk one (30-137 s each before).
``--only PATTERN ...`` passes mutant-name patterns to ``mutmut run`` (``fnmatch``, e.g.
``'tasking.allocation.modifiers.x__scaled__mutmut_*'``): only those mutants are run, the others are
reported as not checked.

A preset names one module (or two) and the fast test files that exercise it (``PRESETS``:
``events``, ``plan``, ``requirements``, ``exact``, ``command_log``, ``costs``); several presets run one
after the other, each in its own scratch copy and with its own report, so one command covers all of
them: ``python -m bench.mutation plan requirements exact command_log costs``.  ``--modules`` and
``--tests`` replace the presets' choice (one run).  The default is ``events``.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import io
import os
import platform
import re
import shutil
import subprocess
import sys
import tarfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# every top-level path a test reads: instances/ (the instance files), docs/ (test_docs*, the tutorials),
# bench/ (test_bench_harness, test_errors, test_cli_shims), README.md, .ci/, pyproject.toml
COPY = (
    "tasking",
    "formulations",
    "tests",
    "instances",
    "docs",
    "bench",
    "README.md",
    ".ci",
    "pyproject.toml",
)
MODULES = ("tasking/events/policies.py", "tasking/events/operators.py")
TESTS: tuple[str, ...] = (
    "tests/test_events_policies.py",
    "tests/test_guard_policies.py",
    "tests/test_events_config.py",
    "tests/test_queries_conflicts.py",
    "tests/test_events_cli.py",
    "tests/test_events_operators.py",
    "tests/test_guard_operators.py",
    "tests/test_events_demos.py",
)

# name -> (modules, test files).  The test files are the fast ones that call into the module; the
# slow exhaustive files (test_exact_vs_brute_force.py, 280 s; test_constraints.py, 135 s) are left out
# so that a module's run stays within about 15 minutes on the shared 2-core machine.
PRESETS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "events": (MODULES, TESTS),
    "plan": (
        ("tasking/plan.py",),
        ("tests/test_validator.py", "tests/test_guard_plan.py", "tests/test_thesis_formulation.py"),
    ),
    "requirements": (
        ("formulations/requirements.py",),
        (
            "tests/test_guard_commands.py",
            "tests/test_guard_formulations.py",
            "tests/test_guard_requirements.py",  # GroupReq.milp, LinearReq, Term (were no-test)
            "tests/test_guard_exact.py",  # symmetric(): identical robots with an assignment
            "tests/test_thesis_formulation.py",
            "tests/test_guard_requirements_mut.py",  # hooks, dominant_tasks, row names, circuit grid
        ),
    ),
    "exact": (
        ("formulations/exact.py",),
        (
            "tests/test_thesis_formulation.py",
            "tests/test_guard_formulations.py",
            "tests/test_guard_commands.py",
            "tests/test_guard_requirements.py",
            "tests/test_guard_exact.py",  # timed instances (estimates, waits, X4), encode
            "tests/test_guard_exact_mut.py",  # model structure, (E1)-(E4) binding, fix_columns, extend
        ),
    ),
    "command_log": (
        ("tasking/commands/recency.py",),  # tasking/command_log.py before 42ea3a5
        (
            "tests/test_command_log.py",
            "tests/test_pipeline_fast.py",
            "tests/test_costs.py",
            "tests/test_guard_commands.py",
            "tests/test_guard_pipeline.py",
            "tests/test_guard_recency.py",  # mission edits, breach messages, append, soft group/exclude
        ),
    ),
    "costs": (
        ("tasking/allocation/modifiers.py",),  # tasking/costs.py before 42ea3a5
        (
            "tests/test_costs.py",
            "tests/test_pipeline_fast.py",
            "tests/test_guard_commands.py",
            "tests/test_guard_pipeline.py",
            "tests/test_scaled_corrections.py",  # the per-type corrections of _scaled, _kuhn (issue 15)
        ),
    ),
}


def _diffs(work: Path, module: str) -> dict[str, str]:
    """Mutant name (without the module prefix) -> its changed lines, from mutmut's trampolined copy."""
    tree = ast.parse((work / "mutants" / module).read_text(encoding="utf-8"))
    lines = (work / "mutants" / module).read_text(encoding="utf-8").splitlines()
    funcs = {
        n.name: lines[n.lineno : n.end_lineno]  # the body, without the renamed def line
        for n in ast.walk(tree)
        if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef) and "__mutmut_" in n.name
    }
    out = {}
    for name, body in funcs.items():
        base, _, tag = name.rpartition("__mutmut_")
        if tag == "orig" or f"{base}__mutmut_orig" not in funcs:
            continue
        orig = funcs[f"{base}__mutmut_orig"]
        changed = [
            line
            for line in difflib.unified_diff(orig, body, lineterm="", n=0)
            if line[:1] in "+-" and line[:3] not in ("+++", "---")
        ]
        out[name] = "\n".join(line[:1] + " " + line[1:].strip() for line in changed)
    return out


def _copy_tree(work: Path, rev: str | None) -> None:
    """Copy ``COPY`` from the working tree, or from commit ``rev`` (``git archive``) into ``work``."""
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    if rev is not None:
        # a commit, not the shared working tree: other sessions' half-done edits stay out
        names = [n for n in COPY if (ROOT / n).exists()]
        archive = subprocess.run(
            ["git", "-C", str(ROOT), "archive", "--format=tar", rev, "--", *names],
            capture_output=True,
            check=True,
        )
        with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
            tar.extractall(work, filter="data")
        return
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in COPY:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, work / name, ignore=ignore)
        elif src.exists():
            shutil.copy2(src, work / name)


def _config(modules: list[str], tests: list[str]) -> str:
    def block(key: str, values: list[str]) -> str:
        return f"{key} =\n" + "".join(f"    {v}\n" for v in values)

    return (
        "[mutmut]\n"
        + block("source_paths", ["tasking", "formulations"])
        + block("only_mutate", modules)
        + block("pytest_add_cli_args_test_selection", tests)
        + block("also_copy", [n for n in COPY if n not in ("tasking", "formulations", "tests")])
    )


def _run(
    modules: list[str],
    tests: list[str],
    work: Path,
    max_children: int,
    label: str,
    rev: str | None,
    only: list[str] | None = None,
) -> int:
    """One mutmut run over ``modules`` with ``tests`` in ``work``; prints its Markdown report."""
    mutmut = shutil.which("mutmut")
    assert mutmut is not None  # checked by main
    _copy_tree(work, rev)
    (work / "setup.cfg").write_text(_config(modules, tests), encoding="utf-8")
    load_before = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else []
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["HYPOTHESIS_PROFILE"] = "mutation"  # tests/conftest.py: few examples, no shrinking
    t0 = time.perf_counter()
    run = subprocess.run(
        [mutmut, "run", "--max-children", str(max_children), *(only or [])],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    load_after = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else []
    if run.returncode != 0:
        print(run.stdout[-2000:], run.stderr[-2000:], sep="\n", file=sys.stderr)
        print(f"python -m bench.mutation: error: mutmut run exited {run.returncode}", file=sys.stderr)
        return 1
    res = subprocess.run(
        [mutmut, "results", "--all", "true"], cwd=work, env=env, capture_output=True, text=True
    )
    rows = [(m[1], m[2]) for m in re.finditer(r"^\s*(\S+): (.+?)\s*$", res.stdout, flags=re.M)]
    counts = Counter(status for _, status in rows)
    print(f"# mutmut run: {label}\n")
    print(f"- modules: {', '.join(modules)}")
    print(f"- tests: {', '.join(tests)}")
    print(
        f"- machine: {platform.machine()}, {os.cpu_count()} cores; "
        f"load before {load_before}, after {load_after}"
    )
    print(f"- wall time: {wall:.0f} s, max children {max_children}")
    print(f"- mutants: {len(rows)}; " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    survivors = [name for name, status in rows if status not in ("killed", "timeout")]
    print("\n## Not killed, by function\n")
    per_func = Counter(n.rpartition("__mutmut_")[0] for n in survivors)
    for func, k in sorted(per_func.items()):
        print(f"- `{func}`: {k}")
    print("\n## Not killed (status, diff)\n")
    diffs: dict[str, str] = {}
    for module in modules:
        prefix = module.removesuffix(".py").replace("/", ".") + "."
        diffs.update({prefix + k: v for k, v in _diffs(work, module).items()})
    status = dict(rows)
    for name in survivors:
        print(
            f"- `{name}` ({status[name]})\n\n  ```diff\n  "
            + diffs.get(name, "?").replace("\n", "\n  ")
            + "\n  ```"
        )
    print(flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run mutmut once per preset (or once on ``--modules``) and print the reports; returns the exit code."""
    ap = argparse.ArgumentParser(prog="python -m bench.mutation", description=__doc__.splitlines()[0])
    ap.add_argument(
        "presets",
        nargs="*",
        default=["events"],
        metavar="PRESET",
        help=f"one or more of {', '.join(PRESETS)} (default events)",
    )
    ap.add_argument(
        "--modules", nargs="+", metavar="PATH", help="modules to mutate (one run; replaces presets)"
    )
    ap.add_argument(
        "--tests", nargs="+", metavar="PATH", help="test files (with --modules, or for every preset)"
    )
    ap.add_argument("--workdir", type=Path, default=Path("/tmp/tasking-mutation"))
    ap.add_argument(
        "--rev",
        default=None,
        metavar="COMMIT",
        help="copy this commit (git archive) instead of the working tree, e.g. HEAD",
    )
    ap.add_argument(
        "--only",
        nargs="+",
        metavar="PATTERN",
        help="run only the mutants whose names match (fnmatch), e.g. 'tasking.plan.x_evaluate__mutmut_*'",
    )
    ap.add_argument("--max-children", type=int, default=1, help="parallel mutant runs (default 1)")
    args = ap.parse_args(argv)
    unknown = [n for n in args.presets if n not in PRESETS]
    if unknown:
        ap.error(f"unknown preset {unknown[0]!r} (one of {', '.join(PRESETS)})")
    if args.modules:
        runs = [(" ".join(args.modules), list(args.modules), list(args.tests or TESTS))]
    else:
        runs = [(n, list(PRESETS[n][0]), list(args.tests or PRESETS[n][1])) for n in args.presets]
    missing = [p for _, mods, tests in runs for p in (*mods, *tests) if not (ROOT / p).is_file()]
    if missing:
        print(f"python -m bench.mutation: error: not a file: {missing[0]}", file=sys.stderr)
        return 2
    if args.rev is not None:
        known = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--verify", "--quiet", f"{args.rev}^{{commit}}"],
            capture_output=True,
            text=True,
        )
        if known.returncode != 0:
            print(f"python -m bench.mutation: error: not a commit: {args.rev}", file=sys.stderr)
            return 2
    if shutil.which("mutmut") is None:
        print(
            "python -m bench.mutation: error: mutmut is not installed (pip install 'tasking[dev]')",
            file=sys.stderr,
        )
        return 2
    print(f"- command: `python -m bench.mutation {' '.join(sys.argv[1:] if argv is None else argv)}`\n")
    rc = 0
    for label, mods, tests in runs:
        work = args.workdir.resolve() if len(runs) == 1 else args.workdir.resolve() / label
        rc = max(rc, _run(mods, tests, work, args.max_children, label, args.rev, args.only))
    return rc


if __name__ == "__main__":
    sys.exit(main())
