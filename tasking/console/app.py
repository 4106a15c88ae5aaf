"""The console's ASGI app (FastAPI): the API of the supervisor console.

:func:`create_app` builds it on a :class:`~tasking.sim.live.LiveMission`
(live) or a :class:`~tasking.sim.live.MissionReplay` (read-only).  It is an
edge like the CLI: it calls the library and adds no planning logic.  The
endpoints are documented in the package docstring (:mod:`tasking.console`)
and served as OpenAPI (``/openapi.json``, ``/docs``).
"""

# no "from __future__ import annotations": FastAPI reads the endpoint annotations at run time,
# and its classes are imported inside create_app (the extra is optional)
import asyncio
import contextlib
import hmac
import importlib.util
import json
import math
import secrets
import tempfile
import threading
import time as _time
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tasking.commands import CommandError
from tasking.console.driver import Driver
from tasking.errors import MissingExtraError
from tasking.events.errors import EventError
from tasking.events.event import event_from_dict
from tasking.queries.errors import QueryClosedError, QueryError
from tasking.sim.live import LiveMission, MissionReplay
from tasking.sim.world import SimError

if TYPE_CHECKING:  # pragma: no cover
    from fastapi import FastAPI

__all__ = ["ConsoleUnavailableError", "create_app", "generate_token", "STATIC_DIR"]

STATIC_DIR = Path(__file__).resolve().parent / "static"
"""The page (``index.html``, ``console.css``, ``console.js``), shipped as package data."""
MAX_BODY = 256 * 1024
STATE_INTERVAL = 0.1  # at most 10 coalesced state messages per second
_PLACEHOLDER = (
    "<!doctype html><html><head><meta charset='utf-8'><title>tasking console</title></head>"
    "<body><h1>tasking console</h1><p>The page is not installed; the API is at "
    "<a href='/docs'>/docs</a>.</p></body></html>"
)


class ConsoleUnavailableError(MissingExtraError, ImportError):
    """FastAPI/uvicorn are missing: ``pip install 'tasking[console]'``."""


def generate_token() -> str:
    """A fresh random token (URL-safe)."""
    return secrets.token_urlsafe(24)


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not valid JSON")


def _loads(body: bytes) -> Any:
    from tasking.jsonfile import check_shape

    try:
        data = json.loads(body.decode("utf-8"), parse_constant=_no_constant)
    except (UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f"body: not valid JSON ({exc})") from None
    except RecursionError:
        raise ValueError("body: nested too deep") from None
    problem = check_shape(data)
    if problem:
        raise ValueError(f"body: {problem}")
    return data


class _Hub:
    """Fans mission notifications out to the WebSocket clients (one asyncio queue each)."""

    def __init__(self) -> None:
        self.loop: asyncio.AbstractEventLoop | None = None
        self.clients: set[asyncio.Queue[dict[str, Any] | None]] = set()
        self.dirty = threading.Event()
        self.wake: asyncio.Event | None = None

    def publish(self, kind: str, data: Any) -> None:
        """Called from any thread."""
        if kind == "changed":
            self.dirty.set()
            loop, wake = self.loop, self.wake
            if loop is not None and wake is not None and not loop.is_closed():
                with contextlib.suppress(RuntimeError):
                    loop.call_soon_threadsafe(wake.set)
            return
        msg = {"kind": kind, "data": data, "sent_at": _time.time()}
        loop = self.loop
        if loop is None or loop.is_closed():
            return
        for q in list(self.clients):
            with contextlib.suppress(RuntimeError):
                loop.call_soon_threadsafe(q.put_nowait, msg)


