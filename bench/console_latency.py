"""Latency of the supervisor console: events streamed into a running console, measured in the browser.

Run from the repository root::

    python -m bench.console_latency                 # 20 robots, 200 events/s for 20 s, and the screenshot
    python -m bench.console_latency --quick         # 5 s of stream
    python -m bench.console_latency --screenshot-only

A :class:`~tasking.sim.live.LiveMission` with 20 robots (wheeled, tracked
and UAVs on the RoboCup 2009 arena, greedy allocation) is paced by the
console's :class:`~tasking.console.driver.Driver` at a quarter of real time
(so it is still running when the stream ends) and served by ``create_app``
+ uvicorn on 127.0.0.1.  A generator thread creates events at ``--rate``
per second, round robin over the robots (1 in 25 a warning), each with its
creation wall time in ``params.created``, and hands each to
``LiveMission.ingest`` at once (the path of events from outside the
simulator; ``POST /api/events`` ends there too).  Headless Debian Chromium
(Playwright) shows the page; the page records, per event, when it arrived
and when its timeline row was in the DOM (``window.__console.events``).

Figures: creation -> in the DOM (everything: the driver's next step, tags
and policies, the SQLite log, the WebSocket, the page), and server send
(``sent_at``) -> in the DOM, p50 / p95 / p99 / max; events lost.
Responsiveness, measured in the page during the stream: the gaps between
animation frames, long tasks (> 50 ms, ``PerformanceObserver``), and a
click probe (twice a second a click on a timeline row, time until the
event-detail drawer is filled and the next frame has run).

The screenshot ``bench/results/console.png`` is the shipped
``instances/scenarios/robocup2009.json`` at 4x speed, mid-mission, after
the supervisor assigned task 7 to the UAV through the page (as in 7.4.2).
Writes ``bench/results/console_latency.md`` (``_quick`` with ``--quick``).
"""

from __future__ import annotations

import argparse
import json
import shutil
import socket
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from bench._common import RESULTS, header, md_table, version_of

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "instances" / "scenarios" / "robocup2009.json"
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
TYPES = ("wheeled", "tracked", "uav")

PROBES = """() => {
  const P = window.__benchProbe = {frames: [], longtasks: [], clicks: [], running: true};
  let last = performance.now();
  const frame = (t) => { P.frames.push(t - last); last = t; if (P.running) requestAnimationFrame(frame); };
  requestAnimationFrame(frame);
  try {
    new PerformanceObserver((list) => { for (const e of list.getEntries()) P.longtasks.push(e.duration); })
      .observe({entryTypes: ['longtask']});
  } catch (e) { P.longtasks = null; }
  P.timer = setInterval(() => {
    const row = document.querySelector('#timeline [data-event-id]');
    if (!row) return;
    const t0 = performance.now();
    row.click();
    const ok = document.querySelector('#event-detail .detail-body').innerHTML.length > 0;
    requestAnimationFrame(() => P.clicks.push(ok ? performance.now() - t0 : -1));
  }, 500);
}"""


def _scenario_file(tmp: Path, robots: int) -> Path:
    """robocup2009.json with ``robots`` robots (types and starts A, B, C in turn), greedy."""
    data = json.loads(SCENARIO.read_text())
    for key in ("arena", "tasks"):
        data[key] = str((SCENARIO.parent / data[key]).resolve())
    data["name"] = f"robocup2009_{robots}robots"
    data["robots"] = [{"id": f"r{k:02d}", "type": TYPES[k % 3], "start": "ABC"[k % 3]} for k in range(robots)]
    data["planner"] = {"allocator": "greedy"}
    path = tmp / "bench_scenario.json"
    path.write_text(json.dumps(data))
    return path


