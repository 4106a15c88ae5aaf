import math

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from tasking.events import (
    And,
    Change,
    Count,
    Criticality,
    Engine,
    Event,
    EventError,
    Expression,
    Filter,
    FollowedBy,
    Gather,
    Negation,
    Or,
    SignOfLife,
)


def ev(t, typ="a", robot="r1", **params):
    return Event(typ, float(t), robot, params=params)


def derived(ops, events, until=None, start=0.0):
    """(type, time) of the raised events, in processing order."""
    eng = Engine(ops, start=start)
    eng.run(events)
    eng.finish(until)
    outs = {o.output for o in ops}
    return [e for e in eng.events if e.type in outs]


def tt(events):
    return [(e.type, e.time) for e in events]


# ---------------------------------------------------------------------------- change
def test_change_delta_raises_on_every_increase_and_moves_the_reference():
    op = Change(output="goal", input="score", value="n", delta=0, direction="increase")
    out = derived([op], [ev(0, "score", n=0), ev(1, "score", n=1), ev(2, "score", n=1), ev(3, "score", n=3)])
    assert tt(out) == [("goal", 1.0), ("goal", 3.0)]
    assert dict(out[1].params) == {"value": 3.0, "reference": 1.0, "change": 2.0, "direction": "increased"}
    assert [s.time for s in out[1].sub_events] == [3.0]


@pytest.mark.parametrize(
    ("direction", "expected"),
    [("any", [2.0, 3.0, 4.0]), ("increase", [2.0, 4.0]), ("decrease", [3.0])],
)
def test_change_direction(direction, expected):
    op = Change(output="x.changed", input="x", value="v", delta=1.0, direction=direction, reference=10.0)
    vals = [(1, 10.5), (2, 12.0), (3, 10.5), (4, 12.0)]
    out = derived([op], [ev(t, "x", v=v) for t, v in vals])
    assert [e.time for e in out] == expected


def test_change_vector_by_norm_against_the_last_raised_value():
    op = Change(output="robot.moved", input="robot.pose", value="location", delta=0.5)
    poses = [
        Event("robot.pose", float(t), "r1", location=loc)
        for t, loc in enumerate([(0, 0), (0.3, 0.3), (0.4, 0.4), (0.5, 0.5)])
    ]
    out = derived([op], poses)
    assert tt(out) == [("robot.moved", 2.0)]
    assert out[0].params["change"] == pytest.approx(math.hypot(0.4, 0.4))
    assert out[0].location == (0.4, 0.4)
    op_max = Change(output="robot.moved", input="robot.pose", value="location", delta=0.35, norm="max")
    assert [e.time for e in derived([op_max], poses)] == [2.0]
    op_l1 = Change(output="robot.moved", input="robot.pose", value="location", delta=0.55, norm="manhattan")
    assert [e.time for e in derived([op_l1], poses)] == [1.0]


def test_change_threshold_crossings_both_ways_and_reference_side():
    op = Change(output="battery.low", input="battery", value="level", threshold=20, direction="decrease")
    levels = [(0, 30), (1, 25), (2, 19), (3, 18), (4, 25), (5, 10)]
    out = derived([op], [ev(t, "battery", level=v) for t, v in levels])
    assert tt(out) == [("battery.low", 2.0), ("battery.low", 5.0)]
    assert out[0].params["direction"] == "decreased"
    both = Change(output="b.cross", input="battery", value="level", threshold=20)
    assert [e.time for e in derived([both], [ev(t, "battery", level=v) for t, v in levels])] == [
        2.0,
        4.0,
        5.0,
    ]
    # without a reference the first value only sets the side; with one it can raise at once
    first_low = [ev(0, "battery", level=15)]
    assert derived([op], first_low) == []
    ref = Change(
        output="battery.low",
        input="battery",
        value="level",
        threshold=20,
        direction="decrease",
        reference=100,
    )
    assert [e.time for e in derived([ref], first_low)] == [0.0]


