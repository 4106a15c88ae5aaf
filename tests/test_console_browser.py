"""End-to-end: the supervisor console in a real (headless Debian) Chromium.

The real server (``create_app`` on a ``LiveMission`` paced by a ``Driver``)
runs in a daemon thread on 127.0.0.1 with a free port, on the RoboCup 2009
scenario with a hidden victim at task 3 (a deterministic AV victim query)
and a large ``t_veto``.  Through the page the test sees every robot and the
events arrive, pauses the mission, forbids a planned task to its robot from
the task list, sees the command in force and the re-plan, resumes, answers
the AV query before its countdown ends, and checks at the end that the
forbidden task was never executed by that robot.  Waits are bounded
(Playwright timeouts, a bounded poll for the server); the server, the
driver and the browser always stop.
"""

from __future__ import annotations

import json
import shutil
import socket
import threading
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from conftest import strict_json

pytest.importorskip("fastapi", reason="the console extra is not installed (pip install 'tasking[console]')")
uvicorn = pytest.importorskip(
    "uvicorn", reason="the console extra is not installed (pip install 'tasking[console]')"
)
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (the dev extra)")

CHROMIUM = shutil.which("chromium")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="Debian's chromium is not on PATH (apt-get install chromium)"
)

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
SPEED = 8.0  # mission seconds per wall second (the mission is ~82 mission s)
T_VETO = 1000.0  # the AV query outlives the mission: the test answers it, not the clock
WAIT = 30_000  # ms, the bound of every browser wait


def _scenario(tmp: Path) -> Path:
    """robocup2009.json with a hidden victim at task 3 (absolute paths: the file moves).

    Planned as shipped (whole plans, ``sync: true``): a supervisor's command re-plans at once
    all the same, so the forbid takes effect before the robot reaches the task.
    """
    data = json.loads(SCENARIO.read_text())
    for key in ("arena", "tasks"):
        data[key] = str((SCENARIO.parent / data[key]).resolve())
    data["victims"] = [{"task": "3"}]
    path = tmp / "robocup2009_victim.json"
    path.write_text(json.dumps(data))
    return path


class Console:
    """The console server on a free loopback port, in a daemon thread."""

    def __init__(self, scenario: Path, log: Path) -> None:
        from tasking.console.app import create_app
        from tasking.console.driver import Driver
        from tasking.planning.backends import SolveOptions
        from tasking.planning.milp import Planner
        from tasking.sim import load_scenario
        from tasking.sim.live import LiveMission

        sc = load_scenario(scenario)
        spec = sc.planner
        planner = Planner(
            formulation=spec.formulation,
            backend=spec.backend,
            options=SolveOptions(time_limit=spec.time_limit),
        )
        self.mission = LiveMission(
            sc.world,
            planner=planner,
            horizon=spec.horizon,
            sync=spec.sync,
            faults=sc.faults,
            config=sc.config,
            seed=sc.seed,
            name=sc.name,
            log_path=log,
            t_veto=T_VETO,
        )
        self.driver = Driver(self.mission, speed=SPEED)
        app = create_app(self.mission, driver=self.driver)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [self.sock]}, daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def get(self, path: str) -> Any:
        with urllib.request.urlopen(self.url + path, timeout=10) as res:
            return strict_json(res.read().decode())

    def start(self) -> None:
        self.thread.start()
        for _ in range(200):  # bounded: the server answers within seconds
            if self.server.started:
                break
            self.thread.join(0.05)
        assert self.server.started, "the console server did not start"

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(10)
        self.driver.stop()
        self.mission.close()
        self.sock.close()


@pytest.fixture
def console(tmp_path: Path) -> Iterator[Console]:
    c = Console(_scenario(tmp_path), tmp_path / "mission.sqlite")
    try:
        c.start()
        yield c
    finally:
        c.stop()


def _ack_errors(page: Any) -> None:
    """Acknowledge error pop-ups (they block the page until acknowledged, by design)."""
    for _ in range(20):
        if not page.is_visible("#error-popup"):
            return
        page.click("#error-popup button[data-action=ack]")


