r"""Set partitioning over robot routes: column generation and route enumeration (``"routes"``).

The time-extended problem of :mod:`formulations.exact` written over whole
routes instead of arcs.  A *route* ``r`` of robot ``i`` is a sequence of
distinct tasks (at most ``p``) the robot can execute in that order (finite
moves, hard deadlines met); its cost is the plan objective of that robot
alone,

.. math::

    c_r = \sum_{(a, b) \in r} K_{i a b} + \alpha_1 \sum_{b \in r} \mathrm{idle}_b
          + \alpha_2 \sum_{b \in r} \mathrm{late}_b - \sum_{b \in r} \rho_b ,

with completion times, idle and lateness as in (5.19)-(5.25) (completion
``max(arrival, t_min)``, the whole wait is idle).  With :math:`\lambda_r \in
\{0, 1\}`, :math:`a_{rb} = 1` when route ``r`` contains task ``b``:

.. math::

    \min \sum_r c_r \lambda_r \quad \text{s.t.} \quad
    \sum_r a_{rb} \lambda_r \le 1 \;\; (b = 1..m), \qquad
    \sum_{r \text{ of } i} \lambda_r \le 1 \;\; (i = 1..n)

(the empty route costs 0, so a robot may take none).  This is the MILP's
problem without the estimated lateness of *unscheduled* tasks (the thesis's
extension that charges a task no robot does as if the soonest robot took it
next): that term couples the robots' route ends and is not a sum over
routes.  It is non-negative, so the set-partitioning optimum :math:`z^*` is a
lower bound on the plan optimum, and when the plan that attains it charges
no estimate, the plan is optimal.

Algorithm (all in arrays; :func:`solve_routes`)
-----------------------------------------------
1. **Column generation** on the LP relaxation (HiGHS through
   :func:`scipy.optimize.linprog`).  With duals :math:`\pi_b \le 0` of the
   task rows and :math:`\mu_i \le 0` of the robot rows, the reduced cost of a
   route is :math:`\bar c_r = c_r - \sum_b \pi_b a_{rb} - \mu_i`; pricing looks
   for :math:`\bar c_r < 0` robot by robot with a forward labelling over
   route length (layer ``q`` holds routes of ``q`` tasks).  A label is (node,
   completion time ``t``, reduced cost so far ``c``, task bitmask); a label
   dominates another at the same node and length when its mask is a subset,
   ``t`` is not later and :math:`c - \alpha_1 t` is not larger (starting
   :math:`\delta` earlier costs at most :math:`\alpha_1 \delta` more idle
   later, and never more lateness).  Cheap heuristic rounds (dominance that
   ignores the masks, a few labels per node) run first; an *exact* round
   (dominance only between equal masks, pruned by the completion bound
   below) ends the loop: when it finds no negative route the LP value
   :math:`z_{LP}` is a proven lower bound.  Before that, every LP round can
   give the Lagrangian bound (L3) below, from the completion bounds at the
   robots' starts: the best of them is the proven bound of a stop inside
   column generation.
2. **Completion bound** :math:`G_r(a, k)`: a lower bound on the reduced cost
   of at most ``r`` more tasks from node ``a`` starting in time bucket ``k``,
   by dynamic programming over (tasks left, node, time bucket) with
   revisits allowed (no masks) but moves ``b -> b`` and 2-cycles ``a -> b
   -> a`` excluded (L5); each step's idle is bounded with the bucket's end,
   its lateness with its start.  A label with :math:`c + G < \mu_i` can
   still be extended into a negative route; the others are dropped.
3. **Upper bound**: the best of the initial routes and the restricted master
   solved as a MIP over the generated columns (``scipy.optimize.milp``).
4. **Route enumeration** (Baldacci, Christofides and Mingozzi 2008): every
   plan with objective at most ``UB`` uses only routes with
   :math:`\bar c_r \le UB - z_{LP}` (reduced costs are non-negative at the
   LP optimum and sum to at least ``obj - z_LP``).  They are enumerated with
   the same labelling (dominance between equal masks only, the cheapest
   route kept per robot and task set) and the set-partitioning MIP over them
   is solved exactly: its optimum is :math:`z^*`.

Route rules (supervisor constraints that decompose by route)
------------------------------------------------------------
Index-level rules (:class:`RouteRule` subclasses; the constraint objects of
``tasking`` translate themselves into them) change the route set, the route
cost and the master.  With :math:`R_i` the routes robot ``i`` may take:

- (C1) *forbidden visits* (:class:`ForbidRule`), *excluded successors*
  (:class:`ExcludeRule`): a route of ``i`` never holds a forbidden task nor
  the excluded move (pricing drops the extension);
- (C2) *required task* ``j`` on robots ``R'`` (:class:`RequireRule`): routes
  of robots outside ``R'`` never hold ``j``; a route holds ``j`` only within
  its first ``N`` tasks and completing by the deadline; the task row becomes
  :math:`\sum_r a_{rj} \lambda_r = 1`;
- (C3) *one robot* for a set ``J`` (:class:`SameRouteRule`), hard:
  :math:`\sum_r h_{rJ} \lambda_r \le 1` with :math:`h_{rJ} = 1` when route
  ``r`` holds a task of ``J``.  Each robot takes at most one route, so in
  0/1 terms at most one robot touches ``J``: exactly the constraint.  It is
  the projection of the per-robot form :math:`\sum_{r \in R_i} h_{rJ}
  \lambda_r \le g_i`, :math:`\sum_i g_i \le 1` (sum the rows; conversely
  take :math:`g_i` the left side), so the LP is as strong with one row.
  Its dual :math:`\sigma_J \le 0` is charged once, :math:`-\sigma_J`, when a
  label first enters ``J`` (the mask says whether it already did);
- (C4) *one robot*, soft (price ``w`` per task off the robot holding most):
  columns :math:`g_i \ge 0` (the home robot), :math:`s_i \ge 0` (cost ``w``),
  rows :math:`\sum_{r \in R_i} |r \cap J| \lambda_r - |J| g_i - s_i \le 0`
  for every ``i`` and :math:`\sum_i g_i \le 1`.  In 0/1 terms the cheapest
  choice of ``g`` is the robot with most tasks of ``J`` and
  :math:`\sum_i s_i` counts the others: the kind's violation.  The duals
  :math:`\rho_i \le 0` enter pricing as a per-task profit of robot ``i``;
- (C5) *at most one task of* ``J`` *per route* (:class:`OnePerRouteRule`):
  hard, pricing drops the extension into ``J`` of a label that already
  holds one; soft, the route costs ``w`` per task of ``J`` beyond its first
  (the kind's violation is a sum over routes);
- (C6) *route limits* (:class:`RouteLimitRule`) on robot ``i``: travel
  :math:`\sum K \le C` and last completion :math:`\le T`.  Completions grow
  along a route (moves take no negative time), so the time limit is a
  deadline ``T`` on every task of ``i``.  Hard: pricing drops an extension
  past either limit (travel is a label resource).  Soft: the route costs
  :math:`w (\max(0, \text{travel} - C) + \max(0, \text{end} - T))`, charged
  as it grows (both terms only grow along a route).

Non-route columns (``g``, ``s``, and an artificial column of cost ``M`` per
required task that keeps the LP feasible) have bounds :math:`[0, \infty)`,
so at the LP optimum every column's reduced cost is non-negative and the
enumeration argument of step 4 holds unchanged: for any plan,
:math:`\text{obj} \ge z_{LP} + \sum_r \bar c_r \lambda_r`.  The artificial
columns only relax the LP, so :math:`z_{LP}` stays a lower bound; they are
never part of a MIP.  With no feasible plan known, every route is
enumerated (gap :math:`\infty`) and an infeasible MIP over them proves the
rules infeasible.

Lagrangian bound (at any LP round)
----------------------------------
The master in full (over every route, not only the generated ones): rows
(T) :math:`\sum_r a_{rb} \lambda_r + [b \text{ required}]\, e_b \le 1`
(``= 1`` for a required task, :math:`e_b` its artificial column), (R)
:math:`\sum_{r \in R_i} \lambda_r \le 1`, (C3) :math:`\sum_r h_{rJ}
\lambda_r \le 1`, (C4) :math:`\sum_{r \in R_i} |r \cap J| \lambda_r - |J| g_{Ji}
- s_{Ji} \le 0` and :math:`\sum_i g_{Ji} \le 1`, with duals :math:`\pi_b`
(free on an equality row, else :math:`\le 0`), :math:`\mu_i, \sigma_J,
\rho_{Ji}, \tau_J \le 0`.  Let ``y`` be every dual but :math:`\mu`, ``b``
the right-hand sides, and for a route of robot ``i``

.. math::

    \tilde c_r = c_r - \sum_b \pi_b a_{rb} - \sum_J \sigma_J h_{rJ}
                 - \sum_J \rho_{Ji} |r \cap J| = \bar c_r + \mu_i ,
    \qquad (L1)

and :math:`d_f` the reduced cost of a fixed column (:math:`g_{Ji}`:
:math:`|J| \rho_{Ji} - \tau_J`; :math:`s_{Ji}`: :math:`w + \rho_{Ji}`).
Every plan is a 0/1 choice of at most one route per robot with its cheapest
fixed columns (:math:`g_{Ji} \in \{0, 1\}`, :math:`0 \le s_{Ji} \le |J|`,
artificial columns 0: its value is the set-partitioning value, at most its
objective).  It meets every row (T), (C3), (C4), so each row's slack times
its dual is :math:`\le 0` (0 on equality rows), and its value is at least

.. math::

    \sum_r c_r \lambda_r + \sum_f c_f x_f - y^\top (A \lambda + B x - b)
    = y^\top b + \sum_i \sum_{r \in R_i} \tilde c_r \lambda_r + \sum_f d_f x_f .
    \qquad (L2)

With at most one route per robot, :math:`\sum_{r \in R_i} \tilde c_r
\lambda_r \ge \min(0, \min_{r \in R_i} \tilde c_r) \ge L_i`, and with
:math:`U_f` the fixed columns' plan bounds above (1, :math:`|J|`, 0),

.. math::

    LB(y) = \sum_{\text{rows} \ne (R)} y\, b + \sum_i L_i + \sum_f U_f \min(0, d_f)
    \;\le\; z^* .  \qquad (L3)

It holds for *any* ``y`` with the rows' signs (optimal duals or not;
artificial columns never enter, being 0 in a plan).  At the restricted
master's optimum, :math:`y^\top b + \sum_i \mu_i = z_{RMP}` and every
:math:`d_f \ge 0`, so :math:`LB = z_{RMP} + \sum_i (L_i - \mu_i)`, the
Farley (Lagrangian) bound: with exact :math:`L_i` it is :math:`z_{RMP} +
\sum_i \min(-\mu_i, \min_r \bar c_r) \ge z_{RMP} + \sum_i \min(0, \min_r
\bar c_r)`, and :math:`z_{LP}` once no route prices out.  The per-robot bound
is the completion bound at the robot's start (node 0, the bucket of
:math:`t_{now}`, ``p`` tasks),

.. math::

    L_i = G^i_p(0, 0) \le \min(0, \min_{r \in R_i} \tilde c_r) ,  \qquad (L4)

since :math:`G` minimises, with the profits :math:`\text{revenue}_b + \pi_b
+ \sum_J \rho_{Ji} [b \in J]` of the pricing, over a superset of robot
``i``'s routes (the empty one included) a cost that drops only terms
:math:`\ge 0` of :math:`\tilde c_r` (the (C3) charges :math:`-\sigma_J`, the
soft (C5) and (C6) penalties) and bounds idle and lateness from below.
(L5) 2-cycles: per (tasks left, node, bucket) the DP keeps its best value, its
first task and the best value over other first tasks; a move ``a -> b``
continues from ``b`` with the latter when ``b``'s best first task is ``a``.
An elementary route has no 2-cycle, so it stays in the relaxed set.

(L6) An exact labelling (step 1) tightens :math:`L_i` as it goes.  After
layer ``q``, with :math:`F_q` the least ``c`` of the kept labels of layers
before ``q`` (routes ending there) and the kept labels ``l`` of layer ``q``,

.. math::

    L_i^{(q)} = \min\Bigl(F_q,\; \min_l \bigl(c_l + G_{p-q-1}(\text{node}_l,
    \text{bucket}_l)\bigr),\; \mu_i - \epsilon\Bigr)
    \le \min_{r \in R_i} \tilde c_r :

every route either ends in a layer up to ``q`` or passes through a label of
layer ``q``; a dominated label's routes cost no less than its dominator's
(exact dominance), and a label the completion bound pruned (:math:`c + G -
\mu_i > -\epsilon`) has only routes with :math:`\tilde c_r > \mu_i -
\epsilon`.  A labelling stopped by the label limit, the time or after
enough routes keeps the bound of its last full layer; a complete one gives
:math:`\min(\min_r \tilde c_r, \mu_i - \epsilon)`.  The robot's :math:`L_i`
in (L3) is the larger of (L4) and (L6).

The bound is computed after every LP round of the exact rounds (their
completion bounds are needed anyway, and their labellings give (L6)) and,
in the heuristic rounds, while it has taken at most ``_BOUND_SHARE`` of the
time so far and the next one fits before the time limit (always after the
first LP).  With a time limit, once ``_CLOSE_SHARE`` of it is left, one
*closing* exact round runs (a robot whose labelling exceeds the label
limit keeps its partial (L6) and the round goes on to the next), then the
heuristic rounds resume.  The best over the rounds is kept: a stop inside
column generation reports it, and after it the bound is the larger of it
and :math:`z_{LP}`.  No bound above the incumbent's objective is reported
(an assertion; within 1e-6 relative it is rounding, capped at the
objective).

Dominance with rules (equal masks, so every mask-dependent charge and test
of (C3)-(C5) is the same for both labels, and the same length, so (C2)'s
position test too): label 1 dominates label 2 when :math:`t_1 \le t_2`,
:math:`c_1 - \alpha_1 t_1 - w_1 \le c_2 - \alpha_1 t_2 - w_2` with ``w``
the soft limit penalty charged so far, and, when robot ``i`` has a cost
limit, travel :math:`x_1 \le x_2`.  Proof: any extension of label 2 is
feasible for label 1 (it completes every task no later and travels no
more); its cost differs by at most :math:`\alpha_1 (t_2 - t_1)` of idle;
the final penalties satisfy :math:`w(x_1 + d) \le w(x_2 + d)` and the
route end of label 1 is not later, so the totals compare as the keys.

Limits: at most 62 tasks (masks are int64); precedences across robots and
hard groups are not modelled (the caller refuses them); a label layer above
``max_labels`` or the time limit stops the proof and returns the incumbent
with the best bound.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from formulations.model import ProblemArrays
from formulations.schedule import append_step, route_objective

__all__ = [
    "MAX_TASKS",
    "ExcludeRule",
    "ForbidRule",
    "OnePerRouteRule",
    "RequireRule",
    "RouteLimitRule",
    "RouteRule",
    "RoutesResult",
    "SameRouteRule",
    "route_cost",
    "solve_routes",
]

MAX_TASKS = 62
"""Most tasks :func:`solve_routes` accepts (route masks are int64 bitsets)."""

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]
Routes = list[list[int]]
Bounds = tuple[FloatArray, float, float]  # a completion bound G[r, a, k], its buckets' origin and width

_EPS = 1e-7
_LIMIT_TOL = 1e-6  # the tolerance of the constraint checks (a limit met within it holds)
_BUCKETS = 200  # time buckets of the completion bound
_HEURISTIC_KEEP = (8, 64)  # labels per node in the heuristic rounds, in order
_COLUMNS_PER_LAYER = 20  # negative routes taken from one layer of one pricing
_EXACT_STOP = 20  # an exact round that already found this many routes stops early
_PRESOLVE_COLUMNS = 10_000  # HiGHS presolve for MIPs up to this many columns (see _Master.mip)
_FIRST_MIP_S = 10.0  # at most this long for the first MIP over the enumerated routes
_PAIR_CHUNK = 2_000_000  # label pairs compared at once by the three-criteria dominance
_MAX_CUTS = 2_000  # most plans the final MIP cuts off (estimates) before it stops unproven
_BOUND_SHARE = 0.1  # most share of the time the Lagrangian bound may take in the heuristic rounds
_CLOSE_SHARE = 0.25  # the closing exact round (L6) starts when this share of the time limit is left


@dataclass(frozen=True)
class RoutesResult:
    """What :func:`solve_routes` found.

    Attributes
    ----------
    routes : list of list of int
        Task indices per robot of the best plan (by the full objective).
    objective : float
        Its objective (:func:`formulations.schedule.route_objective`,
        including the estimated lateness of unscheduled tasks) plus the soft
        rules' penalties.
    bound : float or None
        Proven lower bound on the optimum: the Lagrangian bound (L3) when
        column generation stopped before proving :math:`z_{LP}` (``None``
        only before the first LP), never above ``objective``.
    proven : bool
        ``objective`` is optimal (within 1e-9 relative).
    lp_bound : float or None
        :math:`z_{LP}`, the LP value once column generation proved it.
    stats : dict
        Counts and seconds per phase (``columns``, ``iterations``,
        ``enumerated``, ``cg_s``, ``enum_s``, ``mip_s``, ``stopped``), the
        best Lagrangian bound ``lagrangian``, ``bound_s``, the seconds its
        completion bounds took in the heuristic rounds, and
        ``closing_round``, the LP round of the closing exact round (L6).
    feasible : bool
        False when the hard route rules cannot all hold (then ``proven``,
        empty routes, ``objective`` and ``bound`` ``inf``).
    """

    routes: Routes
    objective: float
    bound: float | None
    proven: bool
    lp_bound: float | None
    stats: dict[str, float | int | str] = field(default_factory=dict)
    feasible: bool = True


# ----------------------------------------------------------------- route rules


@dataclass(frozen=True)
class RouteRule:
    """Base of the index-level route rules (module docstring, (C1)-(C6)).

    Attributes
    ----------
    label : str
        The supervisor command the rule comes from.
    slack : float or None
        ``None``: hard; otherwise the price per unit of violation.
    """

    label: str
    slack: float | None = field(default=None, kw_only=True)


@dataclass(frozen=True)
class ForbidRule(RouteRule):
    """Robot ``robots[q]`` never does task ``tasks[q]`` (C1, hard)."""

    robots: tuple[int, ...] = ()
    tasks: tuple[int, ...] = ()


@dataclass(frozen=True)
class ExcludeRule(RouteRule):
    """Robot ``robots[q]`` never does ``b[q]`` right after ``a[q]`` (C1, hard)."""

    robots: tuple[int, ...] = ()
    a: tuple[int, ...] = ()
    b: tuple[int, ...] = ()


@dataclass(frozen=True)
class RequireRule(RouteRule):
    """Task ``task`` is done by one of ``robots``, within its first slots and by a deadline (C2, hard)."""

    task: int = 0
    robots: tuple[int, ...] = ()
    within_first: int | None = None
    deadline: float | None = None


@dataclass(frozen=True)
class SameRouteRule(RouteRule):
    """The scheduled tasks of ``tasks`` are on one route (C3 hard, C4 soft: per task off the home robot)."""

    tasks: tuple[int, ...] = ()


@dataclass(frozen=True)
class OnePerRouteRule(RouteRule):
    """A route holds at most one task of ``tasks`` (C5; soft: per task beyond the first)."""

    tasks: tuple[int, ...] = ()


@dataclass(frozen=True)
class RouteLimitRule(RouteRule):
    """Each robot of ``robots`` travels at most ``max_cost`` and ends by ``max_time`` (C6).

    Soft: per unit of travel over ``max_cost`` and per time unit of the
    route's last completion over ``max_time``.
    """

    robots: tuple[int, ...] = ()
    max_cost: float | None = None
    max_time: float | None = None


def _bitmask(tasks: Sequence[int]) -> int:
    out = 0
    for j in tasks:
        out |= 1 << int(j)
    return out


class _Rules:
    """The rules compiled into arrays for one problem."""

    def __init__(self, data: ProblemArrays, rules: Sequence[RouteRule]) -> None:
        n, m, p = data.n, data.m, data.horizon
        self.n, self.m = n, m
        self.allowed = np.ones((n, m), dtype=bool)
        self.arc_ok = np.ones((n, m + 1, m), dtype=bool)
        self.mandatory = np.zeros(m, dtype=bool)
        self.first = np.full(m, p, dtype=np.int64)  # a task's latest position (1-based count)
        self.due = np.full((n, m), np.inf)  # hard latest completion per robot and task
        self.cap = np.full(n, np.inf)  # hard travel limit per robot
        self.soft_cap: list[tuple[BoolArray, float, float]] = []  # (robots, C, price)
        self.soft_end: list[tuple[BoolArray, float, float]] = []  # (robots, T, price)
        self.one_hard: list[int] = []  # masks of (C5) hard
        self.one_soft: list[tuple[int, float]] = []
        self.same_hard: list[int] = []  # masks of (C3)
        self.same_soft: list[tuple[int, int, float]] = []  # (mask, |J|, price) of (C4)
        for rule in rules:
            self._add(rule, n, m)
        self.any_soft = bool(self.soft_cap or self.soft_end or self.one_soft)

    def _check(self, rule: RouteRule, robots: Sequence[int], tasks: Sequence[int]) -> None:
        for r in robots:
            if not 0 <= int(r) < self.n:
                raise ValueError(f"{rule.label}: robot index {r} out of range 0..{self.n - 1}")
        for j in tasks:
            if not 0 <= int(j) < self.m:
                raise ValueError(f"{rule.label}: task index {j} out of range 0..{self.m - 1}")

    def _add(self, rule: RouteRule, n: int, m: int) -> None:
        soft = rule.slack
        if isinstance(rule, ForbidRule | ExcludeRule | RequireRule) and soft is not None:
            raise ValueError(f"{rule.label}: {type(rule).__name__} has a hard form only")
        if isinstance(rule, ForbidRule):
            self._check(rule, rule.robots, rule.tasks)
            self.allowed[list(rule.robots), list(rule.tasks)] = False
        elif isinstance(rule, ExcludeRule):
            self._check(rule, rule.robots, (*rule.a, *rule.b))
            self.arc_ok[list(rule.robots), np.asarray(rule.a, dtype=np.int64) + 1, list(rule.b)] = False
        elif isinstance(rule, RequireRule):
            self._check(rule, rule.robots, (rule.task,))
            j = rule.task
            off = np.ones(n, dtype=bool)
            off[list(rule.robots)] = False
            self.allowed[off, j] = False
            self.mandatory[j] = True
            if rule.within_first is not None:
                self.first[j] = min(int(self.first[j]), max(1, int(rule.within_first)))
            if rule.deadline is not None:
                self.due[:, j] = np.minimum(self.due[:, j], float(rule.deadline))
        elif isinstance(rule, SameRouteRule | OnePerRouteRule):
            self._check(rule, (), rule.tasks)
            mask = _bitmask(rule.tasks)
            if isinstance(rule, SameRouteRule):
                if soft is None:
                    self.same_hard.append(mask)
                else:
                    self.same_soft.append((mask, len(set(rule.tasks)), float(soft)))
            elif soft is None:
                self.one_hard.append(mask)
            else:
                self.one_soft.append((mask, float(soft)))
        elif isinstance(rule, RouteLimitRule):
            self._check(rule, rule.robots, ())
            who = np.zeros(n, dtype=bool)
            who[list(rule.robots)] = True
            if soft is None:
                if rule.max_cost is not None:
                    self.cap[who] = np.minimum(self.cap[who], float(rule.max_cost))
                if rule.max_time is not None:
                    self.due[who] = np.minimum(self.due[who], float(rule.max_time))
            else:
                if rule.max_cost is not None:
                    self.soft_cap.append((who, float(rule.max_cost), float(soft)))
                if rule.max_time is not None:
                    self.soft_end.append((who, float(rule.max_time), float(soft)))
        else:
            raise ValueError(f"{rule.label}: unknown route rule {type(rule).__name__}")

    def tracks_travel(self, i: int) -> bool:
        """Robot ``i``'s labels need their travel (a cost limit applies to it)."""
        return bool(np.isfinite(self.cap[i]) or any(w[i] for w, _, _ in self.soft_cap))

    def limit_penalty(self, i: int, travel: FloatArray, end: FloatArray) -> FloatArray:
        """Soft route-limit penalty of routes of robot ``i`` with this travel and last completion."""
        out = np.zeros(np.shape(travel))
        for who, cap, w in self.soft_cap:
            if who[i]:
                out = out + w * np.maximum(0.0, travel - cap)
        for who, t_end, w in self.soft_end:
            if who[i]:
                out = out + w * np.maximum(0.0, end - t_end)
        return out

    def master_penalty(self, routes: Sequence[Sequence[int]]) -> float:
        """Soft (C4) penalties of a plan: tasks of each set off the robot holding most of them."""
        total = 0.0
        for mask, _size, w in self.same_soft:
            counts = [sum(1 for j in r if (mask >> j) & 1) for r in routes]
            total += w * (sum(counts) - max(counts, default=0))
        return total

    def plan_ok(self, routes: Sequence[Sequence[int]]) -> bool:
        """The plan-level hard rules hold: required tasks scheduled, (C3) sets on one route."""
        on = np.zeros(self.m, dtype=bool)
        for r in routes:
            on[list(r)] = True
        if (self.mandatory & ~on).any():
            return False
        return all(sum(1 for r in routes if any((mask >> j) & 1 for j in r)) <= 1 for mask in self.same_hard)


