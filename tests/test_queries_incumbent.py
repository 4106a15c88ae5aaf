import sys
from pathlib import Path

import pytest

from tasking.io import load_instance
from tasking.planning.milp import PlanIncumbent
from tasking.queries import (
    CONTINUE,
    INCUMBENT_TYPE,
    STOP,
    AnsweredBy,
    FakeClock,
    IncumbentSupervisor,
    Mode,
    ModePolicy,
    PlotUnavailableError,
    QueryError,
    QueryManager,
    incumbent_query,
    render_routes_png,
    room_clusters,
    routes_separated,
    stop_when_any,
    stop_when_gap_below,
    stop_when_rooms_separated,
)

ROOT = Path(__file__).resolve().parents[1]
RIGHT = [str(i) for i in range(1, 10)]
LEFT = [str(i) for i in range(10, 19)]
MIXED = {"uav1": ("1", "2", "10", "11", "3"), "uav2": ("4", "12", "5")}
SEPARATED = {"uav1": tuple(LEFT), "uav2": tuple(RIGHT)}


@pytest.fixture(scope="module")
def two_rooms():
    return load_instance(ROOT / "instances" / "two_rooms.json")


def inc(t, objective, gap=0.5, routes=None):
    return PlanIncumbent(t, objective, objective - 10.0, gap, dict(routes or MIXED))


def supervisor(t_veto=5.0, **kw):
    clk = FakeClock()
    mgr = QueryManager(ModePolicy(), clock=clk)  # default SD: the query's own AV proposal applies
    return IncumbentSupervisor(mgr, t_veto=t_veto, **kw), mgr, clk


def test_incumbent_query_fields():
    q = incumbent_query(MIXED, -1716.6, 0.02, 12.5, b"\x89PNG", 7.0, bound=-1750.0)
    assert q.type == INCUMBENT_TYPE and q.options == (STOP, CONTINUE) and q.suggestion == CONTINUE
    assert q.default_mode is Mode.AV and q.t_veto == 7.0 and q.image == b"\x89PNG"
    assert q.payload["routes"]["uav1"] == ("1", "2", "10", "11", "3")
    assert (q.payload["objective"], q.payload["gap"], q.payload["elapsed"], q.payload["bound"]) == (
        -1716.6,
        0.02,
        12.5,
        -1750.0,
    )
    assert "2.00%" in q.description
    unknown = incumbent_query(MIXED, 0.0, float("inf"), 0.0, None, 1.0, bound=float("nan"))
    assert unknown.payload["gap"] is None and unknown.payload["bound"] is None
    assert unknown.to_event(0.0).params["payload"]["gap"] is None
    with pytest.raises(QueryError) as exc:
        incumbent_query(MIXED, float("inf"), 0.1, 0.0, None, 1.0)
    assert exc.value.field == "objective"
    with pytest.raises(QueryError) as exc:
        incumbent_query({"uav1": [1]}, 1.0, 0.1, 0.0, None, 1.0)
    assert exc.value.field == "routes.uav1[0]"


def test_each_incumbent_is_an_av_query_answered_continue_by_timeout():
    sup, mgr, clk = supervisor()
    assert sup(inc(0.5, -100.0)) is False
    (p,) = mgr.pending()
    assert p.mode is Mode.AV and p.deadline == 5.0 and p.suggestion == CONTINUE
    clk.advance(5)
    assert sup.poll() is False
    assert sup(inc(6.0, -200.0)) is False
    assert [e.answer for e in sup.history] == [CONTINUE, None]
    assert mgr.log.decisions()[0].answered_by is AnsweredBy.TIMEOUT
    assert sup.chosen is None and not sup.stopped


def test_stop_on_an_older_incumbent_returns_that_one_as_chosen():
    sup, mgr, clk = supervisor(t_veto=10.0)
    first, second, third = inc(0.1, -100.0), inc(2.0, -150.0), inc(4.0, -160.0)
    assert sup(first) is False
    clk.advance(2)
    assert sup(second) is False  # the first query stays open
    assert len(mgr.pending()) == 2
    clk.advance(1)
    mgr.answer(sup.history[0].query.id, STOP)  # the supervisor stops on the first one
    assert sup.on_interrupt_poll() is True  # a backend's interrupt hook sees it between incumbents
    assert sup(third) is True and sup.chosen is first
    assert sup.chosen_query.id == sup.history[0].query.id
    assert [e.answer for e in sup.history] == [STOP, None]  # no query for the third: already stopped
    assert sup.close() == 1 and mgr.pending() == ()
    assert sup.history[1].answer is None


def test_a_veto_of_continue_means_stop():
    sup, mgr, clk = supervisor()
    sup(inc(0.1, -100.0))
    second = inc(1.0, -120.0)
    sup(second)
    clk.advance(1)
    mgr.veto(sup.history[1].query.id)
    assert sup.poll() and sup.chosen is second


def test_earliest_stop_wins():
    sup, mgr, clk = supervisor(t_veto=10)
    a, b = inc(0.1, -1.0), inc(0.2, -2.0)
    sup(a)
    sup(b)
    clk.advance(1)
    mgr.answer(sup.history[1].query.id, STOP)
    clk.advance(1)
    mgr.answer(sup.history[0].query.id, STOP)
    assert sup.poll() and sup.chosen is b


