"""The constraint protocol: one object, every translation.

A :class:`Constraint` is a supervisor command with these methods (only
:meth:`~Constraint.check` and :meth:`~Constraint.describe` are required):

========================  =========================================================  ===========
method                    what it is for                                             form
========================  =========================================================  ===========
``check``                 the hard constraint's breaches in words, from the routes   ``check``
                          and their evaluation: the validator, the LNS, the
                          simulator's execution check
``violation``             the amount of violation (soft form, brute force); the      ``check``
                          soft price is ``penalty`` per unit
``requirements``          index-level :class:`formulations.requirements.Requirement`  ``milp``,
                          objects: MILP rows (exact) and CP-SAT rows (circuit)       ``circuit``
``schedule_precedences``  ``(before, after, lag)`` couplings the schedule waits for  (schedule)
``route_ok``              a single route is acceptable (route-decomposable kinds)    ``route``
``route_rules``           index-level route rules (column generation's pricing and   ``routes``
                          master rows, :mod:`formulations.routes`)
``lapse``                 why the constraint no longer applies (tasks done)          --
========================  =========================================================  ===========

A method enforces the constraints whose form it reads
(:data:`METHOD_FORMS`); :func:`check_methods` raises
:class:`UnsupportedConstraintError` before any solving, naming the
constraint and the methods that can.  Soft constraints (``hard=False``)
enter every method as their hard rows with a slack costing ``penalty`` per
unit of violation (:attr:`Constraint.slack`), and are reported in
``Plan.violated``.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, runtime_checkable

from tasking.commands import Command, CommandError
from tasking.errors import UnsupportedError

if TYPE_CHECKING:
    from formulations.requirements import Requirement
    from tasking.instance import Instance
    from tasking.plan import Evaluation, Precedence

__all__ = [
    "METHOD_FORMS",
    "Constraint",
    "ConstraintLike",
    "UnsupportedConstraintError",
    "check_methods",
    "methods_for",
    "precedence_cycle",
]

Routes = Mapping[str, Sequence[str]]

METHOD_FORMS: dict[str, str] = {
    "exact": "milp",
    "circuit": "circuit",
    "lns": "check",
    "portfolio": "check",
    "colgen": "routes",
}
"""The form of a constraint each planning method reads (formulation names for the model-based ones).

