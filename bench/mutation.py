"""Mutation testing of core modules with mutmut 3, in a scratch copy of the tree (issue 19).

``python -m bench.mutation [--modules PATH ...] [--tests PATH ...] [--workdir DIR] [--max-children N]``

copies ``tasking/``, ``formulations/``, ``tests/``, ``instances/``, ``README.md``, ``.ci/`` and
``pyproject.toml`` into ``--workdir`` (default ``/tmp/tasking-mutation``, emptied first; the
working tree is never touched), writes mutmut's ``setup.cfg`` there, runs ``mutmut run`` on the
selected modules with only the selected (fast) test files, and prints the command, the wall time,
the counts per outcome and every surviving mutant with its diff (Markdown, for
``bench/results/mutation.md``).  It is a maintained report, not a CI gate: the exit code is 0
whenever mutmut ran.

The defaults are the modules that are stable now (``tasking/events/policies.py``,
``tasking/events/operators.py``) and the test files that exercise them.
"""

from __future__ import annotations

import argparse
import ast
import difflib
import os
import platform
import re
import shutil
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COPY = ("tasking", "formulations", "tests", "instances", "README.md", ".ci", "pyproject.toml")
MODULES = ("tasking/events/policies.py", "tasking/events/operators.py")
TESTS = (
    "tests/test_events_policies.py",
    "tests/test_guard_policies.py",
    "tests/test_events_config.py",
    "tests/test_queries_conflicts.py",
    "tests/test_events_cli.py",
    "tests/test_events_operators.py",
    "tests/test_guard_operators.py",
    "tests/test_events_demos.py",
)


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


def _copy_tree(work: Path) -> None:
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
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
        "[mutmut]\nsource_paths = tasking\n"
        + block("only_mutate", modules)
        + block("pytest_add_cli_args_test_selection", tests)
        + block("also_copy", ["formulations", "instances", "README.md", ".ci"])
    )


def main(argv: list[str] | None = None) -> int:
    """Run mutmut and print the Markdown report; returns the exit code."""
    ap = argparse.ArgumentParser(prog="python -m bench.mutation", description=__doc__.splitlines()[0])
    ap.add_argument("--modules", nargs="+", default=list(MODULES), metavar="PATH")
    ap.add_argument("--tests", nargs="+", default=list(TESTS), metavar="PATH")
    ap.add_argument("--workdir", type=Path, default=Path("/tmp/tasking-mutation"))
    ap.add_argument("--max-children", type=int, default=1, help="parallel mutant runs (default 1)")
    args = ap.parse_args(argv)
    missing = [p for p in (*args.modules, *args.tests) if not (ROOT / p).is_file()]
    if missing:
        print(f"python -m bench.mutation: error: not a file: {missing[0]}", file=sys.stderr)
        return 2
    mutmut = shutil.which("mutmut")
    if mutmut is None:
        print(
            "python -m bench.mutation: error: mutmut is not installed (pip install 'tasking[dev]')",
            file=sys.stderr,
        )
        return 2
    work = args.workdir.resolve()
    _copy_tree(work)
    (work / "setup.cfg").write_text(_config(args.modules, args.tests), encoding="utf-8")
    load_before = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else []
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    t0 = time.perf_counter()
    run = subprocess.run(
        [mutmut, "run", "--max-children", str(args.max_children)],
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
    rows = [m.groups() for m in re.finditer(r"^\s*(\S+): (.+?)\s*$", res.stdout, flags=re.M)]
    counts = Counter(status for _, status in rows)
    print("# mutmut run\n")
    print(f"- command: `python -m bench.mutation {' '.join(argv or sys.argv[1:])}`".rstrip() + "")
    print(f"- modules: {', '.join(args.modules)}")
    print(f"- tests: {', '.join(args.tests)}")
    print(
        f"- machine: {platform.machine()}, {os.cpu_count()} cores; "
        f"load before {load_before}, after {load_after}"
    )
    print(f"- wall time: {wall:.0f} s, max children {args.max_children}")
    print(f"- mutants: {len(rows)}; " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    survivors = [name for name, status in rows if status == "survived"]
    print("\n## Survivors by function\n")
    per_func = Counter(n.rpartition("__mutmut_")[0] for n in survivors)
    for func, k in sorted(per_func.items()):
        print(f"- `{func}`: {k}")
    print("\n## Survivors\n")
    diffs: dict[str, str] = {}
    for module in args.modules:
        prefix = module.removesuffix(".py").replace("/", ".") + "."
        diffs.update({prefix + k: v for k, v in _diffs(work, module).items()})
    for name in survivors:
        print(f"- `{name}`\n\n  ```diff\n  " + diffs.get(name, "?").replace("\n", "\n  ") + "\n  ```")
    return 0


if __name__ == "__main__":
    sys.exit(main())
