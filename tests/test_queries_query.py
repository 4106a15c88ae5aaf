import json
import math

import numpy as np
import pytest

from tasking.events import Criticality, Event, event_from_json
from tasking.queries import FakeClock, Mode, NumericRange, Query, QueryError, SystemClock
from tasking.queries.clock import is_real_time


def q(**kw):
    base = {
        "type": "rescue.victim.verify",
        "description": "Is it a victim?",
        "options": ("confirm", "reject"),
    }
    base.update(kw)
    return Query(**base)


# ---------------------------------------------------------------------------- clocks
def test_fake_clock_moves_only_when_advanced():
    clk = FakeClock(3.0)
    assert clk.now() == 3.0
    assert clk.advance(2) == 5.0
    assert clk.now() == 5.0
    assert clk.advance(0) == 5.0
    assert not is_real_time(clk)


@pytest.mark.parametrize("dt", [-1, math.inf, math.nan, "1", True])
def test_fake_clock_refuses_bad_steps(dt):
    with pytest.raises(QueryError) as exc:
        FakeClock().advance(dt)
    assert exc.value.field == "dt"


def test_system_clock_is_monotonic_and_real_time():
    clk = SystemClock()
    a = clk.now()
    assert clk.now() >= a
    assert is_real_time(clk)


# ---------------------------------------------------------------------------- queries
def test_query_fields_are_validated_and_frozen():
    query = q(suggestion="confirm", tags=["victim"], payload={"score": np.float64(0.7), "xs": [1, 2]})
    assert query.options == ("confirm", "reject")
    assert query.tags == ("victim",)
    assert query.payload["xs"] == (1, 2)
    assert isinstance(query.payload["score"], float)
    with pytest.raises(TypeError):
        query.payload["new"] = 1  # type: ignore[index]
    with pytest.raises(AttributeError):
        query.type = "x"  # type: ignore[misc]


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"type": "bad type"}, "type"),
        ({"description": " "}, "description"),
        ({"options": ()}, "options"),
        ({"options": ("a", "a")}, "options"),
        ({"options": ("a", 3)}, "options[1]"),
        ({"options": "ab"}, "options"),
        ({"suggestion": "maybe"}, "suggestion"),
        ({"tags": ("x", "x")}, "tags"),
        ({"tags": (" x",)}, "tags[0]"),
        ({"payload": {"v": math.nan}}, "payload.v"),
        ({"payload": {"v": object()}}, "payload.v"),
        ({"payload": {"a": {"b": [1, math.inf]}}}, "payload.a.b[1]"),
        ({"robot": "two words"}, "robot"),
        ({"t_veto": -1}, "t_veto"),
        ({"default_mode": "XX"}, "default_mode"),
        ({"location": (1,)}, "location"),
        ({"image": "png"}, "image"),
        ({"id": 0}, "id"),
        ({"criticality": "fatal"}, "criticality"),
    ],
)
def test_query_errors_name_the_field(kw, field):
    with pytest.raises(QueryError) as exc:
        q(**kw)
    assert exc.value.field == field


def test_numeric_range_answers():
    r = NumericRange(0.5, 2.0)
    assert r.check(1) == 1.0 and r.lower == 0.5
    with pytest.raises(QueryError, match=r"\[0.5, 2\]"):
        r.check(3)
    ir = NumericRange(0.5, 4, integer=True)
    assert ir.check(3.0) == 3 and isinstance(ir.check(3.0), int)
    assert ir.lower == 1
    with pytest.raises(QueryError, match="whole"):
        ir.check(2.5)
    with pytest.raises(QueryError) as exc:
        NumericRange(3, 1)
    assert exc.value.field == "options.high"
    with pytest.raises(QueryError, match="no whole number"):
        NumericRange(0.2, 0.8, integer=True)


def test_default_answer_order():
    assert q().default_answer() == "confirm"
    assert q(suggestion="reject").default_answer() == "reject"
    assert q(options=NumericRange(2, 5)).default_answer() == 2.0
    assert q(options=NumericRange(2, 5), suggestion=4).default_answer() == 4.0


def test_to_event_is_an_event_with_the_query_in_params():
    query = q(
        suggestion="confirm",
        tags=("victim",),
        payload={"victim": "v1"},
        robot="r1",
        criticality=Criticality.WARNING,
        location=(1, 2),
        image=b"\x89PNG...",
        t_veto=4,
        description="Victim {v1}? 100% sure",
        id=7,
        time=12.5,
    )
    ev = query.to_event()
    assert isinstance(ev, Event)
    assert ev.type == "rescue.victim.verify" and ev.time == 12.5 and ev.robot == "r1"
    assert ev.tags == ("victim",) and ev.criticality is Criticality.WARNING
    assert ev.message() == "Victim {v1}? 100% sure"  # braces survive the template
    assert ev.params["query_id"] == 7 and ev.params["suggestion"] == "confirm"
    assert ev.params["options"] == ("confirm", "reject")
    assert ev.params["payload"]["victim"] == "v1"
    assert ev.image is not None and ev.image.data == b"\x89PNG..."
    back = event_from_json(ev.to_json())
    assert back == ev


def test_to_event_needs_a_time():
    with pytest.raises(QueryError) as exc:
        q().to_event()
    assert exc.value.field == "time"
    assert q().to_event(3.0).time == 3.0
    assert q(options=NumericRange(0, 1)).to_event(0.0).params["options"]["high"] == 1.0


def test_to_dict_is_json():
    d = q(options=NumericRange(0, 10, integer=True), suggestion=3, default_mode=Mode.AV).to_dict()
    assert json.loads(json.dumps(d)) == d
    assert d["options"] == {"low": 0.0, "high": 10.0, "integer": True}
    assert d["default_mode"] == "AV" and d["suggestion"] == 3


def test_repr_leaves_out_the_image():
    assert "image=" not in repr(q(image=b"x" * 10_000))
