"""What both peer solvers share: the prepared problem, integer scaling, results.

A peer never sees the raw instance.  :func:`build_problem` runs
``tasking.commands.application.prepare`` exactly as the MILP planner does, so the peer plans the
instance with the soft commands already applied (cost factors, soft
deadlines) and receives the resolved hard commands as index-level
requirements (:mod:`formulations.requirements`).  Its routes are then
evaluated by :func:`tasking.plan.plan_from_routes` on that same prepared
instance, so a peer's objective is the library's objective, comparable one
to one with the MILP's.

Integer scaling
---------------
Both peers take integers.  Times are scaled by ``TIME_SCALE = 1000``
(milliseconds for data in seconds) and rounded *conservatively*: execution
times and ``t_min`` are rounded up, deadlines down, so a schedule that is
feasible in the scaled model is feasible in the real one.  Costs are scaled
by ``cost_scale = TIME_SCALE * q``, where ``q`` in ``(1, 10, 100, 1000)`` is
the smallest factor that makes ``q * alpha_idle`` and ``q * alpha_late``
integers (penalty coefficients per scaled time unit); costs, revenues and
prizes are rounded to the nearest integer.  Data given to the millimetre /
millisecond (every generated family) are thus represented exactly.

Unscheduled tasks
-----------------
The library charges a task left out of the plan with a finite ``t_max`` the
lateness it would have if appended to the route of the robot that reaches it
soonest.  That depends on the other routes' ends, which neither peer can
express.  Both peers add to the drop penalty (prize) of such a task its
lateness as seen from the robots' starts, ``alpha_late * max(0, min_i (t_now
+ E[i, 0, j]) - t_max)``: on instances whose times satisfy the triangle
inequality this is a lower bound of the true charge.  The returned plan is
always evaluated exactly.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formulations.costmodel import CostModel
from formulations.model import ProblemArrays
from formulations.requirements import AssignReq, Requirement
from tasking.commands import Command
from tasking.commands.application import prepare
from tasking.commands.recency import CommandLog, Directives
from tasking.errors import InputError, MissingExtraError
from tasking.instance import Instance
from tasking.plan import Plan, Status, evaluate, plan_from_routes

__all__ = [
    "TIME_SCALE",
    "PeerError",
    "PeerProblem",
    "PeerResult",
    "PeerUnavailableError",
    "build_problem",
    "dedupe",
    "finish",
    "Bans",
    "node_matrix",
    "profiles",
    "start_indices",
    "vehicle_classes",
]

TIME_SCALE = 1000
"""Scaled time units per time unit of the instance."""

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


class PeerError(InputError):
    """A bad peer request: unknown peer name, bad argument, unknown start route entry."""


class PeerUnavailableError(MissingExtraError, PeerError):
    """The peer's package is not installed.

    Attributes
    ----------
    peer, package : str
        The peer asked for and the package it needs.
    """

    def __init__(self, peer: str, package: str, extra: str) -> None:
        self.peer = peer
        self.package = package
        super().__init__(
            f"peer {peer!r} needs the package {package!r}, which is not installed (pip install {extra})"
        )


@dataclass(frozen=True)
class PeerResult:
    """The outcome of one peer solve.

    Attributes
    ----------
    plan : Plan
        Routes with every figure recomputed by :func:`tasking.plan.plan_from_routes`
        on the prepared instance (status ``FEASIBLE``, or ``NO_SOLUTION`` /
        ``INFEASIBLE`` with empty routes), ``backend`` = the peer's name.
    peer : str
        The peer's name.
    translated : tuple of str
        Labels of the hard commands translated into the peer's features.
    untranslated : tuple of str
        Hard commands the peer cannot express, each ``"label: why"``; the
        returned routes may break them (``plan.message`` then names them).
    seconds : float
        Wall time including the model build.
    """

    plan: Plan
    peer: str
    translated: tuple[str, ...]
    untranslated: tuple[str, ...]
    seconds: float


@dataclass(frozen=True)
class PeerProblem:
    """The prepared problem in the integer form both peers consume, in the shared per-class form.

    Robots whose task-to-task costs *and* times agree (same cost class, same time class, same
    per-task factors and move factors after a task) form one *class*; the task-to-task data are
    stored once per class and every robot keeps its own start row, so memory grows as
    ``classes * m**2 + n * m``, never ``n * m**2``.

    Attributes
    ----------
    instance : Instance
        The prepared instance (soft commands applied); plans are evaluated on it.
    data : ProblemArrays
        Its arrays at the planning horizon.
    directives : Directives
        The resolved commands (for checking routes against hard commands).
    requirements : tuple of Requirement
        The hard commands, as the MILP sees them.
    lapsed : tuple of str
        Commands that no longer apply.
    q : int
        Penalty scale: cost units per objective unit = ``TIME_SCALE * q``.
    class_of : ndarray of int64, shape (n,)
        Class of each robot, ``0 .. C - 1``.
    ok_start, ok_between : ndarray of bool, shapes (n, m) and (C, m, m)
        Moves with finite cost and time, from each robot's start and, per class, after a task.
    cost_start, cost_between : ndarray of int64, shapes (n, m) and (C, m, m)
        Scaled move costs (0 where impossible).
    dur_start, dur_between : ndarray of int64, shapes (n, m) and (C, m, m)
        Scaled execution times, rounded up (0 where impossible).
    t_now, t_min : int, ndarray of int64
        Scaled current time and earliest completions (rounded up).
    deadline : ndarray of int64, shape (m,)
        Hard latest completion (hard deadlines, assignment deadlines; rounded
        down), ``-1`` where none.
    soft_due : ndarray of int64, shape (m,)
        Soft latest completion (finite ``t_max`` without hard deadline, with
        ``alpha_late > 0``; rounded down), ``-1`` where none.
    prize : ndarray of int64, shape (m,)
        Scaled drop penalty: revenue plus the lateness estimate from the starts.
    time_bound : int
        Scaled time no feasible route ends after.
    idle_coef, late_coef : int
        Scaled penalty per scaled time unit of idle and of lateness.
    """

    instance: Instance
    data: ProblemArrays
    directives: Directives
    requirements: tuple[Requirement, ...]
    lapsed: tuple[str, ...]
    q: int
    class_of: IntArray
    ok_start: BoolArray
    ok_between: BoolArray
    cost_start: IntArray
    cost_between: IntArray
    dur_start: IntArray
    dur_between: IntArray
    t_now: int
    t_min: IntArray
    deadline: IntArray
    soft_due: IntArray
    prize: IntArray
    time_bound: int
    idle_coef: int
    late_coef: int

    @property
    def n(self) -> int:
        """Number of robots."""
        return self.data.n

    @property
    def m(self) -> int:
        """Number of tasks."""
        return self.data.m

    @property
    def p(self) -> int:
        """Planning horizon (most tasks per robot)."""
        return self.data.horizon

    @property
    def classes(self) -> int:
        """Number of robot classes ``C``."""
        return int(self.ok_between.shape[0])

    @property
    def cost_scale(self) -> int:
        """Cost units per objective unit."""
        return TIME_SCALE * self.q

    @property
    def waits(self) -> bool:
        """True when some task's ``t_min`` lies after ``t_now`` (idle time can occur)."""
        return bool((self.t_min > self.t_now).any())

    @property
    def timed(self) -> bool:
        """True when the schedule matters: waits, deadlines or soft due dates."""
        return self.waits or bool((self.deadline >= 0).any() or (self.soft_due >= 0).any())

    def finite_max(self, start: IntArray, between: IntArray) -> int:
        """Largest value of a possible move in the ``(start, between)`` pair (0 if none)."""
        top = max(
            int(start.max(where=self.ok_start, initial=0)),
            int(between.max(where=self.ok_between, initial=0)),
        )
        return top