def route_cost(
    data: ProblemArrays, robot: int, route: Sequence[int], rules: Sequence[RouteRule] | _Rules = ()
) -> float:
    """Cost :math:`c_r` of one route (module docstring); ``inf`` if it is infeasible.

    Parameters
    ----------
    data : ProblemArrays
        The problem.
    robot : int
        Robot index.
    route : sequence of int
        Task indices in execution order.
    rules : sequence of RouteRule, optional
        Route rules (C1)-(C6): a route breaking a hard one is infeasible, a
        soft one adds its per-route penalty.

    Returns
    -------
    float
        Travel + idle and lateness penalties - revenue of the route alone,
        plus the soft rules' per-route penalties.
    """
    rs = rules if isinstance(rules, _Rules) else _Rules(data, rules)
    t, prev, total, travel = float(data.t_now), 0, 0.0, 0.0
    seen = 0
    for q, b in enumerate(route):
        if not (math.isfinite(data.K[robot, prev, b]) and math.isfinite(data.E[robot, prev, b])):
            return math.inf
        if not (rs.allowed[robot, b] and rs.arc_ok[robot, prev, b]) or q >= rs.first[b]:
            return math.inf
        bit = 1 << int(b)
        if any(mask & bit and mask & seen for mask in rs.one_hard):
            return math.inf
        total += sum(w for mask, w in rs.one_soft if mask & bit and mask & seen)
        arrival = t + float(data.E[robot, prev, b])
        done = max(arrival, float(data.t_min[b]))
        late = max(0.0, done - float(data.t_max[b]))
        if late > 1e-9 and data.hard_deadline[b]:
            return math.inf
        if done > rs.due[robot, b] + _LIMIT_TOL:
            return math.inf
        travel += float(data.K[robot, prev, b])
        total += float(data.K[robot, prev, b]) + data.alpha_idle * (done - arrival) - float(data.revenue[b])
        if late > 0.0:
            total += data.alpha_late * late
        t, prev, seen = done, b + 1, seen | bit
    if travel > rs.cap[robot] + _LIMIT_TOL:
        return math.inf
    if route and (rs.soft_cap or rs.soft_end):
        total += float(rs.limit_penalty(robot, np.array(travel), np.array(t)))
    return total


