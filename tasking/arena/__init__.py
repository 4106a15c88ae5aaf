"""Grid arenas with terrain classes, robot types and terrain-aware travel costs.

An :class:`Arena` is a grid of square cells, each of one :class:`Terrain`
class, with a level per cell (0 = ground floor), named rectangular rooms and
labelled start positions.  Per :class:`RobotType`, travel times between
points are shortest paths over the 8-connected grid (scipy's Dijkstra, the
equivalent of the value iteration of thesis 7.4.2), and
:func:`arena_matrices` turns them into the K^i / E^i matrices of an
:class:`~tasking.instance.Instance` with the visiting tolerances of 5.3.4.

Text format
-----------
A header of ``key: value`` lines, then a ``grid:`` section and an optional
``levels:`` section.  Blank lines and lines starting with ``;`` are ignored
outside the grid sections::

    ; comment
    name: two_rooms            ; optional, default: the file name
    cell: 0.5                  ; cell side in metres (required)
    origin: -0.5 -0.5          ; x y of the grid's lower-left corner (default 0 0)
    room left: 0 0 6 6         ; a named room: rectangle x0 y0 x1 y1 in metres
    grid:
    ##########
    #..A...//#
    #..ss^^lh#
    ##########
    levels:
    0000000000
    ...

One character per cell: ``.`` flat, ``/`` ramp, ``^`` steep ramp, ``s``
stairs, ``l`` light stepfield, ``h`` heavy stepfield, ``#`` wall.  An
upper-case letter ``A``-``Z`` marks a start position on flat terrain.  The
first grid line is the northern edge: the cell in file row ``r`` (from the
top, 0-based) and column ``c`` covers ``x`` in ``origin.x + c * cell`` plus
one cell and ``y`` in ``origin.y + (rows - 1 - r) * cell`` plus one cell.  A
point on a cell boundary belongs to the cell above/right of it.  The
``levels`` section repeats the grid's shape with one digit per cell; ground
robots change level only through a stairs, ramp or steep-ramp cell (the
connectors), flying robots ignore levels.

The same data as JSON: ``{"name": str, "cell_size": float, "origin": [x, y],
"rooms": {name: [x0, y0, x1, y1]}, "grid": [str, ...], "levels": [str, ...]}``
(start letters inside ``grid``).  Every problem raises :class:`ArenaError`
naming the line and column (text) or the field (JSON).
"""

from __future__ import annotations

from tasking.arena.grid import Arena, arena_from_dict, arena_to_dict, load_arena, parse_arena
from tasking.arena.paths import (
    DELTA_L,
    DELTA_V,
    ArenaRobot,
    arena_matrices,
    clear_cache,
    instance_from_arena,
    path_between,
    travel_times,
)
from tasking.arena.render import render_arena
from tasking.arena.terrain import (
    SPEED_TABLE,
    TRACKED,
    UAV,
    UAV_LANDING,
    WHEELED,
    ArenaError,
    RobotType,
    Terrain,
)

__all__ = [
    "DELTA_L",
    "DELTA_V",
    "SPEED_TABLE",
    "TRACKED",
    "UAV",
    "UAV_LANDING",
    "WHEELED",
    "Arena",
    "ArenaError",
    "ArenaRobot",
    "RobotType",
    "Terrain",
    "arena_from_dict",
    "arena_matrices",
    "arena_to_dict",
    "clear_cache",
    "instance_from_arena",
    "load_arena",
    "parse_arena",
    "path_between",
    "render_arena",
    "travel_times",
]
