"""Public functions the whole suite never ran (issue 19, coverage report): the live mission, its log,
its replay, the console, the network helpers and the scenario writers.

Each test calls the function through its public import and pins what it returns, so that a
one-line break of the function fails it.
"""

from __future__ import annotations

import json
import socket
import threading
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from tasking.cli import main
from tasking.events import Event, EventError
from tasking.events.event import Image
from tasking.net.robot import StreamSource, event_of
from tasking.queries import Query, QueryError
from tasking.scenarios import production_hall as ph
from tasking.scenarios.soccer import load_soccer, save_soccer, simulate
from tasking.sim import load_scenario
from tasking.sim.live import LiveMission, MissionReplay
from tasking.sim.simulator import Metrics

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "instances" / "scenarios" / "robocup2009.json"
TWO_ROOMS = str(ROOT / "instances" / "scenarios" / "two_rooms.json")
PNG = b"\x89PNG\r\n\x1a\nnot really"


@pytest.fixture
def live(tmp_path: Path) -> Iterator[LiveMission]:
    sc = load_scenario(SCENARIO)
    m = LiveMission(
        sc.world,
        allocator="greedy",
        name=sc.name,
        config=replace(sc.config, random_victims=0),
        t_veto=5.0,
        log_path=tmp_path / "mission.sqlite",
    )
    yield m
    m.close()


# ----------------------------------------------------------------------------- the live mission and its log


def test_unsubscribe_stops_the_notifications(live: LiveMission) -> None:
    seen: list[str] = []
    unsubscribe = live.subscribe(lambda kind, data: seen.append(kind))
    live.advance(1.0)
    assert "changed" in seen
    unsubscribe()
    n = len(seen)
    live.advance(2.0)
    assert len(seen) == n
    unsubscribe()  # a second call is harmless


def test_query_closed_and_the_log_entry_count_closed(live: LiveMission) -> None:
    h = live.queries.ask(Query(type="photo", description="a victim?", options=("yes", "no")))
    qid = h.query.id
    assert qid is not None and live.query_closed(qid) is False
    live.answer_query(qid, {"answer": "yes"})
    assert live.query_closed(qid) is True
    with pytest.raises(QueryError, match="no query 9999"):
        live.query_closed(9999)

    live.ingest([Event("camera.snapshot", 0.0, "ext1", text="look")])
    live.advance(1.0)
    log = live.log
    assert log.closed is False
    entries = log.query()
    assert log.count() == len(entries) > 0
    snap = next(e for e in entries if e.event.type == "camera.snapshot")
    got = log.entry(snap.id)
    assert got is not None and got.id == snap.id and got.event.text == "look"
    assert log.entry(10**6) is None
    live.close()
    assert log.closed is True


def test_replay_queries_and_policies_are_those_recorded_at_the_end(tmp_path: Path) -> None:
    sc = load_scenario(SCENARIO)
    path = tmp_path / "m.sqlite"
    m = LiveMission(sc.world, allocator="greedy", name=sc.name, log_path=path)
    h = m.queries.ask(Query(type="photo", description="a victim?", options=("yes", "no")))
    assert h.query.id is not None
    m.answer_query(h.query.id, {"answer": "no"})
    m.queries.ask(Query(type="photo", description="still open at the end", options=("yes", "no")))
    m.set_policies({"policies": [{"tag": "victim", "policy": "S-"}]})
    m.advance(5.0)
    at_end_q, at_end_p = m.queries_json(), m.policies_json()  # close records them before it withdraws
    m.close()
    rep = MissionReplay(path)
    try:
        q = rep.queries_json()
        assert [o["description"] for o in rep.log.get_meta("queries")["open"]] == ["still open at the end"]
        assert q["open"] == []  # a replay answers nothing
        assert q["decisions"] == json.loads(json.dumps(at_end_q["decisions"]))
        assert [d["answer"] for d in q["decisions"]] == ["no"]
        assert rep.policies_json() == json.loads(json.dumps(at_end_p))
        assert rep.policies_json()["table"]  # the event types seen, with their policy
        assert {"tag": "victim", "policy": "S-"} in rep.policies_json()["policies"]
        pytest.importorskip("fastapi")
        pytest.importorskip("httpx")
        from fastapi.testclient import TestClient

        from tasking.console.app import create_app

        with TestClient(create_app(rep)) as c:
            r = c.get(f"/api/queries/{h.query.id}/image")
            assert r.status_code == 404 and r.json()["detail"] == "a replay keeps no query images"
            assert c.get("/api/queries").json()["decisions"] == q["decisions"]
    finally:
        rep.close()