class _BudgetError(Exception):
    """Time limit or label limit reached inside a pricing round."""


def _bits(mask: IntArray, m: int) -> BoolArray:
    return ((mask[:, None] >> np.arange(m, dtype=np.int64)[None, :]) & 1).astype(bool)


def _pareto_equal_masks(node: IntArray, t: FloatArray, g: FloatArray, mask: IntArray) -> BoolArray:
    """Keep flags: per (node, mask), the labels no other beats in both ``t`` and ``g``."""
    keep = np.zeros(len(node), dtype=bool)
    if len(node) == 0:
        return keep
    order = np.lexsort((g, t, mask, node))
    ns, ms = node[order], mask[order]
    first = np.r_[True, (ns[1:] != ns[:-1]) | (ms[1:] != ms[:-1])]
    # a running minimum of g that restarts per group, exact: on integer ranks of
    # g, each group shifted below the previous one (ties count as dominated)
    rank = np.unique(g[order], return_inverse=True)[1].astype(np.int64).ravel()
    shifted = rank - np.cumsum(first) * (len(rank) + 1)
    running = np.minimum.accumulate(shifted)
    kept = first.copy()
    kept[1:] |= shifted[1:] < running[:-1]
    keep[order[kept]] = True
    return keep


def _pareto_any_mask(node: IntArray, t: FloatArray, g: FloatArray, c: FloatArray, per_node: int) -> BoolArray:
    """Heuristic keep flags: per node a ``(t, g)`` Pareto front ignoring masks, the ``per_node`` cheapest."""
    keep = np.zeros(len(node), dtype=bool)
    if len(node) == 0:
        return keep
    front = _pareto_equal_masks(node, t, g, np.zeros(len(node), dtype=np.int64))
    idx = np.flatnonzero(front)
    idx = idx[np.lexsort((c[idx], node[idx]))]
    nn = node[idx]
    starts = np.r_[True, nn[1:] != nn[:-1]]
    rank = np.arange(len(idx)) - np.maximum.accumulate(np.where(starts, np.arange(len(idx)), 0))
    keep[idx[rank < per_node]] = True
    return keep


