"""The simulator's per-step plan check reports what it finds (issue 19, mutation 2).

`SimResult.invalid_steps == ()` in the mission tests cannot tell a working check from no check;
here a planner and an allocator that hand out bad plans must be caught, through `run_sim` only.
Also `tasking sim --sync/--async/--no-supervisor` and the stalled exit code 3.
"""

from __future__ import annotations

import json
from collections.abc import Collection
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import strict_json

from tasking.allocation.allocators import Assignment
from tasking.arena import TRACKED, WHEELED, parse_arena
from tasking.cli import main
from tasking.commands import Forbid
from tasking.instance import Instance, Task
from tasking.plan import Plan
from tasking.planning.backends import SolveOptions
from tasking.planning.milp import Planner
from tasking.sim import SimConfig, SimRobot, World, run_sim

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "instances" / "scenarios"

HALL = """\
cell: 1
room west: 0 0 6 6
grid:
#######
#A....#
#.....#
#B....#
#######
"""
CFG = SimConfig(delta_l=0.4, delta_v=0.6)


def world() -> World:
    tasks = [
        Task("e1", "explore", location=(1.5, 3.5), service_time=1.0, revenue=50),
        Task("e2", "explore", location=(4.5, 1.5), service_time=1.0, revenue=50),
    ]
    return World(parse_arena(HALL), [SimRobot("w", WHEELED, "A"), SimRobot("t", TRACKED, "B")], tasks, ())


def ticks() -> Any:
    t = [0.0]

    def tick() -> float:
        t[0] += 0.001
        return t[0]

    return tick


@dataclass(frozen=True)
class FirstTaskToFirstRobot:
    """An allocator that ignores the costs (and so the supervisor's forbids)."""

    name: str = "stubborn"

    def allocate(self, costs: Any) -> Assignment:
        n, m = np.shape(costs)
        tasks = np.full(n, -1, dtype=np.int64)
        if m:
            tasks[0] = 0
        return Assignment(tasks)


@dataclass(frozen=True)
class MisreportingPlanner(Planner):
    """A planner whose plans report an objective 100 lower than their routes give."""

    def solve(  # type: ignore[override]
        self,
        instance: Instance,
        horizon: int | None = None,
        commands: Any = None,
        done: Collection[str] = (),
        **kwargs: Any,
    ) -> Plan:
        plan = super().solve(instance, horizon, commands, done, **kwargs)
        return replace(plan, objective=plan.objective - 100.0)


def test_an_allocation_breaking_a_hard_forbid_is_reported():
    forbid = Forbid(robots=("w",), tasks=("e1",))
    res = run_sim(world(), allocator=FirstTaskToFirstRobot(), commands=[forbid], config=CFG, clock=ticks())
    bad = res.invalid_steps
    assert bad, "the hard-command check never reported"
    assert bad[0].routes["w"] == ("e1",)
    assert any("e1" in v for v in bad[0].violations), bad[0].violations
    assert res.to_dict()["invalid_plans"] == len(bad)
    # the same allocator without the forbid breaks nothing
    ok = run_sim(world(), allocator=FirstTaskToFirstRobot(), config=CFG, clock=ticks())
    assert ok.steps and ok.invalid_steps == ()


def test_a_plan_with_a_wrong_objective_is_reported():
    planner = MisreportingPlanner(backend="highs", options=SolveOptions(time_limit=20))
    res = run_sim(world(), planner=planner, horizon=2, config=CFG, clock=ticks())
    assert res.steps and len(res.invalid_steps) == sum(1 for s in res.steps if any(s.routes.values()))
    assert all(any(v.startswith("objective: reported") for v in s.violations) for s in res.invalid_steps)
    honest = run_sim(world(), planner=Planner(backend="highs"), horizon=2, config=CFG, clock=ticks())
    assert honest.finished == "complete" and honest.invalid_steps == ()


def _sim(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict[str, Any]]:
    rc = main(["sim", *argv, "--json"])
    return rc, strict_json(capsys.readouterr().out)


def test_sim_sync_replans_only_when_every_robot_is_done(capsys):
    scen = str(SCEN / "robocup2009.json")
    rc_s, sync = _sim(capsys, scen, "--horizon", "2", "--sync", "--time-limit", "20")
    rc_a, asyn = _sim(capsys, scen, "--horizon", "2", "--async", "--time-limit", "20")
    assert rc_s == 0 and rc_a == 0
    assert sync["finished"] == asyn["finished"] == "complete"
    assert sync["invalid_plans"] == asyn["invalid_plans"] == 0
    # async re-plans whenever one robot runs out of work, sync waits for all: fewer plans
    assert sync["replans"] < asyn["replans"]
    assert sync["mission_time"] != asyn["mission_time"]


def test_sim_no_supervisor_drops_the_scenarios_supervisor(capsys, tmp_path):
    scen = str(SCEN / "robocup2009_supervised.json")
    rc, sup = _sim(capsys, scen, "--allocator", "hungarian")
    rc2, auto = _sim(capsys, scen, "--allocator", "hungarian", "--no-supervisor")
    assert rc == rc2 == 0
    assert sup["commands"] and auto["commands"] == []
    assert sup["routes"] != auto["routes"]
    # a scenario whose supervisor is a script: --no-supervisor drops the script too
    data = json.loads((SCEN / "robocup2009.json").read_text())
    data["arena"] = str(SCEN / data["arena"])
    data["tasks"] = str(SCEN / data["tasks"])
    forbid = {"kind": "forbid", "robots": ["uav"], "tasks": ["19", "12"]}
    data["script"] = [{"at": 0.5, "command": forbid}]
    scripted = tmp_path / "scripted.json"
    scripted.write_text(json.dumps(data))
    rc, sup = _sim(capsys, str(scripted), "--allocator", "hungarian")
    rc2, auto = _sim(capsys, str(scripted), "--allocator", "hungarian", "--no-supervisor")
    assert rc == rc2 == 0
    assert sup["commands"] == ["#0 forbid uav from tasks 19, 12"] and auto["commands"] == []
    assert sup["routes"] != auto["routes"]


def test_a_stalled_sim_exits_3(capsys, tmp_path):
    # every task forbidden to every robot: the mission stalls with tasks left
    cmds = tmp_path / "c.json"
    cmds.write_text('[{"kind": "forbid"}]')
    rc, out = _sim(capsys, str(SCEN / "robocup2009.json"), "--allocator", "greedy", "--commands", str(cmds))
    assert out["finished"] == "stalled" and out["remaining"] and rc == 3
