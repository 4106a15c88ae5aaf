"""Memory and scale of the shared cost form (issue 15): peak RSS next to time.

Run from the repository root::

    python -m bench.scale_memory                  # both parts
    python -m bench.scale_memory --time-limit 40  # LNS budget of the 100 x 2000 plan

Each measurement runs in its own Python process, so its peak RSS
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``) is its own:

- ``uniform-50x1000``: ``tasking.families.generate("uniform", 50, 1000, 1)``,
  its cost arrays' ``nbytes``, then ``save_instance`` (file size, time) and
  ``load_instance`` of that file;
- ``two-types-100x2000``: 100 robots of 2 types (``uav`` speed 2, ``ugv``
  speed 1, alternating) on the 2000 uniform tasks of
  ``generate("uniform", 100, 2000, seed)``, costs from the locations (one
  (m, m) matrix per speed); generated, then planned with
  ``tasking.planning.solve(method="lns", time_limit=...)`` (the LNS,
  :func:`tasking.local_search.anytime_plan`) and the plan checked by
  :func:`tasking.plan.validate`.  Target: generated and planned within 60 s,
  peak RSS under 4 GB.

Writes ``bench/results/scale_memory.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from bench._common import RESULTS, header, md_table

_CHILD_UNIFORM = r"""
import json, os, resource, sys, time
from tasking.families import generate
from tasking.io import load_instance, save_instance
t0 = time.perf_counter()
inst = generate("uniform", 50, 1000, 1)
t_gen = time.perf_counter() - t0
rss_gen = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
path = sys.argv[1]
t0 = time.perf_counter()
save_instance(inst, path)
t_save = time.perf_counter() - t0
t0 = time.perf_counter()
back = load_instance(path)
t_load = time.perf_counter() - t0
print(json.dumps({
    "generate_s": t_gen, "rss_after_generate_mb": rss_gen,
    "costs_nbytes": inst.costs.nbytes, "times_shared": inst.times is inst.costs,
    "types": inst.costs.types, "save_s": t_save, "file_mb": os.path.getsize(path) / 2**20,
    "load_s": t_load, "round_trip_equal": back == inst,
    "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
}))
"""

_CHILD_TWO_TYPES = r"""
import json, resource, sys, time
from dataclasses import replace
from tasking.families import generate
from tasking.instance import Instance
from tasking.plan import validate
from tasking.planning import solve
seed, limit = int(sys.argv[1]), float(sys.argv[2])
t0 = time.perf_counter()
base = generate("uniform", 100, 2000, seed)
robots = tuple(
    replace(r, type="uav" if k % 2 == 0 else "ugv", speed=2.0 if k % 2 == 0 else 1.0)
    for k, r in enumerate(base.robots)
)
inst = Instance(robots, base.tasks, horizon=base.horizon, name=f"two-types-100x2000-s{seed}")
t_gen = time.perf_counter() - t0
rss_gen = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
t0 = time.perf_counter()
plan = solve(inst, method="lns", time_limit=limit, seed=seed)
t_plan = time.perf_counter() - t0
problems = validate(inst, plan)
print(json.dumps({
    "generate_s": t_gen, "rss_after_generate_mb": rss_gen, "costs_nbytes": inst.costs.nbytes,
    "types": inst.costs.types, "horizon": inst.horizon, "plan_s": t_plan, "method": plan.method,
    "objective": plan.objective, "scheduled": sum(len(r) for r in plan.routes.values()),
    "valid": not problems, "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
}))
"""


def _child(code: str, *args: str) -> dict[str, Any]:
    out = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, check=True, timeout=900
    )
    got: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return got


def _load() -> str:
    return Path("/proc/loadavg").read_text(encoding="utf-8").strip()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=40.0, help="LNS seconds for the 100 x 2000 plan")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--out", type=Path, default=RESULTS / "scale_memory.md")
    args = ap.parse_args(argv)

    load_before = _load()
    with tempfile.TemporaryDirectory() as tmp:
        uni = _child(_CHILD_UNIFORM, os.path.join(tmp, "u.json"))
    load_mid = _load()
    runs = [(s, _child(_CHILD_TWO_TYPES, str(s), str(args.time_limit))) for s in args.seeds]
    load_after = _load()

    lines = header(
        "Memory and scale of the shared cost form (issue 15)",
        "bench.scale_memory",
        [f"Load (/proc/loadavg): before {load_before}; between parts {load_mid}; after {load_after}"],
    )
    lines += [
        '## uniform 50 x 1000 (`generate("uniform", 50, 1000, 1)`)',
        "",
        "Before (issue 15, dense per-robot (m+1) x m matrices): 6.8 GB held, a 1.2 GB JSON file.",
        "",
        *md_table(
            [
                "generate s",
                "cost arrays MB",
                "classes",
                "peak RSS MB",
                "save s",
                "file MB",
                "load s",
                "equal",
            ],
            [
                [
                    f"{uni['generate_s']:.2f}",
                    f"{uni['costs_nbytes'] / 2**20:.1f}",
                    uni["types"],
                    f"{uni['peak_rss_mb']:.0f}",
                    f"{uni['save_s']:.2f}",
                    f"{uni['file_mb']:.1f}",
                    f"{uni['load_s']:.2f}",
                    uni["round_trip_equal"],
                ]
            ],
        ),
        "",
        f"## 100 robots of 2 types x 2000 tasks, LNS with --time-limit {args.time_limit:g}",
        "",
        "Target: generated and planned within 60 s, peak RSS under 4 GB.",
        "",
        *md_table(
            [
                "seed",
                "generate s",
                "cost arrays MB",
                "classes",
                "p",
                "plan s",
                "total s",
                "scheduled",
                "objective",
                "valid",
                "peak RSS MB",
                "target",
            ],
            [
                [
                    s,
                    f"{r['generate_s']:.2f}",
                    f"{r['costs_nbytes'] / 2**20:.1f}",
                    r["types"],
                    r["horizon"],
                    f"{r['plan_s']:.1f}",
                    f"{r['generate_s'] + r['plan_s']:.1f}",
                    r["scheduled"],
                    f"{r['objective']:.1f}",
                    r["valid"],
                    f"{r['peak_rss_mb']:.0f}",
                    "PASS"
                    if r["valid"] and r["generate_s"] + r["plan_s"] <= 60 and r["peak_rss_mb"] < 4096
                    else "FAIL",
                ]
                for s, r in runs
            ],
        ),
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines), encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
