r"""Index-level requirements: hard constraints that translate themselves into model rows.

A requirement is an immutable object in robot and task *indices* (never ids)
with a label (the supervisor command it comes from) and an optional slack
price.  It carries its own translations, so no formulation dispatches on the
kind of a requirement:

- :meth:`Requirement.milp` adds labelled rows (and columns) to a MILP through
  the formulation-neutral index algebra :class:`RequirementIndex` (visits,
  arcs, scheduled tasks, moves with their configurations, completion times);
- :meth:`Requirement.circuit` adds integer rows to the CP-SAT circuit model
  through :class:`CircuitIndex`;
- small hooks tell a formulation what the requirement needs or undoes
  (:meth:`~Requirement.needs_timing`, :meth:`~Requirement.needs_positions`,
  :meth:`~Requirement.precedences`, :meth:`~Requirement.touched`,
  :meth:`~Requirement.symmetric`, :meth:`~Requirement.fixed_zero`).

A requirement without a form for a model kind raises
:class:`RequirementFormError` naming itself; :func:`supported_forms` says in
advance which forms an object has (a subclass has the form when it overrides
the method).  With ``slack`` set, the requirement's constraint rows (not the
rows that only define auxiliary columns) get non-negative slack columns with
that price per unit of violation.

Thesis equations (5.3.4, "Human Supervision"):

- (5.26) assign: :math:`\sum_{i \in R'} x_{ij} = 1`;
- (5.27) within the first N slots: :math:`\sum_{i \in R'} \sum_{k=1}^{N} y_{ijk} = 1`;
- (5.28) deadline: :math:`\bar t_j \le t_{j\max}`;
- (5.29)/(5.30) forbid / interrupt: :math:`x_{ij} = 0`;
- (5.32)-(5.33) group: :math:`k g_i \le \sum_{j_1, j_2 \in J} z_{i j_1 j_2}`,
  :math:`\sum_i g_i = 1` (the exact formulation counts tasks instead:
  :math:`k g_i \le \sum_{j \in J} x_{ij}`, since (5.32) counts transitions);
- (5.34) exclude: :math:`z_{i j_1 j_2} = 0`.

Kinds beyond the thesis (labels ``(P1)`` ...):

- precedence ``a -> b`` with lag ``L``: (P1) :math:`v_b \le v_a`;
  (P2) :math:`\bar t_b \ge \bar t_a + L - M (2 - v_a - v_b)` with
  :math:`M = T_{hi} + L - t_{\min,b}`.  (P2) is part of the schedule (the robot
  doing ``b`` waits), so it never gets slack; only (P1) is softened.
- same robot over ``J``: (S1) :math:`\sum_i g_i \le 1` (defines ``g``),
  (S2) :math:`x_{ij} - g_i \le 0` for every robot and task of ``J``; its
  violation is the number of scheduled tasks of ``J`` off the robot that
  holds most of them.
- different robots over ``J``: (D1) :math:`\sum_{j \in J} x_{ij} \le 1` for
  every robot; violation :math:`\sum_i \max(0, \text{count}_i - 1)`.
- route limit on robots ``R'``: (R1) :math:`\sum_{moves} c_{i a b} z_{iab} \le C`
  (travel measured with the requirement's own cost matrix);
  hard: (R3) :math:`\bar t_j \le T + (T_{hi} - T)(1 - x_{ij})`; with slack:
  (R2) :math:`e_i \ge \bar t_j - T_{hi} (1 - x_{ij})` (defines the route end
  ``e_i``) and (R3) :math:`e_i \le T`; violations in cost and time units.
- :class:`LinearReq`: any linear rows over visits, moves, scheduled tasks
  and completion times (the way a user-defined constraint gets every form
  at once).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from formulations.model import MilpModel, ModelBuilder, ProblemArrays

__all__ = [
    "AssignReq",
    "CircuitIndex",
    "DifferentRobotsReq",
    "ExcludeReq",
    "ForbidReq",
    "GroupReq",
    "LinearReq",
    "PrecedeReq",
    "Requirement",
    "RequirementFormError",
    "RequirementIndex",
    "RouteLimitReq",
    "SameRobotReq",
    "Term",
    "apply_requirements",
    "dominant_tasks",
    "precedence_arrays",
    "supported_forms",
    "touched_tasks",
]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


class RequirementFormError(ValueError):
    """A requirement has no translation for a model kind (the message names it)."""


class RequirementIndex(Protocol):
    """How a MILP formulation expresses the quantities requirements talk about.

    Every method is vectorized over "pairs" ``q``: it returns ``(q, col)``
    arrays whose per-``q`` column sums equal the quantity.
    """

    n: int
    m: int

    def visit(self, robots: IntArray, tasks: IntArray, within: int | None) -> tuple[IntArray, IntArray]:
        """Robot ``robots[q]`` does ``tasks[q]`` (within its first ``within`` slots)."""
        ...

    def arc(self, robots: IntArray, a: IntArray, b: IntArray) -> tuple[IntArray, IntArray]:
        """Robot ``robots[q]`` does ``b[q]`` right after ``a[q]``."""
        ...

    def group_count(self, robots: IntArray, tasks: tuple[int, ...]) -> tuple[IntArray, IntArray]:
        """Count, for robot ``robots[q]``, what a hard group needs ``min_tasks`` of."""
        ...

    def completion(self, task: int) -> int | None:
        """Column of the completion time of ``task`` (``None`` if the model has none)."""
        ...


class _FullIndex(RequirementIndex, Protocol):
    """The index algebra of the exact formulation (the new kinds need all of it)."""

    def scheduled(self, tasks: IntArray) -> IntArray:
        """Column ``v`` of each task (1 when scheduled)."""
        ...

    def moves(self, robots: IntArray) -> tuple[IntArray, IntArray, IntArray, IntArray]:
        """Every move column of robot ``robots[q]``: ``(q, col, configuration, task)``."""
        ...

    def time_bound(self) -> float:
        """Upper bound on every completion time (``T_hi``)."""
        ...


class CircuitIndex(Protocol):
    """How the circuit (CP-SAT) model exposes its variables to requirements.

    Rows are integer: columns of ``x`` with integer coefficients over the
    solver's values (times count ``1/scale``).
    """

    n: int
    m: int
    p: int
    scale: int
    t_hi: int

    def y(self, robots: IntArray, tasks: IntArray) -> IntArray:
        """Visit literal of robot ``robots[q]`` and task ``tasks[q]``."""
        ...

    def v(self, tasks: IntArray) -> IntArray:
        """Scheduled literal of each task."""
        ...

    def arc(self, robot: int, a: int, b: int) -> int | None:
        """Arc literal of ``robot`` doing ``b`` right after ``a`` (``a = -1``: first); ``None`` if absent."""
        ...

    def moves(self, robots: IntArray) -> tuple[IntArray, IntArray, IntArray, IntArray]:
        """Every arc into a task of robot ``robots[q]``: ``(q, col, configuration, task)``."""
        ...

    def tbar(self, task: int) -> int:
        """Column of the completion time of ``task`` (raises without timing)."""
        ...

    def pos(self, task: int) -> int:
        """Column of the slot of ``task`` (raises without positions)."""
        ...

    def add_var(
        self, name: str, shape: tuple[int, ...], axes: tuple[str, ...], *, lo: int, hi: int
    ) -> IntArray:
        """New integer entries of ``x`` (labelled with the current requirement)."""
        ...

    def add_rows(
        self,
        name: str,
        rows: Sequence[tuple[Sequence[int] | IntArray, Sequence[int] | IntArray, float, float]],
        *,
        relax: bool = True,
        axes: tuple[str, ...] = ("cmd",),
        unit: int = 1,
    ) -> None:
        """Rows ``lo <= sum coef * x[col] <= hi``; ``relax`` rows carry the requirement (slack, cores).

        ``unit``: solver units per unit of violation (``scale`` for rows in
        scaled time or cost), so a slack costs its price per real unit.
        """
        ...

    def inexact(self) -> None:
        """Record that a coefficient had to be rounded (the model is no longer exact)."""
        ...


def _full(index: RequirementIndex, label: str) -> _FullIndex:
    for name in ("scheduled", "moves", "time_bound"):
        if not hasattr(index, name):
            raise RequirementFormError(
                f"{label}: this MILP formulation has no {name!r} quantity; use the 'exact' formulation"
            )
    return index  # type: ignore[return-value]


@dataclass(frozen=True)
class Requirement:
    """Base: a label, an optional slack price, and the translation methods.

    Subclasses override :meth:`milp` and/or :meth:`circuit`; the defaults
    raise :class:`RequirementFormError`.  The hooks' defaults are the
    conservative ones (the requirement may undo every speed-up), so a new
    subclass is correct without overriding them.
    """

    label: str
    slack: float | None = field(default=None, kw_only=True)

    # ------------------------------------------------------------ translations
    def milp(self, mb: ModelBuilder, index: RequirementIndex) -> None:
        """Append this requirement's rows to the MILP being built."""
        raise RequirementFormError(f"{self.label}: {type(self).__name__} has no MILP form")

    def circuit(self, index: CircuitIndex) -> None:
        """Append this requirement's rows to the circuit model being built."""
        raise RequirementFormError(f"{self.label}: {type(self).__name__} has no CP-SAT circuit form")

    # ------------------------------------------------------------------- hooks
    def needs_timing(self) -> bool:
        """The model must carry completion times."""
        return False

    def needs_positions(self, horizon: int) -> bool:
        """The circuit model must carry slot positions."""
        return False

    def precedences(self) -> tuple[tuple[int, int, float], ...]:
        """``(before, after, lag)`` couplings of completion times (the waiting robot idles)."""
        return ()

    def touched(self, m: int) -> NDArray[np.bool_]:
        """Tasks whose dominance this requirement can undo (default: all)."""
        return np.ones(m, dtype=bool)

    def blocked(self, n: int, m: int) -> NDArray[np.bool_]:
        """Robot-task pairs this requirement rules out (dominance counts the rest as able)."""
        return np.zeros((n, m), dtype=bool)

    def symmetric(self, n: int) -> bool:
        """The requirement treats identical robots alike (symmetry breaking stays valid)."""
        return False

    def fixed_zero(self, index: RequirementIndex) -> tuple[IntArray, IntArray]:
        """MILP columns a hard requirement rules out, and columns it fixes to one."""
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty


