"""Export a simulated mission as MCAP with Foxglove schemas (``tasking sim --mcap OUT.mcap``).

:func:`write_mcap` writes one file that Foxglove opens as a recording:

================================  =======================  =================================================
topic                             schema                   messages
================================  =======================  =================================================
``/arena``                        ``foxglove.SceneUpdate``  one at mission time 0: the terrain cells (runs of
                                                           equal terrain per grid row as cubes, walls tall),
                                                           rooms, start labels and the tasks
``/robots``                       ``foxglove.SceneUpdate``  one per trace sample of each robot: entity
                                                           ``robot/<id>`` with a sphere at the sample, its
                                                           label and the path driven so far (a line strip)
``/robots/<id>/pose``             ``foxglove.PoseInFrame``  one per trace sample of that robot (heading along
                                                           the last segment driven)
``/events``                       ``foxglove.Log``          one per event: level from the criticality
                                                           (information, warning, error -> INFO, WARNING,
                                                           ERROR), ``name`` = robot, ``message`` = type, then
                                                           the text with its parameters filled in
``/plans``                        ``tasking.PlanStep``      one per (re-)plan step: JSON (``jsonschema``) with
                                                           ``time``, ``trigger``, ``routes``, ``status``,
                                                           ``objective``, ``calc_seconds``, ``violations``,
                                                           ``refused``
================================  =======================  =================================================

Everything is in the frame ``arena`` (metres, x right, y up, as :mod:`tasking.arena`).

**Timestamps.** Log time, publish time and the messages' own ``timestamp`` are the mission time in
nanoseconds from a fixed epoch, :data:`MISSION_EPOCH_NS` = 0: mission time ``t`` seconds is
``round(t * 1e9)`` ns, so Foxglove shows the mission as starting at 1970-01-01T00:00:00Z.  Messages
are written in log-time order.

**Trace sample times.** :attr:`SimResult.traces` holds the driven polylines without times (a
three-column array ``(t, x, y)`` is taken as it is).  The time of each sample is reconstructed from
the events: the events that carry the robot's own position (``signOfLife`` every period,
``robot.stuck``, ``battery.empty``) and the start (time 0 at the first sample) are anchors, exact;
between two anchors the robot moves at its terrain speeds (the simulator's leg durations) and
stands still while it serves a task (``task.started`` to ``task.done``) or is stuck, the moving
time scaled to fit the anchors.  Between anchors a sample's time is therefore an estimate, within
one sign-of-life period; after the last anchor the robot moves at its speeds, up to the end time.

The file is written to a temporary file next to ``path`` and renamed on success, so a failed
export leaves no partial file.  The ``mcap`` extra (``pip install 'tasking[mcap]'``: the Foxglove
SDK and the ``mcap`` reader) is imported only when :func:`write_mcap` runs.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import secrets
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tasking.arena import Terrain
from tasking.errors import MissingExtraError
from tasking.events.event import Criticality, Event, thaw_value
from tasking.sim.runner import SimResult, SimStep
from tasking.sim.world import SimError, SimRobot, World

__all__ = ["MISSION_EPOCH_NS", "McapSummary", "McapUnavailableError", "trace_times", "write_mcap"]

FloatArray = NDArray[np.float64]

MISSION_EPOCH_NS = 0
"""Log time (ns) of mission time 0: the Unix epoch."""

FRAME = "arena"
_ANCHORS = frozenset({"signOfLife", "robot.stuck", "battery.empty"})
_EPS = 1e-9

# Terrain colours (those of tasking.arena.render) and the cube heights drawn for them.
_COLOURS = {
    Terrain.FLAT: "#7fc97f",
    Terrain.RAMP: "#ffff66",
    Terrain.STEEP_RAMP: "#e6ab02",
    Terrain.STAIRS: "#66e0e0",
    Terrain.LIGHT_STEPFIELD: "#fdb462",
    Terrain.HEAVY_STEPFIELD: "#9e6ebd",
    Terrain.WALL: "#d62728",
}
_ROBOT_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22")

PLAN_SCHEMA: dict[str, Any] = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "tasking.PlanStep",
    "description": "One (re-)allocation of a simulated mission (tasking.sim.SimStep).",
    "type": "object",
    "properties": {
        "time": {"type": "number", "description": "mission time (s)"},
        "trigger": {"type": "string"},
        "routes": {"type": "object", "additionalProperties": {"type": "array", "items": {"type": "string"}}},
        "status": {"type": "string"},
        "objective": {"type": ["number", "null"]},
        "calc_seconds": {"type": "number"},
        "violations": {"type": "array", "items": {"type": "string"}},
        "refused": {"type": "array", "items": {"type": "string"}},
    },
    "required": ["time", "trigger", "routes", "status", "objective", "calc_seconds", "violations", "refused"],
}


class McapUnavailableError(MissingExtraError, ImportError):
    """The ``mcap`` extra (Foxglove SDK) is not installed."""


@dataclass(frozen=True)
class McapSummary:
    """What :func:`write_mcap` wrote.

    Attributes
    ----------
    path : Path
        The file written.
    channels : mapping topic -> int
        Messages per channel.
    schemas : mapping topic -> str
        Schema name per channel (``foxglove.Log``, ..., ``tasking.PlanStep``).
    messages : int
        All messages.
    bytes : int
        Size of the file.
    """

    path: Path
    channels: Mapping[str, int]
    schemas: Mapping[str, str]
    messages: int
    bytes: int


def _ns(t: float) -> int:
    return MISSION_EPOCH_NS + round(t * 1e9)


# ---------------------------------------------------------------------------- trace sample times


def _segment_durations(world: World, robot: SimRobot, pts: FloatArray) -> FloatArray:
    """Moving time of each segment ``pts[k-1] -> pts[k]`` at the robot's terrain speeds (as the legs)."""
    if len(pts) < 2:
        return np.zeros(0)
    arena = world.arena
    cells = arena.cells_of(pts)
    speeds = np.asarray(robot.robot_type.speeds, dtype=np.float64)[arena.grid.ravel()[cells]]
    inv = np.where(speeds > 0, 1.0 / np.where(speeds > 0, speeds, 1.0), 0.0)
    length = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    return np.asarray(length * 0.5 * (inv[:-1] + inv[1:]), dtype=np.float64)


