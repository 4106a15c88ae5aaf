"""The SQLite file of a live mission: its event log plus replay snapshots.

A :class:`MissionLog` wraps a :class:`tasking.events.EventLog` (every event
with its tags and ``sent`` flag) and adds two tables of its own in the same
file: ``console_meta`` (the arena and the mission's name, JSON) and
``console_snapshots`` (the state JSON at regular mission times,
zlib-compressed), so a finished mission can be opened read-only and shown
at any time (``tasking console --replay``).

SQLite connections belong to the thread that opened them, while a live
mission is written by its driver thread and read by the server's request
threads; so every database call runs on one private worker thread of the
log (a single-thread executor), which also serialises them.
"""

from __future__ import annotations

import json
import shutil
import sqlite3
import tempfile
import zlib
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, TypeVar

from tasking.events.errors import EventError
from tasking.events.event import Criticality, Event
from tasking.events.log import EventLog, LogEntry

__all__ = ["MissionLog"]

T = TypeVar("T")

_SCHEMA = """
CREATE TABLE IF NOT EXISTS console_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS console_snapshots (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    time REAL NOT NULL,
    version INTEGER NOT NULL,
    body BLOB NOT NULL
);
CREATE INDEX IF NOT EXISTS console_snapshots_by_time ON console_snapshots(time, id);
"""


