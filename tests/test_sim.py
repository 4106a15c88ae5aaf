import math

import numpy as np
import pytest

from tasking.arena import UAV, WHEELED, parse_arena
from tasking.events.event import Criticality
from tasking.instance import Task
from tasking.sim import (
    START,
    HiddenVictim,
    RobotLost,
    RobotStuck,
    SensorFailure,
    SimConfig,
    SimError,
    SimRobot,
    Simulator,
    World,
)

TINY = """\
cell: 1
grid:
#######
#A....#
#.....#
#######
"""
# A is the cell centre (1.5, 2.5); (5.5, 2.5) is 4 flat cells east.

BIG = """\
cell: 1
grid:
############
#A.........#
#..........#
#...####...#
#..........#
#.........B#
############
"""


def tiny(robots=None, tasks=None, victims=()):
    arena = parse_arena(TINY)
    robots = robots or [SimRobot("r1", WHEELED, "A")]
    tasks = tasks or [Task("e1", "explore", location=(5.5, 2.5), service_time=2.0)]
    return World(arena, robots, tasks, victims)


CFG = SimConfig(delta_l=0.4, revisit_interval=60.0, victim_service_time=3.0)


def of(sim, kind):
    return [e for e in sim.events if e.type == kind]


def test_single_robot_arrives_at_hand_computed_time_and_serves():
    sim = Simulator(tiny(), config=CFG)
    sim.assign("r1", ["e1"])
    sim.run_until_idle()
    (started,) = of(sim, "task.started")
    (done,) = of(sim, "task.done")
    assert started.time == pytest.approx(4.0) and started.robot == "r1"
    assert done.time == pytest.approx(6.0) and done.params["task"] == "e1"
    st = sim.state()
    assert st.robot("r1").position == pytest.approx((5.5, 2.5))
    assert st.robot("r1").configuration == "e1" and st.done == ("e1",)
    m = sim.metrics()
    assert m.mission_time == pytest.approx(6.0)
    assert m.travel_distance["r1"] == pytest.approx(4.0)
    assert m.travel_time["r1"] == pytest.approx(4.0)
    assert m.tasks_done == 1 and 0 < m.coverage <= 1


def test_tolerance_radius_shortens_the_trip():
    sim = Simulator(tiny(), config=SimConfig(delta_l=1.0))
    sim.assign("r1", ["e1"])
    sim.run_until_idle()
    assert of(sim, "task.started")[0].time == pytest.approx(3.0)


def test_step_and_next_event():
    sim = Simulator(tiny(), config=CFG)
    sim.assign("r1", ["e1"])
    sim.step(2.0)
    assert sim.time == 2.0
    assert sim.state().robot("r1").position == pytest.approx((3.5, 2.5))
    assert sim.state().robot("r1").phase == "moving"
    evs = sim.advance_to_next_event()
    assert [e.type for e in evs] == ["task.started"] and sim.time == pytest.approx(4.0)


def test_victim_reveal_creates_task_with_t_min_and_supply_waits():
    world = tiny(victims=[HiddenVictim("e1", location=(5.5, 1.5))])
    sim = Simulator(world, config=CFG)
    sim.assign("r1", ["e1"])
    sim.run_until_idle()
    (found,) = of(sim, "victim.found")
    assert found.time == pytest.approx(6.0) and found.location == (5.5, 1.5)
    vid = found.params["task"]
    victim = sim.tasks[vid]
    assert victim.type == "victim" and victim.t_min == pytest.approx(66.0)
    assert victim.service_time == 3.0
    assert vid in [t.id for t in sim.state().remaining]
    sim.assign("r1", [vid])
    sim.run_until_idle()
    done = of(sim, "task.done")[-1]
    assert done.params["task"] == vid and done.time == pytest.approx(66.0)  # 7 + 3 < t_min
    m = sim.metrics()
    assert (m.victims_found, m.victims_supplied, m.tasks_done) == (1, 1, 2)


def test_uav_landing_time_added_for_victims_only():
    tasks = [
        Task("v1", "victim", location=(5.5, 2.5), service_time=3.0),
        Task("e1", "explore", location=(5.5, 1.5), service_time=1.0),
    ]
    sim = Simulator(tiny(robots=[SimRobot("u1", UAV, "A")], tasks=tasks), config=CFG)
    sim.assign("u1", ["v1", "e1"])
    sim.run_until_idle()
    started, done = of(sim, "task.started"), of(sim, "task.done")
    fly = 4.0 / 1.5
    assert started[0].time == pytest.approx(fly) and started[0].params["landing"] == 2.0
    assert done[0].time == pytest.approx(fly + 2.0 + 3.0)
    assert started[1].params["landing"] == 0.0
    assert done[1].time == pytest.approx(fly + 5.0 + 1.0 / 1.5 + 1.0)


