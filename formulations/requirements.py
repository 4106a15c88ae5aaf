r"""Index-level requirements that supervisor commands add to a formulation.

Each requirement becomes a labelled block of rows (and, for a group, its
binary columns) in whichever formulation builds it; the label is the
command's, so an infeasible subsystem can be named in the supervisor's words.
With ``slack`` set, every row of the requirement gets a non-negative slack
column in each direction with that cost per unit of violation.

Thesis equations (5.3.4, "Human Supervision"):

- (5.26) assign: :math:`\sum_{i \in R'} x_{ij} = 1`;
- (5.27) within the first N slots: :math:`\sum_{i \in R'} \sum_{k=1}^{N} y_{ijk} = 1`;
- (5.28) deadline: :math:`\bar t_j \le t_{j\max}`;
- (5.29)/(5.30) forbid / interrupt: :math:`x_{ij} = 0`;
- (5.32)-(5.33) group: :math:`k g_i \le \sum_{j_1, j_2 \in J} z_{i j_1 j_2}`,
  :math:`\sum_i g_i = 1` (the exact formulation counts tasks instead:
  :math:`k g_i \le \sum_{j \in J} x_{ij}`, since (5.32) counts transitions);
- (5.34) exclude: :math:`z_{i j_1 j_2} = 0`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from formulations.model import MilpModel, ModelBuilder, ProblemArrays

__all__ = [
    "AssignReq",
    "ExcludeReq",
    "ForbidReq",
    "GroupReq",
    "Requirement",
    "RequirementIndex",
    "apply_requirements",
    "dominant_tasks",
    "touched_tasks",
]

IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class Requirement:
    """Base: a label and an optional slack penalty."""

    label: str
    slack: float | None = field(default=None, kw_only=True)


@dataclass(frozen=True)
class AssignReq(Requirement):
    """Task ``task`` is done by one of ``robots``: (5.26)-(5.28).

    Optionally within the robot's first ``within_first`` slots and by ``deadline``.
    """

    task: int = 0
    robots: tuple[int, ...] = ()
    within_first: int | None = None
    deadline: float | None = None


@dataclass(frozen=True)
class ForbidReq(Requirement):
    """Robot ``robots[q]`` must not do task ``tasks[q]``: (5.29)/(5.30)."""

    robots: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    tasks: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


@dataclass(frozen=True)
class GroupReq(Requirement):
    """One robot takes at least ``min_tasks`` of ``tasks``: (5.32)-(5.33)."""

    tasks: tuple[int, ...] = ()
    min_tasks: int = 1


@dataclass(frozen=True)
class ExcludeReq(Requirement):
    """Robot ``robots[q]`` never does ``b[q]`` right after ``a[q]``: (5.34)."""

    robots: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    a: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    b: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


class RequirementIndex(Protocol):
    """How a formulation expresses the quantities requirements talk about.

    Every method is vectorized over "pairs" ``q``: it returns ``(q, col)``
    arrays whose per-``q`` column sums equal the quantity.
    """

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


def _none_of(
    mb: ModelBuilder, name: str, pairs: int, q: IntArray, cols: IntArray, label: str, slack: float | None
) -> None:
    """One row per pair: the pair's columns sum to 0 (forbidden visits, excluded moves)."""
    mb.add_rows(name, (pairs,), ("pair",), [(q, cols, 1.0)], lo=0.0, hi=0.0, label=label, slack=slack)


