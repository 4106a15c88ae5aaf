"""MCAP export for Foxglove (tasking.sim.mcap, ``tasking sim --mcap``): read back with the mcap reader."""

import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import strict_json

from tasking.cli import main
from tasking.events.event import Criticality
from tasking.sim import RobotLost, RobotStuck, SimError, load_scenario, run_sim
from tasking.sim.mcap import MISSION_EPOCH_NS, McapUnavailableError, trace_times, write_mcap

mcap_reader = pytest.importorskip("mcap.reader")
pytest.importorskip("foxglove")

SCEN = Path(__file__).resolve().parent.parent / "instances" / "scenarios"


@pytest.fixture(scope="module")
def mission():
    sc = load_scenario(SCEN / "robocup2009.json")
    faults = (
        *sc.faults,
        RobotStuck(time=3.0, robot="tracked", duration=4.0),
        RobotLost(time=30.0, robot="wheeled"),
    )
    res = run_sim(sc.world, allocator="hungarian", faults=faults, config=sc.config, seed=sc.seed, until=60.0)
    return sc.world, res


def _read(path):
    with open(path, "rb") as fh:
        reader = mcap_reader.make_reader(fh)
        summary = reader.get_summary()
        messages = [
            (ch.topic, sch.name if sch else "", msg)
            for sch, ch, msg in reader.iter_messages(log_time_order=False)
        ]
    return summary, messages


def _decoder(schema_data, name):
    """A protobuf class from the schema stored in the file (Foxglove's schemas are protobuf)."""
    descriptor_pb2 = pytest.importorskip("google.protobuf.descriptor_pb2")
    from google.protobuf import descriptor_pool, message_factory

    pool = descriptor_pool.DescriptorPool()
    for fd in descriptor_pb2.FileDescriptorSet.FromString(schema_data).file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def test_channels_counts_and_schemas_match_the_result(mission, tmp_path):
    world, res = mission
    assert any(e.criticality is Criticality.WARNING for e in res.events)  # robot.stuck: a WARNING log
    out = tmp_path / "m.mcap"
    summary = write_mcap(out, world, res)
    stats, messages = _read(out)
    topics = {ch.topic: cid for cid, ch in stats.channels.items()}
    robots = [r.id for r in world.robots]
    expected = {
        "/arena": 1,
        "/robots": sum(len(t) for t in res.traces.values()),
        "/events": len(res.events),
        "/plans": len(res.steps),
        **{f"/robots/{r}/pose": len(res.traces[r]) for r in robots},
    }
    counts = {t: stats.statistics.channel_message_counts[cid] for t, cid in topics.items()}
    assert counts == expected == dict(summary.channels)
    assert summary.messages == sum(expected.values()) == len(messages)
    assert summary.bytes == out.stat().st_size
    names = {t: stats.schemas[stats.channels[cid].schema_id].name for t, cid in topics.items()}
    assert names == dict(summary.schemas)
    assert names["/arena"] == names["/robots"] == "foxglove.SceneUpdate"
    assert names["/events"] == "foxglove.Log" and names["/plans"] == "tasking.PlanStep"
    assert all(names[f"/robots/{r}/pose"] == "foxglove.PoseInFrame" for r in robots)
    plan_schema = stats.schemas[stats.channels[topics["/plans"]].schema_id]
    assert plan_schema.encoding == "jsonschema" and json.loads(plan_schema.data)["type"] == "object"
    assert not [p for p in tmp_path.iterdir() if p.name != "m.mcap"]  # no temporary file left