def test_change_errors_name_the_operator_and_field():
    with pytest.raises(EventError) as exc:
        Change(output="x.c", input="x", value="v")
    assert exc.value.field == "change 'x.c'.delta"
    with pytest.raises(EventError) as exc:
        Change(output="x.c", input="x", delta=-1)
    assert exc.value.field == "change 'x.c'.delta"
    with pytest.raises(EventError) as exc:
        Change(output="x.c", input="x", delta=1, direction="up")
    assert exc.value.field == "change 'x.c'.direction"
    op = Change(output="x.c", input="x", value="v", delta=1)
    with pytest.raises(EventError, match="has no numeric parameter 'v'") as exc:
        derived([op], [ev(0, "x", w=1)])
    assert exc.value.field == "change 'x.c'.value"
    vec = Change(output="x.c", input="x", value="v", delta=1, direction="increase")
    with pytest.raises(EventError, match="not ordered"):
        derived([vec], [ev(0, "x", v=[0, 0]), ev(1, "x", v=[2, 2])])


# ---------------------------------------------------------------------------- negation
def test_negation_fires_at_the_end_of_each_silence():
    op = Negation(output="no.a", event="a", within=2.0)
    out = derived([op], [ev(1), ev(2.5), ev(7)], until=10)
    # armed at start 0 (deadline 2, cancelled by a@1), then 3 (cancelled by 2.5), 4.5 fires; 7 -> 9 fires
    assert tt(out) == [("no.a", 4.5), ("no.a", 9.0)]
    assert dict(out[0].params) == {"within": 2.0, "since": 2.5}
    assert out[0].robot == "r1"


def test_negation_repeat_and_before_the_first_event():
    op = Negation(output="no.a", event="a", within=2.0, repeat=True, robot="team")
    out = derived([op], [ev(5)], until=9.5)
    assert tt(out) == [("no.a", 2.0), ("no.a", 4.0), ("no.a", 7.0), ("no.a", 9.0)]
    assert out[0].robot == "team" and out[2].robot == "r1"


def test_timeout_fires_only_once_the_clock_is_past_the_deadline():
    op = Negation(output="no.a", event="a", within=2.0)
    eng = Engine([op])
    eng.advance(2.0)
    assert [e.type for e in eng.events] == []  # an `a` at exactly 2.0 may still come
    eng.push(ev(2.0))
    assert [e.type for e in eng.events] == ["a"]
    eng.advance(4.5)
    assert tt(eng.events) == [("a", 2.0), ("no.a", 4.0)]
    eng.finish(6.0)  # end of stream: deadline 6.0 would be inclusive, but there is none
    assert len(eng.events) == 2


def test_finish_fires_deadlines_at_the_end_inclusive_and_closes():
    eng = Engine([Negation(output="no.a", event="a", within=2.0)])
    eng.finish(2.0)
    assert tt(eng.events) == [("no.a", 2.0)]
    with pytest.raises(EventError, match="finished"):
        eng.push(ev(3))


# ---------------------------------------------------------------------------- and / or
def test_and_in_either_order_within_the_timespan_without_consuming():
    op = And(output="ab", events=("a", "b"), within=1.0)
    out = derived([op], [ev(0, "a"), ev(0.5, "b"), ev(1.0, "a"), ev(2.6, "b"), ev(3.0, "a")])
    assert tt(out) == [("ab", 0.5), ("ab", 1.0), ("ab", 3.0)]
    assert [s.type for s in out[0].sub_events] == ["a", "b"]
    assert [s.time for s in out[2].sub_events] == [2.6, 3.0]


def test_and_min_count_is_k_of_n():
    op = And(output="k", events=("a", "b", "c"), within=1.0, min_count=2)
    out = derived([op], [ev(0, "a"), ev(0.5, "c"), ev(3, "b"), ev(3.5, "b")])
    assert tt(out) == [("k", 0.5)]
    assert out[0].params["count"] == 2


def test_or_copies_the_alternative_and_can_raise_once_per_instant():
    op = Or(output="ab", events=("a", "b"))
    out = derived([op], [ev(0, "a", x=1), ev(0, "b"), ev(1, "b")])
    assert tt(out) == [("ab", 0.0), ("ab", 0.0), ("ab", 1.0)]
    assert dict(out[0].params) == {"x": 1}
    once = Or(output="ab", events=("a", "b"), once_per_instant=True)
    assert tt(derived([once], [ev(0, "a"), ev(0, "b"), ev(1, "b")])) == [("ab", 0.0), ("ab", 1.0)]


# ---------------------------------------------------------------------------- sequence
def test_sequence_within_and_chronicle_matching():
    op = FollowedBy(output="ab", first="a", second="b", within=2.0)
    out = derived([op], [ev(0, "a"), ev(1, "a"), ev(1.5, "b"), ev(2.5, "b"), ev(4, "a"), ev(6.5, "b")])
    # b@1.5 closes the oldest a@0, b@2.5 closes a@1; a@4 expires before b@6.5
    assert tt(out) == [("ab", 1.5), ("ab", 2.5)]
    assert [s.time for s in out[0].sub_events] == [0.0, 1.5]
    assert dict(out[1].params) == {"elapsed": 1.5, "within": 2.0}


