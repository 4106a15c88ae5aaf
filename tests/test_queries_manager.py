import contextlib
import threading

import numpy as np
import pytest

from tasking.events import Event
from tasking.queries import (
    ACK_TYPE,
    WITHDRAWN_TYPE,
    AnsweredBy,
    FakeClock,
    Mode,
    ModePolicy,
    NumericRange,
    Query,
    QueryClosedError,
    QueryError,
    QueryManager,
    QueryPendingError,
    SystemClock,
)


def make(mode, **kw):
    clk = FakeClock()
    mgr = QueryManager(ModePolicy(mode), clock=clk, **kw)
    acks = []
    mgr.subscribe(acks.append)
    return mgr, clk, acks


def q(options=("go", "wait", "abort"), **kw):
    return Query("robot.plan.choose", "How to proceed?", options, **kw)


# ---------------------------------------------------------------------------- autonomous modes
def test_ad_takes_the_suggestion_else_first_option_else_lower_bound():
    mgr, _, acks = make(Mode.AD)
    assert mgr.ask(q(suggestion="wait")).answer() == "wait"
    assert mgr.ask(q()).answer() == "go"
    assert mgr.ask(q(options=NumericRange(3, 9))).answer() == 3.0
    h = mgr.ask(q())
    assert h.done() and h.decision.answered_by is AnsweredBy.DEFAULT
    assert len(acks) == 4 and mgr.pending() == ()


def test_ar_is_reproducible_with_a_seed():
    def draws(seed):
        mgr, _, _ = make(Mode.AR, rng=seed)
        fixed = [mgr.ask(q()).answer() for _ in range(30)]
        real = [mgr.ask(q(options=NumericRange(1, 2))).answer() for _ in range(5)]
        whole = [mgr.ask(q(options=NumericRange(0, 3, integer=True))).answer() for _ in range(20)]
        return fixed, real, whole

    a, b, c = draws(42), draws(42), draws(7)
    assert a == b and a != c
    fixed, real, whole = a
    assert set(fixed) == {"go", "wait", "abort"}
    assert all(1 <= v <= 2 and isinstance(v, float) for v in real)
    assert set(whole) <= {0, 1, 2, 3} and all(isinstance(v, int) for v in whole)
    mgr, _, _ = make(Mode.AR, rng=np.random.default_rng(42))
    assert [mgr.ask(q()).answer() for _ in range(30)] == fixed
    assert mgr.ask(q()).decision.answered_by is AnsweredBy.RANDOM


def test_aa_uses_the_pluggable_function_by_type_then_tag_then_default():
    mgr, _, _ = make(Mode.AA, default_algorithm=lambda query: query.options[-1])
    seen = []

    def by_tag(query):
        seen.append(query.id)
        return "wait"

    assert mgr.ask(q()).answer() == "abort"
    mgr.set_algorithm("robot", by_tag)  # a prefix tag
    h = mgr.ask(q())
    assert h.answer() == "wait" and seen == [h.id]
    mgr.set_algorithm("robot.plan.choose", lambda query: "go")
    assert mgr.ask(q()).answer() == "go"
    assert mgr.ask(q()).decision.answered_by is AnsweredBy.ALGORITHM
    mgr.remove_algorithm("robot.plan.choose")
    assert mgr.ask(q()).answer() == "wait"


def test_aa_errors():
    mgr, _, _ = make(Mode.AA)
    with pytest.raises(QueryError) as exc:
        mgr.ask(q())
    assert exc.value.field == "algorithm"
    mgr.set_algorithm("robot", lambda query: "fly")
    with pytest.raises(QueryError) as exc:
        mgr.ask(q())
    assert exc.value.field == "answer"
    with pytest.raises(QueryError) as exc:
        mgr.remove_algorithm("nothing")
    assert exc.value.field == "key"


# ---------------------------------------------------------------------------- supervised modes
def test_sd_waits_for_the_supervisor_and_shows_no_suggestion():
    mgr, clk, acks = make(Mode.SD)
    h = mgr.ask(q(suggestion="wait"))
    clk.advance(1000)
    assert not h.done() and h.wait(5) is None  # the fake clock never blocks
    with pytest.raises(QueryPendingError):
        h.answer()
    (p,) = mgr.pending()
    assert p.id == h.id and p.mode is Mode.SD and p.suggestion is None and p.deadline is None
    with pytest.raises(QueryError, match="highlights no suggestion"):
        mgr.confirm(h.id)
    with pytest.raises(QueryError, match="no suggestion to veto"):
        mgr.veto(h.id)
    assert acks == []
    d = mgr.answer(h.id, "abort")
    assert h.answer() == "abort" and h.wait() == "abort"
    assert d.answered_by is AnsweredBy.SUPERVISOR and d.answered_at == 1000.0
    assert d.overridden and not d.vetoed and not d.confirmed  # the (unshown) suggestion was wait
    assert len(acks) == 1


