"""7.4.1 in spirit: one robot, greedy instantaneous allocation, autonomous against supervised.

Arena ``instances/arenas/usar_rooms.txt`` (six rooms, dead ends).  One
wheeled robot with a 1.5 m sensor (path coverage as the thesis's second
metric: a cell counts as covered within 1.5 m of the driven path) explores
for five minutes; its exploration strategy gives it one search task in each
of five rooms (the dead-end room behind the lower-right one is left out, as
the autonomous robot of 7.4.1 left large areas unexplored).  Five victims
are placed per seed at randomly chosen potential locations (the corners of
the rooms, where victims were usually hidden); the robot detects a victim
within its sensor radius, and the modelled position carries an error
(sigma 1 m, Figure 7.5), so a supply at the modelled position may miss the
victim.

The supervised mission adds a supervision agent that acts like the
supervisors of 7.4.1, only through commands: it drags misplaced victims to
the position the camera shows (:class:`tasking.sim.CorrectVictimPositions`)
and sends the robot to rooms it is about to leave unexplored
(:class:`tasking.sim.ExploreUnseenRooms`).  Reported over seeds: victims
found and supplied, and path coverage, mean and standard deviation, with
Welch's t-test (the thesis: found 1.4 -> 3.1, p = 0.0017; path coverage
65.6 % -> 79.7 %, p = 0.023).

Run: ``python -m bench.experiments.usar_greedy [--quick] [--seeds N]``;
writes ``bench/results/usar_greedy.md``, a CSV and PNGs (metrics, and the
driven paths of seed 0).
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from bench._common import RESULTS, fmt, header, md_table, progress, pyplot, write_csv, write_report
from tasking.arena import WHEELED, Arena, Terrain, load_arena, render_arena
from tasking.instance import Task
from tasking.sim import (
    CorrectVictimPositions,
    ExploreUnseenRooms,
    HiddenVictim,
    SimConfig,
    SimResult,
    SimRobot,
    SupervisionAgent,
    World,
    run_sim,
)

ROOT = Path(__file__).resolve().parents[2]
ARENA = ROOT / "instances" / "arenas" / "usar_rooms.txt"
SEARCH = {  # the autonomous exploration strategy: one search task per room, upper_right left out
    "s_lower_left": (3.0, 3.5),
    "s_lower_middle": (8.5, 4.5),
    "s_lower_right": (13.0, 2.5),
    "s_upper_left": (2.0, 9.0),
    "s_upper_middle": (7.0, 10.0),
}
MISSION = 300.0  # five minutes, as the 7.4.1 trials
CONFIG = SimConfig(
    revisit_interval=0.0, victim_service_time=5.0, victim_position_error=1.0, delta_v=0.75, delta_l=0.75
)


def potential_victims(arena: Arena) -> list[tuple[float, float]]:
    """Room corners 0.75 m inside, on free flat cells."""
    out = []
    for _, (x0, y0, x1, y1) in arena.rooms:
        for x, y in (
            (x0 + 0.75, y0 + 0.75),
            (x1 - 0.75, y0 + 0.75),
            (x0 + 0.75, y1 - 0.75),
            (x1 - 0.75, y1 - 0.75),
        ):
            cell = int(arena.cells_of([(x, y)])[0])
            if arena.grid.ravel()[cell] == int(Terrain.FLAT):
                out.append((x, y))
    return out


def world(seed: int) -> World:
    arena = load_arena(ARENA)
    spots = potential_victims(arena)
    pick = np.random.default_rng(seed).choice(len(spots), size=5, replace=False)
    victims = [HiddenVictim(location=spots[int(k)]) for k in sorted(pick)]
    tasks = [Task(tid, "explore", revenue=50.0, location=xy, service_time=2.0) for tid, xy in SEARCH.items()]
    return World(arena, [SimRobot("hector", WHEELED, "A", sensor_radius=1.5)], tasks, victims)


def agent() -> SupervisionAgent:
    return SupervisionAgent(
        [CorrectVictimPositions(tolerance=0.5, delay=3.0), ExploreUnseenRooms(period=20.0, threshold=0.6)]
    )


def trial(seed: int, supervised: bool) -> SimResult:
    return run_sim(
        world(seed),
        allocator="greedy",
        config=CONFIG,
        seed=seed,
        until=MISSION,
        supervisors=[agent()] if supervised else [],
    )


def run(seeds: int) -> tuple[list[dict[str, Any]], dict[tuple[int, bool], SimResult]]:
    rows, keep = [], {}
    cases = [(s, sup) for s in range(seeds) for sup in (False, True)]
    for seed, sup in progress(cases, "usar_greedy"):
        res = trial(seed, sup)
        if seed == 0:
            keep[(seed, sup)] = res
        m = res.metrics
        rows.append(
            {
                "seed": seed,
                "mode": "supervised" if sup else "autonomous",
                "victims_found": m.victims_found,
                "victims_supplied": m.victims_supplied,
                "path_coverage": m.coverage,
                "tasks_done": m.tasks_done,
                "commands": len(res.commands),
                "invalid_plans": len(res.invalid_steps),
            }
        )
    return rows, keep


def summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for key in ("victims_found", "victims_supplied", "path_coverage"):
        a = [float(r[key]) for r in rows if r["mode"] == "autonomous"]
        s = [float(r[key]) for r in rows if r["mode"] == "supervised"]
        test = stats.ttest_ind(s, a, equal_var=False) if len(a) > 1 and (np.std(a) or np.std(s)) else None
        out.append(
            {
                "metric": key,
                "autonomous_mean": statistics.fmean(a),
                "autonomous_sd": statistics.stdev(a) if len(a) > 1 else 0.0,
                "supervised_mean": statistics.fmean(s),
                "supervised_sd": statistics.stdev(s) if len(s) > 1 else 0.0,
                "p_value": float(test.pvalue) if test is not None else float("nan"),
            }
        )
    return out


def plot(summ: list[dict[str, Any]], keep: dict[tuple[int, bool], SimResult], stem: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    for ax, row in zip(axes, summ, strict=True):
        ax.bar(
            ["autonomous", "supervised"],
            [row["autonomous_mean"], row["supervised_mean"]],
            yerr=[row["autonomous_sd"], row["supervised_sd"]],
            color=["C0", "C1"],
            capsize=6,
        )
        ax.set_title(f"{row['metric'].replace('_', ' ')} (p = {row['p_value']:.3g})", fontsize=10)
    fig.suptitle("7.4.1-style USAR mission, one robot, greedy allocation")
    fig.tight_layout()
    fig.savefig(stem.with_suffix(".png"), dpi=110)
    plt.close(fig)
    arena = load_arena(ARENA)
    for (seed, sup), res in keep.items():
        tasks = [*world(seed).tasks]
        name = stem.parent / f"{stem.name}_paths_{'supervised' if sup else 'autonomous'}.png"
        render_arena(arena, name, tasks=tasks, routes={"hector": res.traces["hector"]})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="3 seeds")
    ap.add_argument("--seeds", type=int, default=None, help="number of seeds (default 10)")
    ap.add_argument("--out-dir", type=Path, default=RESULTS)
    args = ap.parse_args()
    seeds = args.seeds or (3 if args.quick else 10)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    stem = "usar_greedy_quick" if args.quick else "usar_greedy"
    rows, keep = run(seeds)
    summ = summary(rows)
    lines = header(
        "7.4.1-style USAR: autonomous vs supervised, one robot, greedy",
        "bench.experiments.usar_greedy",
        [f"{seeds} seeds, {MISSION:g} s missions, victim position error sigma 1 m, sensor radius 1.5 m"],
    )
    lines += ["", "## Over seeds", ""]
    scols = list(summ[0])
    lines += md_table(scols, ([r[c] if isinstance(r[c], str) else fmt(r[c], 3) for c in scols] for r in summ))
    lines += [
        "",
        "Thesis 7.4.1 (Gazebo, 5 supervisors x 2 arenas): victims detected 1.4 -> 3.1 (p = 0.0017),",
        "path coverage 65.6 % -> 79.7 % (p = 0.023).",
        "",
        "## Per trial",
        "",
    ]
    cols = list(rows[0])
    lines += md_table(cols, ([r[c] if isinstance(r[c], str) else fmt(r[c], 3) for c in cols] for r in rows))
    csv_path = args.out_dir / f"{stem}.csv"
    write_csv(csv_path, rows)
    plot(summ, keep, args.out_dir / stem)
    write_report(lines, args.out_dir / f"{stem}.md", csv_path, args.out_dir / f"{stem}.png", True)


if __name__ == "__main__":
    main()
