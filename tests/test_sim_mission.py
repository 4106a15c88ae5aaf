import json
import math
from pathlib import Path

import pytest
from conftest import strict_json

from tasking.arena import TRACKED, UAV, WHEELED, parse_arena
from tasking.cli import main
from tasking.commands import AddTask, Assign, DeleteTask, Forbid
from tasking.events.replay import read_stream
from tasking.instance import Task
from tasking.planning.backends import SolveOptions
from tasking.planning.milp import Planner
from tasking.sim import (
    CorrectVictimPositions,
    ExploreUnseenRooms,
    HiddenVictim,
    RobotLost,
    RobotStuck,
    ScriptedSupervisor,
    ScriptItem,
    SimConfig,
    SimError,
    SimRobot,
    SupervisionAgent,
    World,
    load_scenario,
    run_sim,
    scenario_from_dict,
)

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "instances" / "scenarios"

HALL = """\
cell: 1
room west: 0 0 6 6
room east: 7 0 13 6
grid:
##############
#A.....#.....#
#......#.....#
#......#.....#
#............#
#B...........#
##############
"""
# rows are y = 5..0 from the top; the wall at x 7..8 has a door in the two lowest rows


def clock():
    t = [0.0]

    def tick() -> float:
        t[0] += 0.001
        return t[0]

    return tick


def hall_world(victims=()):
    arena = parse_arena(HALL)
    robots = [SimRobot("w", WHEELED, "A"), SimRobot("t", TRACKED, "B")]
    tasks = [
        Task("e1", "explore", location=(2.5, 4.5), service_time=1.0, revenue=50),
        Task("e2", "explore", location=(5.5, 1.5), service_time=1.0, revenue=50),
        Task("e3", "explore", location=(10.5, 4.5), service_time=1.0, revenue=50),
        Task("e4", "explore", location=(11.5, 1.5), service_time=1.0, revenue=50),
        Task("v1", "victim", location=(1.5, 3.5), service_time=2.0, revenue=50),
    ]
    return World(arena, robots, tasks, victims)


CFG = SimConfig(delta_l=0.4, delta_v=0.6, revisit_interval=5.0, victim_service_time=2.0)
MILP = Planner(backend="highs", options=SolveOptions(time_limit=20))


@pytest.mark.parametrize("method", ["greedy", "hungarian", "auction", "milp"])
def test_mission_completes_and_every_executed_plan_validates(method):
    kw = dict(planner=MILP, horizon=2) if method == "milp" else dict(allocator=method)
    res = run_sim(hall_world(), config=CFG, clock=clock(), **kw)
    assert res.finished == "complete"
    assert res.metrics.tasks_done == 5 and not res.remaining
    assert res.steps and res.invalid_steps == ()
    done = sorted(t for r in res.executed.values() for t in r)
    assert done == ["e1", "e2", "e3", "e4", "v1"]
    # the metrics are the simulator's: travel cost = time spent moving
    assert res.travel_cost == pytest.approx(sum(res.metrics.travel_time.values()))
    assert res.to_dict()["tasks_done"] == 5


@pytest.mark.parametrize("method", ["greedy", "milp"])
def test_deterministic_for_a_seed(method):
    kw = dict(planner=MILP, horizon=2) if method == "milp" else dict(allocator=method)
    cfg = SimConfig(random_victims=2, revisit_interval=5.0, victim_position_error=0.7)

    def go(seed):
        r = run_sim(hall_world(), config=cfg, seed=seed, clock=clock(), **kw)
        return r.to_dict(), [(e.type, e.time, e.robot, dict(e.params)) for e in r.events]

    assert go(3) == go(3)
    assert go(3)[1] != go(4)[1]


@pytest.mark.parametrize("method", ["greedy", "hungarian", "auction", "milp"])
def test_forbidden_type_is_never_executed_by_that_robot(method):
    kw = dict(planner=MILP, horizon=3) if method == "milp" else dict(allocator=method)
    auto = run_sim(hall_world(), config=CFG, clock=clock(), **kw)
    forbid = Forbid(robots=("w",), task_types=("explore",))
    sup = run_sim(hall_world(), config=CFG, clock=clock(), commands=[forbid], **kw)
    explores = {"e1", "e2", "e3", "e4"}
    assert explores & set(auto.executed["w"])  # autonomously the fast robot explores
    assert not explores & set(sup.executed["w"]) and explores <= set(sup.executed["t"])
    assert sup.finished == "complete" and sup.invalid_steps == ()
    assert all(not explores & set(step.routes.get("w", ())) for step in sup.steps)


def test_assign_command_changes_the_first_schedule():
    auto = run_sim(hall_world(), config=CFG, planner=MILP, horizon=2, clock=clock())
    assert "e3" not in auto.steps[0].routes["t"]  # the slow robot is not sent to the far room
    cmd = Assign(task="e3", robot="t", within_first=1)
    sup = run_sim(hall_world(), config=CFG, planner=MILP, horizon=2, clock=clock(), commands=[cmd])
    assert sup.steps[0].routes["t"][0] == "e3" and sup.executed["t"][0] == "e3"
    assert sup.invalid_steps == ()


