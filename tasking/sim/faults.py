"""Injectable faults: a sensor failure, a robot stuck for a while, a robot lost."""

from __future__ import annotations

from dataclasses import dataclass

from tasking.sim.world import SimError, _number

__all__ = ["Fault", "RobotLost", "RobotStuck", "SensorFailure"]


def _check(fault: SensorFailure | RobotStuck | RobotLost) -> None:
    kind = type(fault).__name__
    if not isinstance(fault.robot, str) or not fault.robot.strip():
        raise SimError(f"{kind}.robot", f"must be a non-empty string, got {fault.robot!r}")
    object.__setattr__(fault, "time", _number(fault.time, f"{kind}.time"))


@dataclass(frozen=True)
class SensorFailure:
    """From ``time`` on, ``robot`` detects no victims and sees no cells (explorations reveal nothing).

    The failure is silent: no event reports it.
    """

    time: float
    robot: str

    def __post_init__(self) -> None:
        _check(self)


@dataclass(frozen=True)
class RobotStuck:
    """``robot`` cannot move (nor progress its service) from ``time`` for ``duration`` seconds.

    Emits a ``robot.stuck`` warning at ``time``.
    """

    time: float
    robot: str
    duration: float

    def __post_init__(self) -> None:
        _check(self)
        object.__setattr__(self, "duration", _number(self.duration, "RobotStuck.duration", strict=True))


@dataclass(frozen=True)
class RobotLost:
    """``robot`` stops forever at ``time``: no motion, no task progress, no sign of life, no events."""

    time: float
    robot: str

    def __post_init__(self) -> None:
        _check(self)


Fault = SensorFailure | RobotStuck | RobotLost
"""Any injectable fault."""