def _penalty_scale(*alphas: float) -> int:
    for q in (1, 10, 100, 1000):
        if all(abs(a * q - round(a * q)) <= 1e-9 * max(1.0, a * q) for a in alphas):
            return q
    return 1000


def _robot_classes(K: Any, E: Any) -> tuple[IntArray, list[int]]:
    """Class of each robot (equal task-to-task costs and times) and one representative per class.

    Two robots share a class when their cost class, time class, per-task factors and
    move factors after a task (``a >= 1``) agree; the start rows stay per robot.
    """

    def after_task_pairs(cm: Any, i: int) -> bytes:
        if not isinstance(cm, CostModel) or cm.pairs is None:
            return b""
        pi, pa, pb, pf = cm.pairs
        sel = (pi == i) & (pa > 0)
        return bytes(np.stack([pa[sel], pb[sel]]).tobytes() + pf[sel].tobytes())

    def key_part(cm: Any, i: int) -> bytes:
        if not isinstance(cm, CostModel):  # a dense array: each robot its own block
            return i.to_bytes(8, "little")
        fac = b"" if cm.factor is None else cm.factor[i].tobytes()
        return int(cm.type_of[i]).to_bytes(8, "little") + fac + after_task_pairs(cm, i)

    n = len(K)
    seen: dict[bytes, int] = {}
    rep: list[int] = []
    class_of = np.zeros(n, dtype=np.int64)
    for i in range(n):
        key = key_part(K, i) + b"|" + key_part(E, i)
        if key not in seen:
            seen[key] = len(rep)
            rep.append(i)
        class_of[i] = seen[key]
    return class_of, rep


