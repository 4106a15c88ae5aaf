"""One transport interface, two implementations: an in-process bus and Eclipse Zenoh.

A :class:`Transport` publishes bytes on a key and delivers the bytes
published on keys matching a key expression (``*`` one chunk, ``**`` any
number) to a callback ``(key, payload)``.  Callbacks run on the transport's
threads and must return quickly: the robot agent and the supervisor link
only queue or check what they receive.  Neither implementation keeps
messages for a subscriber that is not there (Zenoh gives no persistence):
the robot's outbox and the acknowledgements make event delivery reliable.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Sequence
from typing import Any, Protocol

from tasking.net.protocol import NetError

__all__ = [
    "InProcessBus",
    "InProcessTransport",
    "Transport",
    "ZenohTransport",
    "key_matches",
    "zenoh_transport",
]

Callback = Callable[[str, bytes], None]


class Transport(Protocol):
    """Publish/subscribe on key expressions (see the module docstring)."""

    def publish(self, key: str, payload: bytes) -> None:
        """Send ``payload`` on ``key`` (best effort)."""

    def subscribe(self, key_expr: str, callback: Callback) -> Callable[[], None]:
        """Call ``callback(key, payload)`` for every message on a matching key; returns an unsubscribe."""
        ...

    def close(self) -> None:
        """Release the transport (idempotent)."""


def key_matches(expr: str, key: str) -> bool:
    """Whether ``key`` matches the key expression ``expr`` (``*``: one chunk, ``**``: any chunks)."""

    def match(e: Sequence[str], k: Sequence[str]) -> bool:
        if not e:
            return not k
        if e[0] == "**":
            return any(match(e[1:], k[i:]) for i in range(len(k) + 1))
        if not k:
            return False
        return (e[0] == "*" or e[0] == k[0]) and match(e[1:], k[1:])

    return match(expr.split("/"), key.split("/"))


class InProcessBus:
    """The shared medium of :class:`InProcessTransport` endpoints (one mission, one process).

    ``connected`` can be cleared to cut the link (messages are dropped, as a
    network would while disconnected) and set again to restore it.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._subs: list[tuple[str, Callback]] = []
        self.connected = threading.Event()
        self.connected.set()
        self.messages = 0
        self.bytes = 0

    def publish(self, key: str, payload: bytes) -> None:
        """Send ``payload`` on ``key`` (best effort)."""
        if not self.connected.is_set():
            return
        with self._lock:
            subs = [cb for expr, cb in self._subs if key_matches(expr, key)]
            self.messages += 1
            self.bytes += len(payload)
        for cb in subs:
            cb(key, bytes(payload))

    def subscribe(self, key_expr: str, callback: Callback) -> Callable[[], None]:
        """Deliver matching messages to ``callback(key, payload)``; returns an unsubscribe."""
        entry = (key_expr, callback)
        with self._lock:
            self._subs.append(entry)

        def unsubscribe() -> None:
            with self._lock:
                if entry in self._subs:
                    self._subs.remove(entry)

        return unsubscribe


class InProcessTransport:
    """An endpoint on an :class:`InProcessBus`: delivery is synchronous, on the publisher's thread."""

    def __init__(self, bus: InProcessBus) -> None:
        self.bus = bus
        self._unsubs: list[Callable[[], None]] = []
        self._closed = False

    def publish(self, key: str, payload: bytes) -> None:
        """Send ``payload`` on ``key`` (best effort)."""
        if not self._closed:
            self.bus.publish(key, payload)

    def subscribe(self, key_expr: str, callback: Callback) -> Callable[[], None]:
        """Deliver matching messages to ``callback(key, payload)``; returns an unsubscribe."""
        unsub = self.bus.subscribe(key_expr, callback)
        self._unsubs.append(unsub)
        return unsub

    def close(self) -> None:
        """Release the transport (idempotent)."""
        self._closed = True
        for u in self._unsubs:
            u()
        self._unsubs = []


def _endpoint(value: str, name: str) -> str:
    if not isinstance(value, str) or "/" not in value or not value.split("/", 1)[1]:
        raise NetError(name, f"must be a Zenoh endpoint such as tcp/127.0.0.1:7447, got {value!r}")
    return value


class ZenohTransport:
    """A Zenoh session (peer mode by default, multicast scouting off).

    Parameters
    ----------
    listen, connect : sequence of str
        Endpoints to listen on (the supervisor) and to connect to (a robot),
        e.g. ``tcp/127.0.0.1:7447``.
    mode : str
        ``peer`` (default), ``client`` or ``router``.
    scouting : bool
        Multicast and gossip scouting (off by default: they would look beyond the given endpoints).

    Raises
    ------
    NetError
        ``zenoh`` when the extra is missing, ``listen``/``connect`` for a bad endpoint.
    """

    def __init__(
        self,
        *,
        listen: Sequence[str] = (),
        connect: Sequence[str] = (),
        mode: str = "peer",
        scouting: bool = False,
    ) -> None:
        try:
            import zenoh
        except ImportError:
            raise NetError(
                "zenoh", "the Zenoh transport needs eclipse-zenoh: pip install 'tasking[zenoh]'"
            ) from None
        if mode not in ("peer", "client", "router"):
            raise NetError("mode", f"must be peer, client or router, got {mode!r}")
        import json

        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps(mode))
        if listen:
            conf.insert_json5("listen/endpoints", json.dumps([_endpoint(e, "listen") for e in listen]))
        if connect:
            conf.insert_json5("connect/endpoints", json.dumps([_endpoint(e, "connect") for e in connect]))
        conf.insert_json5("scouting/multicast/enabled", "true" if scouting else "false")
        # gossip would tell a robot the supervisor's other addresses: keep to the given endpoints
        conf.insert_json5("scouting/gossip/enabled", "true" if scouting else "false")
        try:
            self._session: Any = zenoh.open(conf)
        except Exception as exc:  # zenoh raises its own ZError on a bad or busy endpoint
            where = "listen" if listen else "connect"
            raise NetError(where, f"cannot open a Zenoh session ({exc})") from None
        self._subs: list[Any] = []
        self._lock = threading.Lock()
        self._closed = False

    def publish(self, key: str, payload: bytes) -> None:
        """Send ``payload`` on ``key`` (best effort)."""
        with self._lock:
            if self._closed:
                return
            self._session.put(key, payload)

    def subscribe(self, key_expr: str, callback: Callback) -> Callable[[], None]:
        """Deliver matching messages to ``callback(key, payload)``; returns an unsubscribe."""

        def handler(sample: Any) -> None:
            # a failing callback must not kill Zenoh's thread
            with contextlib.suppress(Exception):
                callback(str(sample.key_expr), sample.payload.to_bytes())

        sub = self._session.declare_subscriber(key_expr, handler)
        with self._lock:
            self._subs.append(sub)

        def unsubscribe() -> None:
            with self._lock:
                if sub in self._subs:
                    self._subs.remove(sub)
                    sub.undeclare()

        return unsubscribe

    def close(self) -> None:
        """Release the transport (idempotent)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            subs, self._subs = self._subs, []
        for s in subs:
            try:
                s.undeclare()
            except Exception:  # noqa: S112
                continue
        self._session.close()


def zenoh_transport(*, listen: str | None = None, connect: str | None = None) -> ZenohTransport:
    """A peer-mode Zenoh transport listening on or connecting to one endpoint."""
    return ZenohTransport(listen=[listen] if listen else [], connect=[connect] if connect else [])
