"""Supervisor commands (thesis 5.2.1) as immutable objects, and their JSON form.

The nine application-independent commands:

1-3. :class:`AddTask`, :class:`DeleteTask`, :class:`ModifyTask` (mission
     edits, with supervisor authority: :class:`UnlockTask` releases fields);
4.   :class:`Assign` a task to a robot or to any robot, optionally within the
     first N slots or by a deadline;
5.   :class:`Forbid` (release robots from tasks or task types);
6.   :class:`Interrupt` a robot's autonomy and :class:`Resume` it;
7.   :class:`Prefer` (factor < 1) or defer (factor > 1) tasks or task types;
8.   :class:`Group` tasks for joint execution by one robot;
9.   :class:`ExcludeSequence` of task pairs.

Assign, forbid, interrupt, group and exclude have a hard form (constraints)
and a soft form (cost factors); ``hard`` defaults to true.  Soft factors and
their defaults are the ``factor`` fields below.  Every command carries an
order ``stamp`` (its position in the log when not given) used for recency.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from tasking.errors import InputError
from tasking.instance import InstanceError, Task
from tasking.jsonfile import read_json

__all__ = [
    "AddTask",
    "Assign",
    "Command",
    "CommandError",
    "DeleteTask",
    "ExcludeSequence",
    "Forbid",
    "Group",
    "Interrupt",
    "ModifyTask",
    "Prefer",
    "Resume",
    "UnlockTask",
    "command_from_dict",
    "command_to_dict",
    "commands_from_json",
    "load_commands",
]

SOFT_ASSIGN_FACTOR = 0.5
SOFT_FORBID_FACTOR = 10.0
SOFT_INTERRUPT_FACTOR = 10.0
SOFT_GROUP_FACTOR = 0.5
SOFT_EXCLUDE_FACTOR = 10.0


class CommandError(InputError):
    """A command is malformed or names something that does not exist.

    Attributes
    ----------
    field : str
        Where the problem is, e.g. ``"commands[2].task"``.
    """

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


def _ids(value: Any, name: str) -> tuple[str, ...] | None:
    if value is None:
        return None
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise CommandError(name, f"must be a list of ids, got {value!r}")
    for k, v in enumerate(value):
        if not isinstance(v, str) or not v:
            raise CommandError(f"{name}[{k}]", f"must be a non-empty string, got {v!r}")
    return tuple(value)


def _factor(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise CommandError(name, f"must be a number, got {value!r}")
    v = float(value)
    if not (v > 0 and math.isfinite(v)):
        raise CommandError(name, f"must be a finite number > 0, got {v!r}")
    from tasking.ranges import check_number

    check_number(v, "factor", name, CommandError)
    return v


@dataclass(frozen=True)
class Command:
    """Base of all commands.

    Attributes
    ----------
    stamp : int or None
        Order of issue; larger is newer.  ``None``: set by the log from the
        position of the command.
    """

    kind: ClassVar[str] = ""
    stamp: int | None = field(default=None, kw_only=True)

    def describe(self) -> str:
        """The command in the supervisor's words."""
        return self.kind

    @property
    def label(self) -> str:
        """Trace label carried by every row and cost change the command makes."""
        return f"#{self.stamp} {self.describe()}" if self.stamp is not None else self.describe()


@dataclass(frozen=True)
class AddTask(Command):
    """Add a task to the mission (command 1).

    Parameters
    ----------
    task : Task
        The new task.
    costs_from : mapping robot id -> sequence of m + 1 numbers, optional
        Cost of moving into the new task from each configuration (start,
        then after each existing task).  Default: from locations.
    costs_to : mapping robot id -> sequence of m numbers, optional
        Cost of moving from the new task to each existing task.
    """

    kind: ClassVar[str] = "add_task"
    task: Task = field(default_factory=lambda: Task("_"))
    costs_from: Mapping[str, Sequence[float | None]] | None = None
    costs_to: Mapping[str, Sequence[float | None]] | None = None

    def describe(self) -> str:
        return f"add task {self.task.id}"


@dataclass(frozen=True)
class DeleteTask(Command):
    """Delete a task (command 2)."""

    kind: ClassVar[str] = "delete_task"
    task: str = ""

    def describe(self) -> str:
        return f"delete task {self.task}"


MODIFIABLE = ("type", "revenue", "t_min", "t_max", "location", "service_time", "hard_deadline")


@dataclass(frozen=True)
class ModifyTask(Command):
    """Modify task fields (command 3); the fields become locked against robots."""

    kind: ClassVar[str] = "modify_task"
    task: str = ""
    set: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.set:
            raise CommandError("set", "names no field to modify")
        for k in self.set:
            if k not in MODIFIABLE:
                raise CommandError(f"set.{k}", f"is not a modifiable field ({', '.join(MODIFIABLE)})")

    def describe(self) -> str:
        fields = ", ".join(f"{k}={v}" for k, v in self.set.items())
        return f"modify task {self.task}: {fields}"


