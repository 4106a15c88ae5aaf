import json
from pathlib import Path

import pytest

from tasking.events import (
    OPERATORS,
    And,
    Change,
    Count,
    EventError,
    Expression,
    Filter,
    FollowedBy,
    Gather,
    Negation,
    Or,
    Rules,
    SignOfLife,
    TagConfig,
    demos,
    load_policies,
    load_rules,
    operator_from_dict,
    read_stream,
    save_rules,
)

ROOT = Path(__file__).resolve().parents[1]
INST = ROOT / "instances" / "events"

ONE_OF_EACH = [
    Change(output="goal.own", input="referee.score", value="own", delta=0, direction="increase"),
    Change(output="battery.low", input="battery.level", value="level", threshold=20, reference=100.0),
    Negation(output="no.victim", event="victim.seen", within=60, repeat=True, robot="team"),
    And(output="ladder.stable", events=("c.a", "c.b", "c.c"), within=1.0, min_count=2),
    Or(output="victim.any", events=("victim.seen", "victim.found"), once_per_instant=True),
    FollowedBy(
        output="robot.stuck",
        first="motion.wantsToMove",
        second="!robot.moved",
        within=Expression("0.75 / max(velocity, 0.05)"),
        interrupt=("motion.wantsToStop",),
        max_pending=1,
        criticality="warning",  # type: ignore[arg-type]
        tags=("navigation",),
        text="stuck for {within} s",
        per_robot=True,
    ),
    Count(output="goals.last3", events=("goal.own", "goal.opponent"), labels=("own", "opp"), last=3),
    Count(output="victim.hotspot", events=("victim.seen",), within=30, at_least=3),
    Gather(output="machine.ready", require=(("material.leg", 4), ("material.seat", 1)), within=600),
    Filter(
        output="superiority.own",
        events=("goals.last3",),
        condition=Expression("count == 3 and own > opp"),
        compute=(("lead", Expression("own - opp")),),
        keep_params=False,
    ),
    SignOfLife(period=0.5, factor=4, periods=(("uav1", 1.0),), restored="signOfLife.back"),
]


def test_every_operator_kind_round_trips_through_the_rules_file(tmp_path):
    assert {op.kind for op in ONE_OF_EACH} == set(OPERATORS)
    rules = Rules.of(ONE_OF_EACH, TagConfig(manual=(("robot.status", ("signOfLife", "battery.*")),)))
    path = tmp_path / "rules.json"
    save_rules(path, rules, description="all kinds")
    data = json.loads(path.read_text())
    assert data["description"] == "all kinds"
    assert data["operators"][5] == {
        "op": "sequence",
        "output": "robot.stuck",
        "first": "motion.wantsToMove",
        "second": "!robot.moved",
        "within": "0.75 / max(velocity, 0.05)",
        "interrupt": ["motion.wantsToStop"],
        "max_pending": 1,
        "criticality": "warning",
        "tags": ["navigation"],
        "text": "stuck for {within} s",
        "per_robot": True,
    }
    assert data["operators"][6]["events"] == {"own": "goal.own", "opp": "goal.opponent"}
    assert data["operators"][8]["require"] == {"material.leg": 4, "material.seat": 1}
    assert load_rules(path) == rules


def test_definitions_from_json_accept_the_file_forms():
    op = operator_from_dict(
        {"op": "count", "output": "t", "events": {"own": "g.own"}, "last": 2}, "operators[0]"
    )
    assert isinstance(op, Count) and op.labels == ("own",) and op.events == ("g.own",)
    col = operator_from_dict({"op": "collection", "output": "r", "require": ["leg", "leg", "seat"]})
    assert isinstance(col, Gather) and col.require == (("leg", 2), ("seat", 1))
    seq = operator_from_dict({"op": "sequence", "output": "s", "first": "a", "second": "b", "interrupt": "x"})
    assert isinstance(seq, FollowedBy) and seq.interrupt == ("x",)


