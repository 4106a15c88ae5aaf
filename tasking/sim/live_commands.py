"""Commands submitted to a live mission: validation and outcomes (used by :mod:`tasking.sim.live`).

:func:`check_commands` checks the names a command uses against the mission
as it is now; :func:`replaced_by` tells whether a command is ineffective
under the recency rule because a newer one covers it (derived from the
resolved directives, without touching the command log).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tasking.commands import (
    AddTask,
    Assign,
    Command,
    CommandError,
    DeleteTask,
    ExcludeSequence,
    Forbid,
    Group,
    Interrupt,
    ModifyTask,
    Prefer,
    Resume,
    UnlockTask,
)
from tasking.commands.recency import CommandLog, Directives, PairDirectives
from tasking.instance import Instance
from tasking.sim.live_json import strict_object
from tasking.sim.simulator import Simulator
from tasking.sim.world import SimError, World

__all__ = [
    "EDIT_KINDS",
    "OUTCOME_STATUSES",
    "CommandOutcome",
    "all_done",
    "check_commands",
    "footprint",
    "meaning",
    "replaced_by",
]

EDIT_KINDS = (AddTask, DeleteTask, ModifyTask, UnlockTask)
"""Mission edits (commands 1-3 and unlock): applied to the world, not planned with."""
OUTCOME_STATUSES = ("pending", "in_force", "refused", "replaced", "lapsed", "applied", "rejected")


@dataclass(frozen=True)
class CommandOutcome:
    """What became of a command submitted at run time.

    Attributes
    ----------
    id : int
        Submission id (1, 2, ...).
    time : float
        Mission time of the submission.
    label : str
        The command's label (with its stamp once issued).
    command : dict
        Its command-file JSON.
    status : str
        ``pending`` (accepted, not yet planned with), ``in_force``, ``refused``
        (conflict; ``reason`` explains), ``replaced`` (a newer command covers
        it under the recency rule), ``lapsed`` (no longer applies), ``applied``
        (a mission edit), ``rejected`` (the world could not take it).
    reason : str or None
    """

    id: int
    time: float
    label: str
    command: Mapping[str, Any]
    status: str
    reason: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The CommandOutcome JSON of the API."""
        return strict_object(
            {
                "id": self.id,
                "time": self.time,
                "label": self.label,
                "command": dict(self.command),
                "status": self.status,
                "reason": self.reason,
            }
        )


def meaning(value: Any) -> Any:
    """What a resolution means, without labels or log positions (to compare two resolutions)."""
    if isinstance(value, np.ndarray):
        return (value.shape, value.dtype.str, value.tobytes())
    if isinstance(value, PairDirectives):
        # factored layers hold log positions; what they mean is the per-pair factor and forbid
        factor, forbidden, _source = value.dense()
        return (meaning(factor), meaning(forbidden))
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return tuple(
            (f.name, meaning(getattr(value, f.name)))
            for f in dataclasses.fields(value)
            if "label" not in f.name and "source" not in f.name and f.name != "lapsed"
        )
    if isinstance(value, list | tuple):
        return tuple(meaning(v) for v in value)
    return value


def footprint(d: Directives) -> np.ndarray | None:
    """Robot x task pairs a (single-command) resolution touches; ``None`` if it cannot be told."""
    try:
        mask = np.array(d.forbidden | (d.cost_factor != 1.0), dtype=bool)
        mask[np.asarray(d.interrupted, dtype=bool), :] = True
        for a in d.assignments:
            mask[list(a.robots), a.task] = True
        for g in d.groups:
            mask[:, list(g.tasks)] = True
        for e in d.exclusions:
            mask[e.robots, e.a] = True
            mask[e.robots, e.b] = True
        for rows, first, then, _f in d.pair_factors:
            mask[rows, first] = True
            mask[rows, then] = True
    except (AttributeError, TypeError, IndexError, ValueError):
        return None
    return mask


def all_done(c: Command, done: set[str]) -> bool:
    """A forbid or prefer that names only tasks that are done (or deleted) and no task type."""
    if isinstance(c, Forbid | Prefer) and c.tasks is not None and c.task_types is None:
        return all(t in done for t in c.tasks)
    return False


