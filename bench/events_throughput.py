"""Throughput and latency of the event pipeline: ten operators, tagging and the policy filter.

Run from the repository root::

    python -m bench.events_throughput            # 300,000 events, 5 repeats
    python -m bench.events_throughput --quick    # 50,000 events, 2 repeats

The pipeline has one operator of each kind of thesis 4.1.3 plus the
filter (change, negation, and, or, sequence, sequence with a negated
second event, count over a timespan, count over the last n, collection,
filter), the tag registry (automatic prefixes plus manual patterns) and a
policy manager with five tag policies and one conflict (last-wins mode).
The input is a synthetic stream of 14 event types from 3 robots, built
before timing (deterministic, seed 0) and frozen out of the garbage
collector's scans (``gc.freeze``; a live system does not hold its whole
input in memory). The process is pinned to one core.

Throughput: input events per second through ``Pipeline.run`` (median of
the repeats); the raised events are processed too. Latency: the time of
each ``Pipeline.push`` (everything an event triggers, including
timeouts that fire before it), measured with ``perf_counter_ns`` in a
separate pass, as percentiles. Writes ``bench/results/events_throughput.md``
(``events_throughput_quick.md`` with ``--quick``).
"""

from __future__ import annotations

import argparse
import gc
import os
import random
import statistics
import sys
import time

from bench._common import RESULTS, header, md_table
from tasking.events import (
    And,
    Change,
    Count,
    Event,
    Expression,
    Filter,
    FollowedBy,
    Gather,
    Negation,
    Or,
    Pipeline,
    Policy,
    PolicyManager,
    Rules,
    TagConfig,
    TagRegistry,
)

TARGET = 100_000.0

TYPES = (
    "sensor.temperature",
    "robot.pose",
    "motion.wantsToMove",
    "motion.wantsToStop",
    "contact.left",
    "contact.right",
    "victim.seeEvidence",
    "victim.found",
    "material.leg",
    "material.seat",
    "battery.level",
    "signOfLife",
    "kick.forward",
    "robot.fall",
)
WEIGHTS = (10, 12, 6, 2, 6, 6, 2, 1, 3, 1, 4, 8, 2, 1)


def rules() -> Rules:
    ops = [
        Change(output="sensor.hot", input="sensor.temperature", value="t", threshold=60.0),
        Negation(output="victim.none", event="victim.seeEvidence", within=5.0),
        And(output="contact.both", events=("contact.left", "contact.right"), within=0.1),
        Or(output="victim.any", events=("victim.seeEvidence", "victim.found")),
        FollowedBy(output="kick.unstable", first="kick.forward", second="robot.fall", within=2.0),
        FollowedBy(
            output="robot.stuck",
            first="motion.wantsToMove",
            second="!robot.pose",
            within=0.3,
            interrupt=("motion.wantsToStop",),
            max_pending=1,
        ),
        Count(output="contact.rate", events=("contact.both",), within=10.0),
        Count(output="battery.trend", events=("battery.level",), last=5),
        Gather(output="machine.ready", require=(("material.leg", 4), ("material.seat", 1))),
        Filter(
            output="battery.low",
            events=("battery.trend",),
            condition=Expression("count == 5"),
        ),
    ]
    tags = TagConfig(
        manual=(
            ("robot.status", ("signOfLife", "battery.*", "sensor.*")),
            ("navigation", ("robot.*", "motion.*")),
            ("perception", ("victim.seeEvidence", "sensor.temperature")),
        )
    )
    return Rules.of(ops, tags)


def manager(r: Rules) -> PolicyManager:
    m = PolicyManager(TagRegistry(r.tags), default="silent")
    m.define("victim", Policy.SEND)
    m.define("perception", Policy.SUPPRESS)  # conflict on victim.seeEvidence
    m.define("machine", Policy.SEND)
    m.define("robot.status", Policy.SUPPRESS)
    m.define("criticality.warning", Policy.SEND)
    return m