The ``thesis`` formulation takes the thesis's commands only (its index has
no scheduled-task or move quantities: a constraint object is refused when
the model is built); the ``route`` form (:meth:`Constraint.route_ok`) is
read by the LNS, the ``routes`` form (:meth:`Constraint.route_rules`) by
column generation.
"""


class UnsupportedConstraintError(UnsupportedError):
    """A method cannot enforce a constraint; the message names it and the methods that can.

    Attributes
    ----------
    label : str
        The constraint's label.
    method : str
        The method that cannot enforce it.
    able : tuple of str
        The methods that can.
    """

    def __init__(self, label: str, method: str, able: Sequence[str], why: str = "") -> None:
        self.label, self.method, self.able = label, method, tuple(able)
        can = ", ".join(able) if able else "none"
        super().__init__(f"'{label}': {method} cannot enforce it{why}; methods that can: {can}")


@runtime_checkable
class ConstraintLike(Protocol):
    """What planners, the validator and the brute force read from any resolved constraint.

    Implemented by :class:`Constraint` and by the thesis's commands after
    recency is resolved (:meth:`tasking.commands.recency.Directives.all_constraints`).
    """

    label: str
    hard: bool

    @property
    def penalty(self) -> float:
        """Price per unit of violation when soft."""
        ...

    def check(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> list[str]:
        """Breaches of the hard form, in the supervisor's words (empty: it holds)."""
        ...

    def violation(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> float:
        """Amount of violation (0 when it holds)."""
        ...

    def schedule_precedences(self, instance: Instance) -> tuple[Precedence, ...]:
        """Completion-time couplings the schedule waits for."""
        ...


@dataclass(frozen=True)
class Constraint(Command):
    """Base class of constraint objects (module docstring).

    Subclass it as a frozen dataclass, give it a ``kind`` (for command files
    and messages), :meth:`describe` and :meth:`check`, and whichever of
    :meth:`requirements`, :meth:`route_ok`, :meth:`violation` the methods you
    use need.

    Attributes
    ----------
    hard : bool
        Hard (must hold, conflicts explained) or soft (penalised).
    penalty : float
        Soft price per unit of :meth:`violation` (see each kind).
    """

    kind: ClassVar[str] = "constraint"
    default_penalty: ClassVar[float] = 100.0
    hard: bool = field(default=True, kw_only=True)
    penalty: float = field(default=-1.0, kw_only=True)  # -1: the kind's default_penalty

    def __post_init__(self) -> None:
        p = self.penalty
        if isinstance(p, bool) or not isinstance(p, int | float):
            raise CommandError("penalty", f"must be a number, got {p!r}")
        if p == -1.0:
            object.__setattr__(self, "penalty", float(self.default_penalty))
        elif not (p > 0 and p < float("inf")):
            raise CommandError("penalty", f"must be a finite number > 0, got {p!r}")
        else:
            from tasking.ranges import check_number

            check_number(p, "revenue", "penalty", CommandError)  # a soft form's price, like a revenue
        if not isinstance(self.hard, bool):
            raise CommandError("hard", "must be true or false")

    # -------------------------------------------------------------- identity
    @property
    def slack(self) -> float | None:
        """Slack price of the requirement rows: ``None`` when hard, else :attr:`penalty`."""
        return None if self.hard else float(self.penalty)

    def task_ids(self) -> tuple[str, ...]:
        """Task ids the constraint names (checked against the instance when resolved)."""
        return ()

    def robot_ids(self) -> tuple[str, ...]:
        """Robot ids the constraint names."""
        return ()

    def lapse(self, instance: Instance, done: Collection[str]) -> str | None:
        """Why the constraint no longer applies (``None``: it does).

        Default: it lapses when a task it names is done; a name that is
        neither a task nor done, or an unknown robot, is an error.
        """
        tasks = {t.id for t in instance.tasks}
        robots = {r.id for r in instance.robots}
        for rid in self.robot_ids():
            if rid not in robots:
                raise CommandError(f"'{self.label}'", f"unknown robot {rid!r}")
        gone = []
        for tid in self.task_ids():
            if tid not in tasks:
                if tid not in done:
                    raise CommandError(f"'{self.label}'", f"unknown task {tid!r}")
                gone.append(tid)
        return f"{self.label}: task {', '.join(gone)} is done" if gone else None

    # ----------------------------------------------------------------- forms
    def check(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> list[str]:
        """Breaches of the hard form in the supervisor's words; empty when it holds."""
        raise NotImplementedError(f"{type(self).__name__} must implement check()")

    def violation(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> float:
        """Amount of violation for the soft form (default: the number of breaches)."""
        return float(len(self.check(instance, routes, evaluation)))

    def requirements(self, instance: Instance) -> Sequence[Requirement]:
        """Index-level requirements (MILP and CP-SAT rows), hard or with :attr:`slack`."""
        raise UnsupportedConstraintError(self.label, "a model-based method", methods_for(self))

    def schedule_precedences(self, instance: Instance) -> tuple[Precedence, ...]:
        """``(before, after, lag)`` couplings of completion times (default none)."""
        return ()

    def route_ok(self, instance: Instance, robot: str, route: Sequence[str]) -> bool | None:
        """Whether one robot's route is acceptable; ``None``: no route-level form."""
        return None

    def route_rules(self, instance: Instance) -> Sequence[Any]:
        """Index-level :class:`formulations.routes.RouteRule` objects (column generation's form)."""
        raise UnsupportedConstraintError(self.label, "colgen", methods_for(self))

    def instant(self, instance: Instance, costs: Any) -> Any:
        """Its one-task-per-robot meaning: an ``(n, m)`` array added to the instantaneous costs.

        ``inf`` makes a pair impossible (hard), a finite value is the soft
        penalty of taking the pair; ``None`` (default): no cost form (the
        allocation is still checked by :func:`tasking.allocation.modifiers.violations`).
        """
        return None

    def forms(self) -> frozenset[str]:
        """The forms this class provides (``check``, ``milp``, ``circuit``, ``route``, ``routes``).

        ``milp`` and ``circuit`` are claimed when :meth:`requirements` is
        overridden; the planner still checks that each requirement it returns
        has the model kind's translation.
        """
        out = {"check"}
        cls = type(self)
        if cls.requirements is not Constraint.requirements:
            out |= {"milp", "circuit"}
        if cls.route_ok is not Constraint.route_ok:
            out.add("route")
        if cls.route_rules is not Constraint.route_rules:
            out.add("routes")
        return frozenset(out)

    def describe(self) -> str:
        return self.kind


def methods_for(constraint: Any) -> list[str]:
    """Planning methods (keys of :data:`METHOD_FORMS`) that can enforce ``constraint``."""
    forms = constraint.forms() if hasattr(constraint, "forms") else frozenset({"check", "milp", "circuit"})
    return [m for m, f in METHOD_FORMS.items() if f in forms]


def check_methods(constraints: Sequence[Any], method: str) -> None:
    """Raise :class:`UnsupportedConstraintError` for the first constraint ``method`` cannot enforce."""
    form = METHOD_FORMS.get(method)
    if form is None:
        return
    for c in constraints:
        if hasattr(c, "forms") and form not in c.forms():
            raise UnsupportedConstraintError(c.label, method, methods_for(c))


def precedence_cycle(constraints: Sequence[Any], instance: Instance) -> list[str]:
    """Labels of hard constraints whose precedences make a cycle (empty: none).

    A cycle of orderings is infeasible by definition, even when its tasks
    could all be left out; the labels of one simple cycle (a minimal set) are
    returned, oldest-first as given.
    """
    import networkx as nx

    g = nx.DiGraph()
    for c in constraints:
        if not getattr(c, "hard", False):
            continue
        for a, b, _lag in c.schedule_precedences(instance):
            if not g.has_edge(a, b):
                g.add_edge(a, b, label=c.label)
    try:
        cycle = nx.find_cycle(g)
    except nx.NetworkXNoCycle:
        return []
    labels = {g.edges[a, b]["label"] for a, b in cycle}
    return [c.label for c in constraints if c.label in labels]
