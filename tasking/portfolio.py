"""A portfolio planner for large instances: the library's LNS and a peer side by side.

:func:`portfolio_plan` runs :func:`tasking.local_search.anytime_plan` in this
process and, at the same time, each requested peer
(:func:`tasking.peers.solve_peer`, e.g. PyVRP) in a child process, all for
the same wall-clock budget; it returns the best plan under the library's
objective (every candidate passes :func:`tasking.plan.validate` and the
hard-command check first).  It uses one core per member: on a 2-core machine
LNS + one peer.  A peer that is missing, fails or returns nothing valid is
skipped and named in the plan's ``message``; the LNS result is always there.

Measured (``python -m bench run large``, 10 s, 3 seeds, 2-vCPU machine): the
single-core LNS beats OR-Tools routing in every family and size but trails
PyVRP by 0–3 %; the portfolio's median ratio to PyVRP alone is 1.000–1.007,
because its PyVRP member, sharing the machine with the LNS, gets through
fewer iterations than PyVRP running alone.  The portfolio is never worse
than its own members; its CPU time is that of all of them.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from multiprocessing.connection import Connection
from typing import Any

from tasking.command_log import CommandLog
from tasking.commands import Command
from tasking.instance import Instance
from tasking.plan import Plan, plan_from_routes, validate

__all__ = ["portfolio_plan"]


def _peer_child(
    conn: Connection,
    name: str,
    instance: Instance,
    horizon: int,
    commands: list[Command],
    time_limit: float,
    seed: int,
) -> None:
    """Child process: run one peer and send back its routes (or the error)."""
    try:
        from tasking.peers import solve_peer

        res = solve_peer(name, instance, horizon, commands, time_limit=time_limit, seed=seed)
        routes = {r: list(ts) for r, ts in res.plan.routes.items()} if res.plan.status.has_plan else None
        conn.send(("ok", routes, res.plan.message))
    except Exception as exc:  # reported to the parent, which skips this member
        conn.send(("error", None, f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def _score(plan: Plan) -> float:
    return plan.objective if math.isfinite(plan.objective) else math.inf


def _context() -> Any:
    # fork starts in milliseconds and needs no pickling of the instance; spawn elsewhere
    return mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")


def portfolio_plan(
    instance: Instance,
    horizon: int | None = None,
    commands: CommandLog | Sequence[Command] | None = None,
    *,
    time_limit: float,
    seed: int = 0,
    peers: Sequence[str] = ("pyvrp",),
    start: Mapping[str, Sequence[str]] | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> Plan:
    """The best of the LNS and ``peers``, each run for ``time_limit`` seconds at the same time.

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
        Wall-clock seconds for every member (> 0).
    seed : int
        Seed of every member.
    peers : sequence of str
        Peer names (:data:`tasking.peers.PEERS`); unavailable ones are skipped.
    start : mapping robot id -> task ids, optional
        Initial routes for the LNS.
    clock : callable
        The LNS's time source.

    Returns
    -------
    Plan
        Backend ``portfolio``; ``message`` names the member whose plan won
        and every member that was skipped, with the reason.
    """
    from tasking.local_search import anytime_plan
    from tasking.peers import PEERS, peer_available
    from tasking.planner import Planner

    if isinstance(time_limit, bool) or not isinstance(time_limit, int | float) or not time_limit > 0:
        raise ValueError(f"time_limit: must be a number > 0, got {time_limit!r}")
    for name in peers:
        if name not in PEERS:
            raise ValueError(f"peers: unknown peer {name!r}; choose from {', '.join(PEERS)}")
    p = instance.horizon if horizon is None else horizon
    cmds = list(commands.commands if isinstance(commands, CommandLog) else commands or ())
    t0 = time.perf_counter()
    ctx = _context()
    children: list[tuple[str, Any, Connection]] = []
    notes: list[str] = []
    for name in peers:
        if not peer_available(name):
            notes.append(f"{name} skipped: not installed")
            continue
        parent, child = ctx.Pipe(duplex=False)
        proc = ctx.Process(target=_peer_child, args=(child, name, instance, p, cmds, float(time_limit), seed))
        proc.start()
        child.close()
        children.append((name, proc, parent))
    lns = anytime_plan(instance, p, cmds, time_limit=time_limit, seed=seed, start=start, clock=clock)
    prep = Planner().prepare(instance, cmds)
    candidates: list[tuple[str, Plan]] = [("lns", lns)]
    for name, proc, conn in children:
        grace = max(5.0, 0.5 * float(time_limit))  # a peer stops at its limit; allow for its build
        got = conn.poll(max(0.0, float(time_limit) + grace - (time.perf_counter() - t0)))
        if not got:
            proc.terminate()
            notes.append(f"{name} skipped: no answer in time")
        else:
            status, routes, msg = conn.recv()
            if status != "ok" or routes is None:
                notes.append(f"{name} skipped: {msg or 'no plan'}")
            else:
                plan = plan_from_routes(prep.instance, routes, p, backend=name)
                problems = validate(prep.instance, plan)
                problems += prep.directives.violations(prep.instance, plan.routes)
                if problems:
                    notes.append(f"{name} skipped: {problems[0]}")
                else:
                    candidates.append((name, plan))
        proc.join(timeout=5.0)
        conn.close()
    winner, best = min(candidates, key=lambda c: _score(c[1]))
    message = "; ".join([f"best of {', '.join(n for n, _ in candidates)}: {winner}", *notes])
    return replace(
        best,
        backend="portfolio",
        formulation=f"portfolio:{winner}",
        solve_seconds=time.perf_counter() - t0,
        message=message,
        lapsed=lns.lapsed,
    )
