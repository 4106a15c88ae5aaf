"""The dense implementation of the instantaneous pipeline, kept as an independent slow reference.

This is ``CommandLog.resolve`` and ``tasking.allocation.modifiers`` as they were before the
factored directives (commit 88b2bf2): every directive is a dense (n, m)
array, combined by ``np.where`` passes.  ``tests/test_pipeline_fast.py``
checks that the fast path gives exactly the same directives, modified costs,
provenance, conflicts and lapsed commands on random logs.  Not for use
outside the tests.
"""

from __future__ import annotations

import functools
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import csr_array
from scipy.sparse.csgraph import maximum_bipartite_matching

from tasking.commands import (
    Assign,
    CommandError,
    ExcludeSequence,
    Forbid,
    Group,
    Interrupt,
    Prefer,
    Resume,
)
from tasking.commands.recency import CommandLog, ResolvedAssign, ResolvedExclude, ResolvedGroup
from tasking.constraints.base import Constraint
from tasking.instance import Instance

BoolArray = NDArray[np.bool_]
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class DenseDirectives:
    """The old ``Directives``: dense (n, m) arrays."""

    cost_factor: FloatArray
    pair_factors: tuple[tuple[IntArray, IntArray, IntArray, float], ...]
    forbidden: BoolArray
    forbid_source: IntArray
    interrupted: BoolArray
    assignments: tuple[ResolvedAssign, ...]
    groups: tuple[ResolvedGroup, ...]
    exclusions: tuple[ResolvedExclude, ...]
    soft_deadlines: tuple[tuple[int, float], ...]
    labels: tuple[str, ...]
    lapsed: tuple[str, ...] = ()
    constraints: tuple[Constraint, ...] = ()
    instance: Instance | None = None

    def precedences(self, instance: Instance | None = None) -> tuple[tuple[str, str, float], ...]:
        """Completion-time couplings of the constraints in force."""
        inst = instance if instance is not None else self.instance
        if inst is None:
            return ()
        return tuple(pr for c in self.constraints for pr in c.schedule_precedences(inst))


