"""Planning methods behind one entry point.

:func:`solve` plans with any registered method (:data:`METHODS`: every
formulation on every backend, ``colgen``, ``lns``, ``portfolio``, ``greedy``
and the peers) or lets ``method="auto"`` choose one by the rules of
:data:`RULES`; it always returns a valid plan when one exists (fallbacks,
MIP starts) and reports the best bound any exact method proved.
:class:`MethodPlanner` is its reusable form, used by the rolling horizon, the
simulator and the console.  Nothing here imports a solver package.
"""

from __future__ import annotations

from tasking.planning.auto import EXACT_MAX_TASKS, RULES, Choice, Features, Rule, choose, features
from tasking.planning.base import HARD_COMMANDS, Method, MethodCapabilities, PlannerLike, Request
from tasking.planning.entry import FALLBACKS, MethodPlanner, solve
from tasking.planning.registry import (
    METHODS,
    MethodSpec,
    MethodUnavailableError,
    available_methods,
    get_method,
    is_available,
    method_name,
)

__all__ = [
    "EXACT_MAX_TASKS",
    "FALLBACKS",
    "HARD_COMMANDS",
    "METHODS",
    "RULES",
    "Choice",
    "Features",
    "Method",
    "MethodCapabilities",
    "MethodPlanner",
    "MethodSpec",
    "MethodUnavailableError",
    "PlannerLike",
    "Request",
    "Rule",
    "available_methods",
    "choose",
    "features",
    "get_method",
    "is_available",
    "method_name",
    "solve",
]
