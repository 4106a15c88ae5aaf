"""Change, Or and Filter: exact outputs and exact errors (kills mutmut survivors, bench/results/mutation.md).

The expected events are worked out by hand from the documented semantics (README "RULES files":
``delta`` measures from the reference, which follows the lowest value for ``increase`` and the
highest for ``decrease``; ``threshold`` fires on crossings; vectors use ``norm``).
"""

from __future__ import annotations

import math
from typing import Any

import pytest

from tasking.events import Change, Event, EventError, Filter, Or, Pipeline, PolicyManager

VALUES = [5.0, 2.0, 4.0, 7.0, 6.0, 3.0]  # at times 0, 1, 2, ...


def run(op: Any, events: list[Event]) -> list[Event]:
    pipe = Pipeline([op], PolicyManager())
    pipe.run(events)
    pipe.finish()
    return [e for e in pipe.sent if e.type == op.output]


def scalar(values: list[float] = VALUES, robot: str = "r1") -> list[Event]:
    return [Event("s.v", float(t), robot, params={"value": v}) for t, v in enumerate(values)]


def summary(events: list[Event]) -> list[tuple[float, dict[str, Any]]]:
    return [(e.time, dict(e.params)) for e in events]


@pytest.mark.parametrize(
    ("direction", "expected"),
    [
        (
            "any",
            [
                (1.0, {"value": 2.0, "reference": 5.0, "change": -3.0, "direction": "decreased"}),
                (3.0, {"value": 7.0, "reference": 2.0, "change": 5.0, "direction": "increased"}),
                (5.0, {"value": 3.0, "reference": 7.0, "change": -4.0, "direction": "decreased"}),
            ],
        ),
        ("increase", [(3.0, {"value": 7.0, "reference": 2.0, "change": 5.0, "direction": "increased"})]),
        (
            "decrease",
            [
                (1.0, {"value": 2.0, "reference": 5.0, "change": -3.0, "direction": "decreased"}),
                (5.0, {"value": 3.0, "reference": 7.0, "change": -4.0, "direction": "decreased"}),
            ],
        ),
    ],
)
def test_change_delta_on_a_scalar(direction, expected):
    op = Change(output="s.changed", input="s.v", delta=2.0, direction=direction)
    assert summary(run(op, scalar())) == expected


@pytest.mark.parametrize(
    ("direction", "times"),
    [("any", [1.0, 3.0, 5.0]), ("increase", [3.0]), ("decrease", [1.0, 5.0])],
)
def test_change_threshold_fires_on_crossings(direction, times):
    op = Change(output="s.crossed", input="s.v", threshold=4.0, direction=direction)
    out = run(op, scalar())
    assert [e.time for e in out] == times
    changes = {1.0: (2.0, -2.0, "decreased"), 3.0: (7.0, 3.0, "increased"), 5.0: (3.0, -1.0, "decreased")}
    for e in out:
        v, ch, d = changes[e.time]
        assert dict(e.params) == {"value": v, "threshold": 4.0, "change": ch, "direction": d}
        assert e.sub_events and e.sub_events[0].time == e.time and e.robot == "r1"


def test_change_threshold_with_a_reference_starts_on_its_side():
    op = Change(output="s.crossed", input="s.v", threshold=4.0, reference=1.0)
    assert [e.time for e in run(op, scalar([5.0]))] == [0.0]  # 1 is below: 5 crosses at once
    op = Change(output="s.crossed", input="s.v", threshold=4.0)
    assert run(op, scalar([5.0])) == []  # the first value only sets the side


def test_change_delta_from_a_given_reference():
    op = Change(output="s.changed", input="s.v", delta=1.0, reference=2.0)
    assert summary(run(op, scalar([3.5])))[0][1] == {
        "value": 3.5,
        "reference": 2.0,
        "change": 1.5,
        "direction": "increased",
    }


LOCS = [(0.0, 0.0), (0.6, 0.6), (1.0, 1.0), (1.0, 1.5)]


def moves(locs: list[tuple[float, ...]] = LOCS) -> list[Event]:
    return [Event("r.pose", float(t), "r1", location=loc) for t, loc in enumerate(locs)]


@pytest.mark.parametrize(
    ("norm", "expected"),
    [
        ("euclidean", [(2.0, (0.0, 0.0), math.sqrt(2.0))]),
        ("manhattan", [(1.0, (0.0, 0.0), 1.2), (3.0, (0.6, 0.6), 1.3)]),
        ("max", [(3.0, (0.0, 0.0), 1.5)]),
    ],
)
def test_change_on_locations_uses_the_norm(norm, expected):
    op = Change(output="r.moved", input="r.pose", value="location", delta=1.0, norm=norm)
    out = run(op, moves())
    got = [(e.time, tuple(e.params["reference"]), e.params["change"]) for e in out]
    assert [(t, r) for t, r, _ in got] == [(t, r) for t, r, _ in expected]
    assert [c for _, _, c in got] == pytest.approx([c for _, _, c in expected])
    assert all(tuple(e.params["value"]) == e.location for e in out)


