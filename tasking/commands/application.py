"""Applying the supervisor's commands to an instance before any planning method runs.

:func:`prepare` is the one place where a command log meets an instance:
mission edits first (add, delete, modify), then recency resolution
(:meth:`~tasking.commands.recency.CommandLog.resolve`), then the soft cost
factors and deadlines, and the MILP rows of the hard commands.  Every
planning method (MILP, LNS, colgen, portfolio, peers) plans the
:class:`Prepared` it returns.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

from formulations.requirements import Requirement
from tasking.commands.objects import Command
from tasking.commands.recency import CommandLog, Directives
from tasking.instance import Instance

__all__ = ["Prepared", "as_log", "prepare"]


@dataclass(frozen=True)
class Prepared:
    """What is actually planned once commands are applied.

    Attributes
    ----------
    instance : Instance
        The edited instance with soft cost factors and deadlines applied;
        plans are evaluated and validated against it.
    directives : Directives
        The resolved commands (hard ones are checked by
        :meth:`Directives.violations`).
    requirements : list of Requirement
        The MILP rows of the hard commands.
    """

    instance: Instance
    directives: Directives
    requirements: list[Requirement]


def as_log(commands: CommandLog | Sequence[Command] | None) -> CommandLog:
    """The commands as a :class:`CommandLog` (``None`` is the empty log; a log is returned as is)."""
    if commands is None:
        return CommandLog()
    return commands if isinstance(commands, CommandLog) else CommandLog(tuple(commands))


def prepare(
    instance: Instance,
    commands: CommandLog | Sequence[Command] | None = None,
    done: Collection[str] = (),
) -> Prepared:
    """Apply mission edits, resolve recency and translate the commands.

    Parameters
    ----------
    instance : Instance
        The problem as the robots report it.
    commands : CommandLog or sequence of Command, optional
        The supervisor's commands, in log order.
    done : collection of str
        Tasks already completed (commands about them lapse).

    Returns
    -------
    Prepared
        The instance to plan, the resolved directives and the MILP rows.
    """
    log = as_log(commands)
    state = log.apply_edits(instance)
    edited = state.instance
    directives = log.resolve(edited, {*done, *state.deleted})
    planned = directives.apply(edited)
    return Prepared(planned, directives, directives.requirements(planned))
