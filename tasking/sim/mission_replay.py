"""A finished live mission, opened read-only from its log (``tasking console --replay``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

from tasking.events.errors import EventError
from tasking.events.event import Criticality
from tasking.sim.live_json import event_json
from tasking.sim.mission_log import MissionLog

__all__ = ["MissionReplay", "events_from_log"]


def events_from_log(
    log: MissionLog,
    *,
    since: float | None = None,
    until: float | None = None,
    tag: str | None = None,
    robot: str | None = None,
    criticality: str | None = None,
    sent: bool | None = None,
    limit: int | None = None,
) -> dict[str, Any]:
    """``{"events": [...], "tags": [...]}`` from a mission log, filtered.

    Raises
    ------
    EventError
        ``criticality`` or ``limit`` if invalid.
    """
    crit = None if criticality is None else Criticality.parse(criticality, "criticality")
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, int) or limit < 0):
        raise EventError("limit", f"must be an integer >= 0, got {limit!r}")
    entries = log.query(
        start=since, end=until, robot=robot, tags=tag, criticality=crit, sent=sent, limit=limit
    )
    return {"events": [event_json(e.id, e.event, e.sent) for e in entries], "tags": log.tags()}


class MissionReplay:
    """A finished mission opened read-only from its log (``tasking console --replay``).

    Parameters
    ----------
    path : str or Path
        The SQLite file a :class:`LiveMission` wrote (``log_path``).

    Raises
    ------
    EventError
        The file is missing or not a mission log.
    """

    read_only = True

    def __init__(self, path: str | Path) -> None:
        self.log = MissionLog(path, readonly=True)
        try:
            arena = self.log.get_meta("arena")
            if arena is None or self.log.snapshot_at(None) is None:
                raise EventError(str(path), "holds no recorded mission (no arena or snapshot)")
        except BaseException:
            self.log.close()
            raise
        self._arena: dict[str, Any] = arena
        mission = self.log.get_meta("mission") or {}
        self.name = str(mission.get("name", arena.get("name", "mission")))

    def arena_json(self) -> dict[str, Any]:
        """The recorded arena."""
        return self._arena

    def times(self) -> list[float]:
        """Mission times of the recorded snapshots."""
        return self.log.snapshot_times()

    def snapshot(self, at: float | None = None) -> dict[str, Any]:
        """The snapshot recorded at or before ``at`` (the last one if ``None``), marked read-only."""
        snap = self.log.snapshot_at(at)
        assert snap is not None
        snap["mission"]["read_only"] = True
        times = self.times()
        snap["mission"]["replay"] = {"start": times[0], "end": times[-1], "snapshots": len(times)}
        return cast(dict[str, Any], snap)

    def events_json(
        self,
        *,
        since: float | None = None,
        until: float | None = None,
        tag: str | None = None,
        robot: str | None = None,
        criticality: str | None = None,
        sent: bool | None = None,
        limit: int | None = None,
    ) -> dict[str, Any]:
        """Events from the log, filtered."""
        return events_from_log(
            self.log,
            since=since,
            until=until,
            tag=tag,
            robot=robot,
            criticality=criticality,
            sent=sent,
            limit=limit,
        )

    def queries_json(self) -> dict[str, Any]:
        """The query log recorded at the end (no open query in a replay)."""
        got = self.log.get_meta("queries") or {"decisions": [], "veto_rates": {}, "promotions": {}}
        return {**got, "open": []}

    def policies_json(self) -> dict[str, Any]:
        """The policies in force at the end."""
        got = self.log.get_meta("policies")
        return cast(dict[str, Any], got) if got is not None else {"version": 0, "policies": [], "table": []}

    def close(self) -> None:
        """Close the file."""
        self.log.close()
