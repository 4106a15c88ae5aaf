"""Large instances: the library's anytime LNS against OR-Tools routing and PyVRP, same wall clock.

Run from the repository root::

    python -m bench.large_instances            # 10x100 and 20x200, seeds 0-4, 10 s each
    python -m bench.large_instances --quick    # 10x100, seed 0, 2 s each
    python -m bench.large_instances --sizes 20x200 --seeds 0-2 --families uniform,clustered

For every family of :data:`tasking.families.FAMILIES`, size and seed the
instance is solved in turn (never concurrently) by

- ``lns``: :func:`tasking.planning.lns.lns_plan` (``time_limit`` s, seed 0),
- ``ortools``: OR-Tools routing with guided local search (:func:`tasking.planning.peers.solve_peer`),
- ``pyvrp``: PyVRP's hybrid genetic search (:func:`tasking.planning.peers.solve_peer`, seed 0),

each with the same wall-clock budget, which includes building the model.
Every plan is checked with :func:`tasking.plan.validate` and scored by the
library's objective.

Ratio.  Objectives are negative when revenue dominates, so plans are compared
by their *cost to collect*: ``C = objective + total revenue`` = travel +
alpha_idle * idle + alpha_late * (lateness + estimated lateness) + revenue
of the tasks left out, which is >= 0 for every plan.  The ratio is
``C_lns / C_peer``: <= 1.00 means the library's plan is at least as good.
The table reports the median ratio over seeds per family and size.

Writes ``bench/results/large_instances.{md,csv,png}`` (``large_instances_quick.*`` with
``--quick``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from typing import Any

from bench._common import RESULTS, fmt, have_matplotlib, header, md_table, pyplot, write_csv, write_report
from tasking.families import FAMILIES, generate
from tasking.instance import Instance
from tasking.plan import Plan, validate
from tasking.planning.lns import lns_plan

SOLVERS = ("lns", "ortools", "pyvrp")
PEERS = ("ortools", "pyvrp")


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"{one:.2f}"


def _run(name: str, inst: Instance, limit: float) -> tuple[Plan, float, str]:
    """Solve with one solver; returns (plan, wall seconds, note)."""
    t0 = time.perf_counter()
    if name == "lns":
        plan = lns_plan(inst, time_limit=limit, seed=0)
        return plan, time.perf_counter() - t0, plan.message
    from tasking.planning.peers import peer_available, solve_peer

    if not peer_available(name):
        raise SystemExit(f"peer {name} is not installed")
    res = solve_peer(name, inst, time_limit=limit, seed=0)
    note = "; ".join(res.untranslated) or res.plan.message
    return res.plan, time.perf_counter() - t0, note


def _sizes(text: str) -> list[tuple[int, int]]:
    out = []
    for part in text.split(","):
        n, m = part.lower().split("x")
        out.append((int(n), int(m)))
    return out


def _seeds(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10x100, seed 0, 2 s per solve")
    ap.add_argument("--sizes", default=None, help="comma list of NxM (default 10x100,20x200)")
    ap.add_argument("--seeds", default=None, help="e.g. 0-4 or 0,2 (default 0-4)")
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--time-limit", type=float, default=None, help="seconds per solve (default 10)")
    args = ap.parse_args(argv)
    sizes = _sizes(args.sizes or ("10x100" if args.quick else "10x100,20x200"))
    seeds = _seeds(args.seeds or ("0" if args.quick else "0-4"))
    limit = args.time_limit if args.time_limit is not None else (2.0 if args.quick else 10.0)
    families = [f for f in args.families.split(",") if f]
    stem = "large_instances_quick" if args.quick else "large_instances"

    rows: list[dict[str, Any]] = []
    load_start = os.getloadavg()
    for n, m in sizes:
        for fam in families:
            for seed in seeds:
                inst = generate(fam, n, m, seed)
                total_rev = sum(t.revenue for t in inst.tasks)
                for name in SOLVERS:
                    load = _load()
                    plan, secs, note = _run(name, inst, limit)
                    problems = validate(inst, plan)
                    row = {
                        "family": fam,
                        "size": f"{n}x{m}",
                        "seed": seed,
                        "solver": name,
                        "time_limit": limit,
                        "seconds": round(secs, 3),
                        "objective": plan.objective,
                        "cost_to_collect": plan.objective + total_rev,
                        "scheduled": sum(len(r) for r in plan.routes.values()),
                        "valid": not problems,
                        "load_1min": load,
                        "note": note,
                    }
                    rows.append(row)
                    print(
                        f"{fam:14s} {n}x{m} s{seed} {name:8s} obj {plan.objective:10.2f} "
                        f"C {row['cost_to_collect']:9.2f} {secs:5.1f}s load {load} "
                        f"{'ok' if not problems else problems[:1]}",
                        file=sys.stderr,
                        flush=True,
                    )
    load_end = os.getloadavg()

    def cost(fam: str, size: str, seed: int, solver: str) -> float:
        for r in rows:
            if (r["family"], r["size"], r["seed"], r["solver"]) == (fam, size, seed, solver):
                return float(r["cost_to_collect"])
        return float("nan")

    summary: list[list[Any]] = []
    ratios: dict[tuple[str, str, str], list[float]] = {}
    for n, m in sizes:
        size = f"{n}x{m}"
        for fam in families:
            line: list[Any] = [fam, size]
            for peer in PEERS:
                rs = []
                for seed in seeds:
                    ours, theirs = cost(fam, size, seed, "lns"), cost(fam, size, seed, peer)
                    rs.append(ours / theirs if theirs > 0 else (1.0 if ours <= theirs else float("inf")))
                ratios[(fam, size, peer)] = rs
                line += [fmt(statistics.median(rs), 4), fmt(min(rs), 4), fmt(max(rs), 4)]
            meds = {s: statistics.median(cost(fam, size, seed, s) for seed in seeds) for s in SOLVERS}
            line += [fmt(meds[s], 6) for s in SOLVERS]
            summary.append(line)
    all_valid = all(r["valid"] for r in rows)
    worst = max(statistics.median(v) for v in ratios.values())
    lines = header(
        "Large instances: anytime LNS vs OR-Tools routing and PyVRP",
        "bench.large_instances",
        [
            f"Sizes {', '.join(f'{n}x{m}' for n, m in sizes)}; families {', '.join(families)}; "
            f"seeds {', '.join(map(str, seeds))}; {limit:g} s wall clock per solve (model build included), "
            "one solve at a time",
            f"Load average (1, 5, 15 min) at start {', '.join(f'{v:.2f}' for v in load_start)}, "
            f"at end {', '.join(f'{v:.2f}' for v in load_end)} (2 cores shared with other jobs)",
        ],
    )
    lines += [
        "Ratio = C_lns / C_peer with C = objective + total revenue (the *cost to collect*: travel + "
        "penalties + revenue of the tasks left out, >= 0); <= 1.00 means the library's plan is at least "
        "as good. Median, min and max over seeds; then the median C per solver.",
        "",
        *md_table(
            [
                "family",
                "size",
                "vs ortools median",
                "min",
                "max",
                "vs pyvrp median",
                "min",
                "max",
                "C lns",
                "C ortools",
                "C pyvrp",
            ],
            summary,
        ),
        "",
        f"Worst median ratio: {worst:.4f} (target <= 1.00). Every plan valid under "
        f"`tasking.plan.validate`: {all_valid}.",
        "",
        "Per solve:",
        "",
        *md_table(
            ["family", "size", "seed", "solver", "objective", "C", "seconds", "load", "note"],
            [
                [
                    r["family"],
                    r["size"],
                    r["seed"],
                    r["solver"],
                    fmt(r["objective"], 7),
                    fmt(r["cost_to_collect"], 6),
                    fmt(r["seconds"], 3),
                    r["load_1min"],
                    str(r["note"])[:60],
                ]
                for r in rows
            ],
        ),
    ]
    RESULTS.mkdir(parents=True, exist_ok=True)
    md, csv_path, png = RESULTS / f"{stem}.md", RESULTS / f"{stem}.csv", RESULTS / f"{stem}.png"
    write_csv(csv_path, rows)
    plotted = have_matplotlib()
    if plotted:
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(9, 4))
        labels = [f"{f}\n{s}" for (f, s, p) in ratios if p == PEERS[0]]
        xs = list(range(len(labels)))
        for k, peer in enumerate(PEERS):
            vals = [v for (f, s, p), v in ratios.items() if p == peer]
            for x, v in zip(xs, vals, strict=True):
                ax.scatter([x + 0.15 * (2 * k - 1)] * len(v), v, s=12, alpha=0.5, color=f"C{k}")
            ax.scatter(
                [x + 0.15 * (2 * k - 1) for x in xs],
                [statistics.median(v) for v in vals],
                marker="_",
                s=400,
                color=f"C{k}",
                label=f"vs {peer} (median)",
            )
        ax.axhline(1.0, color="grey", lw=0.8)
        ax.set_xticks(xs, labels, fontsize=7)
        ax.set_ylabel("C_lns / C_peer  (<= 1: LNS at least as good)")
        ax.set_title(f"Anytime LNS vs peers, {limit:g} s each")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(png, dpi=120)
        plt.close(fig)
    write_report(lines, md, csv_path, png, plotted)
    return 0


if __name__ == "__main__":
    sys.exit(main())