def _project(pts: FloatArray, cum: FloatArray, xy: FloatArray, start: int, tol: float) -> tuple[float, int]:
    """Moving-time coordinate of point ``xy`` on the polyline, searching segments from ``start`` on.

    The first segment within ``tol`` wins (a robot can pass the same place twice); else the nearest.
    """
    best = (math.inf, cum[start] if len(cum) else 0.0, start)
    for k in range(max(start, 1), len(pts)):
        a, b = pts[k - 1], pts[k]
        ab = b - a
        den = float(ab @ ab)
        f = 0.0 if den <= 0 else min(1.0, max(0.0, float((xy - a) @ ab) / den))
        d = float(np.linalg.norm(a + f * ab - xy))
        m = float(cum[k - 1] + f * (cum[k] - cum[k - 1]))
        if d <= tol:
            return m, k - 1
        if d < best[0]:
            best = (d, m, k - 1)
    if len(pts) == 1 or best[0] > float(np.linalg.norm(pts[start] - xy)) + tol:
        return float(cum[start]), start
    return best[1], best[2]


def _stops(events: Sequence[Event], robot: str) -> list[tuple[float, float]]:
    """Intervals in which ``robot`` stands still: serving (task.started..task.done) and stuck."""
    out: list[tuple[float, float]] = []
    started: dict[Any, float] = {}
    for ev in events:
        if ev.robot != robot:
            continue
        task = thaw_value(ev.params.get("task"))
        if ev.type == "task.started":
            started[task] = ev.time
        elif ev.type == "task.done" and task in started:
            out.append((started.pop(task), ev.time))
        elif ev.type == "robot.stuck":
            dur = ev.params.get("duration")
            if isinstance(dur, int | float) and not isinstance(dur, bool):
                out.append((ev.time, ev.time + float(dur)))
    out.extend((t, math.inf) for t in started.values())  # still serving at the end
    return out


