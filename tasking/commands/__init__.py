"""Supervisor commands: the command objects, the recency resolver and their application.

- :mod:`tasking.commands.objects`: the command dataclasses and their file format;
- :mod:`tasking.commands.recency`: :class:`CommandLog` (mission edits, recency
  on robot-task pairs, the resolved :class:`Directives`);
- :mod:`tasking.commands.application`: :func:`prepare`, the commands applied to an
  instance before any planning method runs.

The command objects are imported with the package; the resolver and
``prepare`` on first use (PEP 562), since the constraint kinds import the
command objects.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from tasking._lazy import lazy_attributes
from tasking.commands.objects import (
    KINDS,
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
    command_from_dict,
    command_to_dict,
    commands_from_json,
    load_commands,
)

if TYPE_CHECKING:  # pragma: no cover
    from tasking.commands.application import Prepared, as_log, prepare
    from tasking.commands.recency import CommandLog, Directives, MissionState

__all__ = [
    "KINDS",
    "AddTask",
    "Assign",
    "Command",
    "CommandError",
    "CommandLog",
    "DeleteTask",
    "Directives",
    "ExcludeSequence",
    "Forbid",
    "Group",
    "Interrupt",
    "MissionState",
    "ModifyTask",
    "Prefer",
    "Prepared",
    "Resume",
    "UnlockTask",
    "as_log",
    "command_from_dict",
    "command_to_dict",
    "commands_from_json",
    "load_commands",
    "prepare",
]

_HOME = {
    "CommandLog": "tasking.commands.recency",
    "Directives": "tasking.commands.recency",
    "MissionState": "tasking.commands.recency",
    "Prepared": "tasking.commands.application",
    "as_log": "tasking.commands.application",
    "prepare": "tasking.commands.application",
}
"""The names imported on first use (PEP 562), and their modules."""

__getattr__, __dir__ = lazy_attributes(__name__, _HOME, __all__)
