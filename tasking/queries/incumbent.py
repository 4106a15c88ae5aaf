"""AV incumbent queries (thesis 7.4.3) and automated supervision rules (5.4).

Each new incumbent of an anytime solve becomes an AV query of type
``solver.incumbent`` with the options ``"stop"`` (stop the optimisation and
execute this incumbent) and ``"continue"``; the suggestion is
``"continue"``, so the solver goes on unless the supervisor vetoes within
``t_veto``.  The payload carries the routes, objective, bound, gap and
elapsed time; the image, optionally, a PNG of the routes
(:func:`render_routes_png`, needs the ``tasking[plot]`` extra).

:class:`IncumbentSupervisor` is the planner callback that does this:
``Planner.solve(..., callback=IncumbentSupervisor(manager, instance))``.
Rules such as :func:`stop_when_gap_below` and :func:`stop_when_rooms_separated`
are AA decision functions: the automated supervision agent answers the
incumbent queries by rule.
"""

from __future__ import annotations

import importlib.util
import io
import math
import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

from tasking.errors import PlotUnavailableError
from tasking.queries.errors import QueryClosedError, QueryError
from tasking.queries.manager import DecisionFunction, QueryHandle, QueryManager
from tasking.queries.modes import Mode
from tasking.queries.query import AnswerValue, Query

if TYPE_CHECKING:  # pragma: no cover
    from tasking.instance import Instance

__all__ = [
    "CONTINUE",
    "INCUMBENT_TYPE",
    "STOP",
    "GapBelow",
    "IncumbentEntry",
    "IncumbentLike",
    "IncumbentSupervisor",
    "PlotUnavailableError",
    "RoomsSeparated",
    "StopWhenAny",
    "incumbent_query",
    "render_routes_png",
    "room_clusters",
    "routes_separated",
    "stop_when_any",
    "stop_when_gap_below",
    "stop_when_rooms_separated",
]

INCUMBENT_TYPE = "solver.incumbent"
"""Query type of the incumbent queries."""
STOP = "stop"
"""Option (a): stop the optimisation and execute this incumbent."""
CONTINUE = "continue"
"""Option (b), the suggestion: continue the optimisation."""

Routes = Mapping[str, Sequence[str]]


class IncumbentLike(Protocol):
    """What the supervisor reads of an incumbent (``tasking.planning.milp.PlanIncumbent`` fits)."""

    @property
    def elapsed(self) -> float:
        """Seconds since the solve started."""
        ...

    @property
    def objective(self) -> float:
        """The incumbent's objective."""
        ...

    @property
    def bound(self) -> float:
        """The best bound."""
        ...

    @property
    def gap(self) -> float:
        """The relative gap."""
        ...

    @property
    def routes(self) -> Mapping[str, Sequence[str]]:
        """Robot id -> task ids."""
        ...


