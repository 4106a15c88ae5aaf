"""Model size and build time of the thesis and exact formulations.

Run from the repository root::

    python -m bench.model_size           # full grid: n in {2,5,10}, m in {18,50,100}, p in 1..5
    python -m bench.model_size --quick   # smoke grid: n in {2,5}, m in {18}, p in {1,3}

Instances are deterministic random ones (``numpy.random.default_rng([seed, n, m])``):
tasks uniform in a 50 x 50 square, robot starts uniform in the same square,
robot speeds uniform in [0.5, 1.5], service times uniform in [1, 5], revenue 100,
costs = Euclidean distance / speed + service time (``tasking.Instance`` from
locations).  Two variants per (n, m): ``open`` (no time windows, the thesis's
Table 7.1 setting) and ``windows`` (t_min uniform in [0, 100], t_max = t_min +
uniform [20, 100]), because the exact model only builds its timing rows when
the data make them matter.  The same instance is used for every p.

Build time is the median of 3 calls of ``formulation.build(data)``
(``time.perf_counter``), after one warm-up build per formulation.  Also
measured: the shipped ``instances/two_rooms.json`` for p = 1..9.

Writes ``bench/results/model_size.{md,csv,png}`` (``model_size_quick.*`` with
``--quick``); the PNG only when matplotlib is installed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from bench._common import (
    RESULTS,
    fmt,
    have_matplotlib,
    header,
    md_table,
    median_time,
    pyplot,
    write_csv,
    write_report,
)
from formulations import get_formulation
from formulations.model import ProblemArrays
from tasking.instance import Instance, Robot, Task
from tasking.io import load_instance

ROOT = Path(__file__).resolve().parent.parent
TWO_ROOMS = ROOT / "instances" / "two_rooms.json"
FORMS = ("thesis", "exact")
TARGET = {"n": 10, "m": 100, "p": 5, "limit": 2.0}
VARIANTS = ("open", "windows")


def random_instance(n: int, m: int, seed: int, variant: str) -> Instance:
    """Deterministic random Euclidean instance (see the module docstring)."""
    rng = np.random.default_rng([seed, n, m])
    task_xy = rng.uniform(0.0, 50.0, size=(m, 2))
    robot_xy = rng.uniform(0.0, 50.0, size=(n, 2))
    speed = rng.uniform(0.5, 1.5, size=n)
    service = rng.uniform(1.0, 5.0, size=m)
    t_min = rng.uniform(0.0, 100.0, size=m)
    t_max = t_min + rng.uniform(20.0, 100.0, size=m)
    windows = variant == "windows"
    robots = tuple(
        Robot(f"r{i}", "robot", location=tuple(robot_xy[i]), speed=float(speed[i])) for i in range(n)
    )
    tasks = tuple(
        Task(
            f"t{j}",
            "task",
            revenue=100.0,
            t_min=float(t_min[j]) if windows else 0.0,
            t_max=float(t_max[j]) if windows else float("inf"),
            location=tuple(task_xy[j]),
            service_time=float(service[j]),
        )
        for j in range(m)
    )
    return Instance(robots, tasks, name=f"random_n{n}_m{m}_{variant}_s{seed}")


def measure(data: ProblemArrays, repeats: int) -> dict[str, dict[str, Any]]:
    """Size and median build time of both formulations for ``data``."""
    out: dict[str, dict[str, Any]] = {}
    for name in FORMS:
        form = get_formulation(name)
        med, times, model = median_time(lambda f=form: f.build(data), repeats)
        out[name] = {
            "rows": model.num_rows,
            "cols": model.num_cols,
            "nnz": model.nnz,
            "build_s": med,
            "build_s_min": min(times),
            "build_s_max": max(times),
        }
        del model
    return out


def row_of(instance: str, variant: str, n: int, m: int, p: int, res: dict[str, Any]) -> dict:
    th, ex = res["thesis"], res["exact"]
    row: dict[str, Any] = {"instance": instance, "variant": variant, "n": n, "m": m, "p": p}
    for name, r in (("thesis", th), ("exact", ex)):
        for k, v in r.items():
            row[f"{name}_{k}"] = v
    row["ratio_rows"] = ex["rows"] / th["rows"]
    row["ratio_cols"] = ex["cols"] / th["cols"]
    row["ratio_nnz"] = ex["nnz"] / th["nnz"]
    row["ratio_build"] = ex["build_s"] / th["build_s"]
    return row


def warm_up() -> None:
    data = random_instance(2, 5, 0, "windows").arrays(2)
    for name in FORMS:
        get_formulation(name).build(data)


def table_rows(rows: list[dict[str, Any]]) -> list[list[str]]:
    return [
        [
            r["variant"],
            r["n"],
            r["m"],
            r["p"],
            r["thesis_rows"],
            r["thesis_cols"],
            r["thesis_nnz"],
            f"{r['thesis_build_s'] * 1e3:.1f}",
            r["exact_rows"],
            r["exact_cols"],
            r["exact_nnz"],
            f"{r['exact_build_s'] * 1e3:.1f}",
            f"{r['ratio_nnz']:.3f}",
            f"{r['ratio_build']:.3f}",
        ]
        for r in rows
    ]


COLUMNS = [
    "variant",
    "n",
    "m",
    "p",
    "thesis rows",
    "thesis cols",
    "thesis nnz",
    "thesis build ms",
    "exact rows",
    "exact cols",
    "exact nnz",
    "exact build ms",
    "nnz exact/thesis",
    "build exact/thesis",
]


def plot(rows: list[dict[str, Any]], path: Path) -> bool:
    if not have_matplotlib():
        print("matplotlib not installed: skipping", path.name)
        return False
    plt = pyplot()
    ms = sorted({r["m"] for r in rows if r["instance"] == "random"})
    m_plot = 100 if 100 in ms else ms[-1]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    colors = {2: "tab:blue", 5: "tab:orange", 10: "tab:green"}
    styles = {"thesis": ("-", "o"), "exact": ("--", "s")}
    for ax, variant in zip(axes, VARIANTS, strict=True):
        sel = [r for r in rows if r["instance"] == "random" and r["variant"] == variant]
        for n in sorted({r["n"] for r in sel}):
            for name in FORMS:
                pts = sorted((r["p"], r[f"{name}_build_s"]) for r in sel if r["n"] == n and r["m"] == m_plot)
                if not pts:
                    continue
                ls, mk = styles[name]
                ax.plot(
                    [a for a, _ in pts],
                    [b * 1e3 for _, b in pts],
                    ls,
                    marker=mk,
                    color=colors.get(n),
                    label=f"{name}, n={n}, m={m_plot}",
                )
        ax.set_yscale("log")
        ax.set_xticks(sorted({r["p"] for r in sel}))
        ax.set_xlabel("horizon p")
        ax.set_title(f"build time, {variant} instances, m = {m_plot}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("median build time (ms)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.model_size", description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="reduced grid for CI smoke use")
    ap.add_argument("--seed", type=int, default=0, help="base seed of the random instances")
    ap.add_argument("--repeats", type=int, default=3, help="builds per configuration (median)")
    ap.add_argument("--out-dir", type=Path, default=RESULTS, help="where to write the results")
    args = ap.parse_args(argv)

    if args.quick:
        ns, ms, ps, rooms_ps = (2, 5), (18,), (1, 3), (1, 3)
    else:
        ns, ms, ps, rooms_ps = (2, 5, 10), (18, 50, 100), (1, 2, 3, 4, 5), tuple(range(1, 10))
    suffix = "_quick" if args.quick else ""
    out_dir: Path = args.out_dir
    out_dir.mkdir(parents=True, exist_ok=True)

    warm_up()
    rows: list[dict[str, Any]] = []
    for variant in VARIANTS:
        for n in ns:
            for m in ms:
                inst = random_instance(n, m, args.seed, variant)
                for p in ps:
                    res = measure(inst.arrays(p), args.repeats)
                    r = row_of("random", variant, n, m, p, res)
                    rows.append(r)
                    print(
                        f"{variant:7s} n={n:2d} m={m:3d} p={p}: thesis nnz={r['thesis_nnz']:>8d} "
                        f"{r['thesis_build_s'] * 1e3:8.1f} ms | exact nnz={r['exact_nnz']:>8d} "
                        f"{r['exact_build_s'] * 1e3:8.1f} ms | nnz ratio {r['ratio_nnz']:.3f}",
                        flush=True,
                    )
    rooms = load_instance(TWO_ROOMS)
    room_rows = []
    for p in rooms_ps:
        res = measure(rooms.arrays(p), args.repeats)
        room_rows.append(row_of("two_rooms", "shipped", rooms.n, rooms.m, p, res))
        print(f"two_rooms p={p}: thesis {res['thesis']['nnz']} nnz, exact {res['exact']['nnz']} nnz")

    # Target: thesis model for n=10, m=100, p=5 builds in under 2 s (open instance).
    tgt = next(
        (
            r
            for r in rows
            if r["variant"] == "open" and (r["n"], r["m"], r["p"]) == (TARGET["n"], TARGET["m"], TARGET["p"])
        ),
        None,
    )
    if tgt is None:  # quick grid: measure the target configuration on its own
        inst = random_instance(TARGET["n"], TARGET["m"], args.seed, "open")
        tgt = row_of(
            "random",
            "open",
            TARGET["n"],
            TARGET["m"],
            TARGET["p"],
            measure(inst.arrays(TARGET["p"]), args.repeats),
        )
    ok = tgt["thesis_build_s"] < TARGET["limit"]
    verdict = (
        f"{'PASS' if ok else 'FAIL'}: thesis model for n=10, m=100, p=5 builds in under 2 s "
        f"-- median {tgt['thesis_build_s']:.3f} s over {args.repeats} builds "
        f"({tgt['thesis_rows']} rows, {tgt['thesis_cols']} cols, {tgt['thesis_nnz']} nnz); "
        f"exact: {tgt['exact_build_s']:.3f} s ({tgt['exact_nnz']} nnz), "
        f"ratio exact/thesis build {tgt['ratio_build']:.3f}, nnz {tgt['ratio_nnz']:.3f}"
    )
    print(verdict)

    all_rows = rows + room_rows
    csv_path = out_dir / f"model_size{suffix}.csv"
    write_csv(csv_path, all_rows)
    png_path = out_dir / f"model_size{suffix}.png"
    plotted = plot(all_rows, png_path)

    grid = f"n in {set(ns)}, m in {set(ms)}, p in {set(ps)}"
    lines = header(
        "Model size and build time: thesis vs exact formulation",
        "bench.model_size",
        [
            f"Grid: {grid}; seed {args.seed}; build time = median of {args.repeats} builds "
            "(time.perf_counter) after a warm-up",
            f"Mode: {'quick (CI smoke)' if args.quick else 'full'}",
        ],
    )
    lines += ["## Target", "", f"**{verdict}**", ""]
    lines += [
        "## Random Euclidean instances",
        "",
        "Tasks uniform in a 50 x 50 square, robot starts uniform in it, speeds U[0.5, 1.5], "
        "service U[1, 5], costs = distance / speed + service (`tasking.Instance` from "
        "locations).  `open`: no time windows; `windows`: t_min ~ U[0, 100], "
        "t_max = t_min + U[20, 100].  Ratios are exact / thesis, measured in this run.",
        "",
        *md_table(COLUMNS, table_rows(rows)),
        "",
        "## Shipped instance `instances/two_rooms.json` (n = 2, m = 18)",
        "",
        *md_table(COLUMNS, table_rows(room_rows)),
        "",
        "## Summary of ratios (exact / thesis)",
        "",
    ]
    summary = []
    for variant in VARIANTS:
        sel = [r for r in rows if r["variant"] == variant]
        if sel:
            rn = [r["ratio_nnz"] for r in sel]
            rb = [r["ratio_build"] for r in sel]
            summary.append(
                [
                    variant,
                    len(sel),
                    fmt(min(rn), 3),
                    fmt(float(np.median(rn)), 3),
                    fmt(max(rn), 3),
                    fmt(min(rb), 3),
                    fmt(float(np.median(rb)), 3),
                    fmt(max(rb), 3),
                ]
            )
    rn = [r["ratio_nnz"] for r in room_rows]
    rb = [r["ratio_build"] for r in room_rows]
    summary.append(
        [
            "two_rooms",
            len(room_rows),
            fmt(min(rn), 3),
            fmt(float(np.median(rn)), 3),
            fmt(max(rn), 3),
            fmt(min(rb), 3),
            fmt(float(np.median(rb)), 3),
            fmt(max(rb), 3),
        ]
    )
    lines += md_table(
        [
            "set",
            "configs",
            "nnz min",
            "nnz median",
            "nnz max",
            "build min",
            "build median",
            "build max",
        ],
        summary,
    )
    write_report(lines, out_dir / f"model_size{suffix}.md", csv_path, png_path, plotted)
    return 0


if __name__ == "__main__":
    sys.exit(main())
