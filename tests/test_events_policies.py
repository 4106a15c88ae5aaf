import json

import pytest

from tasking.events import (
    Conflict,
    ConflictMode,
    ConflictResolver,
    Criticality,
    Event,
    EventError,
    Policy,
    PolicyManager,
    PolicySet,
    PolicyStore,
    RecordedAnswers,
    TagConfig,
    TagPolicy,
    TagRegistry,
    load_policies,
    save_policies,
)

SP, SM, D = Policy.SEND, Policy.SUPPRESS, Policy.DEFAULT

# Table 4.1: the tags of each event, and the resulting policy after
# step 1 (S+ -> T1) and step 2 (S- -> T2); "*" marks the conflict.
TABLE_4_1 = [
    # event, T1, T2, after 1, after 2
    ("E1", True, False, "S+", "S+"),
    ("E2", False, True, "D", "S-"),
    ("E3", True, True, "S+", "S-*"),
    ("E4", False, False, "D", "D"),
]
STEPS = [("T1", SP), ("T2", SM)]


def table_manager(**kwargs):
    manual = (
        ("T1", tuple(e for e, t1, _, _, _ in TABLE_4_1 if t1)),
        ("T2", tuple(e for e, _, t2, _, _ in TABLE_4_1 if t2)),
    )
    return PolicyManager(TagRegistry(TagConfig(manual=manual)), **kwargs)


@pytest.mark.parametrize(("event", "t1", "t2", "after1", "after2"), TABLE_4_1)
def test_table_4_1(event, t1, t2, after1, after2):
    mgr = table_manager()
    tags = mgr.tags.tags_for(event)
    assert ("T1" in tags, "T2" in tags) == (t1, t2)
    assert mgr.evaluate(event).marked == "D"  # initially everything is D
    mgr.define(*STEPS[0])
    assert mgr.evaluate(event).marked == after1
    mgr.define(*STEPS[1])
    assert mgr.evaluate(event).marked == after2


def test_table_4_1_as_a_whole():
    mgr = table_manager()
    events = [row[0] for row in TABLE_4_1]
    columns = []
    for tag, pol in STEPS:
        mgr.define(tag, pol)
        columns.append([ep.marked for ep in mgr.table(events).values()])
    assert columns == [[r[3] for r in TABLE_4_1], [r[4] for r in TABLE_4_1]]
    assert mgr.conflicts(events) == ("E3",)
    e3 = mgr.evaluate("E3")
    assert e3.sources == (TagPolicy("T1", SP), TagPolicy("T2", SM))


# what reaches the supervisor after both steps, per conflict mode and default
SENDS = [
    # mode, default, E1, E2, E3, E4
    ("last_wins", "communicative", True, False, False, True),
    ("last_wins", "silent", True, False, False, False),
    ("default", "communicative", True, False, True, True),
    ("default", "silent", True, False, False, False),
]


@pytest.mark.parametrize(("mode", "default", "e1", "e2", "e3", "e4"), SENDS)
def test_conflict_modes_and_the_central_default(mode, default, e1, e2, e3, e4):
    mgr = table_manager(mode=mode, default=default)
    for tag, pol in STEPS:
        mgr.define(tag, pol)
    got = [mgr.should_send(Event(e, 0.0, "r1")) for e in ("E1", "E2", "E3", "E4")]
    assert got == [e1, e2, e3, e4]
    assert mgr.evaluate("E3").resolved is (SM if mode == "last_wins" else D)


class Supervisor:
    def __init__(self, answer):
        self.answer = answer
        self.asked: list[Conflict] = []

    def ask(self, conflict):
        self.asked.append(conflict)
        return self.answer


def test_ask_mode_puts_the_conflict_to_the_supervisor_once():
    sup = Supervisor(SP)
    assert isinstance(sup, ConflictResolver)
    mgr = table_manager(mode="ask", default="silent", resolver=sup)
    for tag, pol in STEPS:
        mgr.define(tag, pol)
    for _ in range(3):
        assert mgr.should_send(Event("E3", 0.0, "r1"))
    assert len(sup.asked) == 1
    c = sup.asked[0]
    assert c.event_type == "E3" and c.preliminary is SM
    assert c.sources == (TagPolicy("T1", SP), TagPolicy("T2", SM))
    assert c.options() == (SP, SM, D)
    assert "criticality.information" in c.tags and {"T1", "T2"} <= set(c.tags)


def test_ask_mode_pending_answer_applies_the_preliminary_policy_until_resolved():
    sup = Supervisor(None)
    mgr = table_manager(mode=ConflictMode.ASK, default="communicative", resolver=sup)
    for tag, pol in STEPS:
        mgr.define(tag, pol)
    e3 = Event("E3", 0.0, "r1")
    ep = mgr.evaluate("E3")
    assert ep.pending and ep.resolved is SM and not mgr.should_send(e3)
    mgr.resolve("E3", "D")  # the supervisor's answer arrives later: use the default
    assert mgr.should_send(e3) and not mgr.evaluate("E3").pending
    assert len(sup.asked) == 1
    with pytest.raises(EventError) as exc:
        mgr.resolve("E1", SP)
    assert exc.value.field == "event_type"
    # a change of the contradicting policies asks again
    mgr.define("T1", SP)  # re-defined: now last, so T2 S- then T1 S+ -> S+*
    assert mgr.evaluate("E3").marked == "S+*"
    assert len(sup.asked) == 2


