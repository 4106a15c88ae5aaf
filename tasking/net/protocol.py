"""The wire protocol between robot agents and the supervisor.

Key expressions (``<m>`` the mission name, ``<id>`` a robot id)::

    tasking/<m>/robot/<id>/hello       robot -> supervisor  agent started (incarnation, outbox state)
    tasking/<m>/robot/<id>/events      robot -> supervisor  events that passed the robot's policies
    tasking/<m>/robot/<id>/state       robot -> supervisor  position, phase, route, progress, versions
    tasking/<m>/robot/<id>/signOfLife  robot -> supervisor  the minimal periodic sign of life
    tasking/<m>/robot/<id>/queries     robot -> supervisor  a question the robot asks (query JSON)
    tasking/<m>/robot/<id>/ack         supervisor -> robot  events received up to a sequence number
    tasking/<m>/robot/<id>/plan        supervisor -> robot  the route to execute (task ids + definitions)
    tasking/<m>/robot/<id>/policies    supervisor -> robot  the policy set, with its version
    tasking/<m>/robot/<id>/answers     supervisor -> robot  the decision on a robot's query
    tasking/<m>/clock                  supervisor -> all    mission time and speed

Every payload is one JSON object, the *envelope*::

    {"v": 1, "mission": m, "robot": id, "kind": k, "inc": incarnation, "seq": n,
     "sent": wall-clock seconds, "body": {...}, "mac": hex}

``body`` is the JSON of an event file's event (``events``), of a policies
file plus ``version`` (``policies``), of task definitions (``plan``).
Every supervisor -> robot body also holds ``to``, the session (``inc``) of
the robot process it is for, as announced by that process's hello: a robot
ignores what was meant for an earlier process under its id (a resent plan
or ack after a restart), so it keeps saying hello until it is answered.
``seq`` counts per robot, incarnation and kind; events are numbered without
gaps (the supervisor takes only the next one and acknowledges cumulatively).
With a mission key, ``mac`` is HMAC-SHA256 over the canonical JSON of the
envelope without ``mac`` and the key expression, keyed per robot with
``HMAC(mission key, robot id)``: a robot holding only its own derived key
cannot speak for another.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from tasking.errors import InputError

__all__ = [
    "ROBOT_KINDS",
    "SUPERVISOR_KINDS",
    "Envelope",
    "NetError",
    "clock_key",
    "decode",
    "encode",
    "parse_key",
    "robot_key",
    "robot_secret",
]

VERSION = 1
ROBOT_KINDS = frozenset({"hello", "events", "state", "signOfLife", "queries"})
"""Kinds a robot publishes."""
SUPERVISOR_KINDS = frozenset({"ack", "plan", "policies", "answers"})
"""Kinds the supervisor publishes to one robot (besides ``clock`` to all)."""


class NetError(InputError):
    """A bad message or setting; ``field`` names what is wrong."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field


def _check_chunk(value: str, name: str) -> str:
    if not isinstance(value, str) or not value or any(c in value for c in "/*$?#") or value != value.strip():
        raise NetError(name, f"must be a non-empty key chunk without / * $ ? #, got {value!r}")
    return value


def robot_key(mission: str, robot: str, kind: str) -> str:
    """The key expression of ``kind`` messages of ``robot`` (``*`` for robot: all robots)."""
    _check_chunk(mission, "mission")
    if robot != "*":
        _check_chunk(robot, "robot")
    if kind not in ROBOT_KINDS | SUPERVISOR_KINDS and kind != "*":
        raise NetError("kind", f"unknown message kind {kind!r}")
    return f"tasking/{mission}/robot/{robot}/{kind}"


def clock_key(mission: str) -> str:
    """The key of the supervisor's clock messages."""
    return f"tasking/{_check_chunk(mission, 'mission')}/clock"


def parse_key(key: str) -> tuple[str, str, str]:
    """``(mission, robot, kind)`` of a robot key; :class:`NetError` ``key`` otherwise."""
    parts = str(key).split("/")
    if len(parts) != 5 or parts[0] != "tasking" or parts[2] != "robot" or not parts[3] or not parts[4]:
        raise NetError("key", f"{key!r} is not tasking/<mission>/robot/<id>/<kind>")
    return parts[1], parts[3], parts[4]


