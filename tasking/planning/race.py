"""Racing two methods on the two cores: each in its own process, the best plan and the best bound.

:class:`RaceMethod` runs its racers (registered method names) in spawned
processes (``forkserver`` where available, else ``spawn``: never ``fork``,
the solvers run threads), each with the whole request.  The first racer to
prove its plan optimal wins and the others are stopped; otherwise every
racer runs to the time limit and the result is the best valid plan of any
of them, with the best bound any exact racer proved (CP-SAT's bound counts
only with a plan: without one it reports 0) and the gap between them.
``Plan.message`` says what each racer did.

As with any ``spawn``/``forkserver`` process, a script that races must guard
its entry (``if __name__ == "__main__":``): the racers import the main module.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import time
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from tasking.planning.base import MethodCapabilities, Request

if TYPE_CHECKING:
    from tasking.instance import Instance
    from tasking.plan import Plan

__all__ = ["RACE_GRACE", "RaceMethod"]

RACE_GRACE = 30.0
"""Seconds past the time limit a racer may take (start-up, a last MIP) before it is stopped."""


_PRELOAD = ["tasking.planning.registry", "tasking.planning.colgen", "tasking.planning.milp", "scipy.optimize"]
"""Modules the fork server imports once, so each racer starts without importing them again."""


def _context() -> Any:
    if "forkserver" not in mp.get_all_start_methods():
        return mp.get_context("spawn")
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(_PRELOAD)  # takes effect when the server starts (the first race)
    return ctx


def _racer(conn: Any, name: str, instance: Instance, request: Request) -> None:
    """Child process: plan with method ``name`` and send the plan (or the error's text)."""
    from tasking.planning.registry import get_method

    try:
        plan = get_method(name).plan(instance, request)
        conn.send(("plan", plan))
    except Exception as exc:  # reported to the parent, which keeps the other racer's plan
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def _proven_bound(plan: Plan) -> float:
    if not math.isfinite(plan.bound):
        return math.nan
    if plan.backend == "cpsat" and not plan.status.has_plan:
        return math.nan  # CP-SAT ends without a solution with 0 as its bound: not a proof
    return float(plan.bound)


@dataclass(frozen=True)
class RaceMethod:
    """Registered methods run side by side, one process each (module docstring).

    Parameters
    ----------
    name : str
        The registered name.
    capabilities : MethodCapabilities
        As registered (the racers' common ground).
    racers : tuple of str
        Registered method names, one process each.
    """

    name: str
    capabilities: MethodCapabilities
    racers: tuple[str, ...]

    def plan(self, instance: Instance, request: Request) -> Plan:
        """Plan ``instance`` as ``request`` asks (no callback: the racers run in other processes)."""
        from multiprocessing.connection import wait

        from tasking.plan import Plan, Status, relative_gap

        t0 = time.perf_counter()
        req = replace(request, callback=None)
        ctx = _context()
        procs: dict[Any, tuple[str, Any]] = {}
        for racer in self.racers:
            parent, child = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_racer, args=(child, racer, instance, req), daemon=True)
            proc.start()
            child.close()
            procs[parent] = (racer, proc)
        limit = request.time_limit
        end = math.inf if limit is None else time.perf_counter() + limit + max(RACE_GRACE, 0.5 * limit)
        plans: list[tuple[str, Plan]] = []
        notes: list[str] = []
        waiting = dict(procs)
        try:
            while waiting:
                left = end - time.perf_counter()
                if left <= 0:
                    notes += [f"{racer} stopped past the limit" for racer, _ in waiting.values()]
                    break
                for conn in wait(list(waiting), timeout=None if math.isinf(left) else left):
                    if conn not in waiting:  # a proof came first in this batch
                        continue
                    racer, _proc = waiting.pop(conn)
                    got: Any
                    try:
                        kind, got = conn.recv()  # type: ignore[union-attr,call-arg]
                    except EOFError:
                        kind, got = "error", "the process ended without an answer"
                    if kind == "plan":
                        plans.append((racer, got))
                        notes.append(f"{racer}: {got.status.value} {got.objective:.6g}")
                        if got.status is Status.OPTIMAL:
                            waiting.clear()  # proven: the others are stopped
                    else:
                        notes.append(f"{racer} failed: {got}")
        finally:
            for conn, (_racer_name, proc) in procs.items():
                if proc.is_alive():
                    proc.terminate()
                proc.join(5)
                conn.close()
        bounds = [b for _, p in plans if math.isfinite(b := _proven_bound(p))]
        with_plan = [(r, p) for r, p in plans if p.status.has_plan]
        p_horizon = instance.horizon if request.horizon is None else request.horizon
        if not with_plan:
            infeasible = [p for _, p in plans if p.status is Status.INFEASIBLE]
            if infeasible:
                return replace(infeasible[0], message="; ".join(notes))
            return Plan(
                Status.NO_SOLUTION,
                {r.id: () for r in instance.robots},
                horizon=p_horizon,
                bound=max(bounds) if bounds else math.nan,
                backend="race",
                formulation="race",
                solve_seconds=time.perf_counter() - t0,
                message="; ".join(notes) or "no racer answered",
            )
        winner, best = min(with_plan, key=lambda rp: rp[1].objective)
        bound = max(bounds) if bounds else math.nan
        if math.isfinite(bound):
            bound = (
                min(bound, best.objective)
                if bound <= best.objective + 1e-6 * max(1.0, abs(best.objective))
                else math.nan
            )  # a bound above a valid plan is not kept
        gap = relative_gap(best.objective, bound) if math.isfinite(bound) else math.nan
        status = Status.OPTIMAL if math.isfinite(gap) and gap <= request.mip_rel_gap else best.status
        if status is Status.OPTIMAL and not (math.isfinite(gap) and gap <= request.mip_rel_gap):
            status = Status.FEASIBLE
        return replace(
            best,
            status=status,
            bound=bound,
            gap=gap,
            solve_seconds=time.perf_counter() - t0,
            message=f"race: plan of {winner}; " + "; ".join(notes),
        )