def _moving_clock(t0: float, t1: float, stops: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """The sub-intervals of [t0, t1] outside every stop."""
    free = [(t0, t1)]
    for s0, s1 in stops:
        nxt = []
        for a, b in free:
            if s1 <= a or s0 >= b:
                nxt.append((a, b))
                continue
            if s0 > a:
                nxt.append((a, s0))
            if s1 < b:
                nxt.append((s1, b))
        free = nxt
    return [(a, b) for a, b in free if b - a > _EPS]


def _time_at(free: Sequence[tuple[float, float]], moved: float, t0: float) -> float:
    """The time at which ``moved`` seconds of the free intervals (in order) have passed."""
    t = t0
    for a, b in free:
        if moved <= b - a:
            return a + moved
        moved -= b - a
        t = b
    return t


def trace_times(world: World, result: SimResult, robot: str) -> FloatArray:
    """Mission time of each sample of ``result.traces[robot]`` (see the module docstring).

    Returns
    -------
    ndarray (k,)
        Non-decreasing times, 0 at the first sample, at most the result's end time.
    """
    trace = np.asarray(result.traces[robot], dtype=np.float64)
    end = float(result.metrics.time)
    if trace.ndim == 2 and trace.shape[1] == 3:
        return np.maximum.accumulate(trace[:, 0])
    pts = trace[:, :2]
    if len(pts) == 0:
        return np.zeros(0)
    spec = next(r for r in world.robots if r.id == robot)
    dur = _segment_durations(world, spec, pts)
    cum = np.concatenate([[0.0], np.cumsum(dur)])
    tol = 1e-6 * max(1.0, float(world.arena.cell_size))
    anchors: list[tuple[float, float]] = [(0.0, 0.0)]  # (time, moving-time coordinate)
    seg = 0
    for ev in result.events:
        if ev.robot != robot or ev.type not in _ANCHORS or ev.location is None or ev.time < anchors[-1][0]:
            continue
        m, seg = _project(pts, cum, np.asarray(ev.location[:2], dtype=np.float64), seg, tol)
        anchors.append((ev.time, max(m, anchors[-1][1])))
    stops = _stops(result.events, robot)
    a_t = np.array([a[0] for a in anchors])
    a_m = np.array([a[1] for a in anchors])
    times = np.empty(len(pts))
    for k, m in enumerate(cum):
        b = int(np.searchsorted(a_m, m - _EPS, side="left"))  # first anchor at or past the sample
        if b == 0:
            times[k] = 0.0
            continue
        t0, m0 = float(a_t[b - 1]), float(a_m[b - 1])
        if b == len(anchors):  # past the last anchor: moving at its speeds from there
            free = _moving_clock(t0, max(end, t0), stops)
            times[k] = _time_at(free, float(m - m0), max(end, t0))
            continue
        t1, m1 = float(a_t[b]), float(a_m[b])
        free = _moving_clock(t0, t1, stops)
        span = sum(y - x for x, y in free)
        frac = (m - m0) / (m1 - m0) if m1 - m0 > _EPS else 1.0
        if span > _EPS:
            times[k] = _time_at(free, frac * span, t1)
        else:
            times[k] = t0 + frac * (t1 - t0)
    return np.minimum(np.maximum.accumulate(times), max(end, float(times.max(initial=0.0))))


# ---------------------------------------------------------------------------- messages


def _rgba(hex_: str, alpha: float = 1.0) -> tuple[float, float, float, float]:
    h = hex_.lstrip("#")
    return (int(h[0:2], 16) / 255, int(h[2:4], 16) / 255, int(h[4:6], 16) / 255, alpha)


def _event_message(ev: Event) -> str:
    text = ev.message()
    extra = ", ".join(f"{k}={json.dumps(thaw_value(v))}" for k, v in ev.params.items())
    parts = [ev.type]
    if text:
        parts.append(text)
    elif extra:
        parts.append(extra)
    return ": ".join(parts)


def _step_json(step: SimStep) -> dict[str, Any]:
    obj = step.objective
    return {
        "time": step.time,
        "trigger": step.trigger,
        "routes": {r: list(ts) for r, ts in step.routes.items()},
        "status": step.status,
        "objective": obj if isinstance(obj, int | float) and math.isfinite(obj) else None,
        "calc_seconds": step.calc_seconds,
        "violations": list(step.violations),
        "refused": list(step.refused),
    }


class _Builder:
    """Builds the Foxglove messages (needs the SDK; private)."""

    def __init__(self, fm: Any) -> None:
        self.m = fm

    def stamp(self, t: float) -> Any:
        ns = _ns(t)
        return self.m.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)

    def pose(self, x: float, y: float, z: float = 0.0, yaw: float = 0.0) -> Any:
        m = self.m
        return m.Pose(
            position=m.Vector3(x=x, y=y, z=z),
            orientation=m.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)),
        )

    def colour(self, rgba: tuple[float, float, float, float]) -> Any:
        return self.m.Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])

    def text(self, x: float, y: float, z: float, label: str, size: float) -> Any:
        return self.m.TextPrimitive(
            pose=self.pose(x, y, z),
            billboard=True,
            font_size=size,
            scale_invariant=False,
            color=self.colour((0.0, 0.0, 0.0, 1.0)),
            text=label,
        )

    def arena(self, world: World) -> Any:
        m, arena = self.m, world.arena
        rows, cols = arena.shape
        cs = float(arena.cell_size)
        x0, _, y0, _ = arena.extent
        cubes = []
        grid = np.asarray(arena.grid)
        for r in range(rows):
            y = y0 + (rows - 1 - r + 0.5) * cs  # row 0 is the northern edge
            c = 0
            while c < cols:
                code = int(grid[r, c])
                e = c
                while e + 1 < cols and int(grid[r, e + 1]) == code:
                    e += 1
                terrain = Terrain(code)
                h = 1.0 if terrain is Terrain.WALL else 0.05
                cubes.append(
                    m.CubePrimitive(
                        pose=self.pose(x0 + (c + e + 1) * cs / 2, y, h / 2 - 0.05),
                        size=m.Vector3(x=(e - c + 1) * cs, y=cs, z=h),
                        color=self.colour(_rgba(_COLOURS[terrain], 0.9 if terrain is Terrain.WALL else 0.6)),
                    )
                )
                c = e + 1
        texts = [
            self.text((rx0 + rx1) / 2, ry1 - 0.3, 1.2, name, 0.5)
            for name, (rx0, ry0, rx1, ry1) in arena.rooms
        ]
        for label, _ in arena.starts:
            sx, sy = arena.start_xy(label)
            texts.append(self.text(sx, sy, 0.6, label, 0.5))
        spheres, task_texts = [], []
        for t in world.tasks:
            if t.location is None:
                continue
            x, y = float(t.location[0]), float(t.location[1])
            col = "#d62728" if t.type == "victim" else "#1f77b4"
            spheres.append(
                m.SpherePrimitive(
                    pose=self.pose(x, y, 0.15),
                    size=m.Vector3(x=0.3, y=0.3, z=0.3),
                    color=self.colour(_rgba(col)),
                )
            )
            task_texts.append(self.text(x, y, 0.5, t.id, 0.35))
        ts = self.stamp(0.0)
        meta = [
            m.KeyValuePair(key="name", value=arena.name),
            m.KeyValuePair(key="cell_size", value=f"{cs:g}"),
        ]
        return m.SceneUpdate(
            entities=[
                m.SceneEntity(
                    timestamp=ts, frame_id=FRAME, id="arena", cubes=cubes, texts=texts, metadata=meta
                ),
                m.SceneEntity(timestamp=ts, frame_id=FRAME, id="tasks", spheres=spheres, texts=task_texts),
            ]
        )

    def robot(self, rid: str, colour: str, t: float, path: FloatArray, yaw: float) -> Any:
        m = self.m
        x, y = float(path[-1, 0]), float(path[-1, 1])
        rgba = self.colour(_rgba(colour))
        line = m.LinePrimitive(
            type=m.LinePrimitiveLineType.LineStrip,
            pose=self.pose(0.0, 0.0, 0.1),
            thickness=0.08,
            scale_invariant=False,
            points=[m.Point3(x=float(p[0]), y=float(p[1]), z=0.0) for p in path],
            color=rgba,
        )
        return m.SceneUpdate(
            entities=[
                m.SceneEntity(
                    timestamp=self.stamp(t),
                    frame_id=FRAME,
                    id=f"robot/{rid}",
                    frame_locked=False,
                    spheres=[
                        m.SpherePrimitive(
                            pose=self.pose(x, y, 0.25, yaw), size=m.Vector3(x=0.5, y=0.5, z=0.5), color=rgba
                        )
                    ],
                    texts=[self.text(x, y, 0.8, rid, 0.45)],
                    lines=[line] if len(path) >= 2 else [],
                )
            ]
        )

    def pose_in_frame(self, t: float, x: float, y: float, yaw: float) -> Any:
        return self.m.PoseInFrame(timestamp=self.stamp(t), frame_id=FRAME, pose=self.pose(x, y, 0.0, yaw))

    def log(self, ev: Event) -> Any:
        m = self.m
        level = {
            Criticality.INFORMATION: m.LogLevel.Info,
            Criticality.WARNING: m.LogLevel.Warning,
            Criticality.ERROR: m.LogLevel.Error,
        }[ev.criticality]
        return m.Log(timestamp=self.stamp(ev.time), level=level, message=_event_message(ev), name=ev.robot)


