import json

import pytest

from tasking.events import EventError, TagConfig, TagRegistry, prefix_tags


def test_automatic_tags_from_name_prefixes():
    assert prefix_tags("victim.found") == ("victim",)
    assert prefix_tags("robot.status.battery") == ("robot", "robot.status")
    assert prefix_tags("signOfLife") == ()
    reg = TagRegistry()
    assert reg.tags_for("victim.found") == ("victim",)
    off = TagRegistry(TagConfig(auto_prefix=False))
    assert off.tags_for("victim.found") == ()


def test_manual_mappings_with_patterns_after_the_automatic_tags():
    reg = TagRegistry(
        TagConfig(
            manual=(("robot.status", ("signOfLife", "battery.*")), ("perception", ("victim.seeEvidence",)))
        )
    )
    assert reg.tags_for("signOfLife") == ("robot.status",)
    assert reg.tags_for("battery.level") == ("battery", "robot.status")
    assert reg.tags_for("victim.seeEvidence") == ("victim", "perception")
    assert reg.tags_for("victim.found") == ("victim",)


def test_tags_change_at_run_time():
    reg = TagRegistry()
    seen = []
    reg.subscribe(lambda: seen.append(1))
    reg.define("task execution")
    assert reg.manual_tags() == ("task execution",)
    reg.add("task execution", "victim.found")
    assert reg.tags_for("victim.found") == ("victim", "task execution")
    reg.remove("task execution", "victim.found")
    assert reg.tags_for("victim.found") == ("victim",)
    # removing an automatic mapping records an exclusion; adding it back lifts it
    reg.remove("victim", "victim.discarded")
    assert reg.tags_for("victim.discarded") == ()
    assert reg.tags_for("victim.found") == ("victim",)
    reg.add("victim", "victim.discarded")
    assert reg.tags_for("victim.discarded") == ("victim",)
    with pytest.raises(EventError, match="does not carry") as exc:
        reg.remove("perception", "victim.found")
    assert exc.value.field == "event_type"
    reg.remove_tag("victim")  # the whole category: automatic and manual mappings
    assert reg.tags_for("victim.found") == ()
    assert reg.tags_for("victim.discarded") == ()
    reg.add("victim", "victim.found")  # an explicit mapping wins over the exclusion
    assert reg.tags_for("victim.found") == ("victim",)
    assert len(seen) >= 6


def test_a_pattern_mapping_can_exclude_one_type():
    reg = TagRegistry(TagConfig(manual=(("robot.status", ("battery.*",)),)))
    reg.remove("robot.status", "battery.voltage")
    assert reg.tags_for("battery.voltage") == ("battery",)
    assert reg.tags_for("battery.level") == ("battery", "robot.status")


def test_only_manual_mappings_are_persisted_and_reloaded(tmp_path):
    reg = TagRegistry()
    reg.add("robot.status", "signOfLife")
    reg.add("robot.status", "battery.*")
    reg.remove("victim", "victim.discarded")
    path = tmp_path / "tags.json"
    reg.save(path)
    data = json.loads(path.read_text())
    assert data == {
        "auto_prefix": True,
        "manual": {"robot.status": ["signOfLife", "battery.*"]},
        "exclude": {"victim": ["victim.discarded"]},
    }
    assert "victim" not in data["manual"]  # automatic tags are rebuilt, not stored
    again = TagRegistry.load(path)
    for t in ("signOfLife", "battery.level", "victim.found", "victim.discarded", "x.y.z"):
        assert again.tags_for(t) == reg.tags_for(t)


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"manual": {"t": "a.b"}}, "tags.manual.t"),
        ({"manual": {"t": ["a b"]}}, "tags.manual.t[0]"),
        ({"manual": {"t": ["a..b"]}}, "tags.manual.t[0]"),
        ({"auto_prefix": "yes"}, "tags.auto_prefix"),
        ({"colour": 1}, "tags.colour"),
    ],
)
def test_tag_config_errors_name_the_field(data, field):
    with pytest.raises(EventError) as exc:
        TagConfig.from_dict(data)
    assert exc.value.field == field


def test_load_errors_name_the_file(tmp_path):
    bad = tmp_path / "tags.json"
    bad.write_text('{"manual": {"t": 3}}')
    with pytest.raises(EventError) as exc:
        TagRegistry.load(bad)
    assert str(exc.value).startswith(f"{bad}: manual.t:")
    with pytest.raises(EventError, match="cannot be read"):
        TagRegistry.load(tmp_path / "missing.json")
