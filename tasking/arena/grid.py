"""The :class:`Arena` grid and its text / JSON loaders (format: see :mod:`tasking.arena`)."""

from __future__ import annotations

import hashlib
import io
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from tasking.arena.terrain import _CHARS, _FROM_CHAR, _NT, ArenaError, Terrain, _number

__all__ = ["Arena", "arena_from_dict", "arena_to_dict", "load_arena", "parse_arena"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Arena:
    """A classified grid arena (immutable; hashable by content).

    Parameters
    ----------
    grid : array (rows, cols) of Terrain codes
        Row 0 is the northern edge; stored read-only as int8.
    cell_size : float
        Cell side (m), > 0.
    rooms : mapping name -> (x0, y0, x1, y1)
        Named rectangular rooms in metres; stored as a sorted tuple of pairs.
    starts : mapping label -> (row, col)
        Start cells; stored as a sorted tuple of pairs.  Must not be walls.
    levels : array (rows, cols) of int, optional
        Level per cell (default all 0).
    origin : (float, float)
        World coordinates (m) of the grid's lower-left corner.
    name : str
        Arena name.
    """

    grid: Any
    cell_size: float = 1.0
    rooms: Any = ()
    starts: Any = ()
    levels: Any = None
    origin: tuple[float, float] = (0.0, 0.0)
    name: str = "arena"
    _digest: str = field(init=False, default="", repr=False)

    def __post_init__(self) -> None:
        grid = np.array(self.grid, dtype=np.int64)
        if grid.ndim != 2 or grid.size == 0:
            raise ArenaError("grid", f"must be a non-empty 2-D array, got shape {grid.shape}")
        bad = np.argwhere((grid < 0) | (grid >= _NT))
        if bad.size:
            raise ArenaError(f"grid[{bad[0][0]}][{bad[0][1]}]", f"is no terrain code (0..{_NT - 1})")
        grid8 = grid.astype(np.int8)
        grid8.setflags(write=False)
        levels = np.zeros(grid.shape, dtype=np.int64) if self.levels is None else np.array(self.levels)
        if levels.shape != grid.shape or not np.issubdtype(levels.dtype, np.integer):
            raise ArenaError("levels", f"must be integers of the grid's shape {grid.shape}")
        levels8 = levels.astype(np.int8)
        levels8.setflags(write=False)
        cs = _number(self.cell_size, "cell_size")
        if cs <= 0:
            raise ArenaError("cell_size", f"must be > 0, got {cs:g}")
        if len(self.origin) != 2:
            raise ArenaError("origin", "must be two numbers x y")
        origin = (_number(self.origin[0], "origin.x"), _number(self.origin[1], "origin.y"))
        rooms_in = dict(self.rooms) if not isinstance(self.rooms, Mapping) else self.rooms
        rooms = []
        for rname, rect in rooms_in.items():
            if not isinstance(rname, str) or not rname:
                raise ArenaError("rooms", f"room name must be a non-empty string, got {rname!r}")
            if isinstance(rect, str) or not isinstance(rect, Sequence) or len(rect) != 4:
                raise ArenaError(f"rooms.{rname}", "must be a rectangle x0 y0 x1 y1")
            r = tuple(_number(v, f"rooms.{rname}[{k}]") for k, v in enumerate(rect))
            if not (r[0] < r[2] and r[1] < r[3]):
                raise ArenaError(f"rooms.{rname}", "needs x0 < x1 and y0 < y1")
            rooms.append((rname, r))
        starts_in = dict(self.starts) if not isinstance(self.starts, Mapping) else self.starts
        starts = []
        for label, cell in starts_in.items():
            if not isinstance(label, str) or not label:
                raise ArenaError("starts", f"label must be a non-empty string, got {label!r}")
            if isinstance(cell, str) or not isinstance(cell, Sequence) or len(cell) != 2:
                raise ArenaError(f"starts.{label}", "must be a cell (row, col)")
            rc = (int(cell[0]), int(cell[1]))
            if not (0 <= rc[0] < grid.shape[0] and 0 <= rc[1] < grid.shape[1]):
                raise ArenaError(f"starts.{label}", f"cell {rc} is outside the grid {grid.shape}")
            if grid[rc] == Terrain.WALL:
                raise ArenaError(f"starts.{label}", f"cell {rc} is a wall")
            starts.append((label, rc))
        if not isinstance(self.name, str):
            raise ArenaError("name", "must be a string")
        object.__setattr__(self, "grid", grid8)
        object.__setattr__(self, "levels", levels8)
        object.__setattr__(self, "cell_size", cs)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "rooms", tuple(sorted(rooms)))
        object.__setattr__(self, "starts", tuple(sorted(starts)))
        h = hashlib.sha256()
        h.update(repr((grid.shape, cs, origin, self.rooms, self.starts, self.name)).encode())
        h.update(grid8.tobytes())
        h.update(levels8.tobytes())
        object.__setattr__(self, "_digest", h.hexdigest())

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Arena) and self._digest == other._digest

    def __hash__(self) -> int:
        return hash(self._digest)

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape (rows, cols)."""
        return (int(self.grid.shape[0]), int(self.grid.shape[1]))

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """World bounds (x0, x1, y0, y1) in metres."""
        rows, cols = self.shape
        x0, y0 = self.origin
        return (x0, x0 + cols * self.cell_size, y0, y0 + rows * self.cell_size)

    def centres(self) -> FloatArray:
        """World coordinates (m) of all cell centres, shape (rows * cols, 2), row-major."""
        rows, cols = self.shape
        r, c = np.divmod(np.arange(rows * cols), cols)
        x = self.origin[0] + (c + 0.5) * self.cell_size
        y = self.origin[1] + (rows - 1 - r + 0.5) * self.cell_size
        return np.stack([x, y], axis=1)

    def cells_of(self, points: ArrayLike) -> NDArray[np.int64]:
        """Flat cell indices of points (k, 2|3) in metres (z ignored); ``ArenaError`` if outside."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, np.shape(points)[-1] if np.ndim(points) else 1)
        if p.shape[1] not in (2, 3):
            raise ArenaError("points", f"must be (k, 2) or (k, 3) coordinates, got shape {p.shape}")
        rows, cols = self.shape
        # outside before the integer cast: NaN or a huge coordinate would not cast cleanly
        with np.errstate(over="ignore", invalid="ignore"):  # inf/NaN land outside below
            fc = np.floor((p[:, 0] - self.origin[0]) / self.cell_size)
            fr = np.floor((p[:, 1] - self.origin[1]) / self.cell_size)
        out = ~((fc >= 0) & (fc < cols) & (fr >= 0) & (fr < rows))
        c = np.where(out, 0, fc).astype(np.int64)
        rb = np.where(out, 0, fr).astype(np.int64)
        if out.any():
            k = int(np.argmax(out))
            raise ArenaError(f"points[{k}]", f"{tuple(p[k])} is outside the arena {self.extent}")
        return np.asarray((rows - 1 - rb) * cols + c, dtype=np.int64)

    def start_xy(self, label: str) -> tuple[float, float]:
        """World coordinates of the centre of start cell ``label``."""
        starts = dict(self.starts)
        if label not in starts:
            raise ArenaError(f"starts.{label}", f"no such start (have {sorted(starts)})")
        r, c = starts[label]
        xy = self.centres()[r * self.shape[1] + c]
        return (float(xy[0]), float(xy[1]))


