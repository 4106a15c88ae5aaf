"""The decision log: every answered query, veto rates and mode promotions (thesis 5.1.2).

Each :class:`Decision` records the state snapshot at the time of the
query, the options, the suggestion, the answer, who answered it and when.
From these the log reports, per query type, how often the supervisor
rejected the suggestion, and :meth:`DecisionLog.promotion` proposes a mode
change following 5.1.2: a type starts in SD or AC, its decisions serve as
samples; with a low rejection rate it moves to AV as a test phase, where the
vetoes measure the algorithm, and then to AA; a high rejection rate moves it
back (AV -> AC -> SD).

**Rated decisions.** Only decisions that carry supervisor feedback on a
suggestion count: mode SD, AC or AV, a known suggestion, answered by the
supervisor or (AV) by the timeout.  A decision *rejects* the suggestion if
it was vetoed or the supervisor chose a different answer; an AV timeout or a
confirmation accepts it.  ``veto_rate = rejections / rated``.
"""

from __future__ import annotations

import enum
import json
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from tasking.jsonfile import read_json
from tasking.queries.errors import QueryError
from tasking.queries.modes import Mode
from tasking.queries.query import (
    AnswerValue,
    JsonValue,
    Options,
    freeze_json,
    options_from_dict,
    options_to_dict,
    thaw_json,
)

__all__ = ["AnsweredBy", "Decision", "DecisionLog", "Promotion", "TypeStats"]


class AnsweredBy(enum.Enum):
    """Who gave the answer."""

    SUPERVISOR = "supervisor"
    TIMEOUT = "timeout"  # AV: no veto within t_veto
    DEFAULT = "default"  # AD
    RANDOM = "random"  # AR
    ALGORITHM = "algorithm"  # AA
    WITHDRAWN = "withdrawn"  # the querist withdrew the query unanswered

    @classmethod
    def parse(cls, value: Any, name: str = "answered_by") -> AnsweredBy:
        """From its value (or an AnsweredBy)."""
        if isinstance(value, AnsweredBy):
            return value
        for a in cls:
            if value == a.value:
                return a
        raise QueryError(name, f"must be one of {', '.join(a.value for a in cls)}; got {value!r}")