def test_scripted_commands_at_times_and_on_events_with_templates():
    world = hall_world(victims=[HiddenVictim("e3")])
    script = ScriptedSupervisor(
        [
            ScriptItem(AddTask(task=Task("x1", "explore", location=(12.5, 4.5), service_time=1.0)), at=3.0),
            ScriptItem(Assign(task="{task}", robot="t"), on="victim.found", delay=1.0),
            ScriptItem(DeleteTask(task="e1"), at=0.0),
        ]
    )
    res = run_sim(world, config=CFG, allocator="greedy", supervisors=[script], clock=clock())
    assert res.commands[0].endswith("delete task e1")
    assert any("add task x1" in c for c in res.commands)
    found = [e for e in res.events if e.type == "victim.found"]
    assert len(found) == 1
    vid = str(found[0].params["task"])
    assert vid in res.executed["t"]  # the templated assignment went to the tracked robot
    assert "x1" in {t for r in res.executed.values() for t in r}
    assert "e1" not in {t for r in res.executed.values() for t in r}
    assert res.finished == "complete" and res.invalid_steps == ()


def test_rejected_supervisor_input_is_reported_not_lost():
    script = ScriptedSupervisor([ScriptItem(DeleteTask(task="nope"), at=1.0)])
    res = run_sim(hall_world(), config=CFG, supervisors=[script], clock=clock())
    assert len(res.rejected) == 1 and "nope" in res.rejected[0]


def test_victim_position_correction_lets_the_robot_supply_it():
    world = World(
        parse_arena(HALL),
        [SimRobot("w", WHEELED, "A")],
        [Task("e1", "explore", location=(3.5, 0.5), service_time=1.0, revenue=50)],
        [HiddenVictim(location=(2.5, 2.5))],
    )
    cfg = SimConfig(delta_v=0.6, revisit_interval=5.0, victim_position_error=2.0, sign_of_life_period=5.0)
    plain = [run_sim(world, config=cfg, seed=s, clock=clock()) for s in range(6)]
    agent = [
        run_sim(
            world,
            config=cfg,
            seed=s,
            clock=clock(),
            supervisors=[SupervisionAgent([CorrectVictimPositions(delay=1.0)])],
        )
        for s in range(6)
    ]
    for a, b in zip(plain, agent, strict=True):
        assert a.metrics.victims_found == b.metrics.victims_found == 1  # seen on the way (free-standing)
        assert b.metrics.victims_supplied == 1
    assert sum(a.metrics.victims_supplied for a in plain) < 6  # some modelled positions were too far off
    assert any(e.type == "victim.missed" for a in plain for e in a.events)


def test_explore_unseen_rooms_adds_tasks_and_raises_coverage():
    world = World(
        parse_arena(HALL),
        [SimRobot("w", WHEELED, "A", sensor_radius=1.0)],
        [Task("e1", "explore", location=(2.5, 3.5), service_time=1.0, revenue=50)],
        [HiddenVictim(location=(11.5, 4.5))],
    )
    plain = run_sim(world, config=CFG, clock=clock(), until=200)
    agent = SupervisionAgent([ExploreUnseenRooms(period=5.0, threshold=0.6)])
    sup = run_sim(world, config=CFG, clock=clock(), until=200, supervisors=[agent])
    assert any("sup-east" in c for c in sup.commands)
    assert sup.metrics.coverage > plain.metrics.coverage
    assert (plain.metrics.victims_found, sup.metrics.victims_found) == (0, 1)
    assert sup.invalid_steps == ()


@pytest.mark.parametrize("method", ["greedy", "milp"])
def test_stuck_and_lost_robots_are_planned_around(method):
    kw = dict(planner=MILP, horizon=3) if method == "milp" else dict(allocator=method)
    faults = [RobotLost(time=0.5, robot="w")]
    res = run_sim(hall_world(), config=CFG, faults=faults, clock=clock(), **kw)
    assert res.finished == "complete" and res.invalid_steps == ()
    assert len(res.executed["w"]) == 0 and len(res.executed["t"]) == 5
    stuck = run_sim(hall_world(), config=CFG, faults=[RobotStuck(time=0.5, robot="t", duration=500.0)], **kw)
    assert stuck.finished == "complete" and stuck.executed["t"] == ()
    assert any(s.trigger == "robot.stuck" for s in stuck.steps)


def test_argument_errors_name_the_parameter():
    with pytest.raises(SimError, match="horizon"):
        run_sim(hall_world(), planner=MILP)
    with pytest.raises(SimError, match="allocator"):
        run_sim(hall_world(), planner=MILP, horizon=2, allocator="greedy")
    with pytest.raises(SimError, match="allocator"):
        run_sim(hall_world(), allocator="magic")
    with pytest.raises(SimError, match="until"):
        run_sim(hall_world(), until=-1)


