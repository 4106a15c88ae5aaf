import json

import pytest

from tasking.queries import (
    AnsweredBy,
    Decision,
    DecisionLog,
    FakeClock,
    Mode,
    ModePolicy,
    NumericRange,
    Query,
    QueryError,
    QueryManager,
)

T = "rescue.object.recognize"


def q(**kw):
    return Query(T, "victim or radiator?", ("victim", "false_positive"), suggestion="victim", **kw)


def run(mgr, clk, pattern):
    """One query per letter: t timeout, v veto, c confirm, o answer the other, s answer the suggestion."""
    for ch in pattern:
        h = mgr.ask(q(payload={"score": 0.8}))
        if ch == "t":
            clk.advance(mgr.t_veto)
            mgr.poll()
        elif ch == "v":
            mgr.veto(h.id)
        elif ch == "c":
            mgr.confirm(h.id)
        elif ch == "o":
            mgr.answer(h.id, "false_positive")
        elif ch == "s":
            mgr.answer(h.id, "victim")
        assert h.done()
    return mgr


def make(mode):
    clk = FakeClock()
    return QueryManager(ModePolicy(mode), clock=clk, t_veto=2.0), clk


def test_log_records_state_options_suggestion_answer_who_and_times():
    mgr, clk = make(Mode.AV)
    clk.advance(10)
    h = mgr.ask(q(payload={"score": 0.8}, tags=("victim",), robot="r2"))
    clk.advance(1.25)
    mgr.veto(h.id)
    (d,) = mgr.log.decisions()
    assert d.query_id == h.id and d.query_type == T and d.mode is Mode.AV
    assert d.options == ("victim", "false_positive") and d.suggestion == "victim"
    assert d.answer == "false_positive" and d.answered_by is AnsweredBy.SUPERVISOR
    assert (d.asked_at, d.answered_at, d.delay) == (10.0, 11.25, 1.25)
    assert d.state == {"score": 0.8} and d.vetoed and d.tags == ("victim",) and d.robot == "r2"
    assert d.description == "victim or radiator?"


def test_veto_rates_per_type():
    mgr, clk = make(Mode.AV)
    run(mgr, clk, "ttttvvcots")  # 2 vetoes + 1 other answer (a veto in AV) of 10
    s = mgr.log.stats(T)
    assert (s.decisions, s.rated, s.timeouts, s.confirmations) == (10, 10, 5, 2)
    assert s.vetoes == 3 and s.overrides == 0
    assert mgr.log.veto_rate(T) == pytest.approx(0.3)
    mgr.policy.set_type(T, Mode.AD)
    mgr.ask(q())
    assert mgr.log.stats(T).rated == 10  # autonomous decisions give no feedback
    other = Query("soccer.tactics.change", "switch?", ("a", "b"), default_mode=Mode.AD)
    assert mgr.ask(other).done()
    assert mgr.log.veto_rates() == {T: pytest.approx(0.3), "soccer.tactics.change": None}


def test_sd_and_ac_overrides_count_as_rejections():
    mgr, clk = make(Mode.AC)
    run(mgr, clk, "ccco")
    s = mgr.log.stats(T)
    assert (s.overrides, s.vetoes, s.rated) == (1, 0, 4)
    assert s.veto_rate == 0.25
    mgr.policy.default = Mode.SD
    run(mgr, clk, "so")
    assert mgr.log.stats(T).by_mode == {"AC": 4, "SD": 2}


def test_promotion_sd_ac_to_av_to_aa_and_back():
    mgr, clk = make(Mode.SD)
    run(mgr, clk, "s" * 9)
    p = mgr.log.promotion(T, min_decisions=10)
    assert not p.changes and p.suggested is Mode.SD and p.decisions == 9
    run(mgr, clk, "s")
    p = mgr.log.promotion(T, min_decisions=10)
    assert p.changes and (p.current, p.suggested) == (Mode.SD, Mode.AV) and p.veto_rate == 0.0
    mgr.policy.default = p.suggested  # the test phase
    run(mgr, clk, "t" * 8)
    assert not mgr.log.promotion(T, min_decisions=10).changes  # only 8 AV decisions yet
    run(mgr, clk, "tv")
    p = mgr.log.promotion(T, min_decisions=10, promote_below=0.15)
    assert (p.current, p.suggested, p.veto_rate) == (Mode.AV, Mode.AA, 0.1)
    assert not mgr.log.promotion(T, min_decisions=10).changes  # 10 % is not below 10 %
    run(mgr, clk, "vvvvv")
    p = mgr.log.promotion(T, min_decisions=10)
    assert p.suggested is Mode.AC and p.veto_rate == pytest.approx(6 / 15)
    p = mgr.log.promotion(T, min_decisions=5, window=5)
    assert p.veto_rate == 1.0 and p.decisions == 5 and p.suggested is Mode.AC
    assert mgr.log.promotion(T, Mode.AC, min_decisions=1).reason.startswith("0 of 1")
    assert mgr.log.promotion(T, Mode.AA).suggested is Mode.AA


def test_promotion_ac_demoted_to_sd():
    mgr, clk = make(Mode.AC)
    run(mgr, clk, "oooc")
    p = mgr.log.promotion(T, min_decisions=4)
    assert (p.current, p.suggested) == (Mode.AC, Mode.SD)


def test_promotion_errors():
    log = DecisionLog()
    with pytest.raises(QueryError) as exc:
        log.promotion(T)
    assert exc.value.field == "current"
    for kw, field in [
        ({"min_decisions": 0}, "min_decisions"),
        ({"promote_below": 2}, "promote_below"),
        ({"promote_below": 0.5, "demote_above": 0.2}, "promote_below"),
        ({"window": 3}, "window"),
    ]:
        with pytest.raises(QueryError) as exc:
            log.promotion(T, Mode.AV, **kw)
        assert exc.value.field == field


def test_json_export_round_trip(tmp_path):
    mgr, clk = make(Mode.AV)
    run(mgr, clk, "tvc")
    mgr.policy.default = Mode.SD
    h = mgr.ask(Query("drc.tool.force", "grip force?", NumericRange(0, 10), payload={"state": "grab"}))
    mgr.answer(h.id, 7.5)
    path = tmp_path / "decisions.json"
    mgr.log.save(path)
    data = json.loads(path.read_text())
    assert [d["answered_by"] for d in data["decisions"]] == [
        "timeout",
        "supervisor",
        "supervisor",
        "supervisor",
    ]
    assert data["stats"][T]["veto_rate"] == pytest.approx(1 / 3)
    assert data["decisions"][-1]["options"] == {"low": 0.0, "high": 10.0, "integer": False}
    back = DecisionLog.load(path)
    assert back.decisions() == mgr.log.decisions()
    assert back.to_dict() == mgr.log.to_dict()


def test_load_errors_name_the_field(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"decisions": [{"query_id": 1}]}')
    with pytest.raises(QueryError) as exc:
        DecisionLog.load(bad)
    assert exc.value.field == f"{bad}: decisions[0].query_type"
    bad.write_text("{")
    with pytest.raises(QueryError, match="not valid JSON"):
        DecisionLog.load(bad)
    with pytest.raises(QueryError):
        DecisionLog().record("x")  # type: ignore[arg-type]
    d = Decision(1, T, Mode.AV, "x", ("a", "b"), "a", "b", AnsweredBy.SUPERVISOR, 0.0, 1.0, vetoed=True)
    assert d.rejected and d.rated and not d.overridden