def test_sequence_interrupt_cancels_open_matches():
    op = FollowedBy(output="ab", first="a", second="b", interrupt=("x",))
    assert tt(derived([op], [ev(0, "a"), ev(1, "x"), ev(2, "b"), ev(3, "a"), ev(9, "b")])) == [("ab", 9.0)]


def test_sequence_of_sequences_same_type_slides():
    pair = FollowedBy(output="two", first="g", second="g", interrupt=("o",))
    three = FollowedBy(output="three", first="two", second="g", interrupt=("o",))
    goals = [ev(t, typ) for t, typ in enumerate("gggogggg")]
    out = derived([pair, three], goals)
    assert [e.time for e in out if e.type == "three"] == [2.0, 6.0, 7.0]
    run = next(e for e in out if e.type == "three")
    assert [s.type for s in run.sub_events] == ["two", "g"]
    assert [s.time for s in run.sub_events[0].sub_events] == [0.0, 1.0]


def test_sequence_timespan_from_an_expression_on_the_first_event():
    op = FollowedBy(output="stuck", first="w", second="!m", within=Expression("1.0 / v"))
    out = derived([op], [ev(0, "w", v=0.5), ev(10, "w", v=2.0), ev(10.4, "m"), ev(20, "w", v=4.0)], until=30)
    assert tt(out) == [("stuck", 2.0), ("stuck", 20.25)]
    assert out[0].params["within"] == 2.0
    with pytest.raises(EventError, match="no parameter 'v'") as exc:
        derived([op], [ev(0, "w")])
    assert exc.value.field == "sequence 'stuck'.within"
    neg = FollowedBy(output="stuck", first="w", second="!m", within=Expression("v - 5"))
    with pytest.raises(EventError, match="gave -4"):
        derived([neg], [ev(0, "w", v=1)])


def test_negated_sequence_cancelled_by_the_absent_event_and_interrupt_and_max_pending():
    op = FollowedBy(output="s", first="w", second="!m", within=3.0, interrupt=("stop",), max_pending=1)
    stream = [
        ev(0, "w"),
        ev(1, "w"),
        ev(2, "m"),
        ev(3, "w"),
        ev(4, "w"),
        ev(7, "w"),
        ev(8, "stop"),
        ev(12, "w"),
    ]
    out = derived([op], stream, until=20)
    # w@0 opens, w@1 ignored (one open), m@2 cancels; w@3 opens, w@4 ignored -> fires at 6;
    # w@7 opens, stop@8 interrupts; w@12 opens -> fires at 15
    assert tt(out) == [("s", 6.0), ("s", 15.0)]
    assert [s.time for s in out[0].sub_events] == [3.0]
    unlimited = FollowedBy(output="s", first="w", second="!m", within=3.0)
    assert [e.time for e in derived([unlimited], [ev(0, "w"), ev(1, "w")], until=9)] == [3.0, 4.0]


def test_sequence_definition_errors():
    with pytest.raises(EventError) as exc:
        FollowedBy(output="s", first="a", second="!b")
    assert exc.value.field == "sequence 's'.within"
    with pytest.raises(EventError) as exc:
        FollowedBy(output="s", first="a", second="b", interrupt=("a",))
    assert exc.value.field == "sequence 's'.interrupt"
    with pytest.raises(EventError) as exc:
        FollowedBy(output="s", first="a", second="b", within="1 +")  # type: ignore[arg-type]
    assert exc.value.field == "sequence 's'.within" and "does not parse" in exc.value.problem
    with pytest.raises(EventError) as exc:
        FollowedBy(output="a", first="a", second="b")
    assert exc.value.field == "sequence 'a'.output"


# ---------------------------------------------------------------------------- count
def test_count_each_over_a_timespan():
    op = Count(output="n", events=("a",), within=2.0)
    out = derived([op], [ev(t) for t in (0, 1, 2, 2.5, 5)])
    assert [(e.time, e.params["count"]) for e in out] == [(0, 1), (1, 2), (2, 3), (2.5, 3), (5, 1)]


