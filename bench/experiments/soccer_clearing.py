"""The goalkeeper's clearing action (thesis 7.4.4, Figures 7.16-7.17) with message delay.

Run from the repository root::

    python -m bench.experiments.soccer_clearing [--quick]

Simulates ``instances/soccer.json`` (:mod:`tasking.scenarios.soccer`): an
opponent sends the ball into the own penalty area, the keeper's clearing
agent forbids the striker role to the field players, the keeper clears, the
agent cancels the forbid.  Each player allocates the roles on its own view
of the team (teammates' positions and claims, and the keeper's commands,
``d`` ticks old).  For d = 0..4 ticks (20 ticks/s) it reports the role
switches, the forbid and cancel instants, the inconsistency episodes (two
players claiming one role, or claimed roles differing from the reference
allocation on the true data) against the derived bound of ``2 d + 1``
ticks, and the same over seeded random opponent kicks.  Writes
``bench/results/soccer_clearing.md``, ``.csv`` (one row per scenario and
delay), ``soccer_clearing_timeline.csv`` (per tick, the plotted run) and
``soccer_clearing.png`` (Figure 7.17 style: each player's role over time,
forbid and cancel instants, inconsistency windows shaded).  ``--quick``
runs d = 0 and 2 and two seeds.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from bench._common import RESULTS, fmt, have_matplotlib, header, md_table, pyplot, write_csv, write_report
from tasking.scenarios.soccer import SoccerRun, load_soccer, random_kicks, simulate

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "instances" / "soccer.json"
COLOURS = {
    "striker": "tab:red",
    "goalkeeper": "tab:green",
    "libero": "tab:blue",
    "supporter": "tab:orange",
    "supporter_2": "gold",
    "assist_striker": "tab:purple",
}


def _progress(total: int, desc: str) -> Any:
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is optional
        return None
    return tqdm(total=total, desc=desc, unit="run")


def _uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "load " + ", ".join(f"{v:.2f}" for v in os.getloadavg())


def summarise(run: SoccerRun, label: str) -> dict[str, Any]:
    d, dt = run.scenario.delay, run.scenario.dt
    eps = run.episodes
    longest = max((n for _, n in eps), default=0)
    bound = 2 * d + 1 if d else 0
    times = {c.action: c.time for c in run.changes}
    return {
        "scenario": label,
        "delay_ticks": d,
        "delay_s": round(d * dt, 3),
        "forbid_t": times.get("forbid", ""),
        "cancel_t": times.get("cancel", ""),
        "switches": sum(run.switches),
        "inconsistent_ticks": int(run.inconsistent.sum()),
        "conflict_ticks": int(run.conflict.sum()),
        "episodes": len(eps),
        "longest_ticks": longest,
        "longest_s": round(longest * dt, 3),
        "bound_ticks": bound,
        "within_bound": longest <= bound,
    }


def timeline_rows(run: SoccerRun) -> list[dict[str, Any]]:
    ids = run.scenario.player_ids
    rows = []
    for k, t in enumerate(run.times.tolist()):
        row: dict[str, Any] = {
            "t": round(t, 3),
            "ball_x": round(run.ball[k, 0], 4),
            "ball_y": round(run.ball[k, 1], 4),
        }
        for i, p in enumerate(ids):
            row[f"{p}_role"] = run.role_name(int(run.claims[k, i]))
            row[f"{p}_reference"] = run.role_name(int(run.reference[k, i]))
            row[f"{p}_knows_forbid"] = int(run.forbid_known[k, i])
        row["inconsistent"] = int(run.inconsistent[k])
        rows.append(row)
    return rows


def plot(runs: list[SoccerRun], path: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(len(runs), 1, figsize=(10, 2.2 * len(runs) + 0.6), sharex=True, squeeze=False)
    for ax, run in zip(axes[:, 0], runs, strict=True):
        sc = run.scenario
        dt = sc.dt
        ids = sc.player_ids
        for i in range(len(ids)):
            y = len(ids) - 1 - i
            k = 0
            T = run.times.size
            while k < T:
                j = int(run.claims[k, i])
                e = k
                while e < T and int(run.claims[e, i]) == j:
                    e += 1
                if j >= 0:
                    name = sc.role_ids[j]
                    ax.broken_barh(
                        [(run.times[k], (e - k) * dt)], (y - 0.35, 0.7), color=COLOURS.get(name, "grey")
                    )
                k = e
        for s, n in run.episodes:
            ax.axvspan(run.times[s], run.times[s] + n * dt, color="black", alpha=0.18, lw=0)
        for c in run.changes:
            ax.axvline(c.time, color="black", ls="--" if c.action == "forbid" else ":", lw=1.2)
            left = c.action == "forbid"
            label = f"{c.action} {c.time:.2f} s"
            ax.text(
                c.time,
                len(ids) - 0.45,
                f"{label} " if left else f" {label}",
                fontsize=8,
                ha="right" if left else "left",
            )
        ax.set_yticks(range(len(ids)), [f"{p}{' (keeper)' if p == sc.keeper else ''}" for p in reversed(ids)])
        ax.set_ylim(-0.6, len(ids) + 0.1)
        ax.set_title(f"delay d = {sc.delay} ticks ({sc.delay * dt:.2f} s); shaded: inconsistent", fontsize=9)
    axes[-1, 0].set_xlabel("time (s)")
    handles = [
        plt.Rectangle((0, 0), 1, 1, color=COLOURS[r])
        for r in ("striker", "goalkeeper", "libero", "supporter")
    ]
    fig.legend(
        handles, ["striker", "goalkeeper", "libero", "supporter"], loc="upper right", ncol=4, fontsize=8
    )
    fig.suptitle(
        "Role allocation during the keeper's clearing action (thesis Figure 7.17 style)", fontsize=10
    )
    fig.tight_layout(rect=(0, 0.05, 1, 0.95))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--quick", action="store_true", help="d = 0 and 2, two seeds")
    args = ap.parse_args(argv)
    delays = [0, 2] if args.quick else [0, 1, 2, 3, 4]
    seeds = list(range(2 if args.quick else 10))
    plot_delay = 2
    scen = load_soccer(SCENARIO)
    load_before = _uptime()
    total = len(delays) * (1 + len(seeds))
    bar = _progress(total, "soccer clearing")
    runs: dict[int, SoccerRun] = {}
    rows: list[dict[str, Any]] = []
    t0 = time.process_time()
    for d in delays:
        runs[d] = simulate(scen, delay=d)
        rows.append(summarise(runs[d], "shipped"))
        if bar is not None:
            bar.update()
    seed_rows: list[dict[str, Any]] = []
    for seed in seeds:
        sc = replace(scen, kicks=random_kicks(seed, 8.0), duration=8.0, name=f"random_{seed}")
        for d in delays:
            seed_rows.append(summarise(simulate(sc, delay=d), f"seed {seed}"))
            if bar is not None:
                bar.update()
    if bar is not None:
        bar.close()
    cpu = time.process_time() - t0
    ticks = sum(int(r.times.size) for r in runs.values()) + len(seeds) * len(delays) * int(
        round(8.0 / scen.dt)
    )
    suffix = "_quick" if args.quick else ""
    md = RESULTS / f"soccer_clearing{suffix}.md"
    csv_path = RESULTS / f"soccer_clearing{suffix}.csv"
    png = RESULTS / f"soccer_clearing{suffix}.png"
    write_csv(csv_path, rows + seed_rows)
    write_csv(RESULTS / f"soccer_clearing{suffix}_timeline.csv", timeline_rows(runs[plot_delay]))
    plotted = have_matplotlib()
    if plotted:
        plot([runs[0], runs[plot_delay]], png)

    cols = [
        "delay",
        "forbid (s)",
        "cancel (s)",
        "switches",
        "inconsistent ticks",
        "episodes",
        "longest",
        "bound",
    ]

    def table_row(r: dict[str, Any]) -> list[Any]:
        return [
            f"{r['delay_ticks']} ({r['delay_s']:.2f} s)",
            fmt(r["forbid_t"]) if r["forbid_t"] != "" else "-",
            fmt(r["cancel_t"]) if r["cancel_t"] != "" else "-",
            r["switches"],
            r["inconsistent_ticks"],
            r["episodes"],
            f"{r['longest_ticks']} ({r['longest_s']:.2f} s)",
            r["bound_ticks"],
        ]

    agg = []
    for d in delays:
        sel = [r for r in seed_rows if r["delay_ticks"] == d]
        agg.append(
            [
                d,
                len(sel),
                sum(r["episodes"] for r in sel),
                max(r["longest_ticks"] for r in sel),
                2 * d + 1 if d else 0,
                sum(not r["within_bound"] for r in sel),
            ]
        )
    lines = header(
        "Goalkeeper clearing action with message delay (thesis 7.4.4, Figure 7.17 style)",
        "bench.experiments.soccer_clearing",
        [
            f"Scenario: `{SCENARIO.relative_to(ROOT)}` (`tasking.scenarios.soccer.reference_scenario()`): "
            f"tactic {scen.tactic}, alpha {scen.alpha}, beta {scen.beta} s, tick {scen.dt} s, "
            f"{scen.duration} s; keeper {scen.keeper}",
            f"Load before the run: `{load_before}`",
            f"Load after the run: `{_uptime()}`",
            f"CPU time: {cpu:.1f} s for {ticks} simulated ticks "
            f"({1000 * cpu / max(ticks, 1):.2f} ms per tick, "
            "three allocations plus the reference per tick)",
        ],
    )
    lines += [
        "## Shipped scenario",
        "",
        *md_table(cols, [table_row(r) for r in rows]),
        "",
        "Forbid and cancel are the clearing agent's instants (the keeper has the command from the next tick, "
        "the field players `d` ticks later). An episode is a run of inconsistent ticks: two players claim "
        "one role, or the claimed roles differ from the reference allocation every player would compute "
        "from the true data. Bound: `2 d + 1` ticks (the command reaches the field players after `d` ticks; "
        "a conflicting claim made on the first tick they have it is seen `d + 1` ticks later; see the "
        "`tasking.scenarios.soccer` docstring).",
        "",
        f"## Random opponent kicks ({len(seeds)} seeds, 8 s each, `random_kicks(seed, 8.0)`)",
        "",
        *md_table(
            ["delay (ticks)", "runs", "episodes", "longest (ticks)", "bound", "runs over the bound"], agg
        ),
        "",
        f"Plot: d = 0 (top) and d = {plot_delay} (bottom); dashed line = forbid, dotted = cancel, "
        f"grey = inconsistent ticks. Per-tick data of the d = {plot_delay} run: "
        f"`soccer_clearing{suffix}_timeline.csv`.",
    ]
    write_report(lines, md, csv_path, png, plotted)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
