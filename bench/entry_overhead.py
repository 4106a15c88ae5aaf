"""What ``method="auto"`` costs over calling its chosen method directly, in one warm process.

Run from the repository root::

    python -m bench.entry_overhead            # 5 alternating repeats
    python -m bench.entry_overhead --repeats 9

``bench.solve_entry speed`` runs every solve in a fresh process, so its
ratios include each process's first CP-SAT call and the machine's load at
that moment (single runs).  Here, after one warm-up solve of every case, the
same process alternates ``solve(method="auto")`` and ``solve(method=<the
method auto chose>)`` and reports the medians and their ratio (the 1.2x
target of issue 15), plus the time of the choice itself (``prepare`` +
``features`` + ``choose``).  Cases: two rooms at p = 9 and random 3 x 25 of
each family (seed 0), 60 s limit.

Writes ``bench/results/entry_overhead.md``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from bench._common import RESULTS, header, md_table
from tasking.commands.application import prepare
from tasking.families import generate
from tasking.instance import Instance
from tasking.io import load_instance
from tasking.planning import choose, features, solve

ROOT = Path(__file__).resolve().parents[1]
LIMIT = 60.0


def _cases() -> list[tuple[str, Instance, int | None]]:
    cases: list[tuple[str, Instance, int | None]] = [
        ("two_rooms-p9", load_instance(ROOT / "instances" / "two_rooms.json"), 9)
    ]
    for fam in ("uniform", "clustered", "heterogeneous", "time_windows"):
        cases.append((f"{fam}-3x25-s0", generate(fam, 3, 25, 0), None))
    return cases


def _timed(inst: Instance, horizon: int | None, method: str) -> tuple[float, str, str]:
    t0 = time.perf_counter()
    plan = solve(inst, horizon, method=method, time_limit=LIMIT, seed=0)
    return time.perf_counter() - t0, plan.method or "", plan.status.value


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="alternating repeats per case (default 5)")
    args = ap.parse_args()
    rows = []
    for name, inst, horizon in _cases():
        t0 = time.perf_counter()
        chosen = choose(features(prepare(inst))).method
        t_choice = time.perf_counter() - t0
        _timed(inst, horizon, chosen)  # warm-up: first solver call, caches
        auto, direct, statuses = [], [], set()
        for _ in range(args.repeats):
            wa, ran, sa = _timed(inst, horizon, "auto")
            wd, _, sd = _timed(inst, horizon, chosen)
            auto.append(wa)
            direct.append(wd)
            statuses |= {sa, sd}
        ma, md = statistics.median(auto), statistics.median(direct)
        rows.append(
            [
                name,
                chosen,
                ran,
                "/".join(sorted(statuses)),
                f"{t_choice * 1e3:.1f}",
                f"{ma:.3f}",
                f"{md:.3f}",
                f"{ma / md:.3f}",
                "PASS" if ma <= 1.2 * md else "FAIL",
            ]
        )
    with open("/proc/loadavg") as fh:
        load = fh.read().strip()
    lines = header(
        '`solve(method="auto")` against its chosen method, one warm process',
        "bench.entry_overhead",
        [
            f"Repeats: {args.repeats} alternating (median), after one warm-up solve; limit {LIMIT:.0f} s",
            f"Load average after the runs: {load}",
        ],
    )
    lines += md_table(
        ["case", "chosen", "auto ran", "status", "choice ms", "auto s", "direct s", "ratio", "1.2x"], rows
    )
    out = RESULTS / "entry_overhead.md"
    out.write_text("\n".join(lines) + "\n")
    print(out)


if __name__ == "__main__":
    main()
