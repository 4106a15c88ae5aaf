"""JSON views of a live mission (private helpers of :mod:`tasking.sim.live`).

Everything here produces strict JSON values: no NaN or infinity (``None``
instead), lists rather than tuples, plain dicts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from tasking.arena import Arena, Terrain
from tasking.events.event import Event, thaw_value
from tasking.queries.log import Decision
from tasking.queries.manager import PendingQuery
from tasking.queries.query import options_to_dict, thaw_json

__all__ = ["arena_json", "decision_json", "event_json", "query_json", "strict", "strict_object"]


def strict(value: Any) -> Any:
    """``value`` as strict JSON: non-finite floats become ``None``, tuples lists, numpy scalars numbers."""
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, Mapping):
        return {str(k): strict(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [strict(v) for v in value]
    return str(value)


def strict_object(value: Mapping[str, Any]) -> dict[str, Any]:
    """A JSON object as strict JSON (see :func:`strict`)."""
    out = strict(value)
    assert isinstance(out, dict)
    return out


def arena_json(arena: Arena, name: str) -> dict[str, Any]:
    """The ``GET /api/arena`` body: grid rows from the lowest y up."""
    grid = np.asarray(arena.grid)[::-1]
    rows, cols = grid.shape
    codes = sorted({int(c) for c in np.unique(grid)})
    levels = None if arena.levels is None else np.asarray(arena.levels)[::-1].tolist()
    cs = float(arena.cell_size)
    ox, oy = float(arena.origin[0]), float(arena.origin[1])
    starts = {label: list(arena.start_xy(label)) for label, _ in tuple(arena.starts)}
    return strict_object(
        {
            "name": name,
            "cell_size": cs,
            "origin": [ox, oy],
            "width": cols * cs,
            "height": rows * cs,
            "rows": int(rows),
            "cols": int(cols),
            "grid": grid.astype(int).tolist(),
            "terrain": {str(c): Terrain(c).name.lower() for c in codes},
            "levels": levels,
            "rooms": [{"name": n, "bbox": list(b)} for n, b in tuple(arena.rooms)],
            "starts": starts,
        }
    )


def event_json(event_id: int, ev: Event, sent: bool | None) -> dict[str, Any]:
    """One Event of the API (``GET /api/events``, the stream)."""
    return strict_object(
        {
            "id": int(event_id),
            "type": ev.type,
            "time": ev.time,
            "robot": ev.robot,
            "criticality": ev.criticality.label,
            "tags": list(ev.tags),
            "location": None if ev.location is None else list(ev.location[:2]),
            "text": ev.message() if ev.text is not None else None,
            "params": {k: thaw_value(v) for k, v in ev.params.items()},
            "sent": sent,
            "image": f"/api/events/{event_id}/image" if ev.image is not None and ev.image.data else None,
        }
    )


def query_json(p: PendingQuery) -> dict[str, Any]:
    """One OpenQuery of the API."""
    q = p.query
    return strict_object(
        {
            "id": p.id,
            "type": q.type,
            "robot": q.robot,
            "description": q.description,
            "mode": p.mode.value,
            "options": options_to_dict(q.options),
            "suggestion": q.suggestion,
            "time": q.time,
            "deadline": p.deadline,
            "vetoed": p.vetoed,
            "location": None if q.location is None else list(q.location[:2]),
            "payload": thaw_json(q.payload),
            "image": f"/api/queries/{p.id}/image" if q.image is not None else None,
        }
    )


def decision_json(d: Decision) -> dict[str, Any]:
    """One decision of the log (``GET /api/queries``)."""
    return strict_object(
        {
            "id": d.query_id,
            "type": d.query_type,
            "answer": d.answer,
            "by": d.answered_by.value,
            "suggestion": d.suggestion,
            "vetoed": d.vetoed,
            "time": d.asked_at,
            "answered_at": d.answered_at,
        }
    )