def test_count_last_n_with_labels():
    op = Count(output="trend", events={"own": "g.own", "opp": "g.opp"}, last=3)  # type: ignore[arg-type]
    out = derived([op], [ev(t, f"g.{k}") for t, k in enumerate(["own", "opp", "own", "own", "opp"])])
    assert [(e.params["own"], e.params["opp"], e.params["count"]) for e in out] == [
        (1, 0, 1),
        (1, 1, 2),
        (2, 1, 3),
        (2, 1, 3),
        (2, 1, 3),
    ]
    assert op.labels == ("own", "opp")
    default = Count(output="t", events=("g.own",), last=2)
    assert default.labels == ("g_own",)


def test_count_at_least_fires_on_reaching_n_and_rearms():
    op = Count(output="hot", events=("a",), within=10.0, at_least=3)
    out = derived([op], [ev(t) for t in (0, 1, 2, 3, 4, 20, 21, 22)])
    assert [e.time for e in out] == [2.0, 22.0]


# ---------------------------------------------------------------------------- collection
def test_collection_consumes_the_earliest_and_keeps_the_surplus():
    op = Gather(output="ready", require={"leg": 2, "seat": 1})  # type: ignore[arg-type]
    stream = [ev(1, "leg"), ev(2, "leg"), ev(3, "leg"), ev(4, "seat"), ev(5, "seat"), ev(6, "leg")]
    out = derived([op], stream)
    assert tt(out) == [("ready", 4.0), ("ready", 6.0)]
    assert [(s.type, s.time) for s in out[0].sub_events] == [("leg", 1.0), ("leg", 2.0), ("seat", 4.0)]
    assert [(s.type, s.time) for s in out[1].sub_events] == [("leg", 3.0), ("seat", 5.0), ("leg", 6.0)]
    assert Gather(output="r", require=["leg", "leg", "seat"]).require == (("leg", 2), ("seat", 1))  # type: ignore[arg-type]


def test_collection_within_drops_old_occurrences():
    op = Gather(output="ready", require={"leg": 2}, within=5.0)  # type: ignore[arg-type]
    assert [e.time for e in derived([op], [ev(0, "leg"), ev(6, "leg"), ev(7, "leg")])] == [7.0]


# ---------------------------------------------------------------------------- filter
def test_filter_condition_and_computed_parameters():
    op = Filter(
        output="ratio",
        events=("c",),
        condition=Expression("n > 0"),
        compute=(("r", Expression("s / n if n > 0 else None")), ("big", Expression("s > 2"))),
    )
    out = derived([op], [ev(0, "c", n=0, s=1), ev(1, "c", n=2, s=3)])
    assert tt(out) == [("ratio", 1.0)]
    assert dict(out[0].params) == {"n": 2, "s": 3, "r": 1.5, "big": True}
    only = Filter(output="o", events=("c",), compute=(("r", Expression("s * 2")),), keep_params=False)
    assert dict(derived([only], [ev(0, "c", s=2)])[0].params) == {"r": 4}


def test_filter_runtime_errors_name_the_expression():
    op = Filter(output="o", events=("c",), compute=(("r", Expression("s / n")),))
    with pytest.raises(EventError, match="division by zero") as exc:
        derived([op], [ev(0, "c", s=1, n=0)])
    assert exc.value.field == "filter 'o'.compute.r"


# ---------------------------------------------------------------------------- per robot
def test_per_robot_keeps_separate_state():
    shared = FollowedBy(output="s", first="w", second="!m", within=2.0)
    per = FollowedBy(output="s", first="w", second="!m", within=2.0, per_robot=True)
    stream = [ev(0, "w", "r1"), ev(1, "m", "r2"), ev(5, "w", "r2"), ev(6, "m", "r2")]
    assert tt(derived([shared], stream, until=10)) == []
    out = derived([per], stream, until=10)
    assert [(e.time, e.robot) for e in out] == [(2.0, "r1")]


def test_per_robot_negation_starts_at_the_robots_first_event():
    op = Negation(output="quiet", event="a", within=2.0, per_robot=True)
    out = derived([op], [ev(1, "a", "r1"), ev(3, "a", "r2")], until=10)
    assert [(e.time, e.robot) for e in out] == [(3.0, "r1"), (5.0, "r2")]


# ---------------------------------------------------------------------------- engine
def test_engine_refuses_events_out_of_time_order():
    eng = Engine([])
    eng.push(ev(2))
    with pytest.raises(EventError, match="before the clock") as exc:
        eng.push(ev(1))
    assert exc.value.field == "time"
    with pytest.raises(EventError, match="before the clock"):
        eng.advance(1.0)