def test_sensor_failure_reveals_nothing():
    world = tiny(victims=[HiddenVictim("e1")])
    ok = Simulator(world, config=CFG)
    ok.assign("r1", ["e1"])
    ok.run_until_idle()
    bad = Simulator(world, [SensorFailure(0.0, "r1")], config=CFG)
    bad.assign("r1", ["e1"])
    bad.run_until_idle()
    assert of(bad, "task.done") and not of(bad, "victim.found")
    assert bad.metrics().victims_found == 0
    assert bad.metrics().coverage < ok.metrics().coverage
    assert not bad.state().robot("r1").sensor_ok


def test_stuck_delays_motion_and_emits_event():
    sim = Simulator(tiny(), [RobotStuck(1.0, "r1", 5.0)], config=CFG)
    sim.assign("r1", ["e1"])
    sim.step(3.0)
    assert sim.state().robot("r1").position == pytest.approx((2.5, 2.5))
    assert sim.state().robot("r1").stuck
    sim.run_until_idle()
    (stuck,) = of(sim, "robot.stuck")
    assert stuck.time == 1.0 and stuck.robot == "r1" and stuck.criticality is Criticality.WARNING
    assert stuck.params["duration"] == 5.0
    assert of(sim, "task.started")[0].time == pytest.approx(9.0)
    assert sim.metrics().travel_time["r1"] == pytest.approx(4.0)


def test_lost_robot_stops_and_sign_of_life_stops():
    sim = Simulator(tiny(), [RobotLost(2.0, "r1")], config=CFG)
    sim.assign("r1", ["e1"])
    sim.run_until(30.0)
    assert not of(sim, "task.done") and not of(sim, "task.started")
    assert sim.state().robot("r1").position == pytest.approx((3.5, 2.5))
    assert of(sim, "signOfLife") == []  # first sign of life is due at 5 s
    sim2 = Simulator(tiny(), [RobotLost(12.0, "r1")], config=CFG)
    sim2.run_until(40.0)
    assert [e.time for e in of(sim2, "signOfLife")] == [5.0, 10.0]
    assert all(e.time < 12.0 for e in sim2.events)


def test_sign_of_life_and_battery_are_periodic():
    cfg = SimConfig(delta_l=0.4, sign_of_life_period=5.0, battery_period=10.0)
    sim = Simulator(
        tiny(robots=[SimRobot("r1", WHEELED, "A", battery_life=100.0, idle_drain=0.5)]), config=cfg
    )
    sim.assign("r1", ["e1"])
    sim.run_until(20.0)
    assert [e.time for e in of(sim, "signOfLife")] == [5.0, 10.0, 15.0, 20.0]
    levels = [e.params["level"] for e in of(sim, "battery.level")]
    # moving 4 s, idle 6 s, then idle 10 s more
    assert levels == pytest.approx([1 - (4 + 0.5 * 6) / 100, 1 - (4 + 0.5 * 16) / 100])


def world_big(seed_victims=0):
    arena = parse_arena(BIG)
    tasks = [
        Task(f"t{k}", "explore", location=(x + 0.5, y + 0.5), service_time=1.0)
        for k, (x, y) in enumerate([(2, 4), (6, 4), (9, 4), (9, 1), (5, 1), (2, 1), (10, 3), (1, 2)])
    ]
    robots = [SimRobot("w", WHEELED, "A"), SimRobot("u", UAV, "B")]
    return World(arena, robots, tasks)


def run_big(seed):
    sim = Simulator(
        world_big(),
        [RobotStuck(3.0, "w", 2.0)],
        config=SimConfig(random_victims=3, revisit_interval=5.0),
        seed=seed,
    )
    sim.assign("w", ["t0", "t1", "t2", "t6"])
    sim.assign("u", ["t3", "t4", "t5", "t7"])
    sim.run_until_idle()
    found = [e.params["task"] for e in of(sim, "victim.found")]
    sim.assign("w", found[0::2])
    sim.assign("u", found[1::2])
    sim.run_until_idle()
    return sim


