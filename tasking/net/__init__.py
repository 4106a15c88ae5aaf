"""Robots on the network: robot agents and the supervisor side over a transport (issue 16).

- :mod:`tasking.net.transport`: the :class:`~tasking.net.transport.Transport`
  protocol (publish bytes on a key, subscribe to a key expression) with an
  in-process bus and Eclipse Zenoh (extra ``zenoh``, imported lazily);
- :mod:`tasking.net.protocol`: key expressions, the message envelope
  (JSON, sequence numbers, optional HMAC under a mission key);
- :mod:`tasking.net.outbox`: the robot's SQLite outbox of unacknowledged events;
- :mod:`tasking.net.robot`: :class:`~tasking.net.robot.RobotAgent` (CEP
  operators, tags and policies on the robot) and the
  :class:`~tasking.net.robot.RobotSource` interface (the simulator, or a real robot);
- :mod:`tasking.net.fleet`: :class:`~tasking.net.fleet.RemoteFleet`, the
  supervisor's model of remote robots that the mission loop plans on, and
  :class:`~tasking.net.fleet.SupervisorLink`, the supervisor's end of the protocol.
"""

from __future__ import annotations

__all__: list[str] = []
