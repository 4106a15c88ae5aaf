"""The instantaneous cost pipeline at scale: 1,000 robots x 10,000 tasks, 1,000 commands.

Run from the repository root::

    python -m bench.cost_pipeline              # median of 5
    python -m bench.cost_pipeline --repeats 9

Times, separately (wall clock ``time.perf_counter`` and the process's CPU
time ``time.process_time``, median of ``--repeats`` runs, after one warm-up
run; on a shared 2-core machine the CPU time is the steadier figure):

- ``resolve``: :meth:`tasking.commands.recency.CommandLog.resolve` of the mixed
  log (recency on pairs, targets to indices, into the factored
  :class:`~tasking.commands.recency.PairDirectives`: no (n, m) array);
- ``modify``: :func:`tasking.allocation.modifiers.modify_costs` of the (n, m) row-0 costs
  with the resolved directives (Figure 5.4 hierarchy and conflict check; one
  blocked pass over the costs builds the one (n, m) output);
- ``refuse``: :func:`tasking.allocation.modifiers.refuse_newest` (the ``reject`` policy),
  reported for information only.

Target (issues 3 and 15): resolve + modify under 100 ms.  PASS/FAIL is
reported for ``modify`` alone and for ``resolve + modify`` (wall clock).
The machine's load average is recorded next to the figures.

An :class:`~tasking.instance.Instance` of this size would hold two (n, m+1, m)
matrix families (10^11 numbers), and ``resolve`` only reads the sizes, the
ids and the task types, so the benchmark passes a stand-in with exactly
those (``_Team``); the costs are a separate random (n, m) array, uniform in
[1, 100) with 1 % impossible (``inf``) pairs.

Command mix (seeded): 30 % prefer/defer (task types, or 1-50 tasks, for all
or 1-20 robots), 25 % hard forbid (1-20 robots x a type or 1-50 tasks), 5 %
soft forbid, 10 % interrupt, 5 % resume, 15 % assign to one robot, 7 %
assign to any robot, 3 % soft assign.

Writes ``bench/results/cost_pipeline.md`` and ``cost_pipeline.csv``.
"""

from __future__ import annotations

import argparse
import inspect
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from bench._common import RESULTS, header, md_table, write_csv
from tasking.allocation.modifiers import modify_costs, refuse_newest
from tasking.commands import Assign, Command, Forbid, Interrupt, Prefer, Resume
from tasking.commands.recency import CommandLog, Directives, _Resolution
from tasking.instance import Task

N, M, K = 1000, 10_000, 1000
TARGET_MS = 100.0
TYPES = ("explore", "victim", "inspect", "transport", "relay")


class _Team:
    """What ``CommandLog.resolve`` reads of an instance: sizes, ids, task types."""

    def __init__(self, n: int, m: int, rng: np.random.Generator) -> None:
        self.n, self.m = n, m
        self.robot_ids = [f"r{i}" for i in range(n)]
        self.tasks = tuple(Task(f"t{j}", str(rng.choice(TYPES))) for j in range(m))
        self._r = {r: i for i, r in enumerate(self.robot_ids)}
        self._t = {t.id: j for j, t in enumerate(self.tasks)}

    def robot_index(self, rid: str) -> int:
        return self._r[rid]

    def task_index(self, tid: str) -> int:
        return self._t[tid]


