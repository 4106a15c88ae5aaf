"""Incumbent timeline on two-rooms (thesis 7.4.3, Figures 7.14 / 7.15).

Every improving solution of one full-horizon solve (p = 9) is recorded with
its time, objective, gap and whether its routes have separated the rooms
(no robot switches rooms, both robots busy), for the thesis formulation and
the exact one, on HiGHS.  An automated supervision agent that stops at the
first separated incumbent is compared with solving to the end.  Writes
``bench/results/incumbent_timeline.{md,csv,png}``; the PNG plots objective
against time like Figure 7.15, with one route drawing per exact incumbent.

Run: ``python -m bench.incumbent_timeline [--quick] [--time-limit S]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bench._common import RESULTS, fmt, have_matplotlib, header, md_table, pyplot, write_csv
from tasking.io import load_instance
from tasking.planning.backends import SolveOptions
from tasking.planning.milp import PlanIncumbent, Planner
from tasking.queries import room_clusters, routes_separated

ROOT = Path(__file__).resolve().parents[1]


def timeline(inst, formulation: str, horizon: int, limit: float) -> tuple[list[dict], object, list]:
    clusters = room_clusters(inst)
    rows: list[dict] = []
    seen: list[PlanIncumbent] = []

    def record(inc: PlanIncumbent) -> None:
        seen.append(inc)
        rows.append(
            {
                "formulation": formulation,
                "index": len(seen),
                "elapsed_s": inc.elapsed,
                "objective": inc.objective,
                "gap": inc.gap,
                "separated": routes_separated(clusters, inc.routes, all_robots=True),
                "routes": " | ".join(f"{r}: {' '.join(t)}" for r, t in inc.routes.items()),
            }
        )

    planner = Planner(formulation, options=SolveOptions(time_limit=limit, presolve_stats=False))
    plan = planner.solve(inst, horizon, callback=record)
    return rows, plan, seen


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="p = 5 and a 20 s limit")
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--out-dir", type=Path, default=RESULTS)
    args = ap.parse_args()
    inst = load_instance(ROOT / "instances" / "two_rooms.json")
    horizon = 5 if args.quick else 9
    limit = 20.0 if args.quick else args.time_limit
    stem = "incumbent_timeline_quick" if args.quick else "incumbent_timeline"
    args.out_dir.mkdir(parents=True, exist_ok=True)
    all_rows, summary, drawings = [], [], {}
    for form in ("thesis", "exact"):
        rows, plan, seen = timeline(inst, form, horizon, limit)
        all_rows += rows
        first_sep = next((r for r in rows if r["separated"]), None)
        drawings[form] = seen
        summary.append(
            {
                "formulation": form,
                "status": plan.status.value,
                "incumbents": len(rows),
                "final_objective": plan.objective,
                "bound": plan.bound,
                "solve_s": plan.solve_seconds,
                "first_separated_s": first_sep["elapsed_s"] if first_sep else float("nan"),
                "first_separated_objective": first_sep["objective"] if first_sep else float("nan"),
            }
        )
    lines = header(
        f"Incumbent timeline, two rooms, p = {horizon}",
        "bench.incumbent_timeline",
        [f"- HiGHS, 1 thread, seed 0, time limit {limit:g} s per solve"],
    )
    lines += [
        "",
        "## Summary",
        "",
        "`first separated` is when an automated supervision agent with the rule *stop once no robot's "
        "route switches rooms* (both robots busy) would have stopped the solve (thesis 7.4.3: 'after "
        "less than 30 seconds, the structure of separating the two drones to the two rooms is found').",
        "",
    ]
    lines += md_table(
        [
            "formulation",
            "status",
            "incumbents",
            "final objective",
            "bound",
            "solve s",
            "first separated at s",
            "its objective",
            "time saved (ratio)",
        ],
        [
            [
                s["formulation"],
                s["status"],
                s["incumbents"],
                fmt(s["final_objective"]),
                fmt(s["bound"]),
                fmt(s["solve_s"]),
                fmt(s["first_separated_s"]),
                fmt(s["first_separated_objective"]),
                fmt(s["solve_s"] / s["first_separated_s"])
                if s["first_separated_s"] == s["first_separated_s"]
                else "-",
            ]
            for s in summary
        ],
    )
    lines += ["", "## Incumbents", ""]
    lines += md_table(
        ["formulation", "#", "t s", "objective", "gap", "separated", "routes"],
        [
            [
                r["formulation"],
                r["index"],
                fmt(r["elapsed_s"]),
                fmt(r["objective"]),
                fmt(r["gap"]),
                "yes" if r["separated"] else "no",
                r["routes"],
            ]
            for r in all_rows
        ],
    )
    if have_matplotlib():
        plt = pyplot()
        exact = drawings["exact"]
        cols = max(1, min(len(exact), 6))
        fig = plt.figure(figsize=(3 * cols, 7))
        ax = fig.add_subplot(2, 1, 1)
        for form, marker in (("thesis", "o"), ("exact", "s")):
            rs = [r for r in all_rows if r["formulation"] == form and r["objective"] < 0]
            ax.step([r["elapsed_s"] for r in rs], [r["objective"] for r in rs], where="post", label=form)
            ax.scatter(
                [r["elapsed_s"] for r in rs],
                [r["objective"] for r in rs],
                marker=marker,
                c=["tab:green" if r["separated"] else "tab:red" for r in rs],
                zorder=3,
            )
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_xlabel("solve time [s]")
        ax.set_ylabel("objective")
        ax.set_title("incumbents (green: rooms separated, red: a robot switches rooms)")
        ax.legend()
        xy = {t.id: t.location for t in inst.tasks}
        for k, inc in enumerate(exact[-cols:]):
            sub = fig.add_subplot(2, cols, cols + k + 1)
            sub.scatter([p[0] for p in xy.values()], [p[1] for p in xy.values()], s=8, c="k")
            for rid, route in inc.routes.items():
                start = next(r.location for r in inst.robots if r.id == rid)
                pts = [start] + [xy[t] for t in route]
                sub.plot([p[0] for p in pts], [p[1] for p in pts], lw=1)
            sub.set_title(f"t={inc.elapsed:.1f}s {inc.objective:.0f}", fontsize=8)
            sub.set_xticks([])
            sub.set_yticks([])
        fig.tight_layout()
        fig.savefig(args.out_dir / f"{stem}.png", dpi=110)
        lines += ["", f"![timeline]({stem}.png)"]
    (args.out_dir / f"{stem}.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    write_csv(args.out_dir / f"{stem}.csv", all_rows)
    print("\n".join(lines[:30]))


if __name__ == "__main__":
    main()
