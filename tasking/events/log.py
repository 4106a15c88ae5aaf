"""The persistent, append-only event log (SQLite in WAL mode).

Every event is stored with its time, type, robot, criticality, whether it
was sent to the supervisor, its tags (in a side table, for tag queries)
and its full JSON. Triggers refuse updates and deletes. Appends are
transactions: one per :meth:`EventLog.append`, or one per
:meth:`EventLog.batch` / :meth:`EventLog.extend`. With WAL and
``synchronous=FULL`` (the default) a committed event survives a crash of
the writing process and a power loss; ``NORMAL`` is faster and still
survives a process crash.

Queries by time window, robot, tag, criticality, type and sent flag give
the timeline the supervisor console shows (thesis 6.2): "the events of the
last 60 s tagged ``victim``".
"""

from __future__ import annotations

import sqlite3
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

from tasking.events.errors import EventError
from tasking.events.event import Criticality, Event, event_from_json, event_to_json

__all__ = ["EventLog", "LogEntry"]

SCHEMA_VERSION = "1"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS events (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    time REAL NOT NULL,
    type TEXT NOT NULL,
    robot TEXT NOT NULL,
    criticality INTEGER NOT NULL,
    sent INTEGER,
    body TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS event_tags (
    tag TEXT NOT NULL,
    event_id INTEGER NOT NULL REFERENCES events(id),
    PRIMARY KEY (tag, event_id)
) WITHOUT ROWID;
CREATE INDEX IF NOT EXISTS events_by_time ON events(time, id);
CREATE INDEX IF NOT EXISTS events_by_robot ON events(robot, time);
CREATE INDEX IF NOT EXISTS events_by_criticality ON events(criticality, time);
CREATE TRIGGER IF NOT EXISTS events_no_update BEFORE UPDATE ON events
    BEGIN SELECT RAISE(ABORT, 'the event log is append-only'); END;
CREATE TRIGGER IF NOT EXISTS events_no_delete BEFORE DELETE ON events
    BEGIN SELECT RAISE(ABORT, 'the event log is append-only'); END;
CREATE TRIGGER IF NOT EXISTS event_tags_no_update BEFORE UPDATE ON event_tags
    BEGIN SELECT RAISE(ABORT, 'the event log is append-only'); END;
CREATE TRIGGER IF NOT EXISTS event_tags_no_delete BEFORE DELETE ON event_tags
    BEGIN SELECT RAISE(ABORT, 'the event log is append-only'); END;
"""

_SYNC = ("OFF", "NORMAL", "FULL", "EXTRA")


@dataclass(frozen=True)
class LogEntry:
    """One stored event.

    Attributes
    ----------
    id : int
        Row id, increasing in append order.
    event : Event
    sent : bool or None
        Whether it was sent to the supervisor (``None``: not recorded).
    """

    id: int
    event: Event
    sent: bool | None


class EventLog:
    """Append-only event log in an SQLite file.

    Parameters
    ----------
    path : str or Path
        The database file (created if missing, unless ``readonly``).
    readonly : bool
        Open for queries only (e.g. a console next to the writing process).
    synchronous : str
        SQLite ``synchronous`` setting for writers: ``FULL`` (default) or ``NORMAL``.
    timeout : float
        Seconds to wait for a lock held by another connection.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        readonly: bool = False,
        synchronous: str = "FULL",
        timeout: float = 10.0,
    ) -> None:
        self.path = Path(path)
        if synchronous.upper() not in _SYNC:
            raise EventError("synchronous", f"must be one of {', '.join(_SYNC)}, got {synchronous!r}")
        self.readonly = readonly
        try:
            if readonly:
                if not self.path.exists():
                    raise EventError(str(self.path), "no event log at this path")
                uri = f"file:{self.path.resolve()}?mode=ro"
                self._db = sqlite3.connect(uri, uri=True, timeout=timeout, isolation_level=None)
            else:
                self._db = sqlite3.connect(self.path, timeout=timeout, isolation_level=None)
                mode = self._db.execute("PRAGMA journal_mode=WAL").fetchone()[0]
                if str(mode).lower() != "wal":
                    raise EventError(str(self.path), f"cannot switch to WAL mode (got {mode})")
                self._db.execute(f"PRAGMA synchronous={synchronous.upper()}")
                self._db.executescript(_SCHEMA)
                self._db.execute(
                    "INSERT OR IGNORE INTO meta(key, value) VALUES ('schema', ?)", (SCHEMA_VERSION,)
                )
            self._check_schema()
        except sqlite3.DatabaseError as exc:
            raise EventError(str(self.path), f"is not a usable event log ({exc})") from None
        self._in_batch = False

    def _check_schema(self) -> None:
        try:
            row = self._db.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone()
        except sqlite3.DatabaseError:
            row = None
        if row is None or row[0] != SCHEMA_VERSION:
            raise EventError(str(self.path), "is not an event log of this version")

    # -- context management ------------------------------------------------------
    def close(self) -> None:
        """Close the connection."""
        self._db.close()

    def __enter__(self) -> EventLog:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- writing -------------------------------------------------------------------
    def _insert(self, event: Event, sent: bool | None) -> int:
        cur = self._db.execute(
            "INSERT INTO events(time, type, robot, criticality, sent, body) VALUES (?, ?, ?, ?, ?, ?)",
            (
                event.time,
                event.type,
                event.robot,
                int(event.criticality),
                None if sent is None else int(sent),
                event_to_json(event),
            ),
        )
        rowid = cur.lastrowid
        assert rowid is not None
        if event.tags:
            self._db.executemany(
                "INSERT INTO event_tags(tag, event_id) VALUES (?, ?)", [(t, rowid) for t in event.tags]
            )
        return rowid

    def _writable(self) -> None:
        if self.readonly:
            raise EventError(str(self.path), "is opened read-only")

    def append(self, event: Event, *, sent: bool | None = None) -> int:
        """Store ``event``; committed at once unless inside :meth:`batch`. Returns its id."""
        self._writable()
        if self._in_batch:
            return self._insert(event, sent)
        self._db.execute("BEGIN IMMEDIATE")
        try:
            rowid = self._insert(event, sent)
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")
        return rowid

    @contextmanager
    def batch(self) -> Iterator[EventLog]:
        """Group the appends of the block into one transaction (rolled back on error)."""
        self._writable()
        if self._in_batch:
            yield self
            return
        self._db.execute("BEGIN IMMEDIATE")
        self._in_batch = True
        try:
            yield self
        except BaseException:
            self._in_batch = False
            self._db.execute("ROLLBACK")
            raise
        self._in_batch = False
        self._db.execute("COMMIT")

    def extend(self, events: Iterable[Event], *, sent: bool | None = None) -> list[int]:
        """Store ``events`` in one transaction; returns their ids."""
        with self.batch():
            return [self._insert(ev, sent) for ev in events]

    # -- reading ---------------------------------------------------------------------
    def count(self) -> int:
        """Number of stored events."""
        return int(self._db.execute("SELECT COUNT(*) FROM events").fetchone()[0])

    def query(
        self,
        *,
        start: float | None = None,
        end: float | None = None,
        robot: str | Iterable[str] | None = None,
        tags: str | Iterable[str] | None = None,
        criticality: Criticality | Iterable[Criticality] | None = None,
        min_criticality: Criticality | None = None,
        types: str | Iterable[str] | None = None,
        sent: bool | None = None,
        limit: int | None = None,
    ) -> list[LogEntry]:
        """Stored events matching every given filter, in time order (then append order).

        Parameters
        ----------
        start, end : float, optional
            Closed time window ``[start, end]``.
        robot : str or iterable of str, optional
            Detected by one of these robots.
        tags : str or iterable of str, optional
            Carrying at least one of these tags.
        criticality : Criticality or iterable, optional
            Exactly one of these levels.
        min_criticality : Criticality, optional
            At least this level (``WARNING``: warnings and errors).
        types : str or iterable of str, optional
            Of one of these types.
        sent : bool, optional
            Only sent (``True``) or only suppressed (``False``) events.
        limit : int, optional
            At most this many, the earliest.
        """
        where: list[str] = []
        args: list[object] = []
        if start is not None:
            where.append("e.time >= ?")
            args.append(float(start))
        if end is not None:
            where.append("e.time <= ?")
            args.append(float(end))

        def _in(column: str, values: list[object]) -> None:
            where.append(f"{column} IN ({', '.join('?' * len(values))})")
            args.extend(values)

        if robot is not None:
            _in("e.robot", [robot] if isinstance(robot, str) else list(robot))
        if types is not None:
            _in("e.type", [types] if isinstance(types, str) else list(types))
        if criticality is not None:
            levels = [criticality] if isinstance(criticality, Criticality) else list(criticality)
            _in("e.criticality", [int(c) for c in levels])
        if min_criticality is not None:
            where.append("e.criticality >= ?")
            args.append(int(min_criticality))
        if sent is not None:
            where.append("e.sent = ?")
            args.append(int(sent))
        if tags is not None:
            tag_list: list[object] = [tags] if isinstance(tags, str) else list(tags)
            where.append(
                f"e.id IN (SELECT event_id FROM event_tags WHERE tag IN ({', '.join('?' * len(tag_list))}))"
            )
            args.extend(tag_list)
        sql = "SELECT e.id, e.sent, e.body FROM events e"
        if where:
            sql += " WHERE " + " AND ".join(where)
        sql += " ORDER BY e.time, e.id"
        if limit is not None:
            sql += " LIMIT ?"
            args.append(int(limit))
        rows = self._db.execute(sql, args).fetchall()
        return [
            LogEntry(int(i), event_from_json(body, f"log row {i}"), None if s is None else bool(s))
            for i, s, body in rows
        ]

    def timeline(self, now: float, window: float, **filters: object) -> list[LogEntry]:
        """The events of the last ``window`` time units before ``now`` (inclusive), filtered."""
        return self.query(start=now - window, end=now, **filters)  # type: ignore[arg-type]

    def integrity_ok(self) -> bool:
        """``PRAGMA integrity_check`` reports no problem."""
        return bool(self._db.execute("PRAGMA integrity_check").fetchone()[0] == "ok")