def _start_rows(cm: Any, n: int, m: int) -> FloatArray:
    if isinstance(cm, CostModel):
        return cm.at(np.arange(n)[:, None], 0, np.arange(m)[None, :])
    return np.asarray(cm, dtype=np.float64)[:, 0, :]


def _block(cm: Any, i: int, m: int) -> FloatArray:
    """Robot ``i``'s moves after a task, shape ``(m, m)`` (factors applied)."""
    if isinstance(cm, CostModel):
        has_pairs = cm.pairs is not None and bool(((cm.pairs[0] == i) & (cm.pairs[1] > 0)).any())
        if cm.factor is None and not has_pairs:
            return np.asarray(cm.between[int(cm.type_of[i])])  # the class block itself, no copy
        return cm.at(i, np.arange(1, m + 1)[:, None], np.arange(m)[None, :])
    return np.asarray(cm[i], dtype=np.float64)[1:, :]


def build_problem(
    instance: Instance,
    horizon: int | None,
    commands: CommandLog | Sequence[Command] | None,
) -> PeerProblem:
    """Prepare ``instance`` with ``commands`` as the MILP planner does, and scale it.

    The costs and times are read in the shared form (one block per robot class, one start
    row per robot), never expanded per robot.

    Parameters
    ----------
    instance : Instance
        The problem.
    horizon : int, optional
        Planning horizon p (default ``instance.horizon``).
    commands : CommandLog or sequence of Command, optional
        Supervisor commands in force.
    """
    prep = prepare(instance, commands)
    inst = prep.instance
    data = inst.arrays(horizon)
    n, m = data.n, data.m
    q = _penalty_scale(data.alpha_idle, data.alpha_late)
    cs = TIME_SCALE * q
    class_of, rep = _robot_classes(data.K, data.E)
    # a route sums at most m + 1 terms: each must leave that sum exact in a float (2^53)
    limit = float(2**53) / (m + n + 2)

    same = data.E is data.K  # times are the costs (geometric instances): one pass

    def scale(k: FloatArray, e: FloatArray) -> tuple[BoolArray, IntArray, IntArray]:
        ok = np.isfinite(k) if same else np.isfinite(k) & np.isfinite(e)
        kk = np.where(ok, k, 0.0)
        ee = kk if same else np.where(ok, e, 0.0)
        scaled = kk * cs
        _fits(scaled, limit, "costs", f"scaled by {cs}")
        cost = np.rint(scaled, out=scaled).astype(np.int64)
        scaled = np.multiply(ee, TIME_SCALE, out=scaled)
        _fits(scaled, limit, "times", f"scaled by {TIME_SCALE}")
        dur = np.maximum(np.ceil(scaled - 1e-9).astype(np.int64), 0)
        return ok, cost, dur

    k_start = _start_rows(data.K, n, m)
    e_start = k_start if same else _start_rows(data.E, n, m)
    ok_start, cost_start, dur_start = scale(k_start, e_start)
    C = len(rep)
    ok_between = np.zeros((C, m, m), dtype=np.bool_)
    cost_between = np.zeros((C, m, m), dtype=np.int64)
    dur_between = np.zeros((C, m, m), dtype=np.int64)
    for c, i in enumerate(rep):
        k_block = _block(data.K, i, m)
        e_block = k_block if same else _block(data.E, i, m)
        ok_between[c], cost_between[c], dur_between[c] = scale(k_block, e_block)
    t_now = math.ceil(data.t_now * TIME_SCALE - 1e-9)
    t_min = np.maximum(np.ceil(data.t_min * TIME_SCALE - 1e-9).astype(np.int64), t_now)

    hard = np.full(m, math.inf)
    hard[data.hard_deadline] = data.t_max[data.hard_deadline]
    for req in prep.requirements:
        if isinstance(req, AssignReq) and req.deadline is not None:
            hard[req.task] = min(hard[req.task], req.deadline)
    deadline = np.full(m, -1, dtype=np.int64)
    fin = np.isfinite(hard)
    deadline[fin] = np.floor(hard[fin] * TIME_SCALE + 1e-9).astype(np.int64)
    soft = np.isfinite(data.t_max) & ~data.hard_deadline & (data.alpha_late > 0)
    soft_due = np.full(m, -1, dtype=np.int64)
    soft_due[soft] = np.floor(data.t_max[soft] * TIME_SCALE + 1e-9).astype(np.int64)

    # lateness of a dropped task as seen from the starts (a lower bound on metric instances)
    from_start = np.where(ok_start, e_start, np.inf)
    soonest = data.t_now + from_start.min(axis=0, initial=np.inf)
    est = np.zeros(m)
    ok = np.isfinite(data.t_max) & np.isfinite(soonest)
    est[ok] = np.maximum(0.0, soonest[ok] - data.t_max[ok])
    prize_f = (data.revenue + data.alpha_late * est) * cs
    _fits(prize_f, limit, "tasks' revenue", f"with lateness, scaled by {cs}")
    prize = np.rint(prize_f).astype(np.int64)

    max_e = max(
        int(dur_start.max(where=ok_start, initial=0)), int(dur_between.max(where=ok_between, initial=0))
    )
    latest_start = max(t_now, int(t_min.max()) if m else t_now)
    time_bound = latest_start + data.horizon * max_e + 1
    coef = max(data.alpha_idle, data.alpha_late) * q
    _fits(np.array([float(time_bound) * coef]), limit, "penalties", "times the time span of the plan")
    return PeerProblem(
        instance=inst,
        data=data,
        directives=prep.directives,
        requirements=tuple(prep.requirements),
        lapsed=tuple(prep.directives.lapsed),
        q=q,
        class_of=class_of,
        ok_start=ok_start,
        ok_between=ok_between,
        cost_start=cost_start,
        cost_between=cost_between,
        dur_start=dur_start,
        dur_between=dur_between,
        t_now=t_now,
        t_min=t_min,
        deadline=deadline,
        soft_due=soft_due,
        prize=prize,
        time_bound=time_bound,
        idle_coef=round(data.alpha_idle * q),
        late_coef=round(data.alpha_late * q),
    )