def supported_forms(req: Requirement) -> frozenset[str]:
    """Model kinds (``"milp"``, ``"circuit"``) ``req`` has a translation for."""
    out = set()
    if type(req).milp is not Requirement.milp:
        out.add("milp")
    if type(req).circuit is not Requirement.circuit:
        out.add("circuit")
    return frozenset(out)


def _arr(values: Sequence[int] | IntArray) -> IntArray:
    return np.asarray(values, dtype=np.int64).reshape(-1)


def _none_of(
    mb: ModelBuilder, name: str, pairs: int, q: IntArray, cols: IntArray, label: str, slack: float | None
) -> None:
    """One row per pair: the pair's columns sum to 0 (forbidden visits, excluded moves)."""
    mb.add_rows(name, (pairs,), ("pair",), [(q, cols, 1.0)], lo=0.0, hi=0.0, label=label, slack=slack)


def _check_range(
    label: str, n: int, m: int, robots: Sequence[int] | IntArray = (), tasks: Sequence[int] | IntArray = ()
) -> None:
    r, t = _arr(robots), _arr(tasks)
    if r.size and (r.min() < 0 or r.max() >= n):
        raise ValueError(f"{label}: robot index out of range 0..{n - 1}")
    if t.size and (t.min() < 0 or t.max() >= m):
        raise ValueError(f"{label}: task index out of range 0..{m - 1}")


