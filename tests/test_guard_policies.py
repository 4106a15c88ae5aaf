"""Run-time changes of the policy manager reach the cached decisions (issue 19, mutation 6).

The manager caches one decision per (type, criticality, own tags); every setter must empty
that cache.  Each test decides once (filling the cache), changes one setting at run time and
decides again through the public API (`should_send`, `Pipeline`).
"""

from __future__ import annotations

import pytest

from tasking.events import (
    ConflictMode,
    Event,
    EventError,
    Pipeline,
    Policy,
    PolicyManager,
    PolicySet,
    TagConfig,
    TagPolicy,
    TagRegistry,
)

SP, SM = Policy.SEND, Policy.SUPPRESS


def conflicted(**kwargs: object) -> PolicyManager:
    """'x.e' carries tags a and b; a says S-, then b says S+: a conflict resolved S+ by last_wins."""
    mgr = PolicyManager(TagRegistry(TagConfig(manual=(("a", ("x.e",)), ("b", ("x.e",))))), **kwargs)
    mgr.define("a", SM)
    mgr.define("b", SP)
    return mgr


EV = Event("x.e", 1.0, "r1")


def test_changing_the_conflict_mode_at_run_time_changes_the_decision():
    mgr = conflicted(default="silent")
    assert mgr.should_send(EV)  # last_wins: S+ (the decision is cached now)
    mgr.mode = "default"  # the conflict now falls back to D = silent
    assert mgr.mode is ConflictMode.DEFAULT
    assert not mgr.should_send(EV)
    mgr.mode = ConflictMode.LAST_WINS
    assert mgr.should_send(EV)


def test_changing_the_mode_inside_a_running_pipeline():
    mgr = conflicted(default="silent")
    pipe = Pipeline([], mgr)
    pipe.run([Event("x.e", 1.0, "r1")])
    mgr.mode = "default"
    pipe.run([Event("x.e", 2.0, "r1")])
    mgr.mode = "last_wins"
    pipe.run([Event("x.e", 3.0, "r1")])
    assert [e.time for e in pipe.sent] == [1.0, 3.0]


def test_changing_the_default_at_run_time_changes_the_decision():
    mgr = PolicyManager(default="communicative")
    ev = Event("y.e", 0.0, "r1")
    assert mgr.should_send(ev)
    mgr.default = "silent"
    assert mgr.default is SM and not mgr.should_send(ev)


def test_define_remove_clear_and_load_at_run_time():
    mgr = PolicyManager(default="silent")
    ev = Event("victim.found", 0.0, "r1")
    assert not mgr.should_send(ev)
    mgr.define("victim", "S+")
    assert mgr.should_send(ev)
    mgr.remove("victim")
    assert not mgr.should_send(ev)
    mgr.define("victim", "S+")
    mgr.clear()
    assert not mgr.should_send(ev) and mgr.policies == ()
    mgr.load(PolicySet(default=SP, policies=(TagPolicy("victim", SM),)))
    assert not mgr.should_send(ev) and mgr.should_send(Event("other.e", 0.0, "r1"))
    with pytest.raises(EventError) as exc:
        mgr.remove("nothing")
    assert exc.value.field == "tag" and "'nothing' has no policy" in str(exc.value)


def test_a_tag_change_at_run_time_changes_the_decision():
    mgr = PolicyManager(default="silent")
    mgr.define("important", "S+")
    ev = Event("z.e", 0.0, "r1")
    assert not mgr.should_send(ev)
    mgr.tags.add("important", "z.e")
    assert mgr.should_send(ev)
    mgr.tags.remove("important", "z.e")
    assert not mgr.should_send(ev)


def test_an_answer_recorded_at_run_time_changes_the_decision():
    mgr = conflicted(default="silent", mode="ask")  # no resolver: pending, the latest (S+) applies
    assert mgr.evaluate("x.e").pending and mgr.should_send(EV)
    mgr.resolve("x.e", "S-")
    assert not mgr.should_send(EV) and not mgr.evaluate("x.e").pending
    assert mgr.evaluate("x.e").resolved is SM


# --------------------------------------------------------------------------- mutation-testing survivors
# (bench/results/mutation.md): error messages name the field exactly, and the small semantic paths.


