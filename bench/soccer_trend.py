"""Soccer trend monitoring (thesis 7.3) on the shipped goal sequence, as Figure 7.2.

Run from the repository root::

    python -m bench.soccer_trend

Turns ``instances/events/soccer_goals.json`` into the referee box's score
events, runs :func:`tasking.events.demos.soccer_trend_rules` (goals E1/E2 as
raises of the score, own and opponent runs as sequences of sequences,
superiority over the last n = 2..5 goals as counts and filters) and draws
the events in the manner of Figure 7.2: own goals as blue circles, opponent
goals as red triangles, own runs as blue crosses, opponent runs as red
stars, and for each n a bar that is blue (own superiority), red (opponent)
or yellow (balanced) from each goal to the next. The goal sequence is
illustrative (see the file's ``note``): the thesis text does not list the
goal times. Writes ``bench/results/soccer_trend.md`` and ``.png`` (the PNG
only with matplotlib).
"""

from __future__ import annotations

import sys
from pathlib import Path

from bench._common import RESULTS, have_matplotlib, header, md_table, pyplot
from tasking.events import Engine, Event, demos

ROOT = Path(__file__).resolve().parent.parent
GOALS = ROOT / "instances" / "events" / "soccer_goals.json"
COLOURS = {"own": "tab:blue", "opponent": "tab:red", "balanced": "gold"}


def superiority(events: list[Event], n: int) -> list[tuple[float, str]]:
    return [
        (e.time, e.type.split(".")[1])
        for e in events
        if e.type.startswith("superiority.") and e.type.endswith(f".last{n}")
    ]


def main(argv: list[str] | None = None) -> int:
    goals, meta = demos.load_goals(GOALS)
    rules = demos.soccer_trend_rules()
    engine = Engine(rules.operators)
    engine.run(demos.goal_events(goals))
    engine.finish()
    evs = engine.events
    periods = meta.get("periods", [])
    end = max([p["end"] for p in periods] + [goals[-1].time + 60])
    own_runs = [e.time for e in evs if e.type == "run.own"]
    opp_runs = [e.time for e in evs if e.type == "run.opponent"]
    sup = {n: superiority(evs, n) for n in demos.TREND_NS}

    lines = header(
        "Soccer trend monitoring (thesis 7.3, Figure 7.2 style)",
        "bench.soccer_trend",
        [
            f"Goal sequence: `{GOALS.relative_to(ROOT)}` ({len(goals)} goals; illustrative, "
            "constructed from the narrative of 7.3, not the recorded match)",
            f"Rules: `tasking.events.demos.soccer_trend_rules()` = `instances/events/soccer_rules.json` "
            f"({len(rules.operators)} operators)",
        ],
    )
    own = opp = 0
    rows = []
    for g in goals:
        if g.team == "own":
            own += 1
        else:
            opp += 1
        marks = []
        if g.time in own_runs:
            marks.append("own run")
        if g.time in opp_runs:
            marks.append("opponent run")
        states = {n: dict(sup[n]).get(g.time, "-") for n in demos.TREND_NS}
        rows.append(
            (
                f"{g.time / 60:.1f}",
                g.team,
                f"{own}:{opp}",
                ", ".join(marks) or "-",
                *(states[n] for n in demos.TREND_NS),
            )
        )
    lines += md_table(
        ("minute", "goal", "score", "run", *(f"last {n}" for n in demos.TREND_NS)),
        rows,
    )
    lines += [
        "",
        f"Own runs at {', '.join(f'{t / 60:.1f}' for t in own_runs)} min; opponent runs at "
        f"{', '.join(f'{t / 60:.1f}' for t in opp_runs)} min.",
    ]
    if have_matplotlib():
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(10, 4.2))
        y_goal, y_run = len(demos.TREND_NS) + 1.6, len(demos.TREND_NS) + 0.8
        for n_i, n in enumerate(demos.TREND_NS):
            y = len(demos.TREND_NS) - 1 - n_i
            states = sup[n]
            for k, (t, state) in enumerate(states):
                t_next = states[k + 1][0] if k + 1 < len(states) else end
                ax.broken_barh([(t / 60, (t_next - t) / 60)], (y - 0.35, 0.7), color=COLOURS[state])
        own_t = [g.time / 60 for g in goals if g.team == "own"]
        opp_t = [g.time / 60 for g in goals if g.team == "opponent"]
        ax.scatter(own_t, [y_goal] * len(own_t), marker="o", color="tab:blue", label="own goal (E1)")
        ax.scatter(opp_t, [y_goal] * len(opp_t), marker="^", color="tab:red", label="opponent goal (E2)")
        ax.scatter(
            [t / 60 for t in own_runs],
            [y_run] * len(own_runs),
            marker="x",
            s=70,
            color="tab:blue",
            label="own run",
        )
        ax.scatter(
            [t / 60 for t in opp_runs],
            [y_run] * len(opp_runs),
            marker="*",
            s=110,
            color="tab:red",
            label="opponent run",
        )
        for p in periods:
            ax.axvline(p["start"] / 60, color="grey", lw=0.8, ls="--")
            ax.text((p["start"] + p["end"]) / 120, y_goal + 0.55, p["name"], ha="center", fontsize=8)
        ax.set_yticks(
            [*range(len(demos.TREND_NS)), y_run, y_goal],
            [*(f"last {n} goals" for n in reversed(demos.TREND_NS)), "runs", "goals"],
        )
        ax.set_xlim(0, end / 60)
        ax.set_ylim(-0.7, y_goal + 1.0)
        ax.set_xlabel("match time (min)")
        from matplotlib.patches import Patch

        handles, _ = ax.get_legend_handles_labels()
        handles += [
            Patch(color=c, label=f"{k} superiority" if k != "balanced" else "balanced")
            for k, c in COLOURS.items()
        ]
        ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        ax.set_title("Goals and resulting events (Figure 7.2 style)")
        fig.tight_layout()
        fig.savefig(RESULTS / "soccer_trend.png", dpi=120)
        plt.close(fig)
        lines += ["", "![trend](soccer_trend.png)"]
    else:
        lines += ["", "(matplotlib not installed: no figure)"]
    (RESULTS / "soccer_trend.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