def test_ac_nothing_happens_until_confirmed_or_answered():
    mgr, clk, _ = make(Mode.AC)
    h = mgr.ask(q(suggestion="wait"))
    clk.advance(10_000)
    assert mgr.poll() == () and not h.done()
    assert mgr.pending()[0].suggestion == "wait"
    d = mgr.confirm(h.id)
    assert h.answer() == "wait" and d.confirmed and not d.overridden
    h2 = mgr.ask(q(suggestion="wait"))
    d2 = mgr.answer(h2.id, "go")
    assert d2.overridden and not d2.vetoed
    h3 = mgr.ask(q())  # no suggestion: the manager highlights the default answer
    assert mgr.pending()[0].suggestion == "go"
    assert mgr.answer(h3.id, "go").confirmed


def test_ac_suggestion_from_the_registered_algorithm():
    mgr, _, _ = make(Mode.AC, algorithms={"robot.plan": lambda query: "abort"})
    h = mgr.ask(q())
    assert mgr.pending()[0].suggestion == "abort"
    mgr.confirm(h.id)
    assert h.answer() == "abort"


def test_av_answered_by_timeout_under_the_fake_clock():
    mgr, clk, acks = make(Mode.AV, t_veto=5.0)
    h = mgr.ask(q(suggestion="wait"))
    assert mgr.pending()[0].deadline == 5.0
    clk.advance(4.999)
    assert not h.done() and h.wait(0) is None
    clk.advance(0.001)
    assert h.wait() == "wait"  # wait polls: the deadline has passed
    assert h.done() and h.answer() == "wait"
    d = h.decision
    assert d.answered_by is AnsweredBy.TIMEOUT and d.answered_at == 5.0 and d.delay == 5.0
    assert not d.vetoed and not d.rejected and d.rated
    assert [a.params["answered_by"] for a in acks] == ["timeout"]
    with pytest.raises(QueryClosedError) as exc:
        mgr.veto(h.id)  # too late
    assert exc.value.field == "id" and "timeout" in str(exc.value)


def test_av_poll_processes_deadlines_in_order_and_returns_them():
    mgr, clk, acks = make(Mode.AV, t_veto=10.0)
    a = mgr.ask(q(suggestion="go", t_veto=3))
    clk.advance(1)
    b = mgr.ask(q(suggestion="wait"))  # manager default: deadline 11
    c = mgr.ask(q(suggestion="abort", t_veto=1))  # deadline 2
    clk.advance(5)
    ds = mgr.poll()
    assert [d.query_id for d in ds] == [c.id, a.id]
    assert [d.answered_at for d in ds] == [2.0, 3.0]
    assert not b.done()
    clk.advance(5)
    assert [d.query_id for d in mgr.poll()] == [b.id]
    assert [e.params["query_id"] for e in acks] == [c.id, a.id, b.id]


def test_av_zero_t_veto_is_answered_at_once():
    mgr, _, _ = make(Mode.AV)
    h = mgr.ask(q(suggestion="go", t_veto=0))
    assert h.done() and h.decision.answered_by is AnsweredBy.TIMEOUT


def test_av_veto_with_two_options_picks_the_other():
    mgr, clk, acks = make(Mode.AV, t_veto=5)
    h = mgr.ask(q(options=("stop", "continue"), suggestion="continue"))
    clk.advance(2)
    d = mgr.veto(h.id)
    assert h.answer() == "stop"
    assert d.vetoed and d.rejected and d.answered_by is AnsweredBy.SUPERVISOR and d.answered_at == 2.0
    clk.advance(10)
    assert mgr.poll() == ()  # no timeout after the veto
    assert len(acks) == 1 and acks[0].params["vetoed"] is True


def test_av_veto_with_alternative():
    mgr, _, _ = make(Mode.AV)
    h = mgr.ask(q(suggestion="go"))
    with pytest.raises(QueryError) as exc:
        mgr.veto(h.id, "go")
    assert exc.value.field == "alternative"
    with pytest.raises(QueryError) as exc:
        mgr.veto(h.id, "fly")
    assert exc.value.field == "alternative"
    assert mgr.veto(h.id, "abort").answer == "abort"


