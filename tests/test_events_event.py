import dataclasses
import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tasking.events import (
    Criticality,
    Event,
    EventError,
    Image,
    MapExcerpt,
    Params,
    event_from_dict,
    event_from_json,
    event_to_dict,
    event_to_json,
)

# ---------------------------------------------------------------------------- strategies
_ALNUM = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-"
segment = st.text(alphabet=_ALNUM, min_size=1, max_size=6)
event_type = st.lists(segment, min_size=1, max_size=3).map(".".join)
robot = st.text(alphabet="abcdefghijklmnopqrstuvwxyz0123456789_", min_size=1, max_size=6)
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
scalar = st.none() | st.booleans() | st.integers(-(10**12), 10**12) | finite | st.text(max_size=8)
json_value = st.recursive(
    scalar,
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(min_size=1, max_size=5), inner, max_size=3)
    ),
    max_leaves=6,
)
params = st.dictionaries(st.text(alphabet="abcdefghij", min_size=1, max_size=5), json_value, max_size=4)
point = st.lists(finite, min_size=2, max_size=3).map(tuple)
tags = st.lists(st.text(min_size=1, max_size=6).map(str.strip).filter(bool), max_size=3, unique=True).map(
    tuple
)
image = st.builds(Image, data=st.binary(max_size=40)) | st.builds(
    Image, uri=st.text(min_size=1, max_size=10), media_type=st.sampled_from(["image/png", "image/jpeg"])
)
cells = st.integers(1, 3).flatmap(
    lambda w: st.lists(
        st.lists(st.integers(-1, 100), min_size=w, max_size=w).map(tuple), min_size=1, max_size=3
    )
)
map_excerpt = st.builds(
    MapExcerpt,
    origin=point,
    resolution=st.floats(0.01, 10.0),
    cells=cells.map(tuple),
    path=st.lists(point, max_size=3).map(tuple),
)


@st.composite
def events(draw: st.DrawFn, depth: int = 1) -> Event:
    p = draw(params)
    text = None
    if draw(st.booleans()):
        names = list(p)
        text = (
            "note" + "".join(f" {{{n}}}" for n in draw(st.lists(st.sampled_from(names), max_size=2)))
            if names
            else "plain"
        )
    subs: tuple[Event, ...] = ()
    if depth > 0:
        subs = tuple(draw(st.lists(events(depth=depth - 1), max_size=2)))
    return Event(
        type=draw(event_type),
        time=draw(st.floats(-1e12, 1e12)),  # the documented range of event times
        robot=draw(robot),
        criticality=draw(st.sampled_from(list(Criticality))),
        tags=draw(tags),
        location=draw(st.none() | point),
        image=draw(st.none() | image),
        map=draw(st.none() | map_excerpt),
        sub_events=subs,
        text=text,
        params=p,
    )


# ---------------------------------------------------------------------------- round trip
@settings(max_examples=100, deadline=None)
@given(events())
def test_json_round_trip(ev):
    line = event_to_json(ev)
    assert "\n" not in line
    back = event_from_json(line)
    assert back == ev
    assert event_to_json(back) == line
    assert hash(back) == hash(ev)


@settings(max_examples=50, deadline=None)
@given(events())
def test_dict_round_trip_is_plain_json(ev):
    d = event_to_dict(ev)
    assert json.loads(json.dumps(d)) == d
    assert event_from_dict(d) == ev


def test_defaults_are_left_out_of_json():
    assert event_to_dict(Event("a.b", 1.5, "r1")) == {"type": "a.b", "time": 1.5, "robot": "r1"}
    d = event_to_dict(Event("a.b", 1, "r1", criticality=Criticality.ERROR, tags=("x",)))
    assert d == {"type": "a.b", "time": 1.0, "robot": "r1", "criticality": "error", "tags": ["x"]}


def test_image_bytes_are_base64_and_file_references_stay_references():
    ev = Event("victim.found", 2.0, "r1", image=Image(data=b"\x89PNG\x00\xff"))
    d = event_to_dict(ev)
    assert d["image"] == {"data": "iVBORwD/", "media_type": "image/png"}
    ref = Event("victim.found", 2.0, "r1", image=Image(uri="images/v1.png"))
    assert event_to_dict(ref)["image"] == {"uri": "images/v1.png", "media_type": "image/png"}
    assert event_from_dict(d).image == Image(data=b"\x89PNG\x00\xff")


