"""Constraint objects: what the new kinds cost the exact methods, and the LNS with precedence chains.

1. Solve time with and without the new kinds (two precedences, one of them
   with a lag, a same-robot pair, a different-robots pair, a route time
   limit at 80 % of the unconstrained plan's makespan) on the four random
   families (``tasking.families``), for the exact MILP on HiGHS and the
   circuit model on CP-SAT; both variants of an instance are solved in the
   same run, so the ratio compares like with like.
2. The LNS on 10 x 100 (uniform family, default horizon) with precedence
   chains (10 chains of 3 tasks, lag 0): objective with and without the
   chains at the same time limit, and whether every hard constraint holds.

3. Column generation with and without the route kinds of part 1 (no
   precedences: colgen refuses them), ``--colgen`` (added to the results).

Run: ``python -m bench.constraints [--quick] [--colgen]`` (results in
``bench/results/constraints[_quick].md``).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path
from typing import Any

from bench._common import RESULTS, header, md_table, write_csv
from tasking.commands.application import prepare
from tasking.constraints import DifferentRobots, Precede, RouteLimit, SameRobot
from tasking.families import FAMILIES, generate
from tasking.instance import Instance
from tasking.plan import validate
from tasking.planning.backends import SolveOptions
from tasking.planning.lns import lns_plan
from tasking.planning.milp import Planner

ROOT = Path(__file__).resolve().parents[1]


def kinds_for(inst: Instance, makespan: float) -> list[Any]:
    """The new kinds used in part 1, on fixed task positions of the instance."""
    t = [task.id for task in inst.tasks]
    return [
        Precede(before=t[0], after=t[1]),
        Precede(before=t[2], after=t[3], lag=5.0),
        SameRobot(tasks=(t[4], t[5])),
        DifferentRobots(tasks=(t[6], t[7])),
        RouteLimit(max_time=round(0.8 * makespan, 3)),
    ]


def exact_part(seeds: list[int], n: int, m: int, limit: float) -> list[dict[str, Any]]:
    rows = []
    for family in FAMILIES:
        for seed in seeds:
            inst = generate(family, n, m, seed)
            opts = SolveOptions(time_limit=limit, threads=1, seed=0)
            first = Planner(backend="highs", options=opts).solve(inst)
            cmds = kinds_for(inst, max(first.completion_times.values(), default=1.0))
            for backend in ("highs", "cpsat"):
                pl = Planner(backend=backend, options=opts)
                t0 = time.perf_counter()
                free = pl.solve(inst)
                t_free = time.perf_counter() - t0
                t1 = time.perf_counter()
                plan = pl.solve(inst, commands=cmds)
                t_cons = time.perf_counter() - t1
                prep = pl.prepare(inst, cmds)
                ok = validate(prep.instance, plan, constraints=prep.directives.all_constraints) == []
                rows.append(
                    {
                        "family": family,
                        "seed": seed,
                        "method": "exact/highs" if backend == "highs" else "circuit/cpsat",
                        "status_free": free.status.value,
                        "seconds_free": round(t_free, 3),
                        "status_kinds": plan.status.value,
                        "seconds_kinds": round(t_cons, 3),
                        "ratio": round(t_cons / max(t_free, 1e-3), 2),
                        "objective_free": round(free.objective, 3),
                        "objective_kinds": round(plan.objective, 3),
                        "valid": ok,
                    }
                )
                print(rows[-1], flush=True)
    return rows


def colgen_part(seeds: list[int], n: int, m: int, limit: float) -> list[dict[str, Any]]:
    """Colgen with and without the route kinds of part 1 (it refuses precedences)."""
    from tasking.planning.colgen import colgen_plan

    rows = []
    for family in FAMILIES:
        for seed in seeds:
            inst = generate(family, n, m, seed)
            t0 = time.perf_counter()
            free = colgen_plan(inst, time_limit=limit)
            t_free = time.perf_counter() - t0
            makespan = max(free.completion_times.values(), default=1.0)
            cmds = [c for c in kinds_for(inst, makespan) if not isinstance(c, Precede)]
            t1 = time.perf_counter()
            plan = colgen_plan(inst, commands=cmds, time_limit=limit)
            t_cons = time.perf_counter() - t1
            prep = prepare(inst, cmds)
            ok = validate(prep.instance, plan, constraints=prep.directives.all_constraints) == []
            rows.append(
                {
                    "family": family,
                    "seed": seed,
                    "status_free": free.status.value,
                    "seconds_free": round(t_free, 3),
                    "status_kinds": plan.status.value,
                    "seconds_kinds": round(t_cons, 3),
                    "ratio": round(t_cons / max(t_free, 1e-3), 2),
                    "objective_free": round(free.objective, 3),
                    "objective_kinds": round(plan.objective, 3),
                    "valid": ok,
                }
            )
            print(rows[-1], flush=True)
    return rows


def colgen_main(quick: bool) -> None:
    """Part 3 only: appended to (or replaced in) ``bench/results/constraints[_quick].md``."""
    seeds = [0] if quick else [0, 1, 2]
    load = Path("/proc/loadavg").read_text().split()[:3]
    limit = 10.0 if quick else 30.0
    rows = colgen_part(seeds, 3, 10, limit)
    load_after = Path("/proc/loadavg").read_text().split()[:3]
    suffix = "_quick" if quick else ""
    write_csv(RESULTS / f"constraints{suffix}_colgen.csv", rows)
    cols = list(rows[0]) if rows else []
    ratios = [float(r["ratio"]) for r in rows]
    lines = [
        f"## 3. Column generation (colgen), 3 x 10, four families (time limit {limit:g} s)",
        "",
        f"`python -m bench.constraints --colgen{' --quick' if quick else ''}`; load average before: "
        f"{' '.join(load)}, after: {' '.join(load_after)} (2 cores shared by 5 sessions).",
        "Kinds added: those of part 1 without the two precedences (colgen refuses precedences): "
        "`same_robot` {t4, t5}, `different_robots` {t6, t7}, `route_limit` max_time = 0.8 x the "
        "unconstrained plan's makespan.",
        "",
        *md_table(cols, [[r[c] for c in cols] for r in rows]),
        "",
        f"Median ratio: {statistics.median(ratios):.2f}" if ratios else "",
    ]
    path = RESULTS / f"constraints{suffix}.md"
    text = path.read_text(encoding="utf-8") if path.exists() else ""
    cut = text.find("## 3. Column generation")
    text = (text[:cut] if cut >= 0 else text).rstrip("\n") + "\n\n"
    path.write_text(text + "\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))


def chains(inst: Instance, count: int, length: int) -> list[Precede]:
    ids = [t.id for t in inst.tasks]
    out = []
    for c in range(count):
        chain = ids[c * length : (c + 1) * length]
        out += [Precede(before=a, after=b) for a, b in zip(chain[:-1], chain[1:], strict=True)]
    return out


def lns_part(seeds: list[int], limit: float) -> list[dict[str, Any]]:
    rows = []
    for seed in seeds:
        inst = generate("uniform", 10, 100, seed)
        cmds = chains(inst, 10, 3)
        free = lns_plan(inst, commands=(), time_limit=limit, seed=seed)
        plan = lns_plan(inst, commands=cmds, time_limit=limit, seed=seed)
        prep = prepare(inst, cmds)
        problems = validate(prep.instance, plan, constraints=prep.directives.all_constraints)
        chained = [c for c in cmds if c.after in {t for r in plan.routes.values() for t in r}]
        rows.append(
            {
                "seed": seed,
                "seconds": limit,
                "objective_free": round(free.objective, 2),
                "objective_chains": round(plan.objective, 2),
                "cost_of_chains_pct": round(100 * (plan.objective - free.objective) / abs(free.objective), 2),
                "scheduled_free": sum(len(r) for r in free.routes.values()),
                "scheduled_chains": sum(len(r) for r in plan.routes.values()),
                "precedences_in_force": len(chained),
                "idle_chains": round(sum(plan.idle.values()), 2),
                "valid": not problems,
                "message": plan.message,
            }
        )
        print(rows[-1], flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 seed, shorter limits")
    ap.add_argument("--colgen", action="store_true", help="only part 3 (colgen), added to the results")
    args = ap.parse_args()
    quick = args.quick
    if args.colgen:
        colgen_main(quick)
        return
    seeds = [0] if quick else [0, 1, 2]
    load = Path("/proc/loadavg").read_text().split()[:3]
    exact = exact_part(seeds, 3, 10, 10.0 if quick else 30.0)
    lns = lns_part(seeds, 2.0 if quick else 10.0)
    suffix = "_quick" if quick else ""
    write_csv(RESULTS / f"constraints{suffix}_exact.csv", exact)
    write_csv(RESULTS / f"constraints{suffix}_lns.csv", lns)
    ratios: dict[str, list[float]] = {}
    for r in exact:
        ratios.setdefault(r["method"], []).append(float(r["ratio"]))
    load_after = Path("/proc/loadavg").read_text().split()[:3]
    lines = header(
        "Constraint objects: exact solve times with and without the new kinds; "
        "the LNS with precedence chains",
        "bench.constraints",
        [
            f"load average before: {' '.join(load)}, after: {' '.join(load_after)} "
            "(2 cores shared by 5 sessions)"
        ],
    )
    lines += [
        f"## 1. Exact methods, 3 x 10, four families (time limit {10 if quick else 30} s, 1 thread)",
        "",
        "Kinds added: `precede` t0->t1, `precede` t2->t3 lag 5, `same_robot` {t4, t5}, `different_robots`"
        " {t6, t7}, `route_limit` max_time = 0.8 x the unconstrained optimum's makespan (all robots).",
        "`ratio` = seconds with the kinds / seconds without, both measured in this run.",
        "",
    ]
    cols = [
        "family",
        "seed",
        "method",
        "status_free",
        "seconds_free",
        "status_kinds",
        "seconds_kinds",
        "ratio",
        "objective_free",
        "objective_kinds",
        "valid",
    ]
    lines += md_table(cols, [[r[c] for c in cols] for r in exact])
    medians = ", ".join(f"{k} {statistics.median(v):.2f}" for k, v in ratios.items())
    lines += ["", "Median ratio per method: " + medians]
    lines += [
        "",
        "## 2. LNS, uniform 10 x 100, 10 precedence chains of 3 tasks (lag 0), "
        f"{2 if quick else 10} s per run",
        "",
    ]
    cols2 = [
        "seed",
        "objective_free",
        "objective_chains",
        "cost_of_chains_pct",
        "scheduled_free",
        "scheduled_chains",
        "precedences_in_force",
        "idle_chains",
        "valid",
    ]
    lines += md_table(cols2, [[r[c] for c in cols2] for r in lns])
    lines += [
        "",
        "`cost_of_chains_pct`: objective with the chains minus without, relative to without (objectives are"
        " negative: travel + penalties - revenue, so a positive figure is what the chains cost). "
        "`precedences_in_force`: chain links whose later task is planned (the earlier one then is too).",
    ]
    (RESULTS / f"constraints{suffix}.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