# ---------------------------------------------------------------- thesis kinds


@dataclass(frozen=True)
class AssignReq(Requirement):
    """Task ``task`` is done by one of ``robots``: (5.26)-(5.28).

    Optionally within the robot's first ``within_first`` slots and by ``deadline``.
    """

    task: int = 0
    robots: tuple[int, ...] = ()
    within_first: int | None = None
    deadline: float | None = None

    def milp(self, mb: ModelBuilder, index: RequirementIndex) -> None:
        lab, sl = self.label, self.slack
        robots = np.array(self.robots, dtype=np.int64)
        _q, cols = index.visit(robots, np.full(robots.size, self.task), self.within_first)
        name = "(5.27)" if self.within_first else "(5.26)"
        mb.add_rows(
            name, (1,), ("cmd",), [(np.zeros_like(cols), cols, 1.0)], lo=1.0, hi=1.0, label=lab, slack=sl
        )
        if self.deadline is not None:
            col = index.completion(self.task)
            if col is None:
                raise ValueError(
                    f"{lab}: the model has no completion times; rebuild it with this requirement"
                )
            mb.add_rows("(5.28)", (1,), ("cmd",), [(0, col, 1.0)], hi=self.deadline, label=lab, slack=sl)

    def circuit(self, index: CircuitIndex) -> None:
        _check_range(self.label, index.n, index.m, self.robots, [self.task])
        p, s, j = index.p, index.scale, self.task
        ys = index.y(_arr(self.robots), np.full(len(self.robots), j, dtype=np.int64))
        within = None if self.within_first is None else max(1, int(self.within_first))
        if within is not None and within < p:
            ok = int(index.add_var("ok", (1,), ("cmd",), lo=0, hi=1)[0])
            pos = index.pos(j)
            index.add_rows(
                "(5.27)def",
                [
                    ([pos, ok], [1, p - within], -math.inf, p),
                    (np.r_[ok, ys], np.r_[1, -np.ones(ys.size, dtype=np.int64)], -math.inf, 0),
                ],
                relax=False,
            )
            index.add_rows("(5.27)", [([ok], [1], 1, 1)])
        else:
            index.add_rows("(5.26)", [(ys, np.ones(ys.size, dtype=np.int64), 1, 1)])
        if self.deadline is not None:
            dl = float(self.deadline) * s
            if abs(dl - round(dl)) > 1e-9 * max(1.0, abs(dl)):
                index.inexact()
            index.add_rows("(5.28)", [([index.tbar(j)], [1], -math.inf, float(np.rint(dl)))])

    def needs_timing(self) -> bool:
        return self.deadline is not None

    def needs_positions(self, horizon: int) -> bool:
        return self.within_first is not None and max(1, self.within_first) < horizon

    def touched(self, m: int) -> NDArray[np.bool_]:
        out = np.zeros(m, dtype=bool)
        if self.deadline is not None:
            out[self.task] = True
        return out

    def symmetric(self, n: int) -> bool:
        return len(set(self.robots)) == n

    def fixed_zero(self, index: RequirementIndex) -> tuple[IntArray, IntArray]:
        n = index.n
        robots = np.array(self.robots, dtype=np.int64)
        ok_cols = index.visit(robots, np.full(robots.size, self.task), self.within_first)[1]
        every = np.arange(n, dtype=np.int64)
        visits = index.visit(every, np.full(n, self.task), None)[1]
        zero = visits[~np.isin(visits, ok_cols)]  # the assigned visits are the task's only ones
        one = np.zeros(0, dtype=np.int64)
        sched = getattr(index, "scheduled", None)
        if sched is not None:
            one = sched(np.array([self.task], dtype=np.int64))
        return zero, one