@dataclass(frozen=True)
class UnlockTask(Command):
    """Release supervisor-locked fields so robots may recompute them again."""

    kind: ClassVar[str] = "unlock_task"
    task: str = ""
    fields: tuple[str, ...] | None = None  # None: all fields

    def describe(self) -> str:
        return f"unlock task {self.task}" + (f" fields {', '.join(self.fields)}" if self.fields else "")


@dataclass(frozen=True)
class Assign(Command):
    """Assign a task to a robot or to any robot (command 4).

    Parameters
    ----------
    task : str
        The task.
    robot : str, optional
        The robot; ``None`` means any robot.
    within_first : int, optional
        The task must be among the robot's first N tasks (slots count from 1).
    deadline : float, optional
        The task must complete by this time (hard), or gets this ``t_max``
        (soft).
    hard : bool
        Hard: constraints (5.26)-(5.28).  Soft: the cost of every move into
        the task is multiplied by ``factor`` for the targeted robots and a
        deadline becomes a soft ``t_max``.
    factor : float
        Soft-form cost factor, default 0.5.
    """

    kind: ClassVar[str] = "assign"
    task: str = ""
    robot: str | None = None
    within_first: int | None = None
    deadline: float | None = None
    hard: bool = True
    factor: float = SOFT_ASSIGN_FACTOR

    def __post_init__(self) -> None:
        if self.within_first is not None and (
            isinstance(self.within_first, bool)
            or not isinstance(self.within_first, int)
            or self.within_first < 1
        ):
            raise CommandError("within_first", f"must be an integer >= 1, got {self.within_first!r}")
        if self.deadline is not None:
            d = self.deadline
            if isinstance(d, bool) or not isinstance(d, int | float) or not (0 <= d < math.inf):
                raise CommandError("deadline", f"must be a finite time >= 0, got {d!r}")
            from tasking.ranges import check_number

            check_number(d, "clock", "deadline", CommandError)
            object.__setattr__(self, "deadline", float(d))
        object.__setattr__(self, "factor", _factor(self.factor, "factor"))

    def describe(self) -> str:
        who = f"to {self.robot}" if self.robot else "to any robot"
        text = f"assign {self.task} {who}"
        if self.within_first:
            text += f" within its first {self.within_first}"
        if self.deadline is not None:
            text += f" by t={self.deadline:g}"
        return text + ("" if self.hard else " (soft)")


@dataclass(frozen=True)
class Forbid(Command):
    """Release robots from tasks or task types (command 5).

    ``robots`` ``None`` means all robots; ``tasks`` and ``task_types`` both
    ``None`` means all tasks, otherwise their union.
    """

    kind: ClassVar[str] = "forbid"
    robots: tuple[str, ...] | None = None
    tasks: tuple[str, ...] | None = None
    task_types: tuple[str, ...] | None = None
    hard: bool = True
    factor: float = SOFT_FORBID_FACTOR

    def __post_init__(self) -> None:
        object.__setattr__(self, "factor", _factor(self.factor, "factor"))

    def describe(self) -> str:
        who = ", ".join(self.robots) if self.robots else "every robot"
        what = _what(self.tasks, self.task_types)
        return f"forbid {who} from {what}" + ("" if self.hard else " (soft)")


def _what(tasks: tuple[str, ...] | None, types: tuple[str, ...] | None) -> str:
    parts = []
    if tasks:
        parts.append("tasks " + ", ".join(tasks))
    if types:
        parts.append("type " + ", ".join(types))
    return " and ".join(parts) or "all tasks"


@dataclass(frozen=True)
class Interrupt(Command):
    """Interrupt all autonomous actions of a robot (command 6)."""

    kind: ClassVar[str] = "interrupt"
    robot: str = ""
    hard: bool = True
    factor: float = SOFT_INTERRUPT_FACTOR

    def __post_init__(self) -> None:
        object.__setattr__(self, "factor", _factor(self.factor, "factor"))

    def describe(self) -> str:
        return f"interrupt {self.robot}" + ("" if self.hard else " (soft)")


@dataclass(frozen=True)
class Resume(Command):
    """Give a robot its autonomy back."""

    kind: ClassVar[str] = "resume"
    robot: str = ""

    def describe(self) -> str:
        return f"resume {self.robot}"