# ----------------------------------------------------------------------------- loading


Where = Callable[[int, int], str]


def _rows_to_grid(
    lines: Sequence[tuple[int, str]], where: Where
) -> tuple[list[list[int]], dict[str, tuple[int, int]]]:
    """Parse grid lines (line number, text); ``where(line, col0)`` names error positions."""
    grid: list[list[int]] = []
    starts: dict[str, tuple[int, int]] = {}
    width = len(lines[0][1]) if lines else 0
    for r, (ln, text) in enumerate(lines):
        if len(text) != width:
            raise ArenaError(where(ln, len(text)), f"row has {len(text)} cells, expected {width}")
        row = []
        for c, ch in enumerate(text):
            if ch in _FROM_CHAR:
                row.append(int(_FROM_CHAR[ch]))
            elif "A" <= ch <= "Z":
                if ch in starts:
                    raise ArenaError(where(ln, c), f"start {ch} appears twice")
                starts[ch] = (r, c)
                row.append(int(Terrain.FLAT))
            else:
                raise ArenaError(where(ln, c), f"unknown terrain character {ch!r}")
        grid.append(row)
    return grid, starts


def _levels(lines: Sequence[tuple[int, str]], shape: tuple[int, int], where: Where) -> list[list[int]]:
    if len(lines) != shape[0]:
        line = lines[-1][0] if lines else 0
        raise ArenaError(where(line, 0), f"levels has {len(lines)} rows, the grid {shape[0]}")
    out = []
    for ln, text in lines:
        if len(text) != shape[1]:
            raise ArenaError(where(ln, len(text)), f"levels row has {len(text)} cells, expected {shape[1]}")
        for c, ch in enumerate(text):
            if not ch.isdigit():
                raise ArenaError(where(ln, c), f"level must be a digit, got {ch!r}")
        out.append([int(ch) for ch in text])
    return out