def _known(sim: Simulator) -> tuple[set[str], set[str], set[str]]:
    """Robots, known tasks (open, done or deleted) and task types of the mission now."""
    tasks = set(sim.tasks) | set(sim.done) | set(sim.deleted)
    types = {t.type for t in sim.tasks.values()}
    return set(sim.robot_ids), tasks, types


def check_commands(sim: Simulator, cmds: Sequence[Command]) -> None:
    """Validate the names of ``cmds`` against the simulated mission now.

    Raises
    ------
    CommandError
        Naming ``commands[k].field``, e.g. ``commands[0].robots: no robot 'x'``.
    """
    robots, tasks, types = _known(sim)
    open_tasks = {t for t in sim.tasks if t not in sim.done}
    for k, c in enumerate(cmds):
        at = f"commands[{k}]"

        def robot_ids(ids: Sequence[str] | None, name: str, at: str = at) -> None:
            for r in ids or ():
                if r not in robots:
                    raise CommandError(f"{at}.{name}", f"no robot {r!r}")

        def task_ids(ids: Sequence[str] | None, name: str, at: str = at) -> None:
            for t in ids or ():
                if t not in tasks:
                    raise CommandError(f"{at}.{name}", f"no task {t!r}")

        if isinstance(c, AddTask):
            if c.task.id in tasks:
                raise CommandError(f"{at}.task.id", f"task {c.task.id!r} exists already")
            try:
                World(sim.arena, (), (c.task,))
            except (SimError, ValueError) as exc:
                raise CommandError(f"{at}.task", str(exc)) from None
            tasks.add(c.task.id)
            open_tasks.add(c.task.id)
            types.add(c.task.type)
        elif isinstance(c, ModifyTask):
            if c.task not in open_tasks:
                raise CommandError(f"{at}.task", f"no open task {c.task!r}")
            values = dict(c.set)
            if "location" in values and values["location"] is not None:
                try:
                    values["location"] = tuple(float(v) for v in values["location"])
                except (TypeError, ValueError):
                    raise CommandError(f"{at}.set.location", "must be a list of numbers") from None
            base = sim.tasks.get(c.task)
            if base is not None:
                try:
                    World(sim.arena, (), (replace(base, **values),))
                except TypeError as exc:
                    raise CommandError(f"{at}.set", str(exc)) from None
                except (SimError, ValueError) as exc:
                    raise CommandError(f"{at}.set", str(exc)) from None
        elif isinstance(c, DeleteTask):
            if c.task not in open_tasks:
                raise CommandError(f"{at}.task", f"no open task {c.task!r}")
            open_tasks.discard(c.task)
        elif isinstance(c, UnlockTask):
            task_ids((c.task,), "task")
        elif isinstance(c, Assign):
            task_ids((c.task,), "task")
            if c.robot is not None:
                robot_ids((c.robot,), "robot")
        elif isinstance(c, Forbid | Prefer):
            robot_ids(c.robots, "robots")
            task_ids(c.tasks, "tasks")
            for tp in c.task_types or ():
                if tp not in types:
                    raise CommandError(f"{at}.task_types", f"no task has type {tp!r}")
        elif isinstance(c, Interrupt | Resume):
            robot_ids((c.robot,), "robot")
        elif isinstance(c, Group):
            task_ids(c.tasks, "tasks")
        elif isinstance(c, ExcludeSequence):
            robot_ids(c.robots, "robots")
            for p, pair in enumerate(c.pairs):
                task_ids(pair, f"pairs[{p}]")


def replaced_by(c: Command, log: CommandLog, inst: Instance, done: set[str], full: Directives) -> str | None:
    """The newer command that makes ``c`` ineffective under the recency rule, if any.

    ``c`` is replaced when removing it leaves the resolution unchanged while
    a newer command covers every robot-task pair ``c`` touches.
    """
    try:
        without = log.without({c.label}).resolve(inst, done)
        if meaning(without) != meaning(full):
            return None
        mine = footprint(CommandLog((c,)).resolve(inst, done))
    except CommandError:
        return None
    if mine is None or not mine.any():
        return None
    for other in reversed(log.commands):
        if (other.stamp or 0) <= (c.stamp or 0) or isinstance(other, EDIT_KINDS):
            continue
        try:
            theirs = footprint(CommandLog((other,)).resolve(inst, done))
        except CommandError:
            continue
        if theirs is not None and not (mine & ~theirs).any():
            return other.label
    return None