@dataclass(frozen=True)
class Prefer(Command):
    """Prefer (factor < 1) or defer (factor > 1) tasks or task types (command 7).

    The cost of every move into a targeted task is multiplied by ``factor``
    for the targeted robots (``None``: all).
    """

    kind: ClassVar[str] = "prefer"
    robots: tuple[str, ...] | None = None
    tasks: tuple[str, ...] | None = None
    task_types: tuple[str, ...] | None = None
    factor: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "factor", _factor(self.factor, "factor"))

    def describe(self) -> str:
        who = ", ".join(self.robots) if self.robots else "every robot"
        verb = "prefer" if self.factor < 1 else "defer"
        return f"{verb} {_what(self.tasks, self.task_types)} for {who} (x{self.factor:g})"


@dataclass(frozen=True)
class Group(Command):
    """Group tasks for joint execution by one robot (command 8).

    Hard: one robot has at least ``min_tasks`` (default all) of the tasks.
    Soft: moves between grouped tasks cost ``factor`` times as much.
    """

    kind: ClassVar[str] = "group"
    tasks: tuple[str, ...] = ()
    min_tasks: int | None = None
    hard: bool = True
    factor: float = SOFT_GROUP_FACTOR

    def __post_init__(self) -> None:
        if len(self.tasks) < 2:
            raise CommandError("tasks", "a group needs at least 2 tasks")
        if self.min_tasks is not None and (
            isinstance(self.min_tasks, bool) or not isinstance(self.min_tasks, int) or self.min_tasks < 1
        ):
            raise CommandError("min_tasks", f"must be an integer >= 1, got {self.min_tasks!r}")
        object.__setattr__(self, "factor", _factor(self.factor, "factor"))

    @property
    def k(self) -> int:
        """Number of grouped tasks one robot must take."""
        return len(self.tasks) if self.min_tasks is None else self.min_tasks

    def describe(self) -> str:
        return f"group {', '.join(self.tasks)} (one robot takes {self.k})" + ("" if self.hard else " (soft)")


@dataclass(frozen=True)
class ExcludeSequence(Command):
    """Exclude consecutive execution of task pairs (command 9)."""

    kind: ClassVar[str] = "exclude_sequence"
    pairs: tuple[tuple[str, str], ...] = ()
    robots: tuple[str, ...] | None = None
    hard: bool = True
    factor: float = SOFT_EXCLUDE_FACTOR

    def __post_init__(self) -> None:
        if not self.pairs:
            raise CommandError("pairs", "needs at least one pair")
        for k, pr in enumerate(self.pairs):
            if len(pr) != 2 or pr[0] == pr[1]:
                raise CommandError(f"pairs[{k}]", f"must be two different task ids, got {pr!r}")
        object.__setattr__(self, "factor", _factor(self.factor, "factor"))

    def describe(self) -> str:
        seqs = ", ".join(f"{a}->{b}" for a, b in self.pairs)
        return f"exclude {seqs}" + ("" if self.hard else " (soft)")


KINDS: dict[str, type[Command]] = {
    c.kind: c
    for c in (
        AddTask,
        DeleteTask,
        ModifyTask,
        UnlockTask,
        Assign,
        Forbid,
        Interrupt,
        Resume,
        Prefer,
        Group,
        ExcludeSequence,
    )
}

_FIELDS: dict[str, set[str]] = {
    "add_task": {"task", "costs_from", "costs_to"},
    "delete_task": {"task"},
    "modify_task": {"task", "set"},
    "unlock_task": {"task", "fields"},
    "assign": {"task", "robot", "within_first", "deadline", "hard", "factor"},
    "forbid": {"robots", "tasks", "task_types", "hard", "factor"},
    "interrupt": {"robot", "hard", "factor"},
    "resume": {"robot"},
    "prefer": {"robots", "tasks", "task_types", "factor"},
    "group": {"tasks", "min_tasks", "hard", "factor"},
    "exclude_sequence": {"pairs", "robots", "hard", "factor"},
}