class Server:
    """A console on a LiveMission, in a daemon thread on a free loopback port."""

    def __init__(self, mission: Any, speed: float) -> None:
        import uvicorn

        from tasking.console.app import create_app
        from tasking.console.driver import Driver

        self.mission = mission
        self.driver = Driver(mission, speed=speed)
        app = create_app(mission, driver=self.driver)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.bind(("127.0.0.1", 0))
        self.url = f"http://127.0.0.1:{self.sock.getsockname()[1]}/"
        self.server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True)

    def __enter__(self) -> Server:
        self.thread.start()
        deadline = time.monotonic() + 30
        while not self.server.started and time.monotonic() < deadline:
            time.sleep(0.05)
        if not self.server.started:
            raise RuntimeError("the console server did not start within 30 s")
        return self

    def __exit__(self, *exc: object) -> None:
        self.server.should_exit = True
        self.thread.join(10)
        self.driver.stop()
        self.mission.close()
        self.sock.close()


def _browser(p: Any) -> Any:
    exe = shutil.which("chromium")
    if exe is None:
        raise SystemExit("bench.console_latency: Debian's chromium is not on PATH (apt-get install chromium)")
    return p.chromium.launch(executable_path=exe, headless=True, args=ARGS)


def _pct(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    s = sorted(values)
    k = min(len(s) - 1, max(0, round(q / 100 * (len(s) - 1))))
    return s[k]


def _row(name: str, values: list[float], unit_scale: float = 1.0) -> list[str]:
    v = [x * unit_scale for x in values]
    if not v:
        return [name, "0", "-", "-", "-", "-"]
    return [
        name,
        str(len(v)),
        f"{statistics.median(v):.1f}",
        f"{_pct(v, 95):.1f}",
        f"{_pct(v, 99):.1f}",
        f"{max(v):.1f}",
    ]


def _stream(
    mission: Any, rate: float, seconds: float, robots: list[str], stop: threading.Event
) -> list[float]:
    """Create and ingest ``rate`` events per second for ``seconds``; their creation wall times."""
    from tasking.events.event import event_from_dict

    created: list[float] = []
    period = 1.0 / rate
    start = time.monotonic()
    n = int(rate * seconds)
    last_t = 0.0
    for i in range(n):
        if stop.is_set():
            break
        due = start + i * period
        pause = due - time.monotonic()
        if pause > 0:
            time.sleep(pause)
        rid = robots[i % len(robots)]
        warn = i % 25 == 0
        last_t = max(last_t, mission.time)
        now = time.time()
        ev = event_from_dict(
            {
                "type": "bench.warning" if warn else "bench.status",
                "time": last_t,
                "robot": rid,
                "criticality": "warning" if warn else "information",
                "tags": ["bench", "warning" if warn else "status"],
                "location": [1.0 + (i % len(robots)) * 1.3, 2.0 + (i % 7) * 2.2],
                "params": {"seq": i, "created": now},
            }
        )
        mission.ingest([ev])
        created.append(now)
    return created


def latency(rate: float, seconds: float, robots: int, shot: bool = True) -> dict[str, Any]:
    """Run the streamed-events measurement; the figures."""
    from playwright.sync_api import sync_playwright

    from tasking.sim import load_scenario
    from tasking.sim.live import LiveMission

    with tempfile.TemporaryDirectory() as tmp:
        sc = load_scenario(_scenario_file(Path(tmp), robots))
        mission = LiveMission(
            sc.world,
            allocator="greedy",
            name=sc.name,
            config=sc.config,
            seed=sc.seed,
            log_path=Path(tmp) / "log.sqlite",
            victim_queries=False,
            incumbent_queries=False,
        )
        ids = [r.id for r in sc.world.robots]
        with Server(mission, speed=0.25) as srv, sync_playwright() as p:
            srv.driver.start()
            browser = _browser(p)
            try:
                page = browser.new_page(viewport={"width": 1600, "height": 1000})
                page.goto(srv.url)
                page.wait_for_function("() => window.__console && window.__console.connected", timeout=30_000)
                page.wait_for_selector("#robots [data-robot-card]", timeout=30_000)
                page.wait_for_timeout(1000)
                page.evaluate(PROBES)
                cdp = page.context.new_cdp_session(page)
                cdp.send("Performance.enable")
                m0 = {m["name"]: m["value"] for m in cdp.send("Performance.getMetrics")["metrics"]}
                load_before = Path("/proc/loadavg").read_text().split()[:3]
                stop = threading.Event()
                out: dict[str, list[float]] = {}

                def produce() -> None:
                    out["created"] = _stream(mission, rate, seconds, ids, stop)

                gen = threading.Thread(target=produce, daemon=True)
                t0 = time.monotonic()
                gen.start()
                # the stream runs in its thread; the page keeps the browser busy meanwhile
                while gen.is_alive() and time.monotonic() - t0 < seconds + 30:
                    page.wait_for_timeout(250)
                stop.set()
                gen.join(5)
                page.wait_for_timeout(2000)  # the tail reaches the page
                m1 = {m["name"]: m["value"] for m in cdp.send("Performance.getMetrics")["metrics"]}
                metrics = {
                    k: m1[k] - m0.get(k, 0.0)
                    for k in ("TaskDuration", "ScriptDuration", "LayoutDuration", "RecalcStyleDuration")
                    if k in m1
                }
                load_after = Path("/proc/loadavg").read_text().split()[:3]
                data = page.evaluate(
                    """() => {
                      const P = window.__benchProbe; P.running = false; clearInterval(P.timer);
                      const rows = [];
                      for (const [id, r] of window.__console.events) {
                        const ev = window.__console.lookup(id);
                        if (!ev || !ev.params || ev.params.created == null) continue;
                        rows.push([ev.params.seq, ev.params.created, r.sent_at, r.received_at, r.shown_at]);
                      }
                      return {rows, frames: P.frames, longtasks: P.longtasks, clicks: P.clicks,
                              cost: window.__console.cost,
                              domRows: document.querySelectorAll('#timeline [data-event-id]').length};
                    }"""
                )
                if shot:
                    page.screenshot(path=str(RESULTS / "console_bench20.png"))
                status = mission.status
            finally:
                browser.close()
    created = out.get("created", [])
    rows = data["rows"]
    shown = [r for r in rows if r[4] is not None]
    return {
        "rate": rate,
        "seconds": seconds,
        "robots": robots,
        "created": len(created),
        "received": len(rows),
        "shown": len(shown),
        "create_to_dom": [r[4] - r[1] for r in shown],
        "send_to_dom": [r[4] - r[2] for r in shown if r[2] is not None],
        "create_to_send": [r[2] - r[1] for r in rows if r[2] is not None],
        "frames": data["frames"],
        "longtasks": data["longtasks"],
        "clicks": [c for c in data["clicks"] if c >= 0],
        "click_failures": sum(1 for c in data["clicks"] if c < 0),
        "dom_rows": data["domRows"],
        "cost": data["cost"],
        "metrics": metrics,
        "load_before": load_before,
        "load_after": load_after,
        "status_after": status,
        "achieved_rate": len(created) / seconds if seconds else 0.0,
    }


def screenshot(path: Path, at: float = 30.0, speed: float = 4.0) -> float:
    """The shipped robocup2009 scenario mid-mission, task 7 assigned to the UAV through the page; its time."""
    from playwright.sync_api import sync_playwright

    from tasking.planning.backends import SolveOptions
    from tasking.planning.milp import Planner
    from tasking.sim import load_scenario
    from tasking.sim.live import LiveMission

    sc = load_scenario(SCENARIO)
    spec = sc.planner
    planner = Planner(
        formulation=spec.formulation, backend=spec.backend, options=SolveOptions(time_limit=spec.time_limit)
    )
    with tempfile.TemporaryDirectory() as tmp:
        mission = LiveMission(
            sc.world,
            planner=planner,
            horizon=spec.horizon,
            sync=spec.sync,
            faults=sc.faults,
            config=sc.config,
            seed=sc.seed,
            commands=sc.commands,
            supervisors=sc.supervisors(),
            name=sc.name,
            log_path=Path(tmp) / "log.sqlite",
        )
        with Server(mission, speed=speed) as srv, sync_playwright() as p:
            browser = _browser(p)
            try:
                page = browser.new_page(viewport={"width": 1600, "height": 1000})
                page.goto(srv.url)
                page.wait_for_selector("#map [data-robot]", timeout=30_000)
                srv.driver.start()
                page.wait_for_function(
                    "() => { const s = window.__console.state; return s && s.mission.time > 3; }",
                    timeout=60_000,
                )
                # thesis 7.4.2's supervised run: the UAV gets task 7 (beyond the stepfields) first
                page.click("#tasks [data-task-row='7'] button[data-action=assign][data-robot='uav']")
                limit = int(1000 * (at / speed + 60))
                page.wait_for_function(f"() => window.__console.state.mission.time >= {at}", timeout=limit)
                # the click scrolled the task list; the supervisor reads it from the top (late, active first)
                page.evaluate("() => { document.querySelector('#tasks').scrollTop = 0; }")
                page.wait_for_timeout(300)
                t = float(page.evaluate("() => window.__console.state.mission.time"))
                page.screenshot(path=str(path))
            finally:
                browser.close()
    return t


def _pool(runs: list[dict[str, Any]], key: str) -> list[float]:
    return [v for r in runs for v in (r[key] or [])]


def report(runs: list[dict[str, Any]], quick: bool, shot_time: float | None) -> list[str]:
    first = runs[0]
    lines = header(
        "Supervisor console: event latency and page responsiveness (20 robots, 200 events/s)",
        "bench.console_latency",
        [
            f"Browser: Debian Chromium (`{shutil.which('chromium')}`), headless, via Playwright "
            f"{version_of('playwright')}; FastAPI {version_of('fastapi')}, uvicorn {version_of('uvicorn')}",
            f"Stream: {first['robots']} robots, {first['rate']:.0f} events/s for {first['seconds']:.0f} s "
            f"per run, {len(runs)} run(s), each with a fresh server and browser, through "
            "`LiveMission.ingest`",
            "Console: driver tick 50 ms (the default), mission at 0.25x real time so it runs through the "
            "stream, greedy allocation; server, event generator and browser on the same 2-core machine, "
            "which other sessions share (the load is given per run)",
        ],
    )
    rows = []
    for k, r in enumerate(runs, 1):
        c2d = [x * 1000 for x in r["create_to_dom"]]
        rows.append(
            [
                str(k),
                " ".join(r["load_before"]),
                f"{r['achieved_rate']:.0f}",
                f"{r['created'] - r['shown']}",
                f"{statistics.median(c2d):.0f}" if c2d else "-",
                f"{_pct(c2d, 95):.0f}" if c2d else "-",
                f"{_pct([x * 1000 for x in r['send_to_dom']], 95):.0f}",
                f"{_pct(r['frames'], 95):.0f}",
                f"{sum(r['longtasks'] or []) / r['seconds'] / 10:.0f}",
                f"{_pct(r['clicks'], 95):.0f}",
                f"{100 * r['metrics'].get('TaskDuration', 0) / (r['seconds'] + 2):.0f}",
            ]
        )
    pooled_c2d = _pool(runs, "create_to_dom")
    p95 = _pct(pooled_c2d, 95) * 1000
    lines += [
        "## Per run",
        "",
        *md_table(
            [
                "run",
                "load before",
                "events/s",
                "lost",
                "p50 create->DOM ms",
                "p95 create->DOM ms",
                "p95 send->DOM ms",
                "p95 frame gap ms",
                "long tasks % of time",
                "p95 click ms",
                "renderer busy %",
            ],
            rows,
        ),
        "",
        "## Latency, all runs pooled (ms)",
        "",
        *md_table(
            ["from -> to", "events", "p50", "p95", "p99", "max"],
            [
                _row("creation -> timeline row in the DOM", pooled_c2d, 1000),
                _row("server send (sent_at) -> in the DOM", _pool(runs, "send_to_dom"), 1000),
                _row("creation -> server send", _pool(runs, "create_to_send"), 1000),
            ],
        ),
        "",
        "## Responsiveness during the stream, all runs pooled (ms)",
        "",
        *md_table(
            ["probe", "samples", "p50", "p95", "p99", "max"],
            [
                _row("gap between animation frames", _pool(runs, "frames")),
                _row("click on a timeline row -> drawer filled and next frame", _pool(runs, "clicks")),
                _row("long tasks (> 50 ms)", _pool(runs, "longtasks")),
            ],
        ),
        "",
        f"Events created {sum(r['created'] for r in runs)}, shown {sum(r['shown'] for r in runs)}. "
        f"The timeline keeps the newest 200 rows in the DOM ({first['dom_rows']} at the end of run 1); "
        "every event stays in the page's memory and in the server's log. Click probes that failed: "
        f"{sum(r['click_failures'] for r in runs)}. 'renderer busy' is Chromium's TaskDuration "
        "(main thread) over the stream plus its 2 s tail; 'long tasks' their summed duration.",
        "",
        "Where the page's own JavaScript spent its time in run 1 (calls, ms; `window.__console.cost`): "
        + ", ".join(f"{k} {v[0]}/{v[1]:.0f}" for k, v in sorted(first["cost"].items())),
        "",
        f"Target: p95 creation -> DOM < 200 ms, pooled: "
        f"**{'met' if p95 < 200 else 'NOT met'}** ({p95:.0f} ms).",
        "",
        "The page at the end of run 1: `bench/results/console_bench20.png`.",
    ]
    if shot_time is not None:
        lines += [
            "",
            "## Screenshot",
            "",
            "`bench/results/console.png`: `instances/scenarios/robocup2009.json` at 4x speed, "
            f"mission time {shot_time:.1f} s, task 7 assigned to the UAV through the page's task list "
            "at 3 s.",
        ]
    if quick:
        lines += ["", "(--quick: short streams; the figures are indicative.)"]
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=200.0, help="events per second (default 200)")
    ap.add_argument("--seconds", type=float, default=20.0, help="stream length, wall seconds (default 20)")
    ap.add_argument("--robots", type=int, default=20, help="robots in the mission (default 20)")
    ap.add_argument(
        "--repeat", type=int, default=3, help="runs, each with a fresh server and browser (default 3)"
    )
    ap.add_argument("--quick", action="store_true", help="one 5 s stream")
    ap.add_argument("--screenshot-only", action="store_true", help="only write bench/results/console.png")
    ap.add_argument("--no-screenshot", action="store_true", help="skip bench/results/console.png")
    a = ap.parse_args(argv)
    RESULTS.mkdir(exist_ok=True)
    shot_time = None
    if not a.no_screenshot:
        shot_time = screenshot(RESULTS / "console.png")
        print(f"wrote {RESULTS / 'console.png'} (mission time {shot_time:.1f} s)")
    if a.screenshot_only:
        return 0
    seconds = 5.0 if a.quick else a.seconds
    runs = []
    for k in range(1 if a.quick else a.repeat):
        runs.append(latency(a.rate, seconds, a.robots, shot=k == 0))
        print(f"run {k + 1}: p95 creation -> DOM {_pct(runs[-1]['create_to_dom'], 95) * 1000:.0f} ms")
    lines = report(runs, a.quick, shot_time)
    out = RESULTS / ("console_latency_quick.md" if a.quick else "console_latency.md")
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