def _pareto_three(node: IntArray, mask: IntArray, t: FloatArray, g: FloatArray, x: FloatArray) -> BoolArray:
    """Keep flags: per (node, mask), the labels no other beats in ``t``, ``g`` and ``x`` (ties dominated)."""
    N = len(node)
    keep = np.ones(N, dtype=bool)
    if N == 0:
        return keep
    order = np.lexsort((x, g, t, mask, node))
    ns, ms = node[order], mask[order]
    ts, gs, xs = t[order], g[order], x[order]
    first = np.r_[True, (ns[1:] != ns[:-1]) | (ms[1:] != ms[:-1])]
    start = np.maximum.accumulate(np.where(first, np.arange(N), 0))
    before = np.arange(N) - start  # earlier labels of the same group: not later in t
    dominated = np.zeros(N, dtype=bool)
    ends = np.cumsum(before)
    lo = 0
    while lo < N:  # chunks of labels whose pairs fit in _PAIR_CHUNK
        base = ends[lo - 1] if lo else 0
        hi = int(np.searchsorted(ends, base + _PAIR_CHUNK, side="right"))
        hi = max(hi, lo + 1)
        cnt = before[lo:hi]
        k = np.repeat(np.arange(lo, hi), cnt)
        if k.size:
            offs = np.arange(k.size) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            e = start[k] + offs
            hit = (gs[e] <= gs[k]) & (xs[e] <= xs[k]) & (ts[e] <= ts[k])
            dominated[k[hit]] = True
        lo = hi
    keep[order[dominated]] = False
    return keep


class _Robot:
    """Per-robot arrays of the labelling."""

    def __init__(self, data: ProblemArrays, i: int, rules: _Rules) -> None:
        m = data.m
        self.data, self.index, self.m, self.p = data, i, m, data.horizon
        self.rules = rules
        Ki, Ei = np.asarray(data.K[i]), np.asarray(data.E[i])  # robot i's rows of the shared form
        possible = np.isfinite(Ki) & np.isfinite(Ei) & rules.arc_ok[i] & rules.allowed[i][None, :]
        possible[np.arange(1, m + 1), np.arange(m)] = False  # b -> b is never a move
        self.possible = possible
        self.K = np.where(possible, Ki, np.inf)
        self.E = np.where(possible, Ei, np.inf)
        finite_max = np.isfinite(data.t_max)
        self.hard = data.hard_deadline & finite_max
        self.tmax = np.where(finite_max, data.t_max, np.inf)
        self.due = rules.due[i] + _LIMIT_TOL
        self.cap = float(rules.cap[i]) + _LIMIT_TOL
        self.travel = rules.tracks_travel(i)
        self.soft_limits = any(w[i] for w, _, _ in rules.soft_cap) or any(w[i] for w, _, _ in rules.soft_end)
        self.least = -math.inf  # the last exact labelling's lower bound (L6); -inf when it has none

    def extend(
        self,
        labels: tuple[IntArray, FloatArray, FloatArray, FloatArray, IntArray, FloatArray, FloatArray],
        prof: FloatArray,
        q: int,
        touch: Sequence[tuple[int, float]],
    ) -> tuple[IntArray, IntArray, FloatArray, FloatArray, FloatArray, IntArray, FloatArray, FloatArray]:
        """Every feasible one-task extension at position ``q``.

        ``labels`` is (node, t, reduced, true cost, mask, travel, soft limit
        penalty); returns (parent, task, done, reduced, true cost, mask,
        travel, penalty).  ``touch``: (mask, charge) of the (C3) rows, charged
        when a label first enters the set.
        """
        d, rs = self.data, self.rules
        node, t, c, tc, mask, x, pen = labels
        li, b = np.nonzero(self.possible[node] & ~_bits(mask, self.m))
        pos_ok = rs.first[b] > q
        li, b = li[pos_ok], b[pos_ok]
        arrival = t[li] + self.E[node[li], b]
        done, idle, late = append_step(d, arrival, b)
        move = self.K[node[li], b]
        nx = x[li] + move
        ok = ~(self.hard[b] & (late > 1e-9)) & (done <= self.due[b]) & (nx <= self.cap)
        bit = np.int64(1) << b.astype(np.int64)
        old = mask[li]
        for one in rs.one_hard:
            ok &= ~(((bit & one) != 0) & ((old & one) != 0))
        li, b, done, idle, late, move, nx, bit, old = (
            li[ok],
            b[ok],
            done[ok],
            idle[ok],
            late[ok],
            move[ok],
            nx[ok],
            bit[ok],
            old[ok],
        )
        step = move + d.alpha_idle * idle + d.alpha_late * late
        for one, w in rs.one_soft:
            step = step + w * (((bit & one) != 0) & ((old & one) != 0))
        npen = pen[li]
        if self.soft_limits:
            npen = rs.limit_penalty(self.index, nx, done)
            step = step + npen - pen[li]
        red = c[li] + step - prof[b]
        for same, charge in touch:
            if charge:
                red = red + charge * (((bit & same) != 0) & ((old & same) == 0))
        return li, b, done, red, tc[li] + step - d.revenue[b], old | bit, nx, npen

    def completion_bound(self, prof: FloatArray) -> tuple[FloatArray, float, float]:
        """``G[r, a, k]`` of the module docstring, with the buckets' origin and width."""
        # Validity with route rules: G is the minimum of a relaxation.  It keeps the rules' forbidden
        # visits and moves (in self.possible) and the pricing's per-task profits (prof, duals of the
        # task rows and of the (C4) rows included), and drops the rest: masks, positions (C2), the
        # deadlines of (C2) and (C6), travel limits, the one-per-route test (C5).  Dropping constraints
        # only enlarges the set of extensions minimised over; the dropped charges (the (C3) entry charge
        # -sigma >= 0, the soft (C5) and (C6) penalties, whose increments along a route are >= 0) only
        # raise a real extension's reduced cost.  So for every real extension of a label, its reduced
        # cost is >= the relaxed path's, which is >= G: c + G is a lower bound, and pruning a label with
        # c + G - mu above the threshold loses no route below it.
        d, m, p = self.data, self.m, self.p
        fin_e = self.E[np.isfinite(self.E)]
        span = p * (float(fin_e.max()) if fin_e.size else 1.0) + float(
            np.max(d.t_min, initial=d.t_now) - d.t_now
        )
        width = max(span / _BUCKETS, 1e-6)
        nb = _BUCKETS + 1
        lo = d.t_now + width * np.arange(nb)
        hi = lo + width
        hi[-1] = np.inf
        if m == 0:  # no task: only the empty route
            return np.zeros((p + 1, 1, nb)), float(d.t_now), width
        arr_lo = lo[None, :, None] + self.E[:, None, :]  # (m + 1, nb, m)
        arr_hi = hi[None, :, None] + self.E[:, None, :]
        with np.errstate(invalid="ignore"):
            idle = np.where(np.isfinite(arr_hi), np.maximum(0.0, d.t_min[None, None, :] - arr_hi), 0.0)
            done_lo = np.maximum(arr_lo, d.t_min[None, None, :])
            late = np.where(
                np.isfinite(self.tmax)[None, None, :] & np.isfinite(done_lo),
                np.maximum(0.0, done_lo - np.where(np.isfinite(self.tmax), self.tmax, 0.0)[None, None, :]),
                0.0,
            )
        step = self.K[:, None, :] + d.alpha_idle * idle + d.alpha_late * late - prof[None, None, :]
        step = np.where(self.hard[None, None, :] & (late > 1e-9), np.inf, step)
        with np.errstate(invalid="ignore"):
            k0 = np.where(np.isfinite(done_lo), np.floor((done_lo - d.t_now) / width), nb - 1)
        k0 = np.clip(k0, 0, nb - 1).astype(np.int64)
        k1 = np.minimum(k0 + 1, nb - 1)
        heads = np.broadcast_to(np.arange(1, m + 1)[None, None, :], k0.shape)
        # (L5) no 2-cycles: per state the best value G, its first task (-1: stop there) and the best
        # value G2 over paths whose first task is another; a move a -> b continues from b with G when
        # b's best first task is not a, else with G2
        me = (np.arange(m + 1, dtype=np.int64) - 1)[:, None, None]  # the task at node a (-1: the start)
        G = np.zeros((p + 1, m + 1, nb))
        G2 = np.zeros((m + 1, nb))
        first = np.full((m + 1, nb), -1, dtype=np.int64)
        for r in range(1, p + 1):
            prev = G[r - 1]
            nxt = np.minimum(
                np.where(first[heads, k0] == me, G2[heads, k0], prev[heads, k0]),
                np.where(first[heads, k1] == me, G2[heads, k1], prev[heads, k1]),
            )
            cand = step + nxt  # (node a, bucket, next task b)
            b1 = np.argmin(cand, axis=2)[..., None]
            c1 = np.take_along_axis(cand, b1, axis=2)[..., 0]
            np.put_along_axis(cand, b1, np.inf, axis=2)
            c2 = np.min(cand, axis=2)
            stop = ~(c1 < 0.0)  # stopping (0) is the best: every first task is allowed after it
            G[r] = np.minimum(0.0, c1)
            first = np.where(stop, -1, b1[..., 0])
            G2 = np.where(stop, G[r], np.minimum(0.0, c2))
        return G, float(d.t_now), width

    def label(
        self,
        prof: FloatArray,
        mu: float,
        *,
        mode: str,
        per_node: int = 8,
        gap: float = 0.0,
        bound: tuple[FloatArray, float, float] | None = None,
        touch: Sequence[tuple[int, float]] = (),
        max_labels: int,
        deadline: float,
        clock: Callable[[], float],
        per_set: bool = True,
    ) -> tuple[Routes, FloatArray]:
        """Run one labelling; returns routes and their true costs.

        ``mode``: ``"heuristic"`` (negative routes, mask-blind dominance),
        ``"exact"`` (negative routes, complete unless it stops early after
        finding enough) or ``"enumerate"`` (every route with reduced cost
        ``<= gap``: with ``per_set``, only the cheapest per task set; without,
        every undominated order, for objectives that also depend on where and
        when a route ends).
        """
        node = np.zeros(1, dtype=np.int64)
        t = np.full(1, float(self.data.t_now))
        c = np.zeros(1)
        tc = np.zeros(1)
        mask = np.zeros(1, dtype=np.int64)
        x = np.zeros(1)
        pen = np.zeros(1)
        layers: list[tuple[IntArray, IntArray]] = []
        costs_by_layer: list[FloatArray] = []
        masks_by_layer: list[IntArray] = []
        found: list[tuple[int, IntArray]] = []
        n_found = 0
        limit = gap if mode == "enumerate" else -_EPS
        # (L6) an exact labelling's running lower bound on every route's reduced cost without mu
        progressive = mode == "exact" and bound is not None
        self.least = -math.inf
        if progressive and bound is not None:
            self.least = min(float(bound[0][self.p, 0, 0]), mu - _EPS)
        floor = math.inf  # the least reduced cost of the routes ending in the layers so far
        rest = np.zeros(0)
        for q in range(self.p):
            if clock() > deadline:
                raise _BudgetError("time limit")
            li, b, done, nc, ntc, nmask, nx, npen = self.extend(
                (node, t, c, tc, mask, x, pen), prof, q, touch
            )
            if bound is not None:
                G, origin, width = bound
                k = np.clip(np.floor((done - origin) / width), 0, G.shape[2] - 1).astype(np.int64)
                rest = G[self.p - q - 1, b + 1, k]
                alive = nc + rest - mu <= limit + (_EPS if mode == "enumerate" else 0.0)
                rest = rest[alive]
                li, b, done, nc, ntc, nmask, nx, npen = (
                    li[alive],
                    b[alive],
                    done[alive],
                    nc[alive],
                    ntc[alive],
                    nmask[alive],
                    nx[alive],
                    npen[alive],
                )
            if len(li) > max_labels:
                raise _BudgetError(f"{len(li)} labels in one layer")
            if clock() > deadline:
                raise _BudgetError("time limit")
            nnode = b + 1
            g = nc - self.data.alpha_idle * done - npen
            if mode == "heuristic":
                keep = _pareto_any_mask(nnode, done, g, nc, per_node)
            elif self.travel:
                keep = _pareto_three(nnode, nmask, done, g, nx)
            else:
                keep = _pareto_equal_masks(nnode, done, g, nmask)
            node, t, c, tc, mask, parent = nnode[keep], done[keep], nc[keep], ntc[keep], nmask[keep], li[keep]
            x, pen = nx[keep], npen[keep]
            if progressive:
                front = float(np.min(c + rest[keep], initial=math.inf))  # every route through this layer
                self.least = min(floor, front, mu - _EPS)
                floor = min(floor, float(np.min(c, initial=math.inf)))
            layers.append((node, parent))
            costs_by_layer.append(tc)
            masks_by_layer.append(mask)
            if mode == "enumerate":
                sel = np.flatnonzero(c - mu <= gap + _EPS)
            else:
                neg = np.flatnonzero(c - mu < -_EPS)
                sel = neg[np.argsort(c[neg], kind="stable")][:_COLUMNS_PER_LAYER]
            found.append((q, sel))
            n_found += len(sel)
            if len(node) == 0 or (mode == "exact" and n_found >= _EXACT_STOP):
                break
        # the true cost and mask of each found label, then back to task sequences
        picks = [(q, j) for q, sel in found for j in sel.tolist()]
        if mode == "enumerate" and picks and per_set:  # the cheapest route per task set (the master's view)
            q_of = np.concatenate([np.full(len(sel), q) for q, sel in found])
            j_of = np.concatenate([sel for _, sel in found])
            cost = np.concatenate(
                [tc_layer[sel] for (_, sel), tc_layer in zip(found, costs_by_layer, strict=True)]
            )
            msk = np.concatenate(
                [m_layer[sel] for (_, sel), m_layer in zip(found, masks_by_layer, strict=True)]
            )
            order = np.lexsort((cost, msk))
            first = np.r_[True, msk[order][1:] != msk[order][:-1]]
            chosen = order[first]
            picks = list(zip(q_of[chosen].tolist(), j_of[chosen].tolist(), strict=True))
        routes: Routes = []
        for q, j in picks:
            seq, qq, jj = [], q, j
            while qq >= 0:
                nd, par = layers[qq]
                seq.append(int(nd[jj]) - 1)
                jj, qq = int(par[jj]), qq - 1
            routes.append(seq[::-1])
        # the cost recomputed per route (not the label's running sum) keeps one float association
        return routes, np.array(
            [route_cost(self.data, self.index, r, self.rules) for r in routes], dtype=np.float64
        )