def test_redefining_a_tag_replaces_and_reorders_and_remove_restores():
    mgr = table_manager()
    mgr.define("T1", SP)
    mgr.define("T2", SM)
    mgr.define("T1", SM)  # same as T2 now: no more conflict
    assert mgr.evaluate("E3").marked == "S-"
    assert mgr.policies == (TagPolicy("T2", SM), TagPolicy("T1", SM))
    mgr.remove("T2")
    assert mgr.evaluate("E2").marked == "D"
    with pytest.raises(EventError):
        mgr.remove("T2")
    mgr.clear()
    assert mgr.evaluate("E1").marked == "D"


def test_policies_by_criticality_and_on_the_events_own_tags():
    mgr = PolicyManager(default="silent")
    mgr.define("criticality.warning", SP)
    assert mgr.should_send(Event("battery.low", 1.0, "r1", criticality=Criticality.WARNING))
    assert not mgr.should_send(Event("battery.level", 1.0, "r1"))
    mgr.define("urgent", SP)
    assert mgr.should_send(Event("x.y", 1.0, "r1", tags=("urgent",)))


def test_decisions_follow_tag_changes_at_run_time():
    mgr = PolicyManager(default="silent")
    mgr.define("robot.status", SP)
    ev = Event("signOfLife", 0.0, "r1")
    assert not mgr.should_send(ev)
    mgr.tags.add("robot.status", "signOfLife")
    assert mgr.should_send(ev)
    send, tags, _ = mgr.decide(ev)
    assert send and tags == ("robot.status",)
    mgr.default = "communicative"
    mgr.tags.remove("robot.status", "signOfLife")
    assert mgr.should_send(ev)


# ---------------------------------------------------------------------------- policy sets
def test_policy_sets_save_and_load_per_mission(tmp_path):
    mgr = table_manager(default="silent", mode="default")
    mgr.define("T1", SP)
    mgr.define("T2", SM)
    store = PolicyStore(tmp_path / "sets")
    assert store.missions() == ()
    store.save(mgr.to_set("usar-1"))
    store.save(PolicySet(mission="soccer", policies=(TagPolicy("goal", SP),)))
    assert store.missions() == ("soccer", "usar-1")
    again = table_manager()
    again.load(store.load("usar-1"))
    assert again.default is SM and again.mode is ConflictMode.DEFAULT
    assert [ep.marked for ep in again.table(["E1", "E2", "E3", "E4"]).values()] == ["S+", "S-", "S-*", "D"]
    with pytest.raises(EventError, match="no policy set saved"):
        store.load("drc")


def test_policy_file_round_trip_and_recorded_answers(tmp_path):
    ps = PolicySet(
        mission="m",
        default=SM,
        mode=ConflictMode.ASK,
        policies=(TagPolicy("T1", SP), TagPolicy("T2", SM)),
        answers=(("E3", SP),),
    )
    path = tmp_path / "p.json"
    save_policies(path, ps)
    assert json.loads(path.read_text()) == {
        "mission": "m",
        "default": "silent",
        "conflict_mode": "ask",
        "policies": [{"tag": "T1", "policy": "S+"}, {"tag": "T2", "policy": "S-"}],
        "answers": {"E3": "S+"},
    }
    assert load_policies(path) == ps
    mgr = PolicyManager.from_set(ps, table_manager().tags)
    assert isinstance(mgr.resolver, RecordedAnswers)
    assert mgr.should_send(Event("E3", 0.0, "r"))


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"default": "chatty"}, "p.json: default: must be 'communicative' or 'silent'"),
        ({"conflict_mode": "vote"}, "p.json: conflict_mode: must be last_wins, default or ask"),
        ({"policies": [{"tag": "t", "policy": "S*"}]}, "p.json: policies[0].policy: must be S+, S- or D"),
        ({"policies": [{"tag": "t", "policy": "D"}]}, "p.json: policies[0].policy: a tag policy is S+ or S-"),
        ({"policies": [{"tag": "t"}]}, "p.json: policies[0].policy: is required"),
        ({"policies": [{"tag": "t", "policy": "S+", "x": 1}]}, "p.json: policies[0].x: unknown field"),
        (
            {"policies": [{"tag": "t", "policy": "S+"}, {"tag": "t", "policy": "S-"}]},
            "p.json: policies: tag 't'",
        ),
        ({"answers": {"E3": "yes"}}, "p.json: answers.E3: must be S+, S- or D"),
        ({"colour": "red"}, "p.json: colour: unknown field"),
    ],
)
def test_policy_file_errors_name_the_field(tmp_path, data, message):
    path = tmp_path / "p.json"
    path.write_text(json.dumps(data))
    with pytest.raises(EventError) as exc:
        load_policies(path)
    assert str(exc.value).startswith(f"{tmp_path}/{message}")
