"""The one entry point against every method, side by side in one run (issue 15 targets).

::

    python -m bench.solve_entry speed  [--time-limit 60] [--out bench/results]
    python -m bench.solve_entry medium [--time-limit 60] [--seeds 0-4]
    python -m bench.solve_entry large  [--time-limit 10] [--seeds 0-4]

- ``speed``: default ``solve`` (``auto``) against exact/HiGHS, circuit/CP-SAT and
  colgen on two rooms p = 9 and random 3 x 25 of each family (seed 0); target:
  auto within 1.2x of the fastest method's wall time.
- ``medium``: ``solve`` on random 5 x 50 of every family; target: proven within
  the limit on 4 of 5 seeds per family, else its bound and gap are reported.
- ``large``: ``solve`` and PyVRP with the same limit on 10 x 100 and 20 x 200;
  target: median cost-to-collect ratio PyVRP / solve >= 1 (cost to collect =
  objective + total revenue, >= 0, lower is better).

Every run is a fresh spawned child process (imports warmed before the clock
starts); the child reports its wall time and peak RSS
(``resource.getrusage``, itself and its children, e.g. the portfolio's PyVRP
process).  Rows are appended to ``solve_entry_<part>.csv`` as they finish and
the Markdown report is rewritten after each, so an interrupted run keeps
what it measured.
"""

from __future__ import annotations

import argparse
import csv
import math
import multiprocessing as mp
import platform
import statistics
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
FAMILIES = ("uniform", "clustered", "heterogeneous", "time_windows")
WARM = (
    "highspy",
    "ortools.sat.python.cp_model",
    "pyvrp",
    "scipy.optimize",
    "tasking.planning",
    "tasking.planning.colgen",
)


def _child(conn: Any, case: tuple[Any, ...], method: str, limit: float, seed: int) -> None:
    import contextlib
    import importlib
    import resource

    for mod in WARM:
        with contextlib.suppress(ImportError):
            importlib.import_module(mod)
    from tasking.families import generate
    from tasking.io import load_instance
    from tasking.plan import evaluate
    from tasking.planning import solve

    kind, a, b, c = case
    inst = load_instance(ROOT / a) if kind == "file" else generate(a, b, c, seed)
    horizon = 9 if kind == "file" else None
    t0 = time.perf_counter()
    try:
        plan = solve(inst, horizon, method=method, time_limit=limit, seed=0)
        wall = time.perf_counter() - t0
        ev = evaluate(inst, plan.routes, plan.horizon)
        ok = plan.status.has_plan and not ev.violations
        out = dict(
            status=plan.status.value,
            valid=ok,
            objective=plan.objective,
            bound=plan.bound,
            gap=plan.gap,
            method=plan.method,
            revenue_total=float(sum(t.revenue for t in inst.tasks)),
            error="",
        )
    except Exception as exc:  # reported as a row
        wall = time.perf_counter() - t0
        out = dict(
            status="error",
            valid=False,
            objective=math.nan,
            bound=math.nan,
            gap=math.nan,
            method=method,
            revenue_total=math.nan,
            error=f"{type(exc).__name__}: {exc}",
        )
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    out.update(wall=wall, rss_mb=max(own, kids))
    conn.send(out)


def run_one(case: tuple[Any, ...], method: str, limit: float, seed: int) -> dict[str, Any]:
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(child, case, method, limit, seed))
    proc.start()
    child.close()
    got: dict[str, Any] = {"status": "error", "error": "no answer", "wall": math.nan, "rss_mb": math.nan}
    if parent.poll(3 * limit + 120):
        got = parent.recv()
    proc.join(10)
    if proc.is_alive():
        proc.terminate()
    return got


def _label(case: tuple[Any, ...], seed: int) -> str:
    kind, a, b, c = case
    return "two_rooms-p9" if kind == "file" else f"{a}-{b}x{c}-s{seed}"


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "-" if not math.isfinite(v) else f"{v:.6g}"
    return str(v)


def _load() -> str:
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def _header(part: str, cmd: str, load0: str) -> list[str]:
    import highspy  # noqa: F401  (versions below)

    return [
        f"# Benchmark: the planning entry point (`{part}`)",
        "",
        f"- Command: `{cmd}` (from the repository root)",
        f"- Date: {time.strftime('%Y-%m-%d %H:%M:%S UTC', time.gmtime())}",
        f"- Machine: nproc = 2 (shared with other sessions), Python {platform.python_version()}",
        f"- Load average before (1/5/15 min): {load0}; at writing: {_load()}",
        "- Each run a fresh spawned process; wall = seconds around `solve` (imports warmed);"
        " peak RSS = max of the child's and its children's `ru_maxrss`.",
        "",
    ]


def write_report(part: str, rows: list[dict[str, Any]], out: Path, cmd: str, load0: str, done: bool) -> None:
    lines = _header(part, cmd, load0)
    if not done:
        lines += ["**PARTIAL: the run had not finished when this report was written.**", ""]
    cols = ["case", "method", "chosen", "status", "valid", "objective", "bound", "gap", "wall", "rss_mb"]
    lines += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(c, "")) for c in cols) + " |")
    lines += ["", "## Targets", ""]
    lines += _targets(part, rows)
    (out / f"solve_entry_{part}.md").write_text("\n".join(lines) + "\n")


