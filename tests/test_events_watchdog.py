import pytest

from tasking.events import Criticality, Engine, Event, EventError, SignOfLife


def sol(t, robot):
    return Event("signOfLife", float(t), robot)


def raised(op, events, until):
    eng = Engine([op])
    eng.run(events)
    eng.finish(until)
    return [e for e in eng.events if e.type != "signOfLife"]


def test_warning_after_a_multiple_of_the_period_once_per_silence():
    op = SignOfLife(period=1.0, factor=3.0)
    # r1 signs every second until 4, then silent; r2 signs every second throughout
    events = sorted(
        [sol(t, "r1") for t in range(5)] + [sol(t + 0.5, "r2") for t in range(12)],
        key=lambda e: e.time,
    )
    out = raised(op, events, until=12)
    assert [(e.type, e.time, e.robot) for e in out] == [("signOfLife.missing", 7.0, "r1")]
    w = out[0]
    assert w.criticality is Criticality.WARNING
    assert dict(w.params) == {"last_seen": 4.0, "period": 1.0, "factor": 3.0, "silence": 3.0}


def test_a_sign_just_at_the_limit_is_in_time():
    op = SignOfLife(period=1.0, factor=2.0)
    assert raised(op, [sol(0, "r1"), sol(2, "r1"), sol(4, "r1")], until=4) == []
    assert [e.time for e in raised(op, [sol(0, "r1"), sol(2.01, "r1")], until=2.01)] == [2.0]


def test_expected_robots_are_watched_from_the_start_with_their_own_period():
    op = SignOfLife(period=1.0, factor=3.0, periods={"uav1": 2.0, "ugv1": 0.5})  # type: ignore[arg-type]
    out = raised(op, [sol(1, "ugv1")], until=10)
    assert [(e.time, e.robot) for e in out] == [(2.5, "ugv1"), (6.0, "uav1")]
    assert out[1].params["last_seen"] is None and out[1].params["silence"] == 6.0


def test_restored_event_when_the_sign_comes_back():
    op = SignOfLife(period=1.0, factor=2.0, restored="signOfLife.restored")
    out = raised(op, [sol(0, "r1"), sol(5, "r1"), sol(6, "r1")], until=6)
    assert [(e.type, e.time) for e in out] == [("signOfLife.missing", 2.0), ("signOfLife.restored", 5.0)]
    assert out[1].criticality is Criticality.INFORMATION
    assert dict(out[1].params) == {"last_seen": 0.0, "silence": 5.0}


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"factor": 0.5}, "factor"), ({"period": 0}, "period"), ({"periods": {"r 1": 1.0}}, "periods")],
)
def test_watchdog_errors_name_the_field(kwargs, field):
    with pytest.raises(EventError) as exc:
        SignOfLife(**kwargs)
    assert exc.value.field == f"watchdog 'signOfLife.missing'.{field}"
