"""The heterogeneous RoboCup-2009 scenarios of thesis 7.4.2 (instances/robocup2009*.json)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from tasking.commands import Assign, load_commands
from tasking.instance import Instance
from tasking.io import load_instance
from tasking.planning.mission import MissionResult, run_mission

INSTANCES = Path(__file__).resolve().parent.parent / "instances"
SUPERVISOR = INSTANCES / "commands" / "robocup2009_supervisor.json"
FAR = [str(k) for k in range(1, 10)]
NAMES = ["robocup2009", "robocup2009_deadline14", "robocup2009_deadline3_14"]


def _generator() -> ModuleType:
    spec = importlib.util.spec_from_file_location(
        "make_arena_scenarios", INSTANCES / "make_arena_scenarios.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def base() -> Instance:
    return load_instance(INSTANCES / "robocup2009.json")


@pytest.fixture(scope="module")
def missions(base: Instance) -> dict[str, MissionResult]:
    """Autonomous and supervised missions at p = 1."""
    commands = load_commands(SUPERVISOR)
    return {
        "auto": run_mission(base, horizon=1),
        "sup": run_mission(base, horizon=1, commands=commands),
    }


def _column(inst: Instance, robot: str, task: str) -> np.ndarray:
    """Costs of every move of ``robot`` into ``task`` (from its start and from every task)."""
    return np.asarray(inst.costs[inst.robot_index(robot), :, inst.task_index(task)])


def test_generator_reproduces_committed_files() -> None:
    for fname, text in _generator().outputs().items():
        assert (INSTANCES / fname).read_text(encoding="utf-8") == text, fname


def test_layout(base: Instance) -> None:
    assert [t.id for t in base.tasks] == [str(k) for k in range(1, 21)]
    assert {t.type for t in base.tasks} == {"explore"}
    assert [(r.id, r.type) for r in base.robots] == [
        ("wheeled", "wheeled"),
        ("tracked", "tracked"),
        ("uav", "uav"),
    ]
    assert base.horizon == 4
    for t in base.tasks:
        assert t.location is not None
        if t.id in FAR:
            assert 19.0 < t.location[0] < 30.0  # beyond the stepfields (x 11..19)
        elif t.id == "14":
            assert t.location[0] < 11.0 and 12.0 < t.location[1] < 20.0  # second level
        else:
            assert t.location[0] < 11.0 and t.location[1] < 8.0  # start area


def test_wheeled_cannot_reach_far_side_or_second_level(base: Instance) -> None:
    near = [t.id for t in base.tasks if t.id not in FAR and t.id != "14"]
    rows = [0, *(1 + base.task_index(t) for t in near)]  # its start and every task it can reach
    for task in [*FAR, "14"]:
        assert np.all(np.isinf(_column(base, "wheeled", task)[rows])), task
    for task in near:
        assert math.isfinite(_column(base, "wheeled", task)[0]), task


def test_uav_and_tracked_reach_everything(base: Instance) -> None:
    for robot in ("uav", "tracked"):
        k = base.robot_index(robot)
        assert np.isfinite(np.asarray(base.costs[k])[~np.eye(base.m + 1, base.m, -1, dtype=bool)]).all()
    # the tracked robot is far slower across the stepfields and up to the second level
    for task in [*FAR, "14"]:
        assert _column(base, "tracked", task)[0] > 3 * _column(base, "uav", task)[0]


@pytest.mark.parametrize(
    ("name", "deadlines"),
    [("robocup2009_deadline14", {"14": 25.0}), ("robocup2009_deadline3_14", {"3": 40.0, "14": 25.0})],
)
def test_deadlines_only_the_uav_can_meet(name: str, deadlines: dict[str, float]) -> None:
    inst = load_instance(INSTANCES / f"{name}.json")
    assert {t.id: t.t_max for t in inst.tasks if math.isfinite(t.t_max)} == deadlines
    for task, t_max in deadlines.items():
        j = inst.task_index(task)
        earliest = {r.id: float(inst.times[i, 0, j]) for i, r in enumerate(inst.robots)}
        assert earliest["uav"] < t_max < earliest["tracked"]
        assert math.isinf(earliest["wheeled"])


def test_variants_share_the_matrices(base: Instance) -> None:
    for name in NAMES[1:]:
        inst = load_instance(INSTANCES / f"{name}.json")
        assert np.array_equal(inst.costs, base.costs)
        assert [t.location for t in inst.tasks] == [t.location for t in base.tasks]


def test_supervisor_file() -> None:
    assert load_commands(SUPERVISOR) == [Assign(task="7", robot="uav")]


def test_autonomous_mission_completes_every_reachable_task(
    base: Instance, missions: dict[str, MissionResult]
) -> None:
    reachable = {
        t.id for t in base.tasks if any(math.isfinite(_column(base, r.id, t.id)[0]) for r in base.robots)
    }
    assert reachable == {t.id for t in base.tasks}
    for result in missions.values():
        assert result.status == "complete"
        assert not result.remaining
        assert sorted(t for ts in result.routes.values() for t in ts) == sorted(reachable)
    # autonomously, the UAV first takes start-area tasks away from the ground robots
    assert missions["auto"].routes["uav"][0] not in FAR


def test_supervised_uav_starts_with_7_and_mission_is_faster(missions: dict[str, MissionResult]) -> None:
    auto, sup = missions["auto"], missions["sup"]
    assert sup.routes["uav"][0] == "7"
    assert set(sup.routes["uav"]) >= set(FAR)  # the UAV alone covers the far side
    assert sup.mission_time < 0.9 * auto.mission_time  # 73.9 s against 89.2 s
    assert sup.travel_cost < auto.travel_cost
