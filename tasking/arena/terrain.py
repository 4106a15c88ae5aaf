"""Terrain classes and robot types with their per-terrain speed and landing tables."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np

from tasking.instance import InstanceError

__all__ = ["SPEED_TABLE", "TRACKED", "UAV", "UAV_LANDING", "WHEELED", "ArenaError", "RobotType", "Terrain"]


class ArenaError(InstanceError):
    """Invalid arena data; ``field`` names the line/column or JSON field."""


class Terrain(IntEnum):
    """Terrain class of a cell; the value is the code stored in :attr:`Arena.grid`."""

    FLAT = 0
    RAMP = 1
    STEEP_RAMP = 2
    STAIRS = 3
    LIGHT_STEPFIELD = 4
    HEAVY_STEPFIELD = 5
    WALL = 6

    @property
    def char(self) -> str:
        """The character of this terrain in the text format."""
        return _CHARS[self]


_CHARS = {
    Terrain.FLAT: ".",
    Terrain.RAMP: "/",
    Terrain.STEEP_RAMP: "^",
    Terrain.STAIRS: "s",
    Terrain.LIGHT_STEPFIELD: "l",
    Terrain.HEAVY_STEPFIELD: "h",
    Terrain.WALL: "#",
}
_FROM_CHAR = {c: t for t, c in _CHARS.items()}
_CONNECTORS = np.array([t in (Terrain.RAMP, Terrain.STEEP_RAMP, Terrain.STAIRS) for t in Terrain])
_NT = len(Terrain)


def _terrain_table(
    value: Mapping[Any, float] | Sequence[float], name: str, *, allow_inf: bool
) -> tuple[float, ...]:
    """Normalise a per-terrain table (mapping by Terrain/name, or a sequence in enum order)."""
    if isinstance(value, Mapping):
        out = [math.nan] * _NT
        for key, v in value.items():
            try:
                t = key if isinstance(key, Terrain) else Terrain[str(key).upper()]
            except KeyError:
                raise ArenaError(f"{name}.{key}", "is no terrain class") from None
            out[t] = v
        missing = [t.name.lower() for t in Terrain if isinstance(out[t], float) and math.isnan(out[t])]
        if missing:
            raise ArenaError(f"{name}.{missing[0]}", "is missing")
        items: Sequence[Any] = out
    else:
        items = value
        if isinstance(items, str) or not isinstance(items, Sequence) or len(items) != _NT:
            raise ArenaError(name, f"needs {_NT} entries, one per terrain class")
    table = []
    for t, v in zip(Terrain, items, strict=True):
        where = f"{name}.{t.name.lower()}"
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ArenaError(where, f"must be a number, got {v!r}")
        f = float(v)
        if math.isnan(f) or f < 0 or (math.isinf(f) and not allow_inf):
            raise ArenaError(where, f"must be {'>= 0' if allow_inf else 'finite and >= 0'}, got {f:g}")
        table.append(f)
    return tuple(table)


@dataclass(frozen=True)
class RobotType:
    """A kind of robot and its terrain table.

    Parameters
    ----------
    name : str
        Type name; becomes :attr:`tasking.instance.Robot.type`.
    speeds : mapping Terrain (or its name) -> float, or sequence in Terrain order
        Travel speed (m/s) on each terrain; 0 = impassable.  Stored as a tuple.
    flies : bool
        Flying robots ignore levels (ground robots change level only through
        stairs or ramps).
    landing : mapping or sequence like ``speeds``, optional
        Time (s) to land on each terrain, ``inf`` = cannot land.  A robot that
        flies must land to supply a victim; default all 0.
    """

    name: str
    speeds: Any
    flies: bool = False
    landing: Any = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ArenaError("robot_type.name", f"must be a non-empty string, got {self.name!r}")
        speeds = _terrain_table(self.speeds, f"robot_type {self.name}.speeds", allow_inf=False)
        object.__setattr__(self, "speeds", speeds)
        if not isinstance(self.flies, bool):
            raise ArenaError(f"robot_type {self.name}.flies", "must be true or false")
        landing = (0.0,) * _NT if self.landing is None else self.landing
        object.__setattr__(
            self, "landing", _terrain_table(landing, f"robot_type {self.name}.landing", allow_inf=True)
        )

    def speed(self, terrain: Terrain) -> float:
        """Speed on ``terrain`` (0 = impassable)."""
        return float(self.speeds[terrain])

    def with_speeds(self, name: str | None = None, **speeds: float) -> RobotType:
        """A copy with some speeds overridden by terrain name, e.g. ``with_speeds(stairs=0.2)``."""
        table = {t.name.lower(): v for t, v in zip(Terrain, self.speeds, strict=True)}
        for key, v in speeds.items():
            if key not in table:
                raise ArenaError(f"robot_type {self.name}.speeds.{key}", "is no terrain class")
            table[key] = v
        return RobotType(name or self.name, table, flies=self.flies, landing=self.landing)

    @property
    def max_speed(self) -> float:
        """The fastest speed over all terrains."""
        return float(max(self.speeds))


SPEED_TABLE: dict[str, dict[str, float]] = {
    #          flat  ramp  steep stairs light heavy wall
    "wheeled": dict(zip([t.name.lower() for t in Terrain], [1.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0], strict=True)),
    "tracked": dict(
        zip([t.name.lower() for t in Terrain], [0.4, 0.3, 0.15, 0.1, 0.2, 0.1, 0.0], strict=True)
    ),
    "uav": dict(zip([t.name.lower() for t in Terrain], [1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 0.0], strict=True)),
}
"""Default speeds (m/s) per robot type and terrain; 0 = impassable."""
UAV_LANDING: dict[str, float] = dict(
    zip([t.name.lower() for t in Terrain], [2.0, 4.0, math.inf, math.inf, 15.0, 30.0, math.inf], strict=True)
)
"""Default UAV landing times (s): impossible on stairs and steep ramps, slow on stepfields."""

WHEELED = RobotType("wheeled", SPEED_TABLE["wheeled"])
TRACKED = RobotType("tracked", SPEED_TABLE["tracked"])
UAV = RobotType("uav", SPEED_TABLE["uav"], flies=True, landing=UAV_LANDING)


def _number(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ArenaError(name, f"must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ArenaError(name, "must be finite")
    if abs(v) > _LIMIT:  # the documented range of arena numbers (tasking.ranges, README)
        raise ArenaError(name, f"must be within +-{_LIMIT:g}, got {v:g}")
    return v


_LIMIT = 1e6
