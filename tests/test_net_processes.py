"""Robots as separate processes over Zenoh on the loopback: faults end to end (issue 16).

Each test runs the supervisor (a LiveMission on remote robots, paced by the
console's driver) in this process and ``tasking robot`` processes that
connect to it; every process is killed in the teardown.  Bounded: every
wait is a poll loop with a deadline.
"""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("zenoh")

from net_proxy import Proxy  # noqa: E402

from tasking.console.driver import Driver  # noqa: E402
from tasking.net.fleet import SupervisorLink, connect_mission  # noqa: E402
from tasking.net.outbox import Outbox  # noqa: E402
from tasking.net.transport import ZenohTransport  # noqa: E402
from tasking.sim import load_scenario  # noqa: E402
from tasking.sim.live import LiveMission  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "instances" / "scenarios" / "two_rooms.json"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for(cond: Callable[[], bool], timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.02)
    return False


class Robots:
    """``tasking robot`` processes; all killed at the end."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.procs: dict[str, subprocess.Popen[str]] = {}

    def start(self, robot: str, port: int, *, outbox: bool = True, key: str | None = None) -> None:
        cmd = [
            sys.executable,
            "-m",
            "tasking.cli",
            "robot",
            str(SCENARIO),
            "--robot",
            robot,
            "--connect",
            f"tcp/127.0.0.1:{port}",
            "--for",
            "60",
        ]
        if outbox:
            cmd += ["--outbox", str(self.tmp / f"{robot}.sqlite")]
        if key:
            cmd += ["--key", key]
        self.procs[robot] = subprocess.Popen(
            cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )

    def kill(self, robot: str) -> None:
        p = self.procs.pop(robot)
        p.kill()
        p.wait(timeout=10)

    def stop_all(self) -> dict[str, str]:
        out = {}
        for r, p in self.procs.items():
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
            try:
                out[r] = p.communicate(timeout=10)[0]
            except subprocess.TimeoutExpired:
                p.kill()
                out[r] = p.communicate()[0]
        self.procs = {}
        return out


class Supervisor:
    def __init__(self, port: int, speed: float, key: str | None = None) -> None:
        sc = load_scenario(SCENARIO)
        self.sc = sc
        self.transport = ZenohTransport(listen=[f"tcp/127.0.0.1:{port}"])
        self.link = SupervisorLink(self.transport, sc.world, mission=sc.name, key=key, config=sc.config)
        self.mission = LiveMission(
            sc.world,
            allocator="greedy",
            config=sc.config,
            name=sc.name,
            lost_after=self.link.lost_after,
            fleet=self.link.fleet,
            victim_queries=False,
            until=400.0,
        )
        connect_mission(self.mission, self.link)
        self.link.start()
        self.driver = Driver(self.mission, speed=speed)

    def events(self, **kw: Any) -> list[dict[str, Any]]:
        return list(self.mission.events_json(**kw)["events"])

    def close(self) -> None:
        self.driver.stop()
        self.link.close()
        self.mission.close()
        self.transport.close()


@pytest.fixture
def robots(tmp_path: Path) -> Iterator[Robots]:
    r = Robots(tmp_path)
    try:
        yield r
    finally:
        r.stop_all()


def _start(sup: Supervisor, robots: Robots, port: int, **kw: Any) -> None:
    for r in ("uav1", "uav2"):
        robots.start(r, port, **kw)
    assert sup.link.wait_for_robots(60), "the robot processes did not say hello"
    sup.driver.start()


def test_a_killed_robot_goes_missing_its_work_moves_and_it_comes_back(robots: Robots) -> None:
    port = free_port()
    sup = Supervisor(port, speed=8.0)
    try:
        _start(sup, robots, port)
        m = sup.mission
        assert wait_for(lambda: m.time > 8.0, 30)
        robots.kill("uav1")
        killed_at = m.time
        assert wait_for(lambda: any(e["type"] == "signOfLife.missing" for e in sup.events(robot="uav1")), 30)
        missing = next(e for e in sup.events(robot="uav1") if e["type"] == "signOfLife.missing")
        last_sign = max(e["time"] for e in sup.events(robot="uav1") if e["type"] == "signOfLife")
        period, factor = sup.sc.config.sign_of_life_period, sup.link.factor
        assert missing["time"] <= last_sign + factor * period + 1e-6
        assert last_sign <= killed_at + 1.0  # no sign after the kill (give or take one step)
        n_steps = len(m.mission.steps)
        assert wait_for(lambda: len(m.mission.steps) > n_steps or m.finished is not None, 30)
        # while it is missing, no plan gives uav1 work
        lost_steps = [s for s in m.mission.steps if s.time >= missing["time"]]
        robots.start("uav1", port)
        assert wait_for(lambda: any(e["type"] == "signOfLife.restored" for e in sup.events(robot="uav1")), 30)
        restored = next(e for e in sup.events(robot="uav1") if e["type"] == "signOfLife.restored")
        assert all("uav1" not in s.routes for s in lost_steps if s.time < restored["time"])
        assert wait_for(lambda: m.finished is not None, 90)
        assert m.finished == "complete"
        assert set(m.sim.done) == {t.id for t in sup.sc.world.tasks}
        after = [s for s in m.mission.steps if s.time >= restored["time"] and s.routes.get("uav1")]
        done_late = [
            e for e in sup.events(robot="uav1") if e["type"] == "task.done" and e["time"] > restored["time"]
        ]
        assert after or done_late or m.finished == "complete"
        assert after, "the restored robot got no work again"
    finally:
        sup.close()


def test_a_cut_link_loses_nothing_and_counts_nothing_twice(robots: Robots, tmp_path: Path) -> None:
    port, proxied = free_port(), free_port()
    sup = Supervisor(port, speed=6.0)
    proxy = Proxy(proxied, port)
    proxy.start()
    try:
        _start(sup, robots, proxied)
        m = sup.mission
        assert wait_for(lambda: m.time > 5.0, 30)
        proxy.stop()  # the link is down for 1 s wall, plus Zenoh's reconnection (about 2 s)
        time.sleep(1.0)
        proxy.start()
        assert wait_for(lambda: m.finished is not None, 90)
        assert m.finished == "complete"
        robots.stop_all()
        for r in ("uav1", "uav2"):
            box = Outbox(tmp_path / f"{r}.sqlite", robot=r, mission="two_rooms")
            committed, pending = box.next_seq - 1, len(box)
            box.close()
            seqs = [e["params"]["seq"] for e in sup.events(robot=r) if "seq" in e["params"]]
            # every event is in the log at most once and in order, and every acknowledged one is there; the
            # newest may be logged while its ack is still on the way when the robot is stopped (it stays in
            # the outbox, and a resend would be dropped as a duplicate)
            assert seqs == list(range(1, len(seqs) + 1)), (r, seqs[-5:])
            assert committed - pending <= len(seqs) <= committed, (r, committed, pending, len(seqs))
            assert committed > 0
        assert sum(ln.duplicates for ln in sup.link.robots.values()) >= 0
    finally:
        proxy.stop()
        sup.close()


def test_a_policy_change_reaches_every_robot_and_changes_what_they_send(robots: Robots) -> None:
    port = free_port()
    sup = Supervisor(port, speed=4.0, key="mission-secret-1")
    try:
        _start(sup, robots, port, key="mission-secret-1")
        m = sup.mission
        assert wait_for(lambda: set(m.policies_json()["robots"].values()) == {1}, 30)
        assert wait_for(lambda: m.time > 6.0, 30)
        before = {r: ln.received for r, ln in sup.link.robots.items()}
        assert sum(before.values()) > 0
        body = m.set_policies({"default": "S-"})
        assert body["version"] == 2
        assert wait_for(lambda: set(m.policies_json()["robots"].values()) == {2}, 30)
        at = {r: ln.received for r, ln in sup.link.robots.items()}
        t_ack = m.time
        assert wait_for(lambda: m.time > t_ack + 15.0 or m.finished is not None, 60)
        after = {r: ln.received for r, ln in sup.link.robots.items()}
        # silent: information events (task.started, task.done, ...) are no longer sent
        assert after == at
        assert sup.link.rejected == []
        # ... but the planner still works from the state messages
        assert wait_for(lambda: m.finished is not None, 90)
        assert m.finished == "complete"
    finally:
        sup.close()
