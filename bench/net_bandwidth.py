"""Bytes on the wire per policy set, with the filtering on the robots (issue 16).

Run from the repository root::

    python -m bench.net_bandwidth

Replays ``instances/events/usar_stream.jsonl`` (3 robots, 120 s): one
:class:`tasking.net.robot.RobotAgent` per robot, each running
``usar_rules.json`` and the policy set on its own events
(:class:`~tasking.net.robot.StreamSource`), on the in-process bus, which
counts the exact payload bytes a Zenoh put would carry (Zenoh's own framing,
a few bytes per message, is not counted).  Events messages are the JSON
envelope (sequence number, incarnation, ...) around the event's JSON; state
and sign-of-life messages are counted apart.  A binary encoding is
measured on the same bodies: msgpack of the envelope (when installed).
Compare with ``bench/results/events_bandwidth.md`` (one pipeline for all
robots, bare event JSON).  Writes ``bench/results/net_bandwidth.md``.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from bench._common import RESULTS, header, md_table
from tasking.events import demos, load_rules, read_stream
from tasking.net.protocol import Envelope, clock_key, decode, encode, robot_key
from tasking.net.robot import RobotAgent, StreamSource
from tasking.net.transport import InProcessBus, InProcessTransport

ROOT = Path(__file__).resolve().parent.parent
STREAM = ROOT / "instances" / "events" / "usar_stream.jsonl"
RULES = ROOT / "instances" / "events" / "usar_rules.json"


def run(policy_name: str) -> dict[str, object]:
    stream = read_stream(STREAM)
    rules = load_rules(RULES)
    ps = demos.usar_policy_sets()[policy_name]
    bus = InProcessBus()
    sup = InProcessTransport(bus)
    counts: dict[str, list[int]] = {}
    packed = [0]
    try:
        import msgpack
    except ImportError:
        msgpack = None

    def on(key: str, payload: bytes) -> None:
        kind = key.rsplit("/", 1)[1]
        c = counts.setdefault(kind, [0, 0])
        c[0] += 1
        c[1] += len(payload)
        if kind == "events":
            env = decode(payload, key)
            if msgpack is not None:
                packed[0] += len(msgpack.packb(json.loads(payload)))
            ack = Envelope("usar", env.robot, "ack", 0, {"inc": env.inc, "upto": env.seq}, "", 0.0)
            k = robot_key("usar", env.robot, "ack")
            sup.publish(k, encode(ack, k))

    sup.subscribe("tasking/usar/robot/*/*", on)
    wall = [0.0]
    robots = sorted({e.robot for e in stream})
    agents = [
        RobotAgent(
            InProcessTransport(bus),
            StreamSource(stream, r),
            mission="usar",
            robot=r,
            rules=rules,
            policies=ps,
            sign_of_life_period=1.0,
            state_period=1.0,
            wall=lambda: wall[0],
        )
        for r in robots
    ]
    key = clock_key("usar")
    sup.publish(key, encode(Envelope("usar", "", "clock", 0, {"time": 0.0, "speed": 1.0}, "", 0.0), key))
    end = stream[-1].time + 1.0
    while wall[0] < end:
        wall[0] += 0.1
        for a in agents:
            a.step()
    out = {
        "policy_set": policy_name,
        "events_sent": counts.get("events", [0, 0])[0],
        "event_bytes": counts.get("events", [0, 0])[1],
        "event_json_bytes": sum(a.sent_bytes for a in agents),
        "msgpack_bytes": packed[0] if msgpack is not None else None,
        "state_msgs": counts.get("state", [0, 0])[0],
        "state_bytes": counts.get("state", [0, 0])[1],
        "sol_msgs": counts.get("signOfLife", [0, 0])[0],
        "sol_bytes": counts.get("signOfLife", [0, 0])[1],
        "suppressed": sum(a.suppressed for a in agents),
        "duration": end,
    }
    for a in agents:
        a.close()
    return out


def main(argv: list[str] | None = None) -> int:
    rows = [run(name) for name in demos.usar_policy_sets()]
    load = Path("/proc/loadavg").read_text().split()[:3] if os.path.exists("/proc/loadavg") else ["?"]
    extra = [
        f"Stream: `{STREAM.relative_to(ROOT)}`, rules `{RULES.relative_to(ROOT)}`, one agent per robot "
        "(operators see their own robot's events only)",
        "Bytes: payloads on the in-process bus = what a Zenoh put carries (Zenoh framing not counted); "
        "events are acknowledged at once, so nothing is resent",
        f"Load average at the start: {' '.join(load)}",
    ]
    lines = header("Bytes on the wire per policy set, filtering on the robots", "bench.net_bandwidth", extra)
    table = [
        (
            r["policy_set"],
            r["events_sent"],
            f"{r['event_bytes']:,}",
            "-" if r["msgpack_bytes"] is None else f"{r['msgpack_bytes']:,}",
            f"{r['state_msgs']} / {r['state_bytes']:,}",
            f"{r['sol_msgs']} / {r['sol_bytes']:,}",
            f"{sum(int(r[k]) for k in ('event_bytes', 'state_bytes', 'sol_bytes')) / r['duration']:.0f}",
        )
        for r in rows
    ]
    cols = (
        "policy set",
        "events sent",
        "event bytes (JSON envelope)",
        "same as msgpack",
        "state msgs / bytes",
        "signOfLife msgs / bytes",
        "all bytes/s",
    )
    lines += ["", *md_table(cols, table), ""]
    lines.append(
        "In-process reference (bench/results/events_bandwidth.md, bare event JSON, one pipeline for all "
        "robots): all 248,019 bytes, critical 6,697."
    )
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "net_bandwidth.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