def _finite_or_none(value: Any, name: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise QueryError(name, f"must be a number, got {value!r}")
    v = float(value)
    return v if math.isfinite(v) else None  # NaN or infinite: unknown


def _routes_json(routes: Any, name: str = "routes") -> dict[str, list[str]]:
    if not isinstance(routes, Mapping):
        raise QueryError(name, f"must map robot ids to task id lists, got {type(routes).__name__}")
    out: dict[str, list[str]] = {}
    for rid, seq in routes.items():
        if not isinstance(rid, str) or not rid:
            raise QueryError(name, f"robot ids must be non-empty strings, got {rid!r}")
        if isinstance(seq, str) or not isinstance(seq, Sequence):
            raise QueryError(f"{name}.{rid}", f"must be a list of task ids, got {seq!r}")
        for i, t in enumerate(seq):
            if not isinstance(t, str):
                raise QueryError(f"{name}.{rid}[{i}]", f"must be a task id string, got {t!r}")
        out[rid] = list(seq)
    return out


def _gap_text(gap: float | None) -> str:
    return "unknown" if gap is None else f"{gap:.2%}"


def incumbent_query(
    routes: Routes,
    objective: float,
    gap: float,
    elapsed: float,
    png: bytes | None,
    t_veto: float,
    *,
    bound: float | None = None,
    robot: str = "planner",
    tags: Sequence[str] = (),
) -> Query:
    """The AV query for one incumbent (thesis 7.4.3, Figure 7.14).

    Parameters
    ----------
    routes : mapping robot id -> task ids
        The incumbent's routes.
    objective : float
        Its objective (finite).
    gap : float
        Relative gap; infinite or NaN (no bound yet) is stored as ``None``.
    elapsed : float
        Seconds since the solve started.
    png : bytes, optional
        Rendering of the routes (the query's image payload).
    t_veto : float
        Seconds the supervisor has to answer ``stop`` before ``continue`` is taken.
    bound : float, optional
        The best bound (stored as ``None`` if infinite or NaN).
    robot : str
        The querist's name.
    tags : sequence of str
        Extra tags.

    Returns
    -------
    Query
        Type ``solver.incumbent``, options ``("stop", "continue")``, suggestion
        ``"continue"``, ``default_mode`` AV; payload ``routes``, ``objective``,
        ``bound``, ``gap``, ``elapsed``.
    """
    obj = _finite_or_none(objective, "objective")
    if obj is None:
        raise QueryError("objective", f"must be finite, got {objective!r}")
    g = _finite_or_none(gap, "gap")
    el = _finite_or_none(elapsed, "elapsed")
    if el is None or el < 0:
        raise QueryError("elapsed", f"must be a finite number >= 0, got {elapsed!r}")
    b = _finite_or_none(bound, "bound")
    payload: dict[str, Any] = {
        "routes": _routes_json(routes),
        "objective": obj,
        "bound": b,
        "gap": g,
        "elapsed": el,
    }
    desc = (
        f"New incumbent after {el:.1f} s: objective {obj:g}, gap {_gap_text(g)}. "
        f"(a) stop the optimisation and execute it, or (b) continue."
    )
    return Query(
        type=INCUMBENT_TYPE,
        description=desc,
        options=(STOP, CONTINUE),
        suggestion=CONTINUE,
        tags=tuple(tags),
        payload=payload,
        robot=robot,
        image=png,
        t_veto=t_veto,
        default_mode=Mode.AV,
    )


# ---------------------------------------------------------------------------- rendering
def render_routes_png(instance: Instance, routes: Routes, title: str = "") -> bytes:
    """A PNG of the routes on the instance's task and robot locations.

    Tasks are grey dots labelled with their ids, robots triangles at their
    start; each robot's route is a polyline from its start through its tasks.
    Only the first two coordinates are drawn; tasks without a location are
    skipped.

    Raises
    ------
    PlotUnavailableError
        If matplotlib (the ``tasking[plot]`` extra) is not installed.
    QueryError
        ``routes.<robot>`` naming an unknown robot or task.
    """
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise PlotUnavailableError(
            "render_routes_png needs matplotlib, the plotting extra: pip install 'tasking[plot]'"
        ) from exc
    rjson = _routes_json(routes)
    tasks = {t.id: t.location for t in instance.tasks}
    robots = {r.id: r.location for r in instance.robots}
    for rid, seq in rjson.items():
        if rid not in robots:
            raise QueryError(f"routes.{rid}", "names no robot of the instance")
        for t in seq:
            if t not in tasks:
                raise QueryError(f"routes.{rid}", f"task {t!r} is not in the instance")
    fig = Figure(figsize=(7.0, 3.5), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    located = [(tid, loc) for tid, loc in tasks.items() if loc is not None]
    if located:
        ax.scatter([p[0] for _, p in located], [p[1] for _, p in located], c="0.55", s=30, zorder=2)
        for tid, p in located:
            ax.annotate(tid, (p[0], p[1]), textcoords="offset points", xytext=(4, 4), fontsize=7)
    colors = [f"C{i % 10}" for i in range(len(instance.robots))]
    for color, robot in zip(colors, instance.robots, strict=True):
        pts = [robot.location, *(tasks[t] for t in rjson.get(robot.id, ()))]
        xy = [p for p in pts if p is not None]
        if len(xy) >= 2:
            xs, ys = [p[0] for p in xy], [p[1] for p in xy]
            ax.plot(xs, ys, "-", color=color, lw=1.5, zorder=1, label=robot.id)
        if robot.location is not None:
            ax.scatter([robot.location[0]], [robot.location[1]], marker="^", s=70, color=color, zorder=3)
            if len(xy) < 2:
                ax.plot([], [], "-", color=color, label=robot.id)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    if title:
        ax.set_title(title, fontsize=9)
    if instance.robots:
        ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


# ---------------------------------------------------------------------------- rules
def _payload_routes(query: Query) -> Mapping[str, Sequence[str]]:
    routes = query.payload.get("routes")
    if not isinstance(routes, Mapping):
        raise QueryError("payload.routes", f"the incumbent query carries no routes (got {routes!r})")
    out: dict[str, Sequence[str]] = {}
    for rid, seq in routes.items():
        if isinstance(seq, str) or not isinstance(seq, Sequence):
            raise QueryError(f"payload.routes.{rid}", f"must be a list of task ids, got {seq!r}")
        out[rid] = tuple(str(t) for t in seq)
    return out


@dataclass(frozen=True)
class GapBelow:
    """AA rule: ``"stop"`` once the incumbent's relative gap is below ``threshold``.

    An unknown gap (no bound yet) continues.
    """

    threshold: float

    def __post_init__(self) -> None:
        t = self.threshold
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t < 0:
            raise QueryError("threshold", f"must be a finite number >= 0, got {t!r}")
        object.__setattr__(self, "threshold", float(t))

    def __call__(self, query: Query) -> AnswerValue:
        """``"stop"`` or ``"continue"`` for an incumbent query."""
        gap = query.payload.get("gap")
        if isinstance(gap, int | float) and not isinstance(gap, bool) and gap < self.threshold:
            return STOP
        return CONTINUE


def stop_when_gap_below(x: float) -> GapBelow:
    """The rule "stop when the gap falls below ``x``" (e.g. ``0.01`` for 1 %)."""
    return GapBelow(x)


def room_clusters(instance: Instance) -> dict[str, int]:
    """Rooms inferred from the task locations: task id -> cluster number.

    Single-linkage clustering (:func:`scipy.cluster.hierarchy.linkage`) cut at
    twice the median nearest-neighbour distance between the task locations:
    tasks on a regular grid inside a room chain together, the corridor
    separates the rooms.  Clusters are numbered 0, 1, ... in the order of
    their first task; tasks without a location are left out.

    Raises
    ------
    QueryError
        ``instance.tasks`` if 2-D and 3-D locations are mixed.
    """
    located = [(t.id, t.location) for t in instance.tasks if t.location is not None]
    if not located:
        return {}
    dims = {len(loc) for _, loc in located}
    if len(dims) > 1:
        raise QueryError("instance.tasks", "task locations mix 2-D and 3-D coordinates")
    if len(located) == 1:
        return {located[0][0]: 0}
    import numpy as np
    from scipy.cluster.hierarchy import fcluster, linkage
    from scipy.spatial import cKDTree

    pts = np.array([loc for _, loc in located], dtype=np.float64)
    dist, _ = cKDTree(pts).query(pts, k=2)
    threshold = 2.0 * float(np.median(dist[:, 1]))
    labels = fcluster(linkage(pts, method="single"), t=threshold, criterion="distance")
    renumber: dict[int, int] = {}
    out: dict[str, int] = {}
    for (tid, _), lab in zip(located, labels, strict=True):
        out[tid] = renumber.setdefault(int(lab), len(renumber))
    return out


def routes_separated(
    clusters: Mapping[str, int], routes: Routes, *, distinct: bool = False, all_robots: bool = False
) -> bool:
    """Whether no robot's route visits two clusters (rooms).

    Every robot with (located) tasks must stay within one cluster, and at
    least one robot must have tasks.  With ``distinct`` no two robots may
    share a cluster either; with ``all_robots`` every robot in ``routes``
    must have tasks (so an early incumbent that plans one task for one robot
    does not count as separated).  Tasks without a cluster are ignored.
    """
    used: list[int] = []
    for seq in routes.values():
        cl = {clusters[t] for t in seq if t in clusters}
        if len(cl) > 1:
            return False
        if cl:
            used.append(next(iter(cl)))
        elif all_robots:
            return False
    if not used:
        return False
    return not distinct or len(set(used)) == len(used)


@dataclass(frozen=True)
class RoomsSeparated:
    """AA rule: ``"stop"`` once no robot's route switches rooms (see :func:`routes_separated`).

    Attributes
    ----------
    clusters : mapping of task id to cluster
        From :func:`room_clusters`.
    distinct : bool
        Also require the robots to be in different rooms.
    all_robots : bool
        Also require every robot to have tasks.
    """

    clusters: Mapping[str, int]
    distinct: bool = False
    all_robots: bool = False

    def __call__(self, query: Query) -> AnswerValue:
        """``"stop"`` or ``"continue"`` for an incumbent query."""
        separated = routes_separated(
            self.clusters, _payload_routes(query), distinct=self.distinct, all_robots=self.all_robots
        )
        return STOP if separated else CONTINUE


def stop_when_rooms_separated(
    instance: Instance, *, distinct: bool = False, all_robots: bool = False
) -> RoomsSeparated:
    """The rule "stop once no robot's route switches rooms", rooms from :func:`room_clusters`.

    See :func:`routes_separated` for ``distinct`` and ``all_robots``.
    """
    return RoomsSeparated(room_clusters(instance), distinct, all_robots)


@dataclass(frozen=True)
class StopWhenAny:
    """AA rule: ``"stop"`` as soon as any of ``rules`` says so."""

    rules: tuple[DecisionFunction, ...]

    def __call__(self, query: Query) -> AnswerValue:
        """``"stop"`` if one rule stops, else ``"continue"``."""
        return STOP if any(r(query) == STOP for r in self.rules) else CONTINUE


def stop_when_any(*rules: DecisionFunction) -> StopWhenAny:
    """Combine rules: stop when any one of them stops."""
    if not rules:
        raise QueryError("rules", "give at least one rule")
    return StopWhenAny(tuple(rules))


# ---------------------------------------------------------------------------- the supervisor
class IncumbentEntry(NamedTuple):
    """One incumbent shown to the supervisor."""

    incumbent: Any
    query: Query
    answer: AnswerValue | None  # None while the query is open (or withdrawn)


class IncumbentSupervisor:
    """Planner callback: every incumbent becomes an AV query; ``"stop"`` on any of them stops the solve.

    Parameters
    ----------
    manager : QueryManager
        Where the queries go (its clock drives ``t_veto``).
    instance : Instance, optional
        Needed only to render PNGs.
    t_veto : float
        Seconds the supervisor has to stop on an incumbent before
        ``continue`` is taken.
    render : bool
        Attach a PNG of the routes to each query (needs ``instance`` and the
        ``tasking[plot]`` extra; checked here, so a missing extra fails before
        the solve rather than inside the solver callback).
    rule : DecisionFunction, optional
        An automated supervision rule; it is registered as the AA function of
        ``solver.incumbent`` and that type is set to AA in the manager's policy.
    title : callable, optional
        ``(incumbent) -> str`` for the PNG title.

    Notes
    -----
    ``__call__`` (from the solver's incumbent callback) and :meth:`poll`
    (from a periodic interrupt hook) return ``True`` once any query asked so
    far was answered ``stop``, also an older one still open when newer
    incumbents arrived.  :attr:`chosen` is then the incumbent whose query was
    answered ``stop`` (the earliest such answer), so the planner returns the
    plan that was shown.  Thread-safe.
    """

    def __init__(
        self,
        manager: QueryManager,
        instance: Instance | None = None,
        *,
        t_veto: float = 10.0,
        render: bool = False,
        rule: DecisionFunction | None = None,
        title: Callable[[Any], str] | None = None,
    ) -> None:
        if not isinstance(manager, QueryManager):
            raise QueryError("manager", f"must be a QueryManager, got {type(manager).__name__}")
        if (
            isinstance(t_veto, bool)
            or not isinstance(t_veto, int | float)
            or not (math.isfinite(t_veto) and t_veto >= 0)
        ):
            raise QueryError("t_veto", f"must be a finite number >= 0, got {t_veto!r}")
        if render and instance is None:
            raise QueryError("instance", "is needed to render PNGs")
        if render and importlib.util.find_spec("matplotlib") is None:
            raise PlotUnavailableError("rendering incumbents needs matplotlib: pip install 'tasking[plot]'")
        self.manager = manager
        self.instance = instance
        self.t_veto = float(t_veto)
        self.render = bool(render)
        self.title = title
        if rule is not None:
            manager.set_algorithm(INCUMBENT_TYPE, rule)
            manager.policy.set_type(INCUMBENT_TYPE, Mode.AA)
        self._lock = threading.RLock()
        self._entries: list[tuple[Any, QueryHandle]] = []
        self._chosen: tuple[Any, QueryHandle] | None = None

    def __call__(self, inc: IncumbentLike) -> bool:
        """Raise the AV query of ``inc``; ``True`` if any query so far was answered ``stop``."""
        if self.stopped:
            return True
        png = None
        if self.render:
            assert self.instance is not None
            text = self.title(inc) if self.title is not None else _default_title(inc)
            png = render_routes_png(self.instance, inc.routes, text)
        q = incumbent_query(
            inc.routes, inc.objective, inc.gap, inc.elapsed, png, self.t_veto, bound=inc.bound
        )
        handle = self.manager.ask(q)  # never under our lock: subscribers may call poll()
        with self._lock:
            self._entries.append((inc, handle))
        return self._check()

    def poll(self) -> bool:
        """Between incumbents: ``True`` once any incumbent query was answered ``stop``."""
        return self._check()

    def on_interrupt_poll(self) -> bool:
        """Alias of :meth:`poll` for a backend's periodic interrupt hook."""
        return self._check()

    def _check(self) -> bool:
        with self._lock:
            if self._chosen is not None:
                return True
            entries = list(self._entries)
        self.manager.poll()
        stops = []
        for inc, h in entries:
            d = h.decision
            if d is not None and d.answer == STOP:
                stops.append((d.answered_at, h.id, inc, h))
        with self._lock:
            if self._chosen is None and stops:
                _, _, inc, h = min(stops, key=lambda s: (s[0], s[1]))
                self._chosen = (inc, h)
            return self._chosen is not None

    @property
    def stopped(self) -> bool:
        """Whether a stop was answered (as of the last check)."""
        with self._lock:
            return self._chosen is not None

    @property
    def chosen(self) -> Any:
        """The incumbent whose query was answered ``stop``, or ``None``."""
        with self._lock:
            return self._chosen[0] if self._chosen is not None else None

    @property
    def chosen_query(self) -> Query | None:
        """The query of :attr:`chosen`."""
        with self._lock:
            return self._chosen[1].query if self._chosen is not None else None

    @property
    def history(self) -> tuple[IncumbentEntry, ...]:
        """``(incumbent, query, answer)`` per incumbent, oldest first; answer ``None`` while open."""
        with self._lock:
            entries = list(self._entries)
        out = []
        for inc, h in entries:
            d = h.decision
            out.append(IncumbentEntry(inc, h.query, d.answer if d is not None else None))
        return tuple(out)

    def pending(self) -> tuple[QueryHandle, ...]:
        """The handles of incumbent queries still open."""
        with self._lock:
            return tuple(h for _, h in self._entries if not h.done())

    def close(self) -> int:
        """Withdraw the queries still open (call after the solve); returns how many were withdrawn."""
        self._check()
        n = 0
        for h in self.pending():
            try:
                self.manager.withdraw(h.id)
            except QueryClosedError:  # answered meanwhile
                continue
            n += 1
        return n


def _default_title(inc: IncumbentLike) -> str:
    g = _finite_or_none(inc.gap, "gap")
    return f"t = {inc.elapsed:.1f} s, objective {inc.objective:g}, gap {_gap_text(g)}"