@dataclass(frozen=True)
class ForbidReq(Requirement):
    """Robot ``robots[q]`` must not do task ``tasks[q]``: (5.29)/(5.30)."""

    robots: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    tasks: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def milp(self, mb: ModelBuilder, index: RequirementIndex) -> None:
        q, cols = index.visit(self.robots, self.tasks, None)
        _none_of(mb, "(5.29)", self.robots.size, q, cols, self.label, self.slack)

    def circuit(self, index: CircuitIndex) -> None:
        _check_range(self.label, index.n, index.m, self.robots, self.tasks)
        ys = index.y(_arr(self.robots), _arr(self.tasks))
        index.add_rows("(5.29)", [([int(yy)], [1], 0, 0) for yy in ys], axes=("pair",))

    def touched(self, m: int) -> NDArray[np.bool_]:
        out = np.zeros(m, dtype=bool)
        out[np.asarray(self.tasks, dtype=np.int64)] = True
        return out

    def blocked(self, n: int, m: int) -> NDArray[np.bool_]:
        out = np.zeros((n, m), dtype=bool)
        out[np.asarray(self.robots, dtype=np.int64), np.asarray(self.tasks, dtype=np.int64)] = True
        return out

    def fixed_zero(self, index: RequirementIndex) -> tuple[IntArray, IntArray]:
        return index.visit(self.robots, self.tasks, None)[1], np.zeros(0, dtype=np.int64)


@dataclass(frozen=True)
class GroupReq(Requirement):
    """One robot takes at least ``min_tasks`` of ``tasks``: (5.32)-(5.33)."""

    tasks: tuple[int, ...] = ()
    min_tasks: int = 1

    def milp(self, mb: ModelBuilder, index: RequirementIndex) -> None:
        n = index.n
        lab, sl = self.label, self.slack
        robots = np.arange(n, dtype=np.int64)
        g = mb.add_cols("g", (n,), ("i",), ub=1.0, integer=True)
        mb.add_rows(
            "(5.33)",
            (1,),
            ("cmd",),
            [(np.zeros(n, dtype=np.int64), g, 1.0)],
            lo=1.0,
            hi=1.0,
            label=lab,
            slack=sl,
        )
        q, cols = index.group_count(robots, self.tasks)
        mb.add_rows(
            "(5.32)",
            (n,),
            ("i",),
            [(q, cols, 1.0), (robots, g, -float(self.min_tasks))],
            lo=0.0,
            label=lab,
            slack=sl,
        )

    def circuit(self, index: CircuitIndex) -> None:
        _check_range(self.label, index.n, index.m, (), self.tasks)
        n = index.n
        g = index.add_var("g", (n,), ("i",), lo=0, hi=1)
        index.add_rows("(5.33)", [(g, np.ones(n, dtype=np.int64), 1, 1)])
        J = _arr(self.tasks)
        index.add_rows(
            "(5.32)",
            [
                (
                    np.r_[index.y(np.full(J.size, i, dtype=np.int64), J), g[i]],
                    np.r_[np.ones(J.size, dtype=np.int64), -self.min_tasks],
                    0,
                    math.inf,
                )
                for i in range(n)
            ],
            axes=("i",),
        )

    def touched(self, m: int) -> NDArray[np.bool_]:
        return np.zeros(m, dtype=bool)  # counts only grow when a task is appended

    def symmetric(self, n: int) -> bool:
        return True


@dataclass(frozen=True)
class ExcludeReq(Requirement):
    """Robot ``robots[q]`` never does ``b[q]`` right after ``a[q]``: (5.34)."""

    robots: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    a: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    b: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def milp(self, mb: ModelBuilder, index: RequirementIndex) -> None:
        q, cols = index.arc(self.robots, self.a, self.b)
        _none_of(mb, "(5.34)", self.robots.size, q, cols, self.label, self.slack)

    def circuit(self, index: CircuitIndex) -> None:
        _check_range(self.label, index.n, index.m, self.robots, np.r_[_arr(self.a), _arr(self.b)])
        out: list[tuple[Sequence[int], Sequence[int], float, float]] = []
        for i, a, b in zip(_arr(self.robots), _arr(self.a), _arr(self.b), strict=True):
            k = index.arc(int(i), int(a), int(b))
            out.append(([] if k is None else [k], [] if k is None else [1], 0, 0))
        index.add_rows("(5.34)", out, axes=("pair",))

    def touched(self, m: int) -> NDArray[np.bool_]:
        out = np.zeros(m, dtype=bool)
        out[np.asarray(self.b, dtype=np.int64)] = True
        return out

    def blocked(self, n: int, m: int) -> NDArray[np.bool_]:
        out = np.zeros((n, m), dtype=bool)
        out[np.asarray(self.robots, dtype=np.int64), np.asarray(self.b, dtype=np.int64)] = True
        return out

    def fixed_zero(self, index: RequirementIndex) -> tuple[IntArray, IntArray]:
        return index.arc(self.robots, self.a, self.b)[1], np.zeros(0, dtype=np.int64)


# ------------------------------------------------------------------- new kinds