def command_from_dict(data: Any, where: str = "command") -> Command:
    """Build a command from its JSON form (shapes: ``docs/formats/commands.md``)."""
    if not isinstance(data, Mapping):
        raise CommandError(where, f"must be an object, got {type(data).__name__}")
    kind = data.get("kind")
    from tasking.constraints.kinds import KINDS as CONSTRAINT_KINDS

    if not isinstance(kind, str):  # an object or list would not even hash
        known = ", ".join([*KINDS, *CONSTRAINT_KINDS])
        raise CommandError(f"{where}.kind", f"must be a kind name, got {kind!r:.60}; known: {known}")

    if kind in CONSTRAINT_KINDS:
        return _constraint_from_dict(CONSTRAINT_KINDS[kind], data, where)
    if kind not in KINDS:
        known = ", ".join([*KINDS, *CONSTRAINT_KINDS])
        raise CommandError(f"{where}.kind", f"unknown kind {kind!r}; known: {known}")
    extra = sorted(set(data) - _FIELDS[kind] - {"kind", "stamp"})
    if extra:
        raise CommandError(f"{where}.{extra[0]}", f"is not a field of {kind}")
    args = {k: v for k, v in data.items() if k != "kind"}
    try:
        for key in ("robots", "tasks", "task_types", "fields"):
            if key in args:
                args[key] = _ids(args[key], f"{where}.{key}")
        for key in ("task", "robot"):
            if (
                key in args
                and kind != "add_task"
                and args[key] is not None
                and not isinstance(args[key], str)
            ):
                raise CommandError(f"{where}.{key}", f"must be an id string, got {args[key]!r}")
        if "hard" in args and not isinstance(args["hard"], bool):
            raise CommandError(f"{where}.hard", "must be true or false")
        if kind == "add_task":
            from tasking.io import task_from_dict

            args["task"] = task_from_dict(args.get("task"), f"{where}.task")
        if kind == "exclude_sequence":
            pairs = args.get("pairs")
            if not isinstance(pairs, list):
                raise CommandError(f"{where}.pairs", "must be a list of [task, task] pairs")
            args["pairs"] = tuple(tuple(_ids(p, f"{where}.pairs[{k}]") or ()) for k, p in enumerate(pairs))
        if kind == "group" and "tasks" not in args:
            raise CommandError(f"{where}.tasks", "is required")
        if kind in ("delete_task", "modify_task", "unlock_task", "assign") and "task" not in args:
            raise CommandError(f"{where}.task", "is required")
        if kind in ("interrupt", "resume") and "robot" not in args:
            raise CommandError(f"{where}.robot", "is required")
        if kind == "modify_task" and not isinstance(args.get("set"), Mapping):
            raise CommandError(f"{where}.set", "must be an object of field: value")
        return KINDS[kind](**args)
    except CommandError as exc:
        if exc.field.startswith(where):
            raise
        raise CommandError(f"{where}.{exc.field}", exc.problem) from None
    except InstanceError as exc:
        raise CommandError(f"{where}.task", str(exc)) from None
    except TypeError as exc:
        raise CommandError(where, f"bad arguments for {kind}: {exc}") from None


def _constraint_from_dict(cls: type[Command], data: Mapping[str, Any], where: str) -> Command:
    """A constraint kind (:mod:`tasking.constraints.kinds`) from its JSON form."""
    from dataclasses import fields as dc_fields

    names = {f.name for f in dc_fields(cls)}
    extra = sorted(set(data) - names - {"kind"})
    if extra:
        raise CommandError(f"{where}.{extra[0]}", f"is not a field of {cls.kind}")
    args = {k: v for k, v in data.items() if k != "kind"}
    try:
        if "robots" in args:
            args["robots"] = _ids(args["robots"], f"{where}.robots")
        if "tasks" in args:
            args["tasks"] = _ids(args["tasks"], f"{where}.tasks")
        if "tasks" in names and "tasks" not in args:
            raise CommandError(f"{where}.tasks", "is required")
        for key in ("before", "after"):
            if key in names and key not in args:
                raise CommandError(f"{where}.{key}", "is required")
        if "hard" in args and not isinstance(args["hard"], bool):
            raise CommandError(f"{where}.hard", "must be true or false")
        if "stamp" in args and (isinstance(args["stamp"], bool) or not isinstance(args["stamp"], int)):
            raise CommandError(f"{where}.stamp", f"must be an integer, got {args['stamp']!r}")
        return cls(**args)
    except CommandError as exc:
        if exc.field.startswith(where):
            raise
        raise CommandError(f"{where}.{exc.field}", exc.problem) from None
    except TypeError as exc:
        raise CommandError(where, f"bad arguments for {cls.kind}: {exc}") from None


def commands_from_json(data: Any) -> list[Command]:
    """Parse a JSON list of commands."""
    if not isinstance(data, list):
        raise CommandError("commands", "must be a JSON list of commands")
    return [command_from_dict(c, f"commands[{k}]") for k, c in enumerate(data)]


def load_commands(path: str | Path) -> list[Command]:
    """Read a command file (a JSON list)."""
    return commands_from_json(read_json(path, CommandError))


def command_to_dict(cmd: Command) -> dict[str, Any]:
    """The JSON form of ``cmd`` (inverse of :func:`command_from_dict`)."""
    from dataclasses import fields as dc_fields

    out: dict[str, Any] = {"kind": cmd.kind}
    for f in dc_fields(cmd):
        v = getattr(cmd, f.name)
        if v is None or (f.name == "stamp" and v is None):
            continue
        if isinstance(v, Task):
            from tasking.io import task_to_dict

            v = task_to_dict(v)
        elif isinstance(v, tuple):
            v = [list(x) if isinstance(x, tuple) else x for x in v]
        elif isinstance(v, Mapping):
            v = dict(v)
        out[f.name] = v
    return out
