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
  ``tasking.planning.solve(method=..., time_limit=...)`` for each of
  ``--methods``: the LNS (:func:`tasking.planning.lns.lns_plan`), the
  portfolio (LNS + PyVRP in a child process, which reads the shared form:
  one PyVRP profile per robot class) and ``auto``; each plan is checked by
  :func:`tasking.plan.validate`.  Target: generated and planned within 60 s,
  peak RSS under 4 GB.  The portfolio's PyVRP runs in a process started by
  the fork server, not a child of the measured process in ``getrusage``'s
  sense, so the peak RSS of the whole process tree (the measured process,
  the fork server and the peer, summed) is sampled from ``/proc`` every
  0.2 s as well.

Writes ``bench/results/scale_memory.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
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
seed, limit, method = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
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
plan = solve(inst, method=method, time_limit=limit, seed=seed)
t_plan = time.perf_counter() - t0
problems = validate(inst, plan)
print(json.dumps({
    "generate_s": t_gen, "rss_after_generate_mb": rss_gen, "costs_nbytes": inst.costs.nbytes,
    "types": inst.costs.types, "horizon": inst.horizon, "plan_s": t_plan, "method": plan.method,
    "objective": plan.objective, "scheduled": sum(len(r) for r in plan.routes.values()),
    "valid": not problems, "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    "message": plan.message[:160],
}))
"""


def _tree_rss_mb(root: int) -> tuple[float, float]:
    """Summed and largest VmRSS (MB) of ``root`` and all its descendants, read from ``/proc``."""
    parent: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text(encoding="utf-8")
            except OSError:
                continue
            parent[int(d.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    tree, frontier = {root}, [root]
    while frontier:
        kids = [p for p, pp in parent.items() if pp in frontier and p not in tree]
        tree.update(kids)
        frontier = kids
    sizes = []
    for pid in tree:
        try:
            for line in Path(f"/proc/{pid}/status").read_text(encoding="utf-8").splitlines():
                if line.startswith("VmRSS:"):
                    sizes.append(int(line.split()[1]) / 1024)
        except OSError:
            continue
    return sum(sizes), max(sizes, default=0.0)


def _child(code: str, *args: str) -> dict[str, Any]:
    """Run ``code`` in a fresh process; its JSON line, plus the process tree's sampled peak RSS."""
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    tree_peak = 0.0
    t0 = time.monotonic()
    while proc.poll() is None and time.monotonic() - t0 < 900:
        tree_peak = max(tree_peak, _tree_rss_mb(proc.pid)[0])
        time.sleep(0.2)
    out, err = proc.communicate(timeout=900)
    if proc.returncode:
        raise RuntimeError(f"measurement failed ({proc.returncode}): {err[-2000:]}")
    got: dict[str, Any] = json.loads(out.strip().splitlines()[-1])
    got["tree_peak_rss_mb"] = tree_peak
    return got


def _load() -> str:
    return Path("/proc/loadavg").read_text(encoding="utf-8").strip()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=40.0, help="LNS seconds for the 100 x 2000 plan")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--methods", nargs="+", default=["lns", "portfolio", "auto"])
    ap.add_argument("--out", type=Path, default=RESULTS / "scale_memory.md")
    args = ap.parse_args(argv)

    load_before = _load()
    with tempfile.TemporaryDirectory() as tmp:
        uni = _child(_CHILD_UNIFORM, os.path.join(tmp, "u.json"))
    load_mid = _load()
    runs = [
        (s, meth, _child(_CHILD_TWO_TYPES, str(s), str(args.time_limit), meth))
        for s in args.seeds
        for meth in args.methods
    ]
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
        f"## 100 robots of 2 types x 2000 tasks, --time-limit {args.time_limit:g}",
        "",
        "Target: generated and planned within 60 s, peak RSS under 4 GB.",
        "",
        *md_table(
            [
                "seed",
                "method",
                "ran",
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
                "tree peak RSS MB",
                "target",
            ],
            [
                [
                    s,
                    meth,
                    r["method"],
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
                    f"{r['tree_peak_rss_mb']:.0f}",
                    "PASS"
                    if r["valid"]
                    and r["generate_s"] + r["plan_s"] <= 60
                    and max(r["peak_rss_mb"], r["tree_peak_rss_mb"]) < 4096
                    else "FAIL",
                ]
                for s, meth, r in runs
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