def test_metrics_to_dict_is_every_figure_with_the_total_distance() -> None:
    m = Metrics(
        time=12.0,
        mission_time=10.5,
        travel_distance={"a": 3.0, "b": 4.5},
        travel_time={"a": 2.0, "b": 3.0},
        tasks_done=2,
        victims_found=1,
        victims_supplied=1,
        coverage=0.25,
    )
    d = m.to_dict()
    assert d == {
        "time": 12.0,
        "mission_time": 10.5,
        "travel_distance": {"a": 3.0, "b": 4.5},
        "travel_time": {"a": 2.0, "b": 3.0},
        "total_distance": 7.5,
        "tasks_done": 2,
        "victims_found": 1,
        "victims_supplied": 1,
        "coverage": 0.25,
    }
    d["travel_distance"]["a"] = 99.0
    assert m.travel_distance["a"] == 3.0  # copies


# ----------------------------------------------------------------------------- the console


def test_generate_token_is_fresh_url_safe_and_32_characters() -> None:
    pytest.importorskip("fastapi")
    from tasking.console.app import generate_token

    a, b = generate_token(), generate_token()
    assert a != b and len(a) == len(b) == 32
    assert set(a) <= set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_")


def test_event_and_query_images_are_served_with_their_media_type(live: LiveMission) -> None:
    pytest.importorskip("fastapi")
    pytest.importorskip("httpx")
    from fastapi.testclient import TestClient

    from tasking.console.app import create_app

    live.ingest([Event("camera.snapshot", 0.0, "ext1", image=Image(data=PNG))])
    live.advance(1.0)
    with TestClient(create_app(live)) as c:
        events = c.get("/api/events").json()["events"]
        snap = next(e for e in events if e["type"] == "camera.snapshot")
        other = next(e for e in events if e["type"] != "camera.snapshot")
        r = c.get(f"/api/events/{snap['id']}/image")
        assert r.status_code == 200 and r.content == PNG and r.headers["content-type"] == "image/png"
        r = c.get(f"/api/events/{other['id']}/image")
        assert r.status_code == 404 and r.json()["detail"] == f"event {other['id']} has no stored image"
        assert c.get("/api/events/999999/image").status_code == 404

        with_image = live.queries.ask(
            Query(
                type="photo",
                description="a victim?",
                options=("yes", "no"),
                image=PNG,
                media_type="image/jpeg",
            )
        )
        without = live.queries.ask(Query(type="photo", description="again?", options=("yes", "no")))
        r = c.get(f"/api/queries/{with_image.query.id}/image")
        assert r.status_code == 200 and r.content == PNG and r.headers["content-type"] == "image/jpeg"
        r = c.get(f"/api/queries/{without.query.id}/image")
        assert r.status_code == 404 and r.json()["detail"] == f"query {without.query.id} has no image"
        r = c.get("/api/queries/9999/image")
        assert r.status_code == 404 and r.json()["detail"] == "no query 9999"


class _Finished:
    """A mission that has ended: the driver's thread only waits for ``stop``."""

    time = 0.0
    speed = 1.0
    paused = False
    finished = "done"
    stopped = False

    def advance(self, until: float) -> float:
        return self.time

    def pause(self) -> None:
        self.paused = True

    def resume(self) -> None:
        self.paused = False


def test_driver_paused_and_alive() -> None:
    from tasking.console.driver import Driver

    mission = _Finished()
    driver = Driver(mission, wall=lambda: 0.0, sleep=lambda s: None)
    assert driver.paused is False and driver.alive is False
    driver.pause()
    assert driver.paused is True
    driver.resume()
    assert driver.paused is False
    driver.start()
    try:
        assert driver.alive is True
    finally:
        driver.stop()
    assert driver.alive is False and driver.error is None
    assert not any(t.name == "mission-driver" and t.is_alive() for t in threading.enumerate())