def test_timestamps_are_mission_time_and_monotone(mission, tmp_path):
    world, res = mission
    out = tmp_path / "m.mcap"
    write_mcap(out, world, res)
    _, messages = _read(out)
    times = [m.log_time for _, _, m in messages]
    assert times == sorted(times) and times[0] == MISSION_EPOCH_NS  # the file is in log-time order
    assert all(m.publish_time == m.log_time for _, _, m in messages)
    assert [m.log_time for t, _, m in messages if t == "/events"] == [round(e.time * 1e9) for e in res.events]
    assert [m.log_time for t, _, m in messages if t == "/plans"] == [round(s.time * 1e9) for s in res.steps]
    assert times[-1] <= round(res.metrics.time * 1e9)
    for rid in res.traces:
        pose_times = [m.log_time for t, _, m in messages if t == f"/robots/{rid}/pose"]
        assert pose_times == [round(t * 1e9) for t in trace_times(world, res, rid)]


def test_payloads_decode_events_poses_and_plans(mission, tmp_path):
    world, res = mission
    out = tmp_path / "m.mcap"
    write_mcap(out, world, res)
    stats, messages = _read(out)
    schema = {s.name: s.data for s in stats.schemas.values()}
    log_cls = _decoder(schema["foxglove.Log"], "foxglove.Log")
    logs = [log_cls.FromString(m.data) for t, _, m in messages if t == "/events"]
    level = {Criticality.INFORMATION: "INFO", Criticality.WARNING: "WARNING", Criticality.ERROR: "ERROR"}
    for log, ev in zip(logs, res.events, strict=True):
        assert log.name == ev.robot and log.message.startswith(ev.type)
        assert (
            log_cls.DESCRIPTOR.fields_by_name["level"].enum_type.values_by_number[log.level].name
            == level[ev.criticality]
        )
        assert log.timestamp.seconds * 10**9 + log.timestamp.nanos == round(ev.time * 1e9)
    pose_cls = _decoder(schema["foxglove.PoseInFrame"], "foxglove.PoseInFrame")
    for rid, trace in res.traces.items():
        poses = [pose_cls.FromString(m.data) for t, _, m in messages if t == f"/robots/{rid}/pose"]
        xy = np.array([[p.pose.position.x, p.pose.position.y] for p in poses])
        assert np.allclose(xy, trace) and all(p.frame_id == "arena" for p in poses)
    scene_cls = _decoder(schema["foxglove.SceneUpdate"], "foxglove.SceneUpdate")
    arena = scene_cls.FromString(next(m.data for t, _, m in messages if t == "/arena"))
    assert {e.id for e in arena.entities} == {"arena", "tasks"}
    tasks = next(e for e in arena.entities if e.id == "tasks")
    assert sorted(x.text for x in tasks.texts) == sorted(t.id for t in world.tasks)
    rows, cols = world.arena.shape
    cells = next(e for e in arena.entities if e.id == "arena").cubes
    assert sum(round(c.size.x / world.arena.cell_size) for c in cells) == rows * cols  # every cell covered
    last = {}
    for t, _, m in messages:
        if t == "/robots":
            (ent,) = scene_cls.FromString(m.data).entities
            last[ent.id] = ent
    for rid, trace in res.traces.items():  # the last update holds the whole driven path
        line = last[f"robot/{rid}"].lines[0].points
        assert np.allclose([[p.x, p.y] for p in line], trace)
    plans = [strict_json(m.data.decode()) for t, _, m in messages if t == "/plans"]
    assert [p["routes"] for p in plans] == [{r: list(v) for r, v in s.routes.items()} for s in res.steps]
    assert [p["trigger"] for p in plans] == [s.trigger for s in res.steps]


def test_trace_times_are_exact_at_the_position_events(mission):
    world, res = mission
    for rid, trace in res.traces.items():
        times = trace_times(world, res, rid)
        assert times[0] == 0.0 and np.all(np.diff(times) >= 0) and times[-1] <= res.metrics.time
        seg = 1
        for ev in res.events:
            if ev.robot != rid or ev.type not in ("signOfLife", "robot.stuck") or ev.location is None:
                continue
            p = np.asarray(ev.location[:2])
            while True:  # the first segment (from the previous anchor's on) that holds the position
                a, b = trace[seg - 1], trace[seg]
                f = np.clip((p - a) @ (b - a) / max((b - a) @ (b - a), 1e-12), 0, 1)
                if np.linalg.norm(a + f * (b - a) - p) < 1e-6:
                    break
                seg += 1
            # inside the segment the robot is between its ends' times; at its end it has arrived there
            lo, hi = (seg, seg + 1) if np.allclose(p, b) else (seg - 1, seg)
            assert times[lo] - 1e-9 <= ev.time <= (times[hi] if hi < len(times) else np.inf) + 1e-9


