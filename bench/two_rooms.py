"""Solve time per horizon on the two-rooms instance, thesis vs exact, and the rolling horizon.

Run from the repository root::

    python -m bench.two_rooms           # p = 1..9, limits 60 s (thesis) / 120 s (exact)
    python -m bench.two_rooms --quick   # p = 1..3, limit 10 s for both

Part 1 solves ``instances/two_rooms.json`` once per horizon p with each
formulation on HiGHS (``threads=1``, ``seed=0``, a per-solve time limit) and
reports status, objective, bound, gap, presolved size and solve seconds
(``Plan.solve_seconds``: HiGHS ``passModel`` + ``run``; the model build is
reported separately).  The exact formulation at the full horizon (the
largest p) is solved ``--repeats`` times (default 3) and its median is used.
Every plan is checked with :func:`tasking.plan.validate`, and the solver's
objective is compared with the objective recomputed from the routes
(:func:`tasking.plan.evaluate`).

Part 2 runs the rolling horizon (:func:`tasking.planning.mission.run_mission`, whole
plans executed, exact formulation) for every p and reports mission time,
travel cost, calculation seconds and number of steps: thesis section 7.4.2
observes that p <= 4 travels clearly more than p >= 5.

Writes ``bench/results/two_rooms_horizons.{md,csv,png}`` (``two_rooms_horizons_quick.*`` with
``--quick``); the PNG only when matplotlib is installed.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from bench._common import RESULTS, fmt, have_matplotlib, header, md_table, pyplot, write_csv, write_report
from tasking.instance import Instance
from tasking.io import load_instance
from tasking.plan import Plan, Status, evaluate, validate
from tasking.planning.backends import SolveOptions
from tasking.planning.milp import Planner
from tasking.planning.mission import MissionResult, run_mission

ROOT = Path(__file__).resolve().parent.parent
TWO_ROOMS = ROOT / "instances" / "two_rooms.json"
FORMS = ("exact", "thesis")
TARGET_SECONDS = 10.0
LIMIT_STATUSES = (Status.FEASIBLE, Status.NO_SOLUTION)


def solve_once(inst: Instance, form: str, p: int, limit: float) -> tuple[Plan, float]:
    planner = Planner(form, "highs", SolveOptions(time_limit=limit, threads=1, seed=0))
    t0 = time.perf_counter()
    plan = planner.solve(inst, p)
    return plan, time.perf_counter() - t0


def solve_row(inst: Instance, form: str, p: int, limit: float, repeats: int) -> dict[str, Any]:
    runs = [solve_once(inst, form, p, limit) for _ in range(repeats)]
    plans = [pl for pl, _ in runs]
    times = [pl.solve_seconds for pl in plans]
    med = statistics.median(times)
    # report the run whose solve time is the median (the last one for a tie)
    plan = min(plans, key=lambda pl: abs(pl.solve_seconds - med))
    ms = plan.model
    problems = validate(inst, plan)
    if plan.status.has_plan:
        recomputed = evaluate(inst, plan.routes, p).objective
        diff = plan.objective - recomputed
    else:
        recomputed = diff = math.nan
    return {
        "formulation": form,
        "p": p,
        "time_limit_s": limit,
        "status": plan.status.value,
        "hit_limit": any(pl.status in LIMIT_STATUSES for pl in plans),
        "message": plan.message,
        "objective": plan.objective,
        "bound": plan.bound,
        "gap": plan.gap,
        "recomputed_objective": recomputed,
        "objective_minus_recomputed": diff,
        "valid": not problems,
        "violations": " / ".join(problems),
        "rows": ms.rows if ms else None,
        "cols": ms.cols if ms else None,
        "nnz": ms.nnz if ms else None,
        "presolved_rows": ms.presolved_rows if ms else None,
        "presolved_cols": ms.presolved_cols if ms else None,
        "presolved_nnz": ms.presolved_nnz if ms else None,
        "build_s": plan.build_seconds,
        "solve_s": med,
        "solve_s_runs": ";".join(f"{t:.4f}" for t in times),
        "wall_s": statistics.median(w for _, w in runs),
        "repeats": repeats,
        "tasks_scheduled": sum(len(r) for r in plan.routes.values()),
        "routes": routes_text(plan.routes),
    }


def routes_text(routes: Any) -> str:
    return "; ".join(f"{r}: {' '.join(ts) or '-'}" for r, ts in routes.items())


def ratio_text(th: dict[str, Any] | None, ex: dict[str, Any] | None) -> tuple[str, float]:
    """thesis_time / exact_time, with '>=' when thesis stopped at its limit."""
    if th is None or ex is None:
        return "-", math.nan
    r = th["solve_s"] / max(ex["solve_s"], 1e-9)
    if th["hit_limit"] and ex["hit_limit"]:
        return f"~{r:.3g} (both at limit)", r
    if th["hit_limit"]:
        return f">= {r:.3g}", r
    if ex["hit_limit"]:
        return f"<= {r:.3g}", r
    return f"{r:.3g}", r


def mission_row(inst: Instance, p: int, limit: float) -> tuple[dict[str, Any], MissionResult]:
    planner = Planner("exact", "highs", SolveOptions(time_limit=limit, threads=1, seed=0))
    res = run_mission(inst, planner, horizon=p)
    limited = sum(s.plan.status in LIMIT_STATUSES for s in res.steps)
    return {
        "p": p,
        "status": res.status,
        "steps": len(res.steps),
        "mission_time": res.mission_time,
        "travel_cost": res.travel_cost,
        "calc_seconds": res.calc_seconds,
        "steps_at_limit": limited,
        "remaining": " ".join(res.remaining),
        "routes": routes_text(res.routes),
    }, res


def plot(solves: list[dict[str, Any]], missions: list[dict[str, Any]], path: Path) -> bool:
    if not have_matplotlib():
        print("matplotlib not installed: skipping", path.name)
        return False
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    colors = {"exact": "tab:blue", "thesis": "tab:red"}
    for form in FORMS:
        sel = sorted((r for r in solves if r["formulation"] == form), key=lambda r: r["p"])
        if not sel:
            continue
        ps = [r["p"] for r in sel]
        ts = [max(r["solve_s"], 1e-4) for r in sel]
        ax1.plot(ps, ts, "-", color=colors[form], label=form)
        done = [(p, t) for p, t, r in zip(ps, ts, sel, strict=True) if not r["hit_limit"]]
        hit = [(p, t) for p, t, r in zip(ps, ts, sel, strict=True) if r["hit_limit"]]
        if done:
            ax1.plot(*zip(*done, strict=True), "o", color=colors[form])
        if hit:
            ax1.plot(
                *zip(*hit, strict=True),
                "x",
                color=colors[form],
                markersize=9,
                label=f"{form}: time limit {sel[0]['time_limit_s']:g} s hit",
            )
        ax1.axhline(sel[0]["time_limit_s"], color=colors[form], ls=":", lw=0.8)
    ax1.set_yscale("log")
    ax1.set_xticks(sorted({r["p"] for r in solves}))
    ax1.set_xlabel("horizon p")
    ax1.set_ylabel("solve seconds (HiGHS, 1 thread)")
    ax1.set_title("two_rooms: one solve per horizon")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=8)
    if missions:
        ps = [r["p"] for r in missions]
        ax2.plot(ps, [r["travel_cost"] for r in missions], "o-", color="tab:green", label="travel cost")
        ax2.plot(
            ps,
            [r["mission_time"] for r in missions],
            "s--",
            color="tab:purple",
            label="mission time",
        )
        ax2.set_xticks(ps)
        ax2.set_xlabel("horizon p")
        ax2.set_ylabel("travel cost / mission time (s)")
        ax2.set_title("rolling horizon (exact), whole plans executed")
        ax2.grid(True, alpha=0.3)
        ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.two_rooms", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="p in {1,2,3}, time limit 10 s")
    ap.add_argument(
        "--time-limit",
        type=float,
        default=None,
        help="per-solve limit (s) for both formulations (default: 60 thesis, 120 exact)",
    )
    ap.add_argument("--thesis-time-limit", type=float, default=None, help="override for thesis")
    ap.add_argument("--exact-time-limit", type=float, default=None, help="override for exact")
    ap.add_argument("--max-p", type=int, default=9, help="largest horizon (full mode)")
    ap.add_argument("--repeats", type=int, default=3, help="runs of exact at the largest p")
    ap.add_argument("--no-mission", action="store_true", help="skip the rolling horizon part")
    ap.add_argument("--instance", type=Path, default=TWO_ROOMS, help="instance JSON")
    ap.add_argument("--out-dir", type=Path, default=RESULTS, help="where to write the results")
    args = ap.parse_args(argv)

    base = 10.0 if args.quick else None
    if args.time_limit is not None:
        base = args.time_limit
    limits = {
        "thesis": args.thesis_time_limit or base or 60.0,
        "exact": args.exact_time_limit or base or 120.0,
    }
    ps = [1, 2, 3] if args.quick else list(range(1, args.max_p + 1))
    full_p = args.max_p
    suffix = "_quick" if args.quick else ""
    out_dir: Path = args.out_dir
    out_dir.mkdir(parents=True, exist_ok=True)
    inst = load_instance(args.instance)

    solves: list[dict[str, Any]] = []
    for p in ps:
        for form in FORMS:
            reps = args.repeats if (form == "exact" and p == full_p) else 1
            r = solve_row(inst, form, p, limits[form], reps)
            solves.append(r)
            print(
                f"p={p} {form:6s} {r['status']:9s} obj={fmt(r['objective'], 7):>10s} "
                f"bound={fmt(r['bound'], 7):>10s} gap={fmt(r['gap'], 3):>6s} "
                f"solve={r['solve_s']:8.3f} s ({r['solve_s_runs']}) valid={r['valid']} "
                f"obj-recomputed={fmt(r['objective_minus_recomputed'], 3)}",
                flush=True,
            )
    by = {(r["formulation"], r["p"]): r for r in solves}
    ratios = []
    for p in ps:
        text, val = ratio_text(by.get(("thesis", p)), by.get(("exact", p)))
        ratios.append((p, text, val))
        for form in FORMS:
            if (form, p) in by:
                by[(form, p)]["ratio_thesis_over_exact"] = text

    ex_full = by.get(("exact", full_p))
    if ex_full is None:
        target = (
            f"NOT MEASURED (--quick runs p <= {max(ps)}): exact formulation proves the "
            f"full-horizon optimum of two-rooms (p = {full_p}) in under {TARGET_SECONDS:g} s"
        )
    else:
        ok = ex_full["status"] == "optimal" and not ex_full["hit_limit"]
        ok = ok and ex_full["solve_s"] < TARGET_SECONDS
        target = (
            f"{'PASS' if ok else 'FAIL'}: exact formulation proves the full-horizon optimum of "
            f"two-rooms (p = {full_p}) in under {TARGET_SECONDS:g} s -- median solve "
            f"{ex_full['solve_s']:.3f} s over {ex_full['repeats']} runs "
            f"(runs {ex_full['solve_s_runs'].replace(';', ', ')} s; status {ex_full['status']}, "
            f"objective {fmt(ex_full['objective'], 8)}, bound {fmt(ex_full['bound'], 8)}; "
            f"build {ex_full['build_s'] * 1e3:.1f} ms; median wall incl. build and presolve "
            f"statistics {ex_full['wall_s']:.3f} s)"
        )
    print(target)

    missions: list[dict[str, Any]] = []
    if not args.no_mission:
        for p in ps:
            mr, _ = mission_row(inst, p, limits["exact"])
            missions.append(mr)
            print(
                f"mission p={p}: {mr['status']} steps={mr['steps']} "
                f"mission_time={mr['mission_time']:.3f} travel={mr['travel_cost']:.3f} "
                f"calc={mr['calc_seconds']:.3f} s",
                flush=True,
            )
    effect = "not measured (needs p <= 4 and p >= 5)"
    short = [m for m in missions if m["p"] <= 4]
    long_ = [m for m in missions if m["p"] >= 5]
    if short and long_:
        lo_short = min(m["travel_cost"] for m in short)
        hi_long = max(m["travel_cost"] for m in long_)
        seen = lo_short > hi_long
        effect = (
            f"{'OBSERVED' if seen else 'NOT OBSERVED'}: thesis 7.4.2 effect -- cheapest "
            f"mission travel with p <= 4 is {lo_short:.3f}, dearest with p >= 5 is "
            f"{hi_long:.3f} (ratio {lo_short / hi_long:.3f})"
        )
        print(effect)

    csv_rows = [{"part": "solve", **r} for r in solves] + [
        {"part": "mission", "formulation": "exact", **m} for m in missions
    ]
    csv_path = out_dir / f"two_rooms_horizons{suffix}.csv"
    write_csv(csv_path, csv_rows)
    png_path = out_dir / f"two_rooms_horizons{suffix}.png"
    plotted = plot(solves, missions, png_path)

    shown = args.instance.relative_to(ROOT) if args.instance.is_relative_to(ROOT) else args.instance
    lines = header(
        "Two rooms: solve time per horizon, thesis vs exact; rolling horizon",
        "bench.two_rooms",
        [
            f"Instance: `{shown}` (n = {inst.n}, m = {inst.m})",
            f"HiGHS threads = 1, seed = 0, mip_rel_gap = 1e-6; time limit per solve: "
            f"thesis {limits['thesis']:g} s, exact {limits['exact']:g} s",
            f"Horizons p = {', '.join(map(str, ps))}; exact at p = {full_p} solved "
            f"{args.repeats} times (median)",
            f"Mode: {'quick (CI smoke)' if args.quick else 'full'}",
        ],
    )
    lines += ["## Targets", "", f"**{target}**", "", f"**{effect}**", ""]
    lines += [
        "## One solve per horizon",
        "",
        "`solve s` is `Plan.solve_seconds` (HiGHS passModel + run), `presolved` is "
        "rows x cols / nnz after HiGHS presolve, `obj - recomp.` is the solver's "
        "objective minus the objective recomputed from the routes, `valid` is "
        "`tasking.plan.validate` returning no violation.",
        "",
    ]
    cols = [
        "p",
        "formulation",
        "status",
        "objective",
        "bound",
        "gap",
        "rows x cols / nnz",
        "presolved",
        "build ms",
        "solve s",
        "thesis/exact time",
        "valid",
        "obj - recomp.",
    ]
    body = []
    for r in solves:
        body.append(
            [
                r["p"],
                r["formulation"],
                r["status"] + (" (limit)" if r["hit_limit"] else ""),
                fmt(r["objective"], 8),
                fmt(r["bound"], 8),
                fmt(r["gap"], 3),
                f"{r['rows']} x {r['cols']} / {r['nnz']}",
                f"{r['presolved_rows']} x {r['presolved_cols']} / {r['presolved_nnz']}",
                f"{r['build_s'] * 1e3:.1f}",
                f"{r['solve_s']:.3f}",
                r["ratio_thesis_over_exact"],
                "yes" if r["valid"] else "NO",
                fmt(r["objective_minus_recomputed"], 3),
            ]
        )
    lines += md_table(cols, body)
    lines += ["", "### thesis_time / exact_time per p", ""]
    lines += md_table(
        ["p", "thesis s", "exact s", "thesis/exact"],
        [
            [p, f"{by[('thesis', p)]['solve_s']:.3f}", f"{by[('exact', p)]['solve_s']:.3f}", text]
            for p, text, _ in ratios
        ],
    )
    first_limit = next((r["p"] for r in solves if r["formulation"] == "thesis" and r["hit_limit"]), None)
    invalid = [r for r in solves if not r["valid"]]
    max_diff = max(
        (
            abs(r["objective_minus_recomputed"])
            for r in solves
            if r["formulation"] == "thesis" and math.isfinite(r["objective_minus_recomputed"])
        ),
        default=math.nan,
    )
    lines += [
        "",
        "Notes:",
        "",
        f"- The thesis formulation first hits its {limits['thesis']:g} s limit at p = {first_limit}."
        if first_limit
        else f"- The thesis formulation never hits its {limits['thesis']:g} s limit here.",
        f"- Plans failing `validate`: {len(invalid)}"
        + (
            ""
            if not invalid
            else " -- " + "; ".join(f"{r['formulation']} p={r['p']}: {r['violations']}" for r in invalid)
        ),
        f"- Largest |solver objective - recomputed objective| of a thesis plan: "
        f"{fmt(max_diff, 3)} (two_rooms has no time windows, so the thesis's idle and "
        "estimate defects cannot show).",
        "",
        "### Routes",
        "",
    ]
    lines += md_table(
        ["p", "formulation", "routes"], [[r["p"], r["formulation"], r["routes"]] for r in solves]
    )
    if missions:
        lines += [
            "",
            "## Rolling horizon (run_mission, exact, whole plans executed)",
            "",
        ]
        lines += md_table(
            [
                "p",
                "status",
                "steps",
                "mission_time",
                "travel_cost",
                "calc_seconds",
                "steps at limit",
                "executed routes",
            ],
            [
                [
                    m["p"],
                    m["status"],
                    m["steps"],
                    f"{m['mission_time']:.3f}",
                    f"{m['travel_cost']:.3f}",
                    f"{m['calc_seconds']:.3f}",
                    m["steps_at_limit"],
                    m["routes"],
                ]
                for m in missions
            ],
        )
    write_report(lines, out_dir / f"two_rooms_horizons{suffix}.md", csv_path, png_path, plotted)
    return 0


if __name__ == "__main__":
    sys.exit(main())