def _import_sdk() -> tuple[Any, Any, Any]:
    try:
        import foxglove
        from foxglove import channels, messages
    except ImportError:
        raise McapUnavailableError(
            "writing MCAP needs the Foxglove SDK: pip install 'tasking[mcap]'"
        ) from None
    return foxglove, channels, messages


def write_mcap(path: str | Path, world: World, result: SimResult) -> McapSummary:
    """Write a simulated mission as an MCAP file with Foxglove schemas (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The file to write (replaced if it exists).
    world : World
        The world the mission ran in (arena, robots, tasks).
    result : SimResult
        The mission: traces, events and plan steps.

    Returns
    -------
    McapSummary
        Channels with their message counts and schema names, and the file size.

    Raises
    ------
    McapUnavailableError
        If the ``mcap`` extra is not installed.
    SimError
        If the file cannot be written (field = the path); no partial file is left.
    """
    foxglove, channels, fm = _import_sdk()
    target = Path(path)
    robots = [r.id for r in world.robots]
    unknown = sorted(set(result.traces) - set(robots))
    if unknown:
        raise SimError("result.traces", f"robot {unknown[0]!r} is not in the world")
    b = _Builder(fm)
    # (time ns, order, topic, message); sorted by time so the file's order is its log-time order
    queue: list[tuple[int, int, str, Any]] = [(_ns(0.0), 0, "/arena", b.arena(world))]
    for k, rid in enumerate(robots):
        if rid not in result.traces:
            continue
        pts = np.asarray(result.traces[rid], dtype=np.float64)
        xy = pts[:, 1:3] if pts.ndim == 2 and pts.shape[1] == 3 else pts[:, :2]
        times = trace_times(world, result, rid)
        colour = _ROBOT_COLOURS[k % len(_ROBOT_COLOURS)]
        yaw = 0.0
        for i in range(len(xy)):
            if i > 0 and float(np.linalg.norm(xy[i] - xy[i - 1])) > _EPS:
                yaw = math.atan2(float(xy[i, 1] - xy[i - 1, 1]), float(xy[i, 0] - xy[i - 1, 0]))
            t = float(times[i])
            queue.append((_ns(t), 1, "/robots", b.robot(rid, colour, t, xy[: i + 1], yaw)))
            queue.append(
                (_ns(t), 2, f"/robots/{rid}/pose", b.pose_in_frame(t, float(xy[i, 0]), float(xy[i, 1]), yaw))
            )
    for ev in result.events:
        queue.append((_ns(ev.time), 3, "/events", b.log(ev)))
    for step in result.steps:
        queue.append((_ns(step.time), 4, "/plans", _step_json(step)))
    queue.sort(key=lambda q: (q[0], q[1]))  # stable: equal keys keep their order

    tmp = target.with_name(f".{target.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        ctx = foxglove.Context()  # a context of its own: nothing logged to the SDK's global one
        writer = foxglove.open_mcap(tmp, context=ctx)  # creates the file; refuses an existing one
        try:
            chans: dict[str, Any] = {
                "/arena": channels.SceneUpdateChannel("/arena", context=ctx),
                "/robots": channels.SceneUpdateChannel("/robots", context=ctx),
                "/events": channels.LogChannel("/events", context=ctx),
                "/plans": foxglove.Channel(
                    "/plans",
                    schema=foxglove.Schema(
                        name="tasking.PlanStep", encoding="jsonschema", data=json.dumps(PLAN_SCHEMA).encode()
                    ),
                    message_encoding="json",
                    context=ctx,
                ),
            }
            for rid in robots:
                if rid in result.traces:
                    topic = f"/robots/{rid}/pose"
                    chans[topic] = channels.PoseInFrameChannel(topic, context=ctx)
            counts = dict.fromkeys(chans, 0)
            for ns, _, topic, msg in queue:
                if topic == "/plans":
                    msg = json.dumps(msg, allow_nan=False).encode()
                chans[topic].log(msg, log_time=ns)
                counts[topic] += 1
        finally:
            writer.close()
        os.replace(tmp, target)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise SimError(str(target), f"cannot be written ({exc.strerror or exc})") from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    schemas = {t: ("foxglove.SceneUpdate" if t in ("/arena", "/robots") else "") for t in chans}
    schemas.update({"/events": "foxglove.Log", "/plans": "tasking.PlanStep"})
    schemas.update({t: "foxglove.PoseInFrame" for t in chans if t.endswith("/pose")})
    return McapSummary(
        path=target,
        channels=counts,
        schemas=schemas,
        messages=sum(counts.values()),
        bytes=target.stat().st_size,
    )
