"""The supervisor's side: remote robots as the fleet the mission loop plans on.

The mission loop (:mod:`tasking.sim.runner`, driven by
:class:`~tasking.sim.live.LiveMission`) needs a small *fleet* interface
from its simulator: ``time``, ``robot_ids``, ``events`` (what the
supervisor has received), ``tasks``/``done``/``deleted``, ``state()``,
``remaining_instance()``, ``assign()``, ``busy_until()``, ``busy()``,
``next_event_time()``, ``run_until()``, ``add_task()``/``modify_task()``/
``delete_task()``, ``metrics()`` and ``traces()`` (:class:`Fleet`).
:class:`RemoteFleet` implements it from the robots' messages: it keeps the
supervisor's task bookkeeping (inherited from
:class:`~tasking.sim.Simulator`, whose robots it never simulates), takes
each robot's position, phase, route and progress from its ``state``
messages, and sends an ``assign`` as a ``plan`` message.  Planning logic
stays in one place: the same ``decide`` pass plans simulated and remote
robots.

:class:`SupervisorLink` is the protocol's supervisor end: it checks every
message (envelope, mission key, known robot, sequence numbers), drops
duplicates, acknowledges events cumulatively, keeps the policy and plan
versions each robot runs and resends plans and policies until a robot's
state shows it runs them, and broadcasts the mission clock.  Rejected
messages are counted and logged (``rejected``), never raised.
"""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time as _time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from tasking.events.errors import EventError
from tasking.events.event import Event, event_from_dict
from tasking.events.operators import OperatorSpec
from tasking.events.policies import PolicySet
from tasking.events.watchdog import SignOfLife
from tasking.instance import Instance, InstanceError, Task
from tasking.io import task_from_dict, task_to_dict
from tasking.net.protocol import Envelope, NetError, clock_key, decode, encode, robot_key, robot_secret
from tasking.net.transport import Transport
from tasking.sim.simulator import Metrics, SimState
from tasking.sim.simulator import Simulator as _Simulator
from tasking.sim.world import SimConfig, SimError, World

__all__ = ["Fleet", "RemoteFleet", "RobotLink", "SupervisorLink"]

_log = logging.getLogger("tasking.net.supervisor")
_EPS = 1e-9
FloatArray = np.ndarray


class Fleet(Protocol):
    """What the mission loop uses of its fleet (the simulator, or :class:`RemoteFleet`)."""

    time: float
    events: list[Event]
    tasks: dict[str, Task]
    done: dict[str, float]
    deleted: set[str]

    @property
    def robot_ids(self) -> tuple[str, ...]:
        """Robot ids in world order."""
        ...

    def state(self) -> SimState:
        """Robots (position, phase, route) and open tasks now."""
        ...

    def remaining_instance(
        self, *, relative: bool = True, exclude_lost: bool = False, **kwargs: Any
    ) -> Instance:
        """The planning instance of the open tasks from where the robots are."""
        ...

    def assign(self, robot_id: str, route: Sequence[str]) -> None:
        """Give a robot its route."""
        ...

    def busy_until(self, robot_id: str) -> float:
        """When a robot serving or waiting at a task is free."""
        ...

    def busy(self) -> bool:
        """Whether a robot that is not lost has work."""
        ...

    def next_event_time(self) -> float:
        """When to look again."""
        ...

    def run_until(self, t: float) -> list[Event]:
        """Move to mission time ``t``; the new events."""
        ...

    def add_task(self, task: Task) -> None:
        """A supervisor's AddTask."""
        ...

    def modify_task(self, task_id: str, **values: Any) -> Task:
        """A supervisor's ModifyTask."""
        ...

    def delete_task(self, task_id: str) -> None:
        """A supervisor's DeleteTask."""
        ...

    def metrics(self) -> Metrics:
        """Mission figures so far."""
        ...


