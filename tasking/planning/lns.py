"""The library's own anytime planner for large instances: ruin-and-recreate LNS.

:func:`lns_plan` optimises the library objective (README "Objective")
directly, with no model: travel + alpha_idle * idle + alpha_late * lateness
- revenue, tasks optional, at most ``p`` tasks per robot, per-robot cost and
time matrices (``inf`` = impossible), waits until ``t_min``, soft ``t_max``,
hard deadlines, and the estimated lateness of unscheduled tasks with a finite
``t_max``.

Search
------
1. *Construction*: regret-2 insertion of every task into the empty plan (or
   into the ``start`` routes), profitable insertions only.
2. *Large neighbourhood search*: each iteration ruins part of the current
   plan (random tasks, tasks related to a seed task by move cost, or strings
   of consecutive tasks from routes near a seed: the SISR string removal;
   now and then a large ruin of up to half the tasks) and recreates it by
   regret-2 or greedy insertion, with random noise on the choice, of the
   removed tasks and of every unscheduled one, so optional tasks enter and
   leave the plan.  An insertion is made while it pays; in one iteration in
   ten a random slack also admits slightly unprofitable ones (a task that
   only pays together with a neighbour), and the unprofitable tasks are
   dropped again afterwards.
   Insertion costs are vectorized: for one route, every candidate task at
   every position at once, with completion times propagated along the
   shifted suffix (routes hold at most ``p`` tasks); the matrix of every
   task into an unchanged route is cached, and after an insertion only that
   route's column is recomputed.  With time windows the shifted suffix is
   propagated in closed form (max-plus: each suffix task completes at the
   later of the delayed arrival and a per-route precomputed bound; the
   suffix's idle time telescopes), all candidates and positions at once.
   The estimated lateness of unscheduled tasks enters the insertion value of
   each candidate; every plan is scored exactly as a whole.
3. *Acceptance*: simulated annealing on the clock (the temperature falls
   geometrically from three tenths of the mean move cost to a hundredth of
   that over the time limit); after a long stagnation the search returns to
   the best plan.
4. At the end, an intra-route descent (or-opt of 1-3 tasks, 2-opt, swaps,
   all candidate orders of a route scored at once) polishes the best plan,
   alternating with an inter-route relocation descent (every task to its
   best slot in every other route, scored at once from the cached insertion
   and removal costs) while they gain.  The relocation descent can also be
   applied to each new best plan during the search (``LnsParams.reloc``, off:
   it made the 10 s plans worse in measurement).

Supervisor commands are applied as the MILP sees them
(:func:`tasking.commands.application.prepare`): soft ones are in the prepared
instance's costs; hard forbid/interrupt and exclude-sequence become
impossible moves; a hard assignment makes its task mandatory on its robots,
within its first slots and by its deadline.  Hard groups are not supported
(:class:`UnsupportedCommandError`).

Constraint objects (:mod:`tasking.constraints`) are honoured through their
forms: a hard route limit and a hard different-robots set make the routes
that break them infeasible (route-level form), as does a hard precedence
whose two tasks a route takes in the wrong order; everything else
(precedences across robots, same-robot sets, users' constraints, and every
soft constraint) is scored on the whole plan: the plan is evaluated exactly
with the precedences' waits, each breach of a hard constraint's ``check``
costs like a missing mandatory task (so the search leaves such plans, and
a final plan with one is refused), and a soft constraint adds ``penalty``
times its ``violation``.  After every recreate, tasks that break a hard
precedence (``after`` without ``before``) or a hard same-robot set (off the
robot holding most of it) are dropped again, so insertion, which prices
routes one at a time, cannot flood the search with broken plans.  The
returned plan meets every hard constraint and lists the soft ones it
violates in ``Plan.violated``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from formulations.costmodel import CostModel
from formulations.schedule import RouteTiming, append_step, estimated_lateness
from tasking.commands import Command
from tasking.commands.application import prepare
from tasking.commands.recency import CommandLog
from tasking.errors import UnsupportedCommandError  # moved there; importable here as before
from tasking.instance import Instance
from tasking.plan import Plan, Status, plan_from_routes

__all__ = ["DEFAULT_PARAMS", "LnsParams", "UnsupportedCommandError", "anytime_plan", "lns_plan"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

_TOL = 1e-9
_NOISE = (0.0, 0.0, 0.1, 0.3)
_INF = math.inf


@dataclass(frozen=True)
class LnsParams:
    """Search parameters of :func:`lns_plan`, chosen by measurement (``bench/large_instances.py``).

    Attributes
    ----------
    t0 : float
        Initial temperature, times the mean move cost.
    tf : float
        Final over initial temperature.
    qmax : float
        Most tasks an ordinary ruin removes.
    qfrac : float
        Ruin size bound as a share of the tasks.
    polish : bool
        Intra-route polish of every recreated route during the search.
    big : float
        Chance of a large ruin (up to half the tasks).
    slack : float
        Chance of a slack repair (slightly unprofitable insertions admitted).
    restart : float
        Stagnation (times ``m + 1`` iterations) after which the search returns to the best plan.
    reloc : int
        Most inter-route relocations made on each new best plan during the search (0: off; it made
        the 10 s plans worse in measurement).
    whole : float
        Chance that a recreate values insertions by the change of the whole objective, the other
        unscheduled tasks' estimated lateness included (the construction always does): exact, but
        about twice the time per iteration on random 5 x 50 ``time_windows``; without it, a
        time-window instance whose every insertion raises the others' estimates never left the
        empty plan.
    """

    t0: float = 0.3
    tf: float = 0.01
    qmax: float = 60.0
    qfrac: float = 0.15
    polish: bool = False
    big: float = 0.05
    slack: float = 0.1
    restart: float = 20.0
    reloc: int = 0
    whole: float = 0.5

    def __post_init__(self) -> None:
        for name in ("t0", "tf", "qmax", "qfrac", "restart"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: must be a finite number > 0, got {v!r}")
        for name in ("big", "slack", "whole"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and not isinstance(v, bool) and 0.0 <= v <= 1.0):
                raise ValueError(f"{name}: must be a probability in [0, 1], got {v!r}")
        if isinstance(self.reloc, bool) or not isinstance(self.reloc, int) or self.reloc < 0:
            raise ValueError(f"reloc: must be an integer >= 0, got {self.reloc!r}")
        if not isinstance(self.polish, bool):
            raise ValueError(f"polish: must be a bool, got {self.polish!r}")


DEFAULT_PARAMS = LnsParams()
"""The measured defaults."""


@dataclass(frozen=True)
class _Route:
    """One robot's route with its cached schedule."""

    tasks: tuple[int, ...]
    done: tuple[float, ...]  # completion time of each task
    pen: tuple[float, ...]  # alpha_idle * idle + alpha_late * lateness of each task
    cost: float  # route's part of the objective (moves + penalties - revenue)
    row: int  # configuration at the end (0 = start)
    end: float  # completion time of the last task (t_now if empty)


_EST_EXACT = 400_000  # most (robot, candidate, position, task) estimates priced at once by repair
_DENSE_LIMIT = 4_000_000  # below this many (robot, row, task) elements a dense copy is cheap


def _model(x: Any) -> CostModel:
    return x if isinstance(x, CostModel) else CostModel.from_dense(x)


