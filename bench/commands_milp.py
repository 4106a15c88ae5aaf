"""Supervisor commands in the time-extended MILP.

1. Adding 50 commands to an already built MILP (target: under 50 ms), on
   the two-rooms model and a 10 x 100, p = 5 model, for both formulations.
2. Thesis 7.4.2 / Table 7.1: the supervised two-rooms mission (task 13
   assigned to one robot for the first step) against the autonomous one,
   per horizon: rows added, mission travel, mission time and calculation
   time, and the ratio of calculation times measured in the same run.

Run: ``python -m bench.commands_milp [--quick]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bench._common import RESULTS, fmt, header, md_table, median_time, write_csv
from formulations import get_formulation
from tasking.commands import Assign, ExcludeSequence, Forbid, Group, Prefer
from tasking.commands.application import prepare
from tasking.instance import Instance, Robot, Task
from tasking.io import load_instance
from tasking.planning.milp import Planner

ROOT = Path(__file__).resolve().parents[1]


def random_instance(n: int, m: int, p: int, seed: int = 0) -> Instance:
    rng = np.random.default_rng(seed)
    robots = tuple(Robot(f"r{i}", location=tuple(rng.uniform(0, 50, 2))) for i in range(n))
    tasks = tuple(
        Task(
            f"t{j}",
            "victim" if j % 3 == 0 else "explore",
            revenue=100.0,
            location=tuple(rng.uniform(0, 50, 2)),
            service_time=1.0,
        )
        for j in range(m)
    )
    return Instance(robots=robots, tasks=tasks, horizon=p, name=f"random-{n}x{m}")


def fifty_commands(inst: Instance, seed: int = 1) -> list:
    rng = np.random.default_rng(seed)
    ids = [t.id for t in inst.tasks]
    rids = [r.id for r in inst.robots]
    cmds: list = []
    for k in range(50):
        kind = k % 5
        if kind == 0:
            cmds.append(Forbid(robots=(str(rng.choice(rids)),), tasks=(str(rng.choice(ids)),)))
        elif kind == 1:
            cmds.append(Assign(task=ids[k % len(ids)], robot=str(rng.choice(rids))))
        elif kind == 2:
            a, b = rng.choice(len(ids), 2, replace=False)
            cmds.append(ExcludeSequence(pairs=((ids[a], ids[b]),)))
        elif kind == 3:
            cmds.append(Prefer(robots=(str(rng.choice(rids)),), task_types=(inst.tasks[0].type,), factor=0.7))
        else:
            a, b = rng.choice(len(ids), 2, replace=False)
            cmds.append(Group(tasks=(ids[a], ids[b]), min_tasks=1))
    return cmds


def extend_rows(quick: bool) -> tuple[list[dict], list[str]]:
    cases = [("two_rooms p=5", load_instance(ROOT / "instances" / "two_rooms.json"), 5)]
    if not quick:
        cases.append(("random 10x100 p=5", random_instance(10, 100, 5), 5))
    rows, lines = [], []
    for name, inst, p in cases:
        cmds = fifty_commands(inst)
        prep = prepare(inst, cmds)
        data = prep.instance.arrays(p)
        for fname in ("exact", "thesis"):
            form = get_formulation(fname)
            base = form.build(data)
            med, runs, model = median_time(
                lambda f=form, b=base, d=data, r=prep.requirements: f.extend(d, b, r), 5
            )
            t_prep, _, _ = median_time(lambda i=inst, c=cmds: prepare(i, c), 5)
            rows.append(
                {
                    "case": name,
                    "formulation": fname,
                    "base_rows": base.num_rows,
                    "base_nnz": base.nnz,
                    "added_rows": model.num_rows - base.num_rows,
                    "added_cols": model.num_cols - base.num_cols,
                    "extend_ms": med * 1e3,
                    "prepare_ms": t_prep * 1e3,
                    "total_ms": (med + t_prep) * 1e3,
                }
            )
    for r in rows:
        verdict = "PASS" if r["total_ms"] < 50 else "FAIL"
        lines.append(
            f"**{verdict}: 50 commands added to the built {r['formulation']} model of {r['case']} "
            f"in {r['total_ms']:.1f} ms (resolve + translate {r['prepare_ms']:.1f} ms, "
            f"extend {r['extend_ms']:.1f} ms; target < 50 ms)**"
        )
    return rows, lines


def supervised_missions(quick: bool) -> list[dict]:
    from bench.experiments.fig7_8 import mission_pair, two_rooms

    inst = two_rooms()
    horizons = (1, 2, 3) if quick else tuple(range(1, 10))
    return [mission_pair(inst, Planner(), p) for p in horizons]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="small smoke version")
    ap.add_argument("--out-dir", type=Path, default=RESULTS)
    args = ap.parse_args()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    stem = "commands_milp_quick" if args.quick else "commands_milp"
    ext_rows, verdicts = extend_rows(args.quick)
    missions = supervised_missions(args.quick)
    lines = header("Supervisor commands in the MILP", "bench.commands_milp")
    lines += ["", "## Targets", "", *verdicts, "", "## Adding 50 commands to a built model", ""]
    lines += md_table(
        [
            "case",
            "formulation",
            "base rows",
            "base nnz",
            "added rows",
            "added cols",
            "prepare ms",
            "extend ms",
            "total ms",
        ],
        [
            [
                r["case"],
                r["formulation"],
                r["base_rows"],
                r["base_nnz"],
                r["added_rows"],
                r["added_cols"],
                fmt(r["prepare_ms"]),
                fmt(r["extend_ms"]),
                fmt(r["total_ms"]),
            ]
            for r in ext_rows
        ],
    )
    lines += [
        "",
        "## Two rooms, autonomous vs supervised (task 13 assigned for the first step), exact on HiGHS",
        "",
        "Calculation time is the sum of build and solve over the mission's steps; the ratio is "
        "measured in the same run.",
        "",
    ]
    lines += md_table(
        [
            "p",
            "rows added (step 1)",
            "travel auto",
            "travel superv.",
            "mission time auto",
            "mission time superv.",
            "calc s auto",
            "calc s superv.",
            "calc ratio superv./auto",
        ],
        [
            [
                r["p"],
                r["rows_added_step1"],
                fmt(r["auto_travel"]),
                fmt(r["sup_travel"]),
                fmt(r["auto_mission_time"]),
                fmt(r["sup_mission_time"]),
                fmt(r["auto_calc_s"]),
                fmt(r["sup_calc_s"]),
                fmt(r["calc_ratio_sup_over_auto"]),
            ]
            for r in missions
        ],
    )
    (args.out_dir / f"{stem}.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    write_csv(args.out_dir / f"{stem}_extend.csv", ext_rows)
    write_csv(args.out_dir / f"{stem}_missions.csv", missions)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