class MissionLog:
    """Event log and replay snapshots of one mission in one SQLite file.

    Parameters
    ----------
    path : str or Path, optional
        The database file; a temporary file (removed by :meth:`close`) if omitted.
    readonly : bool
        Open an existing log for reading only (replay).

    Raises
    ------
    EventError
        The file is missing (read-only) or not a mission log.
    """

    def __init__(self, path: str | Path | None = None, *, readonly: bool = False) -> None:
        self._tmp: Path | None = None
        if path is None:
            if readonly:
                raise EventError("path", "a read-only log needs a file")
            self._tmp = Path(tempfile.mkdtemp(prefix="tasking-mission-"))
            path = self._tmp / "mission.sqlite"
        self.path = Path(path)
        self.readonly = readonly
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="mission-log")
        self._closed = False
        try:
            self._events, self._db = self._call(self._open)
        except BaseException:
            self._pool.shutdown(wait=True)
            self._cleanup()
            raise

    # ------------------------------------------------------------------ plumbing

    def _open(self) -> tuple[EventLog, sqlite3.Connection]:
        events = EventLog(self.path, readonly=self.readonly, synchronous="NORMAL")
        try:
            if self.readonly:
                db = sqlite3.connect(f"file:{self.path.resolve()}?mode=ro", uri=True, isolation_level=None)
                try:
                    db.execute("SELECT COUNT(*) FROM console_snapshots").fetchone()
                except sqlite3.DatabaseError:
                    db.close()
                    raise EventError(str(self.path), "is an event log without console snapshots") from None
            else:
                db = sqlite3.connect(self.path, isolation_level=None, timeout=10.0)
                db.execute("PRAGMA synchronous=NORMAL")
                db.executescript(_SCHEMA)
        except BaseException:
            events.close()
            raise
        return events, db

    def _call(self, fn: Callable[[], T]) -> T:
        if self._closed:
            raise EventError(str(self.path), "the mission log is closed")
        return self._pool.submit(fn).result()

    def _writable(self) -> None:
        if self.readonly:
            raise EventError(str(self.path), "is opened read-only")

    def _cleanup(self) -> None:
        if self._tmp is not None:
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def close(self) -> None:
        """Close the file (idempotent); a temporary log is removed."""
        if self._closed:
            return

        def shut() -> None:
            self._events.close()
            self._db.close()

        self._call(shut)
        self._closed = True
        self._pool.shutdown(wait=True)
        self._cleanup()

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` was called."""
        return self._closed

    # ------------------------------------------------------------------ events

    def append(self, events: Sequence[tuple[Event, bool]]) -> list[int]:
        """Store ``(event, sent)`` pairs in one transaction; their ids."""
        self._writable()
        if not events:
            return []

        def run() -> list[int]:
            with self._events.batch():
                return [self._events.append(ev, sent=sent) for ev, sent in events]

        return self._call(run)

    def query(
        self,
        *,
        start: float | None = None,
        end: float | None = None,
        robot: str | None = None,
        tags: str | None = None,
        criticality: Criticality | None = None,
        sent: bool | None = None,
        limit: int | None = None,
    ) -> list[LogEntry]:
        """Stored events matching every given filter (see :meth:`EventLog.query`)."""
        return self._call(
            lambda: self._events.query(
                start=start, end=end, robot=robot, tags=tags, criticality=criticality, sent=sent, limit=limit
            )
        )

    def entry(self, event_id: int) -> LogEntry | None:
        """The stored event with this id, or ``None``."""

        def run() -> LogEntry | None:
            row = self._db.execute("SELECT time FROM events WHERE id = ?", (int(event_id),)).fetchone()
            if row is None:
                return None
            hits = self._events.query(start=row[0], end=row[0])
            return next((e for e in hits if e.id == event_id), None)

        return self._call(run)

    def tags(self) -> list[str]:
        """Every tag of a stored event, sorted."""
        return self._call(
            lambda: [str(r[0]) for r in self._db.execute("SELECT DISTINCT tag FROM event_tags ORDER BY tag")]
        )

    def count(self) -> int:
        """Number of stored events."""
        return self._call(self._events.count)

    # ------------------------------------------------------------------ meta and snapshots

    def put_meta(self, key: str, value: Any) -> None:
        """Store a JSON value under ``key`` (replacing an earlier one)."""
        self._writable()
        text = json.dumps(value, allow_nan=False)
        self._call(
            lambda: self._db.execute(
                "INSERT OR REPLACE INTO console_meta(key, value) VALUES (?, ?)", (key, text)
            ).close()
        )

    def get_meta(self, key: str) -> Any:
        """The JSON value stored under ``key``, or ``None``."""
        row = self._call(
            lambda: self._db.execute("SELECT value FROM console_meta WHERE key = ?", (key,)).fetchone()
        )
        return None if row is None else json.loads(row[0])

    def add_snapshot(self, time: float, version: int, state: Any) -> None:
        """Record the state JSON at mission ``time``."""
        self._writable()
        body = zlib.compress(json.dumps(state, allow_nan=False, separators=(",", ":")).encode("utf-8"))
        self._call(
            lambda: self._db.execute(
                "INSERT INTO console_snapshots(time, version, body) VALUES (?, ?, ?)",
                (float(time), int(version), body),
            ).close()
        )

    def snapshot_at(self, at: float | None = None) -> Any:
        """The last snapshot recorded at or before ``at``.

        The latest if ``at`` is ``None``; the first if none is that early.
        """

        def run() -> Any:
            if at is None:
                row = self._db.execute(
                    "SELECT body FROM console_snapshots ORDER BY time DESC, id DESC LIMIT 1"
                )
            else:
                row = self._db.execute(
                    "SELECT body FROM console_snapshots WHERE time <= ? ORDER BY time DESC, id DESC LIMIT 1",
                    (float(at),),
                )
            got = row.fetchone()
            if got is None:
                got = self._db.execute(
                    "SELECT body FROM console_snapshots ORDER BY time, id LIMIT 1"
                ).fetchone()
            return None if got is None else json.loads(zlib.decompress(got[0]).decode("utf-8"))

        return self._call(run)

    def snapshot_times(self) -> list[float]:
        """Mission times of the recorded snapshots, in order."""
        return self._call(
            lambda: [
                float(r[0]) for r in self._db.execute("SELECT time FROM console_snapshots ORDER BY time, id")
            ]
        )
