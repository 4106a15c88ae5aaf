"""The supervisor console: a local web page on a live mission (thesis chapters 3 and 6).

``tasking console SCENARIO.json`` runs a :class:`~tasking.sim.live.LiveMission`
paced at ``--speed`` x wall time (:class:`~tasking.console.driver.Driver`)
and serves the page and its API (:func:`~tasking.console.app.create_app`,
FastAPI, optional extra ``tasking[console]``); ``tasking console --replay
LOG.sqlite`` opens a finished mission read-only.

API (all JSON; strict: no NaN/Infinity, ``null`` instead)
---------------------------------------------------------
``GET /api/arena``
    Grid (rows from the lowest y up), terrain names, levels, rooms, starts.
``GET /api/state[?at=T]``
    Mission (time, speed, status, method, replans), robots (position, phase,
    route, current task and since when, health as known from events, last
    sign of life, driven path ``[t, x, y]``), tasks (state ``open | planned |
    active | done | late | deleted``, estimated completion, at risk), the
    plan, commands with their outcome, victims, open queries.  ``at`` only
    in a replay (the snapshot at or before ``at``).
``GET /api/events?since=&until=&tag=&robot=&criticality=&sent=&limit=``
    From the event log, with every tag seen.  ``GET /api/events/{id}/image``.
``POST /api/events``
    Events from outside the simulator (one or a list, the event JSON).
``WS /api/stream``
    ``hello`` (state + arena), ``state`` (coalesced, <= 10/s), ``event``
    (each event that passed the policies, as soon as it is logged),
    ``query``, ``query_closed``, ``command``, ``policies``.
``GET /api/commands``, ``POST /api/commands``
    One command or a list in the command-file JSON; 400 names the field
    (``commands[0].robots: no robot 'x'``) and nothing changes.
``GET /api/queries``, ``POST /api/queries/{id}``
    ``{"answer": v}`` | ``{"veto": v or null}`` | ``{"confirm": true}``;
    404 unknown, 409 closed, 400 bad body.
``GET/PUT /api/policies``
    ``{"default"?, "mode"?, "policies"?}`` as in POLICIES files.
``POST /api/mission/pause``, ``POST /api/mission/resume``, ``PUT /api/mission/speed``
``GET /api/export.mcap``
    Only when :mod:`tasking.sim.mcap` is installed.

Security: the server binds 127.0.0.1 by default; any other host needs a
token (generated and printed when none is given), required by every
mutating endpoint (``Authorization: Bearer T``, ``X-Console-Token`` or
``?token=``) and by the WebSocket (``?token=``); the WebSocket accepts
only its own origin (and ``allowed_origins``); bodies above ``max_body``
get 413; a replay answers 405 to every mutating endpoint.

Importing this package does not import FastAPI.
"""

from __future__ import annotations

__all__ = ["create_app"]


def __getattr__(name: str) -> object:
    if name == "create_app":
        from tasking.console.app import create_app

        return create_app
    raise AttributeError(name)
