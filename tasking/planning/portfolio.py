"""A cooperative portfolio for large instances: the library's LNS and peers, restarted from their best.

:func:`portfolio_plan` runs :func:`tasking.planning.lns.lns_plan` in this
process and, at the same time, each requested peer
(:func:`tasking.planning.peers.solve_peer`, e.g. PyVRP) in a child process of its own.
The wall-clock budget is cut into ``epochs`` equal epochs; at the end of each
every member's plan is scored under the library's objective (it must pass
:func:`tasking.plan.validate` and the hard-command check), and every member
starts the next epoch from the best plan so far (the LNS through ``start=``,
PyVRP through its ``initial_solution``).  It uses one core per member: on a
2-core machine LNS + one peer.  A peer that is missing, fails, breaks a
command or returns nothing valid is dropped and named in the plan's
``message``; the LNS is always there.

Why epochs: PyVRP 0.14 is an iterated local search around one current
solution; restarting it from the best plan either member found, with a new
seed, helps it more than the iterations the restart costs, and the LNS's
ruin-and-recreate moves find improvements PyVRP's neighbourhoods miss (and
the soft deadlines PyVRP can only treat as hard).  Measured on the 2-vCPU
machine at 10 s (``python -m bench run large``): with one epoch (the two
searching independently, the better plan) the median ratio to PyVRP alone
was 1.000-1.004, because then the portfolio is PyVRP with run-to-run noise;
with four epochs it is below 1 in every family and size over 3 seeds
(bench/results/large.md), and in 7 of 8 over 5 seeds (bench/results/large_5seeds/:
heterogeneous 10 x 100 gave 1.005 in a run where PyVRP made twice its usual
iterations on those instances; rerun right after, 0.993 and at least as good on 5/5).
The portfolio is never worse than its best member's plan; its CPU time is
that of all of them.

Processes: the peers' children are started by the fork server (``spawn``
where there is none), never by ``fork``, which would copy into the child the
locks that solver threads of this process may hold.  The instance is pickled
to each child once, in its shared cost form (per robot class, not per
robot); a child imports its peer while the first epoch runs, and epochs end
at an absolute time, so a child that is not ready only misses that epoch.
"""

from __future__ import annotations

import contextlib
import importlib
import math
import multiprocessing as mp
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from multiprocessing.connection import Connection
from typing import Any

from tasking.commands import Command
from tasking.commands.application import prepare
from tasking.commands.recency import CommandLog
from tasking.instance import Instance
from tasking.plan import Plan, plan_from_routes, validate

__all__ = ["portfolio_plan"]


