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

import importlib
from typing import TYPE_CHECKING, Any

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

_LAZY = {
    "CommandLog": "recency",
    "Directives": "recency",
    "MissionState": "recency",
    "Prepared": "application",
    "as_log": "application",
    "prepare": "application",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f"tasking.commands.{_LAZY[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tasking.commands' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
