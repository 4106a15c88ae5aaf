"""The demonstrations of thesis 4.1.4 and 7.3, with their exact outputs."""

from pathlib import Path

import pytest

from tasking.events import (
    Criticality,
    Engine,
    Pipeline,
    PolicyManager,
    TagRegistry,
    demos,
    read_stream,
    replay,
)

ROOT = Path(__file__).resolve().parents[1]
INST = ROOT / "instances" / "events"


def raised(rules, stream, until=None):
    eng = Engine(rules.operators, start=0.0)
    eng.run(stream)
    eng.finish(until)
    outs = set(rules.outputs())
    return [e for e in eng.events if e.type in outs]


def of(events, typ):
    return [e for e in events if e.type == typ]


# ---------------------------------------------------------------------------- USAR stuck
def test_usar_stuck_detection():
    out = raised(demos.usar_stuck_rules(), demos.usar_stuck_stream())
    # E2: the only move beyond 0.5 m is at t=2.5 (x=0.625); the robot is blocked at x=1 from t=4
    assert [(e.time, e.params["change"]) for e in of(out, "robot.moved")] == [(2.5, 0.625)]
    stuck = of(out, "robot.stuck")
    # timespan 0.75 / 0.25 = 3 s: E3@0 is cancelled by E2@2.5; E3@3 -> stuck at 6; E3@7 -> 10;
    # E3@11 is interrupted by E4@12.5
    assert [e.time for e in stuck] == [6.0, 10.0]
    assert [e.sub_events[0].time for e in stuck] == [3.0, 7.0]
    assert all(e.params["within"] == 3.0 for e in stuck)
    assert all(e.criticality is Criticality.WARNING and e.robot == "ugv1" for e in stuck)
    assert stuck[0].message() == "no progress for 3.0 s although the robot wants to move"


def test_usar_stuck_timespan_follows_the_velocity():
    stream = [e for e in demos.usar_stuck_stream() if e.type != "motion.wantsToMove"]
    from tasking.events import Event

    stream += [Event("motion.wantsToMove", 3.0, "ugv1", params={"velocity": 0.125})]
    stream.sort(key=lambda e: e.time)
    stuck = of(raised(demos.usar_stuck_rules(), stream), "robot.stuck")
    assert [(e.time, e.params["within"]) for e in stuck] == [(9.0, 6.0)]


# ---------------------------------------------------------------------------- DRC ladder
STABLE_TIMES = [
    0.5,
    0.75,
    1.0,
    1.25,
    1.5,
    1.75,
    2.0,
    2.25,
    2.5,
    2.75,
    3.0,
    3.5,
    3.75,
    4.0,
    4.5,
    4.75,
    5.0,
    5.5,
    5.75,
    6.0,
]


@pytest.mark.parametrize("literal", [True, False])
def test_drc_ladder_three_of_four_contacts(literal):
    out = of(raised(demos.ladder_rules(literal=literal), demos.ladder_stream()), "ladder.stable")
    # stable while at least three contacts were reported in the last second: until the left
    # foot's last report (5.5) is more than 1 s old
    assert [e.time for e in out] == STABLE_TIMES


# ---------------------------------------------------------------------------- soccer kicks
def test_soccer_kick_stability_ratio_per_kick_type():
    out = raised(demos.kick_stability_rules(), demos.kick_stream())
    assert [e.time for e in of(out, "kick.forward.stable")] == [12.0, 52.0, 72.0, 202.0]
    assert [e.time for e in of(out, "kick.forward.unstable")] == [31.0]
    assert [e.time for e in of(out, "kick.side.stable")] == [22.0, 92.0]
    assert [e.time for e in of(out, "kick.side.unstable")] == [41.5]
    # the fall at 120 follows no kick within 2 s; kick@200's window [22, 202] has lost stable@12
    fwd = [
        (e.time, e.params["stable"], e.params["unstable"], e.params["ratio"])
        for e in of(out, "kick.forward.ratio")
    ]
    assert fwd == [
        (12.0, 1, 0, None),
        (31.0, 1, 1, 1.0),
        (52.0, 2, 1, 2.0),
        (72.0, 3, 1, 3.0),
        (202.0, 3, 1, 3.0),
    ]
    side = [
        (e.time, e.params["stable"], e.params["unstable"], e.params["ratio"])
        for e in of(out, "kick.side.ratio")
    ]
    assert side == [(22.0, 1, 0, None), (41.5, 1, 1, 1.0), (92.0, 2, 1, 2.0)]
    assert of(out, "kick.side.ratio")[2].message() == "kick side: 2 stable, 1 unstable in 3 min"


# ---------------------------------------------------------------------------- production
def test_production_collection_makes_the_machine_ready():
    out = raised(demos.production_rules(), demos.production_stream())
    assert [e.time for e in out] == [5.0, 10.0]
    assert [(s.type, s.time) for s in out[0].sub_events] == [
        ("material.leg", 1.0),
        ("material.leg", 2.0),
        ("material.seat", 3.0),
        ("material.leg", 4.0),
        ("material.leg", 5.0),
    ]
    assert [s.time for s in out[1].sub_events] == [6.0, 7.0, 8.0, 9.0, 10.0]
    # the leg at 11 and the seat at 12 wait for more legs