@dataclass(frozen=True)
class PrecedeReq(Requirement):
    """If ``after`` is scheduled, so is ``before``, and ``after`` completes ``lag`` after it: (P1)-(P2)."""

    before: int = 0
    after: int = 0
    lag: float = 0.0

    def milp(self, mb: ModelBuilder, index: RequirementIndex) -> None:
        full = _full(index, self.label)
        _check_range(self.label, full.n, full.m, (), [self.before, self.after])
        va, vb = full.scheduled(np.array([self.before, self.after], dtype=np.int64))
        mb.add_rows(
            "(P1)", (1,), ("cmd",), [(0, vb, 1.0), (0, va, -1.0)], hi=0.0, label=self.label, slack=self.slack
        )
        ta, tb = full.completion(self.before), full.completion(self.after)
        if ta is None or tb is None:
            raise ValueError(
                f"{self.label}: the model has no completion times; rebuild it with this requirement"
            )
        big = full.time_bound() + self.lag
        # tb - ta >= lag - M (2 - va - vb)  <=>  tb - ta - M va - M vb >= lag - 2M
        mb.add_rows(
            "(P2)",
            (1,),
            ("cmd",),
            [(0, tb, 1.0), (0, ta, -1.0), (0, va, -big), (0, vb, -big)],
            lo=self.lag - 2 * big,
            label=self.label,
        )

    def circuit(self, index: CircuitIndex) -> None:
        # the completion-time coupling is structural (formulations.circuit reads precedences())
        _check_range(self.label, index.n, index.m, (), [self.before, self.after])
        va, vb = (int(c) for c in index.v(np.array([self.before, self.after], dtype=np.int64)))
        index.add_rows("(P1)", [([vb, va], [1, -1], -math.inf, 0)])

    def needs_timing(self) -> bool:
        return True

    def precedences(self) -> tuple[tuple[int, int, float], ...]:
        return ((self.before, self.after, float(self.lag)),)

    def touched(self, m: int) -> NDArray[np.bool_]:
        # appending `after` may break (P1).  `before` stays dominant: in a plan without it `after`
        # is unscheduled (P1), so appending `before` delays no one
        out = np.zeros(m, dtype=bool)
        out[self.after] = True
        return out

    def symmetric(self, n: int) -> bool:
        return True


@dataclass(frozen=True)
class SameRobotReq(Requirement):
    """The scheduled tasks of ``tasks`` are all on one robot: (S1)-(S2)."""

    tasks: tuple[int, ...] = ()

    def milp(self, mb: ModelBuilder, index: RequirementIndex) -> None:
        n = index.n
        J = _arr(self.tasks)
        g = mb.add_cols("g", (n,), ("i",), ub=1.0, integer=True)
        mb.add_rows("(S1)", (1,), ("cmd",), [(np.zeros(n, dtype=np.int64), g, 1.0)], hi=1.0, label=self.label)
        rr = np.repeat(np.arange(n, dtype=np.int64), J.size)
        q, cols = index.visit(rr, np.tile(J, n), None)
        rows = np.arange(rr.size, dtype=np.int64)
        mb.add_rows(
            "(S2)",
            (rr.size,),
            ("i_j",),
            [(q, cols, 1.0), (rows, g[rr], -1.0)],
            hi=0.0,
            label=self.label,
            slack=self.slack,
        )

    def circuit(self, index: CircuitIndex) -> None:
        _check_range(self.label, index.n, index.m, (), self.tasks)
        n = index.n
        J = _arr(self.tasks)
        g = index.add_var("g", (n,), ("i",), lo=0, hi=1)
        index.add_rows("(S1)", [(g, np.ones(n, dtype=np.int64), -math.inf, 1)], relax=False)
        rows = []
        for i in range(n):
            for y in index.y(np.full(J.size, i, dtype=np.int64), J):
                rows.append(([int(y), int(g[i])], [1, -1], -math.inf, 0))
        index.add_rows("(S2)", rows, axes=("i_j",))

    def touched(self, m: int) -> NDArray[np.bool_]:
        out = np.zeros(m, dtype=bool)
        out[list(self.tasks)] = True
        return out

    def symmetric(self, n: int) -> bool:
        return True


@dataclass(frozen=True)
class DifferentRobotsReq(Requirement):
    """No robot does two tasks of ``tasks``: (D1)."""

    tasks: tuple[int, ...] = ()

    def milp(self, mb: ModelBuilder, index: RequirementIndex) -> None:
        n = index.n
        J = _arr(self.tasks)
        rr = np.repeat(np.arange(n, dtype=np.int64), J.size)
        q, cols = index.visit(rr, np.tile(J, n), None)
        mb.add_rows("(D1)", (n,), ("i",), [(rr[q], cols, 1.0)], hi=1.0, label=self.label, slack=self.slack)

    def circuit(self, index: CircuitIndex) -> None:
        _check_range(self.label, index.n, index.m, (), self.tasks)
        J = _arr(self.tasks)
        rows = [
            (index.y(np.full(J.size, i, dtype=np.int64), J), np.ones(J.size, dtype=np.int64), -math.inf, 1)
            for i in range(index.n)
        ]
        index.add_rows("(D1)", rows, axes=("i",))

    def touched(self, m: int) -> NDArray[np.bool_]:
        out = np.zeros(m, dtype=bool)
        out[list(self.tasks)] = True
        return out

    def symmetric(self, n: int) -> bool:
        return True