def robot_secret(mission_key: str, robot: str) -> bytes:
    """The key a robot signs with: HMAC-SHA256(mission key, robot id)."""
    return hmac.new(mission_key.encode("utf-8"), robot.encode("utf-8"), hashlib.sha256).digest()


@dataclass(frozen=True)
class Envelope:
    """One message (see the module docstring)."""

    mission: str
    robot: str
    kind: str
    seq: int
    body: Mapping[str, Any]
    inc: str = ""
    sent: float = 0.0
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.seq, bool) or not isinstance(self.seq, int) or self.seq < 0:
            raise NetError("seq", f"must be an integer >= 0, got {self.seq!r}")
        if not isinstance(self.body, Mapping):
            raise NetError("body", f"must be an object, got {type(self.body).__name__}")


def _canonical(obj: Mapping[str, Any], key: str) -> bytes:
    return (key + "\n" + json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)).encode()


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def encode(env: Envelope, key: str, secret: bytes | None = None) -> bytes:
    """The payload of ``env`` published on ``key`` (signed when ``secret`` is given)."""
    obj: dict[str, Any] = {
        "v": VERSION,
        "mission": env.mission,
        "robot": env.robot,
        "kind": env.kind,
        "inc": env.inc,
        "seq": env.seq,
        "sent": env.sent,
        "body": dict(env.body),
    }
    if secret is not None:
        obj["mac"] = hmac.new(secret, _canonical(obj, key), hashlib.sha256).hexdigest()
    return json.dumps(obj, separators=(",", ":"), allow_nan=False).encode("utf-8")


def decode(payload: bytes, key: str, secret: bytes | None = None) -> Envelope:
    """The envelope in ``payload`` received on ``key``.

    Raises
    ------
    NetError
        Malformed JSON, a missing or ill-typed field, a robot or kind that
        contradicts the key, or (with ``secret``) a missing or wrong ``mac``.
    """
    try:
        obj = json.loads(bytes(payload).decode("utf-8"), parse_constant=_reject_constant)
    except (UnicodeDecodeError, ValueError) as exc:
        raise NetError("payload", f"is not JSON ({exc})") from None
    if not isinstance(obj, dict):
        raise NetError("payload", "must be a JSON object")
    if obj.get("v") != VERSION:
        raise NetError("v", f"protocol version must be {VERSION}, got {obj.get('v')!r}")
    for name, typ in (("mission", str), ("robot", str), ("kind", str), ("inc", str), ("body", dict)):
        if not isinstance(obj.get(name), typ):
            raise NetError(name, f"must be a {typ.__name__}, got {obj.get(name)!r}")
    sent = obj.get("sent", 0.0)
    if isinstance(sent, bool) or not isinstance(sent, int | float) or not math.isfinite(sent):
        raise NetError("sent", f"must be a number, got {sent!r}")
    if key.startswith("tasking/") and "/robot/" in key:
        mission, robot, kind = parse_key(key)
        if (obj["mission"], obj["robot"], obj["kind"]) != (mission, robot, kind):
            raise NetError("robot", f"{obj['robot']!r}/{obj['kind']!r} does not match the key {key!r}")
    if secret is not None:
        mac = obj.pop("mac", None)
        if not isinstance(mac, str):
            raise NetError("mac", "missing (a mission key is configured)")
        want = hmac.new(secret, _canonical(obj, key), hashlib.sha256).hexdigest()
        if not hmac.compare_digest(mac, want):
            raise NetError("mac", f"wrong signature for robot {obj['robot']!r}")
    seq = obj.get("seq")
    if isinstance(seq, bool) or not isinstance(seq, int) or seq < 0:
        raise NetError("seq", f"must be an integer >= 0, got {seq!r}")
    return Envelope(obj["mission"], obj["robot"], obj["kind"], seq, obj["body"], obj["inc"], float(sent))