def apply_requirements(
    model: MilpModel, requirements: Sequence[Requirement], index: RequirementIndex, n: int
) -> MilpModel:
    """Append the rows (and columns) of ``requirements`` to ``model``.

    Row blocks are named by the thesis equation and labelled with the
    requirement's label.
    """
    if not requirements:
        return model
    mb = ModelBuilder(base=model)
    for req in requirements:
        lab, sl = req.label, req.slack
        if isinstance(req, AssignReq):
            robots = np.array(req.robots, dtype=np.int64)
            q, cols = index.visit(robots, np.full(robots.size, req.task), req.within_first)
            name = "(5.27)" if req.within_first else "(5.26)"
            mb.add_rows(
                name,
                (1,),
                ("cmd",),
                [(np.zeros_like(cols), cols, 1.0)],
                lo=1.0,
                hi=1.0,
                label=lab,
                slack=sl,
            )
            if req.deadline is not None:
                col = index.completion(req.task)
                if col is None:
                    raise ValueError(
                        f"{lab}: the model has no completion times; rebuild it with this requirement"
                    )
                mb.add_rows("(5.28)", (1,), ("cmd",), [(0, col, 1.0)], hi=req.deadline, label=lab, slack=sl)
        elif isinstance(req, ForbidReq):
            q, cols = index.visit(req.robots, req.tasks, None)
            _none_of(mb, "(5.29)", req.robots.size, q, cols, lab, sl)
        elif isinstance(req, GroupReq):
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
            q, cols = index.group_count(robots, req.tasks)
            mb.add_rows(
                "(5.32)",
                (n,),
                ("i",),
                [(q, cols, 1.0), (robots, g, -float(req.min_tasks))],
                lo=0.0,
                label=lab,
                slack=sl,
            )
        elif isinstance(req, ExcludeReq):
            q, cols = index.arc(req.robots, req.a, req.b)
            _none_of(mb, "(5.34)", req.robots.size, q, cols, lab, sl)
        else:  # pragma: no cover - guarded by the type
            raise TypeError(f"unknown requirement {type(req).__name__}")
    return mb.build()


def touched_tasks(requirements: Sequence[Requirement], m: int) -> NDArray[np.bool_]:
    """Tasks whose dominance (:func:`dominant_tasks`) ``requirements`` can undo.

    Forbidden visits, excluded moves into a task and command deadlines on a
    task; other requirements never make appending a task at a route's end
    worse.
    """
    out = np.zeros(m, dtype=bool)
    for req in requirements:
        if isinstance(req, ForbidReq):
            out[np.asarray(req.tasks, dtype=np.int64)] = True
        elif isinstance(req, ExcludeReq):
            out[np.asarray(req.b, dtype=np.int64)] = True
        elif isinstance(req, AssignReq) and req.deadline is not None:
            out[req.task] = True
    return out


def dominant_tasks(
    data: ProblemArrays,
    requirements: Sequence[Requirement] = (),
    reach: NDArray[np.bool_] | None = None,
) -> NDArray[np.bool_]:
    r"""Tasks that some optimal plan schedules, so ``v_b = 1`` may be fixed.

    Task ``b`` is dominant when no lateness is estimated anywhere (no task
    with a finite ``t_max`` is charged, so a route's end matters to no other
    task), ``b`` has no hard deadline and no command deadline, and at least
    :math:`\lceil m / p \rceil` robots are *able* to append it: no command
    forbids ``b`` to them or excludes a move into ``b``, and from every
    configuration a route of theirs can end in (the start, or after a task
    they can reach) the move to ``b`` is possible and costs, with the longest
    possible wait for ``t_min``, at most its revenue.

    Proof: take any feasible plan that leaves ``b`` out.  If an able robot
    has fewer than ``p`` tasks, appending ``b`` to its route keeps every
    constraint (its cap, every command: counts only grow, no other task's
    time changes) and does not raise the objective.  Otherwise the able
    robots carry at least ``m`` tasks between them, which leaves no room for
    ``b`` being unscheduled.  Repeating for every dominant task gives a plan
    at least as good that schedules them all, so fixing them keeps an
    optimum (and feasibility).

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
        if isinstance(req, ForbidReq):
            blocked[np.asarray(req.robots, dtype=np.int64), np.asarray(req.tasks, dtype=np.int64)] = True
        elif isinstance(req, ExcludeReq):
            blocked[np.asarray(req.robots, dtype=np.int64), np.asarray(req.b, dtype=np.int64)] = True
    skip |= touched_tasks([r for r in requirements if isinstance(r, AssignReq)], m)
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
