"""Events per second through Zenoh between two processes, and latency from a robot's event to the log.

Run from the repository root::

    python -m bench.net_throughput [--events N] [--rate R]

The supervisor (this process: a LiveMission on remote robots, paced by the
console's driver, tick 50 ms) listens on a free loopback port; one
``tasking robot``-style agent process (robot ``uav1`` of
``instances/scenarios/two_rooms.json``) connects and emits synthetic
``bench.tick`` events (communicative policies, so all are sent):

- *throughput*: N events as fast as the agent can commit them (outbox in
  memory, and in an SQLite file), counted from the first to the last
  reaching the supervisor's log;
- *latency*: events at R per second; for each, the wall time from its
  creation on the robot to the supervisor's log listener (same machine,
  same clock), p50/p95/max.

Writes ``bench/results/net_throughput.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "instances" / "scenarios" / "two_rooms.json"


class Flood:
    """A RobotSource emitting ``n`` events, ``rate`` per wall second (0: as fast as possible)."""

    def __init__(self, n: int, rate: float, inner: Any) -> None:
        self.n, self.rate, self.inner = n, rate, inner
        self.k = 0
        self.t0: float | None = None

    def advance(self, t: float) -> list[Any]:
        from tasking.events import Event

        evs = [e for e in self.inner.advance(t) if e.type == "signOfLife"]
        now = time.time()
        if self.t0 is None:
            self.t0 = now
        due = self.n if self.rate <= 0 else min(self.n, int((now - self.t0) * self.rate) + 1)
        due = min(due, self.k + 2000)
        while self.k < due:
            params = {"k": self.k, "wall": time.time()}
            evs.append(Event(type="bench.tick", time=t, robot="uav1", params=params))
            self.k += 1
        return evs

    def report(self) -> dict[str, Any]:
        return dict(self.inner.report())

    def assign(self, route: Any, tasks: Any) -> None:
        return None  # the bench robot stays put


def robot_side(port: int, n: int, rate: float, outbox: str | None) -> int:
    from tasking.net.outbox import Outbox
    from tasking.net.robot import RobotAgent, SimRobotSource
    from tasking.net.transport import zenoh_transport
    from tasking.sim import load_scenario

    sc = load_scenario(SCENARIO)
    src = Flood(n, rate, SimRobotSource(sc.world, "uav1", config=sc.config))
    tr = zenoh_transport(connect=f"tcp/127.0.0.1:{port}")
    agent = RobotAgent(
        tr, src, mission=sc.name, robot="uav1", outbox=Outbox(outbox, robot="uav1", mission=sc.name),
        sign_of_life_period=sc.config.sign_of_life_period,
    )
    stop = threading.Event()
    threading.Timer(120, stop.set).start()
    while not stop.is_set():
        agent.step()
        if src.k >= n and len(agent.outbox) == 0:
            break
        time.sleep(0.002)
    time.sleep(0.5)
    agent.close()
    tr.close()
    os._exit(0)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def one_run(n: int, rate: float, outbox: str | None) -> dict[str, Any]:
    from tasking.console.driver import Driver
    from tasking.net.fleet import SupervisorLink, connect_mission
    from tasking.net.transport import zenoh_transport
    from tasking.sim import load_scenario
    from tasking.sim.live import LiveMission

    sc = load_scenario(SCENARIO)
    port = free_port()
    tr = zenoh_transport(listen=f"tcp/127.0.0.1:{port}")
    link = SupervisorLink(tr, sc.world, mission=sc.name, config=sc.config)
    mission = LiveMission(sc.world, allocator="greedy", config=sc.config, name=sc.name,
                          lost_after=1e9, fleet=link.fleet, victim_queries=False, until=1e6)
    connect_mission(mission, link)
    arrivals: list[tuple[float, float]] = []

    def on(kind: str, data: Any) -> None:
        if kind == "event" and data.get("type") == "bench.tick":
            arrivals.append((time.time(), float(data["params"]["wall"])))

    mission.subscribe(on)
    link.start()
    cmd = [sys.executable, "-m", "bench.net_throughput", "--robot-side", str(port), str(n), str(rate)]
    if outbox:
        cmd.append(outbox)
    proc = subprocess.Popen(cmd, cwd=ROOT)
    driver = Driver(mission, speed=1.0)
    try:
        deadline = time.monotonic() + 150
        driver.start()
        while len(arrivals) < n and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        time.sleep(0.3)
    finally:
        proc.kill()
        proc.wait()
        driver.stop()
        link.close()
        mission.close()
        tr.close()
    lat = sorted((a - w) * 1000.0 for a, w in arrivals)
    span = arrivals[-1][0] - arrivals[0][0] if len(arrivals) > 1 else float("nan")
    return {
        "received": len(arrivals),
        "sent": n,
        "duplicates": link.robots["uav1"].duplicates,
        "per_s": (len(arrivals) - 1) / span if span > 0 else float("nan"),
        "p50": statistics.median(lat) if lat else float("nan"),
        "p95": lat[int(0.95 * (len(lat) - 1))] if lat else float("nan"),
        "max": lat[-1] if lat else float("nan"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--events", type=int, default=5000)
    ap.add_argument("--rate", type=float, default=200.0)
    ap.add_argument("--robot-side", nargs="+", default=None)
    a = ap.parse_args(argv)
    if a.robot_side:
        port, n, rate = int(a.robot_side[0]), int(a.robot_side[1]), float(a.robot_side[2])
        return robot_side(port, n, rate, a.robot_side[3] if len(a.robot_side) > 3 else None)
    from bench._common import RESULTS, header, md_table

    load = Path("/proc/loadavg").read_text().split()[:3]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, n, rate, box in (
            ("flood, outbox in memory", a.events, 0.0, None),
            ("flood, outbox SQLite file", a.events, 0.0, str(Path(tmp) / "flood.sqlite")),
            (f"{a.rate:g} events/s, outbox SQLite file", min(a.events, int(a.rate * 10)), a.rate,
             str(Path(tmp) / "paced.sqlite")),
        ):
            r = one_run(n, rate, box)
            rows.append((label, f"{r['received']}/{r['sent']}", r["duplicates"], f"{r['per_s']:.0f}",
                         f"{r['p50']:.1f}", f"{r['p95']:.1f}", f"{r['max']:.1f}"))
            print(label, json.dumps(r), flush=True)
    extra = [
        "Two processes on the loopback, Zenoh peer mode; the supervisor's driver ticks every 50 ms, so an "
        "event waits up to one tick before it is logged",
        "Latency: robot's time.time() at the event's creation to the supervisor's log listener (same clock)",
        f"Load average at the start: {' '.join(load)}",
    ]
    lines = header("Events through Zenoh between two processes", "bench.net_throughput", extra)
    cols = ("run", "logged/sent", "duplicates dropped", "events/s", "p50 ms", "p95 ms", "max ms")
    lines += ["", *md_table(cols, rows), ""]
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "net_throughput.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
