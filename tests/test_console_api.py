"""The console's HTTP and WebSocket API (FastAPI TestClient; the mission is stepped by hand)."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest
from conftest import strict_json

pytest.importorskip("fastapi")
pytest.importorskip("httpx")

from fastapi.testclient import TestClient  # noqa: E402
from starlette.websockets import WebSocketDisconnect  # noqa: E402

from tasking.console.app import create_app  # noqa: E402
from tasking.console.driver import Driver  # noqa: E402
from tasking.sim import load_scenario  # noqa: E402
from tasking.sim.live import LiveMission, MissionReplay  # noqa: E402

SCENARIO = "instances/scenarios/robocup2009.json"
TOKEN = "test-token-123"


@pytest.fixture(scope="module")
def sc():
    return load_scenario(SCENARIO)


@pytest.fixture
def live(sc):
    m = LiveMission(
        sc.world, allocator="greedy", name=sc.name, config=replace(sc.config, random_victims=3), t_veto=5.0
    )
    yield m
    m.close()


def get(client, url):
    r = client.get(url)
    assert r.status_code == 200, r.text
    return strict_json(r.text)


def state_text(client):
    return json.dumps(get(client, "/api/state"), sort_keys=True)


def test_arena_and_state_contents(live):
    with TestClient(create_app(live)) as c:
        assert c.get("/").status_code == 200
        arena = get(c, "/api/arena")
        assert (arena["rows"], arena["cols"], arena["cell_size"]) == (40, 60, 0.5)
        assert len(arena["grid"]) == 40 and {r["name"] for r in arena["rooms"]} >= {"start", "stepfields"}
        assert set(arena["starts"]) == {"A", "B", "C"}
        assert arena["grid"][0][5] == 6  # the lowest-y row is a wall in the arena's border
        live.advance(8.0)
        st = get(c, "/api/state")
        assert st["mission"]["time"] == 8.0 and st["mission"]["status"] == "running"
        assert [r["id"] for r in st["robots"]] == ["wheeled", "tracked", "uav"]
        robot = st["robots"][0]
        assert set(robot) >= {
            "position",
            "phase",
            "route",
            "current_task",
            "health",
            "last_sign_of_life",
            "path",
        }
        assert len(st["tasks"]) >= 20 and st["mission"]["replans"][0]["trigger"] == "start"
        assert any(t["state"] == "done" for t in st["tasks"])
        assert st["plan"]["routes"].keys() == {"wheeled", "tracked", "uav"}
        ev = get(c, "/api/events?robot=wheeled&limit=2")
        assert len(ev["events"]) == 2 and all(e["robot"] == "wheeled" for e in ev["events"])
        assert "task" in ev["tags"]
        assert c.get("/api/events?criticality=bad").status_code == 400
        assert c.get("/openapi.json").json()["paths"].keys() >= {
            "/api/state",
            "/api/commands",
            "/api/policies",
        }


def test_command_round_trip_with_outcomes(live):
    with TestClient(create_app(live)) as c:
        live.advance(3.0)
        r = c.post(
            "/api/commands",
            json=[
                {"kind": "assign", "task": "12", "robot": "uav"},
                {"kind": "assign", "task": "13", "robot": "uav"},
                {"kind": "prefer", "robots": ["uav"], "task_types": ["explore"], "factor": 2.0},
                {"kind": "prefer", "robots": ["uav"], "task_types": ["explore"], "factor": 0.5},
                {"kind": "forbid", "robots": ["uav"], "tasks": ["10"]},
            ],
        )
        assert r.status_code == 200 and [o["status"] for o in r.json()["outcomes"]] == ["pending"] * 5
        live.advance(3.5)
        got = {o["id"]: o for o in get(c, "/api/commands")["outcomes"]}
        assert [got[k]["status"] for k in range(1, 6)] == [
            "in_force",
            "refused",
            "replaced",
            "in_force",
            "lapsed",
        ]
        assert got[2]["reason"] and got[3]["reason"] == f"replaced by {got[4]['label']}"
        assert get(c, "/api/state")["commands"] == list(got.values())


def test_bad_command_is_400_naming_the_field_and_changes_nothing(live):
    with TestClient(create_app(live)) as c:
        live.advance(2.5)
        before = state_text(c)
        for body, detail in [
            ({"kind": "forbid", "robots": ["x"], "tasks": ["12"]}, "commands[0].robots: no robot 'x'"),
            ([{"kind": "resume", "robot": "uav"}, {"kind": "assign"}], "commands[1].task: is required"),
            ({"kind": "forbid", "tasks": ["12"], "factor": -1}, "commands[0].factor"),
        ]:
            r = c.post("/api/commands", json=body)
            assert r.status_code == 400 and r.json()["detail"].startswith(detail), r.text
        r = c.post("/api/commands", content=b"{not json", headers={"content-type": "application/json"})
        assert r.status_code == 400 and "body" in r.json()["detail"]
        r = c.post("/api/commands", content=b'{"kind": "forbid", "factor": NaN}')
        assert r.status_code == 400
        assert state_text(c) == before


def test_query_answered_before_and_after_its_deadline(live):
    with TestClient(create_app(live)) as c:
        live.advance(6.2)  # a victim is found at 6.14: an AV object-recognition query
        (q,) = get(c, "/api/queries")["open"]
        assert (
            q["mode"] == "AV"
            and q["suggestion"] == "victim"
            and q["deadline"] == pytest.approx(q["time"] + 5)
        )
        assert c.post(f"/api/queries/{q['id']}", json={"maybe": 1}).status_code == 400
        assert c.post(f"/api/queries/{q['id']}", json={"answer": "dragon"}).status_code == 400
        r = c.post(f"/api/queries/{q['id']}", json={"confirm": True})
        assert r.status_code == 200 and r.json()["decision"]["answer"] == "victim"
        assert c.post(f"/api/queries/{q['id']}", json={"veto": None}).status_code == 409
        assert c.post("/api/queries/999", json={"confirm": True}).status_code == 404
        t = 6.2
        while not get(c, "/api/queries")["open"] and t < 120:
            t += 0.5
            live.advance(t)
        (q2,) = get(c, "/api/queries")["open"]
        live.advance(q2["deadline"] + 0.01)  # nobody answered in time: the suggestion was taken
        r = c.post(f"/api/queries/{q2['id']}", json={"veto": None})
        assert r.status_code == 409
        decisions = get(c, "/api/queries")["decisions"]
        assert [d["by"] for d in decisions[:2]] == ["supervisor", "timeout"]


def _until(ws, pred, limit=500):
    seen = []
    for _ in range(limit):
        msg = ws.receive_json()
        seen.append(msg)
        if pred(msg):
            return seen
    raise AssertionError("message never came")


def test_stream_and_policy_change_filters_it(live):
    with TestClient(create_app(live)) as c, c.websocket_connect("/api/stream") as ws:
        hello = ws.receive_json()
        assert hello["kind"] == "hello" and hello["data"]["arena"]["rows"] == 40
        live.advance(2.5)
        msgs = _until(ws, lambda m: m["kind"] == "event" and m["data"]["type"] == "task.done")
        assert all(isinstance(m["sent_at"], float) for m in msgs)
        r = c.put("/api/policies", json={"policies": [{"tag": "task", "policy": "S-"}]})
        assert r.status_code == 200 and r.json()["policies"] == [{"tag": "task", "policy": "S-"}]
        _until(ws, lambda m: m["kind"] == "policies")
        live.advance(20.0)
        c.post("/api/events", json={"type": "marker.end", "time": 20.0, "robot": "uav"})
        live.advance(20.5)
        after = _until(ws, lambda m: m["kind"] == "event" and m["data"]["type"] == "marker.end")
        events = [m["data"] for m in after if m["kind"] == "event"]
        assert not any("task" in e["tags"] for e in events)
        assert any(m["kind"] == "state" for m in after)
        logged = get(c, "/api/events?since=3&tag=task&sent=false")["events"]
        assert logged  # suppressed, still in the log
        assert c.put("/api/policies", json={"default": "loud"}).status_code == 400
        assert get(c, "/api/policies")["policies"] == [{"tag": "task", "policy": "S-"}]


def test_token_required_off_localhost(live):
    with TestClient(create_app(live, token=TOKEN)) as c:
        body = {"kind": "resume", "robot": "uav"}
        assert c.get("/api/state").status_code == 200
        assert c.post("/api/commands", json=body).status_code == 403
        assert (
            c.post("/api/commands", json=body, headers={"Authorization": "Bearer wrong-token"}).status_code
            == 403
        )
        assert c.post("/api/mission/pause").status_code == 403
        assert c.put("/api/policies", json={}).status_code == 403
        assert (
            c.post("/api/commands", json=body, headers={"Authorization": f"Bearer {TOKEN}"}).status_code
            == 200
        )
        assert c.post(f"/api/mission/pause?token={TOKEN}").status_code == 200
        with pytest.raises(WebSocketDisconnect), c.websocket_connect("/api/stream") as ws:
            ws.receive_json()
        with c.websocket_connect(f"/api/stream?token={TOKEN}") as ws:
            assert ws.receive_json()["kind"] == "hello"


def test_websocket_checks_its_origin(live):
    with TestClient(create_app(live, allowed_origins=("http://localhost:9000",))) as c:
        with (
            pytest.raises(WebSocketDisconnect),
            c.websocket_connect("/api/stream", headers={"origin": "http://evil.example"}) as ws,
        ):
            ws.receive_json()
        for origin in ("http://testserver", "http://localhost:9000"):
            with c.websocket_connect("/api/stream", headers={"origin": origin}) as ws:
                assert ws.receive_json()["kind"] == "hello"


def test_body_size_limit(live):
    with TestClient(create_app(live, max_body=1000)) as c:
        before = state_text(c)
        big = [{"kind": "resume", "robot": "uav"}] * 100
        assert c.post("/api/commands", json=big).status_code == 413
        assert c.post("/api/commands", json=[{"kind": "resume", "robot": "uav"}]).status_code == 200
        live.close()  # nothing was queued by the refused request: one command only
        assert json.loads(before)["commands"] == [] and len(live.outcomes()) == 1


def test_pause_resume_speed_with_an_injected_clock(live):
    wall = [100.0]
    driver = Driver(live, speed=10.0, wall=lambda: wall[0], sleep=lambda s: None)
    with TestClient(create_app(live, driver=driver)) as c:
        driver.tick()  # the first step only starts the clock
        wall[0] += 0.2
        assert driver.tick() == pytest.approx(2.0)
        assert c.put("/api/mission/speed", json={"speed": 20}).json() == {"speed": 20.0}
        assert c.put("/api/mission/speed", json={"speed": -1}).status_code == 400
        wall[0] += 0.1
        assert driver.tick() == pytest.approx(4.0)
        assert c.post("/api/mission/pause").status_code == 200
        wall[0] += 5.0
        assert driver.tick() == pytest.approx(4.0)
        assert get(c, "/api/state")["mission"]["status"] == "paused"
        c.post("/api/mission/resume")
        driver.tick()
        wall[0] += 10.0  # a long gap (a busy machine) counts as max_step at most
        assert driver.tick() == pytest.approx(4.0 + 20 * 0.5)
        assert get(c, "/api/state")["mission"]["speed"] == 20.0


def test_replay_is_read_only(sc, tmp_path):
    path = tmp_path / "mission.sqlite"
    m = LiveMission(sc.world, allocator="greedy", name=sc.name, log_path=path)
    m.advance(30.0)
    m.close()
    rep = MissionReplay(path)
    try:
        with TestClient(create_app(rep)) as c:
            st = get(c, "/api/state?at=10")
            assert st["mission"]["read_only"] and st["mission"]["time"] <= 10.0
            assert st["mission"]["replay"]["end"] == pytest.approx(30.0)
            assert get(c, "/api/state")["mission"]["time"] == pytest.approx(30.0)
            assert get(c, "/api/events?until=10")["events"]
            assert get(c, "/api/arena")["rows"] == 40
            for method, url in [
                ("post", "/api/commands"),
                ("post", "/api/queries/1"),
                ("put", "/api/policies"),
                ("post", "/api/mission/pause"),
                ("put", "/api/mission/speed"),
                ("post", "/api/events"),
            ]:
                assert getattr(c, method)(url, json={}).status_code == 405, url
    finally:
        rep.close()


def test_export_mcap(live):
    pytest.importorskip("mcap")
    with TestClient(create_app(live)) as c:
        live.advance(10.0)
        r = c.get("/api/export.mcap")
        assert r.status_code == 200 and r.content.startswith(b"\x89MCAP")


class _SlowMission:
    """A mission whose every step takes 1 s of wall time (a solve)."""

    def __init__(self, wall: list[float]) -> None:
        self.wall = wall
        self.time = 0.0
        self.speed = 1.0
        self.paused = False
        self.finished = None
        self.stopped = False

    def advance(self, until: float) -> float:
        self.wall[0] += 1.0
        self.time = until
        return until


def test_planning_time_is_not_mission_time():
    wall = [0.0]
    m = _SlowMission(wall)
    driver = Driver(m, speed=2.0, wall=lambda: wall[0], sleep=lambda s: None, max_step=5.0)
    driver.tick()
    wall[0] += 0.25  # the sleep between two steps
    assert driver.tick() == pytest.approx(0.5)  # not 2 x (0.25 + the 1 s the step took)
