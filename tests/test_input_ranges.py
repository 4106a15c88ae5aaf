"""The documented numeric ranges (tasking.ranges) and the bugs the input fuzzing found (issue 17)."""

from __future__ import annotations

import copy
import json
import math
import warnings
from pathlib import Path

import pytest
from test_sim_mission import CFG, clock, hall_world

from tasking.cli import main
from tasking.commands import AddTask, CommandError, command_from_dict
from tasking.instance import InstanceError, Task
from tasking.io import instance_from_dict
from tasking.plan import Plan, Status
from tasking.ranges import RANGES
from tasking.sim import ScriptedSupervisor, ScriptItem, run_sim

ROOT = Path(__file__).resolve().parents[1]
BASE = json.loads((ROOT / "instances" / "two_robots_explicit.json").read_text())


def _inst(**change):
    doc = copy.deepcopy(BASE)
    for path, value in change.items():
        *head, last = path.split("__")
        node = doc
        for key in head:
            node = node[int(key)] if isinstance(node, list) else node[key]
        node[int(last) if isinstance(node, list) else last] = value
    return doc


@pytest.mark.parametrize(
    ("path", "kind", "field"),
    [
        ("tasks__0__revenue", "revenue", "task t1.revenue"),
        ("tasks__0__t_min", "clock", "task t1.t_min"),
        ("tasks__0__service_time", "time", "task t1.service_time"),
        ("penalties__idle", "penalty", "penalties.idle"),
        ("penalties__late", "penalty", "penalties.late"),
        ("t_now", "clock", "t_now"),
        ("costs__a__1__1", "cost", "costs.a[1][1]"),
    ],
)
def test_every_instance_number_is_refused_just_beyond_its_range_and_accepted_at_it(path, kind, field):
    hi = RANGES[kind].hi
    instance_from_dict(_inst(**{path: hi}))
    for bad in (hi * 1.001, 1e308):
        with pytest.raises(InstanceError) as err:
            instance_from_dict(_inst(**{path: bad}))
        assert str(err.value).startswith(f"{field}: must be <= {hi:g}")


def test_robot_speed_and_coordinates_have_ranges():
    doc = {"robots": [{"id": "r", "speed": 1e7}], "tasks": [{"id": "t", "location": [0, 0]}]}
    with pytest.raises(InstanceError, match=r"robot r.speed: must be <= 1e\+06"):
        instance_from_dict({**doc, "robots": [{"id": "r", "location": [0, 0], "speed": 1e7}]})
    with pytest.raises(InstanceError, match=r"robot r.location\[0\]: must be <= 1e\+06"):
        instance_from_dict({**doc, "robots": [{"id": "r", "location": [2e6, 0]}]})
    with pytest.raises(InstanceError, match=r"task t.location\[1\]: must be >= -1e\+06"):
        instance_from_dict(
            {"robots": [{"id": "r", "location": [0, 0]}], "tasks": [{"id": "t", "location": [0, -2e6]}]}
        )


def test_an_added_task_is_checked_like_a_file_task():
    with pytest.raises(CommandError, match=r"commands\[0\].task: task x.revenue: must be <= 1e\+06"):
        command_from_dict({"kind": "add_task", "task": {"id": "x", "revenue": 1e308}}, "commands[0]")


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"kind": "prefer", "robots": ["a"], "task_types": ["explore"], "factor": 1e308}, "factor"),
        ({"kind": "assign", "task": "t2", "deadline": 1e308}, "deadline"),
        ({"kind": "precede", "before": "t1", "after": "t2", "lag": 1e308}, "lag"),
        ({"kind": "different_robots", "tasks": ["t3", "t4"], "hard": False, "penalty": 1e308}, "penalty"),
        ({"kind": "route_limit", "robots": ["b"], "max_cost": 1e308}, "max_cost"),
        ({"kind": "route_limit", "robots": ["b"], "max_time": 1e308}, "max_time"),
        ({"kind": {"a": 1}, "task": "t1"}, "kind"),
        ({"kind": ["assign"], "task": "t1"}, "kind"),
    ],
)
def test_command_numbers_beyond_range_and_unhashable_kinds_are_named(body, field):
    with pytest.raises(CommandError) as err:
        command_from_dict(body, "commands[0]")
    assert str(err.value).startswith(f"commands[0].{field}: ")