def test_deterministic_for_a_seed_and_seed_changes_victims():
    a, b = run_big(7), run_big(7)
    assert a.events == b.events and a.metrics() == b.metrics()
    assert a.metrics().victims_found == 3 and a.metrics().victims_supplied == 3
    placements = {
        tuple(
            sorted(
                v.task
                for v in Simulator(world_big(), config=SimConfig(random_victims=3), seed=s).hidden_victims
            )
        )
        for s in range(5)
    }
    assert len(placements) > 1
    c = run_big(next(s for s in range(1, 50) if run_big(s).hidden_victims != a.hidden_victims))
    assert c.events != a.events


def test_events_ordered_by_time_and_carry_robot():
    sim = run_big(3)
    times = [e.time for e in sim.events]
    assert times == sorted(times)
    assert {e.robot for e in sim.events} == {"w", "u"}


def test_subscribers_receive_every_event():
    got = []
    sim = Simulator(tiny(), config=CFG)
    sim.subscribe(got.append)
    sim.assign("r1", ["e1"])
    sim.run_until(12.0)
    assert got == sim.events and got


def test_reassign_mid_route_replans_from_current_position():
    tasks = [
        Task("e1", "explore", location=(5.5, 2.5), service_time=2.0),
        Task("e2", "explore", location=(1.5, 1.5), service_time=0.0),
    ]
    sim = Simulator(tiny(tasks=tasks), config=CFG)
    sim.assign("r1", ["e1"])
    sim.step(2.0)  # at (3.5, 2.5)
    sim.assign("r1", ["e2"])
    sim.run_until_idle()
    assert [e.params["task"] for e in of(sim, "task.done")] == ["e2"]
    # back 2 cells west, then a diagonal: 1 + sqrt(2)
    assert of(sim, "task.done")[0].time == pytest.approx(2.0 + 1.0 + math.sqrt(2.0))


def test_remaining_instance_shape_and_rows():
    tasks = [
        Task("e1", "explore", location=(5.5, 2.5), service_time=2.0),
        Task("e2", "explore", location=(1.5, 1.5), service_time=0.0),
        Task("e3", "explore", location=(3.5, 1.5), service_time=1.0),
    ]
    robots = [SimRobot("r1", WHEELED, "A"), SimRobot("u1", UAV, (2.5, 1.5))]
    sim = Simulator(tiny(robots=robots, tasks=tasks), config=CFG)
    assert sim.state().robot("r1").configuration == START
    sim.assign("r1", ["e1"])
    sim.run_until(6.0)
    inst = sim.remaining_instance(exclude_lost=True)
    assert [t.id for t in inst.tasks] == ["e2", "e3"]
    assert [r.id for r in inst.robots] == ["r1", "u1"]
    assert inst.robots[0].location == pytest.approx((5.5, 2.5))
    assert inst.costs.shape == (2, 3, 2)
    # row 0 = current position: r1 at (5.5, 2.5) to e3 (3.5, 1.5): 1 + sqrt 2, plus service 1
    assert inst.costs[0, 0, 1] == pytest.approx(1.0 + math.sqrt(2.0) + 1.0)
    assert np.isfinite(inst.costs).all()


def test_remaining_instance_shifts_times_to_now():
    sim = Simulator(tiny(victims=[HiddenVictim("e1")]), config=CFG)
    sim.assign("r1", ["e1"])
    sim.run_until(10.0)
    inst = sim.remaining_instance()
    (victim,) = inst.tasks
    assert victim.type == "victim" and victim.t_min == pytest.approx(56.0)
    assert sim.remaining_instance(relative=False).tasks[0].t_min == pytest.approx(66.0)


def test_validation_names_the_field():
    with pytest.raises(SimError, match="route\\[0\\]"):
        Simulator(tiny()).assign("r1", ["nope"])
    with pytest.raises(SimError, match="robot"):
        Simulator(tiny()).assign("zz", [])
    with pytest.raises(SimError, match="victims\\[0\\].task"):
        tiny(victims=[HiddenVictim("missing")])
    with pytest.raises(SimError, match="task t.type"):
        tiny(tasks=[Task("t", "deliver", location=(1.5, 1.5))])
    with pytest.raises(SimError, match="RobotStuck.duration"):
        RobotStuck(1.0, "r1", 0.0)
    with pytest.raises(SimError, match="faults\\[0\\].robot"):
        Simulator(tiny(), [RobotLost(1.0, "ghost")])
    with pytest.raises(SimError, match="sign_of_life_period"):
        SimConfig(sign_of_life_period=0)
    with pytest.raises(SimError, match="t"):
        Simulator(tiny()).run_until(-1.0)