def resolve_dense(log: CommandLog, instance: Instance, done: Collection[str] = ()) -> DenseDirectives:
    """The old ``CommandLog.resolve``."""
    n, m = instance.n, instance.m
    cmds = log.allocation_commands
    labels = tuple(c.label for c in cmds)
    # Two layers, combined per pair by the newer stamp at the end: per-task vectors for
    # commands that target every robot, and dense (n, m) arrays, allocated only when some
    # command targets a subset of robots.  Writing every robot x task-type pair per command
    # was the bottleneck on large logs.
    layers = _Layers(n, m)
    int_stamp = np.full(n, -1, dtype=np.int64)
    int_ever = np.full(n, -1, dtype=np.int64)  # a resume does not revive what an interrupt replaced
    int_src = np.full(n, -1, dtype=np.int64)
    soft_int = np.ones(n)
    types = np.array([t.type for t in instance.tasks], dtype=object)
    by_type = {tp: np.flatnonzero(types == tp) for tp in set(types.tolist())}
    lapsed: list[str] = []
    assigns: list[tuple[int, Assign, int, IntArray]] = []  # (log pos, cmd, task, robots)
    groups: list[ResolvedGroup] = []
    excl: list[ResolvedExclude] = []
    pair_f: list[tuple[IntArray, IntArray, IntArray, float]] = []
    soft_dl: list[tuple[int, float]] = []
    objects: list[Constraint] = []
    done_set = set(done)

    def robots_of(ids: tuple[str, ...] | None, pos: int) -> IntArray:
        if ids is None:
            return np.arange(n, dtype=np.int64)
        out = []
        for r in ids:
            try:
                out.append(instance.robot_index(r))
            except KeyError:
                raise CommandError(f"'{labels[pos]}'", f"unknown robot {r!r}") from None
        return np.array(out, dtype=np.int64)

    def task_of(tid: str, pos: int) -> int | None:
        try:
            return instance.task_index(tid)
        except KeyError:
            if tid in done_set:
                return None
            raise CommandError(f"'{labels[pos]}'", f"unknown task {tid!r}") from None

    def tasks_of(ids: tuple[str, ...] | None, tps: tuple[str, ...] | None, pos: int) -> IntArray:
        if ids is None and tps is None:
            return np.arange(m, dtype=np.int64)
        sel = np.zeros(m, dtype=bool)
        for tid in ids or ():
            j = task_of(tid, pos)
            if j is not None:
                sel[j] = True
        for tp in tps or ():
            if tp not in by_type:
                raise CommandError(f"'{labels[pos]}'", f"no task has type {tp!r}")
            sel[by_type[tp]] = True
        return np.flatnonzero(sel).astype(np.int64)

    for pos, c in enumerate(cmds):
        stamp = int(c.stamp or 0)
        if isinstance(c, Forbid):
            ri = None if c.robots is None else robots_of(c.robots, pos)
            tj = tasks_of(c.tasks, c.task_types, pos)
            if c.hard:
                layers.forbid(ri, tj, stamp, pos)
            else:
                layers.prefer(ri, tj, stamp, c.factor)
        elif isinstance(c, Prefer):
            ri = None if c.robots is None else robots_of(c.robots, pos)
            layers.prefer(ri, tasks_of(c.tasks, c.task_types, pos), stamp, c.factor)
        elif isinstance(c, Interrupt):
            i = int(robots_of((c.robot,), pos)[0])
            if c.hard:
                int_stamp[i], int_src[i], int_ever[i] = stamp, pos, stamp
            else:  # a newer soft interrupt replaces a hard one, as a soft forbid does a forbid
                soft_int[i] = c.factor
                int_stamp[i], int_src[i] = -1, -1
        elif isinstance(c, Resume):
            i = int(robots_of((c.robot,), pos)[0])
            int_stamp[i], int_src[i], soft_int[i] = -1, -1, 1.0
        elif isinstance(c, Assign):
            j = task_of(c.task, pos)
            ri = robots_of((c.robot,) if c.robot else None, pos)
            if j is None:
                lapsed.append(f"{c.label}: task {c.task} is done")
            elif c.hard:
                assigns.append((pos, c, j, ri))
            else:
                layers.prefer(None if c.robot is None else ri, np.array([j]), stamp, c.factor)
                if c.deadline is not None:
                    soft_dl.append((j, c.deadline))
        elif isinstance(c, Group):
            js = [task_of(t, pos) for t in c.tasks]
            live = tuple(j for j in js if j is not None)
            if len(live) < len(js):
                lapsed.append(f"{c.label}: some grouped tasks are done")
                continue
            if c.hard:
                groups.append(ResolvedGroup(live, c.k, c.label))
            else:
                a, b = np.array(live)[:, None], np.array(live)[None, :]
                aa, bb = np.broadcast_arrays(a, b)
                off = aa != bb
                for i in range(n):
                    pair_f.append((np.full(off.sum(), i), aa[off], bb[off], c.factor))
        elif isinstance(c, Constraint):
            reason = c.lapse(instance, done_set)
            if reason:
                lapsed.append(reason)
            else:
                objects.append(c)
        elif isinstance(c, ExcludeSequence):
            ri = robots_of(c.robots, pos)
            ab = [(task_of(a, pos), task_of(b, pos)) for a, b in c.pairs]
            ab_live = [(a, b) for a, b in ab if a is not None and b is not None]
            if not ab_live:
                lapsed.append(f"{c.label}: its tasks are done")
                continue
            a_arr = np.array([a for a, _ in ab_live], dtype=np.int64)
            b_arr = np.array([b for _, b in ab_live], dtype=np.int64)
            rr = np.repeat(ri, a_arr.size)
            aa, bb = np.tile(a_arr, ri.size), np.tile(b_arr, ri.size)
            if c.hard:
                excl.append(ResolvedExclude(rr, aa, bb, c.label))
            else:
                pair_f.append((rr, aa, bb, c.factor))
    pref_stamp, factor, forbid_stamp, forbid_src = layers.combine()
    # forbid against prefer: the newer one wins on the pair
    forbidden = (forbid_stamp >= 0) & (forbid_stamp > pref_stamp)
    factor = np.where(forbidden, 1.0, factor) * soft_int[:, None]
    src = np.where(forbidden, forbid_src, -1)
    interrupted = int_stamp >= 0
    resolved: list[ResolvedAssign] = []
    override = np.zeros((n, m), dtype=bool)
    for _pos, c, j, ri in assigns:
        stamp = int(c.stamp or 0)
        # a newer forbid or interrupt replaced the assignment on the pair for good, even if a
        # still newer prefer or resume later lifted that forbid or interrupt
        holds = ri[(stamp > forbid_stamp[ri, j]) & (stamp > int_ever[ri])]
        if holds.size == 0:
            lapsed.append(f"{c.label}: overridden by a newer forbid or interrupt")
            continue
        override[holds, j] = True
        resolved.append(ResolvedAssign(j, tuple(holds.tolist()), c.within_first, c.deadline, c.label))
    forbidden &= ~override
    by_interrupt = interrupted[:, None] & ~override & ~forbidden
    forbidden |= by_interrupt
    src = np.where(by_interrupt, int_src[:, None], np.where(override, -1, src))
    return DenseDirectives(
        cost_factor=factor,
        pair_factors=tuple(pair_f),
        forbidden=forbidden,
        forbid_source=src,
        interrupted=interrupted,
        assignments=tuple(resolved),
        groups=tuple(groups),
        exclusions=tuple(excl),
        soft_deadlines=tuple(soft_dl),
        labels=labels,
        lapsed=tuple(lapsed),
        constraints=tuple(objects),
        instance=instance,
    )