@pytest.mark.parametrize(
    "method",
    [["solve", "--backend", "highs"], ["anytime", "--method", "pyvrp"], ["anytime", "--method", "lns"]],
)
def test_the_range_limits_themselves_solve_without_warnings(tmp_path, capsys, method):
    doc = _inst(penalties__idle=RANGES["penalty"].hi, penalties__late=RANGES["penalty"].hi)
    for t in doc["tasks"]:
        t["revenue"], t["t_max"] = RANGES["revenue"].hi, RANGES["clock"].hi
    doc["costs"]["a"][1][1] = RANGES["cost"].hi
    (tmp_path / "i.json").write_text(json.dumps(doc))
    cmds = [
        {"kind": "prefer", "robots": ["a"], "task_types": ["explore"], "factor": RANGES["factor"].hi},
        {"kind": "precede", "before": "t1", "after": "t2", "lag": RANGES["time"].hi},
        {
            "kind": "route_limit",
            "robots": ["b"],
            "max_cost": RANGES["route_cost"].hi,
            "max_time": RANGES["clock"].hi,
        },
    ]
    (tmp_path / "c.json").write_text(json.dumps(cmds))
    extra = ["--time-limit", "0.3"] if method[0] == "anytime" else []
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rc = main(
            [
                method[0],
                str(tmp_path / "i.json"),
                *method[1:],
                *extra,
                "--commands",
                str(tmp_path / "c.json"),
                "--json",
            ]
        )
    out, err = capsys.readouterr()
    assert err == "" and rc in (0, 3), err  # 3: a peer found no plan in its time
    plan = json.loads(out, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
    assert plan["status"] != "optimal" or (plan["gap"] or 0.0) <= 1e-6


def test_a_plan_is_never_optimal_with_a_gap():
    routes = {"a": ()}
    assert Plan(Status.OPTIMAL, routes, objective=-29.0, bound=-29.0, gap=0.0).status is Status.OPTIMAL
    assert Plan(Status.OPTIMAL, routes, objective=-1e308, bound=-19.0, gap=1.0).status is Status.FEASIBLE
    assert (
        Plan(Status.OPTIMAL, routes, objective=-29.0, gap=math.nan).status is Status.OPTIMAL
    )  # no bound known


def test_a_task_added_at_a_robots_start_is_done_and_the_mission_goes_on():
    # its instantaneous cost is 0, which the pipeline refused ("costs[0][5]: must be > 0") and the
    # mission stopped; the robot now takes it at once
    world = hall_world()
    at_start = world.arena.start_xy("A")
    script = ScriptedSupervisor([ScriptItem(AddTask(task=Task("x0", "explore", location=at_start)), at=0.0)])
    res = run_sim(world, config=CFG, allocator="greedy", supervisors=[script], clock=clock())
    assert res.finished == "complete" and res.invalid_steps == ()
    assert res.executed["w"][0] == "x0"


def test_penalties_with_decimals_that_overflow_the_peers_integers_are_refused_by_name(tmp_path, capsys):
    # 9999.999 needs the penalty scale q = 1000: with a 1e7 horizon of times the scaled lateness
    # terms pass 2^53, which the peers' integers do not hold exactly: refused before any cast
    doc = _inst(penalties__idle=9999.999, penalties__late=9999.999)
    for t in doc["tasks"]:
        t["t_max"] = 1e7
        t["t_min"] = 1e7
    (tmp_path / "i.json").write_text(json.dumps(doc))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rc = main(["anytime", str(tmp_path / "i.json"), "--method", "pyvrp", "--time-limit", "0.2"])
    err = capsys.readouterr().err
    assert rc == 1 and err.startswith("tasking: error: penalties: ") and "integer range" in err


def test_a_victim_far_outside_the_arena_is_a_named_error_without_warnings(tmp_path):
    from tasking.sim import SimError, load_scenario

    doc = json.loads((ROOT / "instances" / "scenarios" / "two_rooms.json").read_text())
    doc["arena"] = str(ROOT / "instances" / "arenas" / "two_rooms.txt")
    doc["tasks"] = str(ROOT / "instances" / "two_rooms.json")
    for loc in ([1e308, 0.0], [math.nan, 1.0]):
        (tmp_path / "s.json").write_text(json.dumps({**doc, "victims": [{"location": loc}]}))
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # the cast of a NaN/huge cell index warned
            with pytest.raises(SimError, match="outside the arena|must be finite"):
                load_scenario(tmp_path / "s.json")


def test_a_scenario_period_too_short_to_ever_end_is_refused(tmp_path):
    # a sign-of-life period of 1e-300 s ran the simulator to its step limit with nothing done
    from tasking.sim import SimError, load_scenario

    doc = json.loads((ROOT / "instances" / "scenarios" / "two_rooms.json").read_text())
    doc["arena"] = str(ROOT / "instances" / "arenas" / "two_rooms.txt")
    doc["tasks"] = str(ROOT / "instances" / "two_rooms.json")
    (tmp_path / "s.json").write_text(json.dumps({**doc, "config": {"sign_of_life_period": 1e-300}}))
    with pytest.raises(SimError, match=r"config.sign_of_life_period: must be >= 0.001"):
        load_scenario(tmp_path / "s.json")


def test_an_event_time_beyond_the_range_is_refused_instead_of_hanging_the_replay(tmp_path, capsys):
    # at 1e308 s, time + a period == time: the replay of this one event never ended
    (tmp_path / "s.jsonl").write_text(
        '{"type": "robot.pose", "time": 1e308, "robot": "ugv1", "location": [1, -1]}\n'
    )
    rules = str(ROOT / "instances" / "events" / "usar_rules.json")
    assert main(["events", "replay", str(tmp_path / "s.jsonl"), "--rules", rules]) == 1
    assert "line 1: time: must be within +-1e+12 s, got 1e+308" in capsys.readouterr().err
