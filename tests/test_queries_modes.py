import json

import pytest

from tasking.events import TagConfig, TagRegistry
from tasking.queries import FakeClock, Mode, ModePolicy, Query, QueryError, QueryManager


def q(type_="rescue.victim.verify", tags=(), default_mode=None):
    return Query(type_, "decide", ("yes", "no"), tags=tags, default_mode=default_mode)


def test_mode_parse_and_properties():
    assert Mode.parse("av") is Mode.AV
    assert [m.supervised for m in Mode] == [True, True, True, False, False, False]
    assert Mode.AV.highlights and Mode.AC.highlights and not Mode.SD.highlights
    assert Mode.AV.label == "autonomous with veto"
    with pytest.raises(QueryError) as exc:
        Mode.parse("XX", "types.a")
    assert exc.value.field == "types.a"


def test_default_is_supervisor_decision():
    pol = ModePolicy()
    assert pol.mode_for(q()) is Mode.SD
    assert pol.choice_for(q()).source == "default"


def test_lookup_order_type_then_tags_then_query_default_then_default():
    reg = TagRegistry(TagConfig(manual=(("critical", ("rescue.victim.verify",)),)))
    pol = ModePolicy(Mode.AD, registry=reg)
    query = q(tags=("own",), default_mode=Mode.AC)
    assert pol.choice_for(query).source == "query"  # the querist's proposal before the default
    assert pol.mode_for(q()) is Mode.AD
    steps = [
        (pol.set_tag, "rescue", Mode.AR, ("tag", "rescue")),
        (pol.set_tag, "rescue.victim", Mode.AA, ("tag", "rescue.victim")),  # longer prefix first
        (pol.set_tag, "critical", Mode.AV, ("tag", "critical")),  # manual tag before prefixes
        (pol.set_tag, "own", Mode.SD, ("tag", "own")),  # the query's own tag before the registry's
        (pol.set_type, "rescue.victim.verify", Mode.AC, ("type", "rescue.victim.verify")),
    ]
    for setter, key, mode, (source, k) in steps:
        setter(key, mode)
        choice = pol.choice_for(query)
        assert (choice.mode, choice.source, choice.key) == (mode, source, k)
    pol.clear_type("rescue.victim.verify")
    assert pol.mode_for(query) is Mode.SD
    pol.clear_tag("own")
    assert pol.mode_for(query) is Mode.AV
    assert pol.keys("rescue.victim.verify", ("own",)) == (
        ("type", "rescue.victim.verify"),
        ("tag", "own"),
        ("tag", "critical"),
        ("tag", "rescue.victim"),
        ("tag", "rescue"),
    )


def test_registry_changes_apply_at_once():
    reg = TagRegistry()
    pol = ModePolicy(registry=reg, tags={"urgent": "AD"})
    assert pol.mode_for(q("drc.state.autonomy")) is Mode.SD
    reg.add("urgent", "drc.*")
    assert pol.mode_for(q("drc.state.autonomy")) is Mode.AD
    reg.remove("urgent", "drc.state.autonomy")
    assert pol.mode_for(q("drc.state.autonomy")) is Mode.SD


def test_mode_changed_at_run_time_applies_to_the_next_query():
    clk = FakeClock()
    mgr = QueryManager(ModePolicy(Mode.SD), clock=clk)
    first = mgr.ask(q())
    assert not first.done()
    mgr.policy.set_tag("rescue", Mode.AD)
    second = mgr.ask(q())
    assert second.done() and second.answer() == "yes"
    assert not first.done()  # an open query keeps the mode it was asked in
    mgr.policy.default = "AR"
    assert mgr.policy.default is Mode.AR


def test_errors_name_the_field():
    pol = ModePolicy()
    with pytest.raises(QueryError) as exc:
        pol.set_type("not a type", Mode.AD)
    assert exc.value.field == "query_type"
    with pytest.raises(QueryError) as exc:
        pol.set_tag("victim", "ZZ")
    assert exc.value.field == "tags.victim"
    with pytest.raises(QueryError) as exc:
        pol.clear_tag("victim")
    assert exc.value.field == "tag"
    with pytest.raises(QueryError) as exc:
        pol.clear_type("a.b")
    assert exc.value.field == "query_type"
    with pytest.raises(QueryError) as exc:
        ModePolicy(default="nope")
    assert exc.value.field == "default"


def test_round_trip():
    pol = ModePolicy("AD", types={"solver.incumbent": "AV"}, tags={"victim": "AC"})
    d = json.loads(json.dumps(pol.to_dict()))
    assert d == {"default": "AD", "types": {"solver.incumbent": "AV"}, "tags": {"victim": "AC"}}
    back = ModePolicy.from_dict(d)
    assert back.to_dict() == d
    with pytest.raises(QueryError) as exc:
        ModePolicy.from_dict({"default": "AD", "extra": 1})
    assert exc.value.field == "extra"
    with pytest.raises(QueryError) as exc:
        ModePolicy.from_dict({"tags": {"victim": "??"}})
    assert exc.value.field == "tags.victim"
