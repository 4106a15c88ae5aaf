"""The documented range of every number in the input files, and the checks that name the field.

The bounds keep every quantity the solvers see inside what they represent exactly: the peers and
CP-SAT scale times by 1000 and costs by up to 10^6 into 64-bit integers, and sums of a route's
terms must stay far below 2^63 (and below 2^53, where floats hold integers exactly).  A value
beyond its range is refused with the field named instead of overflowing inside a solver.

The table (``RANGES``) is what the file-format pages of ``docs/formats/`` show.  The checks run where files
are read (:func:`tasking.io.instance_from_dict`, :func:`tasking.io.task_from_dict`, the command
parsers): instances derived inside the library (a preference factor applied to the costs) may go
beyond the file ranges, and the peers' integer scaling refuses what it cannot hold by name.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tasking.instance import Instance, Task

__all__ = ["RANGES", "Range", "check_instance", "check_number", "check_task"]


@dataclass(frozen=True)
class Range:
    """Closed interval ``[lo, hi]`` of one kind of number (``strict_lo``: ``lo`` itself excluded)."""

    lo: float
    hi: float
    strict_lo: bool = False

    def problem(self, value: float) -> str | None:
        """Why ``value`` is outside the range, or None."""
        if math.isnan(value):
            return "is NaN"
        if self.strict_lo and value <= self.lo:
            return f"must be > {self.lo:g}, got {value:g}"
        if value < self.lo:
            return f"must be >= {self.lo:g}, got {value:g}"
        if value > self.hi:
            return f"must be <= {self.hi:g}, got {value:g}"
        return None


#: The documented ranges, by kind of number (``docs/formats/limits.md``).
RANGES: dict[str, Range] = {
    "cost": Range(0.0, 1e6),  # costs[i][a][b]; null / "inf" mark an impossible move
    "time": Range(0.0, 1e6),  # times[i][a][b], service_time, command durations
    "clock": Range(0.0, 1e7),  # t_now, t_min, t_max (t_max may also be null / "inf")
    "revenue": Range(0.0, 1e6),  # task revenue, drop prizes
    "penalty": Range(0.0, 1e4),  # penalties.idle, penalties.late, per-time-unit weights
    "coordinate": Range(-1e6, 1e6),  # locations, arena cell sizes, positions
    "speed": Range(0.0, 1e6, strict_lo=True),  # robot speed (distance per time unit)
    "horizon": Range(1.0, 10_000.0),  # planning horizon p (tasks per robot)
    "factor": Range(1e-3, 1e3),  # command cost factors (prefer, soft assign/forbid)
    "route_cost": Range(0.0, 1e10),  # route_limit max_cost (a route's summed costs)
    "period": Range(1e-3, 1e7),  # scenario config periods (sign of life, battery, revisits)
}


def check_number(value: float, kind: str, field: str, error: Callable[[str, str], Exception]) -> None:
    """Raise ``error(field, problem)`` if ``value`` is outside ``RANGES[kind]``."""
    problem = RANGES[kind].problem(float(value))
    if problem:
        raise error(field, problem)


def _check_matrix(arr: Any, kind: str, name: str, robot_ids: list[str]) -> None:
    from tasking.instance import InstanceError

    hi = RANGES[kind].hi
    bad = arr.first_above(hi)  # the shared form (CostModel), never expanded per robot
    if bad is not None:
        i, a, b = bad
        raise InstanceError(f"{name}.{robot_ids[i]}[{a}][{b}]", f"must be <= {hi:g}, got {arr[i, a, b]:g}")


def check_task(t: Task) -> None:
    """Every number of task ``t`` inside its documented range (raises ``InstanceError`` naming it)."""
    from tasking.instance import InstanceError

    name = f"task {t.id}"
    check_number(t.revenue, "revenue", f"{name}.revenue", InstanceError)
    check_number(t.t_min, "clock", f"{name}.t_min", InstanceError)
    if math.isfinite(t.t_max):
        check_number(t.t_max, "clock", f"{name}.t_max", InstanceError)
    check_number(t.service_time, "time", f"{name}.service_time", InstanceError)
    for k, v in enumerate(t.location or ()):
        check_number(v, "coordinate", f"{name}.location[{k}]", InstanceError)


def check_instance(inst: Instance) -> None:
    """Every number of ``inst`` inside its documented range (raises ``InstanceError`` naming it)."""
    from tasking.instance import InstanceError

    for r in inst.robots:
        check_number(r.speed, "speed", f"robot {r.id}.speed", InstanceError)
        for k, v in enumerate(r.location or ()):
            check_number(v, "coordinate", f"robot {r.id}.location[{k}]", InstanceError)
    for t in inst.tasks:
        check_task(t)
    check_number(inst.t_now, "clock", "t_now", InstanceError)
    check_number(inst.alpha_idle, "penalty", "penalties.idle", InstanceError)
    check_number(inst.alpha_late, "penalty", "penalties.late", InstanceError)
    check_number(inst.horizon, "horizon", "horizon", InstanceError)
    ids = [r.id for r in inst.robots]
    _check_matrix(inst.costs, "cost", "costs", ids)
    if inst.times is not inst.costs:
        _check_matrix(inst.times, "time", "times", ids)