def test_gap_rule_answers_as_algorithm():
    sup, mgr, _ = supervisor(rule=stop_when_gap_below(0.01))
    assert mgr.policy.mode_for(incumbent_query(MIXED, 0, 0, 0, None, 1)) is Mode.AA
    assert sup(inc(0.1, -100.0, gap=0.5)) is False
    assert sup(inc(0.2, -110.0, gap=float("inf"))) is False
    last = inc(0.3, -120.0, gap=0.005)
    assert sup(last) is True and sup.chosen is last
    assert [d.answered_by for d in mgr.log.decisions()] == [AnsweredBy.ALGORITHM] * 3
    with pytest.raises(QueryError) as exc:
        stop_when_gap_below(-1)
    assert exc.value.field == "threshold"


def test_room_clusters_of_two_rooms(two_rooms):
    clusters = room_clusters(two_rooms)
    assert {clusters[t] for t in RIGHT} == {0} and {clusters[t] for t in LEFT} == {1}


def test_rooms_separated_rule_on_two_rooms(two_rooms):
    rule = stop_when_rooms_separated(two_rooms)
    clusters = rule.clusters
    assert not routes_separated(clusters, MIXED)
    assert routes_separated(clusters, SEPARATED)
    both_right = {"uav1": ("1", "2"), "uav2": ("3", "4")}
    assert routes_separated(clusters, both_right)
    assert not routes_separated(clusters, both_right, distinct=True)
    assert not routes_separated(clusters, {"uav1": (), "uav2": ()})  # nothing planned yet
    assert routes_separated(clusters, {"uav1": (), "uav2": tuple(LEFT)})
    assert not routes_separated(clusters, {"uav1": (), "uav2": tuple(LEFT)}, all_robots=True)
    assert routes_separated(clusters, SEPARATED, distinct=True, all_robots=True)
    strict = stop_when_rooms_separated(two_rooms, all_robots=True)
    assert strict(incumbent_query({"uav1": ("2",), "uav2": ()}, -95.0, 1.0, 0.5, None, 1)) == CONTINUE
    assert strict(incumbent_query(SEPARATED, -1700.0, 0.1, 2.0, None, 1)) == STOP

    sup, mgr, _ = supervisor(rule=rule)
    assert sup(inc(0.1, -1000.0, routes=MIXED)) is False
    assert sup.history[-1].answer == CONTINUE
    good = inc(0.2, -1700.0, routes=SEPARATED)
    assert sup(good) is True and sup.chosen is good and sup.history[-1].answer == STOP


def test_combined_rules(two_rooms):
    rule = stop_when_any(stop_when_gap_below(0.001), stop_when_rooms_separated(two_rooms))
    assert rule(incumbent_query(MIXED, 0, 0.0001, 0, None, 1)) == STOP
    assert rule(incumbent_query(SEPARATED, 0, 0.5, 0, None, 1)) == STOP
    assert rule(incumbent_query(MIXED, 0, 0.5, 0, None, 1)) == CONTINUE
    with pytest.raises(QueryError):
        stop_when_any()


def test_png_rendering(two_rooms):
    pytest.importorskip("matplotlib")
    png = render_routes_png(two_rooms, SEPARATED, "separated")
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    sup, mgr, _ = supervisor(render=True, instance=two_rooms)
    sup(inc(0.1, -100.0))
    (p,) = mgr.pending()
    assert p.query.image.startswith(b"\x89PNG")
    assert p.query.to_event().image.media_type == "image/png"
    with pytest.raises(QueryError) as exc:
        render_routes_png(two_rooms, {"uav9": ()}, "")
    assert exc.value.field == "routes.uav9"


def test_png_rendering_without_matplotlib_names_the_extra(two_rooms, monkeypatch):
    for name in ("matplotlib", "matplotlib.figure", "matplotlib.backends.backend_agg"):
        monkeypatch.setitem(sys.modules, name, None)
    with pytest.raises(PlotUnavailableError, match=r"tasking\[plot\]"):
        render_routes_png(two_rooms, SEPARATED, "x")
    with pytest.raises(PlotUnavailableError, match=r"tasking\[plot\]"):  # before the solve, not inside it
        IncumbentSupervisor(QueryManager(clock=FakeClock()), two_rooms, render=True)


def test_supervisor_argument_errors(two_rooms):
    mgr = QueryManager(clock=FakeClock())
    with pytest.raises(QueryError) as exc:
        IncumbentSupervisor(mgr, render=True)
    assert exc.value.field == "instance"
    with pytest.raises(QueryError) as exc:
        IncumbentSupervisor(mgr, two_rooms, t_veto=-1)
    assert exc.value.field == "t_veto"
    with pytest.raises(QueryError) as exc:
        IncumbentSupervisor("mgr")  # type: ignore[arg-type]
    assert exc.value.field == "manager"


def test_planner_stops_on_the_rule_and_returns_the_chosen_incumbent(two_rooms):
    from tasking.planning.milp import Planner

    sup, _, _ = supervisor(rule=stop_when_rooms_separated(two_rooms, all_robots=True))
    plan = Planner().solve(two_rooms, 5, callback=sup)
    assert sup.chosen is not None
    assert routes_separated(room_clusters(two_rooms), sup.chosen.routes, all_robots=True)
    assert {r: tuple(v) for r, v in plan.routes.items()} == {
        r: tuple(v) for r, v in sup.chosen.routes.items()
    }
