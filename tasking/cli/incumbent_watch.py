"""Incumbent handling for ``tasking solve``: write, stop by rule, or ask the user.

- ``--incumbents DIR`` writes every incumbent as ``incumbent_NNN.json`` (time,
  objective, bound, gap, routes) and ``incumbent_NNN.png`` (its routes; needs
  the ``plot`` extra).
- ``--stop-when RULE`` answers each incumbent's AV query by a built-in rule of
  an automated supervision agent (thesis 5.4): ``gap<X`` (X a fraction or a
  percentage, e.g. ``gap<0.01`` or ``gap<1%``) or ``rooms-separated`` (every
  robot has tasks and no route visits two rooms).
- ``--supervise`` shows each incumbent as it arrives and reads ``stop`` or
  ``continue`` from standard input; ``stop`` stops on the newest incumbent
  shown (or on the first one, if typed before any arrives); an unanswered
  query is continued after ``t_veto`` (7.4.3: the default answer is
  "continue").
"""

from __future__ import annotations

import importlib.util
import json
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from tasking.errors import InputError
from tasking.instance import Instance
from tasking.planning.milp import PlanIncumbent
from tasking.queries import (
    CONTINUE,
    STOP,
    IncumbentSupervisor,
    QueryManager,
    SystemClock,
    stop_when_gap_below,
    stop_when_rooms_separated,
)
from tasking.queries.incumbent import PlotUnavailableError
from tasking.queries.manager import PendingQuery

__all__ = ["IncumbentWriter", "SolveWatch", "build_watch", "parse_rule"]


def parse_rule(text: str, instance: Instance) -> Callable[[Any], Any]:
    """The decision function of a built-in rule (see the module docstring).

    Raises
    ------
    InputError
        Naming the rule when it is not one of the built-ins.
    """
    t = text.strip().replace(" ", "")
    if t == "rooms-separated":
        return stop_when_rooms_separated(instance, all_robots=True)
    if t.startswith("gap<"):
        raw = t[4:]
        try:
            x = float(raw[:-1]) / 100.0 if raw.endswith("%") else float(raw)
        except ValueError:
            raise InputError(f"--stop-when {text!r}: expected gap<X with a number X") from None
        if not (0 <= x < 1) or math.isnan(x):
            raise InputError(f"--stop-when {text!r}: the gap must be in [0, 1)")
        return stop_when_gap_below(x)
    raise InputError(f"--stop-when {text!r}: unknown rule; use gap<X or rooms-separated")


@dataclass
class IncumbentWriter:
    """Write each incumbent as JSON and PNG into ``directory``."""

    directory: Path
    instance: Instance
    count: int = 0

    def __post_init__(self) -> None:
        if importlib.util.find_spec("matplotlib") is None:
            raise PlotUnavailableError(
                "--incumbents writes PNG renderings, which need matplotlib: pip install 'tasking[plot]'"
            )
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(
                f"--incumbents {self.directory}: cannot be created ({exc.strerror or exc})"
            ) from None

    def __call__(self, inc: PlanIncumbent) -> None:
        """Write ``inc``."""
        from tasking.queries import render_routes_png

        self.count += 1
        stem = self.directory / f"incumbent_{self.count:03d}"

        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        data = {
            "index": self.count,
            "elapsed": inc.elapsed,
            "objective": num(inc.objective),
            "bound": num(inc.bound),
            "gap": num(inc.gap),
            "routes": {r: list(t) for r, t in inc.routes.items()},
        }
        stem.with_suffix(".json").write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
        title = f"#{self.count}  t = {inc.elapsed:.2f} s  objective {inc.objective:.6g}"
        stem.with_suffix(".png").write_bytes(render_routes_png(self.instance, inc.routes, title))


@dataclass
class SolveWatch:
    """The planner callback that combines writer, rule and interactive supervisor.

    It forwards ``poll`` and ``chosen`` of its :class:`IncumbentSupervisor`,
    which is what the planner uses to stop between incumbents and to return
    the incumbent that was stopped on.
    """

    writer: IncumbentWriter | None = None
    supervisor: IncumbentSupervisor | None = None
    seen: list[PlanIncumbent] = field(default_factory=list)

    def __call__(self, inc: PlanIncumbent) -> bool:
        """Handle one incumbent; ``True`` to stop."""
        self.seen.append(inc)
        if self.writer is not None:
            self.writer(inc)
        return bool(self.supervisor(inc)) if self.supervisor is not None else False

    def poll(self) -> bool:
        """Tell, between incumbents, whether to stop now."""
        return self.supervisor.poll() if self.supervisor is not None else False

    @property
    def chosen(self) -> Any:
        """The incumbent stopped on, if any."""
        return self.supervisor.chosen if self.supervisor is not None else None


def build_watch(
    instance: Instance,
    *,
    incumbents: Path | None,
    stop_when: str | None,
    supervise: bool,
    t_veto: float,
    show: IO[str],
    answers: IO[str] | None,
) -> tuple[SolveWatch | None, Callable[[], None]]:
    """Assemble the callback for the CLI flags; returns it and a cleanup function."""
    writer = IncumbentWriter(incumbents, instance) if incumbents is not None else None
    rule = parse_rule(stop_when, instance) if stop_when else None
    supervisor = None
    cleanup: list[Callable[[], None]] = []
    if rule is not None or supervise:
        manager = QueryManager(clock=SystemClock(), t_veto=t_veto)
        supervisor = IncumbentSupervisor(manager, instance, t_veto=t_veto, rule=rule)
        if supervise:
            cleanup.append(_interactive(manager, show, answers))
        sup = supervisor
        cleanup.append(lambda: None if sup.close() is None else None)
    if writer is None and supervisor is None:
        return None, lambda: None

    def run_cleanup() -> None:
        for f in cleanup:
            f()

    return SolveWatch(writer, supervisor), run_cleanup


def _interactive(manager: QueryManager, show: IO[str], answers: IO[str] | None) -> Callable[[], None]:
    """Print each incumbent query and answer it from ``answers`` lines in a thread."""
    state: dict[str, Any] = {"latest": None, "stop_next": False}
    lock = threading.Lock()

    def presented(p: PendingQuery) -> None:
        payload = p.query.payload
        print(
            f"incumbent {p.id}: t = {payload.get('elapsed', 0):.2f} s, objective {payload.get('objective')}, "
            f"gap {payload.get('gap')}; routes {payload.get('routes')} -- type stop or continue",
            file=show,
            flush=True,
        )
        with lock:
            state["latest"] = p.id
            stop_now = state["stop_next"]
            state["stop_next"] = False
        if stop_now:
            _answer(manager, p.id, STOP)

    unsubscribe = manager.subscribe_presented(presented)

    def reader() -> None:
        assert answers is not None
        for line in answers:
            word = line.strip().lower()
            with lock:
                latest = state["latest"]
                if word == STOP and latest is None:
                    state["stop_next"] = True
                    continue
            if word in (STOP, CONTINUE) and latest is not None:
                _answer(manager, latest, word)
            elif word:
                print(f"type '{STOP}' or '{CONTINUE}', not {word!r}", file=show, flush=True)

    if answers is not None:
        threading.Thread(target=reader, name="tasking-supervise", daemon=True).start()

    def stop() -> None:
        unsubscribe()

    return stop


def _answer(manager: QueryManager, query_id: int, word: str) -> None:
    from tasking.queries import QueryError

    try:
        if word == CONTINUE:
            manager.confirm(query_id)
        else:
            manager.answer(query_id, word)
    except QueryError:  # answered by timeout or withdrawn meanwhile
        pass
