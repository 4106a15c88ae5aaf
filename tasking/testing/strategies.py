"""Hypothesis strategies that build valid random instances and command sets directly.

Every drawn value is already valid (no filtering, no ``assume``): costs are
integers in ``[1, 20]`` per robot, so matrices are asymmetric and the robots
heterogeneous; some moves may be impossible (``inf``); revenues are integers
in ``[0, 40]``.  Instances come with a planning horizon drawn in ``1..4``
(``Instance.horizon``), which the tests pass on explicitly.

:func:`small_instances` draws instances the brute force solves quickly
under constraints (at most 3 robots, 4 tasks, horizon 3, time windows
sometimes), and :func:`command_sets` draws supervisor commands of every kind
for an instance, hard and soft, conflicting ones included (an assignment
and a forbid of the same pair, precedences that make a cycle, a same-robot
and a different-robots set over the same tasks, a route limit nobody meets).
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from tasking.commands import Assign, Command, ExcludeSequence, Forbid, Group
from tasking.constraints import DifferentRobots, Precede, RouteLimit, SameRobot
from tasking.instance import Instance, Robot, Task

__all__ = [
    "COMMAND_KINDS",
    "command_sets",
    "instances",
    "small_instances",
    "property_settings",
    "seeded_instance",
    "strictly_metric",
    "thesis_big_m_ok",
    "thesis_instances",
    "time_window_instances",
]


def property_settings(max_examples: int | None = None) -> settings:
    """Reproducible hypothesis settings for the solver property tests.

    Derandomized, no example database, no deadline (solver calls vary in
    time), and the size/speed health checks off (the instances are drawn
    directly, never filtered).  ``None`` keeps hypothesis's example count.
    """
    base = settings(
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    return base if max_examples is None else settings(base, max_examples=max_examples)


@st.composite
def _matrix(
    draw: st.DrawFn, n: int, m: int, *, lo: int = 1, hi: int = 20, impossible: bool = True
) -> np.ndarray:
    """An (n, m+1, m) integer matrix family, optionally with some ``inf`` entries."""
    size = n * (m + 1) * m
    values = draw(st.lists(st.integers(lo, hi), min_size=size, max_size=size))
    arr = np.array(values, dtype=np.float64).reshape(n, m + 1, m)
    if impossible and size:
        bad = draw(st.lists(st.integers(0, size - 1), max_size=max(1, size // 3), unique=True))
        arr.reshape(-1)[bad] = np.inf
    return arr


@st.composite
def instances(
    draw: st.DrawFn,
    *,
    max_robots: int = 3,
    max_tasks: int = 7,
    max_horizon: int = 4,
    impossible: bool = True,
    revenue: tuple[int, int] = (0, 40),
    separate_times: bool | None = None,
    min_tasks: int = 0,
) -> Instance:
    """Instances without time windows (``t_min = 0``, ``t_max = inf``)."""
    n = draw(st.integers(1, max_robots))
    m = draw(st.integers(min_tasks, max(min_tasks, max_tasks)))
    p = draw(st.integers(1, max_horizon))
    K = draw(_matrix(n, m, impossible=impossible))
    sep = draw(st.booleans()) if separate_times is None else separate_times
    E = draw(_matrix(n, m, impossible=False)) if sep else None
    if E is not None:
        E[~np.isfinite(K)] = np.inf  # impossible moves stay impossible in time too
    revs = draw(st.lists(st.integers(*revenue), min_size=m, max_size=m))
    return Instance(
        robots=tuple(Robot(f"r{i}") for i in range(n)),
        tasks=tuple(Task(f"t{j}", revenue=float(revs[j])) for j in range(m)),
        costs=K,
        times=E,
        alpha_idle=float(draw(st.sampled_from([0, 1, 2]))),
        alpha_late=float(draw(st.sampled_from([0, 5, 50]))),
        horizon=p,
        name="random",
    )


@st.composite
def _task_with_window(draw: st.DrawFn, j: int) -> Task:
    t_min = draw(st.integers(0, 30))
    finite = draw(st.integers(0, 2)) > 0  # finite deadline two times in three
    t_max = t_min + draw(st.integers(0, 40)) if finite else math.inf
    hard = finite and draw(st.booleans())
    return Task(
        f"t{j}",
        revenue=float(draw(st.integers(0, 40))),
        t_min=float(t_min),
        t_max=float(t_max),
        hard_deadline=hard,
    )


@st.composite
def time_window_instances(
    draw: st.DrawFn, *, max_robots: int = 3, max_tasks: int = 5, max_horizon: int = 4, min_tasks: int = 0
) -> Instance:
    """Instances with time windows, optional hard deadlines, idle/lateness penalties."""
    n = draw(st.integers(1, max_robots))
    m = draw(st.integers(min_tasks, max(min_tasks, max_tasks)))
    p = draw(st.integers(1, max_horizon))
    K = draw(_matrix(n, m))
    E = draw(_matrix(n, m, impossible=False)) if draw(st.booleans()) else None
    if E is not None:
        # Execution times may also be infinite where costs are finite.
        extra = draw(_matrix(n, m, impossible=True))
        E[~np.isfinite(K) | ~np.isfinite(extra)] = np.inf
    tasks = tuple(draw(_task_with_window(j)) for j in range(m))
    return Instance(
        robots=tuple(Robot(f"r{i}") for i in range(n)),
        tasks=tasks,
        costs=K,
        times=E,
        t_now=float(draw(st.sampled_from([0, 3]))),
        alpha_idle=float(draw(st.sampled_from([0, 1, 2]))),
        alpha_late=float(draw(st.sampled_from([0, 5, 50]))),
        horizon=p,
        name="random-tw",
    )


def strictly_metric(K: np.ndarray) -> np.ndarray:
    """Make every robot's costs satisfy a strict triangle inequality.

    Per robot, configurations are nodes (0 = start, ``j + 1`` = task j) and
    ``K[i, a, b]`` is the arc ``a -> b + 1``; off-diagonal entries are
    replaced by shortest-path distances (Floyd-Warshall over the tasks) plus
    one, so ``K[a -> b] < K[a -> c] + K[c -> b]`` for every task ``c``.  The
    diagonal (self-moves) is kept as drawn (positive).
    """
    n, rows, m = K.shape
    out = K.copy()
    for i in range(n):
        d = np.full((rows, rows), np.inf)  # d[a, b]: node a to node b (node 0 has no entry)
        d[:, 1:] = K[i]
        np.fill_diagonal(d, 0.0)
        for c in range(1, rows):
            d = np.minimum(d, d[:, c : c + 1] + d[c : c + 1, :])
        diag = K[i, np.arange(1, rows), np.arange(m)].copy()
        out[i] = d[:, 1:] + 1.0
        out[i, np.arange(1, rows), np.arange(m)] = diag
    return out


def thesis_big_m_ok(instance: Instance) -> bool:
    """True when the thesis's big-M ``t_now + rho_j n p`` is large enough for every task.

    In the thesis model without time windows the completion-time rows (5.17),
    (5.19) and (5.24) form difference constraints; a cycle through at most
    ``p - 1`` route arcs, one estimate row and one relaxed (unused-arc) row has
    weight ``(p + 1) eta_max - M``, so every plan stays feasible when
    ``M >= (p + 1) eta_max``.  Below that, feasible plans can be cut off.
    """
    E = instance.times
    finite = np.isfinite(E)
    eta_max = float(E[finite].max()) if finite.any() else 0.0
    big_m = min(
        (instance.t_now + t.revenue * instance.n * instance.horizon for t in instance.tasks),
        default=math.inf,
    )
    return big_m >= (instance.horizon + 1) * eta_max


@st.composite
def thesis_instances(
    draw: st.DrawFn, *, max_robots: int = 3, max_tasks: int = 6, max_horizon: int = 3
) -> Instance:
    """Instances where the thesis's own assumptions hold.

    No time windows, every move possible, a positive diagonal
    ``K[i, j+1, j]``, costs with a strict triangle inequality (so visiting a
    task as a mere waypoint, which the thesis model allows without revenue,
    never pays; see :func:`strictly_metric`), and revenues drawn so that the
    thesis's big-M ``t_now + rho_j n p`` is at least ``(p + 1) eta_max``
    (see :func:`thesis_big_m_ok`).
    """
    n = draw(st.integers(1, max_robots))
    m = draw(st.integers(0, max_tasks))
    p = draw(st.integers(1, max_horizon))
    K = strictly_metric(draw(_matrix(n, m, impossible=False)))
    E = draw(_matrix(n, m, impossible=False)) if draw(st.booleans()) else K
    eta_max = float(E.max()) if E.size else 0.0
    lo = math.ceil((p + 1) * eta_max / (n * p))
    revs = draw(st.lists(st.integers(lo, lo + 40), min_size=m, max_size=m))
    inst = Instance(
        robots=tuple(Robot(f"r{i}") for i in range(n)),
        tasks=tuple(Task(f"t{j}", revenue=float(revs[j])) for j in range(m)),
        costs=K,
        times=E,
        alpha_idle=1.0,
        alpha_late=float(draw(st.sampled_from([0, 5, 50]))),
        horizon=p,
        name="random-thesis",
    )
    assert thesis_big_m_ok(inst)
    return inst


def seeded_instance(seed: int, n: int, m: int, p: int, *, windows: bool = False) -> Instance:
    """Deterministic instance from a numpy seed (for quick reproducers)."""
    rng = np.random.default_rng(seed)
    K = rng.integers(1, 21, (n, m + 1, m)).astype(np.float64)
    tasks = []
    for j in range(m):
        if windows:
            t_min = float(rng.integers(0, 31))
            t_max = t_min + float(rng.integers(0, 41)) if rng.random() < 0.5 else math.inf
            hard = bool(math.isfinite(t_max) and rng.random() < 0.5)
        else:
            t_min, t_max, hard = 0.0, math.inf, False
        tasks.append(
            Task(
                f"t{j}",
                revenue=float(rng.integers(0, 41)),
                t_min=t_min,
                t_max=t_max,
                hard_deadline=hard,
            )
        )
    return Instance(
        robots=tuple(Robot(f"r{i}") for i in range(n)),
        tasks=tuple(tasks),
        costs=K,
        alpha_idle=1.0,
        alpha_late=5.0,
        horizon=p,
    )


COMMAND_KINDS = (
    "assign",
    "forbid",
    "group",
    "exclude_sequence",
    "precede",
    "same_robot",
    "different_robots",
    "route_limit",
)
"""Kinds :func:`command_sets` draws from (the thesis's constraint commands and the constraint objects)."""


@st.composite
def small_instances(
    draw: st.DrawFn,
    *,
    max_robots: int = 3,
    max_tasks: int = 4,
    max_horizon: int = 3,
    windows: bool | None = None,
    min_tasks: int = 0,
) -> Instance:
    """Instances small enough for the constrained brute force (coupled search).

    With ``windows`` (drawn when ``None``) tasks get time windows and hard
    deadlines as in :func:`time_window_instances`, otherwise none.
    """
    tw = draw(st.booleans()) if windows is None else windows
    if tw:
        return draw(
            time_window_instances(
                max_robots=max_robots, max_tasks=max_tasks, max_horizon=max_horizon, min_tasks=min_tasks
            )
        )
    return draw(
        instances(max_robots=max_robots, max_tasks=max_tasks, max_horizon=max_horizon, min_tasks=min_tasks)
    )


@st.composite
def _command(draw: st.DrawFn, instance: Instance, kind: str) -> Command:
    robots = [r.id for r in instance.robots]
    tasks = [t.id for t in instance.tasks]
    hard = draw(st.integers(0, 3)) > 0  # hard three times in four
    if kind == "assign":
        return Assign(
            task=draw(st.sampled_from(tasks)),
            robot=draw(st.one_of(st.none(), st.sampled_from(robots))),
            within_first=draw(st.one_of(st.none(), st.integers(1, 2))),
            deadline=draw(st.one_of(st.none(), st.integers(5, 60).map(float))),
            hard=hard,
        )
    if kind == "forbid":
        return Forbid(
            robots=tuple(draw(st.lists(st.sampled_from(robots), min_size=1, max_size=2, unique=True))),
            tasks=tuple(draw(st.lists(st.sampled_from(tasks), min_size=1, max_size=2, unique=True))),
            hard=hard,
        )
    pair = draw(st.lists(st.sampled_from(tasks), min_size=2, max_size=2, unique=True))
    if kind == "group":
        many = draw(st.lists(st.sampled_from(tasks), min_size=2, max_size=min(3, len(tasks)), unique=True))
        return Group(
            tasks=tuple(many), min_tasks=draw(st.one_of(st.none(), st.integers(1, len(many)))), hard=hard
        )
    if kind == "exclude_sequence":
        return ExcludeSequence(pairs=((pair[0], pair[1]),), hard=hard)
    if kind == "precede":
        lag = float(draw(st.sampled_from([0, 0, 2, 5])))
        return Precede(before=pair[0], after=pair[1], lag=lag, hard=hard)
    if kind in ("same_robot", "different_robots"):
        many = draw(st.lists(st.sampled_from(tasks), min_size=2, max_size=min(3, len(tasks)), unique=True))
        cls = SameRobot if kind == "same_robot" else DifferentRobots
        return cls(tasks=tuple(many), hard=hard)
    if kind == "route_limit":
        who = draw(
            st.one_of(st.none(), st.lists(st.sampled_from(robots), min_size=1, max_size=2, unique=True))
        )
        limit = draw(st.sampled_from(["cost", "time", "both"]))
        return RouteLimit(
            robots=None if who is None else tuple(who),
            max_cost=float(draw(st.integers(0, 40))) if limit != "time" else None,
            max_time=float(draw(st.integers(0, 60))) if limit != "cost" else None,
            hard=hard,
        )
    raise ValueError(f"unknown command kind {kind!r}; known: {', '.join(COMMAND_KINDS)}")


@st.composite
def command_sets(
    draw: st.DrawFn,
    instance: Instance,
    *,
    kinds: tuple[str, ...] = COMMAND_KINDS,
    max_commands: int = 3,
    conflicts: bool = True,
) -> list[Command]:
    """1 to ``max_commands`` commands of ``kinds`` for ``instance`` (pair kinds need 2 tasks).

    Random mixes conflict often: hard ones that cannot all hold are part of
    the distribution; with ``conflicts`` one draw in four also appends a
    pair that cannot hold together (assign and forbid one pair, a cycle of
    precedences, a same-robot and a different-robots set over two assigned
    tasks, an assignment to a robot with a zero travel budget).
    """
    usable = [k for k in kinds if instance.m >= (1 if k in ("assign", "forbid", "route_limit") else 2)]
    if not usable or instance.n == 0:
        return []
    count = draw(st.integers(1, max(1, max_commands)))
    out = [draw(_command(instance, draw(st.sampled_from(usable)))) for _ in range(count)]
    if conflicts and draw(st.integers(0, 3)) == 0:
        out.extend(draw(_conflict(instance, kinds)))
    return out


@st.composite
def _conflict(draw: st.DrawFn, instance: Instance, kinds: tuple[str, ...]) -> list[Command]:
    """Two hard commands that cannot both hold (when the instance makes them bind)."""
    robots = [r.id for r in instance.robots]
    tasks = [t.id for t in instance.tasks]
    options = []
    if "assign" in kinds and "forbid" in kinds:
        options.append("assign-forbid")
    if "precede" in kinds and len(tasks) >= 2:
        options.append("cycle")
    if "same_robot" in kinds and "different_robots" in kinds and len(tasks) >= 2:
        options.append("same-different")
    if "assign" in kinds and "route_limit" in kinds:
        options.append("assign-limit")
    if not options:
        return []
    what = draw(st.sampled_from(options))
    t = draw(st.sampled_from(tasks))
    r = draw(st.sampled_from(robots))
    if what == "assign-forbid":
        return [Assign(task=t, robot=r), Forbid(robots=(r,), tasks=(t,))]
    if what == "assign-limit":
        return [Assign(task=t, robot=r), RouteLimit(robots=(r,), max_cost=0.0)]
    a, b = draw(st.lists(st.sampled_from(tasks), min_size=2, max_size=2, unique=True))
    if what == "cycle":
        return [Precede(before=a, after=b), Precede(before=b, after=a, lag=1.0), Assign(task=a)]
    return [SameRobot(tasks=(a, b)), DifferentRobots(tasks=(a, b)), Assign(task=a), Assign(task=b)]