def test_console_in_chromium(console: Console, tmp_path: Path) -> None:
    robots = [r["id"] for r in console.get("/api/state")["robots"]]
    assert sorted(robots) == ["tracked", "uav", "wheeled"]
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
        try:
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            page.set_default_timeout(WAIT)
            failures: list[str] = []
            page.on("pageerror", lambda e: failures.append(str(e)))
            page.goto(console.url + "/")

            # every robot, on the map and as a card
            for rid in robots:
                page.wait_for_selector(f"#map [data-robot='{rid}']")
                page.wait_for_selector(f"#robots [data-robot-card='{rid}']")
            # the driver starts after the page: mission time runs, events arrive in the timeline
            console.driver.start()
            page.wait_for_selector("#timeline [data-event-id]")
            page.wait_for_function("() => window.__console.connected && window.__console.events.size > 0")

            # a task planned for a robot but not yet started: pause, forbid it from the task list
            # (the mission runs on while the pause is on its way: a robot may have started that task
            # by then, so look again once paused, and resume to wait for another if none is left)
            for _ in range(20):
                page.wait_for_function(
                    "() => { const s = window.__console.state;"
                    " return s && s.robots.some(r => r.route.length >= 2); }"
                )
                _ack_errors(page)
                page.click("#btn-pause")
                page.wait_for_function("() => window.__console.state.mission.status === 'paused'")
                found = page.evaluate(
                    "() => { const s = window.__console.state;"
                    " const r = s.robots.find(r => r.route.length >= 2);"
                    " return r ? [r.id, r.route[r.route.length - 1], s.mission.replans.length] : null; }"
                )
                if found is not None:
                    break
                page.click("#btn-resume")
                page.wait_for_function("() => window.__console.state.mission.status === 'running'")
            assert found is not None, "no robot kept a planned, unstarted task long enough to be paused"
            robot, task, replans = found
            _ack_errors(page)
            page.click(f"#tasks [data-task-row='{task}'] button[data-action=forbid][data-robot='{robot}']")
            page.wait_for_selector("#commands [data-command-id]")
            assert "forbid" in page.inner_text("#commands")
            page.click("#btn-resume")
            page.wait_for_function("() => window.__console.state.mission.status === 'running'")
            # the re-plan: the command in force, one more plan, and the task left that robot's route
            page.wait_for_selector("#commands [data-command-id][data-status=in_force]")
            page.wait_for_function(
                "([rid, tid, n]) => { const s = window.__console.state;"
                " return s.mission.replans.length > n"
                " && !s.robots.find(r => r.id === rid).route.includes(tid); }",
                arg=[robot, task, replans],
            )

            # the AV victim query: answered before its countdown ends
            query = page.wait_for_selector("#queries [data-query-id]:has([data-countdown])")
            assert query is not None
            qid = int(query.get_attribute("data-query-id") or "-1")
            left = float(
                page.get_attribute(f"#queries [data-query-id='{qid}'] [data-countdown]", "data-left") or "0"
            )
            assert left > 0
            _ack_errors(page)
            page.click(f"#queries [data-query-id='{qid}'] button[data-action=answer][data-option=victim]")
            page.wait_for_selector(f"#queries [data-query-id='{qid}']", state="detached")
            decisions = console.get("/api/queries")["decisions"]
            mine = [d for d in decisions if d["id"] == qid]
            assert len(mine) == 1 and mine[0]["answer"] == "victim"
            assert mine[0]["by"] != "timeout" and mine[0]["answered_at"] < mine[0]["time"] + T_VETO

            # to the end of the mission: the forbidden task was never executed by that robot
            page.wait_for_function(
                "() => ['complete', 'stalled', 'time limit', 'stopped']"
                ".includes(window.__console.state.mission.status)",
                timeout=60_000,
            )
            page.screenshot(path=str(tmp_path / "console.png"))
            assert (tmp_path / "console.png").stat().st_size > 10_000
            assert not failures, failures
        finally:
            browser.close()
    executed = console.mission.result().executed
    assert task not in executed[robot]
    state = console.get("/api/state")
    row = next(t for t in state["tasks"] if t["id"] == task)
    assert row["robot"] != robot
    forbids = [c for c in state["commands"] if c["command"]["kind"] == "forbid"]
    assert (
        len(forbids) == 1
        and forbids[0]["command"]["robots"] == [robot]
        and forbids[0]["command"]["tasks"] == [task]
    )
    # in force to the end, or lapsed once another robot did the task
    assert forbids[0]["status"] in ("in_force", "lapsed"), forbids[0]
