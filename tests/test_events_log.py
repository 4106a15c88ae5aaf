import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from tasking.events import (
    Criticality,
    Event,
    EventError,
    EventLog,
    FollowedBy,
    Pipeline,
    PolicyManager,
)

ROOT = Path(__file__).resolve().parents[1]


def sample():
    return [
        Event("victim.found", 1.0, "ugv1", tags=("victim",), params={"id": 1}),
        Event("robot.stuck", 2.0, "ugv2", criticality=Criticality.WARNING, tags=("navigation",)),
        Event("signOfLife", 3.0, "ugv1"),
        Event("sensor.failure", 4.0, "uav1", criticality=Criticality.ERROR, tags=("robot.status",)),
        Event("victim.seeEvidence", 5.0, "uav1", tags=("victim", "perception")),
    ]


@pytest.fixture
def log(tmp_path):
    with EventLog(tmp_path / "events.db") as lg:
        for i, ev in enumerate(sample()):
            lg.append(ev, sent=i % 2 == 0)
        yield lg


def types(entries):
    return [e.event.type for e in entries]


def test_uses_wal_and_stores_events_whole(log):
    assert log._db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    entries = log.query()
    assert [e.event for e in entries] == sample()
    assert [e.id for e in entries] == [1, 2, 3, 4, 5]
    assert [e.sent for e in entries] == [True, False, True, False, True]
    assert log.count() == 5 and log.integrity_ok()


def test_queries_by_time_robot_tag_criticality_type_and_sent(log):
    assert types(log.query(start=2.0, end=4.0)) == ["robot.stuck", "signOfLife", "sensor.failure"]
    assert types(log.query(robot="uav1")) == ["sensor.failure", "victim.seeEvidence"]
    assert types(log.query(robot=["ugv1", "ugv2"], end=2.5)) == ["victim.found", "robot.stuck"]
    assert types(log.query(tags="victim")) == ["victim.found", "victim.seeEvidence"]
    assert types(log.query(tags=["navigation", "robot.status"])) == ["robot.stuck", "sensor.failure"]
    assert types(log.query(criticality=Criticality.ERROR)) == ["sensor.failure"]
    assert types(log.query(min_criticality=Criticality.WARNING)) == ["robot.stuck", "sensor.failure"]
    assert types(log.query(types="signOfLife")) == ["signOfLife"]
    assert types(log.query(sent=False)) == ["robot.stuck", "sensor.failure"]
    assert types(log.query(tags="victim", robot="uav1", start=4.5)) == ["victim.seeEvidence"]
    assert types(log.query(limit=2)) == ["victim.found", "robot.stuck"]
    # the console's timeline: the last 2 time units before t=5
    assert types(log.timeline(5.0, 2.0)) == ["signOfLife", "sensor.failure", "victim.seeEvidence"]
    assert types(log.timeline(5.0, 2.0, tags="victim")) == ["victim.seeEvidence"]


def test_the_log_is_append_only(log):
    with pytest.raises(sqlite3.DatabaseError, match="append-only"):
        log._db.execute("UPDATE events SET robot = 'x'")
    with pytest.raises(sqlite3.DatabaseError, match="append-only"):
        log._db.execute("DELETE FROM events")
    with pytest.raises(sqlite3.DatabaseError, match="append-only"):
        log._db.execute("DELETE FROM event_tags")
    assert log.count() == 5


def test_batch_is_one_transaction_rolled_back_on_error(tmp_path):
    with EventLog(tmp_path / "b.db") as lg:
        ids = lg.extend(sample()[:2])
        assert ids == [1, 2]
        with pytest.raises(RuntimeError), lg.batch():
            lg.append(sample()[2])
            raise RuntimeError("boom")
        assert lg.count() == 2


def test_persistence_and_read_only_access(tmp_path):
    path = tmp_path / "p.db"
    with EventLog(path) as lg:
        lg.extend(sample())
    with EventLog(path, readonly=True) as ro:
        assert ro.count() == 5
        with pytest.raises(EventError, match="read-only"):
            ro.append(sample()[0])
    with EventLog(path) as again:
        again.append(Event("x.y", 9.0, "r"))
        assert again.count() == 6
    with pytest.raises(EventError, match="no event log"):
        EventLog(tmp_path / "none.db", readonly=True)


def test_foreign_files_are_refused(tmp_path):
    junk = tmp_path / "junk.db"
    junk.write_bytes(b"not a database at all" * 100)
    with pytest.raises(EventError, match="not a usable event log"):
        EventLog(junk)
    other = tmp_path / "other.db"
    con = sqlite3.connect(other)
    con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    con.execute("INSERT INTO meta VALUES ('schema', '999')")
    con.commit()
    con.close()
    with pytest.raises(EventError, match="not an event log of this version"):
        EventLog(other)


def test_pipeline_logs_every_event_with_its_sent_flag(tmp_path):
    mgr = PolicyManager(default="silent")
    mgr.define("criticality.warning", "S+")
    op = FollowedBy(output="robot.stuck", first="w", second="!m", within=1.0, criticality="warning")  # type: ignore[arg-type]
    with EventLog(tmp_path / "pipe.db") as lg:
        pipe = Pipeline([op], mgr, log=lg)
        with lg.batch():
            pipe.run([Event("w", 0.0, "r1"), Event("m", 3.0, "r1")])
            pipe.finish()
        rows = lg.query()
    assert [(e.event.type, e.event.time, e.sent) for e in rows] == [
        ("w", 0.0, False),
        ("robot.stuck", 1.0, True),
        ("m", 3.0, False),
    ]
    assert rows[1].event.tags == ("robot",)


WRITER = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, sys.argv[2])
    from tasking.events import Event, EventLog

    log = EventLog(sys.argv[1])
    i = 0
    while True:
        i += 1
        rid = log.append(Event("test.tick", float(i), "writer", tags=("t",), params={"i": i}))
        print(rid, flush=True)
    """
)


def test_a_killed_writer_loses_nothing_committed(tmp_path):
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    path = tmp_path / "kill.db"
    wanted = 200
    proc = subprocess.Popen(
        [sys.executable, str(script), str(path), str(ROOT)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    observed = 0
    try:
        for _ in range(6000):  # bounded polling of the database, ~60 s at most
            if path.exists():
                try:
                    with EventLog(path, readonly=True) as ro:
                        observed = ro.count()
                except (EventError, sqlite3.DatabaseError):
                    observed = 0  # schema not created yet
                if observed >= wanted:
                    break
            try:
                proc.wait(timeout=0.01)
            except subprocess.TimeoutExpired:
                continue
            pytest.fail(f"writer exited early: {proc.stderr.read() if proc.stderr else ''}")
        assert observed >= wanted, "the writer did not commit enough rows in time"
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert proc.stdout is not None
    reported = [int(x) for x in proc.stdout.read().split()]
    assert len(reported) >= wanted
    with EventLog(path) as lg:  # the log still opens (and recovers its WAL)
        assert lg.integrity_ok()
        rows = lg.query()
        ids = [e.id for e in rows]
        assert ids == list(range(1, len(ids) + 1))
        assert set(reported) <= set(ids)  # every commit the writer reported is there
        assert len(ids) >= observed
        for e in rows:
            assert e.event == Event("test.tick", float(e.id), "writer", tags=("t",), params={"i": e.id})
        assert len(lg.query(tags="t")) == len(rows)
        lg.append(Event("test.after", 1e6, "parent"))
        assert lg.count() == len(rows) + 1