# ---------------------------------------------------------------------------- soccer trend (7.3)
def reference_superiority(goals, n):
    """Independent computation: the state over the last n goals after each goal."""
    out = []
    for i in range(n - 1, len(goals)):
        window = goals[i - n + 1 : i + 1]
        a = sum(g.team == "own" for g in window)
        b = n - a
        out.append((goals[i].time, "own" if a > b else "opponent" if a < b else "balanced"))
    return out


def test_soccer_trend_monitoring_on_the_shipped_goal_sequence():
    goals, meta = demos.load_goals(INST / "soccer_goals.json")
    assert [p["name"] for p in meta["periods"]] == [
        "first half",
        "second half",
        "first extension",
        "second extension",
    ]
    out = raised(demos.soccer_trend_rules(), demos.goal_events(goals))
    assert [e.time for e in of(out, "goal.own")] == [g.time for g in goals if g.team == "own"]
    assert [e.time for e in of(out, "goal.opponent")] == [g.time for g in goals if g.team == "opponent"]
    # runs: own run in the first half, opponent runs in the second half and the second extension
    assert [e.time for e in of(out, "run.own")] == [400.0]
    assert [e.time for e in of(out, "run.opponent")] == [900.0, 1760.0]
    run = of(out, "run.own")[0]
    assert [s.type for s in run.sub_events] == ["partial.run.own", "goal.own"]
    assert of(out, "run.opponent")[0].criticality is Criticality.WARNING
    for n in demos.TREND_NS:
        got = [
            (e.time, e.type.split(".")[1])
            for e in out
            if e.type.startswith("superiority.") and e.type.endswith(f".last{n}")
        ]
        assert got == reference_superiority(goals, n), n
    last3 = [
        (e.time, e.type.split(".")[1])
        for e in out
        if e.type.startswith("superiority.") and e.type.endswith(".last3")
    ]
    assert last3[:4] == [(400.0, "own"), (520.0, "own"), (650.0, "own"), (700.0, "opponent")]
    first_half = [s for t, s in last3 if t < 600]
    second_half = [s for t, s in last3 if 600 <= t < 1200]
    assert set(first_half) == {"own"} and second_half.count("opponent") == 5


def test_soccer_replay_with_the_shipped_policies():
    goals, _ = demos.load_goals(INST / "soccer_goals.json")
    res = replay(demos.goal_events(goals), demos.soccer_trend_rules(), demos.soccer_policies())
    sent_types = {e.type for e in res.sent}
    assert sent_types == {
        "goal.own",
        "goal.opponent",
        "run.own",
        "run.opponent",
        "superiority.own.last3",
        "superiority.opponent.last3",
    }
    assert res.summary.sent == 16 + 3 + 14
    assert "superiority.own.last2" in res.summary.conflicts


# ---------------------------------------------------------------------------- bandwidth
def test_bandwidth_of_policy_sets_on_the_recorded_stream():
    stream = read_stream(INST / "usar_stream.jsonl")
    rules = demos.usar_mission_rules()
    results = {name: replay(stream, rules, ps) for name, ps in demos.usar_policy_sets().items()}
    every = results["all"].summary
    assert every.sent == every.events and every.total.bytes_sent == every.total.bytes
    raw = sum(len(e.to_json().encode()) for e in stream)
    assert every.total.bytes > raw  # the complex events add to sending the raw stream
    for name in ("supervision", "critical", "no-navigation"):
        s = results[name].summary
        assert s.events == every.events and s.total.bytes == every.total.bytes
        assert s.total.bytes_sent < every.total.bytes / 3, name
    crit = results["critical"]
    assert {e.criticality for e in crit.sent} <= {Criticality.WARNING, Criticality.ERROR}
    n_critical = sum(t.events for k, t in every.by_criticality.items() if k != "information")
    assert len(crit.sent) == n_critical > 0
    sent = {e.type for e in crit.sent}
    assert {"robot.stuck", "sensor.failure", "signOfLife.missing", "battery.low", "battery.critical"} <= sent
    # supervision: the recorded supervisor answers resolve the two conflicts
    sup = results["supervision"]
    assert [c.event_type for c in sup.asked] == ["victim.seeEvidence", "victim.hotspot"]
    assert "victim.seeEvidence" not in {e.type for e in sup.sent}
    assert "victim.hotspot" in {e.type for e in sup.sent}


def test_stuck_detection_is_per_robot_in_the_mission():
    stream = read_stream(INST / "usar_stream.jsonl")
    pipe = Pipeline(demos.usar_mission_rules(), PolicyManager(TagRegistry(demos.usar_mission_rules().tags)))
    pipe.run(stream)
    pipe.finish()
    stuck = [e for e in pipe.sent if e.type == "robot.stuck"]
    ugv2 = [e.time for e in stuck if e.robot == "ugv2"]
    assert ugv2 and all(40.0 <= t <= 71.0 for t in ugv2)  # the blocked phase of ugv2
    assert not [e for e in stuck if e.robot == "ugv1"]
