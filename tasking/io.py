"""Instance JSON: load, validate and dump.

The schema is documented in ``docs/formats/instances.md``.  Every problem is
reported as an :class:`~tasking.instance.InstanceError` naming the field.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from tasking.instance import CostModel, Instance, InstanceError, Robot, Task, geometric_costs
from tasking.jsonfile import read_json
from tasking.ranges import check_instance, check_task

__all__ = [
    "instance_from_dict",
    "instance_to_dict",
    "load_instance",
    "read_json",
    "save_instance",
    "task_from_dict",
    "task_to_dict",
]

_TOP = {"name", "t_now", "horizon", "penalties", "robots", "tasks", "costs", "times", "meta"}
_ROBOT = {"id", "type", "location", "speed"}
_TASK = {"id", "type", "revenue", "t_min", "t_max", "location", "service_time", "hard_deadline"}


def _check_keys(obj: Any, allowed: set[str], where: str) -> Mapping[str, Any]:
    if not isinstance(obj, Mapping):
        raise InstanceError(where or "instance", f"must be a JSON object, got {type(obj).__name__}")
    extra = sorted(set(obj) - allowed)
    if extra:
        raise InstanceError(f"{where}.{extra[0]}" if where else extra[0], "unknown field")
    return obj


def _t_max(value: Any, where: str) -> Any:
    if value is None or value == "inf":
        return math.inf
    return value


def task_from_dict(data: Any, where: str = "task") -> Task:
    """Build a :class:`Task` from its JSON object (``t_max`` ``null``/``"inf"``: none)."""
    t = _check_keys(data, _TASK, where)
    if "id" not in t:
        raise InstanceError(f"{where}.id", "is required")
    fields = dict(t)
    if "t_max" in fields:
        fields["t_max"] = _t_max(fields["t_max"], f"{where}.t_max")
    task = Task(**fields)
    check_task(task)  # the documented ranges of a file's numbers (tasking.ranges)
    return task


def task_to_dict(t: Task) -> dict[str, Any]:
    """The JSON object of a task."""
    d: dict[str, Any] = {"id": t.id, "type": t.type, "revenue": t.revenue, "t_min": t.t_min}
    d["t_max"] = None if math.isinf(t.t_max) else t.t_max
    if t.location is not None:
        d["location"] = list(t.location)
    if t.service_time:
        d["service_time"] = t.service_time
    if t.hard_deadline:
        d["hard_deadline"] = True
    return d


def instance_from_dict(data: Any) -> Instance:
    """Build an :class:`Instance` from parsed JSON.

    Raises
    ------
    InstanceError
        On any schema or value problem, naming the field.
    """
    top = _check_keys(data, _TOP, "")
    for key in ("robots", "tasks"):
        if key not in top:
            raise InstanceError(key, "is required")
        if not isinstance(top[key], list):
            raise InstanceError(key, "must be a list")
    robots = []
    for k, r in enumerate(top["robots"]):
        r = _check_keys(r, _ROBOT, f"robots[{k}]")
        if "id" not in r:
            raise InstanceError(f"robots[{k}].id", "is required")
        robots.append(Robot(**r))
    tasks = [task_from_dict(t, f"tasks[{k}]") for k, t in enumerate(top["tasks"])]
    pen = _check_keys(top.get("penalties", {}), {"idle", "late"}, "penalties")
    kwargs: dict[str, Any] = {}
    if "idle" in pen:
        kwargs["alpha_idle"] = pen["idle"]
    if "late" in pen:
        kwargs["alpha_late"] = pen["late"]
    for key in ("costs", "times"):
        if key in top and top[key] is not None:
            if not isinstance(top[key], Mapping):
                raise InstanceError(
                    key, 'must be an object mapping robot id to a matrix, or {"start": ..., "between": ...}'
                )
            kwargs[key] = top[key]
    if "times" in kwargs and "costs" not in kwargs:
        raise InstanceError("times", "given without costs")
    inst = Instance(
        robots=tuple(robots),
        tasks=tuple(tasks),
        t_now=top.get("t_now", 0.0),
        horizon=top.get("horizon", 3),
        name=top.get("name", "instance"),
        **kwargs,
    )
    check_instance(inst)  # the documented ranges of a file's numbers (tasking.ranges)
    return inst


def load_instance(path: str | Path) -> Instance:
    """Read an instance JSON file.

    Raises
    ------
    InstanceError
        If the file is missing, is not JSON, or holds invalid data.

    Examples
    --------
    >>> inst = load_instance("instances/two_rooms.json")
    >>> inst.n, inst.m, [r.id for r in inst.robots]
    (2, 18, ['uav1', 'uav2'])
    """
    return instance_from_dict(read_json(path, InstanceError))


def _matrix_json(mat: np.ndarray) -> list[list[float | None]]:
    return [[None if not math.isfinite(v) else float(v) for v in row] for row in mat.tolist()]


def instance_to_dict(inst: Instance) -> dict[str, Any]:
    """Dump an instance to the JSON schema (``null`` for inf).

    Costs equal to the geometric ones (every location known) are left out: loading recomputes
    them.  Otherwise robots of one type sharing one matrix are written in the type-level form
    (``{"start": ..., "between": ...}``), else one matrix per robot.
    """

    def opt(obj: Any, attr: str, default: Any) -> dict[str, Any]:
        v = getattr(obj, attr)
        return {} if v == default else {attr: list(v) if isinstance(v, tuple) else v}

    robots = [
        {"id": r.id, "type": r.type, **opt(r, "location", None), **opt(r, "speed", 1.0)} for r in inst.robots
    ]
    tasks = [task_to_dict(t) for t in inst.tasks]
    out: dict[str, Any] = {
        "name": inst.name,
        "t_now": inst.t_now,
        "horizon": inst.horizon,
        "penalties": {"idle": inst.alpha_idle, "late": inst.alpha_late},
        "robots": robots,
        "tasks": tasks,
    }
    same = inst.times is inst.costs or inst.times.equals(inst.costs)
    if same and _is_geometric(inst):
        return out  # the lazy form: the loader computes the costs from the locations and speeds
    out["costs"] = _model_json(inst, inst.costs)
    if not same:
        out["times"] = _model_json(inst, inst.times)
    return out


def _is_geometric(inst: Instance) -> bool:
    """True when the costs are exactly those :func:`~tasking.instance.geometric_costs` computes."""
    if any(r.location is None for r in inst.robots) or any(t.location is None for t in inst.tasks):
        return False
    try:
        return bool(inst.costs.equals(geometric_costs(inst.robots, inst.tasks)))
    except InstanceError:
        return False


def _model_json(inst: Instance, cm: CostModel) -> dict[str, Any]:
    """Type-level form when robots of one type share one matrix, else one matrix per robot."""
    types = sorted({r.type for r in inst.robots})
    of_type = np.array([types.index(r.type) for r in inst.robots], dtype=np.int64)
    # classes and robot types correspond one to one
    pairs = np.unique(np.stack([cm.type_of, of_type]), axis=1)
    if cm.plain and pairs.shape[1] == len(types) == cm.types:
        cls_of_type = dict(zip(pairs[1].tolist(), pairs[0].tolist(), strict=True))
        return {
            "start": {r.id: _matrix_json(cm.start[i : i + 1])[0] for i, r in enumerate(inst.robots)},
            "between": {t: _matrix_json(cm.between[cls_of_type[k]]) for k, t in enumerate(types)},
        }
    return {r.id: _matrix_json(cm.robot(i)) for i, r in enumerate(inst.robots)}


def save_instance(inst: Instance, path: str | Path) -> None:
    """Write ``inst`` as JSON to ``path``."""
    Path(path).write_text(json.dumps(instance_to_dict(inst), indent=1) + "\n", encoding="utf-8")