# ---------------------------------------------------------------------------- immutability
def test_events_are_immutable_and_params_frozen():
    ev = Event("a.b", 0.0, "r1", params={"v": [1, 2, {"k": [3]}]})
    with pytest.raises(dataclasses.FrozenInstanceError):
        ev.time = 1.0  # type: ignore[misc]
    assert ev.params["v"] == (1, 2, Params({"k": (3,)}))
    with pytest.raises(TypeError):
        ev.params["v"] = 3  # type: ignore[index]
    assert isinstance(hash(ev), int)


def test_lists_become_tuples():
    ev = Event("a.b", 0, "r1", tags=["x", "y"], location=[1, 2])  # type: ignore[arg-type]
    assert ev.tags == ("x", "y") and ev.location == (1.0, 2.0) and ev.time == 0.0


def test_message_fills_the_parameterised_text():
    ev = Event("victim.found", 3.0, "r1", text="victim with {certainty} certainty", params={"certainty": 0.8})
    assert ev.message() == "victim with 0.8 certainty"
    assert Event("a", 0, "r").message() == ""


# ---------------------------------------------------------------------------- validation names the field
@pytest.mark.parametrize(
    ("kwargs", "field", "needle"),
    [
        ({"type": "victim..found"}, "type", "dotted name"),
        ({"type": ""}, "type", "dotted name"),
        ({"type": "!x"}, "type", "dotted name"),
        ({"time": math.nan}, "time", "NaN"),
        ({"time": math.inf}, "time", "finite"),
        ({"time": "3"}, "time", "number"),
        ({"time": True}, "time", "number"),
        ({"robot": "two words"}, "robot", "without spaces"),
        ({"criticality": "fatal"}, "criticality", "information, warning, error"),
        ({"tags": "victim"}, "tags", "list"),
        ({"tags": ("a", "a")}, "tags", "twice"),
        ({"tags": ("",)}, "tags[0]", "non-empty"),
        ({"location": (1.0,)}, "location", "2 or 3"),
        ({"location": (1.0, math.nan)}, "location[1]", "NaN"),
        ({"text": "{missing}"}, "text", "names no entry"),
        ({"text": "{0}"}, "text", "plain name"),
        ({"params": {"v": math.inf}}, "params.v", "finite"),
        ({"params": {"v": object()}}, "params.v", "JSON value"),
        ({"sub_events": ("x",)}, "sub_events[0]", "Event"),
    ],
)
def test_invalid_events_name_the_field(kwargs, field, needle):
    base = {"type": "a.b", "time": 1.0, "robot": "r1"}
    base.update(kwargs)
    with pytest.raises(EventError) as exc:
        Event(**base)
    assert exc.value.field == field
    assert needle in str(exc.value)


@pytest.mark.parametrize(
    ("obj", "field"),
    [
        ({"type": "a", "time": 1, "robot": "r", "colour": 1}, "colour"),
        ({"time": 1, "robot": "r"}, "type"),
        ({"type": "a", "time": "x", "robot": "r"}, "time"),
        ({"type": "a", "time": 1, "robot": "r", "image": {"data": "**"}}, "image.data"),
        ({"type": "a", "time": 1, "robot": "r", "map": {"resolution": 0, "cells": [[0]]}}, "map.resolution"),
        ({"type": "a", "time": 1, "robot": "r", "map": {"cells": [[0, 1], [0]]}}, "map.cells[1]"),
        (
            {
                "type": "a",
                "time": 1,
                "robot": "r",
                "sub_events": [{"type": "b", "time": 1, "robot": "r", "x": 0}],
            },
            "sub_events[0].x",
        ),
    ],
)
def test_event_from_dict_names_the_field(obj, field):
    with pytest.raises(EventError) as exc:
        event_from_dict(obj)
    assert exc.value.field == field


def test_invalid_json_line():
    with pytest.raises(EventError, match="not valid JSON"):
        event_from_json("{not json", "line 3")


def test_image_needs_exactly_one_source():
    with pytest.raises(EventError, match="exactly one"):
        Image()
    with pytest.raises(EventError, match="exactly one"):
        Image(data=b"x", uri="a.png")


def test_criticality_is_ordered_and_has_labels_and_tags():
    assert Criticality.INFORMATION < Criticality.WARNING < Criticality.ERROR
    assert [c.label for c in Criticality] == ["information", "warning", "error"]
    assert Criticality.WARNING.tag == "criticality.warning"
    assert Criticality.parse("error") is Criticality.ERROR
