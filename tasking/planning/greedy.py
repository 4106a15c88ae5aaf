"""Construction heuristics: quick plans for MIP starts and as baselines.

:func:`greedy_plan` repeatedly appends, to the end of some robot's route,
the (robot, task) move with the best marginal objective (move cost + idle and
lateness penalties - revenue), until no move improves the objective or every
robot has ``p`` tasks.  It respects impossible moves and hard deadlines and
is vectorized over robots x tasks per step.
"""

from __future__ import annotations

import numpy as np

from formulations.schedule import DEADLINE_TOL, append_arrival, append_step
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
    K = data.K  # shared form (CostModel): rows looked up per step, never expanded
    row = np.zeros(n, dtype=np.int64)  # configuration of each robot's route end
    t = np.full(n, data.t_now)
    count = np.zeros(n, dtype=np.int64)
    free = np.ones(m, dtype=bool)
    routes: list[list[int]] = [[] for _ in range(n)]
    ii = np.arange(n)
    while free.any():
        # the schedule rule of every (robot, task) append (formulations.schedule)
        arrive = append_arrival(data.E, row, t)
        done, idle, late = append_step(data, arrive)
        cost = np.where(np.isfinite(arrive), K[ii, row, :], np.inf)  # (n, m) cost of appending each task
        with np.errstate(invalid="ignore"):  # inf - inf where a task has no deadline and no move
            gain = cost + data.alpha_idle * idle + data.alpha_late * late - data.revenue[None, :]
        ok = free[None, :] & (count < p)[:, None] & np.isfinite(gain)
        ok &= ~(data.hard_deadline[None, :] & (late > DEADLINE_TOL))
        gain = np.where(ok, gain, np.inf)
        i, j = np.unravel_index(int(np.argmin(gain)), gain.shape)
        if not gain[i, j] < 0:
            break
        routes[i].append(int(j))
        free[j] = False
        row[i], t[i], count[i] = j + 1, done[i, j], count[i] + 1
    return {r.id: tuple(instance.tasks[j].id for j in routes[k]) for k, r in enumerate(instance.robots)}
