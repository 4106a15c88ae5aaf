"""PNG rendering of an arena (matplotlib, the ``plot`` extra, imported on use)."""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from tasking.arena.grid import Arena
from tasking.arena.terrain import _NT, Terrain
from tasking.errors import PlotUnavailableError
from tasking.instance import Task

__all__ = ["render_arena"]

_COLOURS = {
    Terrain.FLAT: "#7fc97f",
    Terrain.RAMP: "#ffff66",
    Terrain.STEEP_RAMP: "#e6ab02",
    Terrain.STAIRS: "#66e0e0",
    Terrain.LIGHT_STEPFIELD: "#fdb462",
    Terrain.HEAVY_STEPFIELD: "#9e6ebd",
    Terrain.WALL: "#d62728",
}


def render_arena(
    arena: Arena,
    path: str | Path | None = None,
    *,
    tasks: Sequence[Task] = (),
    routes: Mapping[str, ArrayLike] | None = None,
    dpi: int = 100,
) -> bytes:
    """Render terrain, levels, rooms, starts, task markers and routes to PNG.

    Parameters
    ----------
    arena : Arena
        The arena.
    path : path, optional
        Also write the PNG there.
    tasks : sequence of Task
        Tasks with locations, drawn as labelled markers (victims as crosses).
    routes : mapping label -> array (k, 2), optional
        Polylines in metres, e.g. from :func:`path_between`.
    dpi : int
        Resolution.

    Returns
    -------
    bytes
        The PNG image.
    """
    try:
        # the object-oriented API with its own Agg canvas: no pyplot, so neither the caller's
        # backend nor pyplot's figure list is touched
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.colors import ListedColormap
        from matplotlib.figure import Figure
        from matplotlib.patches import Rectangle
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise PlotUnavailableError("render_arena needs matplotlib: pip install 'tasking[plot]'") from exc
    x0, x1, y0, y1 = arena.extent
    fig = Figure(figsize=(max(4.0, min(16.0, (x1 - x0) / 2)), max(3.0, min(12.0, (y1 - y0) / 2))))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    cmap = ListedColormap([_COLOURS[t] for t in Terrain])
    ax.imshow(arena.grid, cmap=cmap, vmin=-0.5, vmax=_NT - 0.5, extent=(x0, x1, y0, y1), origin="upper")
    if arena.levels.any():
        upper = np.ma.masked_where(arena.levels == 0, arena.levels)
        ax.imshow(upper, cmap="Greys", alpha=0.25, extent=(x0, x1, y0, y1), origin="upper")
    for name, (rx0, ry0, rx1, ry1) in arena.rooms:
        ax.add_patch(Rectangle((rx0, ry0), rx1 - rx0, ry1 - ry0, fill=False, ls="--", lw=1.2, ec="k"))
        ax.text(rx0 + 0.1, ry1 - 0.1, name, va="top", fontsize=8)
    for label, _ in arena.starts:
        sx, sy = arena.start_xy(label)
        ax.plot(sx, sy, "k^", ms=8)
        ax.annotate(label, (sx, sy), xytext=(4, 4), textcoords="offset points", fontweight="bold")
    for t in tasks:
        if t.location is not None:
            ax.plot(t.location[0], t.location[1], "kx" if t.type == "victim" else "bo", ms=6)
            ax.annotate(
                t.id,
                (t.location[0], t.location[1]),
                xytext=(3, -9),
                textcoords="offset points",
                fontsize=7,
            )
    for label, pts in (routes or {}).items():
        p = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        ax.plot(p[:, 0], p[:, 1], "-", lw=2, label=label)
    if routes:
        ax.legend(loc="upper right", fontsize=7)
    ax.set(xlim=(x0, x1), ylim=(y0, y1), aspect="equal", title=arena.name, xlabel="x (m)", ylabel="y (m)")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    data = buf.getvalue()
    if path is not None:
        Path(path).write_bytes(data)
    return data
