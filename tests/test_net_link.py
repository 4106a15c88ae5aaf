"""Robot agent and supervisor link: handshake, outbox and acknowledgements, policy versions, bad messages.

The shared behaviour runs on both transports (in-process bus and Zenoh over
loopback); fault injection that needs a controllable link uses the
in-process bus, whose ``connected`` flag cuts it.
"""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import pytest

from tasking.events import Event, PolicySet
from tasking.net.fleet import SupervisorLink
from tasking.net.outbox import Outbox
from tasking.net.protocol import Envelope, encode, robot_key, robot_secret
from tasking.net.robot import RobotAgent, SimRobotSource
from tasking.net.transport import InProcessBus, InProcessTransport, Transport, ZenohTransport
from tasking.sim import load_scenario
from tasking.sim.scenario import Scenario

SCENARIO = "instances/scenarios/two_rooms.json"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Wall:
    """An injected wall clock."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


@dataclass
class Setup:
    sc: Scenario
    link: SupervisorLink
    agents: dict[str, RobotAgent]
    wall: Wall
    bus: InProcessBus | None
    transports: list[Transport]
    mission_time: list[float]
    key: str | None = None

    def new_process(self, robot: str, outbox: Outbox | None = None) -> RobotAgent:
        """A new agent process for ``robot`` on the in-process bus (the caller swaps it in)."""
        assert self.bus is not None
        return RobotAgent(
            InProcessTransport(self.bus),
            SimRobotSource(self.sc.world, robot, config=self.sc.config),
            mission=self.sc.name,
            robot=robot,
            key=self.key,
            outbox=outbox,
            wall=self.wall,
        )

    def pump(self, rounds: int = 1, dt: float = 0.05, until: Callable[[], bool] | None = None) -> bool:
        """Step link and agents ``rounds`` times (real transports: bounded until ``until``)."""
        for _ in range(rounds):
            self.wall.t += dt
            self.link.tick()
            for a in self.agents.values():
                a.step()
            self.link.fleet.run_until(max(self.link.fleet.time, self.mission_time[0]))
            if until is not None and until():
                return True
            if self.bus is None:
                time.sleep(0.01)  # a real network: let the messages travel
        return until is None


def _setup(transport: str, key: str | None = None) -> Setup:
    sc = load_scenario(SCENARIO)
    wall = Wall()
    bus = None
    if transport == "inprocess":
        bus = InProcessBus()
        sup: Transport = InProcessTransport(bus)
        ends: list[Transport] = [InProcessTransport(bus) for _ in sc.world.robots]
    else:
        port = free_port()
        sup = ZenohTransport(listen=[f"tcp/127.0.0.1:{port}"])
        ends = [ZenohTransport(connect=[f"tcp/127.0.0.1:{port}"]) for _ in sc.world.robots]
    link = SupervisorLink(sup, sc.world, mission=sc.name, key=key, config=sc.config, wall=wall)
    mt = [0.0]
    link.clock = lambda: (mt[0], 0.0)
    agents = {
        r.id: RobotAgent(
            t,
            SimRobotSource(sc.world, r.id, config=sc.config),
            mission=sc.name,
            robot=r.id,
            key=key,
            wall=wall,
        )
        for r, t in zip(sc.world.robots, ends, strict=True)
    }
    return Setup(sc, link, agents, wall, bus, [sup, *ends], mt, key)


@pytest.fixture(params=["inprocess", "zenoh"])
def setup(request: pytest.FixtureRequest) -> Iterator[Setup]:
    s = _setup(request.param)
    try:
        yield s
    finally:
        for a in s.agents.values():
            a.close()
        s.link.close()
        for t in s.transports:
            t.close()


@pytest.fixture
def local() -> Iterator[Setup]:
    s = _setup("inprocess", key="mission-key-1")
    try:
        yield s
    finally:
        for a in s.agents.values():
            a.close()
        s.link.close()


def _hello_done(s: Setup) -> bool:
    return all(ln.session is not None for ln in s.link.robots.values()) and all(
        a._welcomed for a in s.agents.values()
    )


def test_policy_versions_reach_every_robot_and_are_acknowledged(setup: Setup) -> None:
    assert setup.pump(400, until=lambda: _hello_done(setup))
    assert setup.link.policy_versions() == {"uav1": None, "uav2": None}
    silent = PolicySet.from_dict({"mission": "two_rooms", "default": "silent"})
    setup.link.set_policies(3, silent)
    assert setup.pump(400, until=lambda: set(setup.link.policy_versions().values()) == {3})
    assert all(a.policies_version == 3 for a in setup.agents.values())
    assert all(a.policies.default.value == "S-" for a in setup.agents.values())


def test_events_cross_exactly_once_and_in_order(setup: Setup) -> None:
    assert setup.pump(400, until=lambda: _hello_done(setup))
    a = setup.agents["uav1"]
    for k in range(30):
        a.emit(Event(type="note", time=float(k), robot="uav1", params={"k": k}))
    link = setup.link.robots["uav1"]
    assert setup.pump(400, until=lambda: link.received == 30 and len(a.outbox) == 0)
    setup.mission_time[0] = 100.0
    setup.pump(2)
    notes = [e for e in setup.link.fleet.events if e.type == "note"]
    assert [e.params["k"] for e in notes] == list(range(30))
    assert [e.params["seq"] for e in notes] == list(range(1, 31))


# ---------------------------------------------------------------------- faults on the in-process bus


def test_a_cut_link_drains_the_outbox_on_reconnect_without_duplicates(local: Setup) -> None:
    s = local
    assert s.pump(20, until=lambda: _hello_done(s))
    a = s.agents["uav1"]
    assert s.bus is not None
    s.bus.connected.clear()  # the link is down: everything published is lost
    for k in range(10):
        a.emit(Event(type="note", time=float(k), robot="uav1", params={"k": k}))
    s.pump(40)
    assert len(a.outbox) == 10 and s.link.robots["uav1"].received == 0
    s.bus.connected.set()
    s.pump(40)
    assert len(a.outbox) == 0
    # a resend the supervisor already has (its ack was lost) is dropped, not counted twice
    a._publish(
        "events",
        json.loads(json.dumps({"type": "note", "time": 3.0, "robot": "uav1"})),
        seq=3,
        inc=a.outbox.incarnation,
    )
    s.pump(2)
    s.mission_time[0] = 50.0
    s.pump(2)
    notes = [e.params["k"] for e in s.link.fleet.events if e.type == "note"]
    assert notes == list(range(10))
    assert s.link.robots["uav1"].duplicates >= 1


def test_a_restarted_robot_resends_from_its_outbox_file(tmp_path: object, local: Setup) -> None:
    """Committed on the robot, then the process died before any ack: the new process sends it."""
    from pathlib import Path

    s = local
    path = Path(str(tmp_path)) / "uav2.sqlite"
    box = Outbox(path, robot="uav2", mission="two_rooms")
    for k in range(3):
        box.commit(json.dumps({"type": "note", "time": float(k), "robot": "uav2", "params": {"k": k}}))
    box.close()
    old = s.agents["uav2"]
    old.close()
    s.agents["uav2"] = s.new_process("uav2", Outbox(path, robot="uav2", mission="two_rooms"))
    assert s.pump(40, until=lambda: s.link.robots["uav2"].received == 3)
    s.pump(5)
    assert len(s.agents["uav2"].outbox) == 0


def test_a_restarted_robot_ignores_a_plan_resent_to_its_predecessor_and_says_hello(local: Setup) -> None:
    """A plan the dead process never applied is resent under the robot's id; the new one must not
    take it as its welcome (it would never say hello, and every state would be rejected)."""
    s = local
    assert s.pump(20, until=lambda: _hello_done(s))
    link = s.link.robots["uav1"]
    old = s.agents.pop("uav1")
    old.close()  # killed: the plan below is never applied
    task = s.sc.world.tasks[0]
    s.link.send_plan("uav1", (task.id,), [task])
    new = s.new_process("uav1")
    before = len(s.link.rejected)
    s.wall.t += s.link.resend_after
    s.link.tick()  # the resend reaches the new process before its first step (and first hello)
    assert new.misaddressed == 0
    s.agents["uav1"] = new
    assert s.pump(200, until=lambda: link.session == new.session and new._welcomed)
    assert new.misaddressed >= 1  # the resend for the dead process reached the new one ...
    assert new.plan_seq == 0  # ... which did not run a route it was never given
    assert not [w for w in s.link.rejected[before:] if "not announced by a hello" in w]
    assert link.state_seq >= 1  # and its states are taken


def _forge(
    s: Setup, robot: str, kind: str, body: dict[str, object], seq: int, inc: str, signer: str | None
) -> None:
    key = robot_key("two_rooms", robot, kind)
    secret = robot_secret("mission-key-1", signer) if signer else None
    assert s.bus is not None
    s.bus.publish(key, encode(Envelope("two_rooms", robot, kind, seq, body, inc, 0.0), key, secret))


def test_bad_messages_are_rejected_and_logged_never_raised(local: Setup) -> None:
    s = local
    assert s.pump(20, until=lambda: _hello_done(s))
    assert s.bus is not None
    link = s.link.robots["uav1"]
    inc = s.agents["uav1"].outbox.incarnation
    before = len(s.link.rejected)
    s.bus.publish("tasking/two_rooms/robot/uav1/events", b"{malformed")
    s.bus.publish("tasking/two_rooms/robot/uav1/events", b"\x00\xff")
    _forge(s, "ghost", "events", {"type": "note", "time": 0.0, "robot": "ghost"}, 1, inc, "ghost")
    # out of order: #5 while #1 is expected
    _forge(s, "uav1", "events", {"type": "note", "time": 0.0, "robot": "uav1"}, 5, inc, "uav1")
    # a forged robot id: uav2's key signing for uav1, and no signature at all
    _forge(s, "uav1", "events", {"type": "note", "time": 0.0, "robot": "uav1"}, 1, inc, "uav2")
    _forge(s, "uav1", "events", {"type": "note", "time": 0.0, "robot": "uav1"}, 1, inc, None)
    # an event claiming another robot inside uav1's signed envelope
    _forge(s, "uav1", "events", {"type": "note", "time": 0.0, "robot": "uav2"}, 1, inc, "uav1")
    # a stale state (sequence number not newer)
    _forge(s, "uav1", "state", {"position": [0, 0]}, 0, link.session or "", "uav1")
    why = s.link.rejected[before:]
    assert len(why) == 8, why
    assert "is not JSON" in why[0] and "is not JSON" in why[1]
    assert "unknown robot 'ghost'" in why[2]
    assert "out of order (expected #1)" in why[3]
    assert "wrong signature for robot 'uav1'" in why[4]
    assert "mac: missing" in why[5]
    assert "robot 'uav2' is not the sender" in why[6]
    assert "not newer" in why[7]
    assert link.received == 0
    # the robot side: a plan and a clock that make no sense, unsigned and signed
    a = s.agents["uav1"]
    s.bus.publish("tasking/two_rooms/robot/uav1/plan", b"[]")
    key = robot_key("two_rooms", "uav1", "plan")
    s.bus.publish(
        key,
        encode(
            Envelope("two_rooms", "uav1", "plan", 9, {"seq": 9, "route": "19", "to": a.session}, "", 0.0),
            key,
            robot_secret("mission-key-1", "uav1"),
        ),
    )
    s.pump(2)
    assert any("must be a JSON object" in w for w in a.rejected)
    assert any("plan.route" in w for w in a.rejected)
    # and both sides still work (uav1's #1 was consumed by the signed but wrong event above)
    s.agents["uav2"].emit(Event(type="note", time=0.0, robot="uav2"))
    assert s.pump(20, until=lambda: s.link.robots["uav2"].received == 1)


def test_a_robot_query_reaches_the_query_manager_and_its_answer_comes_back(setup: Setup) -> None:
    from tasking.queries.manager import QueryManager
    from tasking.queries.modes import ModePolicy

    qm = QueryManager(ModePolicy(), t_veto=10.0, rng=0)
    setup.link.ask = qm.ask
    assert setup.pump(400, until=lambda: _hello_done(setup))
    a = setup.agents["uav2"]
    qid = a.ask(
        "rescue.object.recognize", "victim or not?", ["victim", "false_positive"], suggestion="victim"
    )
    assert setup.pump(400, until=lambda: bool(qm.pending()))
    (p,) = qm.pending()
    assert p.query.robot == "uav2" and p.query.type == "rescue.object.recognize"
    qm.answer(p.id, "false_positive")
    assert setup.pump(400, until=lambda: qid in a.answers)
    assert a.answers[qid]["answer"] == "false_positive" and a.answers[qid]["withdrawn"] is False
    # resends of the question (the robot had not heard back yet) open nothing new
    a._publish(
        "queries",
        {"id": qid, "type": "rescue.object.recognize", "description": "x", "options": ["a"]},
        seq=qid,
    )
    setup.pump(5)
    assert not qm.pending() and len(setup.link.robots["uav2"].asked) == 1


def test_a_restarted_robot_gets_answers_to_its_own_questions_not_its_predecessors(local: Setup) -> None:
    """Query ids count from 1 in every process: the old ones are withdrawn and forgotten at the hello."""
    from tasking.queries.manager import QueryManager
    from tasking.queries.modes import ModePolicy

    s = local
    qm = QueryManager(ModePolicy(), t_veto=10.0, rng=0)
    s.link.ask, s.link.withdraw = qm.ask, qm.withdraw
    assert s.pump(20, until=lambda: _hello_done(s))
    old = s.agents["uav2"]
    opts = ["victim", "false_positive"]
    q1 = old.ask("rescue.object.recognize", "old question 1", opts, suggestion="victim")
    q2 = old.ask("rescue.object.recognize", "old question 2", opts, suggestion="victim")
    assert s.pump(40, until=lambda: len(qm.pending()) == 2)
    first, second = sorted(qm.pending(), key=lambda p: p.query.description)
    assert first.query.description == "old question 1"
    qm.answer(first.id, "false_positive")
    assert s.pump(40, until=lambda: q1 in old.answers)
    old.close()  # killed with question 2 open
    new = s.new_process("uav2")
    s.agents["uav2"] = new
    link = s.link.robots["uav2"]
    assert s.pump(40, until=lambda: link.session == new.session and new._welcomed)
    assert not qm.pending() and link.asked == {}  # question 2 withdrawn: its querist is gone
    assert qm.handle(second.id).withdrawn
    n1 = new.ask("rescue.object.recognize", "new question 1", opts, suggestion="victim")
    assert n1 == q1 and q2 == 2  # the same ids again
    assert s.pump(40, until=lambda: bool(qm.pending()))
    (p,) = qm.pending()
    assert p.query.description == "new question 1"  # a new question, not a resend of the old one
    assert n1 not in new.answers  # and the old answer was not handed to it
    qm.answer(p.id, "victim")
    assert s.pump(40, until=lambda: n1 in new.answers)
    assert new.answers[n1]["answer"] == "victim"
