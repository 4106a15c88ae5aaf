"""Optimality gap of the heuristic allocators on the same modified costs (n in {2, 3}, m <= 30).

Run from the repository root::

    python -m bench.allocator_gap                 # 300 instances per (n, m)
    python -m bench.allocator_gap --instances 50

For every robot count n in {2, 3} and task count m in {2, 3, 5, 10, 15, 20,
30}, ``--instances`` random instances are drawn (seeded: numpy
``default_rng(seed + 1000 n + m)``): robots and tasks uniform in the unit
square, task type ``explore`` or ``victim``, costs = Euclidean distance
(thesis 5.3.3 needs costs > 0; a coincidence would be rejected, none
occurs).  Each gets 0-3 supervisor commands drawn from: prefer or defer a
task type (factor 0.5 or 2, all robots or one), forbid a robot a task type
or a task (hard), assign a task to a robot (hard), interrupt a robot and
assign it a task.  :func:`tasking.allocation.modifiers.instant_pipeline` turns them into
modified costs (conflicting commands refused), and the optimum
(``hungarian``: most finite pairs, then least total cost) is compared with
``greedy`` and ``auction`` - and, for information, the ``priority`` role
allocation, which is not meant to be optimal - on exactly those costs.

Reported per (n, m, allocator): the share of instances where the heuristic
assigns fewer robots than the optimum; over the others, the relative gap
``(cost - optimum) / optimum`` of the modified total cost: median, mean,
90th percentile, max, and the share solved optimally (gap < 1e-9).  An
instance whose optimum is 0 (every robot commanded) counts as gap 0 when
the heuristic also reaches 0.

Writes ``bench/results/allocator_gap.md`` and ``allocator_gap.csv``.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from bench._common import RESULTS, header, md_table, write_csv
from tasking.allocation.allocators import get_allocator
from tasking.allocation.modifiers import instant_pipeline
from tasking.commands import Assign, Command, Forbid, Interrupt, Prefer
from tasking.instance import Instance, Robot, Task

ROBOTS = (2, 3)
TASKS = (2, 3, 5, 10, 15, 20, 30)
HEURISTICS = ("greedy", "auction", "priority")
TYPES = ("explore", "victim")


def make_case(n: int, m: int, rng: np.random.Generator) -> tuple[Instance, list[Command]]:
    robots = tuple(Robot(f"r{i}", location=tuple(rng.uniform(0, 10, 2).tolist())) for i in range(n))
    tasks = tuple(
        Task(f"t{j}", str(rng.choice(TYPES)), location=tuple(rng.uniform(0, 10, 2).tolist()))
        for j in range(m)
    )
    inst = Instance(robots=robots, tasks=tasks)
    present = sorted({t.type for t in tasks})
    cmds: list[Command] = []
    for _ in range(int(rng.integers(0, 4))):
        kind = int(rng.integers(5))
        r = f"r{int(rng.integers(n))}"
        t = f"t{int(rng.integers(m))}"
        if kind == 0:
            who = None if rng.random() < 0.5 else (r,)
            cmds.append(
                Prefer(
                    robots=who, task_types=(str(rng.choice(present)),), factor=float(rng.choice([0.5, 2.0]))
                )
            )
        elif kind == 1:
            cmds.append(Forbid(robots=(r,), task_types=(str(rng.choice(present)),)))
        elif kind == 2:
            cmds.append(Forbid(robots=(r,), tasks=(t,)))
        elif kind == 3:
            cmds.append(Assign(task=t, robot=r))
        else:
            cmds += [Interrupt(robot=r), Assign(task=t, robot=r)]
    return inst, cmds


def gap(cost: float, best: float) -> float:
    if best > 0:
        return (cost - best) / best
    return 0.0 if cost <= 1e-12 else float("inf")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--instances", type=int, default=300, help="instances per (n, m)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    optimum = get_allocator("hungarian")
    heur = {h: get_allocator(h) for h in HEURISTICS}
    rows: list[dict[str, Any]] = []
    refused_total = commands_total = 0
    pooled: dict[str, list[float]] = {h: [] for h in HEURISTICS}
    pooled_fewer = dict.fromkeys(HEURISTICS, 0)
    for n in ROBOTS:
        for m in TASKS:
            rng = np.random.default_rng(args.seed + 1000 * n + m)
            gaps: dict[str, list[float]] = {h: [] for h in HEURISTICS}
            fewer = dict.fromkeys(HEURISTICS, 0)
            for _ in range(args.instances):
                inst, cmds = make_case(n, m, rng)
                res = instant_pipeline(inst, cmds)
                commands_total += len(cmds)
                refused_total += len(res.refused)
                C = res.modified.costs
                opt = optimum.allocate(C)
                best = opt.total_cost(C)
                for h, alloc in heur.items():
                    a = alloc.allocate(C)
                    if a.count < opt.count:
                        fewer[h] += 1
                    else:
                        gaps[h].append(gap(a.total_cost(C), best))
            for h in HEURISTICS:
                pooled[h] += gaps[h]
                pooled_fewer[h] += fewer[h]
                g = np.array(gaps[h]) if gaps[h] else np.array([np.nan])
                rows.append(
                    {
                        "n": n,
                        "m": m,
                        "allocator": h,
                        "instances": args.instances,
                        "fewer_assigned_share": round(fewer[h] / args.instances, 4),
                        "gap_median": float(np.median(g)),
                        "gap_mean": float(np.mean(g)),
                        "gap_p90": float(np.quantile(g, 0.9)),
                        "gap_max": float(np.max(g)),
                        "optimal_share": round(float(np.mean(g < 1e-9)), 4),
                    }
                )
    write_csv(RESULTS / "allocator_gap.csv", rows)

    def pct(v: float) -> str:
        return "-" if v != v else ("inf" if v == float("inf") else f"{100 * v:.1f}")

    lines = header(
        "Optimality gap of greedy and auction (and priority roles) vs the Hungarian optimum",
        "bench.allocator_gap",
        [
            f"Instances per (n, m): {args.instances}, seed {args.seed}; "
            f"{commands_total} commands in all, {refused_total} refused as conflicting"
        ],
    )
    for h in HEURISTICS:
        sel = [r for r in rows if r["allocator"] == h]
        lines += [
            f"## {h}" + (" (not meant to be optimal: roles in priority order)" if h == "priority" else ""),
            "",
            *md_table(
                [
                    "n",
                    "m",
                    "fewer assigned %",
                    "gap median %",
                    "gap mean %",
                    "gap p90 %",
                    "gap max %",
                    "optimal %",
                ],
                [
                    [
                        r["n"],
                        r["m"],
                        pct(r["fewer_assigned_share"]),
                        pct(r["gap_median"]),
                        pct(r["gap_mean"]),
                        pct(r["gap_p90"]),
                        pct(r["gap_max"]),
                        pct(r["optimal_share"]),
                    ]
                    for r in sel
                ],
            ),
            "",
        ]
    total = args.instances * len(ROBOTS) * len(TASKS)
    summary = [
        [
            h,
            pct(pooled_fewer[h] / total),
            pct(float(np.median(pooled[h]))),
            pct(float(np.mean(pooled[h]))),
            pct(float(np.quantile(pooled[h], 0.9))),
            pct(float(np.max(pooled[h]))),
            pct(float(np.mean(np.array(pooled[h]) < 1e-9))),
        ]
        for h in HEURISTICS
    ]
    lines += [
        f"## All {total} instances pooled",
        "",
        *md_table(
            [
                "allocator",
                "fewer assigned %",
                "gap median %",
                "gap mean %",
                "gap p90 %",
                "gap max %",
                "optimal %",
            ],
            summary,
        ),
        "",
        "Gaps are relative differences of the total *modified* cost (what every allocator sees), "
        "in percent of the optimum.",
        "",
    ]
    (RESULTS / "allocator_gap.md").write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