def create_app(
    mission: LiveMission | MissionReplay,
    *,
    driver: Driver | None = None,
    token: str | None = None,
    allowed_origins: tuple[str, ...] = (),
    max_body: int = MAX_BODY,
    static_dir: str | Path | None = None,
) -> "FastAPI":
    """The console app on a live mission or a replay.

    Parameters
    ----------
    mission : LiveMission or MissionReplay
        What the console shows; a replay is read-only (mutating endpoints answer 405).
    driver : Driver, optional
        The pacing driver (pause/resume/speed); one that is never started is
        made if omitted (the caller runs ``driver.start()`` or steps the mission).
    token : str, optional
        Required by every mutating endpoint (header ``Authorization: Bearer T``
        or ``X-Console-Token``, or ``?token=``) and the WebSocket (``?token=``).
    allowed_origins : tuple of str
        Origins a WebSocket may come from besides the server's own.
    max_body : int
        Largest request body in bytes (413 above).
    static_dir : str or Path, optional
        The page's directory (default the shipped one).

    Raises
    ------
    ConsoleUnavailableError
        FastAPI is not installed.
    """
    try:
        from fastapi import FastAPI, HTTPException, Query, Request, WebSocket, WebSocketDisconnect
        from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
        from fastapi.staticfiles import StaticFiles
    except ImportError:
        raise ConsoleUnavailableError("the console needs FastAPI: pip install 'tasking[console]'") from None

    live = mission if isinstance(mission, LiveMission) else None
    if live is not None and driver is None:
        driver = Driver(live)
    if token is not None and (not isinstance(token, str) or len(token) < 8):
        raise ValueError("token: must be a string of at least 8 characters")
    if isinstance(max_body, bool) or not isinstance(max_body, int) or max_body < 1:
        raise ValueError(f"max_body: must be an integer >= 1, got {max_body!r}")
    static = Path(static_dir) if static_dir is not None else STATIC_DIR
    hub = _Hub()
    if live is not None:
        live.subscribe(hub.publish)

    @contextlib.asynccontextmanager
    async def lifespan(app: "FastAPI") -> Any:
        hub.loop = asyncio.get_running_loop()
        hub.wake = asyncio.Event()
        task = asyncio.create_task(state_pump())
        try:
            yield
        finally:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
            for q in list(hub.clients):
                q.put_nowait(None)
            hub.loop = None

    app = FastAPI(
        title="tasking supervisor console",
        version="1",
        description=(
            "Live situation overview, queries and commands of a supervised multi-robot mission "
            "(thesis chapters 3 and 6). Mutating endpoints need the token when one is configured."
        ),
        lifespan=lifespan,
    )

    async def state_pump() -> None:
        """Coalesced full-state messages: at most one per STATE_INTERVAL, after every change."""
        assert hub.wake is not None
        while True:
            await hub.wake.wait()
            hub.wake.clear()
            if not hub.dirty.is_set() or not hub.clients or live is None:
                hub.dirty.clear()
                continue
            hub.dirty.clear()
            state = await asyncio.to_thread(live.snapshot)
            msg = {"kind": "state", "data": state, "sent_at": _time.time()}
            for q in list(hub.clients):
                q.put_nowait(msg)
            await asyncio.sleep(STATE_INTERVAL)
            if hub.dirty.is_set():
                hub.wake.set()

    # ------------------------------------------------------------------ guards

    def authorized(request_token: str | None) -> bool:
        if token is None:
            return True
        return request_token is not None and hmac.compare_digest(request_token.encode(), token.encode())

    def token_of(request: Request) -> str | None:
        auth = request.headers.get("authorization", "")
        if auth.lower().startswith("bearer "):
            return auth[7:].strip()
        return request.headers.get("x-console-token") or request.query_params.get("token")

    def mutable(request: Request) -> LiveMission:
        if live is None:
            raise HTTPException(405, "the console replays a finished mission; it is read-only")
        if not authorized(token_of(request)):
            raise HTTPException(403, "a valid token is required (Authorization: Bearer <token>)")
        return live

    @app.middleware("http")
    async def limit_body(request: Request, call_next: Callable[[Request], Awaitable[Response]]) -> Response:
        if request.method in ("POST", "PUT", "PATCH"):
            length = request.headers.get("content-length")
            if length is not None:
                try:
                    n = int(length)
                except ValueError:
                    return JSONResponse({"detail": "content-length: not a number"}, status_code=400)
                if n > max_body:
                    return JSONResponse({"detail": f"body: larger than {max_body} bytes"}, status_code=413)
        return await call_next(request)

    async def json_body(request: Request) -> Any:
        chunks = []
        size = 0
        async for chunk in request.stream():
            size += len(chunk)
            if size > max_body:
                raise HTTPException(413, f"body: larger than {max_body} bytes")
            chunks.append(chunk)
        try:
            return _loads(b"".join(chunks))
        except ValueError as exc:
            raise HTTPException(400, str(exc)) from None

    # ------------------------------------------------------------------ page

    @app.get("/", include_in_schema=False)
    def index() -> Response:
        page = static / "index.html"
        if page.is_file():
            return FileResponse(page, media_type="text/html")
        return HTMLResponse(_PLACEHOLDER)

    if static.is_dir():
        app.mount("/static", StaticFiles(directory=static), name="static")

    # ------------------------------------------------------------------ reading

    @app.get("/api/arena", tags=["situation"], summary="The arena (static for a mission)")
    def get_arena() -> Any:
        return mission.arena_json()

    @app.get("/api/state", tags=["situation"], summary="The whole situation (robots, tasks, plan, commands)")
    def get_state(
        at: float | None = Query(None, description="replay: the snapshot at or before this time"),
    ) -> Any:
        if live is not None:
            if at is not None:
                raise HTTPException(400, "at: only a replay has past states; the live state is now")
            return live.snapshot()
        assert isinstance(mission, MissionReplay)
        if at is not None and not math.isfinite(at):
            raise HTTPException(400, "at: must be a finite number")
        return mission.snapshot(at)

    @app.get("/api/events", tags=["events"], summary="Events from the event log, filtered")
    def get_events(
        since: float | None = None,
        until: float | None = None,
        tag: str | None = None,
        robot: str | None = None,
        criticality: str | None = Query(None, description="information | warning | error"),
        sent: bool | None = None,
        limit: int | None = Query(None, ge=0),
    ) -> Any:
        try:
            return mission.events_json(
                since=since,
                until=until,
                tag=tag,
                robot=robot,
                criticality=criticality,
                sent=sent,
                limit=limit,
            )
        except EventError as exc:
            raise HTTPException(400, str(exc)) from None

    @app.get("/api/events/{event_id}/image", tags=["events"], summary="An event's image")
    def get_event_image(event_id: int) -> Response:
        entry = mission.log.entry(event_id)
        if entry is None or entry.event.image is None or not entry.event.image.data:
            raise HTTPException(404, f"event {event_id} has no stored image")
        img = entry.event.image
        assert img.data is not None
        return Response(img.data, media_type=img.media_type)

    @app.get("/api/queries", tags=["queries"], summary="Open queries and the decision log")
    def get_queries() -> Any:
        return mission.queries_json()

    @app.get("/api/queries/{query_id}/image", tags=["queries"], summary="A query's image")
    def get_query_image(query_id: int) -> Response:
        if live is None:
            raise HTTPException(404, "a replay keeps no query images")
        try:
            q = live.queries.handle(query_id).query
        except QueryError:
            raise HTTPException(404, f"no query {query_id}") from None
        if q.image is None:
            raise HTTPException(404, f"query {query_id} has no image")
        return Response(q.image, media_type=q.media_type)

    @app.get(
        "/api/policies", tags=["events"], summary="Policies per tag, the default and the resulting table"
    )
    def get_policies() -> Any:
        return mission.policies_json()

    @app.get("/api/commands", tags=["commands"], summary="Every submitted command with its outcome")
    def get_commands() -> Any:
        if live is None:
            return {"outcomes": mission.snapshot().get("commands", [])}
        return {"outcomes": [o.to_dict() for o in live.outcomes()]}

    # ------------------------------------------------------------------ acting

    command_schema: dict[str, Any] = {
        "description": "One command or a list, exactly the JSON of command files (see the README).",
        "example": {"kind": "forbid", "robots": ["uav"], "tasks": ["12"]},
    }

    @app.post(
        "/api/commands",
        tags=["commands"],
        summary="Submit supervisor commands (all or nothing)",
        openapi_extra={
            "requestBody": {"content": {"application/json": {"schema": command_schema}}, "required": True}
        },
    )
    async def post_commands(request: Request) -> Any:
        m = mutable(request)
        data = await json_body(request)
        try:
            outcomes = await asyncio.to_thread(m.submit, data)
        except CommandError as exc:
            raise HTTPException(400, str(exc)) from None
        except SimError as exc:
            raise HTTPException(409, str(exc)) from None
        return {"outcomes": [o.to_dict() for o in outcomes]}

    @app.post(
        "/api/events",
        tags=["events"],
        summary="Ingest events from outside the simulator (a robot, a benchmark)",
        openapi_extra={"requestBody": {"content": {"application/json": {"schema": {"type": "array"}}}}},
    )
    async def post_events(request: Request) -> Any:
        m = mutable(request)
        data = await json_body(request)
        items = data if isinstance(data, list) else [data]
        try:
            evs = [event_from_dict(e, f"events[{k}]") for k, e in enumerate(items)]
            n = m.ingest(evs)
        except EventError as exc:
            raise HTTPException(400, str(exc)) from None
        return {"queued": n}

    @app.post(
        "/api/queries/{query_id}",
        tags=["queries"],
        summary='Answer a query: {"answer": v} | {"veto": v or null} | {"confirm": true}',
        openapi_extra={"requestBody": {"content": {"application/json": {"schema": {"type": "object"}}}}},
    )
    async def post_query(query_id: int, request: Request) -> Any:
        m = mutable(request)
        data = await json_body(request)
        try:
            m.queries.handle(query_id)
        except QueryError:
            raise HTTPException(404, f"no query {query_id}") from None
        try:
            d = m.answer_query(query_id, data)
        except QueryClosedError as exc:
            raise HTTPException(409, str(exc)) from None
        except QueryError as exc:
            raise HTTPException(400, str(exc)) from None
        if d is None:
            return {"decision": None, "open": True}
        from tasking.sim.live_json import decision_json

        return {"decision": decision_json(d)}

    @app.put(
        "/api/policies",
        tags=["events"],
        summary="Change the policies (POLICIES-file fields default, mode, policies)",
        openapi_extra={"requestBody": {"content": {"application/json": {"schema": {"type": "object"}}}}},
    )
    async def put_policies(request: Request) -> Any:
        m = mutable(request)
        data = await json_body(request)
        try:
            return m.set_policies(data)
        except EventError as exc:
            raise HTTPException(400, str(exc)) from None

    @app.post("/api/mission/pause", tags=["mission"], summary="Hold mission time")
    def pause(request: Request) -> Any:
        mutable(request)
        assert driver is not None
        driver.pause()
        return {"status": "paused", "speed": driver.speed}

    @app.post("/api/mission/resume", tags=["mission"], summary="Let mission time run")
    def resume(request: Request) -> Any:
        mutable(request)
        assert driver is not None
        driver.resume()
        return {"status": "running", "speed": driver.speed}

    @app.put(
        "/api/mission/speed",
        tags=["mission"],
        summary='Mission seconds per wall second: {"speed": 20}',
        openapi_extra={"requestBody": {"content": {"application/json": {"schema": {"type": "object"}}}}},
    )
    async def put_speed(request: Request) -> Any:
        mutable(request)
        data = await json_body(request)
        assert driver is not None
        if not isinstance(data, dict) or set(data) != {"speed"}:
            raise HTTPException(400, 'body: must be {"speed": number}')
        try:
            driver.set_speed(data["speed"])
        except ValueError as exc:
            raise HTTPException(400, str(exc)) from None
        return {"speed": driver.speed}

    if live is not None and importlib.util.find_spec("tasking.sim.mcap") is not None:

        @app.get("/api/export.mcap", tags=["mission"], summary="The mission so far as MCAP (Foxglove)")
        def export_mcap() -> Response:
            from tasking.sim import mcap

            result = live.result()
            with tempfile.TemporaryDirectory() as tmp:
                out = Path(tmp) / "mission.mcap"
                try:
                    mcap.write_mcap(out, live.world, result)
                except ImportError as exc:  # the mcap extra is missing
                    raise HTTPException(501, str(exc)) from None
                data = out.read_bytes()
            return Response(
                data,
                media_type="application/octet-stream",
                headers={"Content-Disposition": f'attachment; filename="{live.name}.mcap"'},
            )

    # ------------------------------------------------------------------ stream

    @app.websocket("/api/stream")
    async def stream(ws: WebSocket) -> None:
        if not authorized(ws.query_params.get("token")):
            await ws.close(code=1008)
            return
        origin = ws.headers.get("origin")
        if origin is not None:
            host = ws.headers.get("host", "")
            own = {f"http://{host}", f"https://{host}"}
            if origin not in own and origin not in allowed_origins:
                await ws.close(code=1008)
                return
        await ws.accept()
        queue: asyncio.Queue[dict[str, Any] | None] = asyncio.Queue()
        hub.clients.add(queue)
        receiver: asyncio.Task[None] | None = None
        try:
            state = await asyncio.to_thread(mission.snapshot)
            await ws.send_json(
                {
                    "kind": "hello",
                    "data": {"state": state, "arena": mission.arena_json()},
                    "sent_at": _time.time(),
                }
            )
            receiver = asyncio.create_task(drain(ws))
            while True:
                getter = asyncio.create_task(queue.get())
                done, _ = await asyncio.wait({getter, receiver}, return_when=asyncio.FIRST_COMPLETED)
                if receiver in done:
                    getter.cancel()
                    break
                msg = getter.result()
                if msg is None:
                    break
                await ws.send_json(msg)
        except (WebSocketDisconnect, RuntimeError, ConnectionError):
            pass  # the page went away: nothing to report
        finally:
            hub.clients.discard(queue)
            if receiver is not None:
                receiver.cancel()
            with contextlib.suppress(Exception):
                await ws.close()

    async def drain(ws: WebSocket) -> None:
        """The page sends nothing; read until it disconnects."""
        with contextlib.suppress(WebSocketDisconnect, RuntimeError):
            while True:
                await ws.receive_text()

    return app
