"""The robot's outbox: events committed on the robot, kept in SQLite until the supervisor acknowledges them.

An event is *committed* when it is appended here (before it is published;
the events of one agent step are committed in one transaction);
it stays until an acknowledgement covers its sequence number.  The outbox
also keeps the robot's incarnation and its next sequence number, so a robot
restarted on the same file resends what was not acknowledged and goes on
numbering where it stopped (the supervisor then drops what it already has).
"""

from __future__ import annotations

import contextlib
import sqlite3
import threading
import uuid
from pathlib import Path

from tasking.net.protocol import NetError

__all__ = ["Outbox"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS outbox (seq INTEGER PRIMARY KEY, payload TEXT NOT NULL);
"""


class Outbox:
    """SQLite outbox of one robot (``path`` None: in memory, lost with the process).

    Raises
    ------
    NetError
        ``outbox`` if the file cannot be opened, or belongs to another robot or mission.
    """

    def __init__(self, path: str | Path | None, *, robot: str, mission: str) -> None:
        self.path = None if path is None else Path(path)
        try:
            self._db = sqlite3.connect(":memory:" if path is None else str(path), check_same_thread=False)
            if path is not None:
                # WAL, synced at checkpoints: a killed process loses nothing committed; a power cut
                # may lose the last transactions
                self._db.execute("PRAGMA journal_mode=WAL")
                self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.executescript(_SCHEMA)
        except sqlite3.Error as exc:
            raise NetError("outbox", f"cannot open {path}: {exc}") from None
        self._lock = threading.Lock()
        owner = f"{mission}/{robot}"
        stored = self._get("owner")
        if stored is None:
            self._set("owner", owner)
            self._set("incarnation", uuid.uuid4().hex[:12])
            self._set("next_seq", "1")
            self._db.commit()
        elif stored != owner:
            raise NetError("outbox", f"{path} belongs to {stored}, not {owner}")
        inc = self._get("incarnation")
        assert inc is not None
        self.incarnation = inc

    def _get(self, key: str) -> str | None:
        row = self._db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else str(row[0])

    def _set(self, key: str, value: str) -> None:
        self._db.execute("INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", (key, value))

    def commit(self, payload: str) -> int:
        """Store one event's JSON; its sequence number (1, 2, ... without gaps)."""
        return self.commit_many([payload])[0]

    def commit_many(self, payloads: list[str]) -> list[int]:
        """Store events' JSON in one transaction; their sequence numbers."""
        with self._lock:
            first = int(self._get("next_seq") or "1")
            seqs = list(range(first, first + len(payloads)))
            self._db.executemany(
                "INSERT INTO outbox (seq, payload) VALUES (?, ?)", zip(seqs, payloads, strict=True)
            )
            self._set("next_seq", str(first + len(payloads)))
            self._db.commit()
            return seqs

    def acknowledge(self, upto: int) -> int:
        """Drop every event with a sequence number <= ``upto``; how many were dropped."""
        with self._lock:
            cur = self._db.execute("DELETE FROM outbox WHERE seq <= ?", (int(upto),))
            self._db.commit()
            return cur.rowcount

    def pending(self, limit: int | None = None) -> list[tuple[int, str]]:
        """Unacknowledged ``(seq, payload)`` in order (the first ``limit``)."""
        with self._lock:
            q = "SELECT seq, payload FROM outbox ORDER BY seq"
            rows = self._db.execute(q + (" LIMIT ?" if limit else ""), (limit,) if limit else ()).fetchall()
        return [(int(s), str(p)) for s, p in rows]

    def __len__(self) -> int:
        with self._lock:
            return int(self._db.execute("SELECT COUNT(*) FROM outbox").fetchone()[0])

    @property
    def next_seq(self) -> int:
        """The number the next committed event gets."""
        with self._lock:
            return int(self._get("next_seq") or "1")

    def close(self) -> None:
        """Close the file (idempotent)."""
        with self._lock, contextlib.suppress(sqlite3.Error):
            self._db.close()