def test_delivery_is_breadth_first_in_definition_order():
    # b is raised from a; both c-operators see a before b
    ops = [
        Or(output="b", events=("a",)),
        Or(output="c1", events=("a", "b")),
        Or(output="c2", events=("b", "a")),
    ]
    eng = Engine(ops)
    eng.push(ev(0))
    assert [e.type for e in eng.events] == ["a", "b", "c1", "c2", "c1", "c2"]
    assert [e.sub_events[0].type for e in eng.events[2:]] == ["a", "a", "b", "b"]


def test_raised_events_carry_the_definition_fields():
    op = Or(output="x.y", events=("a",), criticality="warning", tags=("t1",), text="from {k}")  # type: ignore[arg-type]
    out = derived([op], [ev(0, k="a")])
    assert out[0].criticality is Criticality.WARNING and out[0].tags == ("t1",)
    assert out[0].message() == "from a"


# ---------------------------------------------------------------------------- split invariance
def _rules():
    return [
        Change(output="v.up", input="v", value="x", delta=0.5, direction="increase"),
        Negation(output="no.a", event="a", within=1.5),
        And(output="ab", events=("a", "b"), within=1.0),
        Or(output="aorc", events=("a", "c"), once_per_instant=True),
        FollowedBy(output="a.then.b", first="a", second="b", within=2.0, interrupt=("c",)),
        FollowedBy(output="a.not.b", first="a", second="!b", within=Expression("1 + x"), max_pending=2),
        FollowedBy(output="ab.then.c", first="ab", second="c"),
        Count(output="n.ab", events=("a", "b"), within=2.0),
        Count(output="last.c", events=("c", "v.up"), last=2, at_least=2),
        Gather(output="coll", require={"a": 2, "c": 1}, within=4.0),  # type: ignore[arg-type]
        Filter(output="f", events=("n.ab",), condition=Expression("count >= 2")),
        FollowedBy(output="per", first="a", second="!c", within=1.0, per_robot=True),
        SignOfLife(event="b", period=0.5, factor=2.0, periods={"r1": 1.0}),  # type: ignore[arg-type]
    ]


stream_strategy = st.lists(
    st.tuples(
        st.sampled_from([0.0, 0.0, 0.25, 0.5, 1.0, 1.5, 2.5]),
        st.sampled_from(["a", "b", "c", "v"]),
        st.sampled_from(["r1", "r2"]),
        st.integers(0, 4),
    ),
    max_size=40,
)


def _build(items):
    t = 0.0
    out = []
    for dt, typ, robot, x in items:
        t += dt
        out.append(Event(typ, t, robot, params={"x": x}))
    return out


fractions = st.sampled_from([0.0, 1.0, 0.5]) | st.floats(0, 1)


@settings(max_examples=150, deadline=None)
@given(stream_strategy, st.lists(st.tuples(st.integers(0, 40), fractions), max_size=8), st.floats(0, 3))
@example([(0.0, "a", "r1", 0), (1.5, "a", "r1", 0)], [(1, 1.0)], 0.0)
def test_output_is_invariant_to_how_the_stream_is_split_into_advance_calls(items, cuts, tail):
    events = _build(items)
    end = (events[-1].time if events else 0.0) + tail
    whole = Engine(_rules())
    whole.run(events)
    whole.finish(end)

    split = Engine(_rules())
    cut_at = sorted({min(i, len(events)) for i, _ in cuts})
    pos = 0
    for (_, frac), at in zip(sorted(cuts), cut_at, strict=False):
        split.run(events[pos:at])
        pos = at
        lo = split.clock
        hi = events[at].time if at < len(events) else end
        split.advance(lo + frac * (hi - lo))
    split.run(events[pos:])
    split.finish(end)
    assert split.events == whole.events


def test_expired_matches_do_not_accumulate():
    op = FollowedBy(output="ab", first="a", second="b", within=1.0)
    eng = Engine([op])
    eng.run([ev(0.5 * k, "a") for k in range(1000)])
    runtime = eng._subs["a"][0].__self__  # type: ignore[attr-defined]
    assert len(runtime._pending) <= 40
    eng.push(ev(500.0, "b"))
    assert tt(eng.events[-2:]) == [("b", 500.0), ("ab", 500.0)]
    assert eng.events[-1].sub_events[0].time == 499.0
