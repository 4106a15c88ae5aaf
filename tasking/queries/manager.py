"""The query manager (thesis 5.1.2, Figure 5.1).

A querist (a robot's control software, the solver thread) calls
:meth:`QueryManager.ask` and gets a :class:`QueryHandle`, a future it can
poll (:meth:`~QueryHandle.done`, :meth:`~QueryHandle.answer`) or wait on
(:meth:`~QueryHandle.wait`).  The manager picks the query's mode from its
:class:`~tasking.queries.modes.ModePolicy` and answers autonomously or
hands the query to the supervisor, whose thread calls :meth:`~QueryManager.answer`,
:meth:`~QueryManager.confirm` or :meth:`~QueryManager.veto`.

Semantics per mode
------------------
``AD``
    Answered at once with the query's suggestion, else its first option,
    else the lower bound of its numeric range (:meth:`Query.default_answer`).
``AR``
    Answered at once with a uniformly random option (or a uniform value in
    the range; an integer range draws whole numbers) from the manager's
    seeded :class:`numpy.random.Generator`.
``AA``
    Answered at once by the decision function ``(Query) -> answer``
    registered for the query's type or one of its tags
    (:meth:`~QueryManager.set_algorithm`, same lookup order as the modes,
    then the manager's default function); no function is an error.
``SD``
    Waits for :meth:`~QueryManager.answer`.  No suggestion is shown;
    :meth:`confirm` and :meth:`veto` are refused.
``AC``
    A suggestion is highlighted: the query's own, else the registered
    decision function's, else the default answer.  Nothing happens until the
    supervisor confirms it or answers another option (an *override*);
    ``veto`` rejects it as in AV, except that there is no deadline.
``AV``
    As AC, and the suggestion is taken automatically (answered by
    ``timeout``) once ``t_veto`` has passed without a veto — the query's
    ``t_veto``, else the manager's.  Deadlines are processed by
    :meth:`~QueryManager.poll` at ``clock.now()`` (every ask, supervisor action
    and handle check polls first, so a veto that arrives after the deadline
    fails with :class:`~tasking.queries.errors.QueryClosedError`); the
    answer time is the deadline itself.  ``veto(id, alternative)`` answers
    ``alternative``; ``veto(id)`` of a query with exactly two options answers
    the other one; otherwise the query becomes supervisor-decided (SD, no
    deadline) and waits for :meth:`~QueryManager.answer`.  An ``answer`` that
    differs from the suggestion counts as a veto.

Every answer produces an acknowledgement event (the "nodding" of 5.1.1),
type ``query.answered`` (``query.withdrawn`` for a withdrawn query), kept in
:attr:`~QueryManager.acknowledgements` and delivered to the subscribers;
every decision goes to the :class:`~tasking.queries.log.DecisionLog`.

Threads
-------
All state is guarded by one lock, so the solver thread may ask and poll
while the supervisor's thread answers.  Subscribers and decision functions
are called without the lock held (they may call the manager); events are
delivered one at a time in the order they were produced.  An exception in a
subscriber is kept in :attr:`~QueryManager.errors`, never lost, and does not
undo the answer.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tasking.events.event import Event
from tasking.queries.clock import Clock, SystemClock, is_real_time
from tasking.queries.errors import QueryClosedError, QueryError, QueryPendingError
from tasking.queries.log import AnsweredBy, Decision, DecisionLog
from tasking.queries.modes import Mode, ModePolicy
from tasking.queries.query import AnswerValue, NumericRange, Query, freeze_json

__all__ = [
    "ACK_TYPE",
    "WITHDRAWN_TYPE",
    "DecisionFunction",
    "PendingQuery",
    "QueryHandle",
    "QueryManager",
    "StateProvider",
]

ACK_TYPE = "query.answered"
"""Type of the acknowledgement event of an answer."""
WITHDRAWN_TYPE = "query.withdrawn"
"""Type of the acknowledgement event of a withdrawn query."""

DecisionFunction = Callable[[Query], AnswerValue]
"""An AA decision function: the query in, one of its options out."""
StateProvider = Callable[[Query], Mapping[str, Any]]
"""Returns the state snapshot (JSON values) recorded with a query."""


@dataclass(frozen=True)
class PendingQuery:
    """An open query as the supervisor sees it.

    Attributes
    ----------
    query : Query
        Stamped (``id``, ``time``); its ``suggestion`` is the highlighted one
        (``None`` in SD mode).
    mode : Mode
        The current mode (SD after a veto without alternative).
    deadline : float or None
        AV: when the suggestion is taken automatically.
    vetoed : bool
        The suggestion was vetoed and the supervisor must answer.
    """

    query: Query
    mode: Mode
    deadline: float | None
    vetoed: bool

    @property
    def id(self) -> int:
        """The query id."""
        assert self.query.id is not None
        return self.query.id

    @property
    def suggestion(self) -> AnswerValue | None:
        """The highlighted suggestion (``None`` in SD)."""
        return self.query.suggestion


class _Record:
    """Mutable bookkeeping of one query (guarded by the manager's lock)."""

    __slots__ = (
        "asked_at",
        "asked_mode",
        "deadline",
        "decision",
        "mode",
        "query",
        "state",
        "suggestion",
        "vetoed",
    )

    def __init__(
        self,
        query: Query,
        mode: Mode,
        suggestion: AnswerValue | None,
        asked_at: float,
        deadline: float | None,
        state: Mapping[str, Any],
    ) -> None:
        self.query = query
        self.mode = mode
        self.asked_mode = mode
        self.suggestion = suggestion
        self.asked_at = asked_at
        self.deadline = deadline
        self.state = state
        self.vetoed = False
        self.decision: Decision | None = None

    @property
    def id(self) -> int:
        assert self.query.id is not None
        return self.query.id

    def view(self) -> PendingQuery:
        shown = self.suggestion if self.mode.highlights else None
        return PendingQuery(replace(self.query, suggestion=shown), self.mode, self.deadline, self.vetoed)


class QueryHandle:
    """The querist's future for one query.

    Every method polls the manager first, so AV deadlines that have passed on
    the clock are honoured.
    """

    def __init__(self, manager: QueryManager, record: _Record) -> None:
        self._manager = manager
        self._rec = record

    @property
    def id(self) -> int:
        """The query id."""
        return self._rec.id

    @property
    def query(self) -> Query:
        """The stamped query (``id`` and ``time`` set)."""
        return self._rec.query

    @property
    def mode(self) -> Mode:
        """The mode the query was asked in."""
        return self._rec.asked_mode

    @property
    def decision(self) -> Decision | None:
        """The decision record once answered (or withdrawn), else ``None``."""
        self._manager.poll()
        with self._manager._cond:
            return self._rec.decision

    def done(self) -> bool:
        """Whether the query is answered (or withdrawn)."""
        return self.decision is not None

    @property
    def withdrawn(self) -> bool:
        """Whether the querist withdrew the query unanswered."""
        d = self.decision
        return d is not None and d.answered_by is AnsweredBy.WITHDRAWN

    def answer(self) -> AnswerValue:
        """The answer.

        Raises
        ------
        QueryPendingError
            ``answer`` while the query is open.
        QueryClosedError
            ``answer`` if it was withdrawn.
        """
        d = self.decision
        if d is None:
            raise QueryPendingError("answer", f"query {self.id} ({self.query.type}) is still open")
        if d.answer is None:
            raise QueryClosedError("answer", f"query {self.id} was withdrawn unanswered")
        return d.answer

    def wait(self, timeout: float | None = None) -> AnswerValue | None:
        """The answer, waiting up to ``timeout`` seconds of the manager's clock.

        With a real-time clock (:class:`~tasking.queries.clock.SystemClock`)
        this blocks until the answer arrives, an AV deadline answers it, or
        the timeout passes (``None``: no limit).  With a simulated clock
        (:class:`~tasking.queries.clock.FakeClock`) it never blocks: it polls
        once, advances nothing, and returns the answer or ``None``.

        Returns
        -------
        str or number or None
            ``None`` if still open after the timeout, or withdrawn.
        """
        m = self._manager
        if timeout is not None and (
            isinstance(timeout, bool) or not isinstance(timeout, int | float) or not timeout >= 0
        ):
            raise QueryError("timeout", f"must be a number >= 0 or None, got {timeout!r}")
        start = m.clock.now()
        while True:
            m.poll()
            with m._cond:
                d = self._rec.decision
                if d is not None:
                    return d.answer
                if not is_real_time(m.clock):
                    return None
                now = m.clock.now()
                steps: list[float] = []
                if timeout is not None:
                    remaining = start + float(timeout) - now
                    if remaining <= 0:
                        return None
                    steps.append(remaining)
                nxt = m._next_deadline_locked()
                if nxt is not None:
                    steps.append(max(nxt - now, 0.0))
                m._cond.wait(min(steps) if steps else None)

    def __repr__(self) -> str:
        d = self._rec.decision
        state = "open" if d is None else f"{d.answered_by.value}: {d.answer!r}"
        return f"QueryHandle(id={self.id}, type={self.query.type!r}, mode={self.mode.value}, {state})"


def _as_rng(rng: np.random.Generator | int | None) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None:
        return np.random.default_rng()
    if isinstance(rng, bool) or not isinstance(rng, int) or rng < 0:
        raise QueryError("rng", f"must be a numpy Generator or a seed >= 0, got {rng!r}")
    return np.random.default_rng(rng)


def _t_veto(value: Any, name: str = "t_veto") -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        raise QueryError(name, f"must be a finite number >= 0, got {value!r}")
    return float(value)


class QueryManager:
    """Collects queries, answers them according to their mode, and records the decisions.

    Parameters
    ----------
    policy : ModePolicy, optional
        Modes per type/tag; a fresh policy (default SD) if omitted.
    clock : Clock, optional
        Time source; :class:`~tasking.queries.clock.SystemClock` if omitted.
    t_veto : float
        Default seconds to veto an AV query (a query's own ``t_veto`` wins).
    rng : numpy Generator or int, optional
        The generator for AR, or its seed; unseeded if omitted.
    log : DecisionLog, optional
        Where decisions go; a fresh log if omitted.
    state : callable, optional
        ``(Query) -> mapping`` giving the state snapshot recorded with each
        query (robots, environment); the query's payload if omitted.
    algorithms : mapping of str to DecisionFunction, optional
        AA decision functions per query type or tag.
    default_algorithm : DecisionFunction, optional
        Used when no type or tag has a function.
    """

    def __init__(
        self,
        policy: ModePolicy | None = None,
        *,
        clock: Clock | None = None,
        t_veto: float = 10.0,
        rng: np.random.Generator | int | None = None,
        log: DecisionLog | None = None,
        state: StateProvider | None = None,
        algorithms: Mapping[str, DecisionFunction] | None = None,
        default_algorithm: DecisionFunction | None = None,
    ) -> None:
        self.policy = policy if policy is not None else ModePolicy()
        self.clock: Clock = clock if clock is not None else SystemClock()
        self._t_veto = _t_veto(t_veto)
        self._rng = _as_rng(rng)
        self.log = log if log is not None else DecisionLog()
        self._state = state
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._deliver = threading.RLock()
        self._next_id = 1
        self._records: dict[int, _Record] = {}
        self._open: dict[int, _Record] = {}
        self._algorithms: dict[str, DecisionFunction] = {}
        self._default_algorithm = default_algorithm
        self._ack_subs: list[Callable[[Event], None]] = []
        self._presented_subs: list[Callable[[PendingQuery], None]] = []
        self._outbox: deque[tuple[str, Any]] = deque()
        self._acks: list[Event] = []
        self._errors: list[tuple[Any, Exception]] = []
        for key, fn in (algorithms or {}).items():
            self.set_algorithm(key, fn)

    # -- configuration -------------------------------------------------------------------
    @property
    def t_veto(self) -> float:
        """Default veto time of AV queries (seconds, >= 0)."""
        return self._t_veto

    @t_veto.setter
    def t_veto(self, value: float) -> None:
        self._t_veto = _t_veto(value)

    def set_algorithm(self, key: str, fn: DecisionFunction) -> None:
        """Register the AA decision function for a query type or a tag ``key``."""
        if not isinstance(key, str) or not key.strip() or key != key.strip():
            raise QueryError("key", f"must be a query type or tag, got {key!r}")
        if not callable(fn):
            raise QueryError("fn", f"must be callable (Query) -> answer, got {fn!r}")
        with self._lock:
            self._algorithms[key] = fn

    def remove_algorithm(self, key: str) -> None:
        """Unregister the function of ``key``.

        Raises
        ------
        QueryError
            ``key`` if none is registered.
        """
        with self._lock:
            if key not in self._algorithms:
                raise QueryError("key", f"no decision function registered for {key!r}")
            del self._algorithms[key]

    def algorithm_for(self, query: Query) -> DecisionFunction | None:
        """The decision function for ``query`` (type, tags in mode-lookup order, then the default)."""
        keys = self.policy.keys(query.type, query.tags)
        with self._lock:
            for _kind, key in keys:
                fn = self._algorithms.get(key)
                if fn is not None:
                    return fn
            return self._default_algorithm

    # -- subscriptions -------------------------------------------------------------------
    def subscribe(self, callback: Callable[[Event], None]) -> Callable[[], None]:
        """Call ``callback(event)`` with every acknowledgement event; returns an unsubscribe function."""
        with self._lock:
            self._ack_subs.append(callback)

        def unsubscribe() -> None:
            with self._lock:
                if callback in self._ack_subs:
                    self._ack_subs.remove(callback)

        return unsubscribe

    def subscribe_presented(self, callback: Callable[[PendingQuery], None]) -> Callable[[], None]:
        """Call ``callback(pending)`` when a query goes to the supervisor (SD, AC, AV; SD after a veto)."""
        with self._lock:
            self._presented_subs.append(callback)

        def unsubscribe() -> None:
            with self._lock:
                if callback in self._presented_subs:
                    self._presented_subs.remove(callback)

        return unsubscribe

    @property
    def acknowledgements(self) -> tuple[Event, ...]:
        """Every acknowledgement event so far, in order."""
        with self._lock:
            return tuple(self._acks)

    @property
    def errors(self) -> tuple[tuple[Any, Exception], ...]:
        """``(delivered item, exception)`` for every subscriber that raised."""
        with self._lock:
            return tuple(self._errors)

    # -- the querist's side -----------------------------------------------------------------
    def ask(self, query: Query) -> QueryHandle:
        """Hand ``query`` to the manager.

        Autonomous modes (AD, AR, AA) are answered before this returns; SD,
        AC and AV wait for the supervisor (AV at most ``t_veto``).  In SD, AC
        and AV a query without a suggestion gets one from the registered
        decision function, if any (recorded in the log; highlighted in AC/AV).
        The state snapshot is taken now.

        Raises
        ------
        QueryError
            ``query`` if it is not a Query; ``algorithm`` in AA mode without a
            decision function; ``answer`` if the function's answer is not an option.
        """
        if not isinstance(query, Query):
            raise QueryError("query", f"must be a Query, got {type(query).__name__}")
        choice = self.policy.choice_for(query)
        mode = choice.mode
        with self._lock:
            self._poll_locked()
            qid = self._next_id
            self._next_id += 1
            now = self.clock.now()
        stamped = replace(query, id=qid, time=query.time if query.time is not None else now)
        self._flush()
        fn = self.algorithm_for(stamped)
        value: AnswerValue | None = None
        by: AnsweredBy | None = None
        suggestion: AnswerValue | None = stamped.suggestion
        if mode is Mode.AD:
            value, by = stamped.default_answer(), AnsweredBy.DEFAULT
        elif mode is Mode.AR:
            value, by = self._random(stamped), AnsweredBy.RANDOM
        elif mode is Mode.AA:
            if fn is None:
                raise QueryError(
                    "algorithm",
                    f"{stamped.type!r} is in AA mode but no decision function is registered "
                    f"for it or its tags (QueryManager.set_algorithm)",
                )
            value, by = self._call(fn, stamped), AnsweredBy.ALGORITHM
        elif suggestion is None and fn is not None:
            suggestion = self._call(fn, stamped)
        if suggestion is None and mode.highlights:
            suggestion = stamped.default_answer()
        state = freeze_json(self._snapshot(stamped), "state")  # checked now, not at the deadline
        assert isinstance(state, Mapping)
        deadline = None
        if mode is Mode.AV:
            deadline = now + (stamped.t_veto if stamped.t_veto is not None else self._t_veto)
        rec = _Record(stamped, mode, suggestion, now, deadline, state)
        with self._lock:
            self._records[qid] = rec
            if value is not None and by is not None:
                self._resolve_locked(rec, value, by, now)
            else:
                self._open[qid] = rec
                self._outbox.append(("presented", rec.view()))
                self._poll_locked()
        self._flush()
        return QueryHandle(self, rec)

    def poll(self) -> tuple[Decision, ...]:
        """Answer the AV queries whose deadline has passed at ``clock.now()``; returns those decisions."""
        with self._lock:
            out = self._poll_locked()
        self._flush()
        return out

    def handle(self, query_id: int) -> QueryHandle:
        """The handle of a query asked earlier."""
        with self._lock:
            return QueryHandle(self, self._record(query_id))

    def pending(self) -> tuple[PendingQuery, ...]:
        """The open queries, oldest first, as the supervisor sees them."""
        with self._lock:
            self._poll_locked()
            views = tuple(r.view() for r in self._open.values())
        self._flush()
        return views

    def withdraw(self, query_id: int) -> Decision:
        """Withdraw an open query unanswered (e.g. the solve it was about has ended).

        Raises
        ------
        QueryClosedError
            ``id`` if it is already answered.
        """
        with self._lock:
            self._poll_locked()
            rec = self._open_record(query_id)
            d = self._resolve_locked(rec, None, AnsweredBy.WITHDRAWN, self.clock.now())
        self._flush()
        return d

    # -- the supervisor's side ----------------------------------------------------------------
    def answer(self, query_id: int, option: Any) -> Decision:
        """The supervisor answers ``option`` (any open query, any supervised mode).

        In AV mode an option other than the suggestion is a veto; in SD/AC it
        is an override; the suggestion itself is a confirmation.

        Raises
        ------
        QueryError
            ``id`` unknown; ``option`` not valid for the query.
        QueryClosedError
            ``id`` already answered (e.g. the AV deadline passed first).
        """
        with self._lock:
            self._poll_locked()
            rec = self._open_record(query_id)
            value = rec.query.check_answer(option, "option")
            sugg = rec.suggestion
            vetoed = rec.vetoed or (rec.mode is Mode.AV and sugg is not None and value != sugg)
            confirmed = not rec.vetoed and rec.mode.highlights and value == sugg
            d = self._resolve_locked(
                rec, value, AnsweredBy.SUPERVISOR, self.clock.now(), vetoed=vetoed, confirmed=confirmed
            )
        self._flush()
        return d

    def confirm(self, query_id: int) -> Decision:
        """The supervisor confirms the highlighted suggestion (AC, AV).

        Raises
        ------
        QueryError
            ``id`` unknown, or in SD mode (nothing highlighted; use :meth:`answer`).
        QueryClosedError
            ``id`` already answered.
        """
        with self._lock:
            self._poll_locked()
            rec = self._open_record(query_id)
            if not rec.mode.highlights or rec.suggestion is None:
                raise QueryError(
                    "id", f"query {query_id} is in {rec.mode.value} mode and highlights no suggestion; answer"
                )
            now = self.clock.now()
            d = self._resolve_locked(rec, rec.suggestion, AnsweredBy.SUPERVISOR, now, confirmed=True)
        self._flush()
        return d

    def veto(self, query_id: int, alternative: Any = None) -> Decision | None:
        """The supervisor vetoes the suggestion (AV, AC).

        With ``alternative`` the query is answered with it. Without, a query
        with exactly two options is answered with the other one; any other
        query becomes supervisor-decided (SD, no deadline) and ``None`` is
        returned until :meth:`answer` is called.

        Raises
        ------
        QueryError
            ``id`` unknown or in SD mode; ``alternative`` invalid or equal to the suggestion.
        QueryClosedError
            ``id`` already answered (the AV deadline passed first).
        """
        with self._lock:
            self._poll_locked()
            rec = self._open_record(query_id)
            if not rec.mode.highlights or rec.suggestion is None:
                raise QueryError(
                    "id", f"query {query_id} is in {rec.mode.value} mode: there is no suggestion to veto"
                )
            sugg = rec.suggestion
            opts = rec.query.options
            now = self.clock.now()
            d: Decision | None = None
            if alternative is not None:
                value = rec.query.check_answer(alternative, "alternative")
                if value == sugg:
                    raise QueryError("alternative", f"{value!r} is the vetoed suggestion itself")
                d = self._resolve_locked(rec, value, AnsweredBy.SUPERVISOR, now, vetoed=True)
            elif not isinstance(opts, NumericRange) and len(opts) == 2:
                other = opts[1] if opts[0] == sugg else opts[0]
                d = self._resolve_locked(rec, other, AnsweredBy.SUPERVISOR, now, vetoed=True)
            else:
                rec.mode = Mode.SD
                rec.deadline = None
                rec.vetoed = True
                self._outbox.append(("presented", rec.view()))
        self._flush()
        return d

    # -- internals --------------------------------------------------------------------------
    def _record(self, query_id: int) -> _Record:
        rec = self._records.get(query_id) if isinstance(query_id, int) else None
        if rec is None:
            raise QueryError("id", f"no query {query_id!r} was asked")
        return rec

    def _open_record(self, query_id: int) -> _Record:
        rec = self._record(query_id)
        d = rec.decision
        if d is not None:
            what = "withdrawn" if d.answered_by is AnsweredBy.WITHDRAWN else f"answered {d.answer!r}"
            raise QueryClosedError(
                "id", f"query {query_id} is already {what} ({d.answered_by.value} at t={d.answered_at:g})"
            )
        return rec

    def _next_deadline_locked(self) -> float | None:
        ds = [r.deadline for r in self._open.values() if r.deadline is not None]
        return min(ds) if ds else None

    def _poll_locked(self) -> tuple[Decision, ...]:
        now = self.clock.now()
        due = sorted(
            (r for r in self._open.values() if r.deadline is not None and r.deadline <= now),
            key=lambda r: (r.deadline, r.id),
        )
        out = []
        for r in due:
            assert r.deadline is not None and r.suggestion is not None
            out.append(self._resolve_locked(r, r.suggestion, AnsweredBy.TIMEOUT, r.deadline))
        return tuple(out)

    def _resolve_locked(
        self,
        rec: _Record,
        value: AnswerValue | None,
        by: AnsweredBy,
        at: float,
        *,
        vetoed: bool = False,
        confirmed: bool = False,
    ) -> Decision:
        q = rec.query
        d = Decision(
            query_id=rec.id,
            query_type=q.type,
            mode=rec.asked_mode,
            description=q.description,
            options=q.options,
            suggestion=rec.suggestion,
            answer=value,
            answered_by=by,
            asked_at=rec.asked_at,
            answered_at=at,
            state=rec.state,
            vetoed=vetoed,
            confirmed=confirmed,
            tags=q.tags,
            robot=q.robot,
        )
        rec.decision = d
        rec.deadline = None
        self._open.pop(rec.id, None)
        self.log.record(d)
        ack = _acknowledgement(d)
        self._acks.append(ack)
        self._outbox.append(("ack", ack))
        self._cond.notify_all()
        return d

    def _flush(self) -> None:
        with self._deliver:
            while True:
                with self._lock:
                    if not self._outbox:
                        return
                    kind, item = self._outbox.popleft()
                    subs: tuple[Callable[[Any], None], ...] = tuple(
                        self._ack_subs if kind == "ack" else self._presented_subs
                    )
                for cb in subs:
                    try:
                        cb(item)
                    except Exception as exc:  # kept in .errors, never lost
                        with self._lock:
                            self._errors.append((item, exc))

    def _random(self, query: Query) -> AnswerValue:
        opts = query.options
        with self._lock:
            if isinstance(opts, NumericRange):
                if opts.integer:
                    return int(self._rng.integers(math.ceil(opts.low), math.floor(opts.high), endpoint=True))
                return float(self._rng.uniform(opts.low, opts.high))
            return opts[int(self._rng.integers(len(opts)))]

    @staticmethod
    def _call(fn: DecisionFunction, query: Query) -> AnswerValue:
        return query.check_answer(fn(query), "answer")

    def _snapshot(self, query: Query) -> Mapping[str, Any]:
        if self._state is None:
            return query.payload
        snap = self._state(query)
        if not isinstance(snap, Mapping):
            raise QueryError("state", f"the state provider must return an object, got {type(snap).__name__}")
        return snap


def _acknowledgement(d: Decision) -> Event:
    """The "nodding" event of an answer (thesis 5.1.1)."""
    withdrawn = d.answered_by is AnsweredBy.WITHDRAWN
    params: dict[str, Any] = {
        "query_id": d.query_id,
        "query_type": d.query_type,
        "mode": d.mode.value,
        "answer": d.answer,
        "answered_by": d.answered_by.value,
        "asked_at": d.asked_at,
        "delay": d.delay,
        "vetoed": d.vetoed,
        "confirmed": d.confirmed,
    }
    if withdrawn:
        text = "query {query_id} ({query_type}) withdrawn unanswered"
    else:
        text = "query {query_id} ({query_type}) answered {answer} by {answered_by}"
    return Event(
        type=WITHDRAWN_TYPE if withdrawn else ACK_TYPE,
        time=d.answered_at,
        robot=d.robot,
        tags=d.tags,
        text=text,
        params=params,
    )