@pytest.mark.parametrize(
    ("obj", "message"),
    [
        ([], "policies: must be a JSON object, got list"),
        ({"policies": "x"}, "policies.policies: must be a list of {tag, policy} objects"),
        ({"policies": [3]}, "policies.policies[0]: must be an object {tag, policy}"),
        ({"answers": []}, "policies.answers: must be an object {event type: S+|S-|D}"),
        ({"policies": [{"tag": "a"}]}, "policies.policies[0].policy: is required"),
        ({"policies": [{"policy": "S+"}]}, "policies.policies[0].tag: is required"),
        ({"policies": [{"tag": "a", "policy": "S+", "x": 1}]}, "policies.policies[0].x: unknown field"),
        ({"bogus": 1}, "policies.bogus: unknown field"),
        ({"conflict_mode": "zz"}, "policies.conflict_mode: must be last_wins, default or ask, got 'zz'"),
        ({"default": "zz"}, "policies.default: must be 'communicative' or 'silent', got 'zz'"),
        ({"mission": 3}, "policies.mission: must be a non-empty string, got 3"),
        ({"mission": " "}, "policies.mission: must be a non-empty string, got ' '"),
        ({"answers": {"a.b": "Q"}}, "policies.answers.a.b: must be S+, S- or D, got 'Q'"),
        ({"answers": {"": "S+"}}, "policies.answers: must be a dotted name"),
        (
            {"policies": [{"tag": "a", "policy": "Q"}]},
            "policies.policies[0].policy: must be S+, S- or D, got 'Q'",
        ),
        ({"policies": [{"tag": "", "policy": "S+"}]}, "policies.policies[0].tag: must be a non-empty string"),
        (
            {"policies": [{"tag": "a", "policy": "S+"}, {"tag": "a", "policy": "S-"}]},
            "policies.policies: tag 'a' has two policies; keep the one that applies",
        ),
    ],
)
def test_policy_file_errors_name_the_field(obj, message):
    with pytest.raises(EventError) as exc:
        PolicySet.from_dict(obj)
    assert str(exc.value).startswith(message), str(exc.value)


def test_policy_set_parses_every_field_and_round_trips(tmp_path):
    from tasking.events import load_policies, save_policies

    obj = {
        "mission": "m1",
        "default": "silent",
        "conflict_mode": "ask",
        "policies": [{"tag": "victim", "policy": "S+"}, {"tag": "perception", "policy": "S-"}],
        "answers": {"victim.seen": "D"},
        "description": "ignored",
    }
    ps = PolicySet.from_dict(obj)
    assert ps.mission == "m1" and ps.default is SM and ps.mode is ConflictMode.ASK
    assert ps.policies == (TagPolicy("victim", SP), TagPolicy("perception", SM))
    assert ps.answers == (("victim.seen", Policy.DEFAULT),)
    assert ps.to_dict() == {k: v for k, v in obj.items() if k != "description"}
    assert PolicySet(default=SP).to_dict()["default"] == "communicative"
    assert PolicySet().to_dict() == {
        "mission": "mission",
        "default": "communicative",
        "conflict_mode": "last_wins",
        "policies": [],
    }
    path = tmp_path / "p.json"
    save_policies(path, ps)
    assert path.read_text(encoding="utf-8").endswith("}\n")
    assert load_policies(path) == ps
    mgr = PolicyManager.from_set(ps)
    assert mgr.default is SM and mgr.mode is ConflictMode.ASK and mgr.policies == ps.policies


def test_policy_file_errors_name_the_file(tmp_path):
    from tasking.events import load_policies

    with pytest.raises(EventError) as exc:
        load_policies(tmp_path / "missing.json")
    assert str(exc.value).startswith(f"{tmp_path / 'missing.json'}: cannot be read")
    bad = tmp_path / "bad.json"
    bad.write_text('{"policies": [{"tag": "a"}]}')
    with pytest.raises(EventError) as exc:
        load_policies(bad)
    assert str(exc.value) == f"{bad}: policies[0].policy: is required"


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: PolicySet(mission=""), "mission: must be a non-empty string, got ''"),
        (lambda: PolicySet(policies=("x",)), "policies[0]: must be a TagPolicy, got 'x'"),
        (lambda: ConflictMode.parse("x"), "conflict_mode: must be last_wins, default or ask, got 'x'"),
        (lambda: TagPolicy("", "S+"), "tag: must be a non-empty string, got ''"),
        (lambda: TagPolicy("a", "Q"), "policy: must be S+, S- or D, got 'Q'"),
        (lambda: PolicyManager(default="zz"), "default: must be 'communicative' or 'silent', got 'zz'"),
        (lambda: PolicyManager(mode="zz"), "mode: must be last_wins, default or ask, got 'zz'"),
        (lambda: PolicyManager().resolve("a.b", "Q"), "answer: must be S+, S- or D, got 'Q'"),
        (lambda: PolicyManager().resolve("a.b", "S+"), "event_type: no conflict of 'a.b' was asked"),
        (lambda: PolicyManager().evaluate(""), "event_type: must be a dotted name"),
        (lambda: PolicyStore_load("a/b"), "mission: 'a/b' cannot be a file name"),
        (lambda: PolicyStore_load("a\\b"), "mission: 'a\\\\b' cannot be a file name"),
        (lambda: PolicyStore_load(".x"), "mission: '.x' cannot be a file name"),
        (lambda: PolicyStore_load(""), "mission: '' cannot be a file name"),
    ],
)
def test_errors_name_the_field(call, message):
    with pytest.raises(EventError) as exc:
        call()
    assert str(exc.value).startswith(message), str(exc.value)