def test_shipped_scenarios_load_and_the_supervised_one_sends_the_uav_far_first():
    for f in sorted(SCEN.glob("*.json")):
        assert load_scenario(f).world.robots
    auto = load_scenario(SCEN / "robocup2009.json")
    sup = load_scenario(SCEN / "robocup2009_supervised.json")
    kw = dict(planner=MILP, horizon=2, sync=True, clock=clock())
    a = run_sim(auto.world, commands=auto.commands, **kw)
    s = run_sim(sup.world, commands=sup.commands, **kw)
    assert "7" in s.steps[0].routes["uav"] and "7" not in a.steps[0].routes["uav"]
    assert a.invalid_steps == () == s.invalid_steps
    assert s.metrics.mission_time < a.metrics.mission_time  # the 7.4.2 effect at a short horizon


@pytest.mark.parametrize(
    ("patch", "field"),
    [
        ({"robots": [{"id": "x", "type": "hovercraft", "start": "A"}]}, "robots[0].type"),
        ({"robots": [{"id": "x", "type": "uav"}]}, "robots[0].start"),
        ({"faults": [{"kind": "meteor", "robot": "uav", "time": 1}]}, "faults[0].kind"),
        ({"planner": {"horizon": 0}}, "planner.horizon"),
        ({"agent": [{"rule": "telepathy"}]}, "agent[0].rule"),
        ({"config": {"revisit_interval": -1}}, "revisit_interval"),
        ({"colour": "red"}, "colour"),
    ],
)
def test_scenario_errors_name_the_field(patch, field):
    data = json.loads((SCEN / "robocup2009.json").read_text())
    data.update(patch)
    with pytest.raises((SimError, ValueError), match=field.replace("[", r"\[").replace("]", r"\]")):
        scenario_from_dict(data, SCEN)


def test_cli_sim_json_events_and_render(tmp_path, capsys):
    ev, png = tmp_path / "ev.jsonl", tmp_path / "r.png"
    rc = main(
        [
            "sim",
            str(SCEN / "robocup2009_supervised.json"),
            "--json",
            "--events",
            str(ev),
            "--render",
            str(png),
            "--time-limit",
            "20",
        ]
    )
    out = strict_json(capsys.readouterr().out)
    assert rc == 0
    for key in ("mission_time", "travel_cost", "calc_seconds", "tasks_done", "victims_found", "routes"):
        assert key in out
    assert out["tasks_done"] == 20 and "7" in out["routes"]["uav"]
    events = read_stream(ev)
    assert sum(e.type == "task.done" for e in events) == 20
    assert png.read_bytes()[:4] == b"\x89PNG"
    rc = main(["sim", str(SCEN / "robocup2009.json"), "--allocator", "hungarian", "--json"])
    assert rc == 0 and strict_json(capsys.readouterr().out)["method"] == "hungarian"


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--allocator", "greedy", "--backend", "highs"], "--allocator"),
        (["--horizon", "0"], "--horizon"),
        (["--seed", "-1"], "--seed"),
        (["--commands", "missing.json"], "missing.json"),
    ],
)
def test_cli_sim_bad_input_is_one_line(argv, needle, capsys):
    rc = main(["sim", str(SCEN / "robocup2009.json"), *argv])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and needle in err and len(err.splitlines()) == 1


def test_cli_commands_file_may_be_a_script(tmp_path, capsys):
    script = tmp_path / "s.json"
    script.write_text(
        json.dumps([{"at": 0, "command": {"kind": "forbid", "robots": ["uav"], "tasks": ["7"]}}])
    )
    rc = main(
        ["sim", str(SCEN / "robocup2009.json"), "--allocator", "greedy", "--commands", str(script), "--json"]
    )
    out = strict_json(capsys.readouterr().out)
    assert rc == 0 and "7" not in out["routes"]["uav"] and out["commands"]
    assert math.isfinite(out["mission_time"])


def test_uav_type_is_builtin():
    assert UAV.flies


def test_an_empty_battery_stops_the_robot_and_the_others_take_over():
    arena = parse_arena(HALL)
    robots = [SimRobot("w", WHEELED, "A", battery_life=3.0, idle_drain=0.0), SimRobot("t", TRACKED, "B")]
    world = World(arena, robots, hall_world().tasks)
    res = run_sim(world, config=CFG, allocator="greedy", clock=clock())
    (empty,) = [e for e in res.events if e.type == "battery.empty"]
    assert empty.robot == "w" and empty.time >= 3.0  # 3 s of motion; serving costs nothing here
    assert res.finished == "complete" and res.invalid_steps == ()
    assert res.metrics.travel_time["w"] == pytest.approx(3.0)
    assert any(s.trigger == "battery.empty" for s in res.steps)