def stream(n: int, seed: int = 0) -> list[Event]:
    rng = random.Random(seed)
    robots = ("r1", "r2", "r3")
    kinds = rng.choices(TYPES, weights=WEIGHTS, k=n)
    out = []
    t = 0.0
    for k in kinds:
        t += 0.01
        robot = robots[rng.randrange(3)]
        if k == "sensor.temperature":
            ev = Event(k, t, robot, params={"t": rng.uniform(20.0, 80.0)})
        elif k == "robot.pose":
            ev = Event(k, t, robot, location=(rng.random(), rng.random()))
        elif k == "battery.level":
            ev = Event(k, t, robot, params={"level": rng.randrange(100)})
        else:
            ev = Event(k, t, robot)
        out.append(ev)
    return out


def run_once(r: Rules, events: list[Event]) -> tuple[float, Pipeline]:
    pipe = Pipeline(r, manager(r), start=0.0, on_send=lambda e: None)
    t0 = time.perf_counter()
    pipe.run(events)
    pipe.finish()
    return time.perf_counter() - t0, pipe


def latencies(r: Rules, events: list[Event]) -> list[int]:
    pipe = Pipeline(r, manager(r), start=0.0, on_send=lambda e: None)
    push = pipe.push
    clock = time.perf_counter_ns
    out = [0] * len(events)
    for i, ev in enumerate(events):
        t0 = clock()
        push(ev)
        out[i] = clock() - t0
    return out


def pct(sorted_ns: list[int], q: float) -> float:
    k = min(len(sorted_ns) - 1, max(0, round(q / 100 * (len(sorted_ns) - 1))))
    return sorted_ns[k] / 1000.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--events", type=int, default=None)
    ap.add_argument("--repeats", type=int, default=None)
    args = ap.parse_args(argv)
    n = args.events or (50_000 if args.quick else 300_000)
    repeats = args.repeats or (2 if args.quick else 5)
    # the header first: nproc and the CPU as the machine has them, before pinning
    head = header(
        "Event pipeline throughput (ten operators + tagging + policy filter)",
        "bench.events_throughput",
    )
    pinned = "not pinned"
    if hasattr(os, "sched_setaffinity"):
        try:
            core = min(os.sched_getaffinity(0))
            os.sched_setaffinity(0, {core})
            pinned = f"pinned to core {core}"
        except OSError:
            pass
    r = rules()
    events = stream(n)
    # the pre-built input list is benchmark scaffolding: keep it out of the collector's scans
    gc.collect()
    gc.freeze()
    run_once(r, events[: min(n, 20_000)])  # warm-up
    times = []
    pipe = None
    for _ in range(repeats):
        dt, pipe = run_once(r, events)
        times.append(dt)
    assert pipe is not None
    med = statistics.median(times)
    rate = n / med
    s = pipe.summary()
    lat = sorted(latencies(r, events))
    rows = [
        ("input events", f"{n:,}"),
        ("events processed (input + raised)", f"{s.events:,}"),
        ("raised by the operators", f"{s.events - n:,}"),
        ("sent / suppressed", f"{s.sent:,} / {s.suppressed:,}"),
        ("repeats, median seconds", f"{repeats}, {med:.3f}"),
        ("all runs, seconds", ", ".join(f"{t:.3f}" for t in times)),
        ("**throughput, input events/s (median)**", f"**{rate:,.0f}**"),
        ("throughput, all processed events/s", f"{s.events / med:,.0f}"),
        ("target", f">= {TARGET:,.0f} input events/s: {'met' if rate >= TARGET else 'NOT met'}"),
    ]
    lrows = [(q, f"{pct(lat, q):.2f}") for q in (50.0, 90.0, 99.0, 99.9)] + [
        ("max", f"{lat[-1] / 1000:.2f}"),
        ("mean", f"{statistics.fmean(lat) / 1000:.2f}"),
    ]
    lines = head[:-1] + [
        f"- One core: {pinned}; single thread, pure Python, no event log",
        "- Input built before timing and excluded from GC scans (`gc.freeze()`)",
        "",
    ]
    lines += md_table(("quantity", "value"), rows)
    lines += ["", "Latency of one `Pipeline.push` (microseconds, timer overhead included):", ""]
    lines += md_table(("percentile", "µs"), lrows)
    lines += ["", "Operators:", ""]
    lines += [f"- `{op.kind}` -> `{op.output}`" for op in r.operators]
    out = RESULTS / ("events_throughput_quick.md" if args.quick else "events_throughput.md")
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0 if rate >= TARGET else 1


if __name__ == "__main__":
    sys.exit(main())
