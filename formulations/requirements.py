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

from formulations.model import MilpModel, ModelBuilder

__all__ = [
    "AssignReq",
    "ExcludeReq",
    "ForbidReq",
    "GroupReq",
    "Requirement",
    "RequirementIndex",
    "apply_requirements",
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
