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
mission metrics.  :func:`run_sim` runs a supervised mission on it (any
allocator, re-planning on state changes, supervisors from
:mod:`tasking.sim.supervisors`); :func:`load_scenario` reads a scenario file.
"""

from __future__ import annotations

from tasking.sim.faults import Fault, RobotLost, RobotStuck, SensorFailure
from tasking.sim.runner import SimResult, SimStep, run_sim
from tasking.sim.scenario import PlannerSpec, Scenario, load_scenario, scenario_from_dict
from tasking.sim.simulator import START, Metrics, RobotState, SimState, Simulator
from tasking.sim.supervisors import (
    CorrectVictimPositions,
    ExploreUnseenRooms,
    ScriptedSupervisor,
    ScriptItem,
    SupervisionAgent,
    Supervisor,
    SupervisorRule,
    script_from_json,
)
from tasking.sim.world import TASK_TYPES, HiddenVictim, SimConfig, SimError, SimRobot, World

__all__ = [
    "START",
    "TASK_TYPES",
    "CorrectVictimPositions",
    "ExploreUnseenRooms",
    "Fault",
    "HiddenVictim",
    "Metrics",
    "PlannerSpec",
    "RobotLost",
    "RobotState",
    "RobotStuck",
    "Scenario",
    "ScriptItem",
    "ScriptedSupervisor",
    "SensorFailure",
    "SimConfig",
    "SimError",
    "SimResult",
    "SimRobot",
    "SimState",
    "SimStep",
    "Simulator",
    "SupervisionAgent",
    "Supervisor",
    "SupervisorRule",
    "World",
    "load_scenario",
    "run_sim",
    "scenario_from_dict",
    "script_from_json",
]