def test_change_threshold_on_a_vector_uses_its_magnitude():
    op = Change(output="r.far", input="r.pose", value="location", threshold=1.2, norm="max")
    assert [e.time for e in run(op, moves())] == [3.0]  # max(|x|, |y|) crosses 1.2 at (1, 1.5)
    op = Change(output="r.far", input="r.pose", value="location", threshold=1.2, norm="manhattan")
    assert [e.time for e in run(op, moves())] == [2.0]  # 2 > 1.2 at (1, 1); (0.6, 0.6) is exactly 1.2


def test_change_per_robot_keeps_separate_references():
    events = [
        Event("s.v", 0.0, "a", params={"value": 0.0}),
        Event("s.v", 1.0, "b", params={"value": 10.0}),
        Event("s.v", 2.0, "a", params={"value": 1.0}),
    ]
    shared = Change(output="s.changed", input="s.v", delta=5.0)
    own = Change(output="s.changed", input="s.v", delta=5.0, per_robot=True)
    assert [e.time for e in run(shared, events)] == [1.0, 2.0]
    assert run(own, events) == []


def test_change_runtime_errors_name_the_operator_and_the_event():
    op = Change(output="s.changed", input="s.v", delta=1.0)
    with pytest.raises(EventError) as exc:
        run(op, [Event("s.v", 0.0, "r1", params={"other": 1.0})])
    assert "s.changed" in str(exc.value) and "event s.v at 0 has no numeric parameter 'value'" in str(
        exc.value
    )
    with pytest.raises(EventError) as exc:  # a boolean is not a number here
        run(op, [Event("s.v", 0.0, "r1", params={"value": True})])
    assert "event s.v at 0 has no numeric parameter 'value'" in str(exc.value)
    loc = Change(output="r.moved", input="r.pose", value="location", delta=1.0)
    with pytest.raises(EventError) as exc:
        run(loc, [Event("r.pose", 0.0, "r1")])
    assert "event r.pose at 0 has no location" in str(exc.value)
    with pytest.raises(EventError) as exc:
        run(loc, moves([(0.0, 0.0), (1.0, 1.0, 1.0)]))
    assert "do not have the same dimension" in str(exc.value)
    up = Change(output="r.moved", input="r.pose", value="location", delta=1.0, direction="increase")
    with pytest.raises(EventError) as exc:
        run(up, moves())
    assert str(exc.value).endswith("direction: vectors are not ordered; use 'any'")


def test_or_copies_the_input_and_once_per_instant():
    events = [
        Event("a.x", 1.0, "r1", params={"k": 1}, location=(1.0, 2.0)),
        Event("b.x", 1.0, "r2", params={"k": 2}),
        Event("b.x", 2.0, "r2", params={"k": 3}),
    ]
    out = run(Or(output="o.any", events=("a.x", "b.x")), events)
    assert [(e.time, e.robot, dict(e.params)) for e in out] == [
        (1.0, "r1", {"k": 1}),
        (1.0, "r2", {"k": 2}),
        (2.0, "r2", {"k": 3}),
    ]
    assert out[0].location == (1.0, 2.0) and out[0].sub_events[0].type == "a.x"
    once = run(Or(output="o.any", events=("a.x", "b.x"), once_per_instant=True), events)
    assert [(e.time, e.robot) for e in once] == [(1.0, "r1"), (2.0, "r2")]
    single = run(Or(output="o.any", events="a.x"), events)
    assert [e.time for e in single] == [1.0]


