"""Wire protocol, outbox and the transports' shared behaviour (in-process and Zenoh)."""

from __future__ import annotations

import json
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from tasking.net.outbox import Outbox
from tasking.net.protocol import Envelope, NetError, decode, encode, parse_key, robot_key, robot_secret
from tasking.net.transport import InProcessBus, InProcessTransport, Transport, ZenohTransport, key_matches


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _env(robot: str = "r1", kind: str = "events", seq: int = 1) -> Envelope:
    return Envelope("m", robot, kind, seq, {"type": "x", "time": 1.0, "robot": robot}, "inc1", 5.0)


# ---------------------------------------------------------------------- envelope


def test_round_trip_unsigned_and_signed() -> None:
    key = robot_key("m", "r1", "events")
    env = _env()
    assert decode(encode(env, key), key) == env
    secret = robot_secret("k" * 16, "r1")
    assert decode(encode(env, key, secret), key, secret) == env


def test_a_forged_robot_id_is_rejected() -> None:
    """r2 signs with its own key but claims to be r1: the signature does not match r1's key."""
    key = robot_key("m", "r1", "events")
    forged = encode(_env("r1"), key, robot_secret("mission-key", "r2"))
    with pytest.raises(NetError, match="mac: wrong signature for robot 'r1'"):
        decode(forged, key, robot_secret("mission-key", "r1"))
    with pytest.raises(NetError, match="mac: missing"):
        decode(encode(_env("r1"), key), key, robot_secret("mission-key", "r1"))


def test_the_envelope_must_match_its_key() -> None:
    data = encode(_env("r1"), robot_key("m", "r1", "events"))
    with pytest.raises(NetError, match="does not match the key"):
        decode(data, robot_key("m", "r2", "events"))
    with pytest.raises(NetError, match="does not match the key"):
        decode(data, robot_key("m", "r1", "state"))


@pytest.mark.parametrize(
    ("payload", "field"),
    [
        (b"{not json", "payload"),
        (b"\xff\xfe", "payload"),
        (b"[1, 2]", "payload"),
        (
            b'{"v": 1, "mission": "m", "robot": "r1", "kind": "events", "inc": "", "seq": NaN, "body": {}}',
            "payload",
        ),
        (b'{"v": 2}', "v"),
        (
            b'{"v": 1, "mission": "m", "robot": "r1", "kind": "events", "inc": "", "seq": -1, "body": {}}',
            "seq",
        ),
        (
            b'{"v": 1, "mission": "m", "robot": "r1", "kind": "events", "inc": "", "seq": 1, "body": []}',
            "body",
        ),
    ],
)
def test_malformed_payloads_name_the_field(payload: bytes, field: str) -> None:
    with pytest.raises(NetError) as info:
        decode(payload, robot_key("m", "r1", "events"))
    assert info.value.field == field


def test_keys() -> None:
    assert robot_key("usar", "uav", "signOfLife") == "tasking/usar/robot/uav/signOfLife"
    assert parse_key("tasking/usar/robot/uav/state") == ("usar", "uav", "state")
    with pytest.raises(NetError, match="robot"):
        robot_key("m", "a/b", "events")
    with pytest.raises(NetError, match="kind"):
        robot_key("m", "r", "gossip")
    assert key_matches("tasking/m/robot/*/events", "tasking/m/robot/r1/events")
    assert not key_matches("tasking/m/robot/*/events", "tasking/m/robot/r1/state")
    assert key_matches("tasking/**", "tasking/m/robot/r1/state")
    assert not key_matches("tasking/m/*", "tasking/m/robot/r1")


# ---------------------------------------------------------------------- outbox


def test_outbox_keeps_unacknowledged_events_across_a_restart(tmp_path: Path) -> None:
    path = tmp_path / "out.sqlite"
    box = Outbox(path, robot="r1", mission="m")
    inc = box.incarnation
    assert [box.commit(json.dumps({"k": k})) for k in range(5)] == [1, 2, 3, 4, 5]
    assert box.acknowledge(2) == 2
    box.close()
    again = Outbox(path, robot="r1", mission="m")
    assert again.incarnation == inc  # the supervisor recognises the resends
    assert [s for s, _ in again.pending()] == [3, 4, 5]
    assert again.commit("{}") == 6  # numbering goes on without a gap
    again.close()
    with pytest.raises(NetError, match="belongs to m/r1"):
        Outbox(path, robot="r2", mission="m")


def test_in_memory_outboxes_get_fresh_incarnations() -> None:
    a, b = Outbox(None, robot="r", mission="m"), Outbox(None, robot="r", mission="m")
    assert a.incarnation != b.incarnation


# ---------------------------------------------------------------------- transports (shared behaviour)


@pytest.fixture(params=["inprocess", "zenoh"])
def pair(request: pytest.FixtureRequest) -> Iterator[tuple[Transport, Transport]]:
    if request.param == "inprocess":
        bus = InProcessBus()
        a: Transport = InProcessTransport(bus)
        b: Transport = InProcessTransport(bus)
    else:
        port = free_port()
        a = ZenohTransport(listen=[f"tcp/127.0.0.1:{port}"])
        b = ZenohTransport(connect=[f"tcp/127.0.0.1:{port}"])
    try:
        yield a, b
    finally:
        b.close()
        a.close()


def _until(cond: object, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if callable(cond) and cond():
            return True
        time.sleep(0.01)
    return False


def test_transports_deliver_by_key_expression(pair: tuple[Transport, Transport]) -> None:
    sup, robot = pair
    got: list[tuple[str, bytes]] = []
    unsub = sup.subscribe("tasking/m/robot/*/events", lambda k, p: got.append((k, p)))
    # a session loses what is published while it connects: wait for the first delivery
    assert _until(lambda: robot.publish("tasking/m/robot/r1/events", b"hello") or bool(got))
    for k in range(50):
        robot.publish("tasking/m/robot/r1/events", str(k).encode())
        robot.publish("tasking/m/robot/r1/state", b"not for this subscriber")

    def numbered() -> list[bytes]:
        return [p for _, p in got if p != b"hello"]  # hellos still in flight may arrive late

    assert _until(lambda: len(numbered()) >= 50)
    assert numbered() == [str(k).encode() for k in range(50)]
    assert {k for k, _ in got} == {"tasking/m/robot/r1/events"}
    unsub()
    n = len(got)
    robot.publish("tasking/m/robot/r1/events", b"late")
    time.sleep(0.2)
    assert len(got) == n


def test_a_missing_zenoh_extra_is_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    import builtins

    real = builtins.__import__

    def fake(name: str, *args: object, **kw: object) -> object:
        if name == "zenoh":
            raise ImportError("no zenoh")
        return real(name, *args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(builtins, "__import__", fake)
    with pytest.raises(NetError, match=r"pip install 'tasking\[zenoh\]'"):
        ZenohTransport(listen=["tcp/127.0.0.1:1"])
