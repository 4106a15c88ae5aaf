import pytest

from tasking.queries import AnsweredBy, FakeClock, Mode, ModePolicy, QueryError, QueryManager
from tasking.queries.examples import (
    DRC_TRANSITION,
    OBJECT_RECOGNITION,
    SOCCER_TACTICS,
    TACTICS,
    DrcStateMachine,
    drc_autonomy_mode,
    drc_transition_monitor,
    grasp_check,
    object_recognition,
    scarce_material,
    soccer_role_change,
    soccer_tactics_change,
    victim_verification,
)


@pytest.fixture
def env():
    clk = FakeClock()
    # the policy has no entries: each example runs in the mode its constructor proposes
    return QueryManager(ModePolicy(Mode.AD), clock=clk, t_veto=10.0), clk


def test_victim_verification_in_ac(env):
    mgr, clk = env
    h = mgr.ask(victim_verification("v3", "ugv1", location=(4, 2), confidence=0.9))
    assert h.mode is Mode.AC
    clk.advance(3600)
    assert not h.done()  # the rules require the supervisor: no timeout
    (p,) = mgr.pending()
    assert p.suggestion == "confirm" and p.query.location == (4.0, 2.0)
    mgr.confirm(h.id)
    assert h.answer() == "confirm"


def test_victim_verification_in_sd(env):
    mgr, _ = env
    h = mgr.ask(victim_verification("v4", "ugv1", mode="SD"))
    assert h.mode is Mode.SD and mgr.pending()[0].suggestion is None
    mgr.answer(h.id, "reject")
    assert h.answer() == "reject"
    with pytest.raises(QueryError) as exc:
        victim_verification("v", "r", mode=Mode.AV)
    assert exc.value.field == "mode"


def test_victim_verification_policy_override_by_tag(env):
    mgr, _ = env
    mgr.policy.set_tag("victim", Mode.SD)
    assert mgr.ask(victim_verification("v5", "ugv1", confidence=0.2)).mode is Mode.SD


def test_object_recognition_in_av_timeout_keeps_the_victim(env):
    mgr, clk = env
    h = mgr.ask(object_recognition("ooi7", "ugv1", score=0.7))
    assert h.mode is Mode.AV and h.query.type == OBJECT_RECOGNITION
    clk.advance(10)
    assert h.answer() == "victim" and h.decision.answered_by is AnsweredBy.TIMEOUT


def test_object_recognition_false_positive_vetoed(env):
    mgr, clk = env
    h = mgr.ask(object_recognition("ooi8", "ugv1", score=0.6, suspected="radiator"))
    clk.advance(4)
    mgr.veto(h.id)  # the supervisor sees a radiator
    assert h.answer() == "false_positive"
    assert h.query.payload["suspected"] == "radiator"
    low = object_recognition("ooi9", "ugv1", score=0.2)
    assert low.suggestion == "false_positive"


def test_drc_autonomy_mode_ad_and_sd(env):
    mgr, _ = env
    h = mgr.ask(drc_autonomy_mode("open_door", preset="supervised"))
    assert h.mode is Mode.AD and h.answer() == "supervised"
    h = mgr.ask(drc_autonomy_mode("turn_valve", mode="SD"))
    assert not h.done()
    mgr.answer(h.id, "teleoperation")
    assert h.answer() == "teleoperation"


def test_drc_transition_monitor_aa_with_checker_and_ac(env):
    mgr, _ = env
    mgr.set_algorithm(DRC_TRANSITION, grasp_check(min_force=5.0))
    ok = mgr.ask(
        drc_transition_monitor(
            "grab_tool", "use_tool", "tool grasped", evidence={"grip_force": 7.0}, mode="AA"
        )
    )
    bad = mgr.ask(
        drc_transition_monitor(
            "grab_tool", "use_tool", "tool grasped", evidence={"grip_force": 1.0}, mode="AA"
        )
    )
    assert ok.answer() == "fulfilled" and bad.answer() == "not_fulfilled"
    ac = mgr.ask(
        drc_transition_monitor("grab_tool", "use_tool", "tool grasped", evidence={"grip_force": 9.0})
    )
    assert ac.mode is Mode.AC
    assert mgr.pending()[0].suggestion == "fulfilled"  # the checker supplies the highlighted suggestion
    mgr.answer(ac.id, "not_fulfilled")  # the supervisor sees the tool slipping
    assert ac.answer() == "not_fulfilled"


def test_drc_state_machine_queries_on_entering_and_leaving(env):
    mgr, _ = env
    mgr.set_algorithm(DRC_TRANSITION, grasp_check())
    mgr.policy.set_type(DRC_TRANSITION, Mode.AA)
    sm = DrcStateMachine(
        mgr, {"walk": ("autonomous",), "grab_tool": ("autonomous", "teleoperation"), "use_tool": ()}, "walk"
    )
    assert sm.enter("walk") is None and sm.autonomy == {"walk": "autonomous"}
    h = sm.enter("grab_tool", preset="teleoperation")
    assert h is not None and h.answer() == "teleoperation" and sm.autonomy["grab_tool"] == "teleoperation"
    t = sm.request_transition("use_tool", "tool grasped", {"grip_force": 2.0})
    assert not sm.complete_transition(t) and sm.state == "grab_tool"
    t = sm.request_transition("use_tool", "tool grasped", {"grip_force": 8.0})
    assert sm.complete_transition(t) and sm.state == "use_tool"
    with pytest.raises(QueryError):
        sm.enter("fly")


def test_soccer_tactics_change_av_and_ac(env):
    mgr, clk = env
    h = mgr.ask(soccer_tactics_change("defensive", "offensive", rating=0.2))
    assert h.mode is Mode.AV and h.query.options == tuple(TACTICS)
    clk.advance(10)
    assert h.answer() == "offensive"
    mgr.policy.set_type(SOCCER_TACTICS, Mode.AC)  # less trust in the rating algorithm
    h = mgr.ask(soccer_tactics_change("offensive", "very_offensive", rating=0.3))
    clk.advance(100)
    assert not h.done()
    mgr.answer(h.id, "medium")
    assert h.answer() == "medium"
    assert mgr.ask(soccer_tactics_change("medium", "defensive", rating=0.1, mode="AC")).mode is Mode.AC
    with pytest.raises(QueryError) as exc:
        soccer_tactics_change("medium", "ultra", rating=0.1)
    assert exc.value.field == "proposed"


def test_soccer_goalkeeper_role_change(env):
    mgr, clk = env
    h = mgr.ask(soccer_role_change("robot1", "goalkeeper", "supporter", reason="no shots on goal"))
    assert h.mode is Mode.AV
    mgr.veto(h.id)
    assert h.answer() == "goalkeeper"


def test_scarce_material_sd_and_ac(env):
    mgr, _ = env
    h = mgr.ask(scarce_material("M", ("A", "B"), available=5, demand={"A": 4, "B": 3}))
    assert h.mode is Mode.SD and mgr.pending()[0].suggestion is None
    mgr.answer(h.id, "B")
    assert h.answer() == "B"
    h = mgr.ask(
        scarce_material("M", ("A", "B"), available=5, demand={"A": 4, "B": 3}, suggestion="A", mode="AC")
    )
    assert mgr.pending()[0].suggestion == "A"
    mgr.confirm(h.id)
    assert h.answer() == "A"
    with pytest.raises(QueryError) as exc:
        scarce_material("M", ("A", "B"), available=1, demand={"A": 1})
    assert exc.value.field == "demand.B"
