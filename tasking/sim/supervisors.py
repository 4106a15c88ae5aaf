"""Supervisors that feed commands into a simulated mission.

Two kinds, both behind the small :class:`Supervisor` protocol the mission
runner (:func:`tasking.sim.run_sim`) polls:

- :class:`ScriptedSupervisor`: commands at given times, or triggered by
  events (type, optional parameter match, optional delay).  Text fields of a
  triggered command may name the triggering event's fields as ``{task}``,
  ``{robot}``, ``{explored}``..., filled in when it fires.
- :class:`SupervisionAgent`: rules on events (5.4, 7.4.4) that look at the
  mission the way a human at the console would — including what the camera
  shows, i.e. a victim's true position — and answer with commands.  Rules
  shipped: :class:`CorrectVictimPositions` (Figure 7.5: drag a misplaced
  victim to where the camera shows it) and :class:`ExploreUnseenRooms` (send
  the robot to rooms it is about to leave unexplored, 7.4.1).

Commands are ordinary :mod:`tasking.commands` objects: mission edits
(AddTask, ModifyTask, DeleteTask) change the simulated world, the others go
to the command log the allocator sees.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from tasking.arena import Terrain
from tasking.commands import AddTask, Command, CommandError, ModifyTask, command_from_dict, command_to_dict
from tasking.events.event import Event
from tasking.instance import Task
from tasking.sim.world import SimError

if TYPE_CHECKING:
    from tasking.sim.simulator import Simulator

__all__ = [
    "CorrectVictimPositions",
    "ExploreUnseenRooms",
    "ScriptItem",
    "ScriptedSupervisor",
    "SupervisionAgent",
    "Supervisor",
    "SupervisorRule",
    "script_from_json",
]


@runtime_checkable
class Supervisor(Protocol):
    """Something that issues commands while a mission runs."""

    def next_time(self) -> float:
        """The next time it wants to be asked even without events (``inf`` if none)."""
        ...

    def observe(self, time: float, events: Sequence[Event], sim: Simulator) -> list[Command]:
        """The commands it issues now, having seen ``events`` (emitted since the last call)."""
        ...


def _event_fields(ev: Event) -> dict[str, Any]:
    out: dict[str, Any] = {"type": ev.type, "robot": ev.robot, "time": ev.time}
    out.update({k: v for k, v in ev.params.items()})
    return out


def _fill(value: Any, fields: Mapping[str, Any]) -> Any:
    if isinstance(value, str):
        try:
            return value.format_map(fields)
        except (KeyError, IndexError, ValueError):
            raise CommandError("command", f"template {value!r} names a field the event lacks") from None
    if isinstance(value, list):
        return [_fill(v, fields) for v in value]
    if isinstance(value, dict):
        return {k: _fill(v, fields) for k, v in value.items()}
    return value


@dataclass(frozen=True)
class ScriptItem:
    """One scripted command.

    Parameters
    ----------
    command : Command
        What to issue (its text fields may be ``{field}`` templates when ``on`` is set).
    at : float, optional
        Mission time to issue it at.
    on : str, optional
        Event type that triggers it (exactly one of ``at`` and ``on``).
    match : mapping, optional
        Event fields (``robot``, or parameters such as ``task_type``) that must be equal.
    delay : float
        Seconds between the trigger and the command (the supervisor's reaction time).
    repeat : bool
        Fire on every matching event (default: only the first).
    """

    command: Command
    at: float | None = None
    on: str | None = None
    match: Mapping[str, Any] = field(default_factory=dict)
    delay: float = 0.0
    repeat: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.command, Command):
            raise SimError("command", f"must be a Command, got {type(self.command).__name__}")
        if (self.at is None) == (self.on is None):
            raise SimError("script", "give exactly one of 'at' and 'on'")
        if self.at is not None and (
            isinstance(self.at, bool) or not isinstance(self.at, int | float) or not self.at >= 0
        ):
            raise SimError("at", f"must be a time >= 0, got {self.at!r}")
        if self.on is not None and (not isinstance(self.on, str) or not self.on):
            raise SimError("on", f"must be an event type, got {self.on!r}")
        if isinstance(self.delay, bool) or not isinstance(self.delay, int | float) or not self.delay >= 0:
            raise SimError("delay", f"must be a number >= 0, got {self.delay!r}")
        object.__setattr__(self, "match", dict(self.match))


class ScriptedSupervisor:
    """Commands at given times or triggered by events.

    Parameters
    ----------
    items : sequence of ScriptItem
        The script, in the order commands are issued when several are due together.
    """

    def __init__(self, items: Sequence[ScriptItem]) -> None:
        self.items = tuple(items)
        for k, it in enumerate(self.items):
            if not isinstance(it, ScriptItem):
                raise SimError(f"script[{k}]", f"must be a ScriptItem, got {type(it).__name__}")
        self._fired: set[int] = set()
        self._pending: list[tuple[float, int, Command]] = []  # (due, order, command)
        self._order = 0

    def next_time(self) -> float:
        """The next scripted or delayed command time."""
        times = [it.at for k, it in enumerate(self.items) if it.at is not None and k not in self._fired]
        times += [due for due, _, _ in self._pending]
        return float(min((t for t in times if t is not None), default=math.inf))

    def observe(self, time: float, events: Sequence[Event], sim: Simulator) -> list[Command]:
        """Fire the items that are due or triggered."""
        for ev in events:
            fields = _event_fields(ev)
            for k, it in enumerate(self.items):
                if it.on != ev.type or (k in self._fired and not it.repeat):
                    continue
                if any(fields.get(key) != want for key, want in it.match.items()):
                    continue
                self._fired.add(k)
                cmd = command_from_dict(_fill(command_to_dict(it.command), fields), f"script[{k}]")
                self._pending.append((ev.time + it.delay, self._order, cmd))
                self._order += 1
        for k, it in enumerate(self.items):
            if it.at is not None and k not in self._fired and it.at <= time + 1e-9:
                self._fired.add(k)
                self._pending.append((it.at, self._order, it.command))
                self._order += 1
        self._pending.sort(key=lambda p: (p[0], p[1]))
        due = [c for t, _, c in self._pending if t <= time + 1e-9]
        self._pending = [p for p in self._pending if p[0] > time + 1e-9]
        return due


def script_from_json(data: Any) -> ScriptedSupervisor:
    """A :class:`ScriptedSupervisor` from a JSON list of script entries.

    Each entry is ``{"at" | "on", "match", "delay", "repeat", "command"}``.

    Raises
    ------
    SimError or CommandError
        Naming the entry (``script[2].command``) and the field.
    """
    if not isinstance(data, list):
        raise SimError("script", "must be a list of entries")
    items = []
    for k, raw in enumerate(data):
        where = f"script[{k}]"
        if not isinstance(raw, dict):
            raise SimError(where, "must be an object")
        unknown = set(raw) - {"at", "on", "match", "delay", "repeat", "command"}
        if unknown:
            raise SimError(where, f"unknown field(s) {', '.join(sorted(unknown))}")
        if "command" not in raw:
            raise SimError(f"{where}.command", "is required")
        cmd = command_from_dict(raw["command"], f"{where}.command")
        try:
            items.append(
                ScriptItem(
                    cmd,
                    at=raw.get("at"),
                    on=raw.get("on"),
                    match=raw.get("match", {}),
                    delay=raw.get("delay", 0.0),
                    repeat=bool(raw.get("repeat", False)),
                )
            )
        except SimError as exc:
            raise SimError(f"{where}.{exc.field}", exc.problem) from None
    return ScriptedSupervisor(items)


@runtime_checkable
class SupervisorRule(Protocol):
    """One rule of a :class:`SupervisionAgent`."""

    def next_time(self) -> float:
        """When the rule wants to look again without events (``inf`` if only on events)."""
        ...

    def __call__(self, time: float, events: Sequence[Event], sim: Simulator) -> list[Command]:
        """Commands in answer to ``events`` at ``time``."""
        ...


class SupervisionAgent:
    """An automated supervisor: rules on events, answered with commands (5.4, 7.4.4).

    Parameters
    ----------
    rules : sequence of SupervisorRule
        Asked in order; their commands are issued in that order.
    """

    def __init__(self, rules: Sequence[SupervisorRule]) -> None:
        self.rules = tuple(rules)

    def next_time(self) -> float:
        """The earliest time a rule wants to look."""
        return float(min((r.next_time() for r in self.rules), default=math.inf))

    def observe(self, time: float, events: Sequence[Event], sim: Simulator) -> list[Command]:
        """Every rule's commands."""
        out: list[Command] = []
        for rule in self.rules:
            out.extend(rule(time, events, sim))
        return out


class CorrectVictimPositions:
    """Drag a misplaced victim task to the victim's true position (Figure 7.5).

    On ``victim.found``, when the modelled position is more than
    ``tolerance`` metres from where the camera shows the victim, the
    supervisor issues ``ModifyTask(location=...)`` after ``delay`` seconds.

    Parameters
    ----------
    tolerance : float
        Errors up to this many metres are left alone (> 0).
    delay : float
        Reaction time (s), >= 0.
    """

    def __init__(self, tolerance: float = 0.5, delay: float = 5.0) -> None:
        if not tolerance > 0:
            raise SimError("tolerance", f"must be > 0, got {tolerance!r}")
        if not delay >= 0:
            raise SimError("delay", f"must be >= 0, got {delay!r}")
        self.tolerance = float(tolerance)
        self.delay = float(delay)
        self._pending: list[tuple[float, str]] = []

    def next_time(self) -> float:
        """When the next correction is due."""
        return min((t for t, _ in self._pending), default=math.inf)

    def __call__(self, time: float, events: Sequence[Event], sim: Simulator) -> list[Command]:
        """Schedule corrections for misplaced victims; issue the due ones."""
        for ev in events:
            if ev.type == "victim.found":
                vid = str(ev.params["task"])
                truth, loc = sim.victim_truth[vid], ev.location
                if loc is not None and math.dist(truth, loc[:2]) > self.tolerance:
                    self._pending.append((ev.time + self.delay, vid))
        due = [vid for t, vid in self._pending if t <= time + 1e-9]
        self._pending = [p for p in self._pending if p[0] > time + 1e-9]
        return [
            ModifyTask(task=vid, set={"location": list(sim.victim_truth[vid])})
            for vid in due
            if vid in sim.tasks and vid not in sim.done
        ]


class ExploreUnseenRooms:
    """Send the robots to rooms they are about to leave unexplored (7.4.1).

    Every ``period`` seconds, for each named room of the arena whose seen
    fraction is below ``threshold`` and that holds no open task, the
    supervisor adds an ``explore`` task at the room's unseen free cell nearest
    to the room's centre (revenue ``revenue``).  At most ``max_tasks`` tasks
    are added over the mission.

    Parameters
    ----------
    period : float
        Seconds between looks (> 0); the first look is at ``period``.
    threshold : float
        Seen fraction (0..1) below which a room counts as unexplored.
    revenue, service_time : float
        Of the added tasks.
    max_tasks : int
        Most tasks this rule adds.
    """

    def __init__(
        self,
        period: float = 30.0,
        threshold: float = 0.5,
        *,
        revenue: float = 50.0,
        service_time: float = 2.0,
        max_tasks: int = 10,
    ) -> None:
        if not period > 0:
            raise SimError("period", f"must be > 0, got {period!r}")
        if not 0 <= threshold <= 1:
            raise SimError("threshold", f"must be in [0, 1], got {threshold!r}")
        self.period = float(period)
        self.threshold = float(threshold)
        self.revenue = float(revenue)
        self.service_time = float(service_time)
        self.max_tasks = int(max_tasks)
        self._next = self.period
        self._added = 0

    def next_time(self) -> float:
        """The next look."""
        return self._next if self._added < self.max_tasks else math.inf

    def __call__(self, time: float, events: Sequence[Event], sim: Simulator) -> list[Command]:
        """Add explore tasks in unexplored rooms when a look is due."""
        if time + 1e-9 < self._next or self._added >= self.max_tasks:
            return []
        while self._next <= time + 1e-9:
            self._next += self.period
        out: list[Command] = []
        centres = sim.arena.centres()
        seen = sim.seen_cells()
        free = sim.arena.grid.ravel() != int(Terrain.WALL)
        open_xy = np.array(
            [t.location[:2] for t in sim.tasks.values() if t.id not in sim.done and t.location is not None],
            dtype=np.float64,
        ).reshape(-1, 2)
        for name, (x0, y0, x1, y1) in sim.arena.rooms:
            inside = (
                (centres[:, 0] >= x0) & (centres[:, 0] <= x1) & (centres[:, 1] >= y0) & (centres[:, 1] <= y1)
            ) & free
            if not inside.any() or seen[inside].mean() >= self.threshold:
                continue
            if (
                open_xy.size
                and (
                    (open_xy[:, 0] >= x0)
                    & (open_xy[:, 0] <= x1)
                    & (open_xy[:, 1] >= y0)
                    & (open_xy[:, 1] <= y1)
                ).any()
            ):
                continue
            cand = np.flatnonzero(inside & ~seen)
            if cand.size == 0:
                continue
            mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
            cell = int(cand[np.argmin(np.linalg.norm(centres[cand] - mid, axis=1))])
            self._added += 1
            tid = f"sup-{name}-{self._added}"
            xy = (float(centres[cell, 0]), float(centres[cell, 1]))
            task = Task(tid, "explore", revenue=self.revenue, location=xy, service_time=self.service_time)
            out.append(AddTask(task=task))
            if self._added >= self.max_tasks:
                break
        return out