def _fits(values: NDArray[np.float64], limit: float, field: str, how: str) -> None:
    """Refuse, before any integer cast, a scaled quantity the peers' integers cannot hold exactly."""
    top = float(np.max(np.abs(values), initial=0.0))
    if not top <= limit:
        raise PeerError(
            f"{field}: {how} reach {top:.3g}, beyond the peers' integer range ({limit:.3g} per term);"
            " use smaller values or penalties with fewer decimals"
        )


def start_indices(prob: PeerProblem, start: Mapping[str, Sequence[str]]) -> tuple[list[list[int]], list[str]]:
    """Translate ``start`` routes into task indices per robot.

    Unknown robots are an error (:class:`PeerError` naming the robot); unknown
    task ids (e.g. done since) are left out and reported in the notes.

    Returns
    -------
    routes : list of list of int
        Task indices, one list per robot in instance order.
    notes : list of str
        What was left out.
    """
    inst = prob.instance
    robot_ids = {r.id for r in inst.robots}
    for rid in start:
        if rid not in robot_ids:
            raise PeerError(f"start: unknown robot {rid!r}")
    known = {t.id for t in inst.tasks}
    notes: list[str] = []
    out: list[list[int]] = []
    for r in inst.robots:
        route = list(start.get(r.id, ()))
        dropped = [t for t in route if t not in known]
        if dropped:
            notes.append(f"start: left out unknown tasks {', '.join(dropped)} of {r.id}")
        out.append([inst.task_index(t) for t in route if t in known])
    return out, notes


