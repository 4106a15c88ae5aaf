"""Instantaneous task allocators: one task per robot from an (n, m) cost matrix.

Every allocator takes the (modified) costs of :func:`tasking.allocation.modifiers.modify_costs`
and returns an :class:`Assignment`: robot ``i`` gets task ``tasks[i]`` or
``-1``, each task goes to at most one robot, and **no allocator ever
assigns a pair of infinite cost**.  That is the only assumption thesis
5.3.3 makes on the task-allocation method, so the same command log steers
any of them unchanged.

=============  =============================================================
name           method
=============  =============================================================
``greedy``     repeatedly the globally cheapest finite (robot, task) pair;
               ties: lower robot index, then lower task index.
``hungarian``  optimal: among the matchings of finite pairs with the most
               pairs, one of least total cost (scipy's
               ``linear_sum_assignment``; ``inf`` is replaced by a large
               finite value only inside the solver call, and any such pair
               is dropped from its answer).
``auction``    market-based sequential single-item auction: the tasks are
               auctioned one at a time, cheapest first (by the lowest bid
               at the opening, ties by task index); every robot still
               without a task bids its cost, the lowest finite bid wins
               (ties: lower robot index).
``priority``   the role allocation of thesis 7.4.4
               (:class:`PriorityRoles`): roles in priority order, each to
               the cheapest remaining robot, with hysteresis and a minimum
               hold time; stateful, with an injected clock.
=============  =============================================================

"Optimal" here means maximum cardinality first: with costs > 0 the least
total cost of an unconstrained partial assignment would be to assign
nothing, so the ``hungarian`` allocator (like scipy's rectangular
``linear_sum_assignment``) assigns as many robots as the finite pairs allow
and minimises the total cost among those assignments.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

__all__ = [
    "ALLOCATOR_NAMES",
    "Allocator",
    "Assignment",
    "Auction",
    "Greedy",
    "Hungarian",
    "PriorityRoles",
    "RoleState",
    "RoleStep",
    "check_costs",
    "get_allocator",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def check_costs(costs: ArrayLike, name: str = "costs") -> FloatArray:
    """Validate an allocator's input: a 2-D float array of costs ``>= 0`` or ``inf``.

    Raises
    ------
    ValueError
        Not 2-D, or a NaN or negative entry (the message names the cell).
    """
    try:
        C = np.asarray(costs, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a numeric (n, m) array") from None
    if C.ndim != 2:
        raise ValueError(f"{name}: must be a 2-D (n, m) array, got {C.ndim} dimension(s)")
    if C.size and not C.min() >= 0:  # NaN makes the comparison false
        i, j = (int(v) for v in np.argwhere(~(C >= 0))[0])
        v = float(C[i, j])
        raise ValueError(f"{name}[{i}][{j}]: " + ("is NaN" if math.isnan(v) else f"is negative ({v:g})"))
    return C


@dataclass(frozen=True, eq=False)
class Assignment:
    """One task (or none) per robot.

    Parameters
    ----------
    tasks : array_like of int, shape (n,)
        ``tasks[i]`` is the task index of robot ``i``, ``-1`` for none; a
        task appears at most once.  Stored read-only.
    """

    tasks: IntArray

    def __post_init__(self) -> None:
        t = np.array(self.tasks, dtype=np.int64).reshape(-1)
        if t.size and t.min() < -1:
            raise ValueError(f"tasks[{int(np.argmin(t))}]: must be a task index or -1, got {int(t.min())}")
        taken = t[t >= 0]
        if np.unique(taken).size != taken.size:
            dup = int(taken[np.flatnonzero(np.bincount(taken) > 1)[0]]) if taken.size else -1
            raise ValueError(f"tasks: task {dup} is assigned to more than one robot")
        t.setflags(write=False)
        object.__setattr__(self, "tasks", t)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Assignment):
            return NotImplemented
        return bool(np.array_equal(self.tasks, other.tasks))

    def __hash__(self) -> int:
        return hash(self.tasks.tobytes())

    @classmethod
    def none(cls, n: int) -> Assignment:
        """No robot assigned."""
        return cls(np.full(n, -1, dtype=np.int64))

    @property
    def n(self) -> int:
        """Number of robots."""
        return int(self.tasks.size)

    @property
    def count(self) -> int:
        """Number of robots with a task."""
        return int((self.tasks >= 0).sum())

    def pairs(self) -> list[tuple[int, int]]:
        """The (robot, task) pairs, by robot index."""
        return [(int(i), int(self.tasks[i])) for i in np.flatnonzero(self.tasks >= 0)]

    def total_cost(self, costs: ArrayLike) -> float:
        """Sum of ``costs[i, tasks[i]]`` over the assigned robots."""
        C = np.asarray(costs, dtype=np.float64)
        i = np.flatnonzero(self.tasks >= 0)
        return float(C[i, self.tasks[i]].sum())

    def to_ids(self, robot_ids: Sequence[str], task_ids: Sequence[str]) -> dict[str, str | None]:
        """``{robot id: task id or None}`` in robot order."""
        if len(robot_ids) != self.n:
            raise ValueError(f"robot_ids: {len(robot_ids)} ids for {self.n} robots")
        return {r: (task_ids[int(j)] if j >= 0 else None) for r, j in zip(robot_ids, self.tasks, strict=True)}


@runtime_checkable
class Allocator(Protocol):
    """An instantaneous task-allocation method."""

    @property
    def name(self) -> str:
        """Registry name of the method."""
        ...

    def allocate(self, costs: ArrayLike) -> Assignment:
        """One task per robot, each task at most once, never an ``inf`` pair."""
        ...


def _finite_sorted(C: FloatArray) -> tuple[IntArray, IntArray]:
    ii, jj = np.nonzero(np.isfinite(C))
    order = np.lexsort((jj, ii, C[ii, jj]))  # cost, then robot, then task
    return ii[order].astype(np.int64), jj[order].astype(np.int64)


@dataclass(frozen=True)
class Greedy:
    """Repeatedly assign the globally cheapest finite pair whose robot and task are free."""

    name: ClassVar[str] = "greedy"

    def allocate(self, costs: ArrayLike) -> Assignment:
        """Greedy allocation; ties by robot index, then task index."""
        C = check_costs(costs)
        n, m = C.shape
        out = np.full(n, -1, dtype=np.int64)
        task_taken = np.zeros(m, dtype=bool)
        ii, jj = _finite_sorted(C)
        left = min(n, m)
        for i, j in zip(ii.tolist(), jj.tolist(), strict=True):
            if left == 0:
                break
            if out[i] < 0 and not task_taken[j]:
                out[i] = j
                task_taken[j] = True
                left -= 1
        return Assignment(out)


@dataclass(frozen=True)
class Hungarian:
    """Optimal assignment: most finite pairs, then least total cost."""

    name: ClassVar[str] = "hungarian"

    def allocate(self, costs: ArrayLike) -> Assignment:
        """Solve with ``scipy.optimize.linear_sum_assignment`` on the finite part.

        Rows and columns without a finite cost are left out.  The finite
        costs are scaled into ``[0, 1]`` and every ``inf`` becomes
        ``p + 1`` (``p`` = the smaller side), so one more finite pair always
        outweighs any cost difference; pairs that were ``inf`` are dropped
        from the solver's answer.
        """
        C = check_costs(costs)
        n, _ = C.shape
        out = np.full(n, -1, dtype=np.int64)
        fin = np.isfinite(C)
        rows = np.flatnonzero(fin.any(axis=1))
        cols = np.flatnonzero(fin.any(axis=0))
        if rows.size == 0:
            return Assignment(out)
        sub = C[np.ix_(rows, cols)]
        fsub = fin[np.ix_(rows, cols)]
        top = float(sub[fsub].max())
        scaled = sub / top if top > 0 else np.zeros_like(sub)
        big = float(min(sub.shape) + 1)
        r, c = linear_sum_assignment(np.where(fsub, scaled, big))
        keep = fsub[r, c]
        out[rows[r[keep]]] = cols[c[keep]]
        return Assignment(out)


@dataclass(frozen=True)
class Auction:
    """Sequential single-item auction, cheapest task first."""

    name: ClassVar[str] = "auction"

    def allocate(self, costs: ArrayLike) -> Assignment:
        """Auction each task once, in order of its lowest opening bid.

        Every robot without a task bids its cost for the task on offer; the
        lowest finite bid wins (ties: lower robot index).  A task nobody can
        bid on is skipped.
        """
        C = check_costs(costs)
        n, m = C.shape
        out = np.full(n, -1, dtype=np.int64)
        if n == 0 or m == 0:
            return Assignment(out)
        opening = C.min(axis=0)
        order = np.lexsort((np.arange(m), opening))
        free = np.ones(n, dtype=bool)
        for j in order[np.isfinite(opening[order])].tolist():
            bids = np.where(free, C[:, j], np.inf)
            i = int(np.argmin(bids))  # first minimum: lowest robot index on ties
            if np.isfinite(bids[i]):
                out[i] = j
                free[i] = False
                if not free.any():
                    break
        return Assignment(out)


@dataclass(frozen=True)
class RoleState:
    """Who holds which role, and since when (for :class:`PriorityRoles`).

    Parameters
    ----------
    roles : array_like of int, shape (n,)
        Current role (task index) of each robot, ``-1`` for none.
    since : array_like of float, shape (n,)
        Time at which each robot took its current role (ignored for
        ``-1``).
    """

    roles: IntArray
    since: FloatArray

    def __post_init__(self) -> None:
        roles = np.array(self.roles, dtype=np.int64).reshape(-1)
        since = np.array(self.since, dtype=np.float64).reshape(-1)
        if since.shape != roles.shape:
            raise ValueError(f"since: {since.size} times for {roles.size} robots")
        if roles.size and roles.min() < -1:
            raise ValueError(f"roles[{int(np.argmin(roles))}]: must be a role index or -1")
        held = roles >= 0
        taken = roles[held]
        if np.unique(taken).size != taken.size:
            raise ValueError("roles: a role is held by more than one robot")
        if np.isnan(since[held]).any():
            raise ValueError(f"since[{int(np.flatnonzero(held & np.isnan(since))[0])}]: is NaN")
        for a in (roles, since):
            a.setflags(write=False)
        object.__setattr__(self, "roles", roles)
        object.__setattr__(self, "since", since)

    @classmethod
    def empty(cls, n: int) -> RoleState:
        """No robot holds a role."""
        return cls(np.full(n, -1, dtype=np.int64), np.full(n, -np.inf))


@dataclass(frozen=True)
class RoleStep:
    """One round of :meth:`PriorityRoles.step`: the allocation and the new state."""

    assignment: Assignment
    state: RoleState
    effective_costs: FloatArray = field(repr=False)


@dataclass(frozen=True)
class PriorityRoles:
    """Priority-ordered role allocation with hysteresis and hold time (thesis 7.4.4).

    The tasks are roles.  In priority order, each role goes to the cheapest
    robot that has no role yet (ties: the robot already holding the role,
    then the lower index); roles left when the robots run out, and roles no
    remaining robot can take (all ``inf``), stay unassigned.  Before that:

    - hysteresis: each robot's cost for its current role is multiplied by
      ``alpha`` (so it changes role only for a clearly better candidate);
    - minimum hold time: a robot that took its role less than ``beta`` ago
      (``now - since < beta``) keeps it: cost 0 for its role, ``inf`` for the
      others.  A hold never overrides an ``inf`` cost: a supervisor command
      that forbids the role, or gives it to another robot, releases the
      robot (commands rank above the robots' own rules).

    Parameters
    ----------
    alpha : float
        Hysteresis factor, ``0 < alpha <= 1`` (the thesis uses ``alpha <
        1``; 1 disables it).
    beta : float
        Minimum hold time, ``>= 0``, in the units of the clock passed to
        :meth:`step`.
    priority : sequence of float, optional
        One rank per role, the lowest rank first (ties by index); default:
        role index order (role 0 first).
    """

    alpha: float = 0.8
    beta: float = 0.0
    priority: tuple[float, ...] | None = None
    name: ClassVar[str] = "priority"

    def __post_init__(self) -> None:
        a = self.alpha
        if isinstance(a, bool) or not isinstance(a, int | float) or not 0 < a <= 1:
            raise ValueError(f"alpha: must be a number in (0, 1], got {a!r}")
        b = self.beta
        if isinstance(b, bool) or not isinstance(b, int | float) or not 0 <= b < math.inf:
            raise ValueError(f"beta: must be a finite number >= 0, got {b!r}")
        object.__setattr__(self, "alpha", float(a))
        object.__setattr__(self, "beta", float(b))
        if self.priority is not None:
            pr = tuple(float(v) for v in self.priority)
            for k, v in enumerate(pr):
                if math.isnan(v):
                    raise ValueError(f"priority[{k}]: is NaN")
            object.__setattr__(self, "priority", pr)

    def order(self, m: int) -> IntArray:
        """Role indices, highest priority first."""
        if self.priority is None:
            return np.arange(m, dtype=np.int64)
        if len(self.priority) != m:
            raise ValueError(f"priority: {len(self.priority)} ranks for {m} roles")
        return np.argsort(np.asarray(self.priority), kind="stable").astype(np.int64)

    def allocate(self, costs: ArrayLike) -> Assignment:
        """Allocate from scratch (no current roles)."""
        return self.step(costs).assignment

    def step(self, costs: ArrayLike, state: RoleState | None = None, now: float = 0.0) -> RoleStep:
        """One allocation round at time ``now``.

        Parameters
        ----------
        costs : array_like, shape (n, m)
            Cost of each robot for each role (after the supervisor's
            commands).
        state : RoleState, optional
            Current roles and since when; default: nobody holds a role.
        now : float
            The current time (injected; no wall clock is read).

        Returns
        -------
        RoleStep
            The assignment, the new state (a robot that keeps its role keeps
            its ``since``; a robot that changes role gets ``since = now``)
            and the costs after hysteresis and hold.
        """
        C = check_costs(costs)
        n, m = C.shape
        if isinstance(now, bool) or not isinstance(now, int | float) or not math.isfinite(now):
            raise ValueError(f"now: must be a finite time, got {now!r}")
        st = state or RoleState.empty(n)
        if st.roles.size != n:
            raise ValueError(f"state.roles: {st.roles.size} robots, costs have {n}")
        if st.roles.size and st.roles.max() >= m:
            k = int(np.argmax(st.roles))
            raise ValueError(f"state.roles[{k}]: role {int(st.roles[k])} does not exist ({m} roles)")
        order = self.order(m)
        eff = np.array(C)
        holders = np.flatnonzero(st.roles >= 0)
        cur = st.roles[holders]
        eff[holders, cur] *= self.alpha
        holding = holders[(now - st.since[holders] < self.beta) & np.isfinite(C[holders, cur])]
        hold_role = st.roles[holding]
        eff[holding] = np.inf
        eff[holding, hold_role] = 0.0
        out = np.full(n, -1, dtype=np.int64)
        free = np.ones(n, dtype=bool)
        holder_of = np.full(m, -1, dtype=np.int64)
        holder_of[cur] = holders
        for j in order.tolist():
            if not free.any():
                break
            col = np.where(free, eff[:, j], np.inf)
            best = col.min()
            if not np.isfinite(best):
                continue
            cands = np.flatnonzero(col == best)
            h = int(holder_of[j])
            i = h if h in cands else int(cands[0])
            out[i] = j
            free[i] = False
        since = np.where((out == st.roles) & (out >= 0), st.since, np.where(out >= 0, float(now), -np.inf))
        eff.setflags(write=False)
        return RoleStep(Assignment(out), RoleState(out, since), eff)


ALLOCATORS: Mapping[str, Callable[[], Any]] = {
    "greedy": Greedy,
    "hungarian": Hungarian,
    "auction": Auction,
    "priority": PriorityRoles,
}
ALLOCATOR_NAMES: tuple[str, ...] = tuple(ALLOCATORS)


def get_allocator(name: str) -> Allocator:
    """The allocator called ``name`` with its default parameters.

    Raises
    ------
    ValueError
        Unknown name; the message lists the valid ones.
    """
    try:
        factory = ALLOCATORS[name]
    except (KeyError, TypeError):
        raise ValueError(f"allocator: unknown name {name!r}; valid: {', '.join(ALLOCATOR_NAMES)}") from None
    alloc: Allocator = factory()
    return alloc