# ----------------------------------------------------------------------------- network helpers


def test_stream_source_replays_one_robots_events_in_time_order() -> None:
    evs = [
        Event("a", 2.0, "r1", location=(1.0, 2.0)),
        Event("b", 1.0, "r1"),
        Event("c", 1.5, "r2", location=(5.0, 5.0)),
        Event("d", 3.0, "r1"),
    ]
    src = StreamSource(evs, "r1")
    idle = {"phase": "idle", "route": [], "done": {}}
    assert src.robot == "r1" and src.finished is False
    assert src.report() == {"time": 0.0, "position": [0.0, 0.0], **idle}
    assert [e.type for e in src.advance(1.5)] == ["b"]  # r2's event is not this robot's
    assert src.report() == {"time": 1.5, "position": [0.0, 0.0], **idle}
    assert [e.type for e in src.advance(2.0)] == ["a"]  # up to and including t
    assert src.report() == {"time": 2.0, "position": [1.0, 2.0], **idle}
    assert src.advance(1.0) == [] and src.report()["time"] == 2.0  # time does not go back
    src.assign(["x"], [])  # a recording cannot change course: nothing changes
    assert src.report()["route"] == [] and src.advance(2.0) == []
    assert [e.type for e in src.advance(9.0)] == ["d"] and src.finished is True
    assert src.report()["position"] == [1.0, 2.0]  # the last event with a location


def test_event_of_builds_the_event_and_names_where_it_failed() -> None:
    e = event_of({"type": "robot.pose", "time": 1.0, "robot": "r1", "location": [1, 2]}, "msg")
    assert (e.type, e.time, e.robot, e.location) == ("robot.pose", 1.0, "r1", (1.0, 2.0))
    with pytest.raises(EventError) as exc:
        event_of({"type": "a", "time": "x", "robot": "r1"}, "hello.event")
    assert exc.value.field == "hello.event.time"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--listen", "tcp/127.0.0.1:1"], "--listen: applies to --transport zenoh"),
        (["--transport", "zenoh"], "--listen: is required with --transport zenoh"),
        (
            ["--transport", "zenoh", "--listen", "tcp/127.0.0.1:1", "--backend", "highs"],
            "--backend: needs --horizon",
        ),
    ],
)
def test_console_mission_refuses_bad_network_options(
    extra: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["console", TWO_ROOMS, "--port", "0", *extra]) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err


def test_console_mission_names_the_robots_that_sent_no_hello(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("zenoh")
    listen = f"tcp/127.0.0.1:{_free_port()}"
    argv = ["console", TWO_ROOMS, "--port", "0", "--transport", "zenoh", "--listen", listen, "--wait", "0"]
    assert main(argv) == 1
    out, err = capsys.readouterr()
    assert f"tasking console: waiting for robots uav1, uav2 on {listen}" in out
    assert "--wait: no hello from robot(s) uav1, uav2 within 0 s" in err


# ----------------------------------------------------------------------------- scenario writers


def test_production_hall_main_rewrites_the_shipped_instance_byte_for_byte(tmp_path: Path) -> None:
    out = ph.main([str(tmp_path / "hall.json")])
    assert out == tmp_path / "hall.json"
    shipped = ROOT / "instances" / "production_hall.json"
    assert out.read_bytes() == shipped.read_bytes()
    ph.write_json(tmp_path / "again.json")
    data: dict[str, Any] = json.loads((tmp_path / "again.json").read_text(encoding="utf-8"))
    assert set(data["meta"]) >= {"transports", "arrivals", "due"}


def test_save_soccer_writes_what_load_soccer_reads_and_role_name(tmp_path: Path) -> None:
    shipped = ROOT / "instances" / "soccer.json"
    scen = load_soccer(shipped)
    save_soccer(scen, tmp_path / "s.json")
    assert (tmp_path / "s.json").read_bytes() == shipped.read_bytes()
    assert load_soccer(tmp_path / "s.json") == scen
    run = simulate(scen, delay=0)
    assert [run.role_name(j) for j in range(len(scen.role_ids))] == list(scen.role_ids)
    assert run.role_name(-1) == "-"
    assert [run.role_name(int(j)) for j in run.claims[0]] == [scen.role_ids[int(j)] for j in run.claims[0]]