@dataclass(frozen=True)
class Bans:
    """Moves a peer must not use, per robot, kept apart from the shared cost data.

    Attributes
    ----------
    into : ndarray of bool, shape (n, m)
        Every move of robot ``r`` into task ``j`` (forbid, assignment to others, hopeless task).
    start : ndarray of bool, shape (n, m)
        Moves from robot ``r``'s start.
    moves : dict of int -> set of (int, int)
        Single moves ``(a, b)`` of robot ``r`` in the rows of ``K`` (``a = j + 1``: after task ``j``).
    """

    into: BoolArray
    start: BoolArray
    moves: dict[int, set[tuple[int, int]]]

    @classmethod
    def none(cls, n: int, m: int) -> Bans:
        """No move banned."""
        return cls(np.zeros((n, m), dtype=np.bool_), np.zeros((n, m), dtype=np.bool_), {})

    def ban_move(self, r: int, a: int, b: int) -> None:
        """Ban robot ``r``'s move from row ``a`` to task ``b``."""
        self.moves.setdefault(int(r), set()).add((int(a), int(b)))


def profiles(prob: PeerProblem, bans: Bans) -> tuple[IntArray, list[int]]:
    """Robots whose node matrices agree: same class, same bans after a task.

    Returns
    -------
    of : ndarray of int64, shape (n,)
        Profile of each robot.
    rep : list of int
        A representative robot of each profile (the first, in robot order).
    """
    seen: dict[bytes, int] = {}
    rep: list[int] = []
    of = np.zeros(prob.n, dtype=np.int64)
    for r in range(prob.n):
        after = sorted(mv for mv in bans.moves.get(r, ()) if mv[0] > 0)
        key = int(prob.class_of[r]).to_bytes(8, "little") + bans.into[r].tobytes() + repr(after).encode()
        if key not in seen:
            seen[key] = len(rep)
            rep.append(r)
        of[r] = seen[key]
    return of, rep


def node_matrix(
    prob: PeerProblem,
    bans: Bans,
    robot: int,
    start: IntArray,
    between: IntArray,
    bad_value: int,
) -> IntArray:
    """One robot's matrix over the peers' node layout, from the shared form.

    Nodes ``0 .. m-1`` are the tasks, ``m + r`` is robot ``r``'s start and
    ``m + n`` the common (dummy) end: every move into it is free, so routes
    are open.  Row ``m + r`` holds robot ``r``'s moves from its start (with
    its own bans) in *every* robot's matrix (only robot ``r`` ever leaves that
    node), so robots of one profile (:func:`profiles`) get equal matrices and
    one matrix serves them all.

    Parameters
    ----------
    prob : PeerProblem
        The problem (possible moves, classes).
    bans : Bans
        Moves that must not be used; they get ``bad_value`` (so do impossible moves).
    robot : int
        The robot (any robot of its profile gives the same matrix).
    start : ndarray of int64, shape (n, m)
        Values of the moves from each robot's start.
    between : ndarray of int64, shape (C, m, m)
        Values of the moves after a task, per class.
    bad_value : int
        Value of a bad move.

    Returns
    -------
    ndarray of int64, shape (m + n + 1, m + n + 1)
    """
    n, m = prob.n, prob.m
    c = int(prob.class_of[robot])
    bad_b = ~prob.ok_between[c] | bans.into[robot][None, :]
    for a, b in bans.moves.get(robot, ()):
        if a > 0:
            bad_b[a - 1, b] = True
    bad_s = ~prob.ok_start | bans.into | bans.start
    for r, mv in bans.moves.items():
        for a, b in mv:
            if a == 0:
                bad_s[r, b] = True
    out = np.zeros((m + n + 1, m + n + 1), dtype=np.int64)
    out[:m, :m] = np.where(bad_b, bad_value, between[c])
    out[m : m + n, :m] = np.where(bad_s, bad_value, start)
    idx = np.arange(m)
    out[idx, idx] = 0  # a task never follows itself
    return out