@dataclass(frozen=True)
class Decision:
    """One answered (or withdrawn) query.

    Attributes
    ----------
    query_id : int
    query_type : str
    mode : Mode
        The mode the query was asked in.
    description : str
    options : tuple of str or NumericRange
    suggestion : str or number or None
        The suggestion the manager used (the query's, else its algorithm's,
        else the default for AC/AV).
    answer : str or number or None
        ``None`` only for a withdrawn query.
    answered_by : AnsweredBy
    asked_at, answered_at : float
        Clock times; an AV timeout is answered at its deadline.
    state : mapping
        The state snapshot taken when the query was asked.
    vetoed : bool
        The supervisor vetoed the suggestion (AV/AC).
    confirmed : bool
        The supervisor confirmed the suggestion.
    tags : tuple of str
    robot : str
    """

    query_id: int
    query_type: str
    mode: Mode
    description: str
    options: Options
    suggestion: AnswerValue | None
    answer: AnswerValue | None
    answered_by: AnsweredBy
    asked_at: float
    answered_at: float
    state: Mapping[str, JsonValue] = field(default_factory=lambda: MappingProxyType({}))
    vetoed: bool = False
    confirmed: bool = False
    tags: tuple[str, ...] = ()
    robot: str = "team"

    def __post_init__(self) -> None:
        object.__setattr__(self, "mode", Mode.parse(self.mode, "mode"))
        object.__setattr__(self, "answered_by", AnsweredBy.parse(self.answered_by))
        object.__setattr__(self, "state", freeze_json(self.state, "state"))
        object.__setattr__(self, "tags", tuple(self.tags))

    @property
    def delay(self) -> float:
        """Seconds from asking to answering."""
        return self.answered_at - self.asked_at

    @property
    def overridden(self) -> bool:
        """The supervisor chose another answer than the suggestion without a veto (SD/AC)."""
        return (
            self.answered_by is AnsweredBy.SUPERVISOR
            and not self.vetoed
            and self.suggestion is not None
            and self.answer != self.suggestion
        )

    @property
    def rated(self) -> bool:
        """Whether the decision carries supervisor feedback on a suggestion (see the module docstring)."""
        return (
            self.mode.supervised
            and self.suggestion is not None
            and self.answered_by in (AnsweredBy.SUPERVISOR, AnsweredBy.TIMEOUT)
        )

    @property
    def rejected(self) -> bool:
        """The supervisor vetoed or overrode the suggestion."""
        return self.rated and (self.vetoed or self.overridden)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object."""
        d: dict[str, Any] = {
            "query_id": self.query_id,
            "query_type": self.query_type,
            "mode": self.mode.value,
            "description": self.description,
            "options": options_to_dict(self.options),
            "suggestion": self.suggestion,
            "answer": self.answer,
            "answered_by": self.answered_by.value,
            "asked_at": self.asked_at,
            "answered_at": self.answered_at,
            "vetoed": self.vetoed,
            "confirmed": self.confirmed,
            "state": thaw_json(self.state),
            "robot": self.robot,
        }
        if self.tags:
            d["tags"] = list(self.tags)
        return d

    @classmethod
    def from_dict(cls, obj: Any, where: str = "decision") -> Decision:
        """Parse :meth:`to_dict` output; errors name the field (``decisions[3].mode``)."""
        if not isinstance(obj, Mapping):
            raise QueryError(where, f"must be a JSON object, got {type(obj).__name__}")
        required = ("query_id", "query_type", "mode", "description", "options", "answered_by")
        for req in (*required, "asked_at", "answered_at"):
            if req not in obj:
                raise QueryError(f"{where}.{req}", "is required")
        try:
            return cls(
                query_id=obj["query_id"],
                query_type=obj["query_type"],
                mode=Mode.parse(obj["mode"]),
                description=obj["description"],
                options=options_from_dict(obj["options"]),
                suggestion=obj.get("suggestion"),
                answer=obj.get("answer"),
                answered_by=AnsweredBy.parse(obj["answered_by"]),
                asked_at=float(obj["asked_at"]),
                answered_at=float(obj["answered_at"]),
                state=obj.get("state", {}),
                vetoed=bool(obj.get("vetoed", False)),
                confirmed=bool(obj.get("confirmed", False)),
                tags=tuple(obj.get("tags", ())),
                robot=obj.get("robot", "team"),
            )
        except QueryError as exc:
            raise QueryError(f"{where}.{exc.field}", exc.problem) from None


@dataclass(frozen=True)
class TypeStats:
    """Counts for one query type.

    Attributes
    ----------
    query_type : str
    decisions : int
        All recorded decisions (withdrawn ones included).
    by : dict of str to int
        Decisions per :class:`AnsweredBy` value.
    by_mode : dict of str to int
        Decisions per mode.
    rated, vetoes, overrides, confirmations, timeouts, withdrawn : int
    veto_rate : float or None
        ``(vetoes + overrides) / rated`` among rated decisions; ``None`` if none.
    """

    query_type: str
    decisions: int
    by: dict[str, int]
    by_mode: dict[str, int]
    rated: int
    vetoes: int
    overrides: int
    confirmations: int
    timeouts: int
    withdrawn: int
    veto_rate: float | None

    def to_dict(self) -> dict[str, Any]:
        """The JSON object."""
        return {
            "decisions": self.decisions,
            "by": dict(self.by),
            "by_mode": dict(self.by_mode),
            "rated": self.rated,
            "vetoes": self.vetoes,
            "overrides": self.overrides,
            "confirmations": self.confirmations,
            "timeouts": self.timeouts,
            "withdrawn": self.withdrawn,
            "veto_rate": self.veto_rate,
        }


@dataclass(frozen=True)
class Promotion:
    """A proposed mode change for a query type.

    Attributes
    ----------
    query_type : str
    current : Mode
    suggested : Mode
        Equal to ``current`` when no change is proposed.
    veto_rate : float or None
        Over the rated decisions considered.
    decisions : int
        How many rated decisions in the current mode were considered.
    reason : str
    """

    query_type: str
    current: Mode
    suggested: Mode
    veto_rate: float | None
    decisions: int
    reason: str

    @property
    def changes(self) -> bool:
        """Whether a different mode is proposed."""
        return self.suggested is not self.current


_UP = {Mode.SD: Mode.AV, Mode.AC: Mode.AV, Mode.AV: Mode.AA}
_DOWN = {Mode.AV: Mode.AC, Mode.AC: Mode.SD}


class DecisionLog:
    """Thread-safe, in-memory record of decisions with statistics and JSON export.

    Parameters
    ----------
    decisions : sequence of Decision, optional
        Initial content (e.g. loaded from a file).
    """

    def __init__(self, decisions: Sequence[Decision] = ()) -> None:
        self._lock = threading.Lock()
        self._items: list[Decision] = []
        for i, d in enumerate(decisions):
            if not isinstance(d, Decision):
                raise QueryError(f"decisions[{i}]", f"must be a Decision, got {type(d).__name__}")
            self._items.append(d)

    def record(self, decision: Decision) -> None:
        """Append ``decision``."""
        if not isinstance(decision, Decision):
            raise QueryError("decision", f"must be a Decision, got {type(decision).__name__}")
        with self._lock:
            self._items.append(decision)

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)

    def decisions(self, query_type: str | None = None) -> tuple[Decision, ...]:
        """All decisions in recording order, or those of ``query_type``."""
        with self._lock:
            items = tuple(self._items)
        return items if query_type is None else tuple(d for d in items if d.query_type == query_type)

    def query_types(self) -> tuple[str, ...]:
        """The types with decisions, in order of first appearance."""
        return tuple(dict.fromkeys(d.query_type for d in self.decisions()))

    def stats(self, query_type: str) -> TypeStats:
        """The counts of ``query_type``."""
        ds = self.decisions(query_type)
        by: dict[str, int] = {}
        by_mode: dict[str, int] = {}
        for d in ds:
            by[d.answered_by.value] = by.get(d.answered_by.value, 0) + 1
            by_mode[d.mode.value] = by_mode.get(d.mode.value, 0) + 1
        rated = [d for d in ds if d.rated]
        vetoes = sum(1 for d in rated if d.vetoed)
        overrides = sum(1 for d in rated if d.overridden)
        return TypeStats(
            query_type=query_type,
            decisions=len(ds),
            by=by,
            by_mode=by_mode,
            rated=len(rated),
            vetoes=vetoes,
            overrides=overrides,
            confirmations=sum(1 for d in ds if d.confirmed),
            timeouts=by.get(AnsweredBy.TIMEOUT.value, 0),
            withdrawn=by.get(AnsweredBy.WITHDRAWN.value, 0),
            veto_rate=(vetoes + overrides) / len(rated) if rated else None,
        )

    def veto_rate(self, query_type: str) -> float | None:
        """Share of rated decisions of ``query_type`` that rejected the suggestion (``None``: none rated)."""
        return self.stats(query_type).veto_rate

    def veto_rates(self) -> dict[str, float | None]:
        """:meth:`veto_rate` of every type with decisions."""
        return {t: self.veto_rate(t) for t in self.query_types()}

    def promotion(
        self,
        query_type: str,
        current: Mode | str | None = None,
        *,
        min_decisions: int = 20,
        promote_below: float = 0.1,
        demote_above: float = 0.3,
        window: int | None = None,
    ) -> Promotion:
        """Propose a mode for ``query_type`` from its veto rate (thesis 5.1.2).

        Only the rated decisions taken in the ``current`` mode count (the last
        ``window`` of them if given). With at least ``min_decisions`` of them:
        a rate ``< promote_below`` proposes SD/AC -> AV and AV -> AA; a rate
        ``> demote_above`` proposes AV -> AC and AC -> SD. AD, AR and AA have
        no supervisor feedback and stay.

        Parameters
        ----------
        query_type : str
        current : Mode, optional
            The type's mode now; the mode of its last decision if omitted.
        min_decisions : int
            N, the number of rated decisions needed (>= 1).
        promote_below, demote_above : float
            Thresholds in [0, 1], ``promote_below <= demote_above``.
        window : int, optional
            Consider only the most recent ``window`` rated decisions (>= min_decisions).

        Raises
        ------
        QueryError
            ``current`` if omitted and the type has no decisions; a bad parameter by name.
        """
        if isinstance(min_decisions, bool) or not isinstance(min_decisions, int) or min_decisions < 1:
            raise QueryError("min_decisions", f"must be an integer >= 1, got {min_decisions!r}")
        for name, v in (("promote_below", promote_below), ("demote_above", demote_above)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0.0 <= v <= 1.0:
                raise QueryError(name, f"must be a number in [0, 1], got {v!r}")
        if promote_below > demote_above:
            raise QueryError(
                "promote_below", f"must be <= demote_above ({demote_above:g}), got {promote_below:g}"
            )
        if window is not None and (
            isinstance(window, bool) or not isinstance(window, int) or window < min_decisions
        ):
            raise QueryError("window", f"must be an integer >= min_decisions ({min_decisions}), got {window}")
        ds = self.decisions(query_type)
        if current is None:
            if not ds:
                raise QueryError("current", f"no decisions of {query_type!r} recorded; give the current mode")
            mode = ds[-1].mode
        else:
            mode = Mode.parse(current, "current")
        if not mode.supervised:
            return Promotion(query_type, mode, mode, None, 0, f"{mode.value} gives no supervisor feedback")
        rated = [d for d in ds if d.rated and d.mode is mode]
        if window is not None:
            rated = rated[-window:]
        n = len(rated)
        rate = sum(1 for d in rated if d.rejected) / n if n else None
        if n < min_decisions or rate is None:
            return Promotion(
                query_type, mode, mode, rate, n, f"{n} of {min_decisions} rated decisions in {mode.value}"
            )
        if rate < promote_below and mode in _UP:
            why = f"veto rate {rate:.0%} < {promote_below:.0%} over {n} decisions"
            return Promotion(query_type, mode, _UP[mode], rate, n, why)
        if rate > demote_above and mode in _DOWN:
            why = f"veto rate {rate:.0%} > {demote_above:.0%} over {n} decisions"
            return Promotion(query_type, mode, _DOWN[mode], rate, n, why)
        return Promotion(query_type, mode, mode, rate, n, f"veto rate {rate:.0%} over {n} decisions: keep")

    # -- export ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """``{"decisions": [...], "stats": {type: {...}}}``."""
        return {
            "decisions": [d.to_dict() for d in self.decisions()],
            "stats": {t: self.stats(t).to_dict() for t in self.query_types()},
        }

    def to_json(self, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text."""
        return json.dumps(self.to_dict(), indent=indent, ensure_ascii=False)

    def save(self, path: str | Path) -> None:
        """Write :meth:`to_json` to ``path``."""
        Path(path).write_text(self.to_json() + "\n", encoding="utf-8")

    @classmethod
    def from_dict(cls, obj: Any) -> DecisionLog:
        """Parse :meth:`to_dict` output (the ``stats`` are recomputed, not read)."""
        if not isinstance(obj, Mapping):
            raise QueryError("log", f"must be a JSON object, got {type(obj).__name__}")
        raw = obj.get("decisions", [])
        if isinstance(raw, str) or not isinstance(raw, Sequence):
            raise QueryError("decisions", "must be a list")
        return cls([Decision.from_dict(d, f"decisions[{i}]") for i, d in enumerate(raw)])

    @classmethod
    def load(cls, path: str | Path) -> DecisionLog:
        """Read a file written by :meth:`save`."""
        p = Path(path)
        data = read_json(p, QueryError)
        try:
            return cls.from_dict(data)
        except QueryError as exc:
            raise QueryError(f"{p}: {exc.field}", exc.problem) from None