def test_filter_condition_compute_and_keep_params():
    events = [Event("m.x", float(t), "r1", params={"v": v}) for t, v in enumerate([1, 5, 3])]
    out = run(Filter(output="m.big", events=("m.x",), condition="v > 2", compute={"w": "v * 2"}), events)
    assert [(e.time, dict(e.params)) for e in out] == [(1.0, {"v": 5, "w": 10}), (2.0, {"v": 3, "w": 6})]
    bare = run(Filter(output="m.big", events=("m.x",), compute=[("w", "v + 1")], keep_params=False), events)
    assert [dict(e.params) for e in bare] == [{"w": 2}, {"w": 6}, {"w": 4}]


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (
            lambda: Or(output="o.x", events=3),
            "or 'o.x'.events: must be an event type or a list of them, got 3",
        ),
        (lambda: Or(output="o.x", events=["a.b", "a.b"]), "or 'o.x'.events: lists an event type twice"),
        (lambda: Or(output="o.x", events=[]), "or 'o.x'.events: needs at least 1 event type(s), got 0"),
        (lambda: Or(output="o.x", events=["a.b", ""]), "or 'o.x'.events[1]: must be a dotted name"),
        (lambda: Or(output="", events=["a.b"]), "or ''.output: must be a dotted name"),
        (
            lambda: Or(output="o.x", events=["a.b"], tags="t"),
            "or 'o.x'.tags: must be a list of tags, got 't'",
        ),
        (lambda: Or(output="o.x", events=["a.b"], tags=3), "or 'o.x'.tags: must be a list of tags, got 3"),
        (lambda: Or(output="o.x", events=["a.b"], tags=["t", "t"]), "or 'o.x'.tags: lists a tag twice"),
        (lambda: Or(output="o.x", events=["a.b"], tags=[""]), "or 'o.x'.tags[0]: must be a non-empty string"),
        (lambda: Or(output="o.x", events=["a.b"], text=3), "or 'o.x'.text: must be a string, got 3"),
        (lambda: Or(output="o.x", events=["a.b"], per_robot=1), "or 'o.x'.per_robot: must be true or false"),
        (
            lambda: Or(output="a.b", events=["a.b"]),
            "or 'a.b'.output: 'a.b' is also an input of this operator",
        ),
        (
            lambda: Or(output="o.x", events=["a.b"], once_per_instant="y"),
            "or 'o.x'.once_per_instant: must be",
        ),
        (
            lambda: Or(output="o.x", events=["a.b"], criticality="huge"),
            "or 'o.x'.criticality: must be one of",
        ),
        (
            lambda: Change(output="o.x", input="a.b", value="", delta=1),
            "change 'o.x'.value: must name a parameter or 'location', got ''",
        ),
        (
            lambda: Change(output="o.x", input="a.b", value=3, delta=1),
            "change 'o.x'.value: must name a parameter or 'location', got 3",
        ),
        (
            lambda: Change(output="o.x", input="a.b", delta=1, threshold=2),
            "change 'o.x'.delta: give exactly one of delta and threshold",
        ),
        (
            lambda: Change(output="o.x", input="a.b"),
            "change 'o.x'.delta: give exactly one of delta and threshold",
        ),
        (lambda: Change(output="o.x", input="a.b", delta=-1), "change 'o.x'.delta: must be >= 0, got -1"),
        (
            lambda: Change(output="o.x", input="a.b", threshold="x"),
            "change 'o.x'.threshold: must be a number",
        ),
        (
            lambda: Change(output="o.x", input="a.b", delta=1, direction="up"),
            "change 'o.x'.direction: must be one of any, increase, decrease, got 'up'",
        ),
        (
            lambda: Change(output="o.x", input="a.b", delta=1, norm="l3"),
            "change 'o.x'.norm: must be one of euclidean, manhattan, max, got 'l3'",
        ),
        (
            lambda: Change(output="o.x", input="a.b", delta=1, reference=["x"]),
            "change 'o.x'.reference[0]: must be a number, got 'x'",
        ),
        (
            lambda: Change(output="o.x", input="a.b", delta=1, reference="x"),
            "change 'o.x'.reference: must be a number, got 'x'",
        ),
        (lambda: Change(output="o.x", input="", delta=1), "change 'o.x'.input: must be a dotted name"),
        (
            lambda: Change(output="o.x", input="a.b", threshold=1, reference=[]),
            "change 'o.x'.reference: must be a number or a non-empty list of numbers",
        ),
        (
            lambda: Filter(output="o.x", events=["a.b"], compute=3),
            "filter 'o.x'.compute: must be an object {name: expression}",
        ),
        (
            lambda: Filter(output="o.x", events=["a.b"], compute=[("1x", "a")]),
            "filter 'o.x'.compute: entries must be name: expression, got ('1x', 'a')",
        ),
        (
            lambda: Filter(output="o.x", events=["a.b"], compute=[("a", "b", "c")]),
            "filter 'o.x'.compute: entries must be name: expression",
        ),
        (lambda: Filter(output="o.x", events=["a.b"], compute={"y": "1 +"}), "filter 'o.x'.compute.y: '1 +'"),
        (lambda: Filter(output="o.x", events=["a.b"], condition="1 +"), "filter 'o.x'.condition: '1 +'"),
        (lambda: Filter(output="o.x", events=["a.b"], keep_params="y"), "filter 'o.x'.keep_params: must be"),
    ],
)
def test_operator_errors_name_the_operator_and_field(make, message):
    with pytest.raises(EventError) as exc:
        make()
    assert str(exc.value).startswith(message), str(exc.value)
    assert exc.value.leaf and exc.value.field.endswith(exc.value.leaf)


