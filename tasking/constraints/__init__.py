"""Constraint objects: supervisor requirements that carry their own translations.

A :class:`Constraint` is a supervisor command (it has a stamp, a label and
lives in the :class:`~tasking.commands.recency.CommandLog`) that knows, by
itself, how every method enforces it: its plan check (the validator, the
LNS, the simulator's execution check), its MILP and CP-SAT rows through the
index-level requirements of :mod:`formulations.requirements`, the
completion-time couplings it puts into the schedule, and its route-level
form where it has one.  The built-in kinds beyond the thesis are
:class:`Precede`, :class:`SameRobot`, :class:`DifferentRobots` and
:class:`RouteLimit`; a user's class, written anywhere, works the same way
(``docs/tutorials/constraint.md``).
"""

from __future__ import annotations

from tasking.constraints.base import (
    METHOD_FORMS,
    Constraint,
    ConstraintLike,
    UnsupportedConstraintError,
    check_methods,
    methods_for,
    precedence_cycle,
)
from tasking.constraints.kinds import DifferentRobots, Precede, RouteLimit, SameRobot

__all__ = [
    "METHOD_FORMS",
    "Constraint",
    "ConstraintLike",
    "DifferentRobots",
    "Precede",
    "RouteLimit",
    "SameRobot",
    "UnsupportedConstraintError",
    "check_methods",
    "methods_for",
    "precedence_cycle",
]