@dataclass(frozen=True)
class RouteLimitReq(Requirement):
    """Each robot of ``robots`` travels at most ``max_cost`` and ends by ``max_time``: (R1)-(R3).

    ``costs`` (shape ``(n, m + 1, m)``, like ``K``) measures the travel; ``None``
    uses the model's own costs.
    """

    robots: tuple[int, ...] = ()
    max_cost: float | None = None
    max_time: float | None = None
    costs: FloatArray | None = None

    def _travel(
        self, K: FloatArray, q: IntArray, conf: IntArray, task: IntArray, robots: IntArray
    ) -> FloatArray:
        C = K if self.costs is None else self.costs
        vals = np.asarray(C, dtype=np.float64)[robots[q], conf, task]
        return np.where(np.isfinite(vals), vals, 0.0)

    def milp(self, mb: ModelBuilder, index: RequirementIndex) -> None:
        full = _full(index, self.label)
        robots = _arr(self.robots)
        _check_range(self.label, full.n, full.m, robots)
        R = robots.size
        if self.max_cost is not None:
            q, cols, conf, task = full.moves(robots)
            K = getattr(full, "K", None)
            coef = self._travel(
                K if K is not None else np.zeros((full.n, full.m + 1, full.m)), q, conf, task, robots
            )
            mb.add_rows(
                "(R1)",
                (R,),
                ("i",),
                [(q, cols, coef)],
                hi=float(self.max_cost),
                label=self.label,
                slack=self.slack,
            )
        if self.max_time is not None:
            m = full.m
            t_hi = full.time_bound()
            rr = np.repeat(np.arange(R, dtype=np.int64), m)
            jj = np.tile(np.arange(m, dtype=np.int64), R)
            q, cols = full.visit(robots[rr], jj, None)
            tb = [full.completion(int(j)) for j in range(m)]
            if m and any(t is None for t in tb):
                raise ValueError(
                    f"{self.label}: the model has no completion times; rebuild it with this requirement"
                )
            tcols = np.array([t for t in tb if t is not None], dtype=np.int64)
            rows = np.arange(rr.size, dtype=np.int64)
            if self.slack is None:  # hard: tbar_j <= T + (T_hi - T)(1 - x_ij), tighter than through e_i
                big = max(t_hi - float(self.max_time), 0.0)
                mb.add_rows(
                    "(R3)",
                    (rr.size,),
                    ("i_j",),
                    [(rows, tcols[jj] if m else rows, 1.0), (q, cols, big)],
                    hi=float(self.max_time) + big,
                    label=self.label,
                )
                return
            end = mb.add_cols("end", (R,), ("i",), lb=-np.inf, ub=np.inf)
            # e_i - tbar_j - T_hi x_ij >= -T_hi
            mb.add_rows(
                "(R2)",
                (rr.size,),
                ("i_j",),
                [(rows, end[rr], 1.0), (rows, tcols[jj] if m else rows, -1.0), (q, cols, -t_hi)],
                lo=-t_hi,
                label=self.label,
            )
            mb.add_rows(
                "(R3)",
                (R,),
                ("i",),
                [(np.arange(R), end, 1.0)],
                hi=float(self.max_time),
                label=self.label,
                slack=self.slack,
            )

    def circuit(self, index: CircuitIndex) -> None:
        robots = _arr(self.robots)
        _check_range(self.label, index.n, index.m, robots)
        s = index.scale
        if self.max_cost is not None:
            rows = []
            for i in robots.tolist():
                _q, cols, conf, task = index.moves(np.array([i], dtype=np.int64))
                C = self.costs if self.costs is not None else getattr(index, "K", None)
                if C is None:
                    raise ValueError(f"{self.label}: the circuit form needs the route limit's costs")
                vals = np.asarray(C, dtype=np.float64)[i, conf, task] * s
                vals = np.where(np.isfinite(vals), vals, 0.0)
                if not np.allclose(
                    vals, np.rint(vals), rtol=0, atol=1e-9 * max(1.0, float(np.abs(vals).max(initial=0)))
                ):
                    index.inexact()
                rows.append(
                    (
                        cols,
                        np.rint(vals).astype(np.int64),
                        -math.inf,
                        float(np.floor(self.max_cost * s + 1e-9)),
                    )
                )
            index.add_rows("(R1)", rows, axes=("i",), unit=s)
        if self.max_time is not None:
            m, t_hi = index.m, index.t_hi
            R = robots.size
            end = index.add_var("end", (R,), ("i",), lo=0, hi=t_hi)
            rows2: list[tuple[Any, Any, float, float]] = []
            for k, i in enumerate(robots.tolist()):
                for j in range(m):
                    y = index.y(np.array([i], dtype=np.int64), np.array([j], dtype=np.int64))
                    rows2.append(([int(end[k]), index.tbar(j), int(y[0])], [1, -1, -t_hi], -t_hi, math.inf))
            index.add_rows("(R2)", rows2, relax=False, axes=("i_j",))
            tt = self.max_time * s
            if abs(tt - round(tt)) > 1e-9 * max(1.0, abs(tt)):
                index.inexact()
            index.add_rows(
                "(R3)",
                [([int(end[k])], [1], -math.inf, float(np.floor(tt + 1e-9))) for k in range(R)],
                axes=("i",),
                unit=s,
            )

    def needs_timing(self) -> bool:
        return self.max_time is not None

    def symmetric(self, n: int) -> bool:
        return len(set(self.robots)) == n and self.costs is None


