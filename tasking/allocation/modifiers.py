"""The instantaneous cost-modifier stage (thesis 5.3.3, Figure 5.4).

For instantaneous task assignment the supervisor's commands 4-7 reach the
task-allocation (TA) method only through the task costs: a stage between
the cost calculation and the allocator turns the calculated costs
``c(q) > 0`` into modified costs ``c'(q)``, and any allocator that never
assigns an infinite-cost pair then obeys the commands.  This module is that
stage, vectorized over robots x tasks.

The recency between commands is resolved first, on pairs, by
:meth:`tasking.commands.recency.CommandLog.resolve`; :func:`modify_costs` then
applies the Figure 5.4 hierarchy to the resolved
:class:`~tasking.commands.recency.Directives`, most important first:

1. *Autonomy.*  An interrupted robot has ``c' = inf`` on every task, except
   the pairs where a newer assignment holds (the directives already carry
   these as forbidden pairs).
2. *Fixed assignment.*  A hard assignment of task ``q`` that holds on the
   robot set ``R`` sets ``c' = inf`` for ``q`` on every robot outside ``R``
   and ``c' = 0`` for ``q`` on the robots of ``R``.  When ``R`` is a single
   robot ``r`` (an assignment to a given robot) it also sets ``c' = inf``
   for every other task of ``r``; an assignment to several robots ("any
   robot") leaves their other tasks alone.  A pair whose calculated cost is
   ``inf`` stays ``inf``: a robot that cannot do a task is never made to.
3. *Forbidden tasks.*  ``c' = inf`` on every forbidden pair.
4. *Preferences.*  ``c' = c * f`` with the soft factor of the pair (prefer,
   defer, soft assign, soft forbid, soft interrupt).

Every pair no command touches keeps ``c' = c``.  Each pair decided by a
hard command records that command (``ModifiedCosts.source``, an index into
``Directives.labels``; :meth:`ModifiedCosts.explain`): the command of the
highest level that applies, and within level 2 the newest assignment that
gives the pair its value.

Conflicts.  Hard assignments are the only commands that can contradict each
other after recency: two assignments of different tasks to one robot (a
robot does one task at a time), one task assigned to two different robots,
a task assigned only to robots that cannot do it (infinite cost), or more
"any robot" assignments than their robots can take.  ``modify_costs`` never
drops one silently: it returns them in ``ModifiedCosts.conflicts``, and
:func:`instant_pipeline` applies the ``reject`` policy (the newest
conflicting commands are refused, the rest are allocated).

Constraint objects (:mod:`tasking.constraints`) enter through their
one-task-per-robot meaning (:meth:`~tasking.constraints.Constraint.instant`,
level 3b): a route limit makes the pairs whose cost or completion exceeds it
``inf``; a precedence makes ``after`` ``inf`` for every robot while
``before`` is not done (the two cannot be done in order at once); different
robots always holds (one task per robot); same robot has no cost form (at
most one task of its set may be assigned, which :func:`violations` checks).
A soft one adds its penalty per unit of violation to the pair's cost
instead of ``inf``.

What the allocators guarantee on the modified costs.  No allocator of
:mod:`tasking.allocation.allocators` assigns an ``inf`` pair, so forbidden pairs and
interrupted robots are always respected, and a conflict-free assignment to
a given robot is always met (its pair is the only finite cell of its row
and of its column).  An assignment to several robots is met by the
``hungarian`` allocator whenever the assignments can all hold (it finds a
maximum-cardinality matching, and among those the cheapest, which cannot
leave a 0-cost commanded task out when all other costs are > 0); the
heuristics can leave one out when several such assignments compete for the
same robots.  :func:`violations` checks an allocation against the hard
commands and names what is not met.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import csr_array
from scipy.sparse.csgraph import maximum_bipartite_matching

from tasking.commands import Command
from tasking.commands.recency import CommandLog, Directives, PairDirectives, ResolvedAssign
from tasking.instance import Instance

__all__ = [
    "InstantCosts",
    "ModifiedCosts",
    "instant_costs",
    "instant_pipeline",
    "modify_costs",
    "refuse_newest",
    "violations",
]

BoolArray = NDArray[np.bool_]
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class _Provenance:
    """What decides each pair, kept sparse: the full array is built only on request."""

    directives: Directives
    column_of: dict[int, int]  # commanded task -> row of col_src
    col_src: IntArray  # (commanded tasks, n): level-2 source of the pairs of those tasks
    bound: dict[int, int]  # robot bound to one task -> newest such assignment
    extra_src: IntArray | None = None  # (n, m): constraint object that made the pair impossible, or -1

    def at(self, i: int, j: int) -> int:
        d = self.directives
        src = int(d.pairs.source_at(i, j)[0])  # the forbid or interrupt in force, -1
        if src >= 0 and d.interrupted[i]:  # 1. autonomy
            return src
        k = self.column_of.get(j)
        if k is not None:  # 2. fixed assignment, column of a commanded task
            return int(self.col_src[k, i])
        if i in self.bound:  # 2. fixed assignment, row of a bound robot
            return self.bound[i]
        if src >= 0:  # 3. forbidden
            return src
        return int(self.extra_src[i, j]) if self.extra_src is not None else -1  # 3b. constraint objects

    def array(self) -> IntArray:
        d = self.directives
        F = d.forbidden
        source = np.array(d.forbid_source, dtype=np.int64)  # -1 where not forbidden
        if self.extra_src is not None:
            source = np.where(F, source, self.extra_src).astype(np.int64, copy=False)
        for r, lab in self.bound.items():
            source[r] = np.where(F[r], source[r], lab) if d.interrupted[r] else lab
        if self.column_of:
            q = np.fromiter(self.column_of, dtype=np.int64, count=len(self.column_of))
            level1 = d.interrupted[:, None] & F[:, q]
            source[:, q] = np.where(level1, source[:, q], self.col_src[list(self.column_of.values())].T)
        source.setflags(write=False)
        return source


@dataclass(frozen=True, eq=False)
class ModifiedCosts:
    """The output of the cost-modifier stage.

    Attributes
    ----------
    costs : ndarray, shape (n, m)
        Modified costs ``c'``: ``inf`` where a robot must not take a task,
        ``0`` for a commanded (robot, task) pair, otherwise the calculated
        cost times the soft factor.  Read-only.
    labels : tuple of str
        ``Directives.labels``: the allocation commands, by log position.
    conflicts : tuple of str
        Hard commands that cannot all hold in one instantaneous assignment,
        each in the supervisor's words with the reason.
    conflict_sets : tuple of tuple of int
        The same conflicts as index sets into ``labels``.
    original : ndarray, shape (n, m)
        The calculated costs ``c`` (a read-only view of the input).
    factor : ndarray, shape (n, m)
        The soft factors applied (``Directives.cost_factor``; computed on
        first access, :meth:`explain` does not need it).
    source : ndarray of int, shape (n, m)
        Index into ``labels`` of the hard command that decides each pair
        (hierarchy levels 1-3), ``-1`` where none does; computed on first
        access (:meth:`explain` does not need it).  Read-only.
    """

    costs: FloatArray
    labels: tuple[str, ...]
    conflicts: tuple[str, ...]
    conflict_sets: tuple[tuple[int, ...], ...]
    original: FloatArray = field(repr=False)
    _provenance: _Provenance = field(repr=False)

    @property
    def factor(self) -> FloatArray:
        """The soft factors applied, shape (n, m) (``Directives.cost_factor``)."""
        return self._provenance.directives.cost_factor

    @property
    def shape(self) -> tuple[int, int]:
        """``(n, m)``."""
        n, m = self.costs.shape
        return int(n), int(m)

    @functools.cached_property
    def source(self) -> IntArray:
        """Index into ``labels`` of the command deciding each pair, ``-1`` for none."""
        return self._provenance.array()

    def source_of(self, i: int, j: int) -> int:
        """``source[i, j]`` without building the whole array."""
        return self._provenance.at(i, j)

    def explain(self, i: int, j: int) -> str | None:
        """Why the cost of robot ``i`` for task ``j`` is what it is.

        Returns
        -------
        str or None
            The label of the hard command that decides the pair; for a pair
            only scaled by soft commands ``"soft cost factor x<f>"``;
            ``None`` for an unchanged pair.
        """
        s = self._provenance.at(i, j)
        if s >= 0:
            return self.labels[s]
        f = float(self._provenance.directives.pairs.factor_at(i, j)[0])
        if f != 1.0 and np.isfinite(self.original[i, j]):
            return f"soft cost factor x{f:g}"
        return None


@dataclass(frozen=True)
class _Layer:
    """Hierarchy level 2 (fixed assignments), restricted to the commanded tasks.

    ``tasks[k]`` is the k-th commanded task (in order of its first
    assignment); the (k, i) arrays describe the pair (robot i, tasks[k]).
    """

    tasks: IntArray
    allowed: BoolArray  # i lies in the robot set of every assignment of the task
    blocked: BoolArray  # i is bound to another task by an assignment to i alone
    zero: BoolArray  # the pair gets cost 0 (allowed, not blocked, finite cost)
    src: IntArray  # label index deciding the pair at level 2
    block_src: IntArray  # newest binding assignment of robot i to another task, or -1
    by_task: tuple[tuple[int, ...], ...]  # label indices of the assignments of tasks[k]
    bound_last: dict[int, int]  # robot bound by assignments to it alone -> newest such label


def _label_index(directives: Directives) -> dict[str, int]:
    return {lab: k for k, lab in enumerate(directives.labels)}


def _commanded(assignments: Sequence[ResolvedAssign]) -> IntArray:
    """The tasks of the holding assignments, in order of their first assignment."""
    return np.array(list(dict.fromkeys(a.task for a in assignments)), dtype=np.int64)


def _layer(
    tasks: IntArray, task_costs: FloatArray, assignments: Sequence[ResolvedAssign], index: dict[str, int]
) -> _Layer:
    """Level 2 on the commanded ``tasks`` (:func:`_commanded`); ``task_costs`` is ``costs[:, tasks]``."""
    n, nq = task_costs.shape
    row = {q: k for k, q in enumerate(tasks.tolist())}
    labs = [index[a.label] for a in assignments]
    # each task's first assignment sets its row; further ones (rare) narrow it, in log order: the
    # newest excluding assignment gives the source of a pair it excludes
    allowed = np.zeros((nq, n), dtype=bool)
    newest = np.zeros(nq, dtype=np.int64)
    first: list[int] = []
    again: list[int] = []
    seen: set[int] = set()
    for a_, a in enumerate(assignments):
        (again if a.task in seen else first).append(a_)
        seen.add(a.task)
    # a set of all n robots (an assignment to any robot that holds everywhere) needs no listing
    every = [k for k, a_ in enumerate(first) if len(assignments[a_].robots) == n]
    allowed[every] = True
    some = [k for k, a_ in enumerate(first) if len(assignments[a_].robots) != n]
    sizes = [len(assignments[first[k]].robots) for k in some]
    flat = np.fromiter(
        itertools.chain.from_iterable(assignments[first[k]].robots for k in some), np.int64, sum(sizes)
    )
    allowed.reshape(-1)[np.repeat(np.array(some, dtype=np.int64) * n, sizes) + flat] = True
    newest[:] = [labs[a_] for a_ in first]
    excl_src = np.where(allowed, -1, newest[:, None])
    for a_ in again:
        a, k = assignments[a_], row[assignments[a_].task]
        inside = np.zeros(n, dtype=bool)
        inside[np.array(a.robots, dtype=np.int64)] = True
        allowed[k] &= inside
        excl_src[k, ~inside] = labs[a_]
        newest[k] = labs[a_]
    # a robot bound by assignments to it alone: blocked on every other commanded task by the newest
    # of them, and on that one's task by the newest to another task
    block_src = np.full((nq, n), -1, dtype=np.int64)
    singles: dict[int, list[tuple[int, int]]] = {}
    for a, lab in zip(assignments, labs, strict=True):
        if len(a.robots) == 1:
            singles.setdefault(a.robots[0], []).append((row[a.task], lab))
    bound_last: dict[int, int] = {}
    for r, lst in singles.items():
        k1, l1 = lst[-1]
        block_src[:, r] = l1
        block_src[k1, r] = next((lab for k, lab in reversed(lst) if k != k1), -1)
        bound_last[r] = l1
    blocked = block_src >= 0
    zero = allowed & ~blocked & np.isfinite(task_costs.T)
    src = np.where(allowed, np.where(blocked, block_src, newest[:, None]), np.maximum(excl_src, block_src))
    groups: list[list[int]] = [[] for _ in range(nq)]
    for a, lab in zip(assignments, labs, strict=True):
        groups[row[a.task]].append(lab)
    by_task = tuple(tuple(g) for g in groups)
    return _Layer(tasks, allowed, blocked, zero, src, block_src, by_task, bound_last)


def _feasible(layer: _Layer) -> bool:
    """True when every commanded task can get its own allowed robot."""
    nq = layer.tasks.size
    if nq == 0:
        return True
    if not layer.zero.any(axis=1).all():
        return False
    match = maximum_bipartite_matching(csr_array(layer.zero.astype(np.int8)), perm_type="column")
    return bool((match >= 0).sum() == nq)


def _kuhn(zero: BoolArray) -> tuple[IntArray, IntArray]:
    """Maximum matching with tasks added in row order; a matched task stays matched.

    So the unmatched tasks are those that cannot join the older ones.
    Deterministic (breadth-first augmenting paths, lowest indices first).
    """
    nq, n = zero.shape
    # Python lists: the search reads single entries, which numpy scalars make slow; a task's robots
    # are listed when a search first reaches it
    adj: dict[int, list[int]] = {}
    robot_task = [-1] * n
    task_robot = [-1] * nq
    free = np.ones(n, dtype=bool)
    for k in range(nq):
        # the search's first level takes task k's lowest free robot when it has one (most tasks)
        first = zero[k] & free
        if first.any():
            i = int(first.argmax())
            robot_task[i], task_robot[k] = k, i
            free[i] = False
            continue
        parent: dict[int, int] = {}  # robot -> task it was reached from
        frontier = [k]
        end = -1
        while frontier and end < 0:
            nxt: list[int] = []
            for t in frontier:
                if t not in adj:
                    adj[t] = np.flatnonzero(zero[t]).tolist()
                for i in adj[t]:
                    if i in parent:
                        continue
                    parent[i] = t
                    if robot_task[i] < 0:
                        end = i
                        break
                    nxt.append(robot_task[i])
                if end >= 0:
                    break
            frontier = nxt
        if end >= 0:
            free[end] = False
        while end >= 0:  # flip the augmenting path back to task k
            t = parent[end]
            prev = task_robot[t]
            robot_task[end], task_robot[t] = t, end
            end = prev if t != k else -1
    return np.array(task_robot, dtype=np.int64), np.array(robot_task, dtype=np.int64)


def _quote(labels: Sequence[str]) -> str:
    return ", ".join(f"'{lab}'" for lab in labels)


def _conflicts(layer: _Layer, labels: tuple[str, ...]) -> tuple[tuple[str, ...], tuple[tuple[int, ...], ...]]:
    if _feasible(layer):
        return (), ()
    task_robot, robot_task = _kuhn(layer.zero)
    texts: list[str] = []
    sets: list[tuple[int, ...]] = []
    seen_sets: set[tuple[int, ...]] = set()
    for k0 in np.flatnonzero(task_robot < 0):
        # the Hall violator: commanded tasks reachable from k0 by alternating paths
        tasks_t, robots_n = [int(k0)], set()
        queue = [int(k0)]
        while queue:
            k = queue.pop()
            for i in np.flatnonzero(layer.zero[k]):
                if int(i) in robots_n:
                    continue
                robots_n.add(int(i))
                kk = int(robot_task[i])
                if kk >= 0 and kk not in tasks_t:
                    tasks_t.append(kk)
                    queue.append(kk)
        involved: set[int] = set()
        for k in tasks_t:
            involved.update(layer.by_task[k])
            cells = layer.allowed[k] & layer.blocked[k]
            involved.update(int(s) for s in np.unique(layer.block_src[k, cells]))
        key = tuple(sorted(involved))
        if key in seen_sets:
            continue
        seen_sets.add(key)
        k = tasks_t[0]
        if len(tasks_t) > 1:
            reason = (
                f"{len(tasks_t)} assigned tasks need their own robots, only {len(robots_n)} can take them"
            )
        elif not layer.allowed[k].any():
            reason = "they assign the task to disjoint robots"
        elif layer.blocked[k][layer.allowed[k]].all():
            reason = "a robot does one task at a time, and the allowed robots are bound to other tasks"
        elif (layer.allowed[k] & layer.blocked[k]).any():
            reason = "the allowed robots are bound to other tasks or cannot do the task (infinite cost)"
        else:
            reason = "no allowed robot can do the task (infinite cost)"
        verb = "cannot all hold" if len(key) > 1 else "cannot hold"
        texts.append(f"{_quote([labels[s] for s in key])} {verb}: {reason}")
        sets.append(key)
    return tuple(texts), tuple(sets)


def _as_costs(costs: ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    """``costs`` as a float (n, m) array of the directives' shape (values not checked)."""
    try:
        C = np.asarray(costs, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError("costs: must be a numeric (n, m) array") from None
    if C.ndim != 2:
        raise ValueError(f"costs: must be a 2-D (n, m) array, got {C.ndim} dimension(s)")
    if C.shape != shape:
        raise ValueError(f"costs: shape {C.shape} does not match the directives' (n, m) = {shape}")
    return C


def _check_positive(C: FloatArray) -> None:
    """Raise naming the first cell (row-major) that is not > 0."""
    if C.size and not C.min() > 0:  # one pass; NaN makes the comparison false
        bad = np.argwhere(~(C > 0))[0]
        i, j = int(bad[0]), int(bad[1])
        v = float(C[i, j])
        if np.isnan(v):
            raise ValueError(f"costs[{i}][{j}]: is NaN")
        if v < 0:
            raise ValueError(f"costs[{i}][{j}]: is negative ({v:g})")
        raise ValueError(
            f"costs[{i}][{j}]: must be > 0 (thesis 5.3.3; 0 is reserved for a supervisor assignment), got 0"
        )


def _validated(costs: ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    C = _as_costs(costs, shape)
    _check_positive(C)
    return C


_BLOCK = 1 << 16  # cells per block of rows (512 kB of float64): the product is checked while in cache


def _scaled(C: FloatArray, pairs: PairDirectives, tasks: IntArray) -> tuple[FloatArray, FloatArray]:
    """Levels 3 and 4 of the pair layers: ``C`` times each pair's soft factor, ``inf`` where a forbid wins.

    One pass over ``C``, row block by row block: ``C`` times the per-task
    factors, with the check that every cost is > 0 made on the product while
    it is in cache (the factors are positive, so ``C * f > 0`` exactly when
    ``C > 0``, underflow aside, which falls back to checking ``C``), and
    ``C[:, tasks]`` gathered.  Then, still in cache, only the cells whose
    factor is another are redone: for each (robot, type) entry of the
    per-type layer, the tasks of that type whose per-task command is older
    (a prefix of the type's tasks ordered by their per-task command; few
    cells, as an all-robot command on a type is usually newer), and a row
    with a soft interrupt whole.  The sparse pairs are corrected last.  The
    factor of a pair is formed first and multiplied by the cost last, as the
    dense ``C * cost_factor`` did, so the results are the same to the bit.
    """
    n, m = C.shape
    out = np.empty((n, m))
    task_costs = np.empty((n, tasks.size))
    # by log position + 1 (0: no command): a hard forbid makes the cost infinite
    lut = np.concatenate(([1.0], np.where(pairs.is_forbid, np.inf, pairs.factor_of)))
    tw, tt, s = pairs.task_win, pairs.task_type, pairs.soft_interrupt
    col = lut[tw + 1]
    # the tasks by (type, per-task command + 1): entry (r, t) of the per-type layer is newer than the
    # per-task command exactly on by_cmd[lo:hi], the tasks of type t with a key below (t, type_win + 1)
    span = pairs.is_forbid.size + 1
    key = tt.astype(np.int64) * span + tw + 1
    by_cmd = np.argsort(key, kind="stable")
    r_e, t_e = np.nonzero(pairs.type_win >= 0)  # row-major: the entries come in row order
    w_e = pairs.type_win[r_e, t_e].astype(np.int64)
    lo = np.searchsorted(key, t_e * span, sorter=by_cmd)
    hi = np.searchsorted(key, t_e * span + w_e + 1, sorter=by_cmd)
    keep = hi > lo  # (a soft-interrupted row is redone whole after its entries)
    rows_e, lo_e, hi_e, f_e = (x[keep].tolist() for x in (r_e, lo, hi, lut[w_e + 1]))
    entries = list(zip(rows_e, lo_e, hi_e, f_e, strict=True))
    soft = np.flatnonzero(s != 1.0).tolist()
    e = k = 0
    step = max(1, _BLOCK // max(m, 1))
    for r0 in range(0, n, step):
        r1 = min(n, r0 + step)
        block = out[r0:r1]
        np.multiply(C[r0:r1], col, out=block)
        if block.size and not block.min() > 0:
            _check_positive(C)  # raises naming the cell, unless a product underflowed
        np.take(C[r0:r1], tasks, axis=1, out=task_costs[r0:r1])
        while e < len(entries) and entries[e][0] < r1:
            r, a, b, f = entries[e]
            cols = by_cmd[a:b]
            row = out[r]
            row[cols] = C[r][cols] * f
            e += 1
        while k < len(soft) and soft[k] < r1:
            r = soft[k]
            newest = np.maximum(tw, pairs.type_win[r][tt])
            np.multiply(C[r], lut[newest + 1] * s[r], out=out[r])
            k += 1
    if pairs.pair_key.size:  # the sparse layer, where it holds the newest command
        i, j = np.divmod(pairs.pair_key, m)
        w = pairs.pair_win
        base = np.maximum(pairs.task_win[j], pairs.type_win[i, pairs.task_type[j]])
        keep = w > base
        i, j = i[keep], j[keep]
        out[i, j] = C[i, j] * (lut[w[keep] + 1] * s[i])
    return out, task_costs


def modify_costs(costs: ArrayLike, directives: Directives) -> ModifiedCosts:
    """Apply the Figure 5.4 hierarchy of the commands to the calculated costs.

    Parameters
    ----------
    costs : array_like, shape (n, m)
        Calculated cost of each robot for each task, ``> 0``; ``inf`` marks
        a task the robot cannot do.
    directives : Directives
        The resolved command log (:meth:`CommandLog.resolve`) for the same
        robots and tasks.

    Returns
    -------
    ModifiedCosts
        The modified costs, the deciding command of each pair and the
        conflicts between hard commands.

    Raises
    ------
    ValueError
        ``costs`` is not an (n, m) array matching the directives, or holds a
        NaN, a negative or a zero cost (the message names the cell).
    """
    pairs = directives.pairs
    C = _as_costs(costs, directives.shape)
    tasks = _commanded(directives.assignments)
    # levels 3 and 4: forbidden pairs inf, the others times their factor; and costs[:, tasks]
    out, task_costs = _scaled(C, pairs, tasks)
    extra_src = _constraint_costs(C, directives, out)  # level 3b: constraint objects
    out[directives.interrupted] = np.inf  # level 1 (a holding assignment's pair is set at level 2)
    layer = _layer(tasks, task_costs, directives.assignments, _label_index(directives))
    for r in layer.bound_last:  # level 2: a robot bound to one task (its own column follows)
        out[r] = np.inf
    if layer.tasks.size:  # level 2: the columns of the commanded tasks
        out[:, layer.tasks] = np.where(layer.zero, 0.0, np.inf).T
    conflicts, sets = _conflicts(layer, directives.labels)
    original = C.view()
    for arr in (out, original):
        arr.setflags(write=False)
    provenance = _Provenance(
        directives=directives,
        column_of={int(q): k for k, q in enumerate(layer.tasks)},
        col_src=layer.src,
        bound=dict(layer.bound_last),
        extra_src=extra_src,
    )
    return ModifiedCosts(
        costs=out,
        labels=directives.labels,
        conflicts=conflicts,
        conflict_sets=sets,
        original=original,
        _provenance=provenance,
    )


def _constraint_costs(C: FloatArray, directives: Directives, out: FloatArray) -> IntArray | None:
    """Add each constraint object's one-task-per-robot cost (:meth:`Constraint.instant`) to ``out``.

    Returns the label index of the constraint that made each pair impossible (-1 elsewhere), or
    ``None`` when no constraint object has a cost form.
    """
    inst = directives.instance
    if not directives.constraints or inst is None:
        return None
    src = np.full(C.shape, -1, dtype=np.int64)
    seen = False
    for c in directives.constraints:
        add = c.instant(inst, C)
        if add is None:
            continue
        seen = True
        add = np.asarray(add, dtype=np.float64)
        newly = np.isinf(add) & np.isfinite(out)
        src[newly] = directives.labels.index(c.label)
        out += add
    return src if seen else None


def refuse_newest(costs: ArrayLike, directives: Directives) -> tuple[str, ...]:
    """The ``reject`` policy: labels of the hard assignments to refuse.

    The holding assignments are taken oldest first; each one is kept when it
    can hold together with the ones kept before it, and refused otherwise.
    So a command is refused exactly when it conflicts with older commands,
    and the kept ones can all hold.

    Parameters
    ----------
    costs : array_like, shape (n, m)
        Calculated costs (as for :func:`modify_costs`).
    directives : Directives
        The resolved command log.

    Returns
    -------
    tuple of str
        Labels of the refused commands, oldest first (empty without conflicts).
    """
    C = _validated(costs, directives.shape)
    index = _label_index(directives)
    assigns = directives.assignments
    tasks = _commanded(assigns)
    if _feasible(_layer(tasks, C[:, tasks], assigns, index)):
        return ()
    n = C.shape[0]
    finite = {a.task: np.isfinite(C[:, a.task]) for a in assigns}
    allowed: dict[int, BoolArray] = {}  # kept commands: robots allowed for each commanded task
    bound: dict[int, set[int]] = {}  # kept commands: robot -> tasks it is bound to alone
    refused: list[str] = []
    for a in assigns:
        mask = np.zeros(n, dtype=bool)
        mask[np.array(a.robots, dtype=np.int64)] = True
        trial_allowed = {**allowed, a.task: allowed.get(a.task, np.ones(n, dtype=bool)) & mask}
        trial_bound = dict(bound)
        if len(a.robots) == 1:
            trial_bound[a.robots[0]] = bound.get(a.robots[0], set()) | {a.task}
        if _assignable(trial_allowed, trial_bound, finite):
            allowed, bound = trial_allowed, trial_bound
        else:
            refused.append(a.label)
    return tuple(refused)


def _assignable(
    allowed: dict[int, BoolArray], bound: dict[int, set[int]], finite: dict[int, BoolArray]
) -> bool:
    """Whether each commanded task can get its own allowed robot (finite cost, not bound elsewhere)."""
    tasks = np.fromiter(allowed, dtype=np.int64, count=len(allowed))
    zero = np.array([allowed[int(q)] & finite[int(q)] for q in tasks])
    if bound:
        robots = np.fromiter(bound, dtype=np.int64, count=len(bound))
        only = np.array([next(iter(qs)) if len(qs) == 1 else -1 for qs in bound.values()], dtype=np.int64)
        zero[:, robots] &= tasks[:, None] == only[None, :]  # a robot bound to one task keeps only it
    if not zero.any(axis=1).all():
        return False
    match = maximum_bipartite_matching(csr_array(zero.astype(np.int8)), perm_type="column")
    return bool((match >= 0).sum() == tasks.size)


def instant_costs(instance: Instance) -> FloatArray:
    """Cost of each task from each robot's current configuration (row 0 of K^i).

    Returns
    -------
    ndarray, shape (n, m)
        A fresh, writable copy.  A move of cost 0 (a task exactly at a robot's position) is
        given ``ZERO_COST`` instead: 0 is reserved for a supervisor assignment (thesis 5.3.3).
    """
    C = np.array(instance.costs[:, 0, :], dtype=np.float64)
    C[C == 0] = ZERO_COST
    return C


ZERO_COST = 1e-9
"""The instantaneous cost of a task at a robot's position (any cost the ranges allow is above it)."""


def _lift_zero(costs: ArrayLike) -> Any:
    """A copy of calculated costs with 0 (a task at the robot's position) raised to ``ZERO_COST``."""
    try:
        C = np.array(costs, dtype=np.float64)
    except (TypeError, ValueError):
        return costs  # _validated names the problem
    C[C == 0] = ZERO_COST
    return C


@dataclass(frozen=True, eq=False)
class InstantCosts:
    """The commands of a log turned into instantaneous costs, conflicts refused.

    Attributes
    ----------
    directives : Directives
        The resolved log without the refused commands.
    modified : ModifiedCosts
        The modified costs for the allocator (conflict-free).
    conflicts : tuple of str
        The conflicts of the whole log, before any command was refused.
    refused : tuple of str
        Labels of the commands refused by the ``reject`` policy.
    """

    directives: Directives
    modified: ModifiedCosts
    conflicts: tuple[str, ...]
    refused: tuple[str, ...]


def instant_pipeline(
    instance: Instance,
    commands: CommandLog | Sequence[Command] = (),
    *,
    done: Collection[str] = (),
    costs: ArrayLike | None = None,
) -> InstantCosts:
    """Resolve the log, modify the costs and refuse the newest conflicting commands.

    Parameters
    ----------
    instance : Instance
        The mission to allocate (mission edits already applied).
    commands : CommandLog or sequence of Command
        The supervisor's commands; mission edits among them are ignored here.
    done : collection of str
        Ids of completed tasks (commands about them lapse).
    costs : array_like, shape (n, m), optional
        Calculated costs; default :func:`instant_costs` of ``instance`` (a 0, a task at the
        robot's position, counts as ``ZERO_COST``).

    Returns
    -------
    InstantCosts
        When hard commands conflict, the newest conflicting ones are refused
        (:func:`refuse_newest`), the log is resolved again without them (so
        the older commands they overrode apply again) and the costs are
        modified from that.
    """
    log = commands if isinstance(commands, CommandLog) else CommandLog(tuple(commands))
    C = instant_costs(instance) if costs is None else _validated(_lift_zero(costs), (instance.n, instance.m))
    directives = log.resolve(instance, done)
    modified = modify_costs(C, directives)
    if not modified.conflicts:
        return InstantCosts(directives, modified, (), ())
    refused = refuse_newest(C, directives)
    kept = log.without(set(refused)).resolve(instance, done)
    return InstantCosts(kept, modify_costs(C, kept), modified.conflicts, refused)


def violations(
    assignment: ArrayLike | Any,
    directives: Directives,
    robot_ids: Sequence[str] | None = None,
    task_ids: Sequence[str] | None = None,
) -> tuple[str, ...]:
    """Hard commands an instantaneous allocation breaks.

    Parameters
    ----------
    assignment : array_like of int, shape (n,), or an object with ``.tasks``
        Task index of each robot, ``-1`` for none (e.g. an
        :class:`tasking.allocation.allocators.Assignment`).
    directives : Directives
        The resolved commands the allocation must obey.
    robot_ids, task_ids : sequence of str, optional
        Names for the messages (default ``robot <i>`` / ``task <j>``).

    Returns
    -------
    tuple of str
        One message per forbidden pair taken (forbid or interrupt), per
        hard assignment not met and per breach of a hard constraint object
        (checked on the one-task routes: a same-robot set with two of its
        tasks assigned, a precedence whose ``after`` is assigned without
        ``before``, a route limit); empty when every hard command holds.
    """
    tasks = np.asarray(getattr(assignment, "tasks", assignment), dtype=np.int64)
    n, m = directives.shape
    if tasks.shape != (n,):
        raise ValueError(f"assignment: shape {tasks.shape} does not match the {n} robots")

    def rid(i: int) -> str:
        return robot_ids[i] if robot_ids is not None else f"robot {i}"

    def tid(j: int) -> str:
        return task_ids[j] if task_ids is not None else f"task {j}"

    out: list[str] = []
    busy = np.flatnonzero(tasks >= 0)
    src = directives.pairs.source_at(busy, tasks[busy]) if busy.size else busy
    for i, s in zip(busy.tolist(), src.tolist(), strict=True):
        if s >= 0:  # a forbidden pair (forbid or interrupt)
            out.append(f"{rid(i)} does {tid(int(tasks[i]))} against '{directives.labels[s]}'")
    for a in directives.assignments:
        holders = np.flatnonzero(tasks == a.task)
        if holders.size == 0 or int(holders[0]) not in a.robots:
            out.append(f"'{a.label}' does not hold: {tid(a.task)} is not on an allowed robot")
    inst = directives.instance
    hard = [c for c in directives.constraints if c.hard]
    if hard and inst is not None:  # constraint objects check the one-task routes
        from tasking.plan import evaluate

        routes = {
            r.id: ((inst.tasks[int(tasks[i])].id,) if tasks[i] >= 0 else ())
            for i, r in enumerate(inst.robots)
        }
        ev = evaluate(inst, routes, 1, precedences=directives.precedences(inst))
        for c in hard:
            out.extend(c.check(inst, routes, ev))
    return tuple(out)
