"""The command log: mission edits with supervisor authority, and recency on pairs.

Recency (thesis 5.3.3), applied per robot-task pair only:

- A newer command on a pair replaces an older one of the opposite meaning
  on that pair alone: assign against forbid or interrupt, and forbid against
  prefer (a soft assign counts as a preference).  Forbid, then prefer, means
  prefer; prefer, then forbid, means forbid.  The newest preference on a
  pair sets its factor.
- An explicit assignment newer than a forbid or an interrupt holds for that
  one task; when the task is done the older command applies again (it still
  covers every other pair).  A forbid or interrupt newer than an assignment
  makes the assignment lapse on that pair; an assignment that holds on no
  pair lapses and is reported.
- Resume cancels an older interrupt of the robot.
- Every other hard command binds together with the rest.  A set of them
  that cannot all hold is infeasible and handled by the planner's policy;
  nothing is dropped silently.
- A command about a task that is already done, or that the supervisor
  deleted, lapses.
- A newer soft interrupt replaces a hard one (as a soft forbid does a forbid).

Mission edits (add, delete, modify) are applied in order before allocation.
Fields a supervisor modified are locked: :meth:`MissionState.robot_update`
refuses to overwrite them until an :class:`~tasking.commands.UnlockTask`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from formulations.requirements import AssignReq, ExcludeReq, ForbidReq, GroupReq, Requirement
from tasking.commands import (
    AddTask,
    Assign,
    Command,
    CommandError,
    DeleteTask,
    ExcludeSequence,
    Forbid,
    Group,
    Interrupt,
    ModifyTask,
    Prefer,
    Resume,
    UnlockTask,
)
from tasking.constraints.base import Constraint
from tasking.instance import Instance, InstanceError, geometric_costs

__all__ = [
    "EDIT_KINDS",
    "RESOLVED_KINDS",
    "CommandLog",
    "Directives",
    "MissionState",
    "PairDirectives",
    "ResolvedAssign",
    "ResolvedExclude",
    "ResolvedForbid",
    "ResolvedGroup",
    "UnhandledCommandError",
]

BoolArray = NDArray[np.bool_]
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
Int32Array = NDArray[np.int32]

_EDITS = (AddTask, DeleteTask, ModifyTask, UnlockTask)


class _Resolved:
    """The constraint protocol (:class:`tasking.constraints.ConstraintLike`) for resolved thesis commands.

    They are always hard (their soft forms are cost factors, applied to the
    instance); their MILP rows come from :meth:`Directives.requirements`.
    """

    hard: bool = True
    label: str

    @property
    def penalty(self) -> float:
        """Never soft: no price."""
        return 0.0

    def check(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> list[str]:
        """Breaches in the supervisor's words."""
        raise NotImplementedError

    def violation(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> float:
        """Number of breaches."""
        return float(len(self.check(instance, routes, evaluation)))

    def schedule_precedences(self, instance: Instance) -> tuple[tuple[str, str, float], ...]:
        """No completion-time couplings."""
        return ()


def _positions(instance: Instance, routes: Mapping[str, Sequence[str]]) -> dict[int, tuple[int, int]]:
    pos: dict[int, tuple[int, int]] = {}
    for rid, route in routes.items():
        i = instance.robot_index(rid)
        for k, tid in enumerate(route):
            pos[instance.task_index(tid)] = (i, k)
    return pos


@dataclass(frozen=True)
class ResolvedAssign(_Resolved):
    """A hard assignment that holds: ``task`` on one of ``robots``."""

    task: int
    robots: tuple[int, ...]
    within_first: int | None
    deadline: float | None
    label: str

    def check(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> list[str]:
        """The task is on an allowed robot, within its slots and by its deadline."""
        pos = _positions(instance, routes)
        tid = instance.tasks[self.task].id
        if self.task not in pos or pos[self.task][0] not in self.robots:
            return [f"'{self.label}' does not hold: {tid} is not on an allowed robot"]
        out = []
        if self.within_first is not None and pos[self.task][1] >= self.within_first:
            out.append(f"'{self.label}' does not hold: {tid} is task {pos[self.task][1] + 1}")
        done = evaluation.completion_times[tid]
        if self.deadline is not None and done > self.deadline + 1e-6:
            out.append(f"'{self.label}' does not hold: {tid} completes at {done:g}")
        return out


@dataclass(frozen=True)
class ResolvedGroup(_Resolved):
    """A hard group: one robot takes at least ``k`` of ``tasks``."""

    tasks: tuple[int, ...]
    k: int
    label: str

    def check(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> list[str]:
        """Some robot has ``k`` of the tasks."""
        pos = _positions(instance, routes)
        counts = [sum(1 for j in self.tasks if pos.get(j, (-1,))[0] == i) for i in range(instance.n)]
        if max(counts, default=0) < self.k:
            return [f"'{self.label}' does not hold: no robot has {self.k} of the tasks"]
        return []


@dataclass(frozen=True)
class ResolvedExclude(_Resolved):
    """Hard exclusions: robot ``robots[q]`` never does ``b[q]`` right after ``a[q]``."""

    robots: IntArray
    a: IntArray
    b: IntArray
    label: str

    def check(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> list[str]:
        """No excluded move is made."""
        banned = {(int(i), int(a), int(b)) for i, a, b in zip(self.robots, self.a, self.b, strict=True)}
        out = []
        for rid, route in routes.items():
            i = instance.robot_index(rid)
            for t1, t2 in zip(route[:-1], route[1:], strict=False):
                if (i, instance.task_index(t1), instance.task_index(t2)) in banned:
                    out.append(f"{rid} does {t1} then {t2} against '{self.label}'")
        return out


@dataclass(frozen=True)
class ResolvedForbid(_Resolved):
    """Hard forbidden pairs of one command (forbid or interrupt), after recency."""

    robots: IntArray
    tasks: IntArray
    label: str

    def check(self, instance: Instance, routes: Mapping[str, Sequence[str]], evaluation: Any) -> list[str]:
        """No robot does a task forbidden to it."""
        banned = set(zip(self.robots.tolist(), self.tasks.tolist(), strict=True))
        out = []
        for rid, route in routes.items():
            i = instance.robot_index(rid)
            for tid in route:
                if (i, instance.task_index(tid)) in banned:
                    out.append(f"{rid} does {tid} against '{self.label}'")
        return out


class UnhandledCommandError(CommandError):
    """A command of a kind that :meth:`CommandLog.resolve` has no rule for.

    Raised instead of dropping the command: every allocation command kind of
    :mod:`tasking.commands` (and every constraint object) has an entry in the
    resolver's dispatch table; a new kind must be given one.
    """


@dataclass(frozen=True, eq=False)
class PairDirectives:
    """Recency on robot-task pairs, held factored instead of as dense (n, m) layers.

    The allocation commands are numbered by log position (the order of their
    stamps).  Three layers record, for the pairs they cover, the position of
    the newest command about the pair (``*_win``: a preference, a soft form
    or a hard forbid) and of the newest hard forbid (``*_forbid``), ``-1``
    where none:

    - per task, shape (m,): commands that address every robot;
    - per robot and task type, shape (n, T): commands that address a subset
      of the robots and task types (or all tasks);
    - sparse pairs (sorted unique keys ``i * m + j``): commands that address
      a subset of the robots and an explicit list of tasks.

    The newest command on a pair is the maximum over the layers; the pair is
    forbidden by a forbid when that command is a hard forbid, and otherwise
    carries the command's soft factor (thesis 5.3.3: forbid against prefer,
    the newer wins).  The interrupts are per robot, and ``override_key``
    lists the pairs where a holding assignment lifts a forbid or interrupt.
    The dense arrays of :class:`Directives` (``cost_factor``, ``forbidden``,
    ``forbid_source``) are computed from this on first access only.

    Attributes
    ----------
    n, m : int
        Robots and tasks.
    is_forbid : ndarray of bool, shape (K,)
        Whether the command at each log position is a hard forbid.
    factor_of : ndarray of float, shape (K,)
        Soft factor of the command at each log position (1 for the others).
    task_type : ndarray of int32, shape (m,)
        Column of each task in the per-type layer.
    task_win, task_forbid : ndarray of int32, shape (m,)
        Per-task layer.
    type_win, type_forbid : ndarray of int32, shape (n, T)
        Per robot and task type layer.
    pair_key : ndarray of int64, shape (P,)
        Sorted unique ``i * m + j`` of the sparse layer.
    pair_win, pair_forbid : ndarray of int32, shape (P,)
        Sparse layer.
    interrupt_source : ndarray of int64, shape (n,)
        Log position of the hard interrupt in force on each robot, ``-1``.
    soft_interrupt : ndarray of float, shape (n,)
        Soft-interrupt factor of each robot (1 for none).
    override_key : ndarray of int64
        Sorted unique ``i * m + j`` of the pairs a holding assignment lifts.
    """

    n: int
    m: int
    is_forbid: BoolArray
    factor_of: FloatArray
    task_type: Int32Array
    task_win: Int32Array
    task_forbid: Int32Array
    type_win: Int32Array
    type_forbid: Int32Array
    pair_key: IntArray
    pair_win: Int32Array
    pair_forbid: Int32Array
    interrupt_source: IntArray
    soft_interrupt: FloatArray
    override_key: IntArray

    def _newest(self, rows: IntArray, cols: IntArray, forbid: bool) -> IntArray:
        """Newest command (or hard forbid) at the pairs ``(rows[k], cols[k])``, ``-1`` for none."""
        task, typ, pair = (
            (self.task_forbid, self.type_forbid, self.pair_forbid)
            if forbid
            else (self.task_win, self.type_win, self.pair_win)
        )
        out = np.maximum(task[cols], typ[rows, self.task_type[cols]]).astype(np.int64)
        if self.pair_key.size:
            found, at = _lookup(self.pair_key, rows * self.m + cols)
            np.maximum(out, np.where(found, pair[at], -1), out=out)
        return out

    def newest_at(self, rows: ArrayLike, cols: ArrayLike) -> IntArray:
        """Log position of the newest preference, soft form or forbid on each pair, ``-1``."""
        return self._newest(*_pairs(rows, cols), forbid=False)

    def newest_forbid_at(self, rows: ArrayLike, cols: ArrayLike) -> IntArray:
        """Log position of the newest hard forbid on each pair (even if a newer prefer lifted it)."""
        return self._newest(*_pairs(rows, cols), forbid=True)

    def source_at(self, rows: ArrayLike, cols: ArrayLike) -> IntArray:
        """``Directives.forbid_source`` at the pairs: the forbid or interrupt in force, ``-1``."""
        i, j = _pairs(rows, cols)
        w = self._newest(i, j, forbid=False)
        by_forbid = self._forbid_lut()[w + 1]
        src = np.where(by_forbid, w, self.interrupt_source[i])
        if self.override_key.size:
            src[_lookup(self.override_key, i * self.m + j)[0]] = -1
        return src

    def factor_at(self, rows: ArrayLike, cols: ArrayLike) -> FloatArray:
        """``Directives.cost_factor`` at the pairs."""
        i, j = _pairs(rows, cols)
        w = self._newest(i, j, forbid=False) + 1
        f = np.where(self._forbid_lut()[w], 1.0, self._factor_lut()[w])
        return f * self.soft_interrupt[i]

    def _forbid_lut(self) -> BoolArray:
        """``is_forbid`` by log position + 1 (0: no command)."""
        return np.concatenate(([False], self.is_forbid))

    def _factor_lut(self) -> FloatArray:
        """``factor_of`` by log position + 1 (0: no command, factor 1)."""
        return np.concatenate(([1.0], self.factor_of))

    def dense_newest(self) -> Int32Array:
        """(n, m) log position of the newest command on every pair (the layers combined)."""
        n, m = self.n, self.m
        W = np.take(self.type_win, self.task_type, axis=1)
        np.maximum(W, self.task_win, out=W)
        if self.pair_key.size:
            flat = W.reshape(-1)
            flat[self.pair_key] = np.maximum(flat[self.pair_key], self.pair_win)
        return W.reshape(n, m)

    def dense(self) -> tuple[FloatArray, BoolArray, IntArray]:
        """The dense ``(cost_factor, forbidden, forbid_source)`` of :class:`Directives`."""
        W = self.dense_newest()
        by_forbid = self._forbid_lut()[W + 1]
        factor = np.where(by_forbid, 1.0, self._factor_lut()[W + 1]) * self.soft_interrupt[:, None]
        src = np.where(by_forbid, W.astype(np.int64), self.interrupt_source[:, None])
        if self.override_key.size:
            src.reshape(-1)[self.override_key] = -1
        forbidden = src >= 0
        for a in (factor, forbidden, src):
            a.setflags(write=False)
        return factor, forbidden, src


def _pairs(rows: ArrayLike, cols: ArrayLike) -> tuple[IntArray, IntArray]:
    i, j = np.broadcast_arrays(np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64))
    return i.ravel(), j.ravel()


def _sorted_unique(a: IntArray) -> IntArray:
    """``np.unique`` of a 1-D integer array by sorting (numpy 2.4's hashing unique is 20x slower)."""
    s = np.sort(a)
    keep = np.ones(s.size, dtype=bool)
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    return s[keep]


def _lookup(keys: IntArray, query: IntArray) -> tuple[BoolArray, IntArray]:
    """Which ``query`` values are in the sorted ``keys``, and where (clipped where absent)."""
    at = np.minimum(np.searchsorted(keys, query), keys.size - 1)
    return keys[at] == query, at


@dataclass(frozen=True)
class Directives:
    """What the command log means for one instance, in indices.

    Attributes
    ----------
    pairs : PairDirectives
        Recency on the robot-task pairs, factored (per task, per robot and
        task type, sparse per pair); :func:`tasking.allocation.modifiers.modify_costs`
        reads it directly.
    pair_factors : tuple of (robots, a, b, factor)
        Soft multipliers on single moves a -> b (soft group and exclude).
    interrupted : ndarray of bool, shape (n,)
        Robots whose autonomy is interrupted (they may still do tasks
        assigned to them by a newer command).
    assignments, groups, exclusions
        Hard commands that hold.
    soft_deadlines : tuple of (task, t_max)
        Soft deadlines from soft assignments.
    labels : tuple of str
        Labels of the commands, by log position.
    lapsed : tuple of str
        Commands that no longer apply, with the reason.
    constraints : tuple of Constraint
        Constraint objects in force (:mod:`tasking.constraints`: precede,
        same robot, different robots, route limit, users' own), hard or soft.
    instance : Instance, optional
        The (edited) instance the log was resolved against.

    The dense per-pair arrays are properties computed on first access (read-only):

    - ``cost_factor``, shape (n, m): soft multiplier on every move of robot
      i into task j (prefer/defer, soft assign, soft forbid, soft interrupt);
    - ``forbidden``, bool, shape (n, m): hard "robot i must not do task j"
      after recency (forbid, interrupt);
    - ``forbid_source``, int, shape (n, m): index into ``labels`` of the
      command behind each forbidden pair, ``-1`` elsewhere.
    """

    pairs: PairDirectives = field(repr=False)
    pair_factors: tuple[tuple[IntArray, IntArray, IntArray, float], ...]
    interrupted: BoolArray
    assignments: tuple[ResolvedAssign, ...]
    groups: tuple[ResolvedGroup, ...]
    exclusions: tuple[ResolvedExclude, ...]
    soft_deadlines: tuple[tuple[int, float], ...]
    labels: tuple[str, ...]
    lapsed: tuple[str, ...] = ()
    constraints: tuple[Constraint, ...] = ()
    instance: Instance | None = None

    @functools.cached_property
    def _dense(self) -> tuple[FloatArray, BoolArray, IntArray]:
        return self.pairs.dense()

    @property
    def cost_factor(self) -> FloatArray:
        """Soft multiplier of every pair, shape (n, m) (computed on first access)."""
        return self._dense[0]

    @property
    def forbidden(self) -> BoolArray:
        """Hard forbidden pairs after recency, shape (n, m) (computed on first access)."""
        return self._dense[1]

    @property
    def forbid_source(self) -> IntArray:
        """Index into ``labels`` of the command behind each forbidden pair, ``-1`` elsewhere."""
        return self._dense[2]

    @property
    def shape(self) -> tuple[int, int]:
        """``(n, m)``."""
        return self.pairs.n, self.pairs.m

    @property
    def has_hard(self) -> bool:
        """True when any hard command holds."""
        return bool(
            self.assignments
            or self.groups
            or self.exclusions
            or any(c.hard for c in self.constraints)
            or self.forbidden.any()
        )

    def forbids(self) -> list[ResolvedForbid]:
        """The hard forbidden pairs, one object per command behind them."""
        pi, pj = np.nonzero(self.forbidden)
        src = self.forbid_source[pi, pj]
        out = []
        for s_ in np.unique(src):
            sel = src == s_
            out.append(
                ResolvedForbid(pi[sel].astype(np.int64), pj[sel].astype(np.int64), self.labels[int(s_)])
            )
        return out

    @property
    def all_constraints(self) -> tuple[Any, ...]:
        """Every constraint in force as an object of the constraint protocol, log order.

        The resolved thesis commands (forbid and interrupt pairs, assignments,
        groups, exclusions) and the :attr:`constraints`; each has ``label``,
        ``hard``, ``penalty``, ``check``, ``violation`` and
        ``schedule_precedences``.
        """
        items: list[Any] = [
            *self.forbids(),
            *self.assignments,
            *self.groups,
            *self.exclusions,
            *self.constraints,
        ]
        order = {lab: k for k, lab in enumerate(self.labels)}
        return tuple(sorted(items, key=lambda c: order.get(c.label, len(order))))

    def precedences(self, instance: Instance | None = None) -> tuple[tuple[str, str, float], ...]:
        """Completion-time couplings ``(before, after, lag)`` of the constraints in force (hard and soft)."""
        inst = instance if instance is not None else self.instance
        if inst is None:
            return ()
        return tuple(pr for c in self.constraints for pr in c.schedule_precedences(inst))

    def apply(self, instance: Instance) -> Instance:
        """The instance with the soft cost factors and soft deadlines applied."""
        # factors on the shared form (per robot and task, plus sparse moves): no per-robot copy
        pairs = None
        if self.pair_factors:
            idx = [
                np.broadcast_arrays(np.asarray(r), np.asarray(a) + 1, np.asarray(b))
                for r, a, b, _ in self.pair_factors
            ]
            pairs = (
                np.concatenate([x[0].ravel() for x in idx]),
                np.concatenate([x[1].ravel() for x in idx]),
                np.concatenate([x[2].ravel() for x in idx]),
                np.concatenate(
                    [np.full(x[0].size, pf[3]) for x, pf in zip(idx, self.pair_factors, strict=True)]
                ),
            )
        K = instance.costs.scaled(self.cost_factor, pairs)
        tasks = list(instance.tasks)
        for j, t in self.soft_deadlines:
            tasks[j] = replace(tasks[j], t_max=min(tasks[j].t_max, t), t_min=min(tasks[j].t_min, t))
        same_times = instance.times is instance.costs
        return replace(
            instance,
            tasks=tuple(tasks),
            costs=K,
            times=instance.times if not same_times else instance.costs,
        )

    def requirements(self, instance: Instance | None = None) -> list[Requirement]:
        """Index-level constraints of the hard commands and the constraint objects, for the formulations.

        Parameters
        ----------
        instance : Instance, optional
            The instance the constraint objects measure against (the prepared
            one, with soft factors); default: :attr:`instance` with
            :meth:`apply`.

        A constraint object without a model form (only a plan check) adds
        nothing here; :meth:`tasking.planning.milp.Planner.solve` refuses it before
        solving, naming the methods that can enforce it.
        """
        out: list[Requirement] = []
        for f in self.forbids():
            out.append(ForbidReq(label=f.label, robots=f.robots, tasks=f.tasks))
        for a in self.assignments:
            out.append(
                AssignReq(
                    label=a.label,
                    task=a.task,
                    robots=a.robots,
                    within_first=a.within_first,
                    deadline=a.deadline,
                )
            )
        for g in self.groups:
            out.append(GroupReq(label=g.label, tasks=g.tasks, min_tasks=g.k))
        for e in self.exclusions:
            out.append(ExcludeReq(label=e.label, robots=e.robots, a=e.a, b=e.b))
        if self.constraints:
            inst = instance
            if inst is None:
                if self.instance is None:
                    raise ValueError("these directives hold constraint objects: pass the instance")
                inst = self.apply(self.instance)
            for c in self.constraints:
                if "milp" in c.forms() or "circuit" in c.forms():
                    out.extend(c.requirements(inst))
        return out

    def violations(self, instance: Instance, routes: Mapping[str, Sequence[str]]) -> list[str]:
        """Hard commands and constraints that ``routes`` break, checked from the routes alone.

        Every object of :attr:`all_constraints` checks itself against the
        routes' evaluation (with the constraints' precedences).
        """
        from tasking.plan import evaluate

        routes = {r: tuple(ts) for r, ts in routes.items()}
        p = max((len(r) for r in routes.values()), default=1) or 1
        ev = evaluate(instance, routes, p, precedences=self.precedences(instance))
        out: list[str] = []
        for c in self.all_constraints:
            if c.hard:
                out.extend(c.check(instance, routes, ev))
        return out


def _stamped(commands: Iterable[Command]) -> list[Command]:
    out: list[Command] = []
    for k, c in enumerate(commands):
        if not isinstance(c, Command):
            raise CommandError(f"commands[{k}]", f"must be a Command, got {type(c).__name__}")
        out.append(c if c.stamp is not None else replace(c, stamp=k))
    stamps = [c.stamp for c in out]
    if len(set(stamps)) != len(stamps):
        raise CommandError("commands", "two commands share a stamp")
    return sorted(out, key=lambda c: c.stamp or 0)


@dataclass(frozen=True)
class CommandLog:
    """An ordered, immutable set of supervisor commands.

    Parameters
    ----------
    commands : sequence of Command
        In order of issue; a command without a stamp gets its position.
    """

    commands: tuple[Command, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "commands", tuple(_stamped(self.commands)))

    def __len__(self) -> int:
        return len(self.commands)

    def append(self, command: Command) -> CommandLog:
        """A new log with ``command`` as the newest entry."""
        nxt = max((c.stamp or 0 for c in self.commands), default=-1) + 1
        stamp = command.stamp if command.stamp is not None else nxt
        return CommandLog((*self.commands, replace(command, stamp=stamp)))

    def without(self, labels: Collection[str]) -> CommandLog:
        """A new log without the commands whose label is in ``labels``."""
        return CommandLog(tuple(c for c in self.commands if c.label not in labels))

    @property
    def allocation_commands(self) -> tuple[Command, ...]:
        """Commands 4-9 (those that steer allocation)."""
        return tuple(c for c in self.commands if not isinstance(c, _EDITS))

    def hard_labels(self) -> list[str]:
        """Labels of the hard allocation commands, oldest first."""
        return [c.label for c in self.allocation_commands if getattr(c, "hard", False)]

    def apply_edits(self, instance: Instance, state: MissionState | None = None) -> MissionState:
        """Apply add/delete/modify/unlock in order; returns the edited mission."""
        st = state or MissionState(instance)
        for c in self.commands:
            if isinstance(c, _EDITS):
                st = st.apply(c)
        return st

    def resolve(self, instance: Instance, done: Collection[str] = ()) -> Directives:
        """Resolve recency and targets into index-level :class:`Directives`.

        Parameters
        ----------
        instance : Instance
            The (edited) instance to allocate.
        done : collection of str
            Ids of tasks already completed: commands about them lapse instead
            of raising.

        Raises
        ------
        CommandError
            A command names a robot, task or task type that does not exist.
        UnhandledCommandError
            A command of a kind without a resolution rule (never dropped silently).

        Notes
        -----
        The pair directives are held factored (:class:`PairDirectives`): a
        command for every robot writes a per-task vector, one for some robots
        and task types a small (robots x types) matrix, one for some robots
        and listed tasks sparse pairs.  No (n, m) array is built here.
        """
        cmds = self.allocation_commands
        res = _Resolution(instance, cmds, done)
        for pos, c in enumerate(cmds):
            _resolver(c)(res, pos, c)
        return res.finish()


class _Resolution:
    """The state of one :meth:`CommandLog.resolve`: the layers, filled command by command in log order."""

    def __init__(self, instance: Instance, cmds: Sequence[Command], done: Collection[str]) -> None:
        n, m = instance.n, instance.m
        self.instance, self.n, self.m = instance, n, m
        self.labels = tuple(c.label for c in cmds)
        self.done = set(done)
        self.robot_index = instance.robot_index
        self.task_index = {t.id: j for j, t in enumerate(instance.tasks)}
        types = [t.type for t in instance.tasks]
        self.type_code = {tp: k for k, tp in enumerate(dict.fromkeys(types))}
        task_type = np.array([self.type_code[tp] for tp in types], dtype=np.int32).reshape(m)
        order = np.argsort(task_type, kind="stable")
        bounds = np.searchsorted(task_type[order], np.arange(len(self.type_code) + 1))
        self.by_type = [order[bounds[k] : bounds[k + 1]] for k in range(len(self.type_code))]
        self.task_type = task_type
        k, nt = len(cmds), len(self.type_code)
        self.is_forbid = np.zeros(k, dtype=bool)
        self.factor_of = np.ones(k)
        self.task_win = np.full(m, -1, dtype=np.int32)
        self.task_forbid = np.full(m, -1, dtype=np.int32)
        self.type_win = np.full((n, nt), -1, dtype=np.int32)
        self.type_forbid = np.full((n, nt), -1, dtype=np.int32)
        self.sparse: list[tuple[IntArray, IntArray, int]] = []  # (robots, tasks, log position)
        # interrupts, by log position: in force, ever (a resume does not revive what one replaced)
        self.int_src = np.full(n, -1, dtype=np.int64)
        self.int_ever = np.full(n, -1, dtype=np.int64)
        self.soft_int = np.ones(n)
        self.lapsed: list[str] = []
        self.assigns: list[tuple[int, Assign, int, IntArray]] = []  # (log position, cmd, task, robots)
        self.groups: list[ResolvedGroup] = []
        self.excl: list[ResolvedExclude] = []
        self.pair_f: list[tuple[IntArray, IntArray, IntArray, float]] = []
        self.soft_dl: list[tuple[int, float]] = []
        self.objects: list[Constraint] = []

    # ---------------------------------------------------------------- targets to indices
    def robots_of(self, ids: tuple[str, ...], pos: int) -> IntArray:
        index = self.robot_index
        try:
            return np.array([index(r) for r in ids], dtype=np.int64)
        except KeyError:
            pass
        for r in ids:  # name the first unknown one
            try:
                index(r)
            except KeyError:
                raise CommandError(f"'{self.labels[pos]}'", f"unknown robot {r!r}") from None
        raise AssertionError("unreachable")  # pragma: no cover

    def robot(self, rid: str, pos: int) -> int:
        try:
            return self.robot_index(rid)
        except KeyError:
            raise CommandError(f"'{self.labels[pos]}'", f"unknown robot {rid!r}") from None

    def task_of(self, tid: str, pos: int) -> int | None:
        j = self.task_index.get(tid)
        if j is None and tid not in self.done:
            raise CommandError(f"'{self.labels[pos]}'", f"unknown task {tid!r}")
        return j

    def tasks_of(self, ids: tuple[str, ...] | None, pos: int) -> IntArray:
        if not ids:
            return np.zeros(0, dtype=np.int64)
        index = self.task_index
        try:
            return np.array([index[t] for t in ids], dtype=np.int64)
        except KeyError:  # unknown or done tasks: the slow path names or skips them
            js = [self.task_of(t, pos) for t in ids]
            return np.array([j for j in js if j is not None], dtype=np.int64)

    def types_of(self, tps: tuple[str, ...] | None, pos: int) -> list[int]:
        out = []
        for tp in tps or ():
            if tp not in self.type_code:
                raise CommandError(f"'{self.labels[pos]}'", f"no task has type {tp!r}")
            out.append(self.type_code[tp])
        return out

    # ---------------------------------------------------------------- the pair layers
    def cover(
        self,
        pos: int,
        robots: tuple[str, ...] | None,
        tasks: tuple[str, ...] | None,
        task_types: tuple[str, ...] | None,
        *,
        forbid: bool,
        factor: float,
    ) -> None:
        """Record command ``pos`` on the pairs robots x (tasks | task types), in the fitting layer."""
        ri = None if robots is None else self.robots_of(robots, pos)
        js = self.tasks_of(tasks, pos)
        ts = self.types_of(task_types, pos)
        self.is_forbid[pos], self.factor_of[pos] = forbid, 1.0 if forbid else factor
        everything = tasks is None and task_types is None
        if ri is None:  # every robot: the per-task layer
            for layer in (self.task_win, self.task_forbid) if forbid else (self.task_win,):
                if everything:
                    layer[:] = pos
                else:
                    layer[js] = pos
                    for t in ts:
                        layer[self.by_type[t]] = pos
            return
        cols = slice(None) if everything else np.array(ts, dtype=np.int64)
        if everything or ts:
            for block in (self.type_win, self.type_forbid) if forbid else (self.type_win,):
                block[ri[:, None], cols] = pos
        if js.size and not everything:
            self.sparse.append((ri, js, pos))

    def forbid(self, pos: int, c: Forbid) -> None:
        self.cover(pos, c.robots, c.tasks, c.task_types, forbid=c.hard, factor=c.factor)

    def prefer(self, pos: int, c: Prefer) -> None:
        self.cover(pos, c.robots, c.tasks, c.task_types, forbid=False, factor=c.factor)

    def interrupt(self, pos: int, c: Interrupt) -> None:
        i = self.robot(c.robot, pos)
        if c.hard:
            self.int_src[i], self.int_ever[i] = pos, pos
        else:  # a newer soft interrupt replaces a hard one, as a soft forbid does a forbid
            self.soft_int[i], self.int_src[i] = c.factor, -1

    def resume(self, pos: int, c: Resume) -> None:
        i = self.robot(c.robot, pos)
        self.int_src[i], self.soft_int[i] = -1, 1.0

    def assign(self, pos: int, c: Assign) -> None:
        j = self.task_of(c.task, pos)
        ri = self.robots_of((c.robot,), pos) if c.robot else np.arange(self.n, dtype=np.int64)
        if j is None:
            self.lapsed.append(f"{c.label}: task {c.task} is done")
        elif c.hard:
            self.assigns.append((pos, c, j, ri))
        else:
            self.is_forbid[pos], self.factor_of[pos] = False, c.factor
            if c.robot is None:
                self.task_win[j] = pos
            else:
                self.sparse.append((ri, np.array([j], dtype=np.int64), pos))
            if c.deadline is not None:
                self.soft_dl.append((j, c.deadline))

    def group(self, pos: int, c: Group) -> None:
        js = [self.task_of(t, pos) for t in c.tasks]
        live = tuple(j for j in js if j is not None)
        if len(live) < len(js):
            self.lapsed.append(f"{c.label}: some grouped tasks are done")
        elif c.hard:
            self.groups.append(ResolvedGroup(live, c.k, c.label))
        else:
            a, b = np.array(live)[:, None], np.array(live)[None, :]
            aa, bb = np.broadcast_arrays(a, b)
            off = aa != bb
            for i in range(self.n):
                self.pair_f.append((np.full(off.sum(), i), aa[off], bb[off], c.factor))

    def exclude(self, pos: int, c: ExcludeSequence) -> None:
        ri = np.arange(self.n, dtype=np.int64) if c.robots is None else self.robots_of(c.robots, pos)
        ab = [(self.task_of(a, pos), self.task_of(b, pos)) for a, b in c.pairs]
        ab_live = [(a, b) for a, b in ab if a is not None and b is not None]
        if not ab_live:
            self.lapsed.append(f"{c.label}: its tasks are done")
            return
        a_arr = np.array([a for a, _ in ab_live], dtype=np.int64)
        b_arr = np.array([b for _, b in ab_live], dtype=np.int64)
        rr = np.repeat(ri, a_arr.size)
        aa, bb = np.tile(a_arr, ri.size), np.tile(b_arr, ri.size)
        if c.hard:
            self.excl.append(ResolvedExclude(rr, aa, bb, c.label))
        else:
            self.pair_f.append((rr, aa, bb, c.factor))

    def constraint(self, pos: int, c: Constraint) -> None:
        reason = c.lapse(self.instance, self.done)
        if reason:
            self.lapsed.append(reason)
        else:
            self.objects.append(c)

    # ---------------------------------------------------------------- combination
    def finish(self) -> Directives:
        n, m = self.n, self.m
        pair_key, pair_win, pair_forbid = self._sparse_layer()
        layers = PairDirectives(
            n=n,
            m=m,
            is_forbid=self.is_forbid,
            factor_of=self.factor_of,
            task_type=self.task_type,
            task_win=self.task_win,
            task_forbid=self.task_forbid,
            type_win=self.type_win,
            type_forbid=self.type_forbid,
            pair_key=pair_key,
            pair_win=pair_win,
            pair_forbid=pair_forbid,
            interrupt_source=self.int_src,
            soft_interrupt=self.soft_int,
            override_key=np.zeros(0, dtype=np.int64),
        )
        resolved: list[ResolvedAssign] = []
        overrides: list[IntArray] = []
        if self.assigns:
            # the newest hard forbid on every pair of the assigned tasks' columns, (n, tasks)
            tasks = _sorted_unique(np.array([j for _, _, j, _ in self.assigns], dtype=np.int64))
            column = np.full(m, -1, dtype=np.int64)  # column of each assigned task in the block
            column[tasks] = np.arange(tasks.size)
            newest = _column_block(layers, tasks, column, forbid=True)
            sizes = [ri.size for _, _, _, ri in self.assigns]
            rows = np.concatenate([ri for _, _, _, ri in self.assigns])
            cols = np.repeat([j for _, _, j, _ in self.assigns], sizes)
            at = np.repeat([pos for pos, _, _, _ in self.assigns], sizes)
            # a newer forbid or interrupt replaced the assignment on the pair for good, even if a
            # still newer prefer or resume later lifted that forbid or interrupt
            ok = (at > newest[rows, column[cols]]) & (at > self.int_ever[rows])
            held = rows[ok].tolist()
            owner = np.repeat(np.arange(len(sizes)), sizes)
            counts = np.bincount(owner[ok], minlength=len(sizes)).tolist()
            start = 0
            for (pos, c, j, _ri), count in zip(self.assigns, counts, strict=True):
                holds = tuple(held[start : start + count])
                start += count
                label = self.labels[pos]  # c.label, formatted once
                if not holds:
                    self.lapsed.append(f"{label}: overridden by a newer forbid or interrupt")
                    continue
                resolved.append(ResolvedAssign(j, holds, c.within_first, c.deadline, label))
            if ok.any():
                overrides.append(rows[ok] * m + cols[ok])
        if overrides:
            layers = replace(layers, override_key=_sorted_unique(np.concatenate(overrides)))
        for a in (
            self.is_forbid,
            self.factor_of,
            self.task_type,
            self.task_win,
            self.task_forbid,
            self.type_win,
            self.type_forbid,
            self.int_src,
            self.soft_int,
        ):
            a.setflags(write=False)
        return Directives(
            pairs=layers,
            pair_factors=tuple(self.pair_f),
            interrupted=self.int_src >= 0,
            assignments=tuple(resolved),
            groups=tuple(self.groups),
            exclusions=tuple(self.excl),
            soft_deadlines=tuple(self.soft_dl),
            labels=self.labels,
            lapsed=tuple(self.lapsed),
            constraints=tuple(self.objects),
            instance=self.instance,
        )

    def _sparse_layer(self) -> tuple[IntArray, Int32Array, Int32Array]:
        """The sparse entries reduced to one per pair: newest command and newest hard forbid."""
        sizes = [ri.size * js.size for ri, js, _ in self.sparse]
        if not sum(sizes):
            empty = np.zeros(0, dtype=np.int32)
            return np.zeros(0, dtype=np.int64), empty, empty
        keys = np.concatenate([(ri[:, None] * self.m + js[None, :]).ravel() for ri, js, _ in self.sparse])
        pos = np.repeat(
            np.array([p for _, _, p in self.sparse], dtype=np.int64),
            sizes,
        )
        k = max(1, self.is_forbid.size)
        if self.n * self.m * k < 2**62:  # one sort of key * k + position (faster than lexsort)
            both = np.sort(keys * k + pos)
            keys, pos = np.divmod(both, k)
        else:  # pragma: no cover - beyond 2^62 cells x commands
            order = np.lexsort((pos, keys))
            keys, pos = keys[order], pos[order]
        last = np.flatnonzero(np.append(keys[1:] != keys[:-1], True))
        first = np.concatenate(([0], last[:-1] + 1))
        pos32 = pos.astype(np.int32)
        forbids = np.where(self.is_forbid[pos32], pos32, np.int32(-1))
        return keys[last], pos32[last], np.maximum.reduceat(forbids, first)


def _column_block(pairs: PairDirectives, tasks: IntArray, column: IntArray, *, forbid: bool) -> IntArray:
    """Newest command (or hard forbid) on every pair ``(i, tasks[q])``, shape (n, len(tasks)).

    ``column`` (m,) is ``q`` for ``tasks[q]`` and ``-1`` for the other tasks (a lookup instead of
    a binary search of every sparse pair).
    """
    task, typ, sparse = (
        (pairs.task_forbid, pairs.type_forbid, pairs.pair_forbid)
        if forbid
        else (pairs.task_win, pairs.type_win, pairs.pair_win)
    )
    out = np.maximum(typ[:, pairs.task_type[tasks]], task[tasks]).astype(np.int64)
    if pairs.pair_key.size and tasks.size:
        i, j = np.divmod(pairs.pair_key, pairs.m)
        q = column[j]
        on = q >= 0
        i, q = i[on], q[on]
        out[i, q] = np.maximum(out[i, q], sparse[on])  # one entry per pair: no duplicates
    return out


# The resolution of every allocation command kind, by class (looked up along the MRO, so
# subclasses and constraint objects resolve like their base).  The mission edits are applied
# by :meth:`CommandLog.apply_edits` instead.  A kind without an entry raises
# UnhandledCommandError: nothing is dropped silently.
_RESOLVERS: dict[type, Callable[[_Resolution, int, Any], None]] = {
    Forbid: _Resolution.forbid,
    Prefer: _Resolution.prefer,
    Interrupt: _Resolution.interrupt,
    Resume: _Resolution.resume,
    Assign: _Resolution.assign,
    Group: _Resolution.group,
    ExcludeSequence: _Resolution.exclude,
    Constraint: _Resolution.constraint,
}

RESOLVED_KINDS: frozenset[type] = frozenset(_RESOLVERS)
"""The command classes :meth:`CommandLog.resolve` has a rule for (and their subclasses)."""

EDIT_KINDS: frozenset[type] = frozenset(_EDITS)
"""The mission edits, applied by :meth:`CommandLog.apply_edits` / :meth:`MissionState.apply`."""


def _resolver(c: Command) -> Callable[[_Resolution, int, Any], None]:
    for cls in type(c).__mro__:
        rule = _RESOLVERS.get(cls)
        if rule is not None:
            return rule
    raise UnhandledCommandError(
        f"'{c.label}'", f"kind {c.kind or type(c).__name__!r} has no resolution rule in the command log"
    )


@dataclass(frozen=True)
class MissionState:
    """An instance plus the task fields the supervisor has locked.

    Attributes
    ----------
    instance : Instance
        The current mission.
    locks : mapping task id -> frozenset of field names
        Fields set by the supervisor, protected from robot updates.
    deleted : frozenset of str
        Tasks deleted by the supervisor; commands about them lapse.
    """

    instance: Instance
    locks: Mapping[str, frozenset[str]] = field(default_factory=dict)
    deleted: frozenset[str] = frozenset()

    def apply(self, c: Command) -> MissionState:
        """Apply one mission edit."""
        inst = self.instance
        if isinstance(c, AddTask):
            return MissionState(_add_task(inst, c), self.locks, self.deleted - {c.task.id})
        if isinstance(c, DeleteTask):
            _require(inst, c.task, c)
            return MissionState(
                inst.advance([c.task], {}, inst.t_now),
                {k: v for k, v in self.locks.items() if k != c.task},
                self.deleted | {c.task},
            )
        if isinstance(c, ModifyTask):
            j = _require(inst, c.task, c)
            new = _modified(inst, j, c.set, c.label)
            locks = dict(self.locks)
            locks[c.task] = frozenset(locks.get(c.task, frozenset()) | set(c.set))
            return MissionState(new, locks, self.deleted)
        if isinstance(c, UnlockTask):
            _require(inst, c.task, c)
            locks = dict(self.locks)
            keep = frozenset() if c.fields is None else locks.get(c.task, frozenset()) - set(c.fields)
            locks[c.task] = keep
            return MissionState(inst, locks, self.deleted)
        raise CommandError(f"'{c.label}'", "is not a mission edit")

    def robot_update(self, task: str, values: Mapping[str, Any]) -> tuple[MissionState, tuple[str, ...]]:
        """A robot's own recomputation of task fields; locked fields are kept.

        Returns
        -------
        (MissionState, tuple of str)
            The new state and the fields that were refused because the
            supervisor locked them.
        """
        j = self.instance.task_index(task)
        locked = self.locks.get(task, frozenset())
        refused = tuple(k for k in values if k in locked)
        free = {k: v for k, v in values.items() if k not in locked}
        if not free:
            return self, refused
        new = _modified(self.instance, j, free, f"robot update of {task}")
        return MissionState(new, self.locks, self.deleted), refused


def _require(inst: Instance, tid: str, c: Command) -> int:
    try:
        return inst.task_index(tid)
    except KeyError:
        raise CommandError(f"'{c.label}'", f"unknown task {tid!r}") from None


def _modified(inst: Instance, j: int, values: Mapping[str, Any], label: str) -> Instance:
    tasks = list(inst.tasks)
    vals = dict(values)
    if "t_max" in vals and vals["t_max"] is None:
        vals["t_max"] = math.inf
    try:
        tasks[j] = replace(tasks[j], **vals)
    except (InstanceError, TypeError) as exc:
        raise CommandError(f"'{label}'", str(exc)) from None
    new = replace(inst, tasks=tuple(tasks))
    moved = "location" in vals or "service_time" in vals
    if moved and _geometric(inst):
        return replace(new, costs=geometric_costs(new.robots, new.tasks), times=None)
    return new


def _geometric(inst: Instance) -> bool:
    """True when every location is known and the matrices equal the geometric ones."""
    if any(r.location is None for r in inst.robots) or any(t.location is None for t in inst.tasks):
        return False
    return bool(inst.costs.allclose(geometric_costs(inst.robots, inst.tasks)))


def _add_task(inst: Instance, c: AddTask) -> Instance:
    if any(t.id == c.task.id for t in inst.tasks):
        raise CommandError(f"'{c.label}'", f"task {c.task.id!r} already exists")
    tasks = (*inst.tasks, c.task)
    n, m = inst.n, inst.m
    if c.costs_from is None and c.costs_to is None:
        if not _geometric(inst) or c.task.location is None:
            raise CommandError(f"'{c.label}'", "needs costs_from and costs_to, or locations everywhere")
        new = replace(inst, tasks=tasks, costs=geometric_costs(inst.robots, tasks), times=None)
        return new
    if c.costs_from is None or c.costs_to is None:
        raise CommandError(f"'{c.label}'", "give both costs_from and costs_to")
    K = np.full((n, m + 2, m + 1), np.inf)
    K[:, : m + 1, :m] = inst.costs
    for name, table, length in (("costs_from", c.costs_from, m + 1), ("costs_to", c.costs_to, m)):
        for rid in table:
            if rid not in {r.id for r in inst.robots}:
                raise CommandError(f"'{c.label}'.{name}", f"unknown robot {rid!r}")
        for i, r in enumerate(inst.robots):
            if r.id not in table:
                raise CommandError(f"'{c.label}'.{name}", f"missing robot {r.id!r}")
            row = [math.inf if v is None else float(v) for v in table[r.id]]
            if len(row) != length:
                raise CommandError(f"'{c.label}'.{name}.{r.id}", f"needs {length} numbers, got {len(row)}")
            if name == "costs_from":
                K[i, : m + 1, m] = row
            else:
                K[i, m + 1, :m] = row
    K[:, m + 1, m] = 0.0
    if inst.times is inst.costs or np.array_equal(inst.times, inst.costs):
        return replace(inst, tasks=tasks, costs=K, times=None)
    raise CommandError(f"'{c.label}'", "the instance has separate times; adding tasks to it is not supported")
