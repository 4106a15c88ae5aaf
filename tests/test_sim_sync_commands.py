"""A supervisor's command during a synchronous (whole-plan) mission takes effect at once."""

from __future__ import annotations

from tasking.commands import Forbid
from tasking.planning.milp import Planner
from tasking.sim import SimResult, load_scenario, run_sim
from tasking.sim.supervisors import ScriptedSupervisor, ScriptItem

SCENARIO = "instances/scenarios/robocup2009.json"


def _run(forbid_at: float | None) -> SimResult:
    sc = load_scenario(SCENARIO)
    sups: list[ScriptedSupervisor] = []
    if forbid_at is not None:
        forbid = Forbid(robots=("tracked",), tasks=("16",))
        sups = [ScriptedSupervisor([ScriptItem(command=forbid, at=forbid_at)])]
    return run_sim(sc.world, planner=Planner(), horizon=2, sync=True, supervisors=sups, until=400)


def test_without_the_command_tracked_does_16_in_its_first_whole_plan() -> None:
    res = _run(None)
    first = res.steps[0]
    assert "16" in first.routes["tracked"]
    assert "16" in res.executed["tracked"]


def test_a_forbid_on_a_planned_task_replans_at_once_in_sync_mode() -> None:
    res = _run(1.0)
    steps = res.steps
    assert [s.trigger for s in steps[:2]] == ["start", "command"]
    assert steps[1].time == 1.0
    assert "16" not in steps[1].routes["tracked"]
    assert "16" not in res.executed["tracked"]
    assert "16" in {t for r in res.executed.values() for t in r}
    assert res.invalid_steps == ()
