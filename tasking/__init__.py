"""Supervised multi-robot task allocation.

The public API: build an :class:`Instance` (or :func:`load_instance`), plan it
with :func:`solve` (any registered method, or ``auto``) or a
:class:`MethodPlanner`/:class:`Planner`, check the plan with
:func:`validate`, and run the rolling horizon with :func:`run_mission`.
Nothing is imported from a solver package until a solve needs it.
"""

from __future__ import annotations

from tasking.backends import SolveOptions, available_backends, get_backend
from tasking.command_log import CommandLog, Directives, MissionState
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
    load_commands,
)
from tasking.instance import Instance, InstanceError, Robot, Task
from tasking.io import instance_from_dict, instance_to_dict, load_instance, save_instance
from tasking.mission import MissionResult, MissionStep, run_mission
from tasking.plan import Evaluation, ModelStats, Plan, Status, evaluate, validate
from tasking.planner import Planner
from tasking.planning import MethodPlanner, solve

__all__ = [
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
    "Resume",
    "UnlockTask",
    "load_commands",
    "Evaluation",
    "Instance",
    "InstanceError",
    "MissionResult",
    "MissionStep",
    "MethodPlanner",
    "ModelStats",
    "Plan",
    "Planner",
    "Robot",
    "SolveOptions",
    "Status",
    "Task",
    "available_backends",
    "evaluate",
    "get_backend",
    "instance_from_dict",
    "instance_to_dict",
    "load_instance",
    "run_mission",
    "save_instance",
    "solve",
    "validate",
]