def _peer_child(
    conn: Connection,
    name: str,
    instance: Instance,
    horizon: int,
    commands: list[Command],
) -> None:
    """Child process: run one peer per request and send back its routes (or the error).

    Requests are ``("run", end, seed, start_routes)`` with ``end`` the epoch's end on
    :func:`time.monotonic` (system-wide on one machine, so comparable across processes);
    anything else ends the loop.  One process serves every epoch, so the peer's imports and
    the process start are paid once; they are paid before the first request is read, while
    the parent searches, and an epoch that ends before the child is ready is answered
    ``("late", ...)`` (no plan this epoch, the member stays).
    """
    try:
        from tasking.planning.peers import solve_peer

        importlib.import_module(_PEER_MODULES[name])  # the peer's own imports, before the first epoch
        while True:
            try:
                req = conn.recv()
            except EOFError:
                return
            if not (isinstance(req, tuple) and req and req[0] == "run"):
                return
            _, end, seed, start = req
            limit = end - time.monotonic()
            if limit < _MIN_PEER_SECONDS:
                conn.send(("late", None, f"{limit:.2f} s left of the epoch when ready"))
                continue
            try:
                res = solve_peer(name, instance, horizon, commands, time_limit=limit, seed=seed, start=start)
                routes = _plain(res.plan.routes) if res.plan.status.has_plan else None
                conn.send(("ok", routes, res.plan.message))
            except Exception as exc:  # reported to the parent, which skips this member
                conn.send(("error", None, f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


_PEER_MODULES = {
    "pyvrp": "tasking.planning.peers.pyvrp_peer",
    "ortools": "tasking.planning.peers.ortools_routing",
}
"""Module of each peer (imported by the child before its first request)."""

_MIN_PEER_SECONDS = 0.1
"""A peer asked to search less than this (its process was not ready in time) skips the epoch."""


def _score(plan: Plan, prices: Mapping[str, float] | None = None) -> float:
    """Objective plus the soft constraint objects' penalties (``prices``: label -> penalty per unit)."""
    if not math.isfinite(plan.objective):
        return math.inf
    return plan.objective + sum((prices or {}).get(lab, 0.0) * amount for lab, amount in plan.violated)


def _soft_violated(prep: Any, plan: Plan) -> tuple[tuple[str, float], ...]:
    """Soft constraint objects ``plan`` violates, with the amount (as the LNS reports them)."""
    from tasking.plan import evaluate

    soft = [c for c in prep.directives.constraints if not c.hard]
    if not soft:
        return ()
    ev = evaluate(prep.instance, plan.routes, plan.horizon, precedences=plan.precedences)
    out = ((c.label, float(c.violation(prep.instance, plan.routes, ev))) for c in soft)
    return tuple((lab, v) for lab, v in out if v > 1e-9)


def _context() -> Any:
    """A start method that is safe while threads run in this process.

    Solver threads or a racing exact method may hold locks that ``fork`` would copy into the
    child.  The fork server forks children from a single-threaded server process; ``spawn``
    where it is missing.  The instance is pickled to the child once (its shared cost form).
    """
    return mp.get_context("forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn")


def portfolio_plan(
    instance: Instance,
    horizon: int | None = None,
    commands: CommandLog | Sequence[Command] | None = None,
    *,
    time_limit: float,
    seed: int = 0,
    peers: Sequence[str] = ("pyvrp",),
    epochs: int = 4,
    start: Mapping[str, Sequence[str]] | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> Plan:
    """The LNS and ``peers`` searching side by side, restarted from their best plan every epoch.

    Parameters
    ----------
    instance : Instance
        The problem.
    horizon : int, optional
        Most tasks per robot (default ``instance.horizon``).
    commands : CommandLog or sequence of Command, optional
        Supervisor commands (as the MILP sees them); a peer that cannot
        express a hard one returns a plan the check rejects, so it is skipped.
    time_limit : float
        Wall-clock seconds for the whole search (> 0).
    seed : int
        Seed; member ``k`` gets ``seed + 1000 k + epoch`` in each epoch.
    peers : sequence of str
        Peer names (:data:`tasking.planning.peers.PEERS`), each in its own process beside
        the LNS; a name may repeat (two PyVRP searches with different seeds).
        Unavailable ones are skipped.
    epochs : int
        The budget is cut into this many equal epochs (>= 1); after each, every
        member restarts from the best validated plan so far.  With no peer
        running, the LNS searches the whole budget in one go.
    start : mapping robot id -> task ids, optional
        Initial routes (of every member's first epoch).
    clock : callable
        The LNS's time source (the epochs and the peers run on wall-clock time).

    Returns
    -------
    Plan
        Backend ``portfolio``; ``formulation`` is ``portfolio:<member>`` for the
        member that found the returned plan, and ``message`` says how many
        epochs each member improved the best plan in and names every member
        that was dropped.
    """
    from tasking.planning.lns import lns_plan
    from tasking.planning.peers import PEERS, peer_available

    if isinstance(time_limit, bool) or not isinstance(time_limit, int | float) or not time_limit > 0:
        raise ValueError(f"time_limit: must be a number > 0, got {time_limit!r}")
    if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs < 1:
        raise ValueError(f"epochs: must be an integer >= 1, got {epochs!r}")
    for name in peers:
        if name not in PEERS:
            raise ValueError(f"peers: unknown peer {name!r}; choose from {', '.join(PEERS)}")
    p = instance.horizon if horizon is None else horizon
    cmds = list(commands.commands if isinstance(commands, CommandLog) else commands or ())
    t0 = time.perf_counter()
    deadline = t0 + float(time_limit)
    ctx = _context()
    members: list[_Member] = []
    notes: list[str] = []
    for k, name in enumerate(peers, start=1):
        if not peer_available(name):
            notes.append(f"{name} skipped: not installed")
            continue
        parent, child = ctx.Pipe(duplex=True)
        proc = ctx.Process(target=_peer_child, args=(child, name, instance, p, cmds), daemon=True)
        proc.start()
        child.close()
        members.append(_Member(name, k, proc, parent))
    prep = prepare(instance, cmds)
    prices = {c.label: float(c.penalty) for c in prep.directives.constraints if not c.hard}
    rounds = epochs if members else 1
    routes: Mapping[str, Sequence[str]] | None = start
    best: tuple[str, Plan] | None = None
    wins: dict[str, int] = {}
    lapsed: tuple[str, ...] = ()
    try:
        for epoch in range(rounds):
            budget = max(0.05, (deadline - time.perf_counter()) / (rounds - epoch))
            end = time.monotonic() + budget
            live = [mb for mb in members if mb.alive]
            for mb in live:
                mb.conn.send(("run", end, seed + 1000 * mb.index + epoch, _plain(routes)))
            lns = lns_plan(
                instance, p, cmds, time_limit=budget, seed=seed + epoch, start=routes, clock=clock
            )
            lapsed = lns.lapsed
            candidates: list[tuple[str, Plan]] = [("lns", lns)]
            for mb in live:
                got = _collect(mb, prep, p, budget)
                if isinstance(got, str):
                    notes.append(got)
                else:
                    candidates.append((mb.name, got))
            if best is not None:
                candidates.append(best)  # a member may return worse than its start
            winner = min(candidates, key=lambda c: _score(c[1], prices))
            if best is None or _score(winner[1], prices) < _score(best[1], prices):
                wins[winner[0]] = wins.get(winner[0], 0) + 1
                best = winner
            routes = best[1].routes
    finally:
        for mb in members:
            mb.close()
    assert best is not None
    who, plan = best
    tally = ", ".join(f"{n} {c}" for n, c in sorted(wins.items()))
    names = ", ".join(dict.fromkeys(["lns", *(mb.name for mb in members)]))
    message = "; ".join([f"best of {names} over {rounds} epoch(s): {who} (improvements: {tally})", *notes])
    return replace(
        plan,
        backend="portfolio",
        formulation=f"portfolio:{who}",
        solve_seconds=time.perf_counter() - t0,
        message=message,
        lapsed=lapsed,
    )


def _plain(routes: Mapping[str, Sequence[str]] | None) -> dict[str, list[str]] | None:
    return None if routes is None else {r: list(ts) for r, ts in routes.items()}


class _Member:
    """A peer's child process and its end of the pipe."""

    def __init__(self, name: str, index: int, proc: Any, conn: Connection) -> None:
        self.name, self.index, self.proc, self.conn = name, index, proc, conn
        self.alive = True

    def close(self) -> None:
        if self.alive:
            with contextlib.suppress(OSError, BrokenPipeError):
                self.conn.send(("stop",))
        self.proc.join(timeout=2.0)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(timeout=2.0)
        self.conn.close()
        self.alive = False


def _collect(mb: _Member, prep: Any, horizon: int, budget: float) -> Plan | str:
    """The member's validated plan of this epoch, or a note saying why it is dropped."""
    grace = max(5.0, 0.5 * budget)  # a peer stops at its limit; allow for its build
    if not mb.conn.poll(budget + grace):
        mb.proc.terminate()
        mb.alive = False
        return f"{mb.name} skipped: no answer in time"
    try:
        status, routes, msg = mb.conn.recv()
    except EOFError:
        mb.alive = False
        return f"{mb.name} skipped: its process ended"
    if status == "late":
        return f"{mb.name} had no plan in one epoch: its process started late ({msg})"
    if status != "ok" or routes is None:
        mb.alive = False
        return f"{mb.name} skipped: {msg or 'no plan'}"
    prec = prep.directives.precedences(prep.instance)
    plan = plan_from_routes(prep.instance, routes, horizon, backend=mb.name, precedences=prec)
    problems = validate(prep.instance, plan)
    problems += prep.directives.violations(prep.instance, plan.routes)
    if problems:
        mb.alive = False
        return f"{mb.name} skipped: {problems[0]}"
    return replace(plan, violated=_soft_violated(prep, plan))
