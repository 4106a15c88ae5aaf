"""The robot agent: the robot's side of the protocol (one process per robot).

:class:`RobotAgent` runs a :class:`RobotSource` (the simulator with just
this robot, :class:`SimRobotSource`, or a real robot's state source behind
the same three methods) at the supervisor's mission time, and

- passes the robot's events through the CEP operators (RULES), the tagging
  and the current policies **on the robot**: only events that pass are
  committed to the :class:`~tasking.net.outbox.Outbox` and published;
  unacknowledged ones are resent from the oldest (after a reconnect, after
  a restart on the same outbox file);
- always publishes its state (position, phase, route, progress, tasks done,
  the plan and policy versions it runs: that is the acknowledgement of a
  plan or a policy change) and its sign of life, so the planner works
  whatever the policies suppress;
- executes the routes the supervisor sends (``plan``) and loads the policy
  sets it pushes (``policies``, versioned).

Time: mission time follows the supervisor's ``clock`` messages (mission
time and speed; the robot extrapolates with its own wall clock, injected as
``wall``).  Nothing moves before the first clock message.

Writing a real robot's source
-----------------------------
Implement :class:`RobotSource`: ``advance(t)`` returns the events the
robot produced up to mission time ``t`` (a ``task.done`` with
``params.task`` when it completes a task, ``victim.found``, ``battery.level``,
anything your RULES expect); ``report()`` returns the state body (see
:meth:`SimRobotSource.report` for the fields); ``assign(route, tasks)``
hands it the route to drive (task ids in order, with their definitions).
"""

from __future__ import annotations

import json
import logging
import math
import threading
import time as _time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any, Protocol

from tasking.events.config import Rules
from tasking.events.engine import Engine
from tasking.events.errors import EventError
from tasking.events.event import Event, event_from_dict, event_to_dict
from tasking.events.policies import PolicyManager, PolicySet
from tasking.events.tags import TagRegistry
from tasking.instance import InstanceError, Task
from tasking.io import task_from_dict, task_to_dict
from tasking.net.outbox import Outbox
from tasking.net.protocol import Envelope, NetError, clock_key, decode, encode, robot_key, robot_secret
from tasking.net.transport import Transport
from tasking.sim.faults import Fault
from tasking.sim.simulator import Simulator
from tasking.sim.world import SimConfig, SimError, World

__all__ = ["RobotAgent", "RobotSource", "SimRobotSource", "StreamSource"]

_log = logging.getLogger("tasking.net.robot")


class RobotSource(Protocol):
    """What the agent needs from a robot (the simulator or a real one; module docstring)."""

    def advance(self, t: float) -> list[Event]:
        """Run to mission time ``t``; the events produced meanwhile, in time order."""
        ...

    def report(self) -> dict[str, Any]:
        """The state body: ``time``, ``position``, ``phase``, ``route``, ``busy_until``, ``done``, ..."""
        ...

    def assign(self, route: Sequence[str], tasks: Sequence[Task]) -> None:
        """Drive ``route`` (task ids); ``tasks`` defines every task it lists."""


