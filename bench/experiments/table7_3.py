"""Table 7.3 on the heterogeneous RoboCup-2009-like arena, in the simulator.

Four configurations, each autonomous and supervised (the supervisor
requires the UAV to have task 7 in its first schedule,
``instances/commands/robocup2009_supervisor.json``): no timing constraint at
p = 1 and p = 4, a deadline on task 14 at p = 2, deadlines on tasks 3 and 14
at p = 2.  Missions run in :func:`tasking.sim.run_sim` on the arena
(terrain-aware paths, whole plans executed as in 7.4.2, exact formulation on
HiGHS); every executed plan is validated.  The thesis's figures (Gurobi, its
own Gazebo-like simulation, seconds of a far larger arena) are printed next
to ours; absolute values differ in scale, so the comparison is on the
supervised/autonomous ratios.

Run: ``python -m bench.experiments.table7_3 [--quick] [--time-limit S]``;
writes ``bench/results/table7_3.md``, a CSV and a PNG.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from bench._common import RESULTS, fmt, header, md_table, progress, pyplot, write_csv, write_report
from tasking.planning.backends import SolveOptions
from tasking.planning.milp import Planner
from tasking.sim import load_scenario, run_sim

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "instances" / "scenarios"

# (constraints, scenario, p) and the thesis's (mission time, travel cost, calc s) autonomous / supervised
ROWS: tuple[tuple[str, str, int, tuple[float, float, float], tuple[float, float, float]], ...] = (
    ("none", "robocup2009", 1, (1160.4, 2366, 0.4), (855.8, 1922, 0.4)),
    ("none", "robocup2009", 4, (826.2, 1863, 159.8), (843.6, 1874, 57.7)),
    ("task 14", "robocup2009_deadline14", 2, (982.8, 2370, 9.7), (1009.4, 2380, 4.8)),
    ("tasks 3, 14", "robocup2009_deadline3_14", 2, (1096.2, 5510, 45.3), (962.6, 5603, 11.8)),
)


def run(quick: bool, time_limit: float) -> list[dict[str, Any]]:
    sup_cmds = load_scenario(SCENARIOS / "robocup2009_supervised.json").commands
    cases = [
        (r, mode, ex)
        for ex in ("sync", "async")
        for r in (ROWS[:1] + ROWS[2:3] if quick else ROWS)
        for mode in ("autonomous", "supervised")
    ]
    out = []
    for (cons, name, p, th_auto, th_sup), mode, ex in progress(cases, "table7_3"):
        sc = load_scenario(SCENARIOS / f"{name}.json")
        planner = Planner(backend="highs", options=SolveOptions(time_limit=time_limit))
        res = run_sim(
            sc.world,
            planner=planner,
            horizon=p,
            config=sc.config,
            commands=sup_cmds if mode == "supervised" else (),
            sync=ex == "sync",
        )
        th = th_sup if mode == "supervised" else th_auto
        deadlines = {t.id: t.t_max for t in sc.world.tasks if t.t_max != float("inf")}
        done_at = {str(e.params["task"]): e.time for e in res.events if e.type == "task.done"}
        met = sum(done_at.get(tid, float("inf")) <= tmax + 1e-6 for tid, tmax in deadlines.items())
        out.append(
            {
                "execution": ex,
                "constraints": cons,
                "mode": mode,
                "p": p,
                "mission_time": res.metrics.mission_time,
                "travel_cost": res.travel_cost,
                "calc_s": res.calc_seconds,
                "deadlines_met": f"{met}/{len(deadlines)}" if deadlines else "-",
                "uav_first": " ".join(res.steps[0].routes.get("uav", ())),
                "finished": res.finished,
                "invalid_plans": len(res.invalid_steps),
                "thesis_mission_time": th[0],
                "thesis_travel_cost": th[1],
                "thesis_calc_s": th[2],
            }
        )
    return out


def ratios(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for k in range(0, len(rows), 2):
        a, s = rows[k], rows[k + 1]
        out.append(
            {
                "execution": a["execution"],
                "constraints": a["constraints"],
                "p": a["p"],
                **{
                    f"{key}_ratio": s[key] / a[key] if a[key] else float("nan")
                    for key in ("mission_time", "travel_cost", "calc_s")
                },
                **{
                    f"thesis_{key}_ratio": s[f"thesis_{key}"] / a[f"thesis_{key}"]
                    for key in ("mission_time", "travel_cost", "calc_s")
                },
            }
        )
    return out


def plot(rat: list[dict[str, Any]], path: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.5))
    labels = [f"{r['constraints']}\np={r['p']} {r['execution']}" for r in rat]
    xs = range(len(rat))
    for ax, key in zip(axes, ("mission_time", "travel_cost", "calc_s"), strict=True):
        ax.bar([x - 0.2 for x in xs], [r[f"{key}_ratio"] for r in rat], 0.4, label="this library")
        ax.bar([x + 0.2 for x in xs], [r[f"thesis_{key}_ratio"] for r in rat], 0.4, label="thesis Table 7.3")
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_xticks(list(xs), labels, fontsize=8)
        ax.set_title(f"{key.replace('_', ' ')}: supervised / autonomous")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="two of the four configurations")
    ap.add_argument("--time-limit", type=float, default=60.0, help="per-solve limit (s)")
    ap.add_argument("--out-dir", type=Path, default=RESULTS)
    args = ap.parse_args()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    stem = "table7_3_quick" if args.quick else "table7_3"
    rows = run(args.quick, args.time_limit)
    rat = ratios(rows)
    cols = [
        "execution",
        "constraints",
        "mode",
        "p",
        "mission_time",
        "travel_cost",
        "calc_s",
        "deadlines_met",
        "uav_first",
        "invalid_plans",
        "thesis_mission_time",
        "thesis_travel_cost",
        "thesis_calc_s",
    ]
    lines = header(
        "Table 7.3: heterogeneous RoboCup-2009-like arena, autonomous vs supervised",
        "bench.experiments.table7_3",
        [f"exact on HiGHS, 1 thread, per-solve limit {args.time_limit:g} s; simulator, sync steps"],
    )
    lines += [
        "",
        "Execution `sync`: whole plans, re-plan when every robot is done (7.4.2).  `async`: a robot",
        "that finishes its plan triggers a re-plan for all — what the library objective's estimate for",
        "unscheduled tasks with deadlines assumes (it appends them to the route of the robot that reaches",
        "them soonest), so deadlines the sync execution misses are met there.",
        "",
        "## Missions",
        "",
    ]
    lines += md_table(cols, ([r[c] if isinstance(r[c], str) else fmt(r[c]) for c in cols] for r in rows))
    rcols = list(rat[0])
    lines += ["", "## Supervised / autonomous, ours and the thesis's", ""]
    lines += md_table(rcols, ([r[c] if isinstance(r[c], str) else fmt(r[c], 3) for c in rcols] for r in rat))
    csv_path, png_path = args.out_dir / f"{stem}.csv", args.out_dir / f"{stem}.png"
    write_csv(csv_path, rows)
    plot(rat, png_path)
    write_report(lines, args.out_dir / f"{stem}.md", csv_path, png_path, True)


if __name__ == "__main__":
    main()