def parse_arena(text: str, *, source: str = "arena") -> Arena:
    """Parse the text format (see the module docstring).

    Raises
    ------
    ArenaError
        Naming ``source:line:column`` and the problem.
    """

    def where(line: int, col: int) -> str:
        return f"{source}:{line}:{col + 1}"

    header: dict[str, Any] = {"name": Path(source).stem, "rooms": {}}
    section = "header"
    grid_lines: list[tuple[int, str]] = []
    level_lines: list[tuple[int, str]] = []
    for ln, raw in enumerate(io.StringIO(text), start=1):
        line = raw.rstrip("\r\n").rstrip()
        if line in ("grid:", "levels:"):
            if line == "levels:" and section != "grid":
                raise ArenaError(where(ln, 0), "levels: must follow the grid")
            if line == "grid:" and section != "header":
                raise ArenaError(where(ln, 0), "second grid: section")
            section = line[:-1]
            continue
        if section != "header":
            if line:
                (grid_lines if section == "grid" else level_lines).append((ln, line))
            continue
        body = line.split(";", 1)[0].strip()
        if not body:
            continue
        key, sep, value = body.partition(":")
        if not sep:
            raise ArenaError(where(ln, 0), f"expected 'key: value', got {body!r}")
        key, value = key.strip(), value.strip()
        col = raw.index(":") + 2
        words = value.split()
        try:
            if key == "name":
                header["name"] = value
            elif key == "cell":
                header["cell_size"] = float(value)
            elif key == "origin":
                if len(words) != 2:
                    raise ValueError("needs two numbers x y")
                header["origin"] = (float(words[0]), float(words[1]))
            elif key.startswith("room ") and key[5:].strip():
                if len(words) != 4:
                    raise ValueError("a room needs four numbers x0 y0 x1 y1")
                header["rooms"][key[5:].strip()] = [float(w) for w in words]
            else:
                raise ArenaError(where(ln, 0), f"unknown header field {key!r}")
        except ArenaError:
            raise
        except ValueError as exc:
            msg = str(exc) if "needs" in str(exc) else f"bad number in {value!r}"
            raise ArenaError(where(ln, col) + f" {key}", msg) from None
    if "cell_size" not in header:
        raise ArenaError(f"{source} cell", "header field 'cell: SIZE' is required")
    if not grid_lines:
        raise ArenaError(f"{source} grid", "a 'grid:' section with at least one row is required")
    grid, starts = _rows_to_grid(grid_lines, where)
    levels = _levels(level_lines, (len(grid), len(grid[0])), where) if level_lines else None
    try:
        return Arena(grid=grid, levels=levels, starts=starts, **header)
    except ArenaError as exc:
        raise ArenaError(f"{source} {exc.field}", exc.problem) from None


_JSON_KEYS = {"name", "cell_size", "origin", "rooms", "grid", "levels"}


def arena_from_dict(data: Any, *, source: str = "arena") -> Arena:
    """Build an arena from its JSON object; errors name the field (``grid[2]``, ``levels[1]``...)."""
    if not isinstance(data, Mapping):
        raise ArenaError(source, "must be a JSON object")
    extra = sorted(set(data) - _JSON_KEYS)
    if extra:
        raise ArenaError(extra[0], "unknown field")
    for key in ("cell_size", "grid"):
        if key not in data:
            raise ArenaError(key, "is required")
    for key in ("grid", "levels"):
        rows = data.get(key)
        if key in data and (not isinstance(rows, list) or not all(isinstance(r, str) for r in rows)):
            raise ArenaError(key, "must be a list of strings")
    lines = list(enumerate(data["grid"]))
    if not lines:
        raise ArenaError("grid", "needs at least one row")
    grid, starts = _rows_to_grid(lines, lambda r, c: f"grid[{r}][{c}]")
    levels = None
    if data.get("levels") is not None:
        shape = (len(grid), len(grid[0]))
        levels = _levels(list(enumerate(data["levels"])), shape, lambda r, c: f"levels[{r}][{c}]")
    origin = data.get("origin", [0.0, 0.0])
    if not isinstance(origin, list) or len(origin) != 2:
        raise ArenaError("origin", f"must be a list of two numbers x y, got {origin!r:.40}")
    rooms = data.get("rooms", {})
    if not isinstance(rooms, Mapping):
        raise ArenaError("rooms", "must be an object of name: [x0, y0, x1, y1]")
    return Arena(
        grid=grid,
        cell_size=data["cell_size"],
        rooms=rooms,
        starts=starts,
        levels=levels,
        origin=tuple(origin),
        name=data.get("name", Path(source).stem),
    )


def arena_to_dict(arena: Arena) -> dict[str, Any]:
    """The JSON object of an arena (start letters written into ``grid``)."""
    chars = np.array([_CHARS[t] for t in Terrain])[arena.grid.astype(np.int64)]
    for label, (r, c) in arena.starts:
        chars[r, c] = label if len(label) == 1 else chars[r, c]
    return {
        "name": arena.name,
        "cell_size": arena.cell_size,
        "origin": list(arena.origin),
        "rooms": {n: list(r) for n, r in arena.rooms},
        "grid": ["".join(row) for row in chars],
        "levels": ["".join(str(v) for v in row) for row in arena.levels.tolist()],
    }


def load_arena(path: str | Path) -> Arena:
    """Read an arena file: JSON if it ends in ``.json``, else the text format."""
    p = Path(path)
    from tasking.jsonfile import MAX_BYTES, read_json

    if p.suffix.lower() == ".json":
        return arena_from_dict(read_json(p, ArenaError), source=str(p))
    try:
        if p.stat().st_size > MAX_BYTES:
            raise ArenaError(str(p), f"is larger than {MAX_BYTES // (1024 * 1024)} MiB")
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ArenaError(str(p), f"cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        raise ArenaError(str(p), f"is not UTF-8 text (byte {exc.start})") from None
    except ValueError:  # a NUL byte in the path
        raise ArenaError(repr(str(p)), "is not a valid file name") from None
    return parse_arena(text, source=str(p))
