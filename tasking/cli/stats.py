"""``tasking stats``: the model size per horizon (Table 7.1/7.2 style).

::

    tasking stats INSTANCE.json [--horizons 1-9] [--formulation F] [--backend B] [--json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from formulations import FORMULATION_NAMES
from tasking.cli.common import EXIT_OK, load_instance_arg
from tasking.errors import InputError
from tasking.planning.backends import BACKENDS, BackendUnavailableError, SolveOptions
from tasking.planning.milp import Planner

__all__ = ["add_parser", "horizons", "run"]


def horizons(text: str) -> list[int]:
    """An argparse type: horizons like ``1-9`` or ``1,3,5``."""
    out: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part:
                a, b = (int(x) for x in part.split("-", 1))
                out.extend(range(a, b + 1))
            else:
                out.append(int(part))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected horizons like 1-9 or 1,3,5, got {text!r}") from None
    if not out or min(out) < 1:
        raise argparse.ArgumentTypeError(f"horizons must be integers >= 1, got {text!r}")
    return out


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``stats``."""
    st: argparse.ArgumentParser = subparsers.add_parser(
        "stats", help="model size per horizon (Table 7.1/7.2 style)"
    )
    st.add_argument("instance", type=Path)
    st.add_argument("--horizons", type=horizons, default=[1], metavar="RANGE", help="e.g. 1-9 or 1,3,5")
    st.add_argument("--formulation", default="thesis", choices=FORMULATION_NAMES)
    st.add_argument("--backend", default="highs", choices=sorted(BACKENDS))
    st.add_argument("--json", action="store_true")
    return st


def run(args: argparse.Namespace) -> int:
    """Execute ``tasking stats``; prints one row per horizon."""
    inst = load_instance_arg(args.instance)
    try:
        planner = Planner(args.formulation, args.backend)
    except BackendUnavailableError as exc:
        raise InputError(str(exc)) from None
    from tasking.planning.backends import get_backend

    backend = get_backend(args.backend)
    presolve = getattr(backend, "presolved_size", None)
    rows = []
    for p in args.horizons:
        model = planner.build(inst, p)
        pr = presolve(model, SolveOptions()) if presolve else (None, None, None)
        rows.append(
            {
                "horizon": p,
                "rows": model.num_rows,
                "cols": model.num_cols,
                "nnz": model.nnz,
                "presolved_rows": pr[0],
                "presolved_cols": pr[1],
                "presolved_nnz": pr[2],
            }
        )
    if args.json:
        print(json.dumps(rows))
    else:
        print(f"{args.formulation} formulation, instance {inst.name} ({inst.n} robots, {inst.m} tasks)")
        head = (
            "horizon",
            "rows",
            "cols",
            "nnz",
            "presolved_rows",
            "presolved_cols",
            "presolved_nnz",
        )
        print("  ".join(f"{h:>14}" for h in head))
        for r in rows:
            print("  ".join(f"{r[h] if r[h] is not None else '-':>14}" for h in head))
    return EXIT_OK
