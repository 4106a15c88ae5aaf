"""A kinematic, deterministic mission simulator on terrain arenas.

A :class:`World` (an :class:`~tasking.arena.Arena`, :class:`SimRobot` s,
``explore`` / ``victim`` :class:`~tasking.instance.Task` s and
:class:`HiddenVictim` s) runs in a :class:`Simulator`: robots get routes with
:meth:`Simulator.assign`, follow terrain-aware paths, execute tasks with
their service times, reveal victims (5.3.4) and emit
:class:`~tasking.events.Event` s; faults (:class:`SensorFailure`,
:class:`RobotStuck`, :class:`RobotLost`) are injected at their times.
:meth:`Simulator.state` and :meth:`Simulator.remaining_instance` give the
snapshot and the re-planning instance, :meth:`Simulator.metrics` the
mission metrics.
"""

from __future__ import annotations

from tasking.sim.faults import Fault, RobotLost, RobotStuck, SensorFailure
from tasking.sim.simulator import START, Metrics, RobotState, SimState, Simulator
from tasking.sim.world import TASK_TYPES, HiddenVictim, SimConfig, SimError, SimRobot, World

__all__ = [
    "START",
    "TASK_TYPES",
    "Fault",
    "HiddenVictim",
    "Metrics",
    "RobotLost",
    "RobotState",
    "RobotStuck",
    "SensorFailure",
    "SimConfig",
    "SimError",
    "SimRobot",
    "SimState",
    "Simulator",
    "World",
]