def make_commands(team: _Team, k: int, rng: np.random.Generator) -> list[Command]:
    def robots(lo: int = 1, hi: int = 20) -> tuple[str, ...]:
        size = int(rng.integers(lo, hi + 1))
        return tuple(team.robot_ids[i] for i in rng.choice(team.n, size, replace=False))

    def tasks(lo: int = 1, hi: int = 50) -> tuple[str, ...]:
        size = int(rng.integers(lo, hi + 1))
        return tuple(team.tasks[j].id for j in rng.choice(team.m, size, replace=False))

    out: list[Command] = []
    kinds = rng.choice(
        ["prefer", "forbid", "soft_forbid", "interrupt", "resume", "assign", "assign_any", "soft_assign"],
        size=k,
        p=[0.30, 0.25, 0.05, 0.10, 0.05, 0.15, 0.07, 0.03],
    )
    for kind in kinds:
        factor = float(rng.choice([0.25, 0.5, 2.0, 4.0]))
        who = None if rng.random() < 0.3 else robots()
        if kind == "prefer":
            if rng.random() < 0.5:
                out.append(Prefer(robots=who, task_types=(str(rng.choice(TYPES)),), factor=factor))
            else:
                out.append(Prefer(robots=who, tasks=tasks(), factor=factor))
        elif kind in ("forbid", "soft_forbid"):
            what: dict[str, Any] = (
                {"task_types": (str(rng.choice(TYPES)),)} if rng.random() < 0.5 else {"tasks": tasks()}
            )
            out.append(Forbid(robots=robots(), hard=kind == "forbid", **what))
        elif kind == "interrupt":
            out.append(Interrupt(robot=team.robot_ids[int(rng.integers(team.n))]))
        elif kind == "resume":
            out.append(Resume(robot=team.robot_ids[int(rng.integers(team.n))]))
        else:
            t = team.tasks[int(rng.integers(team.m))].id
            r = None if kind == "assign_any" else team.robot_ids[int(rng.integers(team.n))]
            out.append(Assign(task=t, robot=r, hard=kind != "soft_assign"))
    return out


def line_times(code: Any, fn: Callable[[], Any]) -> dict[int, float]:
    """Seconds spent on each line of the function whose code object is ``code`` during ``fn()``.

    A ``sys.settrace`` line timer restricted to that one frame: time spent in
    calls made from a line (numpy, the nested helpers) is charged to the line.
    """
    acc: dict[int, float] = {}
    state: dict[str, Any] = {"line": None, "t": 0.0}

    def local(frame: Any, event: str, arg: Any) -> Any:
        now = time.perf_counter()
        if state["line"] is not None:
            acc[state["line"]] = acc.get(state["line"], 0.0) + now - state["t"]
        state["line"] = frame.f_lineno if event == "line" else None
        state["t"] = time.perf_counter()
        return local

    def global_(frame: Any, event: str, arg: Any) -> Any:
        if event == "call" and frame.f_code is code:
            state["line"], state["t"] = None, time.perf_counter()
            return local
        return None

    sys.settrace(global_)
    try:
        fn()
    finally:
        sys.settrace(None)
    return acc