def PolicyStore_load(mission: str) -> object:  # noqa: N802
    from tasking.events import PolicyStore

    return PolicyStore("/nonexistent-dir").load(mission)


def test_policy_store_saves_and_loads_per_mission(tmp_path):
    from tasking.events import PolicyStore

    store = PolicyStore(tmp_path / "store")
    assert store.missions() == ()
    a = PolicySet(mission="alpha", default=SM, policies=(TagPolicy("victim", SP),))
    path = store.save(a)
    assert path == tmp_path / "store" / "alpha.json" and path.is_file()
    store.save(PolicySet(mission="beta"))
    assert store.missions() == ("alpha", "beta") and store.load("alpha") == a
    with pytest.raises(EventError) as exc:
        store.load("gamma")
    assert str(exc.value) == f"mission: no policy set saved for 'gamma' in {tmp_path / 'store'}"


def test_string_forms_of_the_default_and_policies():
    assert PolicyManager(default="S+").default is SP and PolicyManager(default="S-").default is SM
    assert PolicyManager(default="communicative").default is SP and PolicyManager(default=SM).default is SM
    assert TagPolicy("a", "S+").policy is SP and TagPolicy("a", "S-").policy is SM
    with pytest.raises(EventError) as exc:
        TagPolicy("a", "D")
    assert str(exc.value) == "policy: a tag policy is S+ or S-; remove the policy to get D"


def test_decision_cache_and_evaluation_details():
    mgr = conflicted(default="silent")
    ev = Event("x.e", 1.0, "r1", tags=("own",))
    assert mgr.decisions == {}
    send, tags, key = mgr.decide(ev)
    assert send is True and "own" in tags and {"a", "b"} <= set(tags)
    assert mgr.decisions[(ev.type, ev.criticality, ev.tags)] == (send, tags, key)
    plain = mgr.evaluate("y.e")
    assert plain.conflict is False and plain.pending is False and plain.send is False
    ep = mgr.evaluate("x.e")
    assert ep.conflict is True and ep.pending is False and ep.resolved is SP


class _Answering:
    def __init__(self, answer: object) -> None:
        self.answer = answer
        self.asked: list = []

    def ask(self, conflict):
        self.asked.append(conflict)
        return self.answer


def test_ask_mode_keeps_the_answer_and_passes_the_criticality():
    from tasking.events import Criticality

    sup = _Answering("S-")
    mgr = conflicted(default="communicative", mode="ask", resolver=sup)
    first = mgr.evaluate("x.e", Criticality.WARNING)
    again = mgr.evaluate("x.e", Criticality.WARNING)
    assert first.resolved is SM and not first.pending and again.resolved is SM and not again.pending
    assert len(sup.asked) == 1 and sup.asked[0].criticality is Criticality.WARNING
    with pytest.raises(EventError) as exc:
        conflicted(mode="ask", resolver=_Answering("Q")).evaluate("x.e")
    assert str(exc.value).startswith("answer: must be S+, S- or D")


def test_policy_set_normalises_and_defaults(tmp_path):
    from tasking.events import PolicyStore

    ps = PolicySet(policies=[TagPolicy("a", SP)])  # type: ignore[arg-type]
    assert ps.policies == (TagPolicy("a", SP),) and isinstance(ps.policies, tuple)
    assert PolicySet.from_dict({}).mission == "mission"
    store = PolicyStore(tmp_path / "deep" / "store")  # parents are created
    store.save(PolicySet(mission="Xray"))  # any name without a path separator or leading dot
    assert store.missions() == ("Xray",)
