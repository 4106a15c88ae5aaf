"""A steppable supervised mission: :func:`run_sim`'s semantics, driven from outside.

:class:`LiveMission` runs the same mission loop as :func:`tasking.sim.run_sim`
(one ``decide`` pass of :mod:`tasking.sim.runner`, so driving it to the end
without interaction gives the same :class:`SimResult`), but a step at a
time, so a console, a benchmark or a robot bridge can take part:

- :meth:`LiveMission.advance` moves mission time to ``until`` (a pacing
  driver calls it with ``speed x`` wall time; re-planning is instantaneous
  in mission time, so a time-extended solve pauses the mission);
- :meth:`LiveMission.submit` takes supervisor commands at run time
  (validated at once against the mission: a bad command raises
  :class:`~tasking.commands.CommandError` naming the field and changes
  nothing); accepted ones apply at the next pass and trigger a re-plan as
  scripted commands do; each gets an outcome (:class:`CommandOutcome`);
- :meth:`LiveMission.ingest` takes events from outside the simulator (a robot
  over the network, a benchmark) through the same path as the simulated
  ones: tags, the RULES operators, the :class:`~tasking.events.PolicyManager`,
  the :class:`~tasking.sim.mission_log.MissionLog` with ``sent`` flags, and the
  listeners (the console's stream);
- a :class:`~tasking.queries.QueryManager` on the mission clock: an object
  recognition query (AV) on every ``victim.found`` (``false_positive``
  deletes the victim task), incumbent queries while planning time-extended
  (:class:`~tasking.queries.IncumbentSupervisor`; ``stop`` executes that
  incumbent), and policy conflicts in ``ask`` mode;
- :meth:`LiveMission.snapshot`: the whole situation as strict JSON (robots
  with the health the supervisor knows from events, tasks with their state and
  estimated completion, the plan, commands, victims, open queries); snapshots
  are recorded into the log every ``snapshot_every`` mission seconds so a
  finished mission can be replayed read-only.

Thread-safety: every public method may be called from any thread; mission
state is guarded by one lock.  Queries are answered through
:meth:`answer_query` without that lock (the driver thread may be inside a
solve, waiting for exactly that answer).
"""

from __future__ import annotations

import contextlib
import math
import threading
import time as _time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, cast

from tasking.allocation.allocators import Allocator
from tasking.commands import (
    Command,
    CommandError,
    DeleteTask,
    command_from_dict,
    command_to_dict,
)
from tasking.commands.recency import Directives
from tasking.events.config import Rules
from tasking.events.engine import Engine
from tasking.events.errors import EventError
from tasking.events.event import Criticality, Event
from tasking.events.policies import PolicyManager, PolicySet
from tasking.events.tags import TagRegistry
from tasking.instance import Instance, Task
from tasking.plan import evaluate
from tasking.planning.base import PlannerLike
from tasking.planning.milp import PlanCallback
from tasking.queries.conflicts import QueryConflictResolver
from tasking.queries.errors import QueryClosedError, QueryError
from tasking.queries.examples import object_recognition
from tasking.queries.incumbent import IncumbentSupervisor
from tasking.queries.log import Decision
from tasking.queries.manager import QueryManager
from tasking.queries.modes import ModePolicy
from tasking.sim.faults import Fault
from tasking.sim.live_commands import (
    EDIT_KINDS,
    CommandOutcome,
    all_done,
    check_commands,
    replaced_by,
)
from tasking.sim.live_json import arena_json, decision_json, event_json, query_json, strict, strict_object
from tasking.sim.mission_log import MissionLog
from tasking.sim.mission_replay import MissionReplay, events_from_log
from tasking.sim.runner import SimResult, _Mission, prepare_mission
from tasking.sim.simulator import Simulator
from tasking.sim.supervisors import Supervisor
from tasking.sim.world import SimConfig, SimError, World

__all__ = ["CommandOutcome", "LiveMission", "Listener", "MissionClock", "MissionReplay"]

_EPS = 1e-9

Listener = Callable[[str, Any], None]
"""Receives ``(kind, data)``: ``event``, ``query``, ``query_closed``, ``command``, ``policies``
or ``changed`` (the state changed; ``data`` is ``None``)."""


class MissionClock:
    """The mission's simulated time as a query-manager clock (``now()`` in mission seconds)."""

    real_time = False

    def __init__(self, now: Callable[[], float]) -> None:
        self._now = now

    def now(self) -> float:
        """Current mission time."""
        return self._now()


class _DeferredResolve:
    """Stands in for the PolicyManager in QueryConflictResolver: late answers are applied by the driver."""

    def __init__(self, mission: LiveMission) -> None:
        self._mission = mission

    def resolve(self, event_type: str, answer: str) -> None:
        self._mission._queue_policy_answer(event_type, answer)


class _SolveHook:
    """The planner callback of one re-plan: incumbent queries (optional) and an abort flag.

    ``poll`` is what the backend's interrupt hook calls (HiGHS ignores a stop
    asked inside its improving-solution callback); ``chosen`` is the
    incumbent the supervisor stopped on, which the planner returns.
    """

    def __init__(self, supervisor: IncumbentSupervisor | None, abort: threading.Event) -> None:
        self.supervisor = supervisor
        self.abort = abort

    def __call__(self, inc: Any) -> bool:
        if self.supervisor is not None and self.supervisor(inc):
            return True
        return self.abort.is_set()

    def poll(self) -> bool:
        return (self.supervisor is not None and self.supervisor.poll()) or self.abort.is_set()

    @property
    def chosen(self) -> Any:
        return self.supervisor.chosen if self.supervisor is not None else None

    def close(self) -> None:
        if self.supervisor is not None:
            self.supervisor.close()