@pytest.mark.parametrize(
    ("op", "message"),
    [
        ({"output": "x"}, "rules.json: operators[0].op: is required"),
        ({"op": "xor", "output": "x"}, "rules.json: operators[0].op: must be one of change, not, and"),
        ({"op": "not", "output": "x", "event": "a"}, "rules.json: operators[0].within: is required"),
        (
            {"op": "not", "output": "x", "event": "a", "within": -1},
            "rules.json: operators[0].within: must be > 0",
        ),
        (
            {"op": "not", "output": "x", "event": "a", "within": 1, "colour": 1},
            "rules.json: operators[0].colour: unknown",
        ),
        (
            {"op": "and", "output": "x", "events": ["a"], "within": 1},
            "rules.json: operators[0].events: needs at least 2",
        ),
        (
            {"op": "and", "output": "x", "events": ["a", "b c"], "within": 1},
            "rules.json: operators[0].events[1]:",
        ),
        (
            {"op": "sequence", "output": "x", "first": "a", "second": "b", "within": "import os"},
            "rules.json: operators[0].within: 'import os' does not parse",
        ),
        (
            {"op": "filter", "output": "x", "events": ["a"], "condition": "__import__('os')"},
            "rules.json: operators[0].condition: \"__import__('os')\": __import__() is not allowed",
        ),
        (
            {"op": "count", "output": "x", "events": ["a"], "within": 1, "last": 2},
            "rules.json: operators[0].within: give exactly one of within",
        ),
        ({"op": "change", "output": "x", "input": "a"}, "rules.json: operators[0].delta: give exactly one"),
        (
            {"op": "or", "output": "x", "events": ["a"], "criticality": "fatal"},
            "rules.json: operators[0].criticality",
        ),
        (
            {"op": "or", "output": "a", "events": ["a"]},
            "rules.json: operators[0].output: 'a' is also an input",
        ),
    ],
)
def test_rules_file_errors_name_the_field(tmp_path, op, message):
    path = tmp_path / "rules.json"
    path.write_text(json.dumps({"operators": [op]}))
    with pytest.raises(EventError) as exc:
        load_rules(path)
    assert str(exc.value).startswith(f"{tmp_path}/{message}"), str(exc.value)


def test_cycles_are_refused():
    ops = [Or(output="b", events=("a",)), Or(output="c", events=("b",)), Or(output="a", events=("c",))]
    with pytest.raises(EventError, match="feeds back into its own input") as exc:
        Rules.of(ops)
    assert exc.value.field == "operators[0]"


def test_rules_file_level_errors(tmp_path):
    p = tmp_path / "r.json"
    p.write_text("[1, 2]")
    with pytest.raises(EventError, match="must be a JSON object"):
        load_rules(p)
    p.write_text("{bad")
    with pytest.raises(EventError, match="not valid JSON"):
        load_rules(p)
    p.write_text(json.dumps({"operators": [], "tag": {}}))
    with pytest.raises(EventError, match="tag: unknown field"):
        load_rules(p)
    with pytest.raises(EventError, match="cannot be read"):
        load_rules(tmp_path / "none.json")


def test_shipped_example_files_are_the_demonstration_definitions(tmp_path):
    assert load_rules(INST / "usar_rules.json") == demos.usar_mission_rules()
    assert load_rules(INST / "soccer_rules.json") == demos.soccer_trend_rules()
    assert load_policies(INST / "usar_policies.json") == demos.usar_policy_sets()["supervision"]
    assert load_policies(INST / "soccer_policies.json") == demos.soccer_policies()
    assert read_stream(INST / "usar_stream.jsonl") == demos.usar_mission_stream()
    goals, _ = demos.load_goals(INST / "soccer_goals.json")
    assert read_stream(INST / "soccer_referee.jsonl") == demos.goal_events(goals)
    # and regenerating them gives the same bytes
    (tmp_path / "soccer_goals.json").write_bytes((INST / "soccer_goals.json").read_bytes())
    for path in demos.write_instances(tmp_path):
        assert path.read_bytes() == (INST / path.name).read_bytes(), path.name