def timed(fn: Callable[[], Any], repeats: int) -> tuple[float, list[float], Any, float]:
    """Median wall seconds, all wall seconds, the last result, median CPU seconds."""
    result = fn()  # warm-up
    times, cpu = [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(times), times, result, statistics.median(cpu)


def _profile(code: Any, fn: Callable[[], Any], func: Any) -> tuple[float, list[list[str]]]:
    """One run of ``fn`` under the line timer of ``code``: total ms and the 8 slowest lines."""
    per_line = line_times(code, fn)
    src_lines, first = inspect.getsourcelines(func)
    traced = sum(per_line.values())
    hot = sorted(per_line.items(), key=lambda kv: -kv[1])[:8]
    rows = [
        [f"{ln}", f"{sec * 1e3:.1f}", f"{100 * sec / traced:.0f}", "`" + src_lines[ln - first].strip() + "`"]
        for ln, sec in hot
    ]
    return traced, rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    team = _Team(N, M, rng)
    costs = rng.uniform(1.0, 100.0, (N, M))
    costs[rng.random((N, M)) < 0.01] = np.inf
    log = CommandLog(tuple(make_commands(team, K, rng)))
    kinds: dict[str, int] = {}
    for c in log.commands:
        key = c.kind + ("" if getattr(c, "hard", True) else " (soft)")
        if isinstance(c, Assign) and c.hard:
            key += " to one robot" if c.robot else " to any robot"
        kinds[key] = kinds.get(key, 0) + 1

    load_before = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else []
    t_res, all_res, directives, c_res = timed(lambda: log.resolve(team), args.repeats)  # type: ignore[arg-type]
    assert isinstance(directives, Directives)
    t_mod, all_mod, mc, c_mod = timed(lambda: modify_costs(costs, directives), args.repeats)
    t_ref, all_ref, refused, c_ref = timed(
        lambda: refuse_newest(costs, directives), max(1, args.repeats // 2)
    )
    load_after = Path("/proc/loadavg").read_text().split()[:3] if Path("/proc/loadavg").exists() else []

    traced_res, hot_res = _profile(
        _Resolution.finish.__code__,
        lambda: log.resolve(team),  # type: ignore[arg-type]
        _Resolution.finish,
    )
    traced_mod, hot_mod = _profile(
        modify_costs.__code__, lambda: modify_costs(costs, directives), modify_costs
    )

    ms = {"resolve": t_res * 1e3, "modify": t_mod * 1e3, "refuse": t_ref * 1e3}
    cpu = {"resolve": c_res * 1e3, "modify": c_mod * 1e3, "refuse": c_ref * 1e3}
    total = ms["resolve"] + ms["modify"]
    verdict_mod = "PASS" if ms["modify"] < TARGET_MS else "FAIL"
    verdict_all = "PASS" if total < TARGET_MS else "FAIL"
    rows = [
        {
            "stage": name,
            "median_ms": round(v, 2),
            "min_ms": round(min(ts) * 1e3, 2),
            "max_ms": round(max(ts) * 1e3, 2),
            "cpu_ms": round(cpu[name], 2),
            "runs": len(ts),
        }
        for (name, v), ts in zip(ms.items(), (all_res, all_mod, all_ref), strict=True)
    ]
    rows.append(
        {
            "stage": "resolve+modify",
            "median_ms": round(total, 2),
            "min_ms": "",
            "max_ms": "",
            "cpu_ms": round(cpu["resolve"] + cpu["modify"], 2),
            "runs": "",
        }
    )
    write_csv(RESULTS / "cost_pipeline.csv", rows)

    holding = directives.assignments
    lines = header(
        "Instantaneous cost pipeline: 1,000 robots x 10,000 tasks, 1,000 commands",
        "bench.cost_pipeline",
        [
            f"Repeats: {args.repeats} (median; one warm-up run first), seed {args.seed}",
            f"Load average (1, 5, 15 min) before / after the timed runs: {' '.join(load_before)} / "
            f"{' '.join(load_after)} (2 cores shared with other work)",
        ],
    )
    lines += [
        f"**modify_costs: {ms['modify']:.1f} ms — {verdict_mod}** (target < {TARGET_MS:.0f} ms).  ",
        f"**resolve + modify: {total:.1f} ms — {verdict_all}** (target < {TARGET_MS:.0f} ms).",
        "",
        *md_table(
            ["stage", "median ms", "min ms", "max ms", "CPU ms (median)", "runs"],
            [[r["stage"], r["median_ms"], r["min_ms"], r["max_ms"], r["cpu_ms"], r["runs"]] for r in rows],
        ),
        "",
        "Log: " + ", ".join(f"{v} {k}" for k, v in sorted(kinds.items())) + ".",
        "",
        f"Resolved: {int(directives.forbidden.sum()):,} forbidden pairs, "
        f"{int(directives.interrupted.sum())} interrupted robots, {len(holding)} holding assignments "
        f"({sum(1 for a in holding if len(a.robots) == 1)} to one robot), {len(directives.lapsed)} lapsed; "
        f"{len(mc.conflicts)} conflicts, {len(refused)} commands the reject policy refuses; "
        f"{int((mc.costs == 0).sum())} zero and {int(np.isinf(mc.costs).sum()):,} infinite modified costs.",
        "",
        "Where the time goes (one run each under a line timer; the time of calls made from a line, "
        "numpy included, is charged to the line).  `CommandLog.resolve` runs one rule per command "
        "(filling the per-task, per robot x type and sparse layers) and then "
        f"`_Resolution.finish` ({traced_res * 1e3:.0f} ms traced; lines of `tasking/commands/recency.py`):",
        "",
        *md_table(["line", "ms", "%", "code"], hot_res),
        "",
        f"`modify_costs` ({traced_mod * 1e3:.0f} ms traced; lines of `tasking/allocation/modifiers.py`):",
        "",
        *md_table(["line", "ms", "%", "code"], hot_mod),
        "",
        "Costs are a random (n, m) array; `resolve` gets a stand-in for the instance with the "
        "sizes, ids and task types it reads (an Instance would hold 10^11 matrix entries).",
        "",
    ]
    (RESULTS / "cost_pipeline.md").write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
