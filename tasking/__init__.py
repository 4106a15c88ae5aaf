"""Supervised multi-robot task allocation.

The public API: build an :class:`Instance` (or :func:`load_instance`), plan it
with :func:`solve` (any registered method, or ``auto``) or a
:class:`MethodPlanner`/:class:`Planner`, check the plan with
:func:`validate`, and run the rolling horizon with :func:`run_mission`.
Nothing is imported from a solver package until a solve needs it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from tasking._lazy import lazy_attributes

if TYPE_CHECKING:  # the names for type checkers; at run time __getattr__ imports each on first use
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
    from tasking.commands.recency import CommandLog, Directives, MissionState
    from tasking.instance import Instance, InstanceError, Robot, Task
    from tasking.io import instance_from_dict, instance_to_dict, load_instance, save_instance
    from tasking.plan import Evaluation, ModelStats, Plan, Status, evaluate, validate
    from tasking.planning import MethodPlanner, solve
    from tasking.planning.backends import SolveOptions, available_backends, get_backend
    from tasking.planning.milp import Planner
    from tasking.planning.mission import MissionResult, MissionStep, run_mission

_HOME = {
    "AddTask": "tasking.commands",
    "Assign": "tasking.commands",
    "available_backends": "tasking.planning.backends",
    "Command": "tasking.commands",
    "CommandError": "tasking.commands",
    "CommandLog": "tasking.commands.recency",
    "DeleteTask": "tasking.commands",
    "Directives": "tasking.commands.recency",
    "evaluate": "tasking.plan",
    "Evaluation": "tasking.plan",
    "ExcludeSequence": "tasking.commands",
    "Forbid": "tasking.commands",
    "get_backend": "tasking.planning.backends",
    "Group": "tasking.commands",
    "Instance": "tasking.instance",
    "instance_from_dict": "tasking.io",
    "instance_to_dict": "tasking.io",
    "InstanceError": "tasking.instance",
    "Interrupt": "tasking.commands",
    "load_commands": "tasking.commands",
    "load_instance": "tasking.io",
    "MethodPlanner": "tasking.planning",
    "MissionResult": "tasking.planning.mission",
    "MissionState": "tasking.commands.recency",
    "MissionStep": "tasking.planning.mission",
    "ModelStats": "tasking.plan",
    "ModifyTask": "tasking.commands",
    "Plan": "tasking.plan",
    "Planner": "tasking.planning.milp",
    "Prefer": "tasking.commands",
    "Resume": "tasking.commands",
    "Robot": "tasking.instance",
    "run_mission": "tasking.planning.mission",
    "save_instance": "tasking.io",
    "solve": "tasking.planning",
    "SolveOptions": "tasking.planning.backends",
    "Status": "tasking.plan",
    "Task": "tasking.instance",
    "UnlockTask": "tasking.commands",
    "validate": "tasking.plan",
}
"""The module each public name lives in (PEP 562 lazy attributes: a fast ``import tasking``)."""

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


__getattr__, __dir__ = lazy_attributes(__name__, _HOME, __all__)