class _Estimates:
    r"""The estimated lateness of unscheduled tasks as exact rows of the final MIP.

    For a task ``u`` with a finite ``t_max`` that some robot can reach from every state (the
    *covered* tasks), the plan pays :math:`y_u = \min_k f_{ku}` when no route holds ``u``, with
    :math:`f_{ku}` the lateness charge of appending ``u`` to robot ``k``'s route (``t_max`` against
    the route's end plus the move; a robot whose move is impossible is never the soonest).  With
    binaries :math:`w_{uk}` (robot ``k`` is the soonest), :math:`f_{ku} = f_{k u}(\emptyset) +
    \sum_{r \text{ of } k} (f_{ku}(r) - f_{ku}(\emptyset)) \lambda_r`:

    .. math::

        \sum_k w_{uk} + \sum_r a_{ru} \lambda_r = 1, \qquad
        y_u \ge f_{ku} - M (1 - w_{uk}), \qquad y_u \ge 0,

    and the MIP minimises :math:`\sum_r c_r \lambda_r + \sum_u y_u`, so :math:`y_u` is the
    smallest :math:`f_{ku}` (``M`` above every charge; 0 for a scheduled task).  Tasks some state
    leaves with no possible move into them (charged nothing then) are not covered: the caller cuts
    plans whose objective the MIP value underestimates (:func:`_cut_estimates`).
    """

    def __init__(self, data: ProblemArrays) -> None:
        n, m = data.n, data.m
        self.data = data
        itself = np.vstack([np.zeros((1, m), dtype=bool), np.eye(m, dtype=bool)])  # row u + 1 is u's own
        covered = np.zeros(m, dtype=bool)
        for k in range(n):
            ok = np.isfinite(np.asarray(data.K[k])) & np.isfinite(np.asarray(data.E[k]))
            covered |= (ok | itself).all(axis=0)
        self.tasks = np.flatnonzero(covered & np.isfinite(data.t_max)).astype(np.int64)
        self._charges: dict[tuple[int, tuple[int, ...]], FloatArray] = {}

    def charge(self, k: int, route: Sequence[int]) -> FloatArray:
        """:math:`f_{ku}` of each covered task after ``route`` (``nan``: the move is impossible)."""
        key = (k, tuple(route))
        got = self._charges.get(key)
        if got is None:
            d = self.data
            row, t = 0, float(d.t_now)
            for j in route:
                arrival = t + float(d.E[k, row, j])
                t = max(arrival, float(d.t_min[j]))
                row = j + 1
            U = self.tasks
            e = np.asarray(d.E[k, row], dtype=np.float64)[U]
            ok = np.isfinite(e) & np.isfinite(np.asarray(d.K[k, row], dtype=np.float64)[U])
            with np.errstate(invalid="ignore"):
                got = np.where(ok, d.alpha_late * np.maximum(t + e - d.t_max[U], 0.0), np.nan)
            self._charges[key] = got
        return got

    def empty_charge(self) -> float:
        """The estimates' sum for the empty plan (covered tasks)."""
        f = np.array([self.charge(k, ()) for k in range(self.data.n)])
        return float(np.nanmin(np.where(np.isnan(f), np.inf, f), axis=0).sum()) if f.size else 0.0

    def rows(
        self, master: _Master, cols: Sequence[int], width: int
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """The rows of the estimates and the new columns ``w`` and ``y``.

        Returns the rows over the ``width`` model columns and the new ones, their lower and upper
        sides, and the new columns' costs, integrality and upper bounds.
        """
        n, U = self.data.n, self.tasks
        J = U.size
        empty = np.array([self.charge(k, ()) for k in range(n)])  # (n, J)
        F = np.array([self.charge(master.robot[c], master.routes[c]) for c in cols]).reshape(len(cols), J)
        robot = np.array([master.robot[c] for c in cols], dtype=np.int64)
        holds = np.zeros((len(cols), J), dtype=bool)
        pos = {int(u): q for q, u in enumerate(U.tolist())}
        for r, c in enumerate(cols):
            for j in master.routes[c]:
                if j in pos:
                    holds[r, pos[j]] = True
        finite = np.concatenate([F[np.isfinite(F)], empty[np.isfinite(empty)]])
        M = float(finite.max(initial=0.0)) + 1.0
        F, empty = np.where(np.isnan(F), M, F), np.where(np.isnan(empty), M, empty)
        F = np.where(holds, empty[robot], F)  # a route holding u: u is scheduled, the row is slack
        nw = J * n
        B = np.zeros((J * n + J, width + nw + J))
        lo = np.empty(J * n + J)
        hi = np.empty(J * n + J)
        for q in range(J):
            for k in range(n):
                r = q * n + k
                mine = robot == k
                B[r, : len(cols)][mine] = -(F[mine, q] - empty[k, q])
                B[r, width + r] = -M
                B[r, width + nw + q] = 1.0
                lo[r], hi[r] = empty[k, q] - M, np.inf
            a = nw + q
            B[a, : len(cols)] = holds[:, q]
            B[a, width + q * n : width + (q + 1) * n] = 1.0
            lo[a] = hi[a] = 1.0
        cost = np.concatenate([np.zeros(nw), np.ones(J)])
        integer = np.concatenate([np.ones(nw), np.zeros(J)])
        upper = np.concatenate([np.ones(nw), np.full(J, np.inf)])
        return B, lo, hi, cost, integer, upper


class _Master:
    """The restricted master: route columns, the rules' rows and columns, their LP and MIP (HiGHS via scipy).

    Rows: ``m`` task rows (``= 1`` for required tasks), ``n`` robot rows,
    one (C3) row per hard same-route set, ``n + 1`` (C4) rows per soft one.
    Fixed columns after the routes' (never in ``self.routes``): ``g`` and
    ``s`` of each soft set, and the artificial columns of required tasks
    (LP only).
    """

    def __init__(self, data: ProblemArrays, rules: _Rules, artificial_cost: float) -> None:
        n, m = data.n, data.m
        self.n, self.m, self.rules = n, m, rules
        self.robot: list[int] = []
        self.routes: Routes = []
        self.cost: list[float] = []
        self._index: dict[tuple[int, tuple[int, ...]], int] = {}
        self._rows: list[IntArray] = []
        self._vals: list[FloatArray] = []
        self.same_row0 = m + n
        self.soft_row0 = self.same_row0 + len(rules.same_hard)
        self.num_rows = self.soft_row0 + (n + 1) * len(rules.same_soft)
        self.eq = np.zeros(self.num_rows, dtype=bool)
        self.eq[:m] = rules.mandatory
        # fixed columns: (rows, values, cost, integer, artificial)
        fixed: list[tuple[IntArray, FloatArray, float, bool, bool]] = []
        # the most each fixed column takes in a plan's cheapest completion (C4: g_i <= 1, s_i <= |J|;
        # artificial columns 0): the Lagrangian bound (L3) charges min(0, reduced cost) times it
        plan_upper: list[float] = []
        for k, (_mask, size, w) in enumerate(rules.same_soft):
            r0 = self.soft_row0 + (n + 1) * k
            for i in range(n):  # g_i: -|J| in robot i's row, 1 in the sum row
                fixed.append((np.array([r0 + i, r0 + n]), np.array([-float(size), 1.0]), 0.0, True, False))
                plan_upper.append(1.0)
            for i in range(n):  # s_i
                fixed.append((np.array([r0 + i]), np.array([-1.0]), w, False, False))
                plan_upper.append(float(size))
        for j in np.flatnonzero(rules.mandatory).tolist():
            fixed.append((np.array([j]), np.array([1.0]), artificial_cost, False, True))
            plan_upper.append(0.0)
        self.fixed = fixed
        self.plan_upper = plan_upper

    def coefficients(self, robot: int, route: Sequence[int]) -> tuple[IntArray, FloatArray]:
        """Rows and values of a route column."""
        rows = [*route, self.m + robot]
        vals = [1.0] * (len(route) + 1)
        mask = _bitmask(route)
        for k, same in enumerate(self.rules.same_hard):
            if mask & same:
                rows.append(self.same_row0 + k)
                vals.append(1.0)
        for k, (same, _size, _w) in enumerate(self.rules.same_soft):
            cnt = bin(mask & same).count("1")
            if cnt:
                rows.append(self.soft_row0 + (self.n + 1) * k + robot)
                vals.append(float(cnt))
        return np.asarray(rows, dtype=np.int64), np.asarray(vals, dtype=np.float64)

    def add(self, robot: int, route: Sequence[int], cost: float) -> bool:
        """Add a column; False when it is empty, infeasible or already there."""
        key = (robot, tuple(route))
        if not route or key in self._index or not math.isfinite(cost):
            return False
        self._index[key] = len(self.cost)
        self.robot.append(robot)
        self.routes.append(list(route))
        self.cost.append(cost)
        rows, vals = self.coefficients(robot, route)
        self._rows.append(rows)
        self._vals.append(vals)
        return True

    def column(self, robot: int, route: Sequence[int], cost: float) -> int | None:
        """Index of the column (added if new), or None for an empty or infeasible route."""
        self.add(robot, route, cost)
        return self._index.get((robot, tuple(route)))

    def _system(self, cols: Sequence[int], artificial: bool) -> tuple[object, FloatArray, FloatArray]:
        """(matrix, costs, integrality) over route columns ``cols`` and the fixed columns."""
        from scipy.sparse import csc_matrix

        fixed = [f for f in self.fixed if artificial or not f[4]]
        rows = [self._rows[k] for k in cols] + [f[0] for f in fixed]
        vals = [self._vals[k] for k in cols] + [f[1] for f in fixed]
        lens = np.array([len(r) for r in rows], dtype=np.int64)
        idx = np.repeat(np.arange(len(rows)), lens)
        A = csc_matrix(
            (np.concatenate(vals) if vals else np.zeros(0), (np.concatenate(rows) if rows else idx, idx)),
            shape=(self.num_rows, len(rows)),
        )
        cost = np.asarray([self.cost[k] for k in cols] + [f[2] for f in fixed], dtype=np.float64)
        integer = np.asarray([1.0] * len(cols) + [1.0 if f[3] else 0.0 for f in fixed])
        return A, cost, integer

    def lp(self) -> tuple[float, FloatArray]:
        """LP value and the row duals (``<= 0`` on inequality rows)."""
        from scipy.optimize import linprog

        cols = list(range(len(self.cost)))
        A, cost, _ = self._system(cols, artificial=True)
        if A.shape[1] == 0:  # type: ignore[attr-defined]
            return 0.0, np.zeros(self.num_rows)
        A = A.tocsr()  # type: ignore[attr-defined]
        le, eq = np.flatnonzero(~self.eq), np.flatnonzero(self.eq)
        res = linprog(
            cost,
            A_ub=A[le] if le.size else None,
            b_ub=self._rhs()[le] if le.size else None,
            A_eq=A[eq] if eq.size else None,
            b_eq=self._rhs()[eq] if eq.size else None,
            bounds=(0, None),
            method="highs",
        )
        if res.status != 0:
            raise RuntimeError(f"restricted master LP failed: {res.message}")
        duals = np.zeros(self.num_rows)
        if le.size:
            duals[le] = np.minimum(0.0, np.asarray(res.ineqlin.marginals, dtype=np.float64))
        if eq.size:
            duals[eq] = np.asarray(res.eqlin.marginals, dtype=np.float64)
        return float(res.fun), duals

    def lagrangian_bound(self, duals: FloatArray, least: Sequence[float]) -> float:
        r"""The Lagrangian bound (L3) of the module docstring for these row duals.

        ``duals`` need not be optimal: any values with the signs of the rows (``<= 0`` on inequality
        rows, free on equality rows) give a valid bound.  ``least[i]`` is a lower bound on
        :math:`\min(0, \min_{r \in R_i} \tilde c_r)`, the reduced cost without :math:`\mu_i` of
        robot ``i``'s best route or the empty one (the completion bound at its start, (L4)).
        """
        assert len(least) == self.n
        le = ~self.eq
        if np.any(duals[le] > 0.0):
            raise ValueError("duals of inequality rows must be <= 0")
        rhs = self._rhs()
        robot_rows = np.zeros(self.num_rows, dtype=bool)
        robot_rows[self.m : self.m + self.n] = True
        total = float(duals[~robot_rows] @ rhs[~robot_rows])  # (L3): the rows other than (R)
        total += float(np.minimum(0.0, np.asarray(least, dtype=np.float64)).sum())
        for (rows, vals, cost, _integer, _artificial), upper in zip(self.fixed, self.plan_upper, strict=True):
            if upper > 0.0:
                total += upper * min(0.0, cost - float(duals[rows] @ vals))
        return total

    def _rhs(self) -> FloatArray:
        rhs = np.ones(self.num_rows)
        rhs[self.soft_row0 :] = 0.0
        for k in range(len(self.rules.same_soft)):
            rhs[self.soft_row0 + (self.n + 1) * k + self.n] = 1.0  # sum of g
        return rhs

    def mip(
        self,
        cols: Sequence[int],
        time_limit: float | None,
        cuts: Sequence[tuple[frozenset[int], frozenset[int]]] = (),
        est: _Estimates | None = None,
    ) -> tuple[list[int], float, bool, bool] | None:
        r"""Best 0/1 choice among ``cols``: (chosen columns, value, proven, infeasible), or None.

        ``est``: the estimated lateness of unscheduled tasks enters the value exactly through the rows
        of :meth:`_Estimates.rows` (for the tasks it covers).

        ``cuts``: plans excluded, each as (its route columns, its robots without a route): the row
        :math:`\sum_{k \in S} \lambda_k - \sum_{k \text{ of an empty robot}} \lambda_k \le |S| - 1`
        cuts exactly that plan (any other plan drops a column of ``S`` or gives an empty robot a route).
        """
        from scipy.optimize import Bounds, LinearConstraint, milp
        from scipy.sparse import csr_matrix, hstack, vstack

        A, cost, integer = self._system(cols, artificial=False)
        if A.shape[1] == 0 and (est is None or not est.tasks.size):  # type: ignore[attr-defined]
            feasible = not self.eq.any() and not any(not ch for ch, _ in cuts)  # only the empty plan
            value = est.empty_charge() if est is not None else 0.0
            return ([], value, True, False) if feasible else ([], math.inf, True, True)
        # HiGHS 1.16 can stall for minutes, past its time limit, right after
        # presolving a wide set-packing model (28k columns); on a few thousand
        # columns its presolve makes the proof several times faster
        options: dict[str, float | bool] = {"presolve": len(cols) <= _PRESOLVE_COLUMNS}
        if time_limit is not None:
            options["time_limit"] = max(0.01, time_limit)
        rhs = self._rhs()
        lo, hi = np.where(self.eq, rhs, -np.inf), rhs
        upper = np.where(integer > 0, 1.0, np.inf)
        if est is not None and est.tasks.size:
            width = A.shape[1]  # type: ignore[attr-defined]
            B, blo, bhi, bcost, binteger, bupper = est.rows(self, cols, width)
            A = vstack([hstack([A, csr_matrix((A.shape[0], B.shape[1] - width))]), csr_matrix(B)]).tocsc()  # type: ignore[attr-defined]
            lo, hi = np.concatenate([lo, blo]), np.concatenate([hi, bhi])
            cost = np.concatenate([cost, bcost])
            integer = np.concatenate([integer, binteger])
            upper = np.concatenate([upper, bupper])
        if cuts:
            C = np.zeros((len(cuts), A.shape[1]))  # type: ignore[attr-defined]
            robot = np.array([self.robot[k] for k in cols], dtype=np.int64)
            for r, (picked, empty) in enumerate(cuts):
                C[r, : len(cols)] = np.where(np.isin(robot, list(empty)), -1.0, 0.0)
                C[r, [p for p, k in enumerate(cols) if k in picked]] = 1.0
            A = vstack([A, csr_matrix(C)]).tocsc()
            lo = np.concatenate([lo, np.full(len(cuts), -np.inf)])
            hi = np.concatenate([hi, np.array([len(ch) - 1.0 for ch, _ in cuts])])
        res = milp(
            cost,
            constraints=LinearConstraint(A, lo, hi),
            integrality=integer,
            bounds=Bounds(0, upper),
            options=options,
        )
        if res.x is None:
            return ([], math.inf, True, True) if res.status == 2 else None
        chosen = [cols[k] for k in np.flatnonzero(res.x[: len(cols)] > 0.5).tolist()]
        return chosen, float(res.fun), bool(res.status == 0), False

    def reduced_costs(self, cols: Sequence[int], duals: FloatArray) -> FloatArray:
        """Reduced cost of each route column in ``cols`` under the row duals."""
        if not cols:
            return np.zeros(0)
        return np.asarray(
            [self.cost[k] - float(duals[self._rows[k]] @ self._vals[k]) for k in cols], dtype=np.float64
        )

    def pricing(
        self, duals: FloatArray, robot: int, revenue: FloatArray
    ) -> tuple[FloatArray, float, list[tuple[int, float]]]:
        """Per-task profit, robot dual and (C3) entry charges of ``robot``'s pricing."""
        prof = revenue + duals[: self.m]
        for k, (same, _size, _w) in enumerate(self.rules.same_soft):
            rho = float(duals[self.soft_row0 + (self.n + 1) * k + robot])
            if rho:
                members = np.array([(same >> j) & 1 for j in range(self.m)], dtype=bool)
                prof = prof + rho * members
        touch = [
            (same, max(0.0, -float(duals[self.same_row0 + k]))) for k, same in enumerate(self.rules.same_hard)
        ]
        return prof, float(duals[self.m + robot]), touch

    def plan(self, chosen: Sequence[int]) -> Routes:
        routes: Routes = [[] for _ in range(self.n)]
        for k in chosen:
            routes[self.robot[k]] = list(self.routes[k])
        return routes


def _cut_estimates(
    master: _Master,
    subset: Sequence[int],
    got: tuple[list[int], float, bool, bool] | None,
    best_obj: float,
    value: Callable[[Routes], float],
    consider: Callable[[Routes], float],
    deadline: float,
    clock: Callable[[], float],
    est: _Estimates | None,
) -> tuple[tuple[list[int], float, bool, bool] | None, list[tuple[frozenset[int], frozenset[int]]]]:
    """Re-solve the final MIP with each plan it returns cut off while estimates make it look better.

    The MIP's value holds the estimated lateness of the tasks :class:`_Estimates` models and omits
    the others'; a plan whose objective exceeds that value is cut and the MIP solved again, until its
    value reaches the incumbent's objective (then the incumbent is optimal: every other plan within
    the gap has a MIP value, a lower bound on its objective, at least that) or its plan's objective
    equals its value (then that plan is).  Returns the last MIP result (``None``: stopped by the time
    or the cut limit; its value is a proven bound otherwise) and the cuts.
    """
    cuts: list[tuple[frozenset[int], frozenset[int]]] = []
    while est is not None and got is not None and got[2] and not got[3]:
        tol = 1e-9 * max(1.0, abs(got[1]))
        plan = master.plan(got[0])
        if got[1] >= best_obj - tol or value(plan) <= got[1] + tol:
            break
        left = deadline - clock()
        if left <= 0 or len(cuts) >= _MAX_CUTS:
            return None, cuts
        cuts.append((frozenset(got[0]), frozenset(i for i in range(master.n) if not plan[i])))
        got = master.mip(subset, None if math.isinf(deadline) else left, cuts, est)
        if got is not None and got[3]:  # every plan within the gap is cut: the incumbent is optimal
            return ([], best_obj, True, False), cuts
        if got is not None:
            best_obj = consider(master.plan(got[0]))
    return got, cuts


def solve_routes(
    data: ProblemArrays,
    *,
    initial: Sequence[Sequence[int]] = (),
    rules: Sequence[RouteRule] = (),
    time_limit: float | None = None,
    max_labels: int = 400_000,
    clock: Callable[[], float] = time.perf_counter,
) -> RoutesResult:
    """Prove the optimum by column generation and route enumeration (module docstring).

    Parameters
    ----------
    data : ProblemArrays
        The problem (at most :data:`MAX_TASKS` tasks).
    initial : sequence of sequence of int
        Initial routes per robot (a feasible plan, e.g. from the local
        search); the first upper bound and the first columns.
    rules : sequence of RouteRule
        Route rules (C1)-(C6), hard or soft.
    time_limit : float, optional
        Seconds on ``clock``; when it runs out the best plan so far is
        returned with the best proven bound (``None`` before the LP bound).
    max_labels : int
        Most labels one layer of a labelling may hold; beyond it the proof
        stops as on the time limit (a guard on memory and on the time
        between clock readings: the next layer's candidates are ``m`` times
        as many).
    clock : callable
        Time source in seconds.

    Returns
    -------
    RoutesResult
        The best plan, its objective (soft rules' penalties included), the
        bound and per-phase statistics; ``feasible`` is false (and
        ``proven`` true) when the hard rules cannot all hold.

    Raises
    ------
    ValueError
        More than :data:`MAX_TASKS` tasks, ``initial`` of the wrong length or
        with an infeasible route, a rule naming an index out of range.
    """
    n, m = data.n, data.m
    if m > MAX_TASKS:
        raise ValueError(f"the routes method handles at most {MAX_TASKS} tasks, got {m}")
    start = [list(map(int, r)) for r in initial] if initial else [[] for _ in range(n)]
    if len(start) != n:
        raise ValueError(f"initial has {len(start)} routes for {n} robots")
    rs = _Rules(data, rules)
    t0 = clock()
    deadline = math.inf if time_limit is None else t0 + time_limit
    stats: dict[str, float | int | str] = {"columns": 0, "iterations": 0, "enumerated": 0, "stopped": ""}
    robots = [_Robot(data, i, rs) for i in range(n)]
    rows = (np.asarray(data.K[i]) for i in range(n))  # one robot at a time, never the dense (n, m+1, m)
    tops = [float(np.abs(Ki[np.isfinite(Ki)]).max(initial=-1.0)) for Ki in rows]
    scale = max(tops) if max(tops, default=-1.0) >= 0 else 1.0
    master = _Master(data, rs, 1e3 * (1.0 + scale * data.horizon * n + float(np.abs(data.revenue).sum())))
    for i, r in enumerate(start):
        cost = route_cost(data, i, r, rs)
        if not math.isfinite(cost):
            raise ValueError(f"initial route of robot {i} is infeasible: {r}")
        master.add(i, r, cost)
    for i in range(n):
        for b in np.flatnonzero(robots[i].possible[0]).tolist():
            master.add(i, [b], route_cost(data, i, [b], rs))

    def value(routes: Routes) -> float:
        """Full objective (estimates and soft penalties); ``inf`` for a plan breaking a hard rule."""
        if not rs.plan_ok(routes):
            return math.inf
        pen = rs.master_penalty(routes)
        if rs.any_soft:
            pen += sum(route_cost(data, i, r, rs) - route_cost(data, i, r) for i, r in enumerate(routes) if r)
        return route_objective(data, routes) + pen

    # the estimated lateness of unscheduled tasks is not a sum over routes (module docstring): when it
    # can be charged, the enumeration keeps every order of a task set (the estimate depends on where
    # and when a route ends) and the final MIP is re-solved with each plan it returns cut off until
    # its set-partitioning value reaches the incumbent's objective
    estimates = bool(data.alpha_late > 0 and np.isfinite(data.t_max).any())
    est = _Estimates(data) if estimates else None
    best_routes = start
    best_obj = value(start)
    bound: float | None = None
    lp_bound: float | None = None
    lagrangian: float | None = None  # the best Lagrangian bound (L3) so far

    def result(proven: bool, feasible: bool = True) -> RoutesResult:
        stats["columns"] = len(master.cost)
        if not feasible:
            return RoutesResult(
                [[] for _ in range(n)], math.inf, math.inf, True, lp_bound, dict(stats), False
            )
        out = bound
        if out is not None and math.isfinite(best_obj):
            # a lower bound above a feasible plan's objective would be a bug, not rounding
            assert out <= best_obj + 1e-6 * max(1.0, abs(best_obj)), (out, best_obj)
            out = min(out, best_obj)
        return RoutesResult(best_routes, best_obj, out, proven, lp_bound, dict(stats))

    def consider(routes: Routes) -> float:
        """Keep ``routes`` if better; returns the incumbent's objective."""
        nonlocal best_routes, best_obj
        obj = value(routes)
        if obj < best_obj - 1e-12:
            best_routes, best_obj = routes, obj
        return best_obj

    def gap_to_incumbent() -> float:
        """UB - z_LP with UB the incumbent's objective; inf without one.

        Without estimates UB is the incumbent's set-partitioning value; with them its full objective:
        a plan better than the incumbent has a set-partitioning value below that, so every route of
        it has a reduced cost within the gap.
        """
        if not math.isfinite(best_obj):
            return math.inf
        if estimates:
            return best_obj - z + 1e-9 * max(1.0, abs(z))
        incumbent = sum(route_cost(data, i, r, rs) for i, r in enumerate(best_routes)) + rs.master_penalty(
            best_routes
        )
        return incumbent - z + 1e-9 * max(1.0, abs(z))

    def priced(duals: FloatArray) -> list[tuple[FloatArray, float, list[tuple[int, float]]]]:
        return [master.pricing(duals, i, data.revenue) for i in range(n)]

    bound_s = bound_last = 0.0  # seconds on completion bounds outside the exact rounds, and the last's

    def completion_bounds(
        duals: FloatArray, per: list[tuple[FloatArray, float, list[tuple[int, float]]]]
    ) -> list[Bounds]:
        """Every robot's completion bound under these duals; the Lagrangian bound (L3) recorded."""
        nonlocal bound_last
        tb = clock()
        out = [rb.completion_bound(per[i][0]) for i, rb in enumerate(robots)]
        record(master.lagrangian_bound(duals, [float(G[data.horizon, 0, 0]) for G, _, _ in out]))
        bound_last = clock() - tb
        return out

    # 1. column generation: heuristic rounds, then exact rounds until none is negative; the
    # Lagrangian bound after each LP (in the heuristic rounds while it takes at most
    # _BOUND_SHARE of the time so far), so a stop before the LP is proven still has a bound
    modes = [*(("heuristic", k) for k in _HEURISTIC_KEEP), ("exact", 0)]
    level = 0
    closed = False  # the closing exact round (L6) has run

    def record(lag: float) -> None:
        nonlocal lagrangian
        if lagrangian is None or lag > lagrangian:
            lagrangian = lag
        stats["lagrangian"] = lagrangian

    try:
        while True:
            if lagrangian is not None and clock() > deadline:  # (the first LP always runs)
                raise _BudgetError("time limit")
            stats["iterations"] = int(stats["iterations"]) + 1
            z, duals = master.lp()
            per = priced(duals)
            mode, keep = modes[level]
            # (L6) the closing round: once, in the last _CLOSE_SHARE of the time limit, an exact round
            # whose labellings tighten the bound (a robot stopped by the label limit keeps its partial one)
            closing = (
                mode != "exact"
                and not closed
                and time_limit is not None
                and clock() - t0 >= (1.0 - _CLOSE_SHARE) * time_limit
            )
            if closing:
                closed = True
                mode, keep = "exact", 0
                stats["closing_round"] = int(stats["iterations"])
            added = 0
            bounds: list[Bounds | None]
            least: list[float] = []  # per robot, the best lower bound (L4) or (L6) of this round
            if mode == "exact":
                if lagrangian is not None and clock() + bound_last > deadline:  # no time for the round
                    raise _BudgetError("time limit")
                bounds = list(completion_bounds(duals, per))
                least = [float(bd[0][data.horizon, 0, 0]) for bd in bounds if bd is not None]
            elif lagrangian is None or (
                bound_s <= _BOUND_SHARE * ((now := clock()) - t0) and now + bound_last < deadline
            ):
                completion_bounds(duals, per)
                bound_s += bound_last
                bounds = [None] * n
            else:
                bounds = [None] * n
            failed = False
            for i, rb in enumerate(robots):
                prof, mu, touch = per[i]
                try:
                    routes, costs = rb.label(
                        prof,
                        mu,
                        mode=mode,
                        per_node=keep,
                        bound=bounds[i],
                        touch=touch,
                        max_labels=max_labels,
                        deadline=deadline,
                        clock=clock,
                    )
                except _BudgetError as stop:
                    if least:
                        least[i] = max(least[i], rb.least)
                        record(master.lagrangian_bound(duals, least))
                    if closing and "labels" in str(stop):
                        failed = True
                        continue
                    raise
                if least:
                    least[i] = max(least[i], rb.least)
                added += sum(master.add(i, r, float(cst)) for r, cst in zip(routes, costs, strict=True))
            if least:
                record(master.lagrangian_bound(duals, least))
            if added:
                level = 0
            elif mode == "exact" and not failed:
                break
            elif not closing:
                level += 1
    except _BudgetError as stop:
        stats["stopped"] = f"column generation: {stop}"
        stats["cg_s"] = clock() - t0
        stats["bound_s"] = bound_s
        bound = lagrangian
        return result(False)
    lp_bound = z
    proven_bound = z if lagrangian is None else max(z, lagrangian)
    bound = proven_bound
    stats["bound_s"] = bound_s
    stats["cg_s"] = clock() - t0

    # 2. an upper bound from the generated columns
    left = deadline - clock()
    share = None if time_limit is None else max(0.01, min(0.1 * time_limit, left / 2))
    got = master.mip(list(range(len(master.cost))), share, est=est)
    if got is not None and not got[3]:
        consider(master.plan(got[0]))
    if best_obj <= z + 1e-9 * max(1.0, abs(z)):
        bound = best_obj
        return result(True)

    # 3. every route within the gap (every route when no plan is known), then the exact MIP over them
    gap = gap_to_incumbent()
    t1 = clock()
    try:
        cols: list[int] = []
        for i, rb in enumerate(robots):  # the duals of the last (exact) round, and its bounds
            prof, mu, touch = per[i]
            routes, costs = rb.label(
                prof,
                mu,
                mode="enumerate",
                gap=gap,
                bound=bounds[i],
                touch=touch,
                max_labels=max_labels,
                deadline=deadline,
                clock=clock,
                per_set=not estimates,
            )
            cols += [
                k
                for r, cst in zip(routes, costs, strict=True)
                if (k := master.column(i, r, float(cst))) is not None
            ]
    except _BudgetError as stop:
        stats["stopped"] = f"enumeration: {stop}"
        stats["enum_s"] = clock() - t1
        return result(False)

    def incumbent_columns() -> set[int]:
        if not math.isfinite(best_obj):
            return set()
        ks = [master.column(i, r, route_cost(data, i, r, rs)) for i, r in enumerate(best_routes)]
        return {k for k in ks if k is not None}

    cols = sorted(set(cols) | incumbent_columns())  # the incumbent stays representable
    stats["enumerated"] = len(cols)
    stats["enum_s"] = clock() - t1
    # 4. the MIP over the enumerated routes: a short first run finds a better
    # plan (it usually finds the optimum), the routes beyond the smaller gap go,
    # and the final run proves it
    t2 = clock()
    red = master.reduced_costs(cols, duals)
    for stage in ("first", "final"):
        left = deadline - clock()
        if left <= 0:
            stats["stopped"] = "MIP: time limit"
            return result(False)
        gap = gap_to_incumbent()
        within = {k for k, rc in zip(cols, red.tolist(), strict=True) if rc <= gap + _EPS}
        subset = sorted(within | incumbent_columns())
        share = min(left / 3, _FIRST_MIP_S) if stage == "first" else (None if time_limit is None else left)
        got = master.mip(subset, share, est=est)
        if got is not None and got[3] and not math.isfinite(best_obj):
            # every feasible route (the cheapest per task set) was enumerated: no plan meets the rules
            stats["mip_s"] = clock() - t2
            return result(True, feasible=False)
        if got is not None and not got[3]:
            consider(master.plan(got[0]))
        if stage == "final":
            got, cuts = _cut_estimates(master, subset, got, best_obj, value, consider, deadline, clock, est)
            stats["mip_s"] = clock() - t2
            stats["final_columns"] = len(subset)
            stats["cuts"] = len(cuts)
            if got is None or not got[2]:
                stats["stopped"] = (
                    "final MIP: cut limit" if len(cuts) >= _MAX_CUTS else "final MIP: time limit"
                )
                return result(False)
            # the incumbent's columns are in the MIP (or cut as worse)
            bound = max(proven_bound, min(got[1], best_obj))
    return result(best_obj <= bound + 1e-9 * max(1.0, abs(bound)))