def vehicle_classes(mats: Sequence[IntArray]) -> tuple[list[IntArray], list[int]]:
    """Distinct matrices and, per robot, the index of its matrix among them."""
    seen: dict[bytes, int] = {}
    distinct: list[IntArray] = []
    index: list[int] = []
    for a in mats:
        key = a.tobytes()
        if key not in seen:
            seen[key] = len(distinct)
            distinct.append(a)
        index.append(seen[key])
    return distinct, index


def dedupe(labels: Sequence[str]) -> tuple[str, ...]:
    """Labels in first-seen order, without repeats."""
    return tuple(dict.fromkeys(labels))


def finish(
    prob: PeerProblem,
    peer: str,
    routes: list[list[int]] | None,
    *,
    status: Status,
    t0: float,
    solve_seconds: float,
    translated: Sequence[str],
    untranslated: Sequence[tuple[str, str]],
    notes: Sequence[str] = (),
) -> PeerResult:
    """Turn the peer's routes (task indices per robot) into a :class:`PeerResult`.

    The routes are checked against the instance (impossible moves, horizon,
    hard deadlines) and against the hard commands.  A route set that breaks
    the instance, or a *translated* command, is a modelling error: it is not
    returned as a plan (status ``NO_SOLUTION``, the violations in the message).
    Breaking an *untranslated* command is reported in the message only.
    ``untranslated`` holds ``(label, why)`` pairs.
    """
    inst = prob.instance
    message = list(notes)
    listed = dedupe([f"{lab}: {why}" for lab, why in untranslated])
    if not status.has_plan:
        empty = Plan(
            status=status,
            routes={r.id: () for r in inst.robots},
            horizon=prob.p,
            backend=peer,
            formulation=peer,
            solve_seconds=solve_seconds,
            build_seconds=max(0.0, time.perf_counter() - t0 - solve_seconds),
            message="; ".join(message),
            lapsed=prob.lapsed,
        )
        return PeerResult(empty, peer, dedupe(translated), listed, time.perf_counter() - t0)
    assert routes is not None, "a plan status needs routes"
    plan_routes = {r.id: tuple(inst.tasks[j].id for j in routes[i]) for i, r in enumerate(inst.robots)}
    broken = list(
        evaluate(inst, plan_routes, prob.p, precedences=prob.directives.precedences(inst)).violations
    )
    cmd = prob.directives.violations(inst, plan_routes)
    untrans = {lab for lab, _ in untranslated}
    bad_cmd = [v for v in cmd if not any(f"'{lab}'" in v for lab in untrans)]
    if broken or bad_cmd:
        message.append("peer routes rejected: " + "; ".join(broken + bad_cmd))
        return finish(
            prob,
            peer,
            None,
            status=Status.NO_SOLUTION,
            t0=t0,
            solve_seconds=solve_seconds,
            translated=translated,
            untranslated=untranslated,
            notes=message,
        )
    soft_cmd = [v for v in cmd if v not in bad_cmd]
    if soft_cmd:
        message.append("untranslated commands broken: " + "; ".join(soft_cmd))
    plan = plan_from_routes(
        inst,
        plan_routes,
        prob.p,
        status=status,
        backend=peer,
        formulation=peer,
        solve_seconds=solve_seconds,
        precedences=prob.directives.precedences(inst),
    )
    plan = replace(
        plan,
        message="; ".join(message),
        lapsed=prob.lapsed,
        build_seconds=max(0.0, time.perf_counter() - t0 - solve_seconds),
    )
    return PeerResult(
        plan=plan,
        peer=peer,
        translated=dedupe(translated),
        untranslated=listed,
        seconds=time.perf_counter() - t0,
    )
