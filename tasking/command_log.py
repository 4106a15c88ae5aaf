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

import math
from collections.abc import Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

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
    "CommandLog",
    "Directives",
    "MissionState",
    "ResolvedAssign",
    "ResolvedExclude",
    "ResolvedForbid",
    "ResolvedGroup",
]

BoolArray = NDArray[np.bool_]
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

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


@dataclass(frozen=True)
class Directives:
    """What the command log means for one instance, in indices.

    Attributes
    ----------
    cost_factor : ndarray, shape (n, m)
        Soft multiplier on every move of robot i into task j (prefer/defer,
        soft assign, soft forbid, soft interrupt).
    pair_factors : tuple of (robots, a, b, factor)
        Soft multipliers on single moves a -> b (soft group and exclude).
    forbidden : ndarray of bool, shape (n, m)
        Hard "robot i must not do task j" after recency (forbid, interrupt).
    forbid_source : ndarray of int, shape (n, m)
        Index into ``labels`` of the command behind each forbidden pair.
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
    """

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

    @property
    def has_hard(self) -> bool:
        """True when any hard command holds."""
        return bool(
            self.forbidden.any()
            or self.assignments
            or self.groups
            or self.exclusions
            or any(c.hard for c in self.constraints)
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
        nothing here; :meth:`tasking.planner.Planner.solve` refuses it before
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
        """
        n, m = instance.n, instance.m
        cmds = self.allocation_commands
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
        return Directives(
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