class _Layers:
    """Latest preference and forbid per pair, kept per task where a command covers all robots."""

    def __init__(self, n: int, m: int) -> None:
        self.n, self.m = n, m
        self.g_pref = np.full(m, -1, dtype=np.int32)
        self.g_factor = np.ones(m)
        self.g_forbid = np.full(m, -1, dtype=np.int32)
        self.g_src = np.full(m, -1, dtype=np.int32)
        self.d: dict[str, NDArray[Any]] | None = None

    def _dense(self) -> dict[str, NDArray[Any]]:
        if self.d is None:
            n, m = self.n, self.m
            self.d = {
                "pref": np.full((n, m), -1, dtype=np.int32),
                "factor": np.ones((n, m)),
                "forbid": np.full((n, m), -1, dtype=np.int32),
                "src": np.full((n, m), -1, dtype=np.int32),
            }
        return self.d

    def prefer(self, robots: IntArray | None, tasks: IntArray, stamp: int, factor: float) -> None:
        if robots is None:
            self.g_pref[tasks], self.g_factor[tasks] = stamp, factor
        else:
            d, ix = self._dense(), np.ix_(robots, tasks)
            d["pref"][ix], d["factor"][ix] = stamp, factor

    def forbid(self, robots: IntArray | None, tasks: IntArray, stamp: int, pos: int) -> None:
        if robots is None:
            self.g_forbid[tasks], self.g_src[tasks] = stamp, pos
        else:
            d, ix = self._dense(), np.ix_(robots, tasks)
            d["forbid"][ix], d["src"][ix] = stamp, pos

    def combine(self) -> tuple[IntArray, FloatArray, IntArray, IntArray]:
        """Per-pair (pref stamp, factor, forbid stamp, forbid source)."""
        shape = (self.n, self.m)
        if self.d is None:
            return (
                np.broadcast_to(self.g_pref, shape),
                np.broadcast_to(self.g_factor, shape),
                np.broadcast_to(self.g_forbid, shape),
                np.broadcast_to(self.g_src, shape),
            )
        d = self.d
        newer_pref = d["pref"] > self.g_pref
        newer_forbid = d["forbid"] > self.g_forbid
        return (
            np.where(newer_pref, d["pref"], self.g_pref),
            np.where(newer_pref, d["factor"], self.g_factor),
            np.where(newer_forbid, d["forbid"], self.g_forbid),
            np.where(newer_forbid, d["src"], self.g_src),
        )