def _median_and_max(K: CostModel | FloatArray) -> tuple[float, float]:
    """Median and maximum of the finite moves, over every robot (classes weighted by their size)."""
    if not isinstance(K, CostModel):
        finite = K[np.isfinite(K)]
        return (float(np.median(finite)) if finite.size else 1.0, float(finite.max()) if finite.size else 1.0)
    m = K.m
    counts = np.bincount(K.type_of, minlength=K.types)
    vals = np.concatenate([K.start.ravel(), K.between.ravel()])
    w = np.concatenate([np.ones(K.n * m, dtype=np.int64), np.repeat(counts, m * m)])
    top = float(np.max(vals, where=np.isfinite(vals), initial=-_INF))
    stride = max(1, vals.size // 1_000_000)  # the median of a regular sample: a scale, not a figure
    vals, w = vals[::stride], w[::stride]
    ok = np.isfinite(vals) & (w > 0)
    vals, w = vals[ok], w[ok]
    if not vals.size:
        return 1.0, 1.0
    order = np.argsort(vals, kind="stable")
    vals, cw = vals[order], np.cumsum(w[order])
    total = int(cw[-1])

    def kth(k: int) -> float:
        return float(vals[int(np.searchsorted(cw, k, side="right"))])

    med = kth(total // 2) if total % 2 else 0.5 * (kth(total // 2 - 1) + kth(total // 2))
    return med, top


class _Moves:
    """Effective costs and times of the moves, read from the shared :class:`CostModel` form.

    ``K[i, a, b]`` is ``inf`` where the cost or the time is; ``E[i, a, b]`` likewise.  Robot
    views (``K_view[i][rows, cols]``) look elements up by index arithmetic, never copying a
    robot's matrix.
    """

    def __init__(self, K: CostModel, E: CostModel) -> None:
        self.Km, self.Em = K, E
        self.m = K.m
        self.K_view = _View(self, 0)
        self.E_view = _View(self, 1)
        self._rows: dict[tuple[int, int, int, int, int], list[float]] = {}
        self._cached = 0

    def both(self, i: Any, a: Any, b: Any) -> tuple[FloatArray, FloatArray]:
        k = self.Km.at(i, a, b)
        e = k if self.Em is self.Km else self.Em.at(i, a, b)
        ok = np.isfinite(k) & np.isfinite(e)
        return np.where(ok, k, _INF), np.where(ok, e, _INF)

    def dense(self) -> FloatArray:
        n, m = self.Km.n, self.m
        ii, aa, bb = np.ogrid[:n, : m + 1, :m]
        return self.both(ii, aa, bb)[0]

    def rows_eval(self, ii: IntArray, rows: IntArray, J: IntArray) -> tuple[FloatArray, BoolArray]:
        """``E[ii, rows][:, J]`` (inf where impossible) and the possibility mask."""
        k, e = self.both(ii[:, None], rows[:, None], J[None, :])
        return e, np.isfinite(e)

    def row_list(self, which: int, i: int, a: int) -> list[float]:
        """One row of robot ``i`` as a list (cached; robots of a class share it when no factor applies)."""
        if a and self.Km.plain and self.Em.plain:  # rows after a task: one per pair of classes
            key = (which, -1, int(self.Km.type_of[i]), int(self.Em.type_of[i]), a)
        else:
            key = (which, i, 0, 0, a)
        got = self._rows.get(key)
        if got is None:
            if self._cached > _DENSE_LIMIT:
                self._rows.clear()
                self._cached = 0
            got = self.both(i, a, np.arange(self.m))[which].tolist()
            self._rows[key] = got
            self._cached += self.m
        return got


class _View:
    """Cost (``which = 0``) or time (``1``) of the moves: ``view[i]`` is robot ``i``'s view."""

    def __init__(self, moves: _Moves, which: int) -> None:
        self.moves, self.which = moves, which

    def __getitem__(self, i: int) -> _RobotView:
        return _RobotView(self.moves, self.which, int(i))


class _RobotView:
    """Robot ``i``'s ``(m + 1, m)`` matrix by lookup: ``[rows, cols]`` with broadcasting."""

    def __init__(self, moves: _Moves, which: int, i: int) -> None:
        self.moves, self.which, self.i = moves, which, i

    def __getitem__(self, key: tuple[Any, Any]) -> Any:
        a, b = key
        out = self.moves.both(self.i, a, b)[self.which]
        return float(out) if out.ndim == 0 else out

    def tolist(self) -> _LazyRows:
        return _LazyRows(self.moves, self.which, self.i)


class _LazyRows:
    """Rows of a robot's matrix as lists, built on first use."""

    def __init__(self, moves: _Moves, which: int, i: int) -> None:
        self.moves, self.which, self.i = moves, which, i

    def __getitem__(self, a: int) -> list[float]:
        return self.moves.row_list(self.which, self.i, a)


class _Problem:
    """Index data of the prepared instance plus the hard commands."""

    def __init__(self, instance: Instance, horizon: int | None, directives: object) -> None:
        from tasking.commands.recency import Directives

        assert isinstance(directives, Directives)
        d = instance.arrays(horizon)
        self.n, self.m, self.p = d.n, d.m, d.horizon
        n, m = self.n, self.m
        K0, E0 = _model(d.K), _model(d.E)
        self.eval = _Moves(K0, E0)  # what the objective's estimate uses: the moves as given
        if directives.groups:
            raise UnsupportedCommandError(
                "lns_plan does not support hard Group commands: "
                + ", ".join(repr(g.label) for g in directives.groups)
                + " (use tasking.planning.milp.Planner, the exact mode)"
            )
        banned = np.array(directives.forbidden, dtype=np.bool_)  # (n, m)
        self.hard_by = np.where(d.hard_deadline, d.t_max, _INF)
        self.max_pos = np.full(m, self.p, dtype=np.int64)
        self.mandatory = np.zeros(m, dtype=np.bool_)
        for a in directives.assignments:
            allowed = np.zeros(n, dtype=np.bool_)
            allowed[list(a.robots)] = True
            banned[~allowed, a.task] = True
            self.mandatory[a.task] = True
            if a.within_first is not None:
                self.max_pos[a.task] = min(int(self.max_pos[a.task]), int(a.within_first))
            if a.deadline is not None:
                self.hard_by[a.task] = min(float(self.hard_by[a.task]), float(a.deadline))
        # bans and exclusions as factors on the shared form: no per-robot copy of the matrices
        ex = [
            (np.atleast_1d(np.asarray(e.robots, dtype=np.int64)), e.a + 1, e.b) for e in directives.exclusions
        ]
        pairs = None
        if ex:
            pi = np.concatenate([r for r, _, _ in ex])
            pa = np.concatenate([np.full(r.size, a, dtype=np.int64) for r, a, _ in ex])
            pb = np.concatenate([np.full(r.size, b, dtype=np.int64) for r, _, b in ex])
            pairs = (pi, pa, pb, np.full(pi.size, _INF))
        Km = K0
        if banned.any() or ex:
            Km = K0.scaled(np.where(banned, _INF, 1.0) if banned.any() else None, pairs)
        self.moves = _Moves(Km, E0)
        self.K, self.E = self.moves.K_view, self.moves.E_view
        self._constraint_forms(instance, directives, K0)
        self.rev = np.asarray(d.revenue, dtype=np.float64)
        self.t_min, self.t_max = d.t_min, d.t_max
        self.t_now = float(d.t_now)
        self.a_idle, self.a_late = float(d.alpha_idle), float(d.alpha_late)
        self.has_pos = bool((self.max_pos < self.p).any())
        no_idle = self.a_idle == 0 or bool((d.t_min <= d.t_now).all())
        no_late = self.a_late == 0 or not bool(np.isfinite(d.t_max).any())
        self.timeless = (
            no_idle and no_late and not bool(np.isfinite(self.hard_by).any()) and not self.time_limits
        )
        self.est_tasks = np.isfinite(d.t_max) & (self.a_late > 0)
        self.has_est = bool(self.est_tasks.any())
        small = n * (m + 1) * m <= _DENSE_LIMIT
        Kd = self.moves.dense() if small else None  # small instances: exactly the per-robot figures
        self.scale, top = _median_and_max(Km if Kd is None else Kd)
        self.big = 1e3 * (1.0 + top * self.p * n + float(self.rev.sum()))
        # relatedness of tasks: cheapest move between them either way, over robots
        if m:
            # inf where no robot moves
            D = Km.min_over_robots(~banned) if Kd is None else Kd[:, 1:, :].min(axis=0)
            D = np.minimum(D, D.T)
            np.fill_diagonal(D, 0.0)
            self.near = np.argsort(D, axis=1, kind="stable")
        else:
            self.near = np.zeros((0, 0), dtype=np.int64)
        self.all_tasks = np.arange(m, dtype=np.int64)
        self.late_ok = np.isfinite(self.t_max)
        self.hard_ok = np.isfinite(self.hard_by)
        self._vec = (
            self.t_min.tolist(),
            self.t_max.tolist(),
            self.hard_by.tolist(),
            self.max_pos.tolist(),
            self.rev.tolist(),
        )
        self.data = d
        self.timing = RouteTiming.of(d)
        self._list_cache: dict[int, tuple[_LazyRows, _LazyRows]] = {}
        self._est_dense: FloatArray | None = None
        self._ins_cache: dict[tuple[int, tuple[int, ...]], tuple[FloatArray, FloatArray]] = {}
        self._rem_cache: dict[tuple[int, tuple[int, ...]], FloatArray] = {}
        self._suf_cache: dict[
            tuple[int, tuple[int, ...]],
            tuple[FloatArray, FloatArray, FloatArray, IntArray, IntArray, FloatArray],
        ] = {}

    def _constraint_forms(self, instance: Instance, directives: Any, K0: CostModel) -> None:
        """Sort the constraint objects into route-level rules and whole-plan checks (module docstring)."""
        from tasking.constraints import DifferentRobots, Precede, RouteLimit, SameRobot

        self.instance = instance
        self.cons = tuple(directives.constraints)
        self.prec = directives.precedences(instance)
        self.K0 = K0  # the costs as given (inf counted as 0 in the route-cost limits)
        self.sets: list[frozenset[int]] = []  # hard different-robots sets
        self.cost_limits: dict[int, float] = {}
        self.time_limits: dict[int, float] = {}
        self.orders: list[tuple[int, int]] = []  # hard precedences: on one route, before comes first
        self.same: list[list[int]] = []  # hard same-robot sets
        self.plan_hard: list[Any] = []
        self.plan_soft: list[Any] = []
        self.route_objs: list[Any] = []
        for c in self.cons:
            if not c.hard:
                self.plan_soft.append(c)
            elif isinstance(c, DifferentRobots):
                self.sets.append(
                    frozenset(instance.task_index(t) for t in c.tasks if t in instance._index["tasks"])
                )
            elif isinstance(c, RouteLimit) and not self.prec:
                for rid in c.robots or [r.id for r in instance.robots]:
                    i = instance.robot_index(rid)
                    if c.max_cost is not None:
                        self.cost_limits[i] = min(self.cost_limits.get(i, _INF), c.max_cost)
                    if c.max_time is not None:
                        self.time_limits[i] = min(self.time_limits.get(i, _INF), c.max_time)
            else:
                if isinstance(c, Precede):
                    self.orders.append((instance.task_index(c.before), instance.task_index(c.after)))
                elif isinstance(c, SameRobot):
                    self.same.append(
                        [instance.task_index(t) for t in c.tasks if t in instance._index["tasks"]]
                    )
                elif "route" in c.forms():
                    self.route_objs.append(c)  # a user's route-level form prunes routes early
                self.plan_hard.append(c)
        self.whole = bool(self.prec or self.plan_hard or self.plan_soft)

    def enforce(self, routes: list[_Route]) -> list[_Route]:
        """Drop tasks that break a hard precedence or same-robot set, so insertion's blind spots heal.

        An ``after`` whose ``before`` is unscheduled leaves (repeatedly, along chains); a task of a
        same-robot set off the robot holding most of the set leaves.  Removing tasks never breaks
        another of these rules; a missing mandatory task is counted by :meth:`total` as usual.
        """
        if not (self.orders or self.same):
            return routes
        out = list(routes)
        for _ in range(self.m + 1):
            where = {j: i for i, r in enumerate(out) for j in r.tasks}
            drop: dict[int, set[int]] = {}
            for a, b in self.orders:
                if b in where and a not in where:
                    drop.setdefault(where[b], set()).add(b)
            for tasks in self.same:
                on = [where[j] for j in tasks if j in where]
                if len(set(on)) > 1:
                    keep = max(set(on), key=lambda i: (on.count(i), -i))
                    for j in tasks:
                        if j in where and where[j] != keep:
                            drop.setdefault(where[j], set()).add(j)
            if not drop:
                return out
            for i, gone in drop.items():
                rest = [j for j in out[i].tasks if j not in gone]
                r = self.route(i, rest)
                out[i] = r if r is not None else _feasible_prefix(self, i, rest)
        return out

    def _rules_ok(self, i: int, tasks: Sequence[int], end: float) -> bool:
        """The route-level forms of the hard constraint objects."""
        if self.sets:
            on = set(tasks)
            if any(len(on & s) > 1 for s in self.sets):
                return False
        if self.orders:
            at = {j: k for k, j in enumerate(tasks)}
            if any(a in at and b in at and at[b] < at[a] for a, b in self.orders):
                return False
        lim = self.cost_limits.get(i)
        if lim is not None:
            row, cost = 0, 0.0
            for j in tasks:
                k = float(self.K0[i, row, j])
                cost += k if math.isfinite(k) else 0.0
                row = j + 1
            if cost > lim + 1e-6:
                return False
        tl = self.time_limits.get(i)
        if tl is not None and tasks and end > tl + 1e-6:
            return False
        if self.route_objs:
            inst = self.instance
            rid, ids = inst.robots[i].id, [inst.tasks[j].id for j in tasks]
            return all(c.route_ok(inst, rid, ids) is not False for c in self.route_objs)
        return True

    # ------------------------------------------------------------------ routes
    def route(self, i: int, tasks: Sequence[int]) -> _Route | None:
        """Schedule ``tasks`` on robot ``i``; ``None`` if a hard rule breaks."""
        if len(tasks) > self.p:
            return None
        r = self._route(i, tasks)
        rules = self.sets or self.orders or self.cost_limits or self.time_limits or self.route_objs
        if r is not None and rules and not self._rules_ok(i, r.tasks, r.end):
            return None
        return r

    def _route(self, i: int, tasks: Sequence[int]) -> _Route | None:
        if self.timeless:
            return self._route_timeless(i, tasks)
        Ki, Ei = self._lists(i)
        done: list[float] = []
        pen: list[float] = []
        cost, row, t = self.timing.walk(
            Ki,
            Ei,
            tasks,
            stop=True,
            due=self._vec[2],
            slots=self._vec[3] if self.has_pos else None,
            completions=done,
            penalties=pen,
        )
        if cost == _INF:
            return None
        return _Route(tuple(tasks), tuple(done), tuple(pen), cost, row, t)

    def _route_timeless(self, i: int, tasks: Sequence[int]) -> _Route | None:
        Ki, _ = self._lists(i)
        max_pos, rev = self._vec[3], self._vec[4]
        row, cost = 0, 0.0
        for pos, j in enumerate(tasks):
            k = Ki[row][j]
            if k == _INF or pos >= max_pos[j]:
                return None
            cost += k - rev[j]
            row = j + 1
        return _Route(tuple(tasks), (), (), cost, row, self.t_now)

    def _lists(self, i: int) -> tuple[_LazyRows, _LazyRows]:
        got = self._list_cache.get(i)
        if got is None:
            got = (self.K[i].tolist(), self.E[i].tolist())  # lazy rows, shared by a class
            self._list_cache[i] = got
        return got

    def full_costs(self, i: int, r: _Route) -> FloatArray:
        """:meth:`insert_costs` of every task into route ``r`` of robot ``i`` (cached)."""
        return self._full(i, r)[0]

    def full_ends(self, i: int, r: _Route) -> FloatArray:
        """Route end (last completion) after each insertion of :meth:`full_costs` (cached)."""
        return self._full(i, r)[1]

    def _full(self, i: int, r: _Route) -> tuple[FloatArray, FloatArray]:
        key = (i, r.tasks)
        got = self._ins_cache.get(key)
        if got is None:
            if len(self._ins_cache) > 4000:
                self._ins_cache.clear()
            got = self.insert_costs_ends(i, r, self.all_tasks)
            self._ins_cache[key] = got
        return got

    def insert_costs(self, i: int, r: _Route, C: IntArray) -> FloatArray:
        """Change of route ``i``'s cost when each task of ``C`` is inserted at each position.

        Returns an array of shape ``(len(C), len(r.tasks) + 1)``; ``inf`` where infeasible.
        """
        return self.insert_costs_ends(i, r, C)[0]

    def insert_costs_ends(self, i: int, r: _Route, C: IntArray) -> tuple[FloatArray, FloatArray]:
        """:meth:`insert_costs` and the route's new end (last completion) for each insertion.

        Both arrays have shape ``(len(C), len(r.tasks) + 1)``; the ends are meaningful where the
        cost is finite (timeless problems: ``t_now``).
        """
        tasks = r.tasks
        L, q = len(tasks), C.size
        ends = np.full((q, L + 1), self.t_now)
        if q == 0 or len(tasks) >= self.p:
            return np.full((q, L + 1), _INF), ends
        Ki = self.K[i]
        nxt = np.array(tasks, dtype=np.int64)
        prev = np.empty(L + 1, dtype=np.int64)
        prev[0] = 0
        prev[1:] = nxt + 1
        d = Ki[prev[None, :], C[:, None]]  # (q, L+1) move into the candidate
        if L:
            d[:, :L] += Ki[C[:, None] + 1, nxt[None, :]] - Ki[prev[:-1], nxt][None, :]
        d -= self.rev[C][:, None]
        if self.has_pos:
            ok = np.arange(L + 1)[None, :] < self.max_pos[C][:, None]
            if L:
                shift_ok = (np.arange(L) + 1) < self.max_pos[nxt]
                suffix = np.flip(np.logical_and.accumulate(np.flip(shift_ok)))
                ok &= np.append(suffix, True)[None, :]
            d[~ok] = _INF
        if not self.timeless:
            ok = np.isfinite(d)
            with np.errstate(invalid="ignore"):
                ends = self._time_terms(i, r, C, prev, d, ok)
            ok &= np.isfinite(d)
            d[~ok] = _INF
        return np.asarray(d, dtype=np.float64), ends

    def _time_terms(
        self, i: int, r: _Route, C: IntArray, prev: IntArray, d: FloatArray, ok: BoolArray
    ) -> FloatArray:
        """Add the idle/lateness change of inserting each task of ``C`` at each position; mark hard breaks.

        Returns the route's new end (last completion) for each insertion, shape ``(len(C), L + 1)``.

        The shifted suffix is propagated in closed form (max-plus): inserted before task ``c``, with
        arrival ``A`` there, task ``s >= c`` completes at ``max(A + P[s] - P[c], W[c, s])`` (see
        :meth:`_suffix`), and the suffix's idle time telescopes to its last completion minus ``A`` minus
        its travel time.
        """
        L = len(r.tasks)
        Ei = self.E[i]
        a_idle, a_late = self.a_idle, self.a_late
        cprev = np.array([self.t_now, *r.done])
        arr = cprev[None, :] + Ei[prev[None, :], C[:, None]]
        done, idle, late = append_step(self.data, arr, C[:, None])
        if a_idle:
            d += a_idle * idle
        if a_late:
            d += a_late * late
        ok &= done <= self.hard_by[C][:, None] + _TOL
        if not L:
            return np.asarray(done, dtype=np.float64)
        P, Pm, W, late_cols, hard_cols, sufpen = self._suffix(i, r)
        A = done[:, :L] + Ei[C[:, None] + 1, prev[None, 1:] - 1]  # (q, L) arrival at the shifted task
        dn = np.maximum((A - P[None, :])[:, :, None] + Pm[None, :, :], W[None, :, :])  # (q, c, s)
        extra = -sufpen[None, :]
        if a_idle:
            extra = extra + a_idle * (dn[:, :, L - 1] - A - (P[L - 1] - P)[None, :])
        if a_late and late_cols.size:
            cols = np.asarray(r.tasks, dtype=np.int64)[late_cols]
            extra = extra + a_late * np.maximum(dn[:, :, late_cols] - self.t_max[cols], 0.0).sum(axis=2)
        d[:, :L] += extra
        if hard_cols.size:
            cols = np.asarray(r.tasks, dtype=np.int64)[hard_cols]
            ok[:, :L] &= (dn[:, :, hard_cols] <= self.hard_by[cols] + _TOL).all(axis=2)
        ends = np.empty(done.shape)
        ends[:, :L] = dn[:, :, L - 1]
        ends[:, L] = done[:, L]
        return ends

    def _suffix(
        self, i: int, r: _Route
    ) -> tuple[FloatArray, FloatArray, FloatArray, IntArray, IntArray, FloatArray]:
        """Schedule data of route ``r`` for :meth:`_time_terms` (cached).

        ``P[s]``: travel time from task 0 to task ``s``; ``Pm[c, s] = P[s]`` and
        ``W[c, s] = P[s] + max(t_min[k] - P[k], c <= k <= s)`` for ``s >= c``, ``-inf`` below the
        diagonal; the positions with a finite ``t_max`` and with a hard deadline; ``sufpen[c]``: the
        penalties of tasks ``c..L-1``.
        """
        key = (i, r.tasks)
        got = self._suf_cache.get(key)
        if got is None:
            t = np.asarray(r.tasks, dtype=np.int64)
            L = t.size
            P = np.zeros(L)
            if L > 1:
                P[1:] = np.cumsum(self.E[i][t[:-1] + 1, t[1:]])
            low = _lower(L)  # -inf below the diagonal, 0 elsewhere
            W = P[None, :] + np.maximum.accumulate((self.t_min[t] - P)[None, :] + low, axis=1)
            late_cols = np.flatnonzero(self.late_ok[t])
            hard_cols = np.flatnonzero(self.hard_ok[t])
            sufpen = np.cumsum(np.asarray(r.pen[::-1], dtype=np.float64))[::-1]
            if len(self._suf_cache) > 4000:
                self._suf_cache.clear()
            got = (P, P[None, :] + low, W, late_cols, hard_cols, sufpen)
            self._suf_cache[key] = got
        return got

    def polish(self, i: int, r: _Route) -> _Route:
        """Intra-route descent: best or-opt (segments of 1-3), 2-opt or swap move until none improves."""
        for _ in range(2 * self.p):
            L = len(r.tasks)
            if L < 2:
                return r
            perms = np.array(r.tasks, dtype=np.int64)[_templates(L)]
            costs = self.route_costs(i, perms)
            k = int(np.argmin(costs))
            if not costs[k] < r.cost - 1e-7:
                return r
            new = self.route(i, perms[k].tolist())
            if new is None or not new.cost < r.cost - 1e-7:  # pragma: no cover - rounding only
                return r
            r = new
        return r

    def drop_unprofitable(self, i: int, r: _Route, routes: Sequence[_Route] | None = None) -> _Route:
        """Remove, one at a time, the task whose removal lowers the route cost most.

        Given the plan ``routes`` (route ``i`` is replaced) and estimated lateness in the objective,
        removals are valued on the whole objective: a task that leaves the plan is charged its
        estimate, and the others' estimates move with the route's end.
        """
        plan = list(routes) if routes is not None and self.has_est else None

        def value(o: _Route) -> float:
            if plan is None:
                return o.cost
            plan[i] = o
            return self.total(plan)[0]

        while r.tasks:
            options = [self.route(i, r.tasks[:k] + r.tasks[k + 1 :]) for k in range(len(r.tasks))]
            costs = [
                value(o) if o is not None and not self.mandatory[j] else _INF
                for o, j in zip(options, r.tasks, strict=True)
            ]
            k = int(np.argmin(costs))
            if not costs[k] < value(r) - 1e-7:
                return r
            got = options[k]
            assert got is not None
            r = got
        return r

    def route_costs(self, i: int, perms: IntArray) -> FloatArray:
        """Route cost of each row of ``perms`` on robot ``i`` (``inf`` if infeasible)."""
        P, L = perms.shape
        prev = np.empty_like(perms)
        prev[:, 0] = 0
        prev[:, 1:] = perms[:, :-1] + 1
        cost = self.K[i][prev, perms].sum(axis=1) - self.rev[perms[0]].sum()
        if self.has_pos:
            cost[~(np.arange(L)[None, :] < self.max_pos[perms]).all(axis=1)] = _INF
        if self.timeless:
            return np.where(np.isfinite(cost), cost, _INF)
        Ei = self.E[i]
        t = np.full(P, self.t_now)
        with np.errstate(invalid="ignore"):
            for s in range(L):
                js = perms[:, s]
                done, idle, late = append_step(self.data, t + Ei[prev[:, s], js], js)
                cost += self.a_idle * idle + self.a_late * late
                cost[done > self.hard_by[js] + _TOL] = _INF
                t = done
        return np.where(np.isfinite(cost), cost, _INF)

    def removal_costs(self, i: int, r: _Route) -> FloatArray:
        """Route cost of ``r`` on robot ``i`` without each of its tasks (``inf`` if infeasible; cached)."""
        key = (i, r.tasks)
        got = self._rem_cache.get(key)
        if got is None:
            L = len(r.tasks)
            if L <= 1:
                got = np.zeros(L)
            else:
                perms = np.array(r.tasks, dtype=np.int64)[_drops(L)]
                got = self.route_costs(i, perms) + self.rev[perms[0]].sum() - self.rev[perms].sum(axis=1)
            if len(self._rem_cache) > 4000:
                self._rem_cache.clear()
            self._rem_cache[key] = got
        return got

    def relocate(self, routes: Sequence[_Route], obj: float, max_moves: int) -> tuple[list[_Route], float]:
        """Inter-route descent: move one task to its best slot in another route while the objective gains.

        Every (task, target route) pair is scored at once from the cached insertion and removal costs;
        the best move is made if the whole plan's objective (with the estimated lateness) falls.
        Returns the routes and their objective.
        """
        out = list(routes)
        n, m = self.n, self.m
        if n < 2:
            return out, obj
        ar = np.arange(m)
        skip: set[tuple[int, int]] = set()
        for _ in range(max_moves):
            F = np.empty((n, m))
            Q = np.empty((n, m), dtype=np.int64)
            for b in range(n):
                fc = self.full_costs(b, out[b])
                Q[b] = np.argmin(fc, axis=1)
                F[b] = fc[ar, Q[b]]
            val, move = -1e-7, None
            for a in range(n):
                r = out[a]
                if not r.tasks:
                    continue
                t = np.array(r.tasks, dtype=np.int64)
                D = (self.removal_costs(a, r) - r.cost)[:, None] + F[:, t].T  # (L, n)
                D[:, a] = _INF
                for k, b in skip:
                    if k in r.tasks:
                        D[r.tasks.index(k), b] = _INF
                flat = int(np.argmin(D))
                k, b = divmod(flat, n)
                if D[k, b] < val:
                    val, move = float(D[k, b]), (a, k, b)
            if move is None:
                break
            a, k, b = move
            j = out[a].tasks[k]
            pos = int(Q[b, j])
            ra = self.route(a, out[a].tasks[:k] + out[a].tasks[k + 1 :])
            tb = out[b].tasks
            rb = self.route(b, (*tb[:pos], j, *tb[pos:]))
            if ra is None or rb is None:  # pragma: no cover - numerical corner only
                skip.add((j, b))
                continue
            trial = list(out)
            trial[a], trial[b] = ra, rb
            t_obj = self.total(trial)[0]
            if t_obj < obj - _TOL:
                out, obj = trial, t_obj
            else:  # the estimated lateness of unscheduled tasks outweighs the gain
                skip.add((j, b))
                if len(skip) > 3:
                    break
        return out, obj

    # --------------------------------------------------------------- objective
    def est_vector(self, routes: Sequence[_Route], scheduled: BoolArray) -> FloatArray:
        """Estimated lateness charge of every task (0 for scheduled ones)."""
        out = np.zeros(self.m)
        J = np.flatnonzero(self.est_tasks & ~scheduled)
        if J.size == 0:
            return out
        rows = [r.row for r in routes]
        ends = [r.end for r in routes]
        late = estimated_lateness(self.data, rows, ends, J)
        out[J] = self.a_late * np.where(np.isnan(late), 0.0, late)
        return out

    def total(self, routes: Sequence[_Route]) -> tuple[float, int]:
        """(objective incl. penalties, number of mandatory tasks left out and hard breaches)."""
        scheduled = self.scheduled(routes)
        missing = int((self.mandatory & ~scheduled).sum())
        if self.whole:  # waits and whole-plan constraints: score the plan exactly
            obj, bad = self.exact(routes)
            missing += bad
            return obj + self.big * missing, missing
        obj = sum(r.cost for r in routes) + float(self.est_vector(routes, scheduled).sum())
        return obj + self.big * missing, missing

    def ids(self, routes: Sequence[_Route]) -> dict[str, tuple[str, ...]]:
        inst = self.instance
        return {rb.id: tuple(inst.tasks[j].id for j in routes[i].tasks) for i, rb in enumerate(inst.robots)}

    def exact(self, routes: Sequence[_Route]) -> tuple[float, int]:
        """Objective with the precedences' waits plus soft penalties, and the number of hard breaches."""
        from tasking.plan import evaluate

        inst = self.instance
        ids = self.ids(routes)
        ev = evaluate(inst, ids, self.p, precedences=self.prec)
        bad = len(ev.violations) + sum(len(c.check(inst, ids, ev)) for c in self.plan_hard)
        pen = sum(c.penalty * c.violation(inst, ids, ev) for c in self.plan_soft)
        return ev.objective + pen, bad

    def violated(self, routes: Sequence[_Route]) -> tuple[tuple[str, float], ...]:
        """Soft constraints the plan violates, with the amount."""
        from tasking.plan import evaluate

        if not self.plan_soft:
            return ()
        inst = self.instance
        ids = self.ids(routes)
        ev = evaluate(inst, ids, self.p, precedences=self.prec)
        out = ((c.label, float(c.violation(inst, ids, ev))) for c in self.plan_soft)
        return tuple((lab, v) for lab, v in out if v > 1e-9)

    def scheduled(self, routes: Sequence[_Route]) -> BoolArray:
        s = np.zeros(self.m, dtype=np.bool_)
        for r in routes:
            s[list(r.tasks)] = True
        return s

    # ------------------------------------------------------------------ repair
    def repair(
        self,
        routes: list[_Route],
        cand: IntArray,
        rng: np.random.Generator,
        regret: bool,
        noise: float,
        slack: float = 0.0,
        whole: bool = True,
    ) -> list[_Route]:
        """Insert candidates (regret-2 or greedy) while an insertion costs less than ``slack``.

        With ``whole`` (and arrays small enough) an insertion is valued by the change of the whole
        objective, the estimates of the other unscheduled tasks included; else by its route cost
        less the candidate's own estimate.
        """
        routes = list(routes)
        q, n = cand.size, self.n
        if q == 0 or n == 0:
            return routes
        # with estimated lateness, an insertion also moves the estimates of the other unscheduled tasks
        # (a robot that takes a task reaches the others later, or from elsewhere): priced exactly when
        # the arrays are small, else only the candidate's own estimate counts (it leaves the plan)
        whole = (
            whole
            and self.has_est
            and n * q * (self.p + 1) * int(self.est_tasks.sum()) <= _EST_EXACT
            and n * (self.m + 1) * self.m <= _DENSE_LIMIT
        )
        bonus = self.big * self.mandatory[cand]
        if self.has_est and not whole:
            bonus = bonus + self.est_vector(routes, self.scheduled(routes))[cand]
        M = np.full((q, n), _INF)
        P = np.zeros((q, n), dtype=np.int64)
        all_rows = np.arange(q)
        if whole:
            self._whole_columns(routes, cand, M, P, all_rows)
        else:
            for i in range(n):
                full = self.full_costs(i, routes[i])[cand]
                P[:, i] = np.argmin(full, axis=1)
                M[:, i] = full[all_rows, P[:, i]]
        alive = np.ones(q, dtype=np.bool_)
        jitter = np.exp(noise * rng.standard_normal(q)) if noise > 0 else None  # > 0
        while True:
            V = M - bonus[:, None]
            best = V.min(axis=1)
            usable = alive & (best < slack - _TOL)
            if not usable.any():
                break
            if regret and n > 1:
                part = np.partition(V, 1, axis=1)
                second = np.where(np.isfinite(part[:, 1]), part[:, 1], 0.0)
                score = second - best + 1e-9 * -best
                if jitter is not None:
                    score = score * jitter
                k = int(np.argmax(np.where(usable, score, -_INF)))
            else:
                score = best if jitter is None else best * np.where(best < 0, jitter, 1.0 / jitter)
                k = int(np.argmin(np.where(usable, score, _INF)))
            i = int(np.argmin(V[k]))
            j = int(cand[k])
            pos = int(P[k, i])
            tasks = routes[i].tasks
            new = self.route(i, (*tasks[:pos], j, *tasks[pos:]))
            alive[k] = False
            M[k, :] = _INF
            if new is None:  # numerical corner: skip this candidate here
                continue
            routes[i] = new
            rest = np.flatnonzero(alive)
            if whole:
                self._whole_columns(routes, cand, M, P, rest)
                continue
            self._column(i, new, cand, M, P, rest)
            if self.has_est and rest.size:
                bonus[rest] = (
                    self.big * self.mandatory[cand[rest]]
                    + self.est_vector(routes, self.scheduled(routes))[cand[rest]]
                )
        return routes

    def _whole_columns(
        self, routes: Sequence[_Route], cand: IntArray, M: FloatArray, P: IntArray, rows: IntArray
    ) -> None:
        """Fill ``M[rows, i]`` and ``P[rows, i]``: each candidate's best insertion into each route.

        Insertions are valued by the change of the whole objective (route cost plus every
        unscheduled task's estimate).
        """
        if rows.size == 0:
            return
        C = cand[rows]
        U, soon, total = self._est_state(routes)
        for i, r in enumerate(routes):
            costs, ends = self._full(i, r)
            costs, ends = costs[C], ends[C]
            val = costs + self._est_change(i, r, C, ends, U, soon, total)
            val[~np.isfinite(costs)] = _INF
            P[rows, i] = np.argmin(val, axis=1)
            M[rows, i] = val[np.arange(rows.size), P[rows, i]]

    def _est_state(self, routes: Sequence[_Route]) -> tuple[IntArray, FloatArray, float]:
        """Unscheduled tasks with an estimate, each robot's soonest completion of them, the estimates' sum."""
        U = np.flatnonzero(self.est_tasks & ~self.scheduled(routes)).astype(np.int64)
        rows = np.array([r.row for r in routes], dtype=np.int64)
        ends = np.array([r.end for r in routes])
        soon = ends[:, None] + self._est_times()[np.arange(self.n)[:, None], rows[:, None], U[None, :]]
        first = soon.min(axis=0) if U.size else np.zeros(0)
        late = np.where(np.isfinite(first), np.maximum(first - self.t_max[U], 0.0), 0.0)
        return U, soon, self.a_late * float(late.sum())

    def _est_times(self) -> FloatArray:
        """The moves' times as the estimate reads them, dense ``(n, m + 1, m)``, ``inf`` where impossible.

        Only built for :meth:`_whole_columns`, whose size guard keeps ``n * m * m`` small.
        """
        if self._est_dense is None:
            n, m = self.n, self.m
            ii, aa, bb = np.ogrid[:n, : m + 1, :m]
            self._est_dense = self.eval.both(ii, aa, bb)[1]
        return self._est_dense

    def _est_change(
        self, i: int, r: _Route, C: IntArray, ends: FloatArray, U: IntArray, soon: FloatArray, total: float
    ) -> FloatArray:
        """Change of the estimates' sum when each task of ``C`` enters route ``r`` at each position.

        An insertion before the last task delays the route's end, so the soonest completions from
        robot ``i`` shift by as much (only the tasks robot ``i`` reaches first can change); an append
        also moves the robot's last configuration to the task's.  The inserted task's own estimate
        leaves the sum.
        """
        q, L, J = C.size, len(r.tasks), U.size
        if J == 0:
            return np.zeros((q, L + 1))
        if self.n > 1:  # soonest over the other robots: the smallest, or the second where robot i has it
            two = np.partition(soon, 1, axis=0)[:2]
            other = np.where(soon[i] <= two[0], two[1], two[0])
        else:
            other = np.full(J, _INF)
        tm = self.t_max[U]
        first = np.minimum(other, soon[i])
        cur = np.where(np.isfinite(first), np.maximum(first - tm, 0.0), 0.0)  # each estimate / a_late
        at = np.full(self.m, -1, dtype=np.int64)
        at[U] = np.arange(J)
        k_own = at[C]
        own_cur = np.where(k_own >= 0, cur[np.maximum(k_own, 0)], 0.0)  # (q,)
        own = U[None, :] == C[:, None]  # (q, J)
        out = np.empty((q, L + 1))
        with np.errstate(invalid="ignore"):
            if L:
                Ji = np.flatnonzero(soon[i] < other)  # finite: robot i is the soonest
                if Ji.size:
                    s = np.minimum(other[Ji], soon[i, Ji][None, None, :] + (ends[:, :L] - r.end)[:, :, None])
                    late = np.where(own[:, None, Ji], cur[Ji], np.maximum(s - tm[Ji], 0.0))
                    out[:, :L] = (late - cur[Ji]).sum(axis=2)
                else:
                    out[:, :L] = 0.0
            s = np.minimum(other, ends[:, L][:, None] + self._est_times()[i][(C + 1)[:, None], U[None, :]])
            late = np.where(own, cur, np.where(np.isfinite(s), np.maximum(s - tm, 0.0), 0.0))
            out[:, L] = (late - cur).sum(axis=1)
        out -= own_cur[:, None]
        return np.asarray(self.a_late * out, dtype=np.float64)

    def _column(self, i: int, r: _Route, cand: IntArray, M: FloatArray, P: IntArray, rows: IntArray) -> None:
        if rows.size == 0:
            return
        mat = self.insert_costs(i, r, cand[rows])
        P[rows, i] = np.argmin(mat, axis=1)
        M[rows, i] = mat[np.arange(rows.size), P[rows, i]]


_TEMPLATE_CACHE: dict[int, IntArray] = {}


def _templates(L: int) -> IntArray:
    """Index permutations of ``range(L)``: or-opt moves of 1-3 tasks, 2-opt reversals, swaps."""
    got = _TEMPLATE_CACHE.get(L)
    if got is not None:
        return got
    base = list(range(L))
    rows: list[list[int]] = []
    for sl in (1, 2, 3):
        for a in range(L - sl + 1):
            seg, rest = base[a : a + sl], base[:a] + base[a + sl :]
            for b in range(len(rest) + 1):
                if b != a:
                    rows.append(rest[:b] + seg + rest[b:])
    for a in range(L):
        for b in range(a + 1, L):
            rows.append(base[:a] + base[a : b + 1][::-1] + base[b + 1 :])
            sw = list(base)
            sw[a], sw[b] = sw[b], sw[a]
            rows.append(sw)
    arr = np.unique(np.array(rows, dtype=np.int64).reshape(-1, L), axis=0)
    arr = arr[(arr != np.arange(L)).any(axis=1)]
    _TEMPLATE_CACHE[L] = arr
    return np.asarray(arr, dtype=np.int64)


_DROP_CACHE: dict[int, IntArray] = {}
_LOWER_CACHE: dict[int, FloatArray] = {}


def _lower(L: int) -> FloatArray:
    """``(L, L)`` matrix: ``-inf`` below the diagonal, ``0`` on and above it."""
    got = _LOWER_CACHE.get(L)
    if got is None:
        got = np.where(np.tri(L, k=-1, dtype=np.bool_), -_INF, 0.0)
        _LOWER_CACHE[L] = got
    return got


def _drops(L: int) -> IntArray:
    """Row ``k`` is ``range(L)`` without ``k``: shape ``(L, L - 1)``."""
    got = _DROP_CACHE.get(L)
    if got is None:
        full = np.broadcast_to(np.arange(L), (L, L))
        got = np.asarray(full[~np.eye(L, dtype=np.bool_)].reshape(L, L - 1), dtype=np.int64)
        _DROP_CACHE[L] = got
    return got


def _ruin(
    pb: _Problem, routes: list[_Route], rng: np.random.Generator, q: int
) -> tuple[list[_Route], list[int]]:
    """Remove about ``q`` scheduled tasks; returns the routes and the removed tasks."""
    where = {j: (i, k) for i, r in enumerate(routes) for k, j in enumerate(r.tasks)}
    if not where:
        return routes, []
    sched = np.array(sorted(where), dtype=np.int64)
    q = max(1, min(q, sched.size))
    op = rng.integers(3)
    drop: dict[int, set[int]] = {}
    if op == 0:  # random tasks
        for j in rng.choice(sched, size=q, replace=False):
            drop.setdefault(where[int(j)][0], set()).add(int(j))
    elif op == 1:  # tasks related to a seed
        seed = int(rng.choice(sched))
        count = 0
        for j in pb.near[seed]:
            if int(j) in where:
                drop.setdefault(where[int(j)][0], set()).add(int(j))
                count += 1
                if count >= q:
                    break
    else:  # strings from routes near a seed (SISR)
        seed = int(rng.choice(sched))
        lmax = max(1, min(pb.p, 10))
        count = 0
        for j in pb.near[seed]:
            jj = int(j)
            if jj not in where or where[jj][0] in drop:
                continue
            i, k = where[jj]
            L = len(routes[i].tasks)
            ln = int(rng.integers(1, min(lmax, L) + 1))
            lo = int(rng.integers(max(0, k - ln + 1), min(k, L - ln) + 1))
            drop[i] = set(routes[i].tasks[lo : lo + ln])
            count += ln
            if count >= q:
                break
    out = list(routes)
    removed: list[int] = []
    for i, gone in drop.items():
        keep = [j for j in routes[i].tasks if j not in gone]
        r = pb.route(i, keep)
        if r is None:  # without the triangle inequality a removal can delay a hard deadline
            r = _feasible_prefix(pb, i, keep)
        removed += [j for j in routes[i].tasks if j not in r.tasks]
        out[i] = r
    return out, removed


def _feasible_prefix(pb: _Problem, i: int, tasks: Sequence[int]) -> _Route:
    """The longest feasible prefix of ``tasks`` on robot ``i``."""
    for cut in range(len(tasks), -1, -1):
        r = pb.route(i, tasks[:cut])
        if r is not None:
            return r
    raise AssertionError("the empty route is always feasible")  # pragma: no cover


def lns_plan(
    instance: Instance,
    horizon: int | None = None,
    commands: CommandLog | Sequence[Command] | None = None,
    *,
    time_limit: float,
    seed: int = 0,
    start: Mapping[str, Sequence[str]] | None = None,
    callback: Callable[[Plan], bool] | None = None,
    clock: Callable[[], float] = time.perf_counter,
    params: LnsParams = DEFAULT_PARAMS,
) -> Plan:
    """Plan a (large) instance with ruin-and-recreate LNS until ``time_limit``.

    Parameters
    ----------
    instance : Instance
        The problem.
    horizon : int, optional
        Most tasks per robot (default ``instance.horizon``).
    commands : CommandLog or sequence of Command, optional
        Supervisor commands, applied as :func:`tasking.commands.application.prepare`
        applies them for the MILP.
    time_limit : float
        Seconds (on ``clock``) to search; the construction always completes.
    seed : int
        Seed of the search's random generator.
    start : mapping robot id -> task ids, optional
        Initial routes.  Each route is kept up to its first task that breaks a
        hard rule (impossible move, hard deadline, hard command); unknown ids
        are dropped.  The result is never worse than the kept routes.
    callback : callable, optional
        Receives each improving plan (meeting every hard command); returning
        ``True`` stops the search and that plan is returned.
    clock : callable
        Time source in seconds; inject a fake one for reproducible runs (the
        search is a deterministic function of the seed and the clock values).
    params : LnsParams
        Search parameters (the measured defaults).

    Returns
    -------
    Plan
        Status ``FEASIBLE``, backend ``"lns"``, figures recomputed from the
        routes on the prepared instance (:func:`tasking.plan.plan_from_routes`).

    Raises
    ------
    UnsupportedCommandError
        For a hard Group command.
    ValueError
        When ``time_limit`` is negative or no plan meeting the hard commands
        was found (the unmet commands are named).
    """
    if not (isinstance(time_limit, int | float) and time_limit >= 0):
        raise ValueError(f"time_limit must be a number >= 0, got {time_limit!r}")
    t0 = clock()
    prep = prepare(instance, commands)
    inst = prep.instance
    pb = _Problem(inst, horizon, prep.directives)
    rng = np.random.default_rng(seed)
    n, m = pb.n, pb.m

    def routes_of(sol: Sequence[_Route]) -> dict[str, tuple[str, ...]]:
        return {rb.id: tuple(inst.tasks[j].id for j in sol[i].tasks) for i, rb in enumerate(inst.robots)}

    def to_plan(sol: Sequence[_Route], msg: str) -> Plan:
        plan = plan_from_routes(
            inst,
            routes_of(sol),
            pb.p,
            status=Status.FEASIBLE,
            backend="lns",
            formulation="lns",
            solve_seconds=clock() - t0,
            message=msg,
            precedences=pb.prec,
        )
        return replace(plan, lapsed=prep.directives.lapsed, violated=pb.violated(sol))

    # --- initial routes: the start (feasible prefixes), then regret insertion
    init: list[_Route] = []
    used: set[int] = set()
    for i, rb in enumerate(inst.robots):
        ids = start.get(rb.id, ()) if start is not None else ()
        idx = []
        for tid in ids:
            if tid in inst._index["tasks"]:
                j = inst.task_index(tid)
                if j not in used:
                    idx.append(j)
                    used.add(j)
        r = _feasible_prefix(pb, i, idx[: pb.p])
        used -= set(idx) - set(r.tasks)
        init.append(r)
    start_obj, start_missing = pb.total(init)
    free = np.flatnonzero(~pb.scheduled(init)).astype(np.int64)
    built = pb.enforce(pb.repair(init, free, rng, regret=True, noise=0.0))
    cur = built if pb.total(built)[0] <= start_obj else init
    cur_obj, cur_missing = pb.total(cur)
    best, best_obj, best_missing = cur, cur_obj, cur_missing
    iterations = 0
    stopped = False
    if callback is not None and best_missing == 0:
        stopped = bool(callback(to_plan(best, "construction")))

    # --- LNS
    last_gain = 0
    moves = sum(len(r.tasks) for r in cur)
    arc = (sum(r.cost for r in cur) + float(pb.rev[pb.scheduled(cur)].sum())) / max(1, moves)
    arc = arc if arc > 0 else pb.scale  # an empty start: the slack repairs still need a scale
    T0 = params.t0 * arc
    q_hi = max(2, min(int(params.qmax), int(params.qfrac * max(m, 1)) + 2))
    while not stopped and m and n:
        frac = (clock() - t0) / time_limit if time_limit > 0 else 1.0
        if frac >= 1.0:
            break
        iterations += 1
        temp = T0 * (params.tf**frac)
        if rng.random() < params.big:  # now and then a large ruin
            q = int(rng.integers(2, max(3, int(0.5 * m), min(m, 10)) + 1))
        else:
            q = int(rng.integers(2, q_hi + 1))
        if iterations - last_gain > params.restart * (1 + m):  # stagnation: back to the best plan
            cur, cur_obj, cur_missing, last_gain = best, best_obj, best_missing, iterations
        ruined, _ = _ruin(pb, cur, rng, q)
        sched = pb.scheduled(ruined)
        cand = np.flatnonzero(~sched).astype(np.int64)
        regret = bool(rng.random() < 0.5)
        slack = float(rng.exponential(arc)) if rng.random() < params.slack else 0.0
        noise = float(rng.choice(_NOISE))
        whole = bool(rng.random() < params.whole)
        new = pb.repair(ruined, cand, rng, regret=regret, noise=noise, slack=slack, whole=whole)
        new = pb.enforce(new)
        if slack:
            for i, r in enumerate(new):
                if r is not cur[i]:
                    new[i] = pb.drop_unprofitable(i, r, new)
        if params.polish:
            new = [r if r is cur[i] else pb.polish(i, r) for i, r in enumerate(new)]
        new_obj, new_missing = pb.total(new)
        worse = max(0.0, new_obj - cur_obj)
        if new_obj < cur_obj - _TOL or rng.random() < math.exp(-worse / max(temp, 1e-12)):
            cur, cur_obj, cur_missing = new, new_obj, new_missing
            if cur_obj < best_obj - _TOL and params.reloc:  # a new best: inter-route descent
                cur, cur_obj = pb.relocate(cur, cur_obj, params.reloc)
            if cur_obj < best_obj - _TOL:
                best, best_obj, best_missing, last_gain = cur, cur_obj, cur_missing, iterations
                if callback is not None and best_missing == 0:
                    stopped = bool(callback(to_plan(best, f"iteration {iterations}")))

    if m and n and not stopped:  # last intra-route descent on the best plan, kept if the objective gains
        polished = [pb.polish(i, r) for i, r in enumerate(best)]
        pol_obj, pol_missing = pb.total(polished)
        for _ in range(20):  # alternate inter-route relocations and intra-route polish while they gain
            moved, mv_obj = pb.relocate(polished, pol_obj, 10 * (m + n))
            if not mv_obj < pol_obj - _TOL:
                break
            polished = [
                r if r is moved_r else pb.polish(i, moved_r)
                for i, (r, moved_r) in enumerate(zip(polished, moved, strict=True))
            ]
            pol_obj, pol_missing = pb.total(polished)
        if pol_obj < best_obj - _TOL and pol_missing <= best_missing:
            best, best_obj, best_missing = polished, pol_obj, pol_missing
            if callback is not None and best_missing == 0 and not stopped:
                stopped = bool(callback(to_plan(best, "final polish")))
    if best_missing:
        unmet = prep.directives.violations(inst, routes_of(best))
        raise ValueError("lns_plan found no plan meeting the hard commands: " + "; ".join(unmet))
    plan = to_plan(best, f"lns: {iterations} iterations" + (", stopped by the callback" if stopped else ""))
    problems = prep.directives.violations(inst, plan.routes)
    if problems:  # pragma: no cover - the search only builds plans that meet them
        raise AssertionError("lns_plan broke hard commands: " + "; ".join(problems))
    return plan


anytime_plan = lns_plan
"""Deprecated alias of :func:`lns_plan` (the LNS's old name), kept for one release."""