@dataclass(frozen=True)
class Term:
    """One term of a :class:`LinearReq` row: ``coef`` times a quantity.

    ``quantity`` is ``"visit"`` (robot ``robot`` does ``task``, 0/1),
    ``"arc"`` (robot ``robot`` does ``task`` right after ``after``),
    ``"scheduled"`` (``task`` is scheduled, 0/1) or ``"completion"`` (the
    completion time of ``task``).
    """

    quantity: str
    task: int
    coef: float = 1.0
    robot: int | None = None
    after: int | None = None

    def __post_init__(self) -> None:
        if self.quantity not in ("visit", "arc", "scheduled", "completion"):
            raise ValueError(f"Term.quantity: unknown quantity {self.quantity!r}")
        if self.quantity in ("visit", "arc") and self.robot is None:
            raise ValueError(f"Term.robot: a {self.quantity} term needs a robot")
        if self.quantity == "arc" and self.after is None:
            raise ValueError("Term.after: an arc term needs the task it follows")


@dataclass(frozen=True)
class LinearReq(Requirement):
    """Linear rows ``lo <= sum of terms <= hi`` over model quantities.

    The generic requirement: a user-defined constraint that can say what it
    means as linear rows gets the MILP (exact) and CP-SAT (circuit) forms at
    once.  In the circuit form coefficients must be integers (a completion
    term counts ``1/scale`` time units, handled here).
    """

    rows: tuple[tuple[tuple[Term, ...], float, float], ...] = ()

    def needs_timing(self) -> bool:
        return any(t.quantity == "completion" for terms, _, _ in self.rows for t in terms)

    def milp(self, mb: ModelBuilder, index: RequirementIndex) -> None:
        R = len(self.rows)
        rr: list[IntArray] = []
        cc: list[IntArray] = []
        vv: list[FloatArray] = []
        for r, (terms, _lo, _hi) in enumerate(self.rows):
            for t in terms:
                if t.quantity == "visit":
                    q, cols = index.visit(
                        np.array([t.robot], dtype=np.int64), np.array([t.task], dtype=np.int64), None
                    )
                elif t.quantity == "arc":
                    q, cols = index.arc(
                        np.array([t.robot], dtype=np.int64),
                        np.array([t.after], dtype=np.int64),
                        np.array([t.task], dtype=np.int64),
                    )
                elif t.quantity == "scheduled":
                    cols = _full(index, self.label).scheduled(np.array([t.task], dtype=np.int64))
                else:
                    col = index.completion(t.task)
                    if col is None:
                        raise ValueError(f"{self.label}: the model has no completion times")
                    cols = np.array([col], dtype=np.int64)
                rr.append(np.full(cols.size, r, dtype=np.int64))
                cc.append(np.asarray(cols, dtype=np.int64))
                vv.append(np.full(cols.size, float(t.coef)))
        terms_out = [(np.concatenate(rr), np.concatenate(cc), np.concatenate(vv))] if rr else []
        mb.add_rows(
            "(U)",
            (R,),
            ("row",),
            terms_out,
            lo=np.array([lo for _, lo, _ in self.rows], dtype=np.float64),
            hi=np.array([hi for _, _, hi in self.rows], dtype=np.float64),
            label=self.label,
            slack=self.slack,
        )

    def circuit(self, index: CircuitIndex) -> None:
        s = index.scale
        out = []
        timed = self.needs_timing()
        mult = s if timed else 1  # one unit for the whole block: every row in 1/scale when any is timed
        for terms, lo, hi in self.rows:
            cols: list[int] = []
            coefs: list[float] = []
            for t in terms:
                if t.quantity == "visit":
                    col = int(
                        index.y(np.array([t.robot], dtype=np.int64), np.array([t.task], dtype=np.int64))[0]
                    )
                    c = t.coef * mult
                elif t.quantity == "arc":
                    k = index.arc(int(t.robot or 0), int(t.after if t.after is not None else -1), t.task)
                    if k is None:
                        continue
                    col, c = k, t.coef * mult
                elif t.quantity == "scheduled":
                    col, c = int(index.v(np.array([t.task], dtype=np.int64))[0]), t.coef * mult
                else:
                    col, c = index.tbar(t.task), t.coef  # tbar already counts 1/scale units
                cols.append(col)
                coefs.append(c)
            if any(abs(c - round(c)) > 1e-9 for c in coefs):
                raise RequirementFormError(f"{self.label}: the circuit form needs integer coefficients")
            out.append((cols, [round(c) for c in coefs], lo * mult, hi * mult))
        index.add_rows("(U)", out, axes=("row",), unit=mult)


# ---------------------------------------------------------------- the builders


def apply_requirements(
    model: MilpModel, requirements: Sequence[Requirement], index: RequirementIndex, n: int
) -> MilpModel:
    """Append the rows (and columns) of ``requirements`` to ``model``.

    Each requirement writes its own rows (:meth:`Requirement.milp`); row
    blocks are named by the equation and labelled with the requirement's label.
    """
    if not requirements:
        return model
    mb = ModelBuilder(base=model)
    for req in requirements:
        req.milp(mb, index)
    return mb.build()


