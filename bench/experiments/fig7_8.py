"""Figure 7.8 on two-rooms: rolling horizon p = 1..9, autonomous against one supervisor input.

The supervisor input of thesis 7.4.2: one robot gets task 13 (the first
task of the left room) in the first step (``Assign(task="13")``, in force
until done).  Whole plans are executed (synchronous steps).  Reported per
formulation and p: travel distance, mission time and calculation time
(sum of build + solve over the mission's steps), autonomous and supervised,
and the ratios measured in the same run.

Formulations: ``exact`` on HiGHS (the library default) and ``thesis``
((5.1)-(5.25) as printed) on HiGHS with a per-solve time limit — the
faithful model the thesis's calculation-time claim is about.

Run: ``python -m bench.experiments.fig7_8 [--quick] [--time-limit S]``;
writes ``bench/results/fig7_8.md`` (``fig7_8_quick.md``), a CSV and a PNG.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path
from typing import Any

from bench._common import RESULTS, fmt, header, md_table, progress, pyplot, write_csv, write_report
from tasking.commands import Assign
from tasking.instance import Instance
from tasking.io import load_instance
from tasking.planning.backends import SolveOptions
from tasking.planning.milp import Planner
from tasking.planning.mission import run_mission

ROOT = Path(__file__).resolve().parents[2]
SUPERVISOR = (Assign(task="13"),)  # 7.4.2: one robot gets task 13 in the first step (5.26)


def two_rooms() -> Instance:
    """The two-rooms instance of the core issue."""
    return load_instance(ROOT / "instances" / "two_rooms.json")


def mission_pair(inst: Instance, planner: Planner, p: int) -> dict[str, Any]:
    """Autonomous and supervised rolling-horizon missions at horizon ``p``: one result row."""
    t0 = time.perf_counter()
    auto = run_mission(inst, planner, horizon=p)
    sup = run_mission(inst, planner, horizon=p, commands=SUPERVISOR)
    wall = time.perf_counter() - t0
    first_rows = (sup.steps[0].plan.model.rows - auto.steps[0].plan.model.rows) if sup.steps else 0
    limited = any(s.plan.status.value != "optimal" for r in (auto, sup) for s in r.steps)
    return {
        "formulation": planner.formulation,
        "backend": planner.backend,
        "p": p,
        "rows_added_step1": first_rows,
        "auto_travel": auto.travel_cost,
        "sup_travel": sup.travel_cost,
        "auto_mission_time": auto.mission_time,
        "sup_mission_time": sup.mission_time,
        "auto_calc_s": auto.calc_seconds,
        "sup_calc_s": sup.calc_seconds,
        "calc_ratio_sup_over_auto": sup.calc_seconds / auto.calc_seconds
        if auto.calc_seconds
        else float("nan"),
        # the first step is the same problem up to the one added row: the like-for-like solve time
        "auto_step1_s": auto.steps[0].plan.build_seconds + auto.steps[0].plan.solve_seconds,
        "sup_step1_s": sup.steps[0].plan.build_seconds + sup.steps[0].plan.solve_seconds,
        "hit_time_limit": limited,
        "wall_s": wall,
    }


def run(quick: bool, time_limit: float) -> list[dict[str, Any]]:
    inst = two_rooms()
    cases: list[tuple[str, int]] = []
    exact_ps = range(1, 5) if quick else range(1, 10)
    thesis_ps = range(1, 3) if quick else range(1, 4)  # p >= 4 runs into the limit at every step
    cases += [("exact", p) for p in exact_ps]
    cases += [("thesis", p) for p in thesis_ps]
    rows = []
    for form, p in progress(cases, "fig7_8"):
        planner = Planner(formulation=form, backend="highs", options=SolveOptions(time_limit=time_limit))
        rows.append(mission_pair(inst, planner, p))
    return rows


def tendencies(rows: list[dict[str, Any]]) -> list[str]:
    out = []
    for form in sorted({r["formulation"] for r in rows}):
        rs = [r for r in rows if r["formulation"] == form]
        short = [r for r in rs if r["p"] <= 4]
        better = sum(r["sup_travel"] < r["auto_travel"] - 1e-6 for r in short)
        faster = sum(r["sup_mission_time"] < r["auto_mission_time"] - 1e-6 for r in short)
        ratios = [r["calc_ratio_sup_over_auto"] for r in rs]
        less = sum(x < 1 for x in ratios)
        first = [r["sup_step1_s"] / r["auto_step1_s"] for r in rs if r["auto_step1_s"] > 0]
        out.append(
            f"- {form}: supervised travel shorter at {better}/{len(short)} and mission shorter at "
            f"{faster}/{len(short)} of the short horizons p <= 4; supervised calculation time lower at "
            f"{less}/{len(rs)} horizons (median ratio superv./auto {statistics.median(ratios):.3g}); "
            f"first step alone (one row more): lower at {sum(x < 1 for x in first)}/{len(first)}, "
            f"median ratio {statistics.median(first):.3g}"
        )
    return out


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for ax, (key, label) in zip(
        axes,
        (
            ("travel", "travel distance (m)"),
            ("mission_time", "mission time (s)"),
            ("calc_s", "calc. time (s)"),
        ),
        strict=True,
    ):
        for form, style in (("exact", "-"), ("thesis", "--")):
            rs = [r for r in rows if r["formulation"] == form]
            if not rs:
                continue
            ps = [r["p"] for r in rs]
            ax.plot(ps, [r[f"auto_{key}"] for r in rs], style + "o", color="C0", label=f"{form} autonomous")
            ax.plot(ps, [r[f"sup_{key}"] for r in rs], style + "s", color="C1", label=f"{form} supervised")
        ax.set_xlabel("planning horizon p")
        ax.set_ylabel(label)
        if key == "calc_s":
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Two rooms (Figure 7.8): autonomous vs. one supervisor input (task 13 first)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="p <= 4 (exact) and p <= 2 (thesis); full: 9 and 3")
    ap.add_argument(
        "--time-limit", type=float, default=None, help="per-solve limit (default 30 s, quick 10 s)"
    )
    ap.add_argument("--out-dir", type=Path, default=RESULTS)
    args = ap.parse_args()
    limit = args.time_limit if args.time_limit is not None else (10.0 if args.quick else 30.0)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    stem = "fig7_8_quick" if args.quick else "fig7_8"
    rows = run(args.quick, limit)
    cols = [
        "formulation",
        "p",
        "auto_travel",
        "sup_travel",
        "auto_mission_time",
        "sup_mission_time",
        "auto_calc_s",
        "sup_calc_s",
        "calc_ratio_sup_over_auto",
        "auto_step1_s",
        "sup_step1_s",
        "hit_time_limit",
    ]
    lines = header(
        "Figure 7.8: two rooms, autonomous vs supervised",
        "bench.experiments.fig7_8",
        [f"Per-solve time limit {limit:g} s; HiGHS, 1 thread. Whole plans executed (7.4.2)."],
    )
    lines += ["", "## Tendencies", "", *tendencies(rows), "", "## Per horizon", ""]
    lines += md_table(cols, ([r[c] if isinstance(r[c], str) else fmt(r[c]) for c in cols] for r in rows))
    lines += [
        "",
        "Thesis Figure 7.8 (Gurobi, thesis model): supervised travel and mission time lower for short",
        "horizons (p <= 4), equal from p = 5 on, where the optimal structure (one robot per room) is",
        "found autonomously; supervised calculation time lower at equal p.",
    ]
    csv_path, png_path = args.out_dir / f"{stem}.csv", args.out_dir / f"{stem}.png"
    write_csv(csv_path, rows)
    plot(rows, png_path)
    write_report(lines, args.out_dir / f"{stem}.md", csv_path, png_path, True)


if __name__ == "__main__":
    main()
