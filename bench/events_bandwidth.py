"""Bandwidth to the supervisor under policy sets, against sending every event.

Run from the repository root::

    python -m bench.events_bandwidth

Replays the recorded (simulated) USAR mission ``instances/events/usar_stream.jsonl``
(3 robots, 120 s) through ``instances/events/usar_rules.json`` with each
policy set of :func:`tasking.events.demos.usar_policy_sets` (``supervision``
is ``instances/events/usar_policies.json``) and counts the bytes of the
compact JSON of the events that reach the supervisor. Two baselines: the
raw stream as the robots produce it (no event processing), and ``all``:
every event, raw and complex, sent. Writes
``bench/results/events_bandwidth.{md,csv,png}`` (the PNG only with matplotlib).
"""

from __future__ import annotations

import sys
from pathlib import Path

from bench._common import RESULTS, have_matplotlib, header, md_table, pyplot, write_csv
from tasking.events import (
    Event,
    Pipeline,
    PolicyManager,
    RecordedAnswers,
    TagRegistry,
    demos,
    load_rules,
    read_stream,
)

ROOT = Path(__file__).resolve().parent.parent
STREAM = ROOT / "instances" / "events" / "usar_stream.jsonl"
RULES = ROOT / "instances" / "events" / "usar_rules.json"


def size(ev: Event) -> int:
    return len(ev.to_json().encode("utf-8"))


class Meter:
    """Cumulative bytes of the sent events over time."""

    def __init__(self) -> None:
        self.total = 0
        self.times: list[float] = []
        self.cum: list[int] = []

    def on_send(self, ev: Event) -> None:
        self.total += size(ev)
        self.times.append(ev.time)
        self.cum.append(self.total)


def main(argv: list[str] | None = None) -> int:
    stream = read_stream(STREAM)
    rules = load_rules(RULES)
    duration = stream[-1].time - stream[0].time
    raw_bytes = sum(size(e) for e in stream)
    rows = []
    curves: dict[str, tuple[list[float], list[int]]] = {}
    raw_t, raw_c, acc = [], [], 0
    for e in stream:
        acc += size(e)
        raw_t.append(e.time)
        raw_c.append(acc)
    curves["raw stream (no event processing)"] = (raw_t, raw_c)
    for name, ps in demos.usar_policy_sets().items():
        meter = Meter()
        on_send = meter.on_send
        times, cum = meter.times, meter.cum
        mgr = PolicyManager.from_set(ps, TagRegistry(rules.tags), resolver=RecordedAnswers(dict(ps.answers)))
        pipe = Pipeline(rules, mgr, start=stream[0].time, on_send=on_send, measure_bytes=True)
        pipe.run(stream)
        pipe.finish()
        s = pipe.summary()
        assert s.total.bytes_sent == meter.total
        rows.append(
            {
                "policy_set": name,
                "default": "communicative" if ps.default.value == "S+" else "silent",
                "mode": ps.mode.value,
                "policies": len(ps.policies),
                "events": s.events,
                "sent": s.sent,
                "bytes_sent": s.total.bytes_sent,
                "bytes_all": s.total.bytes,
                "pct_of_all": 100.0 * s.total.bytes_sent / s.total.bytes,
                "pct_of_raw": 100.0 * s.total.bytes_sent / raw_bytes,
                "bytes_per_s": s.total.bytes_sent / duration,
                "conflicts": " ".join(s.conflicts),
            }
        )
        curves[f"{name} ({'all events' if name == 'all' else ps.mission})"] = (times, cum)
    extra = [
        f"Stream: `{STREAM.relative_to(ROOT)}`: {len(stream)} raw events, {raw_bytes:,} bytes, "
        f"{duration:.1f} s, robots {', '.join(sorted({e.robot for e in stream}))}",
        f"Rules: `{RULES.relative_to(ROOT)}` ({len(rules.operators)} operators)",
        "Bytes: compact JSON (UTF-8) of each event as the supervisor would receive it, tags included",
    ]
    lines = header("Bandwidth to the supervisor under policy sets", "bench.events_bandwidth", extra)
    table = [
        (
            r["policy_set"],
            r["default"],
            r["mode"],
            r["policies"],
            r["sent"],
            f"{r['bytes_sent']:,}",
            f"{r['pct_of_all']:.1f}",
            f"{r['pct_of_raw']:.1f}",
            f"{r['bytes_per_s']:.0f}",
        )
        for r in rows
    ]
    rate = f"{raw_bytes / duration:.0f}"
    table.insert(0, ("raw stream", "-", "-", "-", len(stream), f"{raw_bytes:,}", "-", "100.0", rate))
    columns = (
        "policy set",
        "default",
        "conflict mode",
        "policies",
        "events sent",
        "bytes sent",
        "% of all",
        "% of raw",
        "bytes/s",
    )
    lines += md_table(columns, table)
    n_all, b_all = rows[0]["events"], rows[0]["bytes_all"]
    lines += ["", f"All events (raw + complex) per run: {n_all:,}, {b_all:,} bytes.", ""]
    for name, ps in demos.usar_policy_sets().items():
        pols = ", ".join(f"{p.policy.value} {p.tag}" for p in ps.policies) or "none"
        answers = ", ".join(f"{t}: {a.value}" for t, a in ps.answers)
        lines.append(f"- `{name}`: {pols}" + (f"; recorded answers {answers}" if answers else ""))
    write_csv(RESULTS / "events_bandwidth.csv", rows)
    if have_matplotlib():
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for label, (ts, cs) in curves.items():
            ys = [c / 1000 for c in cs]
            xs = [stream[0].time, *ts, stream[-1].time]
            ax.step(xs, [0, *ys, ys[-1] if ys else 0], where="post", label=label)
        ax.set_xlabel("mission time (s)")
        ax.set_ylabel("cumulative kB sent to the supervisor")
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_title("Bandwidth under policy sets (simulated USAR mission, 3 robots)")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(RESULTS / "events_bandwidth.png", dpi=120)
        plt.close(fig)
        lines += ["", "![cumulative bytes](events_bandwidth.png)"]
    else:
        lines += ["", "(matplotlib not installed: no figure)"]
    (RESULTS / "events_bandwidth.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