class SimRobotSource:
    """One robot of a scenario's world, simulated alone (the other robots run elsewhere).

    Parameters
    ----------
    world : World
        The scenario's world; only robot ``robot`` is kept (all tasks and hidden victims stay).
    robot : str
        The robot's id.
    faults : iterable of Fault
        The scenario's faults; those of other robots are dropped.
    config : SimConfig, optional
    seed : int
        As for the mission (random victims are placed the same way in every process).

    Raises
    ------
    SimError
        ``robot`` if the world has no such robot.
    """

    def __init__(
        self,
        world: World,
        robot: str,
        *,
        faults: Sequence[Fault] = (),
        config: SimConfig | None = None,
        seed: int = 0,
    ) -> None:
        mine = [r for r in world.robots if r.id == robot]
        if not mine:
            raise SimError(
                "robot",
                f"no robot {robot!r} in the scenario (robots: {', '.join(r.id for r in world.robots)})",
            )
        self.robot = robot
        self.sim = Simulator(
            replace(world, robots=tuple(mine)),
            [f for f in faults if f.robot == robot],
            config=config,
            seed=seed,
        )
        self._known = set(self.sim.tasks)

    def advance(self, t: float) -> list[Event]:
        """Run to mission time ``t``; the events meanwhile."""
        if t <= self.sim.time:
            return []
        return list(self.sim.run_until(t))

    def assign(self, route: Sequence[str], tasks: Sequence[Task]) -> None:
        """Record the route and send it to the robot as a ``plan`` message."""
        sim = self.sim
        for task in tasks:
            self._known.add(task.id)
            if task.id in sim.done:
                continue
            if task.id not in sim.tasks:
                if task.id in sim.deleted:
                    continue
                sim.add_task(task)
            elif sim.tasks[task.id] != task:
                sim.modify_task(
                    task.id,
                    **{
                        k: getattr(task, k) for k in ("location", "t_min", "t_max", "service_time", "revenue")
                    },
                )
        sim.assign(self.robot, [t for t in route if t in sim.tasks and t not in sim.done])

    def report(self) -> dict[str, Any]:
        """The state body.

        ``time``, ``position`` [x, y], ``phase``, ``route``, ``busy_until``, ``done`` {task: time},
        ``tasks`` (definitions of tasks the robot found, e.g. victims), ``distance``, ``moving_time``,
        ``battery``, ``stuck``, ``lost``, ``configuration``.
        """
        sim = self.sim
        r = sim.state().robot(self.robot)
        m = sim.metrics()
        found = [task_to_dict(t) for tid, t in sim.tasks.items() if tid not in self._known]
        busy = sim.busy_until(self.robot)
        return {
            "time": float(sim.time),
            "position": [float(r.position[0]), float(r.position[1])],
            "phase": r.phase,
            "route": list(r.route),
            "busy_until": float(busy) if math.isfinite(busy) else None,
            "done": {k: float(v) for k, v in sim.done.items()},
            "tasks": found,
            "distance": float(m.travel_distance.get(self.robot, 0.0)),
            "moving_time": float(m.travel_time.get(self.robot, 0.0)),
            "battery": float(r.battery),
            "stuck": bool(r.stuck),
            "lost": bool(r.lost),
            "configuration": r.configuration,
        }


class StreamSource:
    """A recorded event stream of one robot as a :class:`RobotSource` (no motion, no tasks).

    ``advance(t)`` returns the recorded events up to ``t``; the position in
    the state is the location of the last event that had one.  Useful to
    replay a recording (e.g. ``tasking events import BAG``) through the
    robot-side filtering, and as the smallest example of the interface.
    """

    def __init__(self, events: Sequence[Event], robot: str) -> None:
        self.robot = robot
        self._events = sorted((e for e in events if e.robot == robot), key=lambda e: e.time)
        self._next = 0
        self._time = 0.0
        self._xy = [0.0, 0.0]

    def advance(self, t: float) -> list[Event]:
        """Run to mission time ``t``; the events meanwhile."""
        out = []
        while self._next < len(self._events) and self._events[self._next].time <= t:
            ev = self._events[self._next]
            if ev.location is not None:
                self._xy = [float(ev.location[0]), float(ev.location[1])]
            out.append(ev)
            self._next += 1
        self._time = max(self._time, t)
        return out

    def report(self) -> dict[str, Any]:
        """The state body."""
        return {"time": self._time, "position": list(self._xy), "phase": "idle", "route": [], "done": {}}

    def assign(self, route: Sequence[str], tasks: Sequence[Task]) -> None:
        """Record the route and send it to the robot as a ``plan`` message."""
        return None  # a recording cannot change course

    @property
    def finished(self) -> bool:
        """Whether every recorded event was returned."""
        return self._next >= len(self._events)