def _targets(part: str, rows: list[dict[str, Any]]) -> list[str]:
    out: list[str] = []
    cases = list(dict.fromkeys(r["case"] for r in rows))
    if part.startswith("speed"):
        for case in cases:
            rs = {r["method"]: r for r in rows if r["case"] == case}
            auto = rs.get("auto")
            proven = [r for m, r in rs.items() if m != "auto" and r["status"] == "optimal"]
            if auto is None or not proven:
                continue
            best = min(proven, key=lambda r: r["wall"])
            ratio = auto["wall"] / best["wall"] if auto["status"] == "optimal" else math.inf
            verdict = "PASS" if ratio <= 1.2 else "FAIL"
            out.append(
                f"- **{verdict}** {case}: auto ({auto['chosen']}, {auto['status']}) {auto['wall']:.3g} s; "
                f"fastest proof {best['method']} {best['wall']:.3g} s; ratio {ratio:.3g}"
            )
    elif part.startswith("medium"):
        for fam in FAMILIES:
            fam_rows = [r for r in rows if r["case"].startswith(fam + "-")]
            if not fam_rows:
                continue
            n_proven = sum(r["status"] == "optimal" for r in fam_rows)
            gaps = ", ".join(_fmt(r["gap"]) for r in fam_rows)
            # the target: proven on 4 of 5 seeds, or else a valid plan with its bound and gap on every seed
            reported = all(
                r["valid"] is True and isinstance(r["gap"], float) and math.isfinite(r["gap"])
                for r in fam_rows
            )
            if n_proven >= 4:
                verdict = "PASS"
            elif len(fam_rows) < 5:
                verdict = f"INCOMPLETE ({len(fam_rows)} of 5 seeds)"
            elif reported:
                verdict = "PASS (bound and gap reported)"
            else:
                verdict = "FAIL (a seed without bound or gap)"
            out.append(f"- **{verdict}** {fam} 5 x 50: proven {n_proven}/{len(fam_rows)}; gaps {gaps}")
    else:
        for size in sorted({r["case"].split("-")[1] for r in rows}):
            for fam in FAMILIES:
                ratios = []
                for case in cases:
                    if not case.startswith(f"{fam}-{size}-"):
                        continue
                    rs = {r["method"]: r for r in rows if r["case"] == case}
                    a, p = rs.get("auto"), rs.get("pyvrp")
                    if a and p and a["valid"] and p["valid"]:
                        R = a["revenue_total"]
                        ratios.append((p["objective"] + R) / max(1e-9, a["objective"] + R))
                    elif a and a["valid"] and p:
                        ratios.append(math.inf)
                if ratios:
                    med = statistics.median(ratios)
                    verdict = "PASS" if med >= 1.0 else "FAIL"
                    out.append(
                        f"- **{verdict}** {fam} {size}: median cost-to-collect ratio pyvrp / solve "
                        f"= {med:.4f} "
                        f"over {len(ratios)} seeds ({', '.join(f'{x:.4f}' for x in ratios)})"
                    )
    return out or ["- (no complete case yet)"]


def main() -> None:
    ap = argparse.ArgumentParser(prog="python -m bench.solve_entry")
    ap.add_argument("part", choices=("speed", "medium", "large"))
    ap.add_argument("--time-limit", type=float, default=None)
    ap.add_argument("--seeds", default="0-4")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    ap.add_argument("--families", default=",".join(FAMILIES), help="medium: comma-separated families")
    ap.add_argument("--method", default="auto", help="medium: the method solve is called with")
    ap.add_argument("--tag", default="", help="suffix of the result files (solve_entry_<part><tag>)")
    args = ap.parse_args()
    lo, _, hi = args.seeds.partition("-")
    seeds = list(range(int(lo), int(hi or lo) + 1))
    load0 = " ".join(Path("/proc/loadavg").read_text().split()[:3])
    cmd = f"python -m bench.solve_entry {args.part} --time-limit {args.time_limit} --seeds {args.seeds}"
    if args.part == "medium":
        cmd += f" --families {args.families} --method {args.method}"
    if args.tag:
        cmd += f" --tag {args.tag}"
    part = args.part + args.tag
    jobs: list[tuple[tuple[Any, ...], int, str, float]] = []
    if args.part == "speed":
        limit = args.time_limit or 60.0
        cases = [(("file", "instances/two_rooms.json", 0, 0), 0)]
        cases += [(("family", f, 3, 25), 0) for f in FAMILIES]
        for case, s in cases:
            for m in ("auto", "circuit/cpsat", "colgen", "exact/highs"):
                jobs.append((case, s, m, limit))
    elif args.part == "medium":
        limit = args.time_limit or 60.0
        for s in seeds:
            for f in args.families.split(","):
                jobs.append((("family", f, 5, 50), s, args.method, limit))
    else:
        limit = args.time_limit or 10.0
        for n, m_ in ((10, 100), (20, 200)):
            for s in seeds:
                for f in FAMILIES:
                    for m in ("auto", "pyvrp"):
                        jobs.append((("family", f, n, m_), s, m, limit))
    rows: list[dict[str, Any]] = []
    args.out.mkdir(parents=True, exist_ok=True)
    csv_path = args.out / f"solve_entry_{part}.csv"
    fields = [
        "case",
        "method",
        "chosen",
        "status",
        "valid",
        "objective",
        "bound",
        "gap",
        "wall",
        "rss_mb",
        "revenue_total",
        "error",
    ]
    with csv_path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for case, s, m, lim in jobs:
            r = run_one(case, m, lim, s)
            r.update(case=_label(case, s), method=m, chosen=r.get("method", m))
            r["method"] = m
            rows.append(r)
            w.writerow(r)
            fh.flush()
            write_report(part, rows, args.out, cmd, load0, done=False)
            print(r["case"], m, r.get("chosen"), r["status"], _fmt(r.get("wall", math.nan)), flush=True)
    write_report(part, rows, args.out, cmd, load0, done=True)


if __name__ == "__main__":
    main()
