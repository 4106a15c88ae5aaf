"""Simulation scenarios: one JSON file with the world, faults, settings, planner and supervisor.

Format (paths are relative to the scenario file; every field but ``arena``,
``robots`` and ``tasks`` is optional)::

    {
      "name": "robocup2009",
      "description": "free text",
      "arena": "../arenas/robocup2009.txt",
      "robot_types": {"scout": {"speeds": {"flat": 2.0, ...}, "flies": false, "landing": {...}}},
      "robots": [{"id": "uav", "type": "uav", "start": "C", "sensor_radius": 1.5,
                  "battery_life": 3600, "idle_drain": 0.1}],
      "tasks": "../robocup2009.json"            (the tasks of an instance file)
           or  [{"id": "1", "type": "explore", "location": [20.5, 10.5], ...}],
      "victims": [{"task": "3"}, {"location": [12.0, 4.5]}],
      "faults": [{"kind": "stuck", "robot": "wheeled", "time": 30, "duration": 20},
                 {"kind": "sensor", "robot": "uav", "time": 50},
                 {"kind": "lost", "robot": "tracked", "time": 80}],
      "config": {"revisit_interval": 60, "victim_position_error": 1.0, ...},
      "planner": {"allocator": "greedy"}
             or  {"horizon": 2, "backend": "highs", "formulation": "exact",
                  "time_limit": 30, "sync": true},
      "commands": [...] or "../commands/file.json"   (in force from the start),
      "script": [{"at": 20, "command": {...}},
                 {"on": "victim.found", "delay": 5, "command": {...}}],
      "agent": [{"rule": "correct_victim_positions", "tolerance": 0.5, "delay": 5},
                {"rule": "explore_unseen_rooms", "period": 30, "threshold": 0.5}],
      "until": 600,
      "seed": 0
    }

Robot types ``wheeled``, ``tracked`` and ``uav`` are built in
(:data:`tasking.arena.SPEED_TABLE`); ``robot_types`` adds or overrides.
Every error names the file and the field (``robots[1].start``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tasking.arena import TRACKED, UAV, WHEELED, Arena, RobotType, load_arena
from tasking.commands import Command, CommandError, commands_from_json
from tasking.instance import InstanceError, Task
from tasking.io import load_instance, task_from_dict
from tasking.jsonfile import read_json
from tasking.ranges import check_number
from tasking.sim.faults import Fault, RobotLost, RobotStuck, SensorFailure
from tasking.sim.supervisors import (
    CorrectVictimPositions,
    ExploreUnseenRooms,
    ScriptedSupervisor,
    SupervisionAgent,
    Supervisor,
    SupervisorRule,
    script_from_json,
)
from tasking.sim.world import HiddenVictim, SimConfig, SimError, SimRobot, World

__all__ = ["AGENT_RULES", "PlannerSpec", "Scenario", "load_scenario", "scenario_from_dict"]

_KEYS = {
    "name",
    "description",
    "arena",
    "robot_types",
    "robots",
    "tasks",
    "victims",
    "faults",
    "config",
    "planner",
    "commands",
    "script",
    "agent",
    "until",
    "seed",
}
_BUILTIN_TYPES = {t.name: t for t in (WHEELED, TRACKED, UAV)}
AGENT_RULES: dict[str, type] = {
    "correct_victim_positions": CorrectVictimPositions,
    "explore_unseen_rooms": ExploreUnseenRooms,
}
"""Rules a scenario's ``agent`` list may name, with their keyword parameters."""