def touched_tasks(requirements: Sequence[Requirement], m: int) -> NDArray[np.bool_]:
    """Tasks whose dominance (:func:`dominant_tasks`) ``requirements`` can undo.

    The union of :meth:`Requirement.touched`: forbidden visits, excluded moves
    into a task, command deadlines, the later task of a precedence, the tasks
    of same-robot and different-robot sets, and every task for a requirement
    that does not say (a route limit, a user's requirement).
    """
    out = np.zeros(m, dtype=bool)
    for req in requirements:
        out |= _touched(req, m)
    return out


def _touched(req: Requirement, m: int, n: int = 0) -> NDArray[np.bool_]:
    """``req.touched(m)``; an index past the arrays is refused as the translations refuse it."""
    try:
        return req.touched(m)
    except IndexError:
        raise _out_of_range(req, n, m) from None


def _blocked(req: Requirement, n: int, m: int) -> NDArray[np.bool_]:
    """``req.blocked(n, m)``; an index past the arrays is refused as the translations refuse it."""
    try:
        return req.blocked(n, m)
    except IndexError:
        raise _out_of_range(req, n, m) from None


def _out_of_range(req: Requirement, n: int, m: int) -> ValueError:
    robots = f"robots 0..{n - 1}, " if n else ""
    return ValueError(f"{req.label}: index out of range ({robots}tasks 0..{m - 1})")


def precedence_arrays(requirements: Sequence[Requirement]) -> tuple[IntArray, IntArray, FloatArray]:
    """``(before, after, lag)`` of every completion-time coupling among ``requirements``."""
    pairs = [pr for req in requirements for pr in req.precedences()]
    return (
        np.array([a for a, _, _ in pairs], dtype=np.int64),
        np.array([b for _, b, _ in pairs], dtype=np.int64),
        np.array([lag for _, _, lag in pairs], dtype=np.float64),
    )


def dominant_tasks(
    data: ProblemArrays,
    requirements: Sequence[Requirement] = (),
    reach: NDArray[np.bool_] | None = None,
) -> NDArray[np.bool_]:
    r"""Tasks that some optimal plan schedules, so ``v_b = 1`` may be fixed.

    Task ``b`` is dominant when no lateness is estimated anywhere (no task
    with a finite ``t_max`` is charged, so a route's end matters to no other
    task), ``b`` has no hard deadline and no requirement touches it
    (:func:`touched_tasks`), and at least :math:`\lceil m / p \rceil` robots
    are *able* to append it: no requirement blocks ``b`` for them, and from
    every configuration a route of theirs can end in (the start, or after a
    task they can reach) the move to ``b`` is possible and costs, with the
    longest possible wait for ``t_min``, at most its revenue.

    Proof: take any feasible plan that leaves ``b`` out.  If an able robot
    has fewer than ``p`` tasks, appending ``b`` to its route keeps every
    constraint (its cap, every untouching requirement: counts only grow, no
    other task's time changes) and does not raise the objective.  Otherwise
    the able robots carry at least ``m`` tasks between them, which leaves no
    room for ``b`` being unscheduled.  Repeating for every dominant task
    gives a plan at least as good that schedules them all, so fixing them
    keeps an optimum (and feasibility).

    Parameters
    ----------
    data : ProblemArrays
        The problem.
    requirements : sequence of Requirement
        Hard or relaxed supervisor requirements (both count).
    reach : ndarray of bool, shape (n, m), optional
        Tasks each robot can reach within ``p`` moves (default: all), which
        limits the configurations a route can end in.

    Returns
    -------
    ndarray of bool, shape (m,)
        The dominant tasks.
    """
    n, m, p = data.n, data.m, data.horizon
    if m == 0 or (data.alpha_late > 0 and bool(np.isfinite(data.t_max).any())):
        return np.zeros(m, dtype=bool)
    skip = data.hard_deadline & np.isfinite(data.t_max)
    blocked = np.zeros((n, m), dtype=bool)
    for req in requirements:
        mine = _blocked(req, n, m)
        blocked |= mine
        # a task a requirement only blocks for some robots is handled through ``able`` below
        skip |= _touched(req, m, n) & ~mine.any(axis=0)
    ends = (
        np.ones((n, m + 1), dtype=bool)
        if reach is None
        else np.concatenate([np.ones((n, 1), dtype=bool), np.asarray(reach, dtype=bool)], axis=1)
    )
    with np.errstate(invalid="ignore"):
        wait = np.maximum(0.0, data.t_min[None, None, :] - data.t_now - data.E)
        worst = data.K + data.alpha_idle * wait
    cheap = data.possible & (worst <= data.revenue[None, None, :])
    # a route ending in b itself is irrelevant (b is scheduled then)
    cheap[:, 1:, :] |= np.eye(m, dtype=bool)[None]
    fine = cheap | ~ends[:, :, None]
    able = fine.all(axis=1) & ~blocked
    out: NDArray[np.bool_] = ~skip & (able.sum(axis=0) * p >= m)
    return out
