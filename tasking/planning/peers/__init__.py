"""Peer solvers on the library's instances and objective: OR-Tools routing and PyVRP.

Each peer models the prepared instance (``tasking.commands.application.prepare``: soft commands
applied, hard commands resolved) as an open, prize-collecting, heterogeneous
vehicle routing problem with at most ``p`` visits per vehicle and, where the
peer supports it, time windows; the hard supervisor commands are translated
into the peer's features where it has them and listed in
:attr:`PeerResult.untranslated` where it does not.  The peer's routes are
evaluated by :func:`tasking.plan.plan_from_routes`, so its plan carries the
library's objective and passes :func:`tasking.plan.validate`.

The mapping of each peer is written out in :mod:`tasking.planning.peers.ortools_routing`
and :mod:`tasking.planning.peers.pyvrp_peer`; the shared preparation and integer
scaling in :mod:`tasking.planning.peers.base`.

Example
-------
>>> from tasking.io import load_instance
>>> from tasking.planning.peers import peer_available, solve_peer
>>> inst = load_instance("instances/two_rooms.json")
>>> if peer_available("ortools"):  # doctest: +SKIP
...     res = solve_peer("ortools", inst, 4, time_limit=1.0)
...     print(res.plan.status, res.plan.objective, res.untranslated)
"""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Mapping, Sequence

from tasking.commands import Command
from tasking.commands.recency import CommandLog
from tasking.instance import Instance
from tasking.planning.peers.base import PeerError, PeerResult, PeerUnavailableError

__all__ = ["PEERS", "PeerError", "PeerResult", "PeerUnavailableError", "peer_available", "solve_peer"]

PEERS: tuple[str, ...] = ("ortools", "pyvrp")
"""Names of the peer solvers."""

_PACKAGES = {"ortools": ("ortools", "'tasking[ortools]'"), "pyvrp": ("pyvrp", "pyvrp")}


def _check_name(name: str) -> None:
    if name not in PEERS:
        raise PeerError(f"unknown peer {name!r}; choose from {', '.join(PEERS)}")


def peer_available(name: str) -> bool:
    """Tell whether the peer's package is installed, without importing it.

    Parameters
    ----------
    name : str
        One of :data:`PEERS`.

    Raises
    ------
    PeerError
        On an unknown peer name.
    """
    _check_name(name)
    return importlib.util.find_spec(_PACKAGES[name][0]) is not None


def solve_peer(
    name: str,
    instance: Instance,
    horizon: int | None = None,
    commands: CommandLog | Sequence[Command] | None = None,
    *,
    time_limit: float,
    seed: int = 0,
    start: Mapping[str, Sequence[str]] | None = None,
) -> PeerResult:
    """Plan ``instance`` with a peer solver, under the library's objective.

    Parameters
    ----------
    name : str
        ``"ortools"`` or ``"pyvrp"``.
    instance : Instance
        The problem.
    horizon : int, optional
        Planning horizon p (default ``instance.horizon``).
    commands : CommandLog or sequence of Command, optional
        Supervisor commands in force, prepared as the MILP planner does.
    time_limit : float
        Wall-clock seconds for the model build and the search together (> 0).
    seed : int
        Random seed (PyVRP); OR-Tools routing search has none.
    start : mapping robot id -> task ids, optional
        Initial routes (both peers take a warm start).

    Returns
    -------
    PeerResult
        The plan (figures recomputed by the library), the translated and
        untranslated hard commands, and the wall time.

    Raises
    ------
    PeerError
        On an unknown peer name, a bad ``time_limit`` or ``seed``, or an
        unknown robot in ``start``.
    PeerUnavailableError
        When the peer's package is not installed (a :class:`PeerError`).
    """
    t0 = time.perf_counter()
    _check_name(name)
    if isinstance(time_limit, bool) or not isinstance(time_limit, int | float) or not time_limit > 0:
        raise PeerError(f"time_limit must be a number > 0, got {time_limit!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise PeerError(f"seed must be an integer >= 0, got {seed!r}")
    if not peer_available(name):
        package, extra = _PACKAGES[name]
        raise PeerUnavailableError(name, package, extra)
    from tasking.planning.peers.base import build_problem

    prob = build_problem(instance, horizon, commands)
    if name == "ortools":
        from tasking.planning.peers.ortools_routing import solve_ortools

        return solve_ortools(prob, time_limit=float(time_limit), seed=seed, start=start, t0=t0)
    from tasking.planning.peers.pyvrp_peer import solve_pyvrp

    return solve_pyvrp(prob, time_limit=float(time_limit), seed=seed, start=start, t0=t0)