def test_trace_times_stand_still_while_serving(mission):
    world, res = mission
    for rid in res.traces:
        times = trace_times(world, res, rid)
        started = {}
        for ev in res.events:
            if ev.robot == rid and ev.type == "task.started":
                started[ev.params["task"]] = ev.time
            elif ev.robot == rid and ev.type == "task.done":
                t0 = started.pop(ev.params["task"])
                assert not np.any((times > t0 + 1e-9) & (times < ev.time - 1e-9)), (rid, t0, ev.time)


def test_a_trace_with_times_is_used_as_it_is(mission, tmp_path):
    world, res = mission
    timed = {r: np.column_stack([np.linspace(0.0, 10.0, len(t)), t]) for r, t in res.traces.items()}
    out = tmp_path / "m.mcap"
    write_mcap(out, world, replace(res, traces=timed))
    _, messages = _read(out)
    for rid, tr in timed.items():
        got = [m.log_time for t, _, m in messages if t == f"/robots/{rid}/pose"]
        assert got == [round(t * 1e9) for t in tr[:, 0]]


def test_unwritable_path_leaves_nothing(mission, tmp_path):
    world, res = mission
    with pytest.raises(SimError, match="cannot be written"):
        write_mcap(tmp_path / "no" / "m.mcap", world, res)
    folder = tmp_path / "d"
    folder.mkdir()
    with pytest.raises(SimError, match="cannot be written"):
        write_mcap(folder, world, res)  # a directory: the rename fails after the file was written
    assert list(tmp_path.iterdir()) == [folder] and list(folder.iterdir()) == []


def test_missing_extra_names_it(mission, tmp_path, monkeypatch):
    world, res = mission
    monkeypatch.setitem(sys.modules, "foxglove", None)
    with pytest.raises(McapUnavailableError, match=r"pip install 'tasking\[mcap\]'"):
        write_mcap(tmp_path / "m.mcap", world, res)
    assert list(tmp_path.iterdir()) == []


def test_cli_sim_mcap(tmp_path, capsys):
    out = tmp_path / "run.mcap"
    argv = ["sim", str(SCEN / "robocup2009.json"), "--allocator", "hungarian", "--until", "40", "--json"]
    assert main([*argv, "--mcap", str(out)]) == 0
    result = strict_json(capsys.readouterr().out)
    stats, _ = _read(out)
    counts = {ch.topic: stats.statistics.channel_message_counts[cid] for cid, ch in stats.channels.items()}
    assert counts["/plans"] == result["replans"] and counts["/arena"] == 1
    (tmp_path / "d").mkdir()
    for bad in (tmp_path / "missing" / "x.mcap", tmp_path / "d"):
        before = sorted(tmp_path.iterdir())
        assert main([*argv, "--mcap", str(bad)]) == 1
        err = capsys.readouterr().err.strip()
        assert (
            len(err.splitlines()) == 1
            and err.startswith(f"tasking: error: --mcap {bad}")
            and "Traceback" not in err
        )
        assert sorted(tmp_path.iterdir()) == before


def test_cli_sim_mcap_missing_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "foxglove", None)
    out = tmp_path / "run.mcap"
    rc = main(
        ["sim", str(SCEN / "robocup2009.json"), "--allocator", "greedy", "--until", "10", "--mcap", str(out)]
    )
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "pip install 'tasking[mcap]'" in err and len(err.splitlines()) == 1
    assert not out.exists()
