r"""The schedule of routes in indices: one evaluator for every method.

Routes are task indices in execution order, one list per robot index
(:data:`formulations.base.Routes`); nothing here knows a robot or task id.
The semantics are those of :mod:`tasking.plan` (the independent reference,
written once more there in ids, against which this module is tested) and of
the exact formulation (:mod:`formulations.exact`), which optimises exactly
them.  Thesis equations are those of section 5.3.4.

Along robot ``i``'s route :math:`j_1, j_2, \ldots` with configurations
:math:`c_1 = 0` (its start) and :math:`c_{k+1} = j_k + 1` ("after
:math:`j_k`"), and :math:`\bar t_{j_0} = t_{now}`:

- arrival :math:`a_{j_k} = \bar t_{j_{k-1}} + \eta_{i c_k j_k}` and move cost
  :math:`\kappa_{i c_k j_k}` ((5.15)-(5.17));
- completion :math:`\bar t_{j_k} = \max(a_{j_k}, t_{\min, j_k}, P_{j_k})`: a task
  never completes before :math:`t_{\min}`, and the whole wait is idle,
  :math:`w_j = \bar t_j - a_j` (the thesis's (5.11), (5.15) let a task
  complete at the mean of arrival and :math:`t_{\min}` and charged half the
  wait, defect (a));
- lateness :math:`l_j = \max(0, \bar t_j - t_{\max, j})` ((5.13)-(5.14)); with
  a hard deadline a positive lateness is a violation ((5.28));
- release :math:`P_b` of a precedence ``a -> b`` with lag ``L`` (supervisor
  ``precede`` commands, both tasks scheduled): :math:`\bar t_a + L`.  The
  completions are the least fixed point of the equations above, found by
  repeated passes over the robots; when it has not settled after as many
  passes as there are scheduled tasks the waits are cyclic
  (:attr:`Schedule.settled` is false);
- an unscheduled task ``b`` with finite :math:`t_{\max, b}` is charged the
  lateness it would have if appended to the robot that reaches it soonest,
  :math:`\hat l_b = \max(0, \min_i (e_i + \eta_{i r_i b}) - t_{\max, b})`,
  with :math:`r_i, e_i` the configuration and completion at the end of
  robot ``i``'s route (``0`` and :math:`t_{now}` when empty), over the
  robots with a possible move :math:`r_i \to b`; nothing when there is none.
  This is the corrected form of (5.18)-(5.24) (defect (d): the thesis took a
  max over all of a robot's tasks, not its route's end);
- objective ((5.25) with the repairs):

  .. math::

      \sum \kappa + \alpha_1 \sum_j w_j + \alpha_2 \Big(\sum_j l_j
      + \sum_{b \text{ unscheduled}} \hat l_b\Big) - \sum_{j \text{ scheduled}} \rho_j .

Entry points, all of the same rule:

- :func:`evaluate_routes` (every figure of a plan, as a :class:`Schedule`)
  and :func:`route_objective` (its objective);
- :class:`RouteTiming`, the scalar walk along one route for search inner
  loops (no arrays, early stop on a forbidden move or a missed hard
  deadline);
- :func:`append_arrival` and :func:`append_step` (appending any task to the
  end of any robot's route, vectorized over robots x tasks) and
  :func:`estimated_lateness` (the estimate above, vectorized).

Routes are assumed valid (possible moves, each task once); an impossible
move makes the figures infinite, which is how the search rejects it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from formulations.costmodel import CostModel
from formulations.model import ProblemArrays

__all__ = [
    "DEADLINE_TOL",
    "MoveRows",
    "RouteTiming",
    "Schedule",
    "append_arrival",
    "append_step",
    "estimated_lateness",
    "evaluate_routes",
    "route_objective",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

DEADLINE_TOL = 1e-9
"""Lateness above which a hard deadline counts as missed by the search methods."""

Precedences = tuple[IntArray, IntArray, FloatArray]
"""``(before, after, lag)`` arrays (:func:`formulations.requirements.precedence_arrays`)."""


def _at(M: Any, i: Any, a: Any, b: Any) -> FloatArray:
    """``M[i, a, b]`` for broadcast index arrays, dense or :class:`CostModel` (never expanded)."""
    if isinstance(M, CostModel):
        return M.at(i, a, b)
    out: FloatArray = np.asarray(M, dtype=np.float64)[i, a, b]
    return out


class MoveRows(Protocol):
    """Robot ``i``'s move costs or times by configuration: ``rows[c][b]``.

    A list of lists (dense) or a mapping of the configurations a route uses.
    """

    def __getitem__(self, row: int, /) -> Any: ...


@dataclass(frozen=True)
class RouteTiming:
    """The per-task data of the schedule rule as Python lists, for scalar walks.

    Build it once per problem (:meth:`of`) and call :meth:`walk` per route:
    plain floats and lists are several times faster than numpy scalars in a
    loop over a handful of tasks.
    """

    t_now: float
    t_min: list[float]
    t_max: list[float]
    revenue: list[float]
    hard: list[bool]
    alpha_idle: float
    alpha_late: float

    @classmethod
    def of(cls, data: ProblemArrays) -> RouteTiming:
        """The lists of ``data`` (a hard deadline only where ``t_max`` is finite)."""
        return cls(
            t_now=float(data.t_now),
            t_min=np.asarray(data.t_min, dtype=np.float64).tolist(),
            t_max=np.asarray(data.t_max, dtype=np.float64).tolist(),
            revenue=np.asarray(data.revenue, dtype=np.float64).tolist(),
            hard=(np.asarray(data.hard_deadline, dtype=bool) & np.isfinite(data.t_max)).tolist(),
            alpha_idle=float(data.alpha_idle),
            alpha_late=float(data.alpha_late),
        )

    def walk(
        self,
        K: MoveRows,
        E: MoveRows,
        route: Sequence[int],
        *,
        stop: bool = False,
        release: Mapping[int, float] | None = None,
        due: Sequence[float] | None = None,
        slots: Sequence[int] | None = None,
        arrivals: list[float] | None = None,
        completions: list[float] | None = None,
        penalties: list[float] | None = None,
        total: float = 0.0,
    ) -> tuple[float, int, float]:
        """Walk one robot's route: ``(cost, end configuration, end time)``.

        Parameters
        ----------
        K, E : MoveRows
            The robot's move costs and times, ``K[c][b]`` (``inf``: not allowed).
        route : sequence of int
            Task indices in execution order.
        stop : bool
            Return ``inf`` (with the configuration and time reached) at the
            first move that is not allowed, hard deadline missed by more than
            :data:`DEADLINE_TOL`, or breach of ``due`` or ``slots``; otherwise
            walk on (an infinite cost makes the cost infinite).
        release : mapping task -> time, optional
            Earliest completion of tasks that wait for a precedence.
        due : sequence of float, optional
            With ``stop``: latest completion per task (hard commands' deadlines).
        slots : sequence of int, optional
            With ``stop``: most tasks before each task in its route, plus one
            (a command's "within the first N").
        arrivals, completions, penalties : list, optional
            Receive each task's arrival, completion, and idle plus lateness
            penalty ``alpha_idle * idle + alpha_late * lateness``, in route order.
        total : float
            A running total the route's cost is added to, term by term (so a
            plan's objective is summed in one order whichever way it is walked).

        Returns
        -------
        (float, int, float)
            ``total`` + travel + idle and lateness penalties - revenue of the
            route (module docstring), its end configuration and completion time.
        """
        t_min, t_max, rev, hard = self.t_min, self.t_max, self.revenue, self.hard
        ai, al, inf = self.alpha_idle, self.alpha_late, math.inf
        row, t, cost = 0, self.t_now, total
        # the options are tested once here, so the search's plain walk pays nothing for them
        extra = release is not None or due is not None or slots is not None
        record = arrivals is not None or completions is not None or penalties is not None
        q = -1
        for j in route:
            k = K[row][j]
            arrival = t + E[row][j]
            done = arrival if arrival >= t_min[j] else t_min[j]
            if extra:
                q += 1
                if release is not None:
                    wait = release.get(j, -inf)
                    done = done if done >= wait else wait
                if stop and (
                    (slots is not None and q >= slots[j])
                    or (due is not None and done > due[j] + DEADLINE_TOL)
                ):
                    return inf, row, t
            if stop and k == inf:
                return inf, row, t
            late = done - t_max[j]
            idle = ai * (done - arrival)
            cost += k + idle - rev[j]
            if late > 0.0:
                if stop and hard[j] and late > DEADLINE_TOL:
                    return inf, row, t
                cost += al * late
            if record:
                if arrivals is not None:
                    arrivals.append(arrival)
                if completions is not None:
                    completions.append(done)
                if penalties is not None:
                    penalties.append(idle + al * late if late > 0.0 else idle)
            row, t = j + 1, done
        return cost, row, t

    def estimate(
        self, E: Sequence[MoveRows], rows: Sequence[int], ends: Sequence[float], tasks: Sequence[int]
    ) -> float:
        """``alpha_late`` times the estimated lateness of unscheduled ``tasks``, summed in order.

        The scalar form of :func:`estimated_lateness` for search loops over a
        few robots: ``E[i][c][b]`` per robot as lists, ``inf`` where a move is
        impossible; ``rows``, ``ends`` the configuration and time at each
        route's end; each task has a finite ``t_max``.
        """
        out, t_max, al = 0.0, self.t_max, self.alpha_late
        for j in tasks:
            soonest = min([t + Ei[r][j] for Ei, r, t in zip(E, rows, ends, strict=True)], default=math.inf)
            if soonest < math.inf:
                out += al * max(0.0, soonest - t_max[j])
        return out


def append_arrival(
    E: Any, rows: ArrayLike, ends: ArrayLike, tasks: ArrayLike | None = None, K: Any = None
) -> FloatArray:
    """Arrival at each task if appended to each robot's route end: shape ``(n, len(tasks))``.

    Parameters
    ----------
    E : array or CostModel, shape (n, m + 1, m)
        Move times (looked up by index, never expanded).
    rows, ends : array, shape (n,)
        Configuration and completion time at the end of each robot's route.
    tasks : array of int, optional
        The tasks (default: all ``m``).
    K : array or CostModel, optional
        Move costs; an infinite cost makes the move impossible as well.

    Returns
    -------
    ndarray
        ``ends[i] + E[i, rows[i], b]``, ``inf`` where the move is impossible.
    """
    r = np.asarray(rows, dtype=np.int64)
    J = np.arange(E.shape[2], dtype=np.int64) if tasks is None else np.asarray(tasks, dtype=np.int64)
    ii, rr, jj = np.arange(r.size)[:, None], r[:, None], J[None, :]
    # an impossible move has an infinite time, so its arrival is infinite without a mask
    out: FloatArray = np.asarray(ends, dtype=np.float64)[:, None] + _at(E, ii, rr, jj)
    if K is not None:
        out[~np.isfinite(_at(K, ii, rr, jj))] = np.inf
    return out


def append_step(
    data: ProblemArrays, arrival: FloatArray, tasks: ArrayLike | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Completion, idle and lateness of arrivals (:func:`append_arrival`) at ``tasks``.

    Returns arrays of the shape of ``arrival``: ``max(arrival, t_min)``, the
    wait, and ``max(0, completion - t_max)`` (0 where ``t_max`` is infinite;
    idle is ``nan`` and lateness ``inf`` where the arrival is ``inf``).
    """
    J = np.arange(data.m, dtype=np.int64) if tasks is None else np.asarray(tasks, dtype=np.int64)
    t_max = data.t_max[J]
    done = np.maximum(arrival, data.t_min[J])
    with np.errstate(invalid="ignore"):  # inf - inf where a task has no deadline and no move
        idle = done - arrival
        late = np.where(np.isfinite(t_max), np.maximum(done - t_max, 0.0), 0.0)
    return done, idle, late


def estimated_lateness(
    data: ProblemArrays, rows: ArrayLike, ends: ArrayLike, tasks: ArrayLike, E: Any = None
) -> FloatArray:
    """Estimated lateness of unscheduled ``tasks`` (module docstring): shape ``(len(tasks),)``.

    Parameters
    ----------
    data : ProblemArrays
        The problem (``K`` and ``E`` decide which moves are possible).
    rows, ends : array, shape (n,)
        Configuration and completion time at the end of each robot's route.
    tasks : array of int
        The unscheduled tasks asked about (each with a finite ``t_max``).
    E : array, optional
        Move times with ``inf`` where a move is impossible, precomputed by a
        caller that asks often (then ``K`` is not looked at).

    Returns
    -------
    ndarray
        ``nan`` where no robot can reach the task (nothing is charged).
    """
    J = np.asarray(tasks, dtype=np.int64)
    if E is None:
        arrival = append_arrival(data.E, rows, ends, J, K=data.K)
    else:
        arrival = append_arrival(E, rows, ends, J)
    soonest = arrival.min(axis=0) if arrival.shape[0] else np.full(J.size, np.inf)
    late = soonest - data.t_max[J]  # inf where no robot reaches the task (t_max is finite)
    out: FloatArray = np.where(late < np.inf, np.maximum(late, 0.0), np.nan)
    return out


@dataclass(frozen=True)
class Schedule:
    """Every figure of a set of routes (module docstring), per task index.

    Attributes
    ----------
    arrival, completion : ndarray, shape (m,)
        Per scheduled task; ``nan`` for unscheduled ones.
    idle, lateness : ndarray, shape (m,)
        Per scheduled task; 0 for unscheduled ones.
    estimate : ndarray, shape (m,)
        Estimated lateness of each unscheduled task with a finite ``t_max``
        that some robot can reach; ``nan`` elsewhere.
    scheduled : ndarray of bool, shape (m,)
        Tasks on some route.
    end_row, end_time : ndarray, shape (n,)
        Configuration and completion time at the end of each route.
    travel, revenue, objective : float
        Sum of move costs, revenue of the scheduled tasks, objective.
    settled : bool
        The precedence waits reached their fixed point (false: cyclic waits).
    """

    arrival: FloatArray
    completion: FloatArray
    idle: FloatArray
    lateness: FloatArray
    estimate: FloatArray
    scheduled: BoolArray
    end_row: IntArray
    end_time: FloatArray
    travel: float
    revenue: float
    objective: float
    settled: bool = True

    def missed(self, data: ProblemArrays, tol: float = DEADLINE_TOL) -> BoolArray:
        """Scheduled tasks that miss their hard deadline by more than ``tol``."""
        out: BoolArray = self.scheduled & data.hard_deadline & (self.lateness > tol)
        return out


def evaluate_routes(
    data: ProblemArrays, routes: Sequence[Sequence[int]], precedences: Precedences | None = None
) -> Schedule:
    """Compute every figure of ``routes`` (module docstring).

    Parameters
    ----------
    data : ProblemArrays
        The problem (``K``, ``E`` dense or shared :class:`~formulations.costmodel.CostModel`:
        only the moves of the routes are looked up).
    routes : sequence of sequence of int
        Task indices in execution order, per robot index (missing robots: empty).
    precedences : (before, after, lag) arrays, optional
        Completion-time couplings; a pair whose tasks are not both scheduled
        imposes no wait.
    """
    n, m = data.n, data.m
    timing = RouteTiming.of(data)
    plan = [[int(j) for j in routes[i]] if i < len(routes) else [] for i in range(n)]
    # every move of every route in one lookup: robot, configuration, task
    ii = np.array([i for i, r in enumerate(plan) for _ in r], dtype=np.int64)
    jj = np.array([j for r in plan for j in r], dtype=np.int64)
    cc = np.array([c for r in plan if r for c in [0, *(j + 1 for j in r[:-1])]], dtype=np.int64)
    k_all = _at(data.K, ii, cc, jj).tolist() if jj.size else []
    e_all = _at(data.E, ii, cc, jj).tolist() if jj.size else []
    walks: list[tuple[list[int], dict[int, dict[int, float]], dict[int, dict[int, float]]]] = []
    q = 0
    for route in plan:
        Ki: dict[int, dict[int, float]] = {}
        Ei: dict[int, dict[int, float]] = {}
        for j in route:
            Ki.setdefault(int(cc[q]), {})[j] = k_all[q]
            Ei.setdefault(int(cc[q]), {})[j] = e_all[q]
            q += 1
        walks.append((route, Ki, Ei))
    travel = float(sum(k_all))
    scheduled = np.zeros(m, dtype=bool)
    for route, _, _ in walks:
        scheduled[route] = True
    count = int(scheduled.sum())

    def run(
        release: Mapping[int, float] | None,
    ) -> tuple[float, list[tuple[int, float]], dict[int, tuple[float, float]]]:
        total = 0.0
        ends: list[tuple[int, float]] = []
        at: dict[int, tuple[float, float]] = {}
        for route, Ki, Ei in walks:
            arr: list[float] = []
            done: list[float] = []
            total, row, t = timing.walk(
                Ki, Ei, route, release=release, arrivals=arr, completions=done, total=total
            )
            ends.append((row, t))
            at.update(zip(route, zip(arr, done, strict=True), strict=True))
        return total, ends, at

    total, ends, at = run(None)
    settled = True
    if precedences is not None and precedences[0].size:
        pairs = [
            (int(a), int(b), float(g))
            for a, b, g in zip(*precedences, strict=True)
            if scheduled[int(a)] and scheduled[int(b)]
        ]
        release: dict[int, float] = {}
        for _ in range(count + 1 if pairs else 0):
            new: dict[int, float] = {}
            for a, b, g in pairs:
                new[b] = max(new.get(b, -math.inf), at[a][1] + g)
            if all(v <= release.get(b, -math.inf) for b, v in new.items()):
                break
            release = new
            total, ends, at = run(release)
        else:
            settled = not pairs
    arrival = np.full(m, np.nan)
    completion = np.full(m, np.nan)
    for j, (a_j, done_j) in at.items():
        arrival[j], completion[j] = a_j, done_j
    on = scheduled
    idle = np.where(on, completion - np.where(on, arrival, 0.0), 0.0)
    with np.errstate(invalid="ignore"):
        lateness = np.where(on, np.maximum(0.0, np.where(on, completion, 0.0) - data.t_max), 0.0)
    end_row = np.array([r for r, _ in ends], dtype=np.int64)
    end_time = np.array([t for _, t in ends], dtype=np.float64)
    estimate = np.full(m, np.nan)
    todo = np.flatnonzero(~scheduled & np.isfinite(data.t_max))
    if todo.size:
        estimate[todo] = estimated_lateness(data, end_row, end_time, todo)
    if data.alpha_late != 0.0:
        for x in estimate[todo].tolist():
            if x == x:  # not nan: some robot can reach the task
                total += data.alpha_late * x
    revenue = float(np.asarray(data.revenue, dtype=np.float64)[scheduled].sum())
    return Schedule(
        arrival=arrival,
        completion=completion,
        idle=idle,
        lateness=lateness,
        estimate=estimate,
        scheduled=scheduled,
        end_row=end_row,
        end_time=end_time,
        travel=travel,
        revenue=revenue,
        objective=total,
        settled=settled,
    )


def route_objective(
    data: ProblemArrays, routes: Sequence[Sequence[int]], prec: Precedences | None = None
) -> float:
    """Objective of ``routes`` (module docstring), in floats.

    Parameters
    ----------
    data : ProblemArrays
        The problem.
    routes : sequence of sequence of int
        Task indices in execution order per robot (routes are assumed valid).
    prec : (before, after, lag) arrays, optional
        Precedences: the robot doing ``after`` waits until ``before`` completed ``lag`` ago.

    Returns
    -------
    float
        Travel cost + idle and lateness penalties (including the estimated
        lateness of unscheduled tasks) - revenue.
    """
    return evaluate_routes(data, routes, prec).objective