class RobotAgent:
    """The robot's end of the protocol (see the module docstring).

    Parameters
    ----------
    transport : Transport
        Connected to the supervisor.
    source : RobotSource
        The robot.
    mission, robot : str
        Names used in the key expressions.
    rules : Rules, optional
        CEP operators and tags applied on the robot.
    policies : PolicySet, optional
        The policies until the supervisor pushes its own (default: communicative).
    outbox : Outbox, optional
        Where committed events wait for their acknowledgement (default: in memory).
    key : str, optional
        The mission key: every message is signed.
    sign_of_life_period : float
        Mission seconds between signs of life (> 0).
    state_period : float
        Wall seconds between state messages (they are also sent on every change).
    resend_after : float
        Wall seconds without an acknowledgement before the outbox is resent.
    wall : callable
        The wall clock (seconds; injected in tests).
    """

    def __init__(
        self,
        transport: Transport,
        source: RobotSource,
        *,
        mission: str,
        robot: str,
        rules: Rules | None = None,
        policies: PolicySet | None = None,
        outbox: Outbox | None = None,
        key: str | None = None,
        sign_of_life_period: float = 5.0,
        state_period: float = 0.5,
        resend_after: float = 0.5,
        wall: Callable[[], float] = _time.monotonic,
    ) -> None:
        for name, v in (
            ("sign_of_life_period", sign_of_life_period),
            ("state_period", state_period),
            ("resend_after", resend_after),
        ):
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v < math.inf:
                raise NetError(name, f"must be a finite number > 0, got {v!r}")
        self.transport = transport
        self.source = source
        self.mission = mission
        self.robot = robot
        robot_key(mission, robot, "events")  # validates the names
        self.rules = rules if rules is not None else Rules.of(())
        self.tags = TagRegistry(self.rules.tags)
        self.policies = PolicyManager.from_set(
            policies if policies is not None else PolicySet(mission=mission), self.tags
        )
        self.policies_version = 0  # 0: the robot's own start-up policies, none from the supervisor yet
        self.outbox = outbox if outbox is not None else Outbox(None, robot=robot, mission=mission)
        self._secret = robot_secret(key, robot) if key else None
        self.sol_period = float(sign_of_life_period)
        self.state_period = float(state_period)
        self.resend_after = float(resend_after)
        self.wall = wall
        self.session = uuid.uuid4().hex[:12]
        self.default_speed = 1.0  # the pace when a clock message gives no speed
        self._seq = {"hello": 0, "state": 0, "signOfLife": 0, "queries": 0}
        self._lock = threading.Lock()
        self._inbox: list[Envelope] = []
        self._to_send: list[dict[str, Any]] = []
        self._open_queries: dict[int, tuple[dict[str, Any], float]] = {}
        self.answers: dict[int, dict[str, Any]] = {}
        self.window = 512  # most events in flight without an acknowledgement
        self._in_flight = 0  # highest sequence number published since the last go-back
        self._published = 0  # highest ever published (for the byte counts)
        self._clock: tuple[float, float, float] | None = None  # (mission time, speed, local wall)
        self._engine: Engine | None = None
        self.time = 0.0
        self.plan_seq = 0
        self._welcomed = False
        self._supervisor: str | None = None
        self._last_hello = -math.inf
        self._last_state = -math.inf
        self._last_resend = -math.inf
        self._next_sol = 0.0
        self._changed = True
        self.rejected: list[str] = []
        self.misaddressed = 0  # supervisor messages addressed to another session of this robot
        self.sent_events = 0
        self.sent_bytes = 0
        self.suppressed = 0
        self._unsubs = [
            transport.subscribe(robot_key(mission, robot, k), self._receive)
            for k in ("ack", "plan", "policies", "answers")
        ]
        self._unsubs.append(transport.subscribe(clock_key(mission), self._receive))

    # ------------------------------------------------------------------ receiving (transport threads)

    def _receive(self, key: str, payload: bytes) -> None:
        try:
            env = decode(payload, key, None if key == clock_key(self.mission) else self._secret)
            if env.mission != self.mission:
                raise NetError("mission", f"{env.mission!r} is not this mission")
        except NetError as exc:
            self._reject(f"{key}: {exc}")
            return
        with self._lock:
            self._inbox.append(env)

    def _reject(self, why: str) -> None:
        self.rejected.append(why)
        _log.warning("rejected %s", why)

    # ------------------------------------------------------------------ sending

    def _publish(
        self, kind: str, body: Mapping[str, Any], seq: int | None = None, inc: str | None = None
    ) -> int:
        if seq is None:
            self._seq[kind] += 1
            seq = self._seq[kind]
        env = Envelope(
            self.mission, self.robot, kind, seq, body, self.session if inc is None else inc, _time.time()
        )
        key = robot_key(self.mission, self.robot, kind)
        data = encode(env, key, self._secret)
        self.transport.publish(key, data)
        return len(data)

    def _sink(self, ev: Event) -> None:
        send, tags, _key = self.policies.decide(ev)
        if not send:
            self.suppressed += 1
            return
        tagged = ev if tags == ev.tags else ev.with_tags(tags)
        self._to_send.append(event_to_dict(tagged))

    def _flush(self) -> None:
        """Commit the events that passed (one transaction), then publish them."""
        if not self._to_send:
            return
        bodies, self._to_send = self._to_send, []
        payloads = [json.dumps(b, separators=(",", ":"), allow_nan=False) for b in bodies]
        self.outbox.commit_many(payloads)
        self._send_window(self.wall())

    def emit(self, event: Event) -> None:
        """An event from outside the source (e.g. diagnostics): through the operators and policies."""
        if self._engine is None:
            self._engine = Engine(self.rules.operators, start=self.time, sink=self._sink)
        self._engine.push(replace(event, time=max(event.time, self._engine.clock)))
        self._flush()

    # ------------------------------------------------------------------ the loop

    def mission_time(self) -> float | None:
        """The supervisor's mission time now, as the robot extrapolates it (None before the first clock)."""
        if self._clock is None:
            return None
        t0, speed, w0 = self._clock
        return t0 + max(0.0, self.wall() - w0) * speed

    def step(self) -> None:
        """Take in what arrived, run the robot to the mission time, publish what is due."""
        with self._lock:
            inbox, self._inbox = self._inbox, []
        for env in inbox:
            try:
                self._handle(env)
            except (NetError, EventError, SimError, InstanceError, KeyError, TypeError, ValueError) as exc:
                self._reject(f"{env.kind} #{env.seq}: {exc}")
        now = self.wall()
        if not self._welcomed and now - self._last_hello >= self.resend_after:
            self._publish(
                "hello",
                {
                    "incarnation": self.outbox.incarnation,
                    "next_seq": self.outbox.next_seq,
                    "pending": len(self.outbox),
                },
            )
            self._last_hello = now
        t = self.mission_time()
        if t is not None and t > self.time:
            if self._engine is None:
                self._engine = Engine(self.rules.operators, start=self.time, sink=self._sink)
            for ev in self.source.advance(t):
                if ev.type == "signOfLife":
                    continue  # the agent sends its own, outside the policies
                if ev.type in ("task.done", "task.started"):
                    self._changed = True
                self._engine.push(replace(ev, time=max(ev.time, self._engine.clock)))
            self._engine.advance(max(t, self._engine.clock))
            self._flush()
            self.time = t
            report = self.source.report()
            while self._next_sol <= t and not report.get("lost"):
                self._publish("signOfLife", {"time": self._next_sol if self._next_sol > 0 else t})
                self._next_sol = (math.floor(t / self.sol_period) + 1) * self.sol_period
        if self._changed or now - self._last_state >= self.state_period:
            self.publish_state()
        self._send_window(now)
        for qid, (body, sent) in list(self._open_queries.items()):
            if now - sent >= self.resend_after:
                self._publish("queries", body, seq=qid)
                self._open_queries[qid] = (body, now)

    def ask(
        self,
        query_type: str,
        description: str,
        options: Sequence[str] | Mapping[str, Any],
        *,
        suggestion: Any = None,
        payload: Mapping[str, Any] | None = None,
    ) -> int:
        """Ask the supervisor (its query manager decides the mode); the id its answer comes under.

        The answer arrives in :attr:`answers` (``{"id", "answer", "withdrawn"}``); the question is
        resent every ``resend_after`` seconds until it does.
        """
        self._seq["queries"] += 1
        qid = self._seq["queries"]
        body = {
            "id": qid,
            "type": query_type,
            "description": description,
            "options": list(options) if not isinstance(options, Mapping) else dict(options),
            "suggestion": suggestion,
            "payload": dict(payload or {}),
            "time": self.time,
        }
        self._publish("queries", body, seq=qid)
        self._open_queries[qid] = (body, self.wall())
        return qid

    def _send_window(self, now: float) -> None:
        """Publish committed events not yet in flight, at most ``window`` unacknowledged ones.

        Without progress (no acknowledgement) for ``resend_after`` seconds, everything in the window
        is sent again from the oldest (go-back-N: the supervisor takes only the next number).
        """
        pending = self.outbox.pending(limit=self.window)
        if not pending:
            self._in_flight = 0
            return
        first = pending[0][0]
        if self._in_flight < first or now - self._last_resend >= self.resend_after:
            self._in_flight = first - 1  # nothing in flight, or no progress: (re)send the window
            self._last_resend = now
        for seq, payload in pending:
            if seq <= self._in_flight:
                continue
            size = self._publish("events", json.loads(payload), seq=seq, inc=self.outbox.incarnation)
            if seq > self._published:
                self._published = seq
                self.sent_events += 1
                self.sent_bytes += size
            self._in_flight = seq

    def publish_state(self) -> None:
        """Send the state now."""
        body = dict(self.source.report())
        body.update(plan=self.plan_seq, policies_version=self.policies_version, mission_time=self.time)
        self._publish("state", body)
        self._last_state = self.wall()
        self._changed = False

    def _handle(self, env: Envelope) -> None:
        b = env.body
        if env.kind == "clock":
            t, speed = b.get("time"), b.get("speed", self.default_speed)
            if not all(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                for v in (t, speed)
            ):
                raise NetError("clock", "needs finite time and speed")
            assert isinstance(t, int | float) and isinstance(speed, int | float)
            self._clock = (float(t), max(0.0, float(speed)), self.wall())
            if env.inc != self._supervisor:
                self._supervisor = env.inc  # a (new) supervisor: announce ourselves to it
                self._welcomed = False
                self._last_hello = -math.inf
        elif b.get("to") != self.session:
            # for an earlier process of this robot (or sent before our hello): not ours to apply
            self.misaddressed += 1
        elif env.kind == "ack":
            self._welcomed = True
            ours = b.get("inc") == self.outbox.incarnation and isinstance(b.get("upto"), int)
            if ours and self.outbox.acknowledge(int(b["upto"])):
                self._last_resend = self.wall()  # progress: give the rest time to arrive
        elif env.kind == "plan":
            self._welcomed = True
            seq = b.get("seq")
            if not isinstance(seq, int) or isinstance(seq, bool):
                raise NetError("plan.seq", "must be an integer")
            if seq <= self.plan_seq:
                return  # a resend of a plan already running
            route = b.get("route")
            if not isinstance(route, list) or not all(isinstance(x, str) for x in route):
                raise NetError("plan.route", "must be a list of task ids")
            tasks = [task_from_dict(d, f"plan.tasks[{k}]") for k, d in enumerate(b.get("tasks", []))]
            self.source.assign(route, tasks)
            self.plan_seq = seq
            self._changed = True
        elif env.kind == "policies":
            version = b.get("version")
            if not isinstance(version, int) or isinstance(version, bool):
                raise NetError("policies.version", "must be an integer")
            if version <= self.policies_version:
                return
            pset = PolicySet.from_dict(b.get("set"), "policies.set")
            self.policies.load(pset)
            self.policies_version = version
            self._changed = True
        elif env.kind == "answers":
            qid = b.get("id")
            if isinstance(qid, int) and qid in self._open_queries:
                del self._open_queries[qid]
                self.answers[qid] = {k: v for k, v in b.items() if k != "to"}

    def run(self, stop: threading.Event, tick: float = 0.02) -> None:
        """Step every ``tick`` wall seconds until ``stop`` is set."""
        while not stop.is_set():
            self.step()
            stop.wait(tick)

    def close(self) -> None:
        """Unsubscribe and close the outbox (the transport is the caller's)."""
        for u in self._unsubs:
            u()
        self._unsubs = []
        self.outbox.close()


def event_of(body: Mapping[str, Any], where: str) -> Event:
    """The event in a message body (:class:`EventError` naming ``where``)."""
    return event_from_dict(dict(body), where)