@dataclass
class RobotLink:
    """What the supervisor knows of one robot's connection (mutable, private to the link)."""

    robot: str
    session: str | None = None
    state_seq: int = 0
    sol_seq: int = 0
    event_inc: str | None = None
    expected: dict[str, int] = field(default_factory=dict)  # incarnation -> next event seq
    plan_seq: int = 0
    route: tuple[str, ...] = ()
    plan_tasks: list[dict[str, Any]] = field(default_factory=list)
    plan_pending: bool = False
    ack_due: bool = False
    asked: dict[int, Any] = field(default_factory=dict)  # robot's query id -> QueryHandle
    answered: dict[int, dict[str, Any]] = field(default_factory=dict)  # robot's query id -> answer body
    plan_sent: float = -math.inf
    applied_plan: int = 0
    policies_version: int | None = None
    policies_sent: float = -math.inf
    last_state: dict[str, Any] | None = None
    last_heard: float = -math.inf  # wall
    received: int = 0
    duplicates: int = 0


class RemoteFleet(_Simulator):
    """Remote robots as a fleet (see the module docstring); built by :class:`SupervisorLink`.

    Only the task bookkeeping of :class:`~tasking.sim.Simulator` is used
    (tasks, done, deleted, edits, planning instances from the robots'
    reported positions); hidden victims are not known to a supervisor.
    """

    def __init__(
        self, world: World, link: SupervisorLink, *, config: SimConfig | None = None, tick: float = 0.25
    ) -> None:
        super().__init__(world, (), config=config, seed=0)
        self._hidden = {}
        self._free_victims = []
        self.hidden_victims = ()
        self.link = link
        self.tick = float(tick)
        self._inbox: list[Event] = []
        self._states: dict[str, dict[str, Any]] = {}
        self._resets: set[str] = set()
        self._lock = threading.Lock()

    # the robots are not simulated here
    def _process_robots(self) -> None:
        return None

    def _process_due(self) -> None:
        return None

    def assign(self, robot_id: str, route: Sequence[str]) -> None:
        """Record the route and send it to the robot as a ``plan`` message."""
        rob = self._robot(robot_id)
        if isinstance(route, str):
            raise SimError("route", "must be a sequence of task ids, not a string")
        route = list(route)
        for k, tid in enumerate(route):
            if tid not in self.tasks:
                raise SimError(f"route[{k}]", f"no known task {tid!r}")
        if len(set(route)) != len(route):
            raise SimError("route", "lists a task twice")
        rob.route = route
        if not route:
            rob.phase = "idle"
        self.link.send_plan(robot_id, tuple(route), [self.tasks[t] for t in route])

    def queue_event(self, ev: Event) -> None:
        """An event received from a robot (taken in at the next ``run_until``)."""
        with self._lock:
            self._inbox.append(ev)

    def queue_reset(self, robot: str) -> None:
        """A new process of ``robot``: it holds no route until the next plan."""
        with self._lock:
            self._resets.add(robot)

    def queue_state(self, robot: str, body: dict[str, Any], current_plan: bool) -> None:
        """A robot's state message (taken in at the next ``run_until``)."""
        with self._lock:
            self._states[robot] = {**body, "_current": current_plan}

    def run_until(self, t: float) -> list[Event]:
        """Take in the messages received so far and move the clock to ``t``; the new events."""
        if isinstance(t, bool) or not isinstance(t, int | float) or math.isnan(t):
            raise SimError("t", f"must be a number, got {t!r}")
        if t < self.time:
            raise SimError("t", f"{t:g} is before the current time {self.time:g}")
        with self._lock:
            inbox, self._inbox = self._inbox, []
            states, self._states = self._states, {}
            resets, self._resets = self._resets, set()
        before = self.time
        self.time = float(t)
        for rid in resets:
            rob = self._robots[rid]
            rob.route, rob.phase, rob.legs = [], "idle", []
        for rid, body in states.items():
            self._apply_state(rid, body)
        out = []
        for ev in inbox:
            # the robot's clock follows ours, give or take the link: an event is logged in the window
            # it arrived in (its own time kept in params.reported_time when it differs)
            stamp = min(max(ev.time, before), self.time)
            if abs(stamp - ev.time) > _EPS:
                ev = replace(ev, time=stamp, params={**ev.params, "reported_time": ev.time})
            out.append(ev)
        out.sort(key=lambda e: e.time)
        self.events.extend(out)
        return out

    def _apply_state(self, rid: str, b: Mapping[str, Any]) -> None:
        rob = self._robots[rid]
        pos = b.get("position")
        if isinstance(pos, list) and len(pos) == 2:
            new = np.array([float(pos[0]), float(pos[1])])
            if np.linalg.norm(new - rob.pos) > _EPS:
                rob.trace.append((float(new[0]), float(new[1])))
            rob.pos = new
        for d in b.get("tasks", ()):  # found by the robot (victims)
            try:
                task = task_from_dict(d, "state.tasks")
            except (InstanceError, TypeError, ValueError):
                continue
            if task.id not in self.tasks and task.id not in self.done and task.id not in self.deleted:
                self.tasks[task.id] = task
        done = b.get("done", {})
        if isinstance(done, Mapping):
            for tid, when in done.items():
                if tid in self.tasks and tid not in self.done and isinstance(when, int | float):
                    self.done[tid] = min(float(when), self.time)
        rob.distance = float(b.get("distance", rob.distance) or 0.0)
        rob.moving_time = float(b.get("moving_time", rob.moving_time) or 0.0)
        rob.lost = bool(b.get("lost", False))
        if b.get("_current"):  # the robot runs our latest plan: its route and phase are the truth
            route = b.get("route", [])
            rob.route = [t for t in route if isinstance(t, str) and t in self.tasks]
            rob.phase = str(b.get("phase", "idle"))
            busy = b.get("busy_until")
            rob.wait_until = float(busy) if isinstance(busy, int | float) else self.time
            rob.serve_left = max(0.0, rob.wait_until - self.time)
            rob.stuck_until = self.time + 1.0 if b.get("stuck") else -math.inf
        else:
            rob.route = [t for t in rob.route if t not in self.done]

    def next_event_time(self) -> float:
        """One ``tick`` from now: remote robots report when they report."""
        return self.time + self.tick

    def busy(self) -> bool:
        """Whether a robot holds undone work, or one that gives signs of life is not idle.

        A silent robot's last route counts until its tasks are done (by
        others): it may come back, so the mission waits rather than stalls.
        """
        return any(
            any(t not in self.done for t in r.route) or (r.phase != "idle" and self.link.alive(rid))
            for rid, r in self._robots.items()
        )

    def busy_until(self, robot_id: str) -> float:
        """When the robot said it finishes its current task."""
        rob = self._robot(robot_id)
        if rob.phase not in ("serving", "waiting") or not rob.route:
            return self.time
        return max(self.time, rob.wait_until)

    def metrics(self) -> Metrics:
        """Figures from the robots' reports (victims and coverage are the robots' own business)."""
        return Metrics(
            time=self.time,
            mission_time=max(self.done.values(), default=0.0),
            travel_distance={r.spec.id: r.distance for r in self._robots.values()},
            travel_time={r.spec.id: r.moving_time for r in self._robots.values()},
            tasks_done=len(self.done),
            victims_found=0,
            victims_supplied=0,
            coverage=0.0,
        )

    def policy_versions(self) -> dict[str, int | None]:
        """The policy version each robot acknowledged (None: none of the supervisor's yet)."""
        return self.link.policy_versions()

    @property
    def supervisor_operators(self) -> tuple[OperatorSpec, ...]:
        """The sign-of-life watchdog the supervisor runs (the robots run the RULES)."""
        return self.link.watchdog()