def test_av_veto_without_alternative_makes_the_query_supervisor_decided():
    mgr, clk, acks = make(Mode.AV, t_veto=5)
    presented = []
    mgr.subscribe_presented(presented.append)
    h = mgr.ask(q(suggestion="go"))
    assert mgr.veto(h.id) is None
    (p,) = mgr.pending()
    assert p.mode is Mode.SD and p.deadline is None and p.vetoed and p.suggestion is None
    assert [x.mode for x in presented] == [Mode.AV, Mode.SD]
    clk.advance(100)
    assert not h.done() and acks == []
    with pytest.raises(QueryError):
        mgr.confirm(h.id)
    d = mgr.answer(h.id, "wait")
    assert d.vetoed and d.mode is Mode.AV and h.answer() == "wait"
    r = mgr.ask(q(options=NumericRange(0, 10), suggestion=4))
    assert mgr.veto(r.id) is None  # a numeric range has no "other" option
    assert mgr.answer(r.id, 6.5).answer == 6.5


def test_av_confirmation_under_the_fake_clock():
    mgr, clk, _ = make(Mode.AV, t_veto=5)
    h = mgr.ask(q(suggestion="wait"))
    clk.advance(1.5)
    d = mgr.confirm(h.id)
    assert d.confirmed and d.answered_by is AnsweredBy.SUPERVISOR and d.answered_at == 1.5
    assert not d.rejected and h.answer() == "wait"
    h2 = mgr.ask(q(suggestion="wait"))
    d2 = mgr.answer(h2.id, "wait")  # answering the suggestion is a confirmation
    assert d2.confirmed and not d2.vetoed
    h3 = mgr.ask(q(suggestion="wait"))
    assert mgr.answer(h3.id, "go").vetoed  # a different answer in AV is a veto


def test_supervisor_action_errors():
    mgr, _, _ = make(Mode.SD)
    h = mgr.ask(q())
    with pytest.raises(QueryError) as exc:
        mgr.answer(99, "go")
    assert exc.value.field == "id"
    with pytest.raises(QueryError) as exc:
        mgr.answer(h.id, "fly")
    assert exc.value.field == "option"
    mgr.answer(h.id, "go")
    with pytest.raises(QueryClosedError):
        mgr.answer(h.id, "wait")
    with pytest.raises(QueryError) as exc:
        mgr.ask("not a query")
    assert exc.value.field == "query"
    with pytest.raises(QueryError):
        QueryManager(t_veto=-1)
    with pytest.raises(QueryError):
        h.wait(-1)


def test_withdraw():
    mgr, _, acks = make(Mode.SD)
    h = mgr.ask(q())
    d = mgr.withdraw(h.id)
    assert h.done() and h.withdrawn and h.wait() is None and d.answer is None
    with pytest.raises(QueryClosedError):
        h.answer()
    with pytest.raises(QueryClosedError):
        mgr.answer(h.id, "go")
    assert acks[-1].type == WITHDRAWN_TYPE


# ---------------------------------------------------------------------------- acknowledgements
def test_every_answer_is_acknowledged():
    mgr, clk, acks = make(Mode.SD, t_veto=1, rng=0)
    mgr.set_algorithm("robot", lambda query: "abort")
    pol = mgr.policy
    handles = []
    for mode in Mode:
        pol.set_type("robot.plan.choose", mode)
        handles.append(mgr.ask(q(suggestion="wait", tags=("plan",), robot="ugv1")))
    mgr.answer(handles[0].id, "go")  # SD
    mgr.confirm(handles[1].id)  # AC
    clk.advance(1)  # AV
    mgr.poll()
    assert all(h.done() for h in handles)
    assert len(acks) == 6 and acks == list(mgr.acknowledgements)
    for ev in acks:
        assert isinstance(ev, Event) and ev.type == ACK_TYPE
        assert ev.robot == "ugv1" and ev.tags == ("plan",)
    by = {e.params["mode"]: e.params["answered_by"] for e in acks}
    assert by == {
        "SD": "supervisor",
        "AC": "supervisor",
        "AV": "timeout",
        "AD": "default",
        "AR": "random",
        "AA": "algorithm",
    }
    ad = next(e for e in acks if e.params["mode"] == "AD")
    assert ad.message() == f"query {ad.params['query_id']} (robot.plan.choose) answered wait by default"