@dataclass(frozen=True)
class PlannerSpec:
    """How a scenario wants to be planned by default (the CLI may override it).

    Attributes
    ----------
    allocator : str or None
        Instantaneous method; ``None`` when the time-extended planner is used.
    horizon : int or None
        Rolling horizon p of the time-extended planner.
    backend, formulation : str or None
        Planner backend and formulation (formulation None = the backend's natural one).
    time_limit : float
        Per re-plan solver limit (s).
    sync : bool
        Re-plan only when every robot has finished its plan (7.4.2).
    """

    allocator: str | None = "greedy"
    horizon: int | None = None
    backend: str = "highs"
    formulation: str | None = None
    time_limit: float = 30.0
    sync: bool = False


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario (see the module docstring for the file format)."""

    name: str
    world: World
    description: str = ""
    faults: tuple[Fault, ...] = ()
    config: SimConfig = field(default_factory=SimConfig)
    planner: PlannerSpec = field(default_factory=PlannerSpec)
    commands: tuple[Command, ...] = ()
    script: ScriptedSupervisor | None = None
    agent: tuple[tuple[str, Mapping[str, Any]], ...] = ()
    until: float = math.inf
    seed: int = 0

    def supervisors(self) -> list[Supervisor]:
        """Fresh supervisors for one run (scripts and agents keep per-run state)."""
        out: list[Supervisor] = []
        if self.script is not None:
            out.append(ScriptedSupervisor(self.script.items))
        if self.agent:
            out.append(SupervisionAgent([_make_rule(name, dict(args)) for name, args in self.agent]))
        return out


def _make_rule(name: str, args: dict[str, Any]) -> SupervisorRule:
    rule: SupervisorRule = AGENT_RULES[name](**args)
    return rule


def _obj(data: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(data, dict):
        raise SimError(where, "must be an object")
    return data


def _list(data: Any, where: str) -> list[Any]:
    if not isinstance(data, list):
        raise SimError(where, "must be a list")
    return data


def _robot_type(name: str, raw: Any) -> RobotType:
    d = _obj(raw, f"robot_types.{name}")
    unknown = set(d) - {"speeds", "flies", "landing"}
    if unknown:
        raise SimError(f"robot_types.{name}", f"unknown field(s) {', '.join(sorted(unknown))}")
    if "speeds" not in d:
        raise SimError(f"robot_types.{name}.speeds", "is required")
    landing = d.get("landing")
    if isinstance(landing, dict):
        landing = {k: (math.inf if v is None or v == "inf" else v) for k, v in landing.items()}
    return RobotType(name, d["speeds"], flies=d.get("flies", False), landing=landing)


def _fault(raw: Any, where: str) -> Fault:
    d = _obj(raw, where)
    kind = d.get("kind")
    makers: dict[str, tuple[type, set[str]]] = {
        "sensor": (SensorFailure, {"time", "robot"}),
        "stuck": (RobotStuck, {"time", "robot", "duration"}),
        "lost": (RobotLost, {"time", "robot"}),
    }
    if not isinstance(kind, str) or kind not in makers:
        raise SimError(f"{where}.kind", f"must be one of {', '.join(makers)}, got {kind!r}")
    cls, keys = makers[str(kind)]
    args = {k: v for k, v in d.items() if k != "kind"}
    if set(args) != keys:
        missing, extra = keys - set(args), set(args) - keys
        what = f"missing {', '.join(sorted(missing))}" if missing else f"unknown {', '.join(sorted(extra))}"
        raise SimError(where, f"{kind} fault: {what}")
    try:
        fault: Fault = cls(**args)
    except (SimError, InstanceError) as exc:
        raise SimError(f"{where}.{exc.field}", exc.problem) from None
    return fault


def _planner(raw: Any) -> PlannerSpec:
    d = _obj(raw, "planner")
    unknown = set(d) - {"allocator", "horizon", "backend", "formulation", "time_limit", "sync"}
    if unknown:
        raise SimError("planner", f"unknown field(s) {', '.join(sorted(unknown))}")
    if "allocator" in d and "horizon" in d:
        raise SimError("planner", "give an allocator or a horizon, not both")
    if "horizon" in d:
        p = d["horizon"]
        if isinstance(p, bool) or not isinstance(p, int) or p < 1:
            raise SimError("planner.horizon", f"must be an integer >= 1, got {p!r}")
        tl = d.get("time_limit", 30.0)
        if isinstance(tl, bool) or not isinstance(tl, int | float) or not tl > 0:
            raise SimError("planner.time_limit", f"must be a number > 0, got {tl!r}")
        return PlannerSpec(
            allocator=None,
            horizon=p,
            backend=str(d.get("backend", "highs")),
            formulation=d.get("formulation"),
            time_limit=float(tl),
            sync=bool(d.get("sync", False)),
        )
    if "sync" in d:
        raise SimError("planner.sync", "applies to a horizon (MILP) planner only")
    return PlannerSpec(allocator=str(d.get("allocator", "greedy")))


def _rule(raw: Any, where: str) -> tuple[str, Mapping[str, Any]]:
    d = dict(_obj(raw, where))
    name = d.pop("rule", None)
    if not isinstance(name, str) or name not in AGENT_RULES:
        raise SimError(f"{where}.rule", f"must be one of {', '.join(AGENT_RULES)}, got {name!r}")
    try:
        _make_rule(str(name), d)  # validates the parameters; runs get fresh rules
    except TypeError as exc:
        raise SimError(where, f"{name}: {exc}") from None
    except SimError as exc:
        raise SimError(f"{where}.{exc.field}", exc.problem) from None
    return str(name), d


def scenario_from_dict(data: Any, base: Path | None = None) -> Scenario:
    """Build a :class:`Scenario` from parsed JSON; relative paths resolve against ``base``."""
    d = _obj(data, "scenario")
    unknown = set(d) - _KEYS
    if unknown:
        raise SimError("scenario", f"unknown field(s) {', '.join(sorted(unknown))}")
    root = base if base is not None else Path(".")
    for key in ("arena", "robots", "tasks"):
        if key not in d:
            raise SimError(key, "is required")
    arena_ref = d["arena"]
    if not isinstance(arena_ref, str):
        raise SimError("arena", "must be the path of an arena file")
    arena: Arena = load_arena(root / arena_ref)
    types = dict(_BUILTIN_TYPES)
    for name, raw in _obj(d.get("robot_types", {}), "robot_types").items():
        types[name] = _robot_type(name, raw)
    robots = []
    for k, raw in enumerate(_list(d["robots"], "robots")):
        r = dict(_obj(raw, f"robots[{k}]"))
        unknown = set(r) - {"id", "type", "start", "sensor_radius", "battery_life", "idle_drain"}
        if unknown:
            raise SimError(f"robots[{k}]", f"unknown field(s) {', '.join(sorted(unknown))}")
        for req in ("id", "type", "start"):
            if req not in r:
                raise SimError(f"robots[{k}].{req}", "is required")
        if not isinstance(r["type"], str) or r["type"] not in types:
            known = ", ".join(types)
            raise SimError(f"robots[{k}].type", f"unknown robot type {r['type']!r}; known: {known}")
        start = r["start"]
        if not isinstance(start, str):
            if not isinstance(start, list) or len(start) != 2:
                problem = f"must be a start label or a point [x, y], got {start!r:.30}"
                raise SimError(f"robots[{k}].start", problem)
            start = tuple(start)
        extra = {key: r[key] for key in ("sensor_radius", "battery_life", "idle_drain") if key in r}
        try:
            robots.append(SimRobot(r["id"], types[r["type"]], start, **extra))
        except (SimError, InstanceError) as exc:
            raise SimError(f"robots[{k}].{exc.field}", exc.problem) from None
    tasks_ref = d["tasks"]
    tasks: list[Task]
    if isinstance(tasks_ref, str):
        tasks = list(load_instance(root / tasks_ref).tasks)
    else:
        tasks = [task_from_dict(t, f"tasks[{k}]") for k, t in enumerate(_list(tasks_ref, "tasks"))]
    victims = []
    for k, raw in enumerate(_list(d.get("victims", []), "victims")):
        v = _obj(raw, f"victims[{k}]")
        unknown = set(v) - {"task", "location"}
        if unknown:
            raise SimError(f"victims[{k}]", f"unknown field(s) {', '.join(sorted(unknown))}")
        loc = v.get("location")
        if loc is not None and (not isinstance(loc, list) or len(loc) != 2):
            raise SimError(f"victims[{k}].location", f"must be a point [x, y], got {loc!r:.40}")
        try:
            victims.append(HiddenVictim(v.get("task"), None if loc is None else (loc[0], loc[1])))
        except SimError as exc:
            raise SimError(f"victims[{k}]", exc.problem) from None
    world = World(arena, robots, tasks, victims)
    faults = tuple(_fault(f, f"faults[{k}]") for k, f in enumerate(_list(d.get("faults", []), "faults")))
    cfg_raw = dict(_obj(d.get("config", {}), "config"))
    for key, value in cfg_raw.items():  # the documented ranges (README): a period of 1e-300 never ends
        if isinstance(value, int | float) and not isinstance(value, bool):
            periodic = key in ("revisit_interval", "sign_of_life_period", "battery_period")
            kind = "period" if periodic else "time"
            check_number(value, kind, f"config.{key}", SimError)
    try:
        config = SimConfig(**cfg_raw)
    except TypeError as exc:
        raise SimError("config", str(exc).replace("SimConfig.__init__() ", "")) from None
    planner = _planner(d["planner"]) if "planner" in d else PlannerSpec()
    commands_ref = d.get("commands", [])
    raw_cmds = read_json(root / commands_ref, SimError) if isinstance(commands_ref, str) else commands_ref
    commands = tuple(commands_from_json(raw_cmds))
    script = script_from_json(d["script"]) if "script" in d else None
    agent = tuple(_rule(r, f"agent[{k}]") for k, r in enumerate(_list(d.get("agent", []), "agent")))
    until = d.get("until", math.inf)
    if until is None:
        until = math.inf
    if isinstance(until, bool) or not isinstance(until, int | float) or not until > 0:
        raise SimError("until", f"must be a time > 0, got {until!r}")
    seed = d.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SimError("seed", f"must be an integer >= 0, got {seed!r}")
    name = d.get("name", "scenario")
    return Scenario(
        name=str(name),
        world=world,
        description=str(d.get("description", "")),
        faults=faults,
        config=config,
        planner=planner,
        commands=commands,
        script=script,
        agent=agent,
        until=float(until),
        seed=seed,
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario file.

    Raises
    ------
    SimError
        Naming the file and the offending field.
    """
    p = Path(path)
    data = read_json(p, SimError)
    try:
        return scenario_from_dict(data, p.parent)
    except (InstanceError, CommandError) as exc:  # every loader error names its field
        raise SimError(f"{p}: {exc.field}", exc.problem) from None