class SupervisorLink:
    """The supervisor's end of the protocol (see the module docstring).

    Parameters
    ----------
    transport : Transport
        Listening for the robots.
    world : World
        The mission's world (robots and tasks); every robot of it is expected.
    mission : str
        The mission name in the key expressions.
    key : str, optional
        Mission key: unsigned or wrongly signed messages are rejected.
    config : SimConfig, optional
        Planning tolerances and the sign-of-life period.
    factor : float
        ``signOfLife.missing`` after ``factor`` x the period without a sign (>= 1).
    resend_after : float
        Wall seconds before a plan or policy set not yet acknowledged is sent again.
    wall : callable
        Wall clock (injected in tests).
    """

    def __init__(
        self,
        transport: Transport,
        world: World,
        *,
        mission: str,
        key: str | None = None,
        config: SimConfig | None = None,
        factor: float = 2.5,
        resend_after: float = 0.5,
        wall: Callable[[], float] = _time.monotonic,
    ) -> None:
        if isinstance(factor, bool) or not isinstance(factor, int | float) or not 1 <= factor < math.inf:
            raise NetError("factor", f"must be a finite number >= 1, got {factor!r}")
        clock_key(mission)
        self.transport = transport
        self.mission = mission
        self.key = key
        self.config = config if config is not None else SimConfig()
        self.factor = float(factor)
        self.resend_after = float(resend_after)
        self.wall = wall
        self.robots = {r.id: RobotLink(r.id) for r in world.robots}
        self._secrets = {r: robot_secret(key, r) for r in self.robots} if key else {}
        self._lock = threading.RLock()
        self.rejected: list[str] = []
        self.policies: tuple[int, dict[str, Any]] | None = None
        self.clock: Callable[[], tuple[float, float]] = lambda: (0.0, 0.0)
        self.fleet = RemoteFleet(world, self, config=self.config)
        self._last_life: dict[str, float] = {}
        self._unsubs = [transport.subscribe(robot_key(mission, "*", "*"), self._receive)]
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.bytes_in = 0
        self.messages_in = 0
        self.session = uuid.uuid4().hex[:12]  # robots say hello again to a new supervisor
        self._outgoing: list[tuple[str, bytes]] = []
        self.ask: Callable[[Any], Any] | None = None  # opens a robot's query (set by connect_mission)
        self.withdraw: Callable[[int], Any] | None = None  # withdraws one by its manager's id

    @property
    def lost_after(self) -> float:
        """Mission seconds of silence after which a robot counts as lost (factor x period)."""
        return self.factor * self.config.sign_of_life_period

    def watchdog(self) -> tuple[OperatorSpec, ...]:
        """The sign-of-life watchdog on every robot (``signOfLife.missing`` / ``signOfLife.restored``)."""
        p = self.config.sign_of_life_period
        return (
            SignOfLife(
                output="signOfLife.missing",
                period=p,
                factor=self.factor,
                periods=tuple((r, p) for r in self.robots),
                restored="signOfLife.restored",
            ),
        )

    # ------------------------------------------------------------------ receiving

    def _reject(self, why: str) -> None:
        with self._lock:
            self.rejected.append(why)
        _log.warning("rejected %s", why)

    def _receive(self, key: str, payload: bytes) -> None:
        try:
            self._handle(key, payload)
        except Exception as exc:  # a bad message must never stop the supervisor
            self._reject(f"{key}: {type(exc).__name__}: {exc}")

    def _handle(self, key: str, payload: bytes) -> None:
        parts = key.split("/")
        if len(parts) != 5 or parts[4] not in ("hello", "events", "state", "signOfLife", "queries"):
            return  # our own messages to the robots
        self.messages_in += 1
        self.bytes_in += len(payload)
        rid = parts[3]
        link = self.robots.get(rid)
        if link is None:
            self._reject(f"{key}: unknown robot {rid!r}")
            return
        try:
            env = decode(payload, key, self._secrets.get(rid) if self.key else None)
        except NetError as exc:
            self._reject(f"{key}: {exc}")
            return
        with self._lock:
            link.last_heard = self.wall()
            if env.kind == "hello":
                self._hello(link, env)
            elif link.session is None or env.inc != link.session and env.kind != "events":
                self._reject(f"{key}: session {env.inc!r} not announced by a hello")
            elif env.kind == "events":
                self._event(link, env)
            elif env.kind == "queries":
                self._query(link, env)
            elif env.kind == "state":
                if env.seq <= link.state_seq:
                    self._reject(f"{key}: state #{env.seq} is not newer than #{link.state_seq}")
                    return
                link.state_seq = env.seq
                self._state(link, env)
            elif env.kind == "signOfLife":
                if env.seq <= link.sol_seq:
                    self._reject(f"{key}: signOfLife #{env.seq} is not newer than #{link.sol_seq}")
                    return
                link.sol_seq = env.seq
                t = env.body.get("time")
                if not isinstance(t, int | float) or isinstance(t, bool) or not math.isfinite(t):
                    self._reject(f"{key}: signOfLife.time must be a number")
                    return
                self._last_life[rid] = float(t)
                self.fleet.queue_event(Event(type="signOfLife", time=float(t), robot=rid))

    def _hello(self, link: RobotLink, env: Envelope) -> None:
        inc = env.body.get("incarnation")
        if not isinstance(inc, str) or not inc:
            self._reject(f"{link.robot}/hello: incarnation missing")
            return
        if env.inc != link.session:
            link.session = env.inc  # a new process of this robot
            link.state_seq = link.sol_seq = 0
            link.applied_plan = 0
            link.plan_sent = link.policies_sent = -math.inf
            link.policies_version = None
            # the new process knows no route: nothing to resend; the next re-plan gives it work
            link.route, link.plan_tasks, link.plan_pending = (), [], False
            self._forget_queries(link)
            self.fleet.queue_reset(link.robot)
        link.event_inc = inc
        link.expected.setdefault(inc, 1)
        self._ack(link)  # the next tick answers, with the policies the robot does not run yet

    def _forget_queries(self, link: RobotLink) -> None:
        """The questions of a process that is gone: withdrawn if still open, their ids freed.

        The new process numbers its queries from 1 again; a kept id would take its first
        question for a resend of the old one, or give it the old one's answer.
        """
        from tasking.queries.errors import QueryClosedError

        for handle in link.asked.values():
            if self.withdraw is not None and not handle.done():
                with contextlib.suppress(QueryClosedError):  # answered meanwhile: nobody to tell
                    self.withdraw(handle.id)
        link.asked.clear()
        link.answered.clear()

    def _event(self, link: RobotLink, env: Envelope) -> None:
        if link.event_inc is None or env.inc != link.event_inc:
            self._reject(f"{link.robot}/events: outbox {env.inc!r} not announced by a hello")
            return
        want = link.expected[env.inc]
        if env.seq < want:
            link.duplicates += 1  # a resend of what we have: acknowledge again, count once
            self._ack(link)
            return
        if env.seq > want:
            self._reject(f"{link.robot}/events: #{env.seq} out of order (expected #{want})")
            self._ack(link)
            return
        try:
            ev = event_from_dict(dict(env.body), f"{link.robot}/events#{env.seq}")
        except EventError as exc:
            self._reject(str(exc))
            link.expected[env.inc] = (
                want + 1
            )  # a committed event we cannot read: skip it, never block the rest
            self._ack(link)
            return
        if ev.robot != link.robot:
            self._reject(f"{link.robot}/events#{env.seq}: robot {ev.robot!r} is not the sender")
            link.expected[env.inc] = want + 1
            self._ack(link)
            return
        link.expected[env.inc] = want + 1
        link.received += 1
        ev = replace(ev, params={**ev.params, "seq": env.seq})
        self.fleet.queue_event(ev)
        self._ack(link)

    def _query(self, link: RobotLink, env: Envelope) -> None:
        """A robot's question: asked through ``ask`` (the mission's query manager) once per id."""
        from tasking.queries.errors import QueryError
        from tasking.queries.query import Query, options_from_dict

        b = env.body
        qid = b.get("id")
        if not isinstance(qid, int) or isinstance(qid, bool):
            self._reject(f"{link.robot}/queries: id must be an integer")
            return
        if qid in link.asked:
            if qid in link.answered:
                link.answered[qid]["_resend"] = True  # the robot missed the answer
            return
        if self.ask is None:
            self._reject(f"{link.robot}/queries: this supervisor takes no robot queries")
            return
        try:
            q = Query(
                type=str(b.get("type", "")),
                description=str(b.get("description", "")),
                options=options_from_dict(b.get("options"), "options"),
                suggestion=b.get("suggestion"),
                payload=dict(b.get("payload") or {}),
                robot=link.robot,
            )
        except (QueryError, TypeError, ValueError) as exc:
            self._reject(f"{link.robot}/queries#{qid}: {exc}")
            return
        link.asked[qid] = self.ask(q)

    def _answers(self, link: RobotLink) -> None:
        """Answers to the robot's queries that closed since the last tick (resent on demand)."""
        for qid, handle in link.asked.items():
            body = link.answered.get(qid)
            if body is None and handle.done():
                d = handle.decision
                answer = None if d is None else d.answer
                body = {"id": qid, "answer": answer, "withdrawn": d is None or bool(handle.withdrawn)}
                link.answered[qid] = {**body, "_resend": True}
            if body is not None and body.pop("_resend", False):
                self._send(link.robot, "answers", {k: v for k, v in body.items() if k != "_resend"}, qid)

    def _state(self, link: RobotLink, env: Envelope) -> None:
        b = dict(env.body)
        applied = b.get("plan", 0)
        pv = b.get("policies_version")
        if isinstance(applied, int):
            link.applied_plan = applied
            if applied >= link.plan_seq:
                link.plan_pending = False
        if isinstance(pv, int) and pv > 0:
            link.policies_version = pv
        link.last_state = b
        self.fleet.queue_state(
            link.robot, b, current_plan=not link.plan_pending and link.applied_plan >= link.plan_seq
        )

    # ------------------------------------------------------------------ sending

    def _send(self, robot: str, kind: str, body: Mapping[str, Any], seq: int = 0) -> None:
        # addressed to the robot process that said hello: a restarted process (same key, new
        # session) must not take a resend meant for its predecessor as its welcome or its route
        key = robot_key(self.mission, robot, kind)
        body = {**body, "to": self.robots[robot].session}
        env = Envelope(self.mission, robot, kind, seq, body, "", _time.time())
        self._outgoing.append((key, encode(env, key, self._secrets.get(robot))))

    def _deliver(self) -> None:
        """Publish what was queued under the lock (never publish while holding it)."""
        with self._lock:
            out, self._outgoing = self._outgoing, []
        for key, data in out:
            self.transport.publish(key, data)

    def _ack(self, link: RobotLink) -> None:
        # sent by the next tick, one cumulative ack for everything received meanwhile: nothing is
        # published from the transport's receiving thread (Zenoh callbacks must not block)
        link.ack_due = True

    def _send_ack(self, link: RobotLink) -> None:
        inc = link.event_inc
        link.ack_due = False
        if inc is not None:
            self._send(link.robot, "ack", {"inc": inc, "upto": link.expected[inc] - 1})

    def send_plan(self, robot: str, route: tuple[str, ...], tasks: Sequence[Task]) -> None:
        """Give ``robot`` a new route (called by the fleet's ``assign``)."""
        with self._lock:
            link = self.robots[robot]
            link.plan_seq += 1
            link.route = route
            link.plan_tasks = [task_to_dict(t) for t in tasks]
            link.plan_pending = True
            self._send_plan(link)
        self._deliver()

    def _send_plan(self, link: RobotLink) -> None:
        body = {"seq": link.plan_seq, "route": list(link.route), "tasks": link.plan_tasks}
        self._send(link.robot, "plan", body, link.plan_seq)
        link.plan_sent = self.wall()

    def set_policies(self, version: int, policies: PolicySet) -> None:
        """Push policy set ``version`` to every robot (resent until each acknowledges it)."""
        with self._lock:
            self.policies = (int(version), policies.to_dict())
            for link in self.robots.values():
                if link.session is not None:
                    self._send_policies(link)
        self._deliver()

    def _send_policies(self, link: RobotLink) -> None:
        assert self.policies is not None
        version, body = self.policies
        self._send(link.robot, "policies", {"version": version, "set": body}, version)
        link.policies_sent = self.wall()

    def policy_versions(self) -> dict[str, int | None]:
        """Per robot, the policy version its last state reported (None: not the supervisor's yet)."""
        with self._lock:
            return {r: link.policies_version for r, link in self.robots.items()}

    def wait_for_robots(self, timeout: float, poll: float = 0.05) -> bool:
        """Wait up to ``timeout`` wall seconds for every robot's hello; whether all came."""
        end = self.wall() + timeout
        while True:
            with self._lock:
                if all(link.session is not None for link in self.robots.values()):
                    return True
            if self.wall() >= end:
                return False
            _time.sleep(poll)

    def alive(self, robot: str) -> bool:
        """Whether ``robot`` gave a sign of life within ``lost_after`` mission seconds."""
        last = self._last_life.get(robot, 0.0)
        return self.fleet.time - last <= self.lost_after + _EPS

    def tick(self) -> None:
        """Broadcast the clock; resend plans and policies not yet acknowledged."""
        t, speed = self.clock()
        env = Envelope(self.mission, "", "clock", 0, {"time": t, "speed": speed}, self.session, _time.time())
        key = clock_key(self.mission)
        self.transport.publish(key, encode(env, key, None))
        now = self.wall()
        with self._lock:
            for link in self.robots.values():
                if link.ack_due:
                    self._send_ack(link)
                if link.asked:
                    self._answers(link)
                if link.session is None:
                    continue
                if link.plan_pending and now - link.plan_sent >= self.resend_after:
                    self._send_plan(link)
                pv = self.policies[0] if self.policies is not None else None
                if (
                    pv is not None
                    and link.policies_version != pv
                    and now - link.policies_sent >= self.resend_after
                ):
                    self._send_policies(link)
        self._deliver()

    def start(self, period: float = 0.1) -> None:
        """Call :meth:`tick` every ``period`` wall seconds in a thread of its own."""

        def run() -> None:
            while not self._stop.is_set():
                try:
                    self.tick()
                except Exception as exc:  # keep ticking: a transport hiccup must not end the mission
                    _log.warning("tick failed: %s", exc)
                self._stop.wait(period)

        self._thread = threading.Thread(target=run, name="tasking-link", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop ticking and unsubscribe (the transport is the caller's)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2)
        for u in self._unsubs:
            u()
        self._unsubs = []

    def stats(self) -> dict[str, Any]:
        """Per robot: events received, duplicates dropped, plan and policy versions; rejected count."""
        with self._lock:
            return {
                "robots": {
                    r: {
                        "received": link.received,
                        "duplicates": link.duplicates,
                        "plan": link.plan_seq,
                        "plan_applied": link.applied_plan,
                        "policies_version": link.policies_version,
                    }
                    for r, link in self.robots.items()
                },
                "rejected": len(self.rejected),
                "messages_in": self.messages_in,
                "bytes_in": self.bytes_in,
            }


def connect_mission(mission: Any, link: SupervisorLink) -> Callable[[], None]:
    """Wire a :class:`~tasking.sim.live.LiveMission` on ``link.fleet`` to the link.

    The link broadcasts the mission's clock (speed 0 while paused or over)
    and pushes every policy change (with the mission's policy version) to
    the robots.  Returns the unsubscribe function.
    """

    def clock() -> tuple[float, float]:
        running = mission.status == "running"
        return float(mission.time), float(mission.speed) if running else 0.0

    link.clock = clock
    link.ask = mission.queries.ask  # a robot's questions go to the mission's query manager
    link.withdraw = mission.queries.withdraw
    link.set_policies(mission.policies_version, mission.policies.to_set(mission.name))

    def on_change(kind: str, data: Any) -> None:
        if kind == "policies":
            link.set_policies(mission.policies_version, mission.policies.to_set(mission.name))

    unsubscribe: Callable[[], None] = mission.subscribe(on_change)
    return unsubscribe


class LocalRobots:
    """Robot agents of a scenario in threads of this process, on an in-process bus."""

    def __init__(self, agents: Sequence[Any], tick: float = 0.02) -> None:
        self.agents = list(agents)
        self._stop = threading.Event()
        self._threads = [
            threading.Thread(target=a.run, args=(self._stop, tick), daemon=True) for a in self.agents
        ]
        for t in self._threads:
            t.start()

    def stop(self) -> None:
        """Stop the agents and close their outboxes."""
        self._stop.set()
        for t in self._threads:
            t.join(timeout=5)
        for a in self.agents:
            a.close()


def local_robots(scenario: Any, bus: Any, *, key: str | None = None, rules: Any = None) -> LocalRobots:
    """One :class:`~tasking.net.robot.RobotAgent` per robot of ``scenario`` on the in-process ``bus``."""
    from tasking.net.robot import RobotAgent, SimRobotSource
    from tasking.net.transport import InProcessTransport

    agents = []
    for r in scenario.world.robots:
        src = SimRobotSource(
            scenario.world, r.id, faults=scenario.faults, config=scenario.config, seed=scenario.seed
        )
        agents.append(
            RobotAgent(
                InProcessTransport(bus),
                src,
                mission=scenario.name,
                robot=r.id,
                rules=rules,
                key=key,
                sign_of_life_period=scenario.config.sign_of_life_period,
            )
        )
    return LocalRobots(agents)