@dataclass(frozen=True, eq=False)
class _Provenance:
    """What decides each pair, kept sparse: the full array is built only on request."""

    forbidden: BoolArray
    forbid_source: IntArray
    interrupted: BoolArray
    column_of: dict[int, int]  # commanded task -> row of col_src
    col_src: IntArray  # (commanded tasks, n): level-2 source of the pairs of those tasks
    bound: dict[int, int]  # robot bound to one task -> newest such assignment
    extra_src: IntArray | None = None  # (n, m): constraint object that made the pair impossible, or -1

    def at(self, i: int, j: int) -> int:
        forbidden = bool(self.forbidden[i, j])
        if forbidden and self.interrupted[i]:  # 1. autonomy
            return int(self.forbid_source[i, j])
        k = self.column_of.get(j)
        if k is not None:  # 2. fixed assignment, column of a commanded task
            return int(self.col_src[k, i])
        if i in self.bound:  # 2. fixed assignment, row of a bound robot
            return self.bound[i]
        if forbidden:  # 3. forbidden
            return int(self.forbid_source[i, j])
        return int(self.extra_src[i, j]) if self.extra_src is not None else -1  # 3b. constraint objects

    def array(self) -> IntArray:
        F = self.forbidden
        source = np.where(F, self.forbid_source, -1).astype(np.int64, copy=False)
        if self.extra_src is not None:
            source = np.where(F, source, self.extra_src).astype(np.int64, copy=False)
        for r, lab in self.bound.items():
            source[r] = np.where(F[r], source[r], lab) if self.interrupted[r] else lab
        if self.column_of:
            q = np.fromiter(self.column_of, dtype=np.int64, count=len(self.column_of))
            level1 = self.interrupted[:, None] & F[:, q]
            source[:, q] = np.where(level1, source[:, q], self.col_src[list(self.column_of.values())].T)
        source.setflags(write=False)
        return source


@dataclass(frozen=True, eq=False)
class DenseModified:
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
        The soft factors applied (``Directives.cost_factor``).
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
    factor: FloatArray = field(repr=False)
    _provenance: _Provenance = field(repr=False)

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
        f = float(self.factor[i, j])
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


def _label_index(directives: DenseDirectives) -> dict[str, int]:
    return {lab: k for k, lab in enumerate(directives.labels)}


def _layer(costs: FloatArray, assignments: Sequence[ResolvedAssign], index: dict[str, int]) -> _Layer:
    n = costs.shape[0]
    groups: dict[int, list[tuple[int, tuple[int, ...]]]] = {}
    singles: dict[int, list[tuple[int, int]]] = {}
    for a in assignments:
        lab = index[a.label]
        groups.setdefault(a.task, []).append((lab, a.robots))
        if len(a.robots) == 1:
            singles.setdefault(a.robots[0], []).append((a.task, lab))
    tasks = np.fromiter(groups, dtype=np.int64, count=len(groups))
    pos = {int(q): k for k, q in enumerate(tasks)}
    nq = tasks.size
    allowed = np.ones((nq, n), dtype=bool)
    excl_src = np.full((nq, n), -1, dtype=np.int64)
    newest = np.empty(nq, dtype=np.int64)
    for k, q in enumerate(tasks):
        for lab, robots in groups[int(q)]:
            outside = np.ones(n, dtype=bool)
            outside[np.array(robots, dtype=np.int64)] = False
            allowed[k] &= ~outside
            excl_src[k, outside] = lab  # in log order: the newest excluding assignment wins
            newest[k] = lab
    block_src = np.full((nq, n), -1, dtype=np.int64)
    bound_last: dict[int, int] = {}
    for r, lst in singles.items():
        col = block_src[:, r]
        for q, lab in lst:
            keep = col[pos[q]]
            col[:] = lab
            col[pos[q]] = keep
        bound_last[r] = lst[-1][1]
    blocked = block_src >= 0
    finite = np.isfinite(costs[:, tasks].T) if nq else np.zeros((0, n), dtype=bool)
    zero = allowed & ~blocked & finite
    src = np.where(allowed, np.where(blocked, block_src, newest[:, None]), np.maximum(excl_src, block_src))
    by_task = tuple(tuple(lab for lab, _ in groups[int(q)]) for q in tasks)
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
    adj = [np.flatnonzero(zero[k]).tolist() for k in range(nq)]
    robot_task = np.full(n, -1, dtype=np.int64)
    task_robot = np.full(nq, -1, dtype=np.int64)
    for k in range(nq):
        parent: dict[int, int] = {}  # robot -> task it was reached from
        frontier = [k]
        end = -1
        while frontier and end < 0:
            nxt: list[int] = []
            for t in frontier:
                for i in adj[t]:
                    if i in parent:
                        continue
                    parent[i] = t
                    if robot_task[i] < 0:
                        end = i
                        break
                    nxt.append(int(robot_task[i]))
                if end >= 0:
                    break
            frontier = nxt
        while end >= 0:  # flip the augmenting path back to task k
            t = parent[end]
            prev = int(task_robot[t])
            robot_task[end], task_robot[t] = t, end
            end = prev if t != k else -1
    return task_robot, robot_task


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


