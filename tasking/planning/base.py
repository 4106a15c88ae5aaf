"""The planning-method interface: a request, a method's capabilities as data, the protocol.

Every planning method of the library (the MILP formulations on each backend,
column generation over routes, the LNS, the portfolio, greedy, the peers) is
one small adapter behind :class:`Method`.  What a method can do is declared
in :class:`MethodCapabilities`, not discovered by trying: the ``auto`` rules
(:mod:`tasking.planning.auto`), the fallback chain and the tests read it.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    from tasking.commands import Command
    from tasking.commands.recency import CommandLog
    from tasking.instance import Instance
    from tasking.plan import Plan
    from tasking.planning.milp import PlanCallback, Policy

__all__ = ["HARD_COMMANDS", "Method", "MethodCapabilities", "PlannerLike", "Request"]

HARD_COMMANDS: frozenset[str] = frozenset({"Assign", "Forbid", "Interrupt", "Group", "ExcludeSequence"})
"""The thesis commands that have a hard form (class names in :mod:`tasking.commands`)."""


@dataclass(frozen=True)
class MethodCapabilities:
    """What a planning method does, declared as data.

    Attributes
    ----------
    exact : bool
        It proves a bound on the library objective (``Plan.bound``); a
        heuristic returns ``nan``.  (The ``thesis`` formulation proves bounds
        on its own model, which is not the library objective: not exact here.)
    time_windows : bool
        It plans release times and deadlines (``t_min``, ``t_max``) under the
        library objective (idle and lateness charged).
    constraint_form : str or None
        The key of :data:`tasking.constraints.METHOD_FORMS` whose form of a
        constraint object it reads (``None``: it refuses every constraint
        object); :func:`tasking.constraints.check_methods` decides per object.
    hard_commands : frozenset of str
        The hard thesis commands it enforces (class names, :data:`HARD_COMMANDS`).
    max_tasks : int or None
        Most tasks it accepts (``None``: no limit).
    threads : int
        Cores it keeps busy (MILP backends: the ``threads`` option, 1 by default).
    callbacks : bool
        It reports incumbents to a :data:`tasking.planning.milp.PlanCallback`.
    mip_start : bool
        It takes starting routes (``start=``).
    policies : tuple of str
        The ``on_infeasible`` policies it implements (``reject`` = refuses
        conflicting hard commands itself).
    needs_time_limit : bool
        It searches until a time limit (a default is used when none is given).
    extra : str or None
        The pip extra that installs it (``None``: the core).
    packages : tuple of str
        Import names of the native packages it needs (checked without importing).
    """

    exact: bool
    time_windows: bool = True
    constraint_form: str | None = None
    hard_commands: frozenset[str] = frozenset()
    max_tasks: int | None = None
    threads: int = 1
    callbacks: bool = False
    mip_start: bool = False
    policies: tuple[str, ...] = ()
    needs_time_limit: bool = False
    extra: str | None = None
    packages: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = self.hard_commands - HARD_COMMANDS
        if unknown:
            raise ValueError(f"hard_commands: unknown command kind(s) {', '.join(sorted(unknown))}")
        if self.max_tasks is not None and self.max_tasks < 1:
            raise ValueError(f"max_tasks: must be >= 1 or None, got {self.max_tasks}")
        if self.threads < 1:
            raise ValueError(f"threads: must be >= 1, got {self.threads}")


@dataclass(frozen=True)
class Request:
    """One planning call, as every method receives it.

    Attributes
    ----------
    horizon : int, optional
        Most tasks per robot (``None``: the instance's).
    commands : CommandLog
        Supervisor commands in force.
    done : tuple of str
        Tasks already completed (commands about them lapse).
    time_limit : float, optional
        Seconds for the method (``None``: exact methods run to the proof,
        heuristics use their default).
    seed : int
        Random seed.
    threads : int
        Solver threads (MILP backends).
    mip_rel_gap : float
        Relative gap at which an exact method stops.
    on_infeasible : {"reject", "explain", "slack"}
        The conflicting-commands policy (:mod:`tasking.planning.milp`).
    start : mapping robot id -> task ids, optional
        Starting routes (methods with ``mip_start``).
    callback : PlanCallback, optional
        Receives each incumbent (methods with ``callbacks``).
    """

    horizon: int | None = None
    commands: CommandLog | None = None
    done: tuple[str, ...] = ()
    time_limit: float | None = None
    seed: int = 0
    threads: int = 1
    mip_rel_gap: float = 1e-6
    on_infeasible: Policy = "reject"
    start: Mapping[str, Sequence[str]] | None = None
    callback: PlanCallback | None = None

    def __post_init__(self) -> None:
        tl = self.time_limit
        if tl is not None and (isinstance(tl, bool) or not isinstance(tl, int | float) or not tl > 0):
            raise ValueError(f"time_limit: must be a number > 0 or None, got {tl!r}")
        if tl is not None and not math.isfinite(tl):
            raise ValueError(f"time_limit: must be finite, got {tl!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed: must be an integer >= 0, got {self.seed!r}")
        if isinstance(self.threads, bool) or not isinstance(self.threads, int) or self.threads < 1:
            raise ValueError(f"threads: must be an integer >= 1, got {self.threads!r}")


@runtime_checkable
class Method(Protocol):
    """A planning method: a name, its capabilities and one call.

    ``plan`` returns a :class:`~tasking.plan.Plan` whose figures are
    recomputed from its routes on the instance with the commands applied; it
    raises ``ValueError`` (or a subclass naming the command or constraint)
    for input it cannot plan.
    """

    name: str
    capabilities: MethodCapabilities

    def plan(self, instance: Instance, request: Request) -> Plan:
        """Plan ``instance`` as ``request`` asks."""
        ...


@runtime_checkable
class PlannerLike(Protocol):
    """What the rolling horizon, the simulator and the console plan with.

    :class:`tasking.planning.MethodPlanner` (any registered method, or
    ``auto``) and :class:`tasking.planning.milp.Planner` both fit.
    """

    @property
    def formulation(self) -> str | None:
        """Formulation (MILP methods) or the method name."""
        ...

    @property
    def backend(self) -> str:
        """Backend (MILP methods) or the method name."""
        ...

    def solve(
        self,
        instance: Instance,
        horizon: int | None = None,
        commands: CommandLog | Sequence[Command] | None = None,
        done: Collection[str] = (),
        *,
        callback: PlanCallback | None = None,
        start: Mapping[str, Sequence[str]] | None = None,
    ) -> Plan:
        """Plan one horizon."""
        ...