def test_subscriber_errors_are_kept_not_lost():
    mgr, _, acks = make(Mode.AD)

    def boom(ev):
        raise RuntimeError("display offline")

    unsubscribe = mgr.subscribe(boom)
    h = mgr.ask(q())
    assert h.answer() == "go" and len(acks) == 1
    ((item, exc),) = mgr.errors
    assert item.type == ACK_TYPE and isinstance(exc, RuntimeError)
    unsubscribe()
    mgr.ask(q())
    assert len(mgr.errors) == 1 and len(acks) == 2


def test_subscriber_may_call_the_manager():
    mgr, _, _ = make(Mode.SD)
    mgr.subscribe_presented(lambda p: mgr.answer(p.id, "wait"))
    h = mgr.ask(q())
    assert h.answer() == "wait"


def test_state_snapshot_and_handles():
    clk = FakeClock()
    world = {"battery": 0.9}
    mgr = QueryManager(ModePolicy("SD"), clock=clk, state=lambda query: dict(world))
    h = mgr.ask(q(payload={"x": 1}))
    world["battery"] = 0.1
    mgr.answer(h.id, "go")
    assert h.decision.state == {"battery": 0.9}
    assert mgr.handle(h.id).answer() == "go"
    assert "supervisor" in repr(h)
    assert h.query.id == h.id and h.query.time == 0.0
    mgr2 = QueryManager(ModePolicy("AD"), clock=clk)
    assert mgr2.ask(q(payload={"x": 1})).decision.state == {"x": 1}


def test_query_default_mode_is_used_without_a_policy_entry():
    mgr, _, _ = make(Mode.SD)
    assert mgr.ask(q(default_mode=Mode.AD)).done()
    mgr.policy.set_tag("robot", Mode.SD)
    assert not mgr.ask(q(default_mode=Mode.AD)).done()


# ---------------------------------------------------------------------------- threads
def test_thread_safety_smoke():
    clk = FakeClock()
    mgr = QueryManager(ModePolicy(Mode.SD), clock=clk, t_veto=3.0)
    acks = []
    lock = threading.Lock()

    def keep(ev):
        with lock:
            acks.append(ev)

    mgr.subscribe(keep)
    n = 200
    handles = [mgr.ask(q(suggestion="wait")) for _ in range(n)]
    mgr.policy.default = Mode.AV
    av = [mgr.ask(q(suggestion="wait")) for _ in range(n)]
    errors = []

    def supervisor():
        try:
            for h in handles:
                mgr.answer(h.id, "go")
            for h in av:
                with contextlib.suppress(QueryClosedError):  # the timeout may win the race
                    mgr.veto(h.id, "go")
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    t = threading.Thread(target=supervisor)
    t.start()
    for i in range(400):
        mgr.poll()
        if i == 200:
            clk.advance(3.0)  # the AV deadlines pass while the supervisor vetoes
        _ = [h.done() for h in handles[:5]]
    t.join(timeout=10)
    assert not t.is_alive() and errors == []
    mgr.poll()
    assert all(h.answer() == "go" for h in handles)
    assert all(h.answer() in ("go", "wait") for h in av)  # vetoed to go, or the timeout took wait
    assert all(h.done() for h in av)
    ids = [e.params["query_id"] for e in acks]
    assert sorted(ids) == sorted(h.id for h in handles + av)  # exactly one acknowledgement each
    assert len(mgr.log) == 2 * n


def test_wait_blocks_on_a_real_clock_until_the_supervisor_answers():
    mgr = QueryManager(ModePolicy(Mode.SD), clock=SystemClock())
    h = mgr.ask(q())
    assert h.wait(0) is None  # no time left: returns at once
    started = threading.Event()

    def supervisor():
        started.wait(timeout=10)
        mgr.answer(h.id, "abort")

    t = threading.Thread(target=supervisor)
    t.start()
    started.set()
    assert h.wait(timeout=30) == "abort"  # woken by the answer, long before the timeout
    t.join(timeout=10)
    assert not t.is_alive()


def test_a_bad_state_snapshot_fails_at_ask_time():
    mgr = QueryManager(ModePolicy(Mode.AV), clock=FakeClock(), state=lambda query: {"pose": object()})
    with pytest.raises(QueryError) as exc:
        mgr.ask(q(suggestion="go"))
    assert exc.value.field == "state.pose"
    mgr2 = QueryManager(ModePolicy(Mode.AV), clock=FakeClock(), state=lambda query: [1, 2])
    with pytest.raises(QueryError) as exc:
        mgr2.ask(q(suggestion="go"))
    assert exc.value.field == "state"
