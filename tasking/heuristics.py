"""Construction heuristics: quick plans for MIP starts and as baselines.

:func:`greedy_plan` repeatedly appends, to the end of some robot's route,
the (robot, task) move with the best marginal objective (move cost + idle and
lateness penalties - revenue), until no move improves the objective or every
robot has ``p`` tasks.  It respects impossible moves and hard deadlines and
is vectorized over robots x tasks per step.
"""

from __future__ import annotations

import numpy as np

from tasking.instance import Instance

__all__ = ["greedy_plan"]


def greedy_plan(instance: Instance, horizon: int | None = None) -> dict[str, tuple[str, ...]]:
    """A greedy plan: best marginal append until nothing improves.

    Parameters
    ----------
    instance : Instance
        The problem.
    horizon : int, optional
        Most tasks per robot (default ``instance.horizon``).

    Returns
    -------
    dict of str -> tuple of str
        Routes per robot id (every robot present).
    """
    data = instance.arrays(horizon)
    n, m, p = data.n, data.m, data.horizon
    K, E = data.K, data.E  # shared form (CostModel): rows looked up per step, never expanded
    row = np.zeros(n, dtype=np.int64)  # configuration of each robot's route end
    t = np.full(n, data.t_now)
    count = np.zeros(n, dtype=np.int64)
    free = np.ones(m, dtype=bool)
    routes: list[list[int]] = [[] for _ in range(n)]
    ii = np.arange(n)
    while free.any():
        e_next = E[ii, row, :]
        cost = np.where(np.isfinite(e_next), K[ii, row, :], np.inf)  # (n, m) cost of appending each task
        arrive = t[:, None] + np.where(np.isfinite(e_next), e_next, np.inf)
        done = np.maximum(arrive, data.t_min[None, :])
        with np.errstate(invalid="ignore"):  # inf - inf where a task has no deadline and no move
            late = np.where(
                np.isfinite(data.t_max)[None, :], np.maximum(done - data.t_max[None, :], 0.0), 0.0
            )
            gain = cost + data.alpha_idle * (done - arrive) + data.alpha_late * late - data.revenue[None, :]
        ok = free[None, :] & (count < p)[:, None] & np.isfinite(gain)
        ok &= ~(data.hard_deadline[None, :] & (late > 1e-9))
        gain = np.where(ok, gain, np.inf)
        i, j = np.unravel_index(int(np.argmin(gain)), gain.shape)
        if not gain[i, j] < 0:
            break
        routes[i].append(int(j))
        free[j] = False
        row[i], t[i], count[i] = j + 1, done[i, j], count[i] + 1
    return {r.id: tuple(instance.tasks[j].id for j in routes[k]) for k, r in enumerate(instance.robots)}
