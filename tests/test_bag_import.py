"""ROS 2 bags to event streams (tasking.events.bag_import, ``tasking events import``).

The tests write their own bags with rosbags' writer, in both storage formats (SQLite3 and MCAP).
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import strict_json

from tasking.cli import main
from tasking.events import load_policies, load_rules, read_stream, replay
from tasking.events.bag_import import BagUnavailableError, import_bag, load_mapping, mapping_from_dict
from tasking.events.errors import EventError
from tasking.events.event import Criticality

rosbag2 = pytest.importorskip("rosbags.rosbag2")
typesys = pytest.importorskip("rosbags.typesys")

EVENTS = Path(__file__).resolve().parent.parent / "instances" / "events"
T0 = 100 * 10**9  # the recording's clock (sim time) at its first message


def _ns(t):
    return T0 + round(t * 1e9)


def _write_bag(path, storage):
    ts = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    T = ts.types
    stamp = T["builtin_interfaces/msg/Time"]

    def header(t, frame="ugv1"):
        ns = _ns(t)
        return T["std_msgs/msg/Header"](stamp=stamp(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame)

    def pose(t, x):
        Pt, Q = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"]
        p = T["geometry_msgs/msg/Pose"](
            position=Pt(x=x, y=0.5, z=0.0), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0)
        )
        return T["geometry_msgs/msg/PoseStamped"](header=header(t), pose=p)

    def battery(t, fraction):
        return T["sensor_msgs/msg/BatteryState"](
            header=header(t),
            voltage=12.0,
            temperature=float("nan"),  # unknown, as ROS drivers report it
            current=-1.0,
            charge=float("nan"),
            capacity=float("nan"),
            design_capacity=10.0,
            percentage=fraction,
            power_supply_status=2,
            power_supply_health=1,
            power_supply_technology=3,
            present=True,
            cell_voltage=np.array([4.0, 4.0, 4.0], dtype=np.float32),
            cell_temperature=np.array([], dtype=np.float32),
            location="slot0",
            serial_number="",
        )

    def twist(t, vx):
        V = T["geometry_msgs/msg/Vector3"]
        tw = T["geometry_msgs/msg/Twist"](linear=V(x=vx, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=0.0))
        return T["geometry_msgs/msg/TwistStamped"](header=header(t), twist=tw)

    def string(text):
        return T["std_msgs/msg/String"](data=text)

    messages = [  # (receive time s, topic, type, message); header stamps on the same clock
        (0.0, "/ugv1/pose", "geometry_msgs/msg/PoseStamped", pose(0.0, 0.0)),
        (0.2, "/ugv1/battery", "sensor_msgs/msg/BatteryState", battery(0.2, 0.25)),
        (0.5, "/ugv1/status", "std_msgs/msg/String", string("ok")),
        (1.0, "/ugv1/pose", "geometry_msgs/msg/PoseStamped", pose(1.0, 0.6)),
        (2.0, "/ugv1/pose", "geometry_msgs/msg/PoseStamped", pose(2.0, 1.2)),
        (2.5, "/ugv1/status", "std_msgs/msg/String", string("victim")),
        (3.0, "/ugv1/pose", "geometry_msgs/msg/PoseStamped", pose(3.0, 1.2)),
        (4.0, "/ugv1/pose", "geometry_msgs/msg/PoseStamped", pose(4.0, 1.2)),
        (4.1, "/ugv1/cmd_vel", "geometry_msgs/msg/TwistStamped", twist(3.1, 0.3)),  # stamped 3.1, late
        (4.2, "/ugv1/battery", "sensor_msgs/msg/BatteryState", battery(4.2, 0.15)),
        (5.0, "/ugv1/pose", "geometry_msgs/msg/PoseStamped", pose(5.0, 1.2)),
        (5.5, "/ugv1/status", "std_msgs/msg/String", string("noise")),
        (6.0, "/ugv1/status", "std_msgs/msg/String", string("stopped")),
        (6.5, "/unmapped", "std_msgs/msg/String", string("ignored")),
    ]
    with rosbag2.Writer(path, version=9, storage_plugin=storage) as w:
        conns = {}
        for _, topic, msgtype, _ in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=ts)
        for t, topic, msgtype, msg in messages:
            w.write(conns[topic], _ns(t), ts.serialize_cdr(msg, msgtype))
    return path


MAPPING = {
    "description": "the test robot's topics",
    "robot": "ugv1",
    "time": "header",
    "topics": {
        "/ugv1/pose": {
            "type": "robot.pose",
            "robot": {"field": "header.frame_id"},
            "location": ["pose.position.x", "pose.position.y"],
        },
        "/ugv1/battery": {
            "type": "battery.level",
            "params": {"fraction": "percentage", "temperature": "temperature", "cell": "cell_voltage[0]"},
            "compute": {"level": "round(fraction * 100, 1)"},
            "criticality": {"field": "power_supply_health", "map": {"1": "information"}, "default": "error"},
        },
        "/ugv1/cmd_vel": {"type": "motion.wantsToMove", "params": {"velocity": "twist.linear.x"}},
        "/ugv1/status": [
            {
                "type": {"field": "data", "map": {"ok": "signOfLife", "stopped": "motion.wantsToStop"}},
                "time": "receive",
            },
            {
                "type": "victim.found",
                "time": "receive",
                "when": {"data": "victim"},
                "criticality": "warning",
                "text": "victim reported ({report})",
                "params": {"report": "data"},
                "tags": ["recorded"],
            },
        ],
    },
}

F15 = float(np.float32(0.15))  # BatteryState.percentage is a float32
EXPECTED = [  # (type, time, robot, criticality, location, params, text, tags)
    ("robot.pose", 0.0, "ugv1", "information", (0.0, 0.5), {}, None, ()),
    (
        "battery.level",
        0.2,
        "ugv1",
        "information",
        None,
        {"fraction": 0.25, "temperature": None, "cell": 4.0, "level": 25.0},
        None,
        (),
    ),
    ("signOfLife", 0.5, "ugv1", "information", None, {}, None, ()),
    ("robot.pose", 1.0, "ugv1", "information", (0.6, 0.5), {}, None, ()),
    ("robot.pose", 2.0, "ugv1", "information", (1.2, 0.5), {}, None, ()),
    (
        "victim.found",
        2.5,
        "ugv1",
        "warning",
        None,
        {"report": "victim"},
        "victim reported ({report})",
        ("recorded",),
    ),
    ("robot.pose", 3.0, "ugv1", "information", (1.2, 0.5), {}, None, ()),
    ("motion.wantsToMove", 3.1, "ugv1", "information", None, {"velocity": 0.3}, None, ()),
    ("robot.pose", 4.0, "ugv1", "information", (1.2, 0.5), {}, None, ()),
    (
        "battery.level",
        4.2,
        "ugv1",
        "information",
        None,
        {"fraction": F15, "temperature": None, "cell": 4.0, "level": 15.0},
        None,
        (),
    ),
    ("robot.pose", 5.0, "ugv1", "information", (1.2, 0.5), {}, None, ()),
    ("motion.wantsToStop", 6.0, "ugv1", "information", None, {}, None, ()),
]


def _tuple(ev):
    return (
        ev.type,
        round(ev.time, 9),
        ev.robot,
        ev.criticality.label,
        ev.location,
        ev.params.to_json(),
        ev.text,
        ev.tags,
    )


@pytest.fixture(scope="module", params=["SQLITE3", "MCAP"])
def bag(request, tmp_path_factory):
    storage = getattr(rosbag2.StoragePlugin, request.param)
    return _write_bag(tmp_path_factory.mktemp(request.param.lower()) / "mission", storage)


@pytest.fixture
def mapfile(tmp_path):
    def write(obj):
        p = tmp_path / "map.json"
        p.write_text(json.dumps(obj) if not isinstance(obj, str) else obj)
        return p

    return write


def test_import_gives_exactly_the_mapped_events(bag):
    res = import_bag(bag, mapping_from_dict(MAPPING, "map.json"))
    assert [_tuple(e) for e in res.events] == EXPECTED
    assert res.start_ns == T0
    tallies = {t: (v.msgtype, v.messages, v.events, v.skipped) for t, v in res.topics.items()}
    assert tallies == {
        "/ugv1/pose": ("geometry_msgs/msg/PoseStamped", 6, 6, 0),
        "/ugv1/battery": ("sensor_msgs/msg/BatteryState", 2, 2, 0),
        "/ugv1/cmd_vel": ("geometry_msgs/msg/TwistStamped", 1, 1, 0),
        "/ugv1/status": ("std_msgs/msg/String", 4, 3, 1),  # "noise": no rule makes an event
    }


def test_storage_file_and_directory_give_the_same_events(bag):
    mapping = mapping_from_dict(MAPPING)
    (storage,) = [p for p in bag.iterdir() if p.suffix in (".db3", ".mcap")]
    assert [_tuple(e) for e in import_bag(storage, mapping).events] == EXPECTED


def test_criticality_table_default_and_receive_time(bag):
    m = json.loads(json.dumps(MAPPING))
    m["topics"]["/ugv1/battery"]["criticality"]["map"] = {"2": "information"}  # health 1 is not in it
    m["topics"]["/ugv1/pose"]["time"] = "receive"
    events = import_bag(bag, mapping_from_dict(m)).events
    assert {e.criticality for e in events if e.type == "battery.level"} == {Criticality.ERROR}
    assert [round(e.time, 9) for e in events if e.type == "robot.pose"] == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]


def test_cli_import_then_replay_through_the_usar_rules_and_policies(bag, mapfile, tmp_path, capsys):
    out = tmp_path / "stream.jsonl"
    rc = main(["events", "import", str(bag), "--mapping", str(mapfile(MAPPING)), "--out", str(out), "--json"])
    summary = strict_json(capsys.readouterr().out)["summary"]
    assert rc == 0 and summary["events"] == len(EXPECTED) and summary["by_type"]["robot.pose"] == 6
    events = read_stream(out)
    assert [_tuple(e) for e in events] == EXPECTED
    res = replay(events, load_rules(EVENTS / "usar_rules.json"), load_policies(EVENTS / "usar_policies.json"))
    sent = [(e.type, round(e.time, 9)) for e in res.sent]
    assert ("robot.moved", 1.0) in sent and ("robot.moved", 2.0) in sent  # progress: S+
    assert ("victim.found", 2.5) in sent
    assert ("robot.stuck", 5.6) in sent  # wants to move at 3.1, no move within 0.75 / 0.3 s
    assert ("battery.low", 4.2) in sent
    assert "robot.pose" not in {t for t, _ in sent}  # silent by default
    rc = main(
        [
            "events",
            "replay",
            str(out),
            "--rules",
            str(EVENTS / "usar_rules.json"),
            "--policies",
            str(EVENTS / "usar_policies.json"),
            "--json",
        ]
    )
    lines = capsys.readouterr().out.strip().splitlines()
    assert rc == 0 and strict_json(lines[-1])["summary"]["sent"] == len(res.sent) == len(lines) - 1


def test_cli_import_prints_the_stream_without_out(bag, mapfile, capsys):
    rc = main(["events", "import", str(bag), "--mapping", str(mapfile(MAPPING))])
    lines = capsys.readouterr().out.strip().splitlines()
    assert rc == 0 and len(lines) == len(EXPECTED) + 1 + 4  # events, summary, one line per topic
    assert [strict_json(s)["type"] for s in lines[: len(EXPECTED)]] == [e[0] for e in EXPECTED]
    assert lines[len(EXPECTED)].startswith(f"summary: {len(EXPECTED)} events")


def _broken(change):
    m = json.loads(json.dumps(MAPPING))
    change(m)
    return m


@pytest.mark.parametrize(
    ("mapping", "needles"),
    [
        (
            _broken(lambda m: m["topics"].update({"/nope": {"type": "x.y"}})),
            ["topics./nope", "no such topic", "/ugv1/pose"],
        ),
        (
            _broken(lambda m: m["topics"]["/ugv1/battery"]["params"].update({"fraction": "percentag"})),
            ["topics./ugv1/battery.params.fraction", "no field 'percentag'", "sensor_msgs/msg/BatteryState"],
        ),
        (
            _broken(
                lambda m: m["topics"]["/ugv1/pose"].update({"location": ["pose.position.x", "pose.spot.y"]})
            ),
            ["topics./ugv1/pose.location[1]", "no field 'spot'"],
        ),
        (
            _broken(lambda m: m["topics"]["/ugv1/cmd_vel"].update({"params": {"v": "twist.linear[0]"}})),
            ["topics./ugv1/cmd_vel.params.v", "'[0]'"],
        ),
        ("{", ["map.json", "is not valid JSON"]),
        (
            _broken(lambda m: m["topics"]["/ugv1/pose"].update({"typ": "a"})),
            ["topics./ugv1/pose.typ", "unknown field"],
        ),
        (_broken(lambda m: m["topics"]["/ugv1/pose"].pop("type")), ["topics./ugv1/pose.type", "is required"]),
        (
            _broken(lambda m: m["topics"]["/ugv1/pose"].update({"type": "not a type"})),
            ["topics./ugv1/pose.type"],
        ),
        (_broken(lambda m: m.update({"time": "wall"})), ["map.json: time", "receive"]),
        (_broken(lambda m: m.pop("robot")), ["topics./ugv1/battery.robot", "is required"]),
        (
            _broken(lambda m: m["topics"]["/ugv1/battery"].update({"type": {"field": "voltage"}})),
            ["topics./ugv1/battery.type", "dotted name", "12.0", "message 1 of /ugv1/battery"],
        ),
        (
            _broken(lambda m: m["topics"]["/ugv1/battery"].update({"compute": {"level": "fraction *"}})),
            ["topics./ugv1/battery.compute.level", "does not parse"],
        ),
        (_broken(lambda m: m["topics"]["/ugv1/pose"].update({"text": "at {where}"})), ["text", "where"]),
    ],
)
def test_bad_mapping_is_one_named_line(bag, mapfile, tmp_path, capsys, mapping, needles):
    out = tmp_path / "s.jsonl"
    rc = main(["events", "import", str(bag), "--mapping", str(mapfile(mapping)), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and len(err.splitlines()) == 1 and err.startswith("tasking events: error: ")
    for needle in needles:
        assert needle in err, (needle, err)
    assert not out.exists()


def test_bad_bag_and_out_paths(bag, mapfile, tmp_path, capsys):
    m = str(mapfile(MAPPING))
    for argv, needle in (
        ([str(tmp_path / "none"), "--mapping", m], "does not exist"),
        ([m, "--mapping", m], "cannot be read as a ROS 2 bag"),
        ([str(bag), "--mapping", m, "--out", str(tmp_path / "no" / "s.jsonl")], "--out"),
        ([str(bag), "--mapping", str(tmp_path / "missing.json")], "missing.json: cannot be read"),
    ):
        assert main(["events", "import", *argv]) == 1
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and needle in err, err


def test_missing_extra_names_it(bag, mapfile, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)
    with pytest.raises(BagUnavailableError, match=r"pip install 'tasking\[ros\]'"):
        import_bag(bag, mapping_from_dict(MAPPING))
    assert main(["events", "import", str(bag), "--mapping", str(mapfile(MAPPING))]) == 1
    err = capsys.readouterr().err.strip()
    assert "pip install 'tasking[ros]'" in err and len(err.splitlines()) == 1


def test_load_mapping_names_the_file(mapfile):
    assert set(load_mapping(mapfile(MAPPING)).rules) == set(MAPPING["topics"])
    with pytest.raises(EventError, match=r"map\.json: topics: must be a non-empty object"):
        load_mapping(mapfile({"topics": {}}))