# --------------------------------------------------------------------------- second mutmut round


def values_run(op: Any, values: list[Any]) -> list[Event]:
    return run(op, [Event("s.v", float(t), "r1", params={"value": v}) for t, v in enumerate(values)])


def test_change_reference_follows_small_moves_against_the_direction():
    # increase: a small rise (0 -> 0.5) is not a new low, the next rise is measured from 0
    up = Change(output="s.changed", input="s.v", delta=2.0, direction="increase")
    assert [(e.time, e.params["reference"]) for e in values_run(up, [0.0, 0.5, 2.2])] == [(2.0, 0.0)]
    # decrease: a small rise (0 -> 0.5) is the new high, the next fall is measured from it
    down = Change(output="s.changed", input="s.v", delta=2.0, direction="decrease")
    assert [(e.time, e.params["reference"]) for e in values_run(down, [0.0, 0.5, -1.6])] == [(2.0, 0.5)]
    assert values_run(down, [5.0, 3.0]) == []  # a fall of exactly delta is not more than delta
    small = Change(output="s.changed", input="s.v", delta=0.5)
    assert [e.params["direction"] for e in values_run(small, [0.0, 0.8, 0.0])] == ["increased", "decreased"]


def test_change_threshold_reference_on_the_threshold_counts_as_below():
    op = Change(output="s.crossed", input="s.v", threshold=4.0, reference=4.0)
    assert [e.time for e in values_run(op, [5.0])] == [0.0]


def test_change_events_keep_the_location_and_normalise_their_fields():
    ev = Event("s.v", 0.0, "r1", params={"value": 5.0}, location=(1.0, 2.0))
    op = Change(output="s.crossed", input="s.v", threshold=4, reference=1)
    out = run(op, [ev])
    assert out[0].location == (1.0, 2.0) and out[0].sub_events == (ev,)
    assert isinstance(op.threshold, float) and isinstance(op.reference, float)
    vec = Change(output="r.moved", input="r.pose", value="location", delta=1, reference=[0, 0])
    assert vec.reference == (0.0, 0.0) and isinstance(vec.delta, float)


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ([1.0, [1.0, 2.0]], "value (1.0, 2.0) and reference 1.0 do not have the same dimension"),
        ([[1.0, 2.0], 1.0], "value 1.0 and reference (1.0, 2.0) do not have the same dimension"),
        ([["a", "b"]], "event s.v at 0 has no numeric parameter 'value'"),
        ([[True, False]], "event s.v at 0 has no numeric parameter 'value'"),
    ],
)
def test_change_mixed_or_non_numeric_values_are_event_errors(values, message):
    op = Change(output="s.changed", input="s.v", delta=1.0)
    with pytest.raises(EventError) as exc:
        values_run(op, values)
    assert str(exc.value).startswith("change 's.changed'.value: event s.v at ")
    assert str(exc.value).endswith(message)


def test_filter_without_compute_keeps_or_drops_the_parameters():
    events = [Event("m.x", 0.0, "r1", params={"v": 4}, location=(1.0, 1.0))]
    kept = run(Filter(output="m.f", events=("m.x",)), events)
    dropped = run(Filter(output="m.f", events=("m.x",), keep_params=False), events)
    assert dict(kept[0].params) == {"v": 4} and dict(dropped[0].params) == {}
    assert kept[0].location == (1.0, 1.0) and kept[0].sub_events == (events[0],)


def test_filter_evaluation_errors_name_the_operator_field():
    with pytest.raises(EventError) as exc:
        run(Filter(output="m.f", events=("m.x",), condition="v > 2"), [Event("m.x", 0.0, "r1")])
    assert str(exc.value) == "filter 'm.f'.condition: 'v > 2': the event has no parameter 'v'"
    with pytest.raises(EventError) as exc:
        run(
            Filter(output="m.f", events=("m.x",), compute={"w": "v * 1e308 * 10"}),
            [Event("m.x", 0.0, "r1", params={"v": 10})],
        )
    assert str(exc.value) == "filter 'm.f'.compute.w: must be finite, got inf"
    with pytest.raises(EventError) as exc:
        Filter(output="m.f", events=3)
    assert str(exc.value) == "filter 'm.f'.events: must be an event type or a list of them, got 3"


def test_filter_to_dict_writes_the_expression_sources():
    f = Filter(output="m.big", events=("m.x",), compute={"w": "v * 2"}, condition="v > 2")
    assert f.to_dict() == {
        "op": "filter",
        "output": "m.big",
        "events": ["m.x"],
        "condition": "v > 2",
        "compute": {"w": "v * 2"},
    }