class LiveMission:
    """A supervised mission on the simulator, stepped from outside (see the module docstring).

    Parameters
    ----------
    world, allocator, planner, horizon, faults, config, seed, commands, supervisors, sync, lost_after, clock
        As for :func:`tasking.sim.run_sim`.
    until : float
        Mission time limit (default none).
    name : str
        Mission name (the console's title, the policy set's mission).
    rules : Rules, optional
        Operators (complex events) and manual tags.
    policies : PolicySet, optional
        The initial policies (default: communicative, no tag policy).
    log_path : str or Path, optional
        SQLite file of the mission log; a temporary one if omitted.
    t_veto : float
        Seconds (mission time) before an AV query takes its suggestion.
    query_policy : ModePolicy, optional
        Query modes (default: each query's own proposal, else SD).
    victim_queries, incumbent_queries : bool
        Raise object-recognition queries on ``victim.found``, and incumbent
        queries while planning time-extended.
    snapshot_every : float
        Mission seconds between recorded replay snapshots (> 0).
    query_seed : int
        Seed of the query manager's generator (AR mode).
    fleet : Simulator, optional
        Robots elsewhere (:class:`tasking.net.fleet.RemoteFleet`) instead of the simulator built
        from ``world``: the robots run the RULES operators and the policies themselves, so every
        event received counts as sent; the supervisor runs the fleet's ``supervisor_operators``
        (its sign-of-life watchdog) and the policies' ``robots`` map shows the version each robot
        acknowledged (``fleet.policy_versions()``).

    Raises
    ------
    SimError
        On invalid arguments (the parameter is named).
    """

    def __init__(
        self,
        world: World,
        *,
        allocator: str | Allocator | None = None,
        planner: PlannerLike | None = None,
        horizon: int | None = None,
        faults: Iterable[Fault] = (),
        config: SimConfig | None = None,
        seed: int = 0,
        commands: Sequence[Command] = (),
        supervisors: Sequence[Supervisor] = (),
        until: float = math.inf,
        sync: bool = False,
        lost_after: float | None = None,
        clock: Callable[[], float] = _time.perf_counter,
        name: str = "mission",
        rules: Rules | None = None,
        policies: PolicySet | None = None,
        log_path: str | Path | None = None,
        t_veto: float = 10.0,
        query_policy: ModePolicy | None = None,
        victim_queries: bool = True,
        incumbent_queries: bool = True,
        snapshot_every: float = 1.0,
        query_seed: int = 0,
        fleet: Simulator | None = None,
    ) -> None:
        if not isinstance(name, str) or not name.strip():
            raise SimError("name", f"must be a non-empty string, got {name!r}")
        if isinstance(t_veto, bool) or not isinstance(t_veto, int | float) or not 0 <= t_veto < math.inf:
            raise SimError("t_veto", f"must be a finite number >= 0, got {t_veto!r}")
        if (
            isinstance(snapshot_every, bool)
            or not isinstance(snapshot_every, int | float)
            or not snapshot_every > 0
        ):
            raise SimError("snapshot_every", f"must be a number > 0, got {snapshot_every!r}")
        if rules is not None and not isinstance(rules, Rules):
            raise SimError("rules", f"must be a Rules, got {type(rules).__name__}")
        if policies is not None and not isinstance(policies, PolicySet):
            raise SimError("policies", f"must be a PolicySet, got {type(policies).__name__}")
        self.name = name
        self.t_veto = float(t_veto)
        self.victim_queries = bool(victim_queries)
        self.snapshot_every = float(snapshot_every)
        self._lock = threading.RLock()
        self._inbox_lock = threading.Lock()
        self._listeners: list[Listener] = []
        self._ms: _Mission | None = None
        self.queries = QueryManager(
            query_policy if query_policy is not None else ModePolicy(),
            clock=MissionClock(self._mission_time),
            t_veto=self.t_veto,
            rng=query_seed,
        )
        self._incumbent_queries = bool(incumbent_queries)
        self._abort = threading.Event()  # set by close(): a running solve stops at its next poll
        ms, method, limit = prepare_mission(
            world,
            allocator=allocator,
            planner=planner,
            horizon=horizon,
            faults=faults,
            config=config,
            seed=seed,
            commands=commands,
            supervisors=supervisors,
            until=until,
            sync=sync,
            lost_after=lost_after,
            clock=clock,
            plan_callback=self._incumbent_supervisor if planner is not None else None,
            fleet=fleet,
        )
        self._ms = ms
        self.sim = ms.sim
        self.method = method
        self.seed = seed
        self.until = limit
        self.world = world
        # events: tags, operators, policies
        self.rules = rules if rules is not None else Rules.of(())
        self.tags = TagRegistry(self.rules.tags)
        pset = policies if policies is not None else PolicySet(mission=name)
        self._resolver = QueryConflictResolver(self.queries)
        self._resolver.attach(cast(PolicyManager, _DeferredResolve(self)))
        self.policies = PolicyManager.from_set(pset, self.tags, resolver=self._resolver)
        self.policies_version = 1
        self._robot_side = fleet is not None  # the robots filtered their events already
        operators = self.rules.operators if fleet is None else getattr(fleet, "supervisor_operators", ())
        self._engine = Engine(operators, start=0.0, sink=self._sink)
        self._batch: list[tuple[Event, bool]] = []
        self.log = MissionLog(log_path)
        try:
            self.log.put_meta("arena", arena_json(world.arena, name))
            self.log.put_meta("mission", {"name": name, "method": method, "seed": seed})
        except BaseException:
            self.log.close()
            raise
        # run-time state
        self.finished: str | None = None
        self.error: str | None = None  # why a step failed (status "error")
        self.stopped = False
        self.paused = False
        self.speed = 1.0
        self.version = 0
        self._target: float | None = None
        self._seen_sim = 0
        self._inbox_commands: list[tuple[int, Command]] = []
        self._inbox_events: list[Event] = []
        self._inbox_policy: list[tuple[str, str]] = []
        self._inbox_log: list[Event] = []  # acknowledgements: logged, not seen by the runner
        self._outcomes: dict[int, CommandOutcome] = {}
        self._commands: dict[int, Command] = {}
        self._next_command = 1
        self._victim_queries: dict[int, str] = {}
        self._victims: dict[str, dict[str, Any]] = {}
        self._done_by: dict[str, str] = {}
        self._battery: dict[str, float] = {}
        self._sensor_ok: dict[str, bool] = dict.fromkeys(ms.sim.robot_ids, True)
        self._since: dict[str, tuple[str, float]] = {}
        self._paths: dict[str, list[list[float]]] = {
            r.id: [[0.0, r.position[0], r.position[1]]] for r in ms.sim.state().robots
        }
        self._plan_seen = 0
        self._task_defs: dict[str, Task] = {t.id: t for t in world.tasks}  # deleted ones stay listed
        self._estimates: dict[str, float] = {}
        self._directives: Directives | None = None
        self._directive_robots: tuple[str, ...] = ()
        self._last_snapshot_time = -math.inf
        self._closed = False
        self.queries.subscribe(self._on_ack)
        self.queries.subscribe_presented(self._on_presented)

    # ------------------------------------------------------------------ construction helpers

    def _mission_time(self) -> float:
        ms = self._ms
        return ms.sim.time if ms is not None else 0.0

    def _incumbent_supervisor(self, inst: Instance) -> PlanCallback | None:
        sup = IncumbentSupervisor(self.queries, inst, t_veto=self.t_veto) if self._incumbent_queries else None
        return _SolveHook(sup, self._abort)

    @property
    def time(self) -> float:
        """Current mission time."""
        return self.sim.time

    @property
    def mission(self) -> _Mission:
        """The runner's mission state (private to the package)."""
        assert self._ms is not None
        return self._ms

    # ------------------------------------------------------------------ listeners

    def subscribe(self, listener: Listener) -> Callable[[], None]:
        """Call ``listener(kind, data)`` on every change; returns an unsubscribe function.

        Listeners are called from the thread that made the change (the
        driver, a request thread, the solver) and must return quickly.
        """
        with self._inbox_lock:
            self._listeners.append(listener)

        def unsubscribe() -> None:
            with self._inbox_lock:
                if listener in self._listeners:
                    self._listeners.remove(listener)

        return unsubscribe

    def _notify(self, kind: str, data: Any) -> None:
        with self._inbox_lock:
            listeners = list(self._listeners)
        for fn in listeners:
            try:
                fn(kind, data)
            except Exception:  # a broken listener must not stop the mission  # noqa: S112
                continue

    # ------------------------------------------------------------------ events

    def _sink(self, ev: Event) -> None:
        """Engine output: tagged, decided by the policies, queued for the log."""
        send, tags, _key = self.policies.decide(ev)
        send = send or self._robot_side
        tagged = ev if tags == ev.tags else ev.with_tags(tags)
        self._batch.append((tagged, send))
        self._observe(tagged)

    def _observe(self, ev: Event) -> None:
        """What the supervisor learns from an event (health, victims) and the queries it raises."""
        rid = ev.robot
        if ev.type == "battery.level" and "level" in ev.params:
            level = ev.params["level"]
            if isinstance(level, int | float):
                self._battery[rid] = float(level)
        elif ev.type == "battery.empty":
            self._battery[rid] = 0.0
        elif ev.type in ("sensor.failure", "sensor.failed"):
            self._sensor_ok[rid] = False
        elif ev.type in ("sensor.restored", "sensor.ok"):
            self._sensor_ok[rid] = True
        elif ev.type == "task.started" and "task" in ev.params:
            self._since[rid] = (str(ev.params["task"]), ev.time)
        elif ev.type == "victim.found" and "task" in ev.params:
            vid = str(ev.params["task"])
            loc = None if ev.location is None else [float(v) for v in ev.location[:2]]
            self._victims[vid] = {"task": vid, "location": loc, "state": "found", "found_at": ev.time}
            if self.victim_queries:
                score = ev.params.get("certainty", ev.params.get("score", 0.8))
                q = object_recognition(
                    vid,
                    rid,
                    score=float(score) if isinstance(score, int | float) else 0.8,
                    location=tuple(loc) if loc is not None else None,
                )
                handle = self.queries.ask(q)
                self._victim_queries[handle.id] = vid
        elif ev.type == "victim.missed" and "task" in ev.params:
            v = self._victims.get(str(ev.params["task"]))
            if v is not None:
                v["state"] = "missed"
        elif ev.type == "task.done" and "task" in ev.params:
            self._done_by[str(ev.params["task"])] = rid
            v = self._victims.get(str(ev.params["task"]))
            if v is not None and ev.params.get("supplied") is True:
                v["state"] = "supplied"

    def _flush_events(self) -> None:
        """Log the queued events and push the sent ones to the listeners."""
        batch, self._batch = self._batch, []
        if not batch:
            return
        ids = self.log.append(batch)
        for eid, (ev, sent) in zip(ids, batch, strict=True):
            if sent:
                self._notify("event", event_json(eid, ev, sent))

    def ingest(self, events: Iterable[Event]) -> int:
        """Take events from outside the simulator; they are processed at the next step.

        They go through the same path as simulated events (tags, operators,
        policies, log, stream, and the runner's watch for the mission's own
        robots: a ``robot.stuck`` re-plans).  Events of other robots are
        shown and logged only.  An event dated after the mission time waits
        until the mission reaches its time (the mission stops there to take
        it in).  An event older than the mission clock when it is processed is
        stamped with the clock (``params.reported_time`` keeps its own time).

        Returns
        -------
        int
            How many were queued.

        Raises
        ------
        EventError
            ``events[k]``: not an Event, or older than the mission clock
            (nothing is queued then).
        """
        evs = list(events)
        now = self.sim.time
        for k, ev in enumerate(evs):
            if not isinstance(ev, Event):
                raise EventError(f"events[{k}]", f"must be an Event, got {type(ev).__name__}")
            if ev.time < now - _EPS:
                raise EventError(f"events[{k}].time", f"{ev.time:g} is before the mission time {now:g}")
        if any(evs[k + 1].time < evs[k].time for k in range(len(evs) - 1)):
            raise EventError("events", "must be in time order")
        with self._inbox_lock:
            self._inbox_events.extend(evs)
        return len(evs)

    # ------------------------------------------------------------------ commands

    def parse_commands(self, data: Any) -> list[Command]:
        """Commands from their JSON (one object or a list), validated against the mission.

        Raises
        ------
        CommandError
            The field, e.g. ``commands[0].robots: no robot 'x'``.
        """
        items = [data] if isinstance(data, Mapping) else data
        if not isinstance(items, list):
            raise CommandError("commands", "must be a command object or a list of commands")
        if not items:
            raise CommandError("commands", "is empty")
        cmds = []
        for k, item in enumerate(items):
            if isinstance(item, Mapping) and "stamp" in item:
                raise CommandError(f"commands[{k}].stamp", "is set by the mission, leave it out")
            cmds.append(command_from_dict(item, f"commands[{k}]"))
        with self._lock:
            check_commands(self.sim, cmds)
        return cmds

    def submit(self, commands: Any) -> list[CommandOutcome]:
        """Submit commands (Command objects, or their JSON); all or nothing.

        Returns
        -------
        list of CommandOutcome
            ``pending`` each; they apply at the next step.

        Raises
        ------
        CommandError
            A command is malformed or names something that does not exist
            (nothing is submitted then).
        SimError
            ``mission`` if the mission is over.
        """
        if isinstance(commands, Command):
            commands = [commands]
        if isinstance(commands, list | tuple) and commands and all(isinstance(c, Command) for c in commands):
            cmds = list(commands)
            with self._lock:
                check_commands(self.sim, cmds)
        else:
            cmds = self.parse_commands(commands)
        with self._lock:
            if self.finished is not None or self.stopped or self.error is not None:
                raise SimError("mission", f"is over ({self.status}); no more commands")
            out = []
            with self._inbox_lock:  # ids are also given by query answers (false positives)
                for c in cmds:
                    cid = self._next_command
                    self._next_command += 1
                    o = CommandOutcome(cid, float(self.sim.time), c.label, command_to_dict(c), "pending")
                    self._outcomes[cid] = o
                    self._commands[cid] = c
                    out.append(o)
                    self._inbox_commands.append((cid, c))
            self.version += 1
        for o in out:
            self._notify("command", o.to_dict())
        self._notify("changed", None)
        return out

    def _apply_inbox(self) -> bool:
        """Issue queued commands, events and policy answers (under the lock); whether any."""
        with self._inbox_lock:
            cmds, self._inbox_commands = self._inbox_commands, []
            # events dated after the mission time wait for it: pushed now, they would put the
            # event clock ahead of the simulator's own events of the coming step
            now = self.sim.time + _EPS
            evs = [ev for ev in self._inbox_events if ev.time <= now]
            self._inbox_events = [ev for ev in self._inbox_events if ev.time > now]
            answers, self._inbox_policy = self._inbox_policy, []
            acks, self._inbox_log = self._inbox_log, []
        ms = self.mission
        for ack in acks:
            self._engine.push(replace(ack, time=max(ack.time, self._engine.clock)))
        for event_type, answer in answers:
            try:
                self.policies.resolve(event_type, answer)
                self.policies_version += 1
                self._notify("policies", self.policies_json())
            except EventError:
                continue
        changed: list[CommandOutcome] = []
        self._task_defs.update(self.sim.tasks)
        for cid, c in cmds:
            stamp = len(ms.issued) + len(ms.rejected)
            c = replace(c, stamp=stamp)
            self._commands[cid] = c
            before = len(ms.rejected)
            accepted = ms._issue(c)
            o = self._outcomes[cid]
            if not accepted:
                reason = ms.rejected[before] if len(ms.rejected) > before else "rejected"
                o = replace(o, label=c.label, status="rejected", reason=reason)
            elif isinstance(c, EDIT_KINDS):
                o = replace(o, label=c.label, status="applied")
                ms.pending_triggers.add("command")
            else:
                o = replace(o, label=c.label)
                ms.pending_triggers.add("command")
            self._outcomes[cid] = o
            changed.append(o)
        if evs:
            late = []
            for ev in evs:
                # an event older than the clock when processed (the mission moved on since it was
                # queued) is stamped with the clock; its own time stays in params.reported_time
                if ev.time < self._engine.clock:
                    ev = replace(ev, time=self._engine.clock, params={**ev.params, "reported_time": ev.time})
                late.append(ev)
            robots = set(self.sim.robot_ids)
            ms.external.extend(ev for ev in late if ev.robot in robots)  # others: shown and logged only
            for ev in late:
                self._engine.push(ev)
        for o in changed:
            self._notify("command", o.to_dict())
        return bool(cmds or evs)

    def _update_outcomes(self) -> None:
        """After a re-plan: in force, refused, replaced or lapsed for each allocation command."""
        ms = self.mission
        if ms.last_plan is None or not ms.steps:
            return
        inst, keep, _routes = ms.last_plan
        step = ms.steps[-1]
        done = {*self.sim.done, *self.sim.deleted, *(t for t, _ in keep.values())}
        log = ms._log_for(inst)
        in_log = {c.label for c in log.commands}
        try:
            full = log.resolve(inst, done)
        except CommandError:
            full = None
        self._directives = full
        self._directive_robots = tuple(r.id for r in inst.robots)
        lapsed = {} if full is None else {s.split(":", 1)[0]: s for s in full.lapsed}
        changed = []
        for cid, c in self._commands.items():
            o = self._outcomes[cid]
            if o.status in ("applied", "rejected") or isinstance(c, EDIT_KINDS) or c.stamp is None:
                continue
            if c.label not in {x.label for x in ms.log.commands}:
                continue  # not issued yet
            status, reason = "in_force", None
            refused = [s for s in step.refused if s == c.label or s.startswith(c.label + ":")]
            if refused:
                text = refused[0][len(c.label) :].lstrip(": ")
                status, reason = "refused", text or "conflicts with older hard commands"
            elif c.label not in in_log:
                status, reason = "lapsed", "about no open task"
            elif c.label in lapsed:
                text = lapsed[c.label][len(c.label) :].lstrip(": ")
                if text.startswith("overridden by a newer"):
                    status, reason = "replaced", text  # the recency rule, as command_log words it
                else:
                    status, reason = "lapsed", text
            elif all_done(c, done):
                status, reason = "lapsed", "its tasks are done"
            elif full is not None:
                newer = replaced_by(c, log, inst, done, full)
                if newer is not None:
                    status, reason = "replaced", f"replaced by {newer}"
            if (status, reason) != (o.status, o.reason):
                o = replace(o, status=status, reason=reason, label=c.label)
                self._outcomes[cid] = o
                changed.append(o)
        for o in changed:
            self._notify("command", o.to_dict())

    def outcomes(self) -> list[CommandOutcome]:
        """Every submitted command's outcome, by id."""
        with self._lock:
            return [self._outcomes[k] for k in sorted(self._outcomes)]

    # ------------------------------------------------------------------ queries

    def _on_presented(self, pending: Any) -> None:
        self._notify("query", query_json(pending))
        self._notify("changed", None)

    def _on_ack(self, ack: Event) -> None:
        """An answer (or withdrawal): logged as an event; a false positive deletes its victim task."""
        qid = ack.params.get("query_id")
        answer = ack.params.get("answer")
        with self._inbox_lock:
            self._inbox_log.append(ack)
        if isinstance(qid, int):
            decision = {
                "answer": answer,
                "by": ack.params.get("answered_by"),
                "vetoed": ack.params.get("vetoed"),
                "withdrawn": ack.type != "query.answered",
            }
            self._notify("query_closed", strict({"id": qid, "decision": decision}))
            vid = self._victim_queries.get(qid)
            if vid is not None and answer == "false_positive":
                self._queue_false_positive(vid)
        self._notify("changed", None)

    def _queue_false_positive(self, vid: str) -> None:
        c = DeleteTask(task=vid)
        with self._inbox_lock:
            cid = self._next_command
            self._next_command += 1
            o = CommandOutcome(
                cid, float(self.sim.time), c.label, command_to_dict(c), "pending", "false positive"
            )
            self._outcomes[cid] = o
            self._commands[cid] = c
            self._inbox_commands.append((cid, c))
        v = self._victims.get(vid)
        if v is not None:
            v["state"] = "false_positive"

    def _queue_policy_answer(self, event_type: str, answer: str) -> None:
        with self._inbox_lock:
            self._inbox_policy.append((event_type, answer))

    def answer_query(self, query_id: int, body: Mapping[str, Any]) -> Decision | None:
        """Answer, confirm or veto an open query.

        ``body`` is ``{"answer": v}``, ``{"confirm": true}`` or ``{"veto": v or None}``.

        Raises
        ------
        QueryError
            Unknown id (``id``), a bad body or option.
        QueryClosedError
            The query is closed (answered, timed out, withdrawn).
        """
        if not isinstance(body, Mapping) or len(body) != 1:
            raise QueryError("body", 'must be one of {"answer": v}, {"confirm": true}, {"veto": v or null}')
        (key, value), *_ = body.items()
        self.queries.poll()
        if key == "answer":
            d: Decision | None = self.queries.answer(query_id, value)
        elif key == "confirm":
            if value is not True:
                raise QueryError("confirm", "must be true")
            d = self.queries.confirm(query_id)
        elif key == "veto":
            d = self.queries.veto(query_id, value)
        else:
            raise QueryError(f"body.{key}", "unknown field; use answer, confirm or veto")
        self.version += 1  # no mission lock: the driver may be inside the solve this answer stops
        self._notify("changed", None)
        return d

    def query_closed(self, query_id: int) -> bool:
        """Whether ``query_id`` exists and is closed (``QueryError`` if unknown)."""
        return self.queries.handle(query_id).done()

    def queries_json(self) -> dict[str, Any]:
        """The ``GET /api/queries`` body."""
        log = self.queries.log
        promotions: dict[str, str | None] = {}
        for qt in log.query_types():
            try:
                p = log.promotion(qt)
            except (QueryError, ValueError):
                promotions[qt] = None
                continue
            promotions[qt] = f"{p.current.value} -> {p.suggested.value}" if p.changes else None
        return strict_object(
            {
                "open": [query_json(p) for p in self.queries.pending()],
                "decisions": [decision_json(d) for d in log.decisions()],
                "veto_rates": log.veto_rates(),
                "promotions": promotions,
            }
        )

    # ------------------------------------------------------------------ policies

    def policies_json(self) -> dict[str, Any]:
        """The ``GET /api/policies`` body."""
        with self._lock:
            seen = set(self._event_types())
            table = []
            for et in sorted(seen):
                ep = self.policies.evaluate(et)
                table.append(
                    {
                        "event_type": et,
                        "policy": ep.resolved.value,
                        "conflict": ep.conflict,
                        "marked": ep.marked,
                    }
                )
            return strict_object(
                {
                    "version": self.policies_version,
                    "default": self.policies.default.value,
                    "mode": self.policies.mode.value,
                    "policies": [{"tag": p.tag, "policy": p.policy.value} for p in self.policies.policies],
                    "table": table,
                    "robots": self._robot_policy_versions(),
                }
            )

    def _robot_policy_versions(self) -> dict[str, int | None]:
        versions = getattr(self.sim, "policy_versions", None)
        if callable(versions):
            return dict(versions())
        return dict.fromkeys(self.sim.robot_ids, self.policies_version)

    def _event_types(self) -> list[str]:
        return sorted({ev.type for ev in self.sim.events} | {"victim.found", "task.done", "signOfLife"})

    def set_policies(self, body: Mapping[str, Any]) -> dict[str, Any]:
        """Change the policies from ``{"default"?, "mode"?, "policies"?: [...]}``; the new body.

        Raises
        ------
        EventError
            The field (nothing changes then).
        """
        if not isinstance(body, Mapping):
            raise EventError("policies", "must be a JSON object")
        extra = sorted(set(body) - {"default", "mode", "policies"})
        if extra:
            raise EventError(f"policies.{extra[0]}", "unknown field")
        with self._lock:
            current = self.policies.to_set(self.name).to_dict()
            if "default" in body:
                d = body["default"]
                current["default"] = (
                    {"S+": "communicative", "S-": "silent"}.get(d, d) if isinstance(d, str) else d
                )
            if "mode" in body:
                current["conflict_mode"] = body["mode"]
            if "policies" in body:
                current["policies"] = body["policies"]
            pset = PolicySet.from_dict(current, "policies")  # raises before anything changes
            self.policies.load(pset)
            self.policies_version += 1
            self.version += 1
            out = self.policies_json()
        self._notify("policies", out)
        self._notify("changed", None)
        return out

    # ------------------------------------------------------------------ stepping

    def advance(self, until: float) -> float:
        """Run the mission to mission time ``until`` (or its end); the mission time reached.

        Queued commands and events are taken in first; a re-plan happens at
        the current time, without mission time passing.

        Raises
        ------
        SimError
            ``until`` if it is not a number; ``mission`` if the mission is closed.
        Exception
            Whatever a step raised (a planner error, say): the mission then
            stops with status ``error``, the message in :attr:`error` and in a
            ``mission.error`` event (criticality error), and the exception is
            re-raised.
        """
        if isinstance(until, bool) or not isinstance(until, int | float) or math.isnan(until):
            raise SimError("until", f"must be a number, got {until!r}")
        with self._lock:
            if self._closed:
                raise SimError("mission", "is closed")
            if self.finished is not None or self.stopped or self.error is not None:
                self.queries.poll()
                return self.sim.time
            try:
                self._run_to(min(float(until), self.until))
            except Exception as exc:
                self._fail(exc)
                raise
            reached = self.sim.time
        self._notify("changed", None)
        return reached

    def _run_to(self, until: float) -> None:
        """The body of :meth:`advance` (under the lock)."""
        ms = self.mission
        if self._apply_inbox():
            self._target = None  # decide again now: a command or an event came in
        self._pull_events()
        guard = 0
        while True:
            guard += 1
            if guard > 100_000:
                raise SimError("max_steps", "the mission made no progress in 100000 passes")
            if self._target is None:
                status, target = ms.decide(self.until)
                self._pull_events()
                if len(ms.steps) > self._plan_seen:
                    self._after_plan()
                if status is not None:
                    self.finished = "time limit" if status == "until" else status
                    break
                self._maybe_snapshot()
                if target is None:
                    continue
                self._target = target
            t = self._target
            held = self._next_held()
            if held < t and held <= until + _EPS:  # an ingested event's time comes first
                self.sim.run_until(held)
                self._pull_events()
                if self._apply_inbox():
                    self._target = None
                    self._pull_events()
                continue
            if t <= until + _EPS:
                self.sim.run_until(t)
                self._target = None
                self._pull_events()
                self.queries.poll()
                if self._apply_inbox():
                    self._pull_events()
                continue
            if until > self.sim.time:
                self.sim.run_until(until)
                self._pull_events()
            break
        self._engine.advance(self.sim.time)
        self._flush_events()
        self.queries.poll()
        self._sample_paths()
        self.version += 1
        if self.finished:
            self.record_snapshot()
            self._record_logs()
        else:
            self._maybe_snapshot()

    def _next_held(self) -> float:
        """The earliest time of an ingested event still waiting for the mission time (inf: none)."""
        with self._inbox_lock:
            return min((ev.time for ev in self._inbox_events), default=math.inf)

    def _fail(self, exc: Exception) -> None:
        """A step raised: stop with status ``error``, say why in an event and in the state."""
        self.error = f"{type(exc).__name__}: {exc}" if not isinstance(exc, ValueError) else str(exc)
        self.version += 1
        with contextlib.suppress(Exception):  # the event path itself may be what failed
            self._batch.clear()
            ev = Event(
                "mission.error",
                max(self.sim.time, self._engine.clock),
                "team",
                criticality=Criticality.ERROR,
                text="the mission stopped: {message}",
                params={"message": self.error},
            )
            self._engine.push(ev)
            self._flush_events()
        with contextlib.suppress(Exception):
            self.record_snapshot()
            self._record_logs()

    def _pull_events(self) -> None:
        """New simulator events into the event pipeline (in time order)."""
        new = self.sim.events[self._seen_sim :]
        self._seen_sim = len(self.sim.events)
        self._task_defs.update(self.sim.tasks)
        for ev in new:
            self._engine.push(ev)
        self._flush_events()  # pushed as soon as logged, also before a long re-plan

    def _after_plan(self) -> None:
        ms = self.mission
        self._plan_seen = len(ms.steps)
        if ms.last_plan is not None:
            inst, keep, routes = ms.last_plan
            now = ms.steps[-1].time
            est: dict[str, float] = {}
            for tid, left in keep.values():
                est[tid] = now + left
            try:
                ev = evaluate(inst, {r: t for r, t in routes.items() if r in {x.id for x in inst.robots}})
                for tid, c in ev.completion_times.items():
                    if math.isfinite(c):
                        est[tid] = now + c
            except (ValueError, KeyError, IndexError):
                pass
            self._estimates = est
        self._update_outcomes()

    def _sample_paths(self) -> None:
        now = self.sim.time
        for r in self.sim.state().robots:
            cur = r.route[0] if r.route and r.phase != "idle" else None
            since = self._since.get(r.id)
            if cur is not None and (since is None or since[0] != cur):
                self._since[r.id] = (cur, now)  # no task.started seen (yet): from when it is known
            path = self._paths[r.id]
            last = path[-1]
            if math.hypot(r.position[0] - last[1], r.position[1] - last[2]) > 0.05:
                path.append([now, r.position[0], r.position[1]])

    def run(self, until: float = math.inf) -> SimResult:
        """Advance to ``until`` (default: the end) and return the result so far."""
        self.advance(until)
        return self.result()

    def stop(self) -> None:
        """End the mission now (status ``stopped``); a snapshot is recorded."""
        with self._lock:
            if self.finished is None and not self.stopped:
                self.stopped = True
                self.version += 1
                if not self._closed:
                    self._engine.advance(self.sim.time)
                    self._flush_events()
                    self.record_snapshot()
                    self._record_logs()
        self._notify("changed", None)

    def close(self) -> None:
        """Stop (a running solve is interrupted), record the last snapshot and close the log (idempotent)."""
        if self._closed:
            return
        self._abort.set()
        self.stop()
        with self._lock:
            for p in self.queries.pending():
                try:
                    self.queries.withdraw(p.id)
                except QueryClosedError:
                    continue
            self._closed = True
            self.log.close()

    @property
    def status(self) -> str:
        """``running``, ``paused``, ``complete``, ``stalled``, ``time limit``, ``error`` or ``stopped``."""
        if self.finished is not None:
            return self.finished
        if self.error is not None:
            return "error"
        if self.stopped:
            return "stopped"
        return "paused" if self.paused else "running"

    def result(self) -> SimResult:
        """The :class:`SimResult` so far (``finished`` is ``time limit`` while the mission runs)."""
        with self._lock:
            fin = self.finished if self.finished is not None else "time limit"
            return self.mission.result(self.method, self.seed, fin)

    # ------------------------------------------------------------------ the situation

    def arena_json(self) -> dict[str, Any]:
        """The ``GET /api/arena`` body."""
        return arena_json(self.world.arena, self.name)

    def _maybe_snapshot(self) -> None:
        if self.sim.time - self._last_snapshot_time >= self.snapshot_every - _EPS:
            self._sample_paths()
            self.record_snapshot()

    def record_snapshot(self) -> None:
        """Record the current state into the log (for replay)."""
        with self._lock:
            snap = self.snapshot()
            self.log.add_snapshot(self.sim.time, self.version, snap)
            self._last_snapshot_time = self.sim.time

    def _record_logs(self) -> None:
        """The query log and the policies, for a replay."""
        self.log.put_meta("queries", self.queries_json())
        self.log.put_meta("policies", self.policies_json())

    def snapshot(self) -> dict[str, Any]:
        """The situation as the contract's state JSON (strict JSON)."""
        with self._lock:
            return strict_object(self._snapshot())

    def _snapshot(self) -> dict[str, Any]:
        ms = self.mission
        sim = self.sim
        st = sim.state()
        now = st.time
        unavailable = ms._unavailable()
        interrupted: set[str] = set()
        if self._directives is not None:
            interrupted = {
                rid
                for rid, flag in zip(self._directive_robots, self._directives.interrupted, strict=False)
                if flag
            }
        routes_now = {r.id: r.route for r in st.robots}
        active = {r.route[0]: r.id for r in st.robots if r.route and r.phase != "idle"}
        planned = {t: r.id for r in st.robots for t in r.route}
        robots = []
        for r in st.robots:
            cur = r.route[0] if r.route else None
            since = self._since.get(r.id)
            t_since = since[1] if since is not None and since[0] == cur else None
            est = self._estimates.get(cur) if cur is not None else None
            robots.append(
                {
                    "id": r.id,
                    "type": r.type,
                    "position": list(r.position),
                    "phase": r.phase,
                    "route": list(r.route),
                    "current_task": cur,
                    "task_since": t_since,
                    "task_estimate": (est - t_since) if est is not None and t_since is not None else None,
                    "task_eta": est,
                    "interrupted": r.id in interrupted,
                    "health": {
                        "sensor_ok": self._sensor_ok.get(r.id, True),
                        "stuck": r.id in ms.stuck_until,
                        "lost": r.id in ms.lost,
                        "battery": self._battery.get(r.id),
                    },
                    "available": r.id not in unavailable,
                    "last_sign_of_life": ms.last_life.get(r.id),
                    "path": [*self._paths[r.id], [now, r.position[0], r.position[1]]],
                }
            )
        tasks = []
        self._task_defs.update(sim.tasks)
        for tid, t in self._task_defs.items():
            deleted = tid in sim.deleted
            done = tid in sim.done
            completion = sim.done.get(tid) if done else self._estimates.get(tid) if tid in planned else None
            finite = math.isfinite(t.t_max)
            if deleted:
                state = "deleted"
            elif done:
                state = "late" if finite and sim.done[tid] > t.t_max + _EPS else "done"
            elif finite and now > t.t_max + _EPS:
                state = "late"
            elif tid in active:
                state = "active"
            elif tid in planned:
                state = "planned"
            else:
                state = "open"
            at_risk = (
                finite and not done and not deleted and (completion is None or completion > t.t_max + _EPS)
            )
            tasks.append(
                {
                    "id": tid,
                    "type": t.type,
                    "state": state,
                    "location": None if t.location is None else list(t.location[:2]),
                    "robot": planned.get(tid) if not done else self._done_by.get(tid),
                    "completion": completion,
                    "t_min": t.t_min,
                    "t_max": t.t_max if finite else None,
                    "hard_deadline": bool(getattr(t, "hard_deadline", False)),
                    "revenue": getattr(t, "revenue", None),
                    "at_risk": at_risk,
                }
            )
        last = ms.steps[-1] if ms.steps else None
        plan = {
            "time": last.time if last is not None else None,
            "routes": {r: list(v) for r, v in routes_now.items()},
            "completion_times": dict(self._estimates),
        }
        replans = [
            {
                "time": s.time,
                "trigger": s.trigger,
                "status": s.status,
                "objective": s.objective,
                "calc_seconds": s.calc_seconds,
                "refused": list(s.refused),
                "violations": list(s.violations),
            }
            for s in ms.steps
        ]
        return {
            "version": self.version,
            "mission": {
                "name": self.name,
                "time": now,
                "speed": self.speed,
                "status": self.status,
                "error": self.error,
                "method": self.method,
                "read_only": False,
                "tasks_done": len(sim.done),
                "tasks_total": len(sim.done) + len(st.remaining),
                "replans": replans,
                "invalid_plans": sum(1 for s in ms.steps if s.violations),
            },
            "robots": robots,
            "tasks": tasks,
            "plan": plan,
            "commands": [self._outcomes[k].to_dict() for k in sorted(self._outcomes)],
            "victims": [dict(v) for v in self._victims.values()],
            "queries": [query_json(p) for p in self.queries.pending()],
            "policies_version": self.policies_version,
        }

    def events_json(
        self,
        *,
        since: float | None = None,
        until: float | None = None,
        tag: str | None = None,
        robot: str | None = None,
        criticality: str | None = None,
        sent: bool | None = None,
        limit: int | None = None,
    ) -> dict[str, Any]:
        """The ``GET /api/events`` body from the log."""
        return events_from_log(
            self.log,
            since=since,
            until=until,
            tag=tag,
            robot=robot,
            criticality=criticality,
            sent=sent,
            limit=limit,
        )
