"""Hypothesis strategies that build valid random instances directly.

Every drawn value is already valid (no filtering, no ``assume``): costs are
integers in ``[1, 20]`` per robot, so matrices are asymmetric and the robots
heterogeneous; some moves may be impossible (``inf``); revenues are integers
in ``[0, 40]``.  Instances come with a planning horizon drawn in ``1..4``
(``Instance.horizon``), which the tests pass on explicitly.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from tasking.instance import Instance, Robot, Task

__all__ = [
    "instances",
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
    extra = {} if max_examples is None else {"max_examples": max_examples}
    return settings(
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
        **extra,
    )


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
) -> Instance:
    """Instances without time windows (``t_min = 0``, ``t_max = inf``)."""
    n = draw(st.integers(1, max_robots))
    m = draw(st.integers(0, max_tasks))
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
    draw: st.DrawFn, *, max_robots: int = 3, max_tasks: int = 5, max_horizon: int = 4
) -> Instance:
    """Instances with time windows, optional hard deadlines, idle/lateness penalties."""
    n = draw(st.integers(1, max_robots))
    m = draw(st.integers(0, max_tasks))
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