def _validated(costs: ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    try:
        C = np.asarray(costs, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError("costs: must be a numeric (n, m) array") from None
    if C.ndim != 2:
        raise ValueError(f"costs: must be a 2-D (n, m) array, got {C.ndim} dimension(s)")
    if C.shape != shape:
        raise ValueError(f"costs: shape {C.shape} does not match the directives' (n, m) = {shape}")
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
    return C


def modify_dense(costs: ArrayLike, directives: DenseDirectives) -> DenseModified:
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
    DenseModified
        The modified costs, the deciding command of each pair and the
        conflicts between hard commands.

    Raises
    ------
    ValueError
        ``costs`` is not an (n, m) array matching the directives, or holds a
        NaN, a negative or a zero cost (the message names the cell).
    """
    C = _validated(costs, directives.forbidden.shape)
    F = directives.forbidden
    out = np.multiply(C, directives.cost_factor)  # level 4: preferences
    extra_src = _constraint_costs(C, directives, out)  # level 3b: constraint objects
    np.copyto(out, np.inf, where=F)  # levels 1 and 3: forbidden pairs (interrupts included)
    layer = _layer(C, directives.assignments, _label_index(directives))
    for r in layer.bound_last:  # level 2: a robot bound to one task (its own column follows)
        out[r] = np.inf
    if layer.tasks.size:  # level 2: the columns of the commanded tasks
        out[:, layer.tasks] = np.where(layer.zero, 0.0, np.inf).T
    conflicts, sets = _conflicts(layer, directives.labels)
    original = C.view()
    for arr in (out, original):
        arr.setflags(write=False)
    provenance = _Provenance(
        forbidden=F,
        forbid_source=directives.forbid_source,
        interrupted=directives.interrupted,
        column_of={int(q): k for k, q in enumerate(layer.tasks)},
        col_src=layer.src,
        bound=dict(layer.bound_last),
        extra_src=extra_src,
    )
    return DenseModified(
        costs=out,
        labels=directives.labels,
        conflicts=conflicts,
        conflict_sets=sets,
        original=original,
        factor=directives.cost_factor,
        _provenance=provenance,
    )


def _constraint_costs(C: FloatArray, directives: DenseDirectives, out: FloatArray) -> IntArray | None:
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


def refuse_dense(costs: ArrayLike, directives: DenseDirectives) -> tuple[str, ...]:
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
    C = _validated(costs, directives.forbidden.shape)
    index = _label_index(directives)
    assigns = directives.assignments
    if _feasible(_layer(C, assigns, index)):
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


def violations_dense(
    assignment: ArrayLike | Any,
    directives: DenseDirectives,
    robot_ids: Sequence[str] | None = None,
    task_ids: Sequence[str] | None = None,
) -> tuple[str, ...]:
    """Hard commands an instantaneous allocation breaks.

    Parameters
    ----------
    assignment : array_like of int, shape (n,), or an object with ``.tasks``
        Task index of each robot, ``-1`` for none (e.g. an
        :class:`tasking.allocators.Assignment`).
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
    n, m = directives.forbidden.shape
    if tasks.shape != (n,):
        raise ValueError(f"assignment: shape {tasks.shape} does not match the {n} robots")

    def rid(i: int) -> str:
        return robot_ids[i] if robot_ids is not None else f"robot {i}"

    def tid(j: int) -> str:
        return task_ids[j] if task_ids is not None else f"task {j}"

    out: list[str] = []
    for i in np.flatnonzero(tasks >= 0):
        j = int(tasks[i])
        if directives.forbidden[i, j]:
            lab = directives.labels[int(directives.forbid_source[i, j])]
            out.append(f"{rid(int(i))} does {tid(j)} against '{lab}'")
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
