"""The instantaneous cost pipeline at scale: 1,000 robots x 10,000 tasks, 1,000 commands.

Run from the repository root::

    python -m bench.cost_pipeline              # median of 5
    python -m bench.cost_pipeline --repeats 9

Times, separately (``time.perf_counter``, median of ``--repeats`` runs, after
one warm-up run):

- ``resolve``: :meth:`tasking.command_log.CommandLog.resolve` of the mixed
  log (recency on pairs, targets to indices);
- ``modify``: :func:`tasking.costs.modify_costs` of the (n, m) row-0 costs
  with the resolved directives (Figure 5.4 hierarchy and conflict check);
- ``refuse``: :func:`tasking.costs.refuse_newest` (the ``reject`` policy),
  reported for information only.

Target (issue 3): the cost pipeline under 100 ms.  PASS/FAIL is reported
for ``modify`` alone and for ``resolve + modify``.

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
from typing import Any

import numpy as np

from bench._common import RESULTS, header, md_table, write_csv
from tasking.command_log import CommandLog, Directives
from tasking.commands import Assign, Command, Forbid, Interrupt, Prefer, Resume
from tasking.costs import modify_costs, refuse_newest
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


def timed(fn: Callable[[], Any], repeats: int) -> tuple[float, list[float], Any]:
    result = fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, result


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

    t_res, all_res, directives = timed(lambda: log.resolve(team), args.repeats)  # type: ignore[arg-type]
    assert isinstance(directives, Directives)
    t_mod, all_mod, mc = timed(lambda: modify_costs(costs, directives), args.repeats)
    t_ref, all_ref, refused = timed(lambda: refuse_newest(costs, directives), max(1, args.repeats // 2))

    per_line = line_times(CommandLog.resolve.__code__, lambda: log.resolve(team))  # type: ignore[arg-type]
    src_lines, first = inspect.getsourcelines(CommandLog.resolve)
    traced = sum(per_line.values())
    hot = sorted(per_line.items(), key=lambda kv: -kv[1])[:8]
    hot_rows = [
        [f"{ln}", f"{sec * 1e3:.0f}", f"{100 * sec / traced:.0f}", "`" + src_lines[ln - first].strip() + "`"]
        for ln, sec in hot
    ]

    ms = {"resolve": t_res * 1e3, "modify": t_mod * 1e3, "refuse": t_ref * 1e3}
    total = ms["resolve"] + ms["modify"]
    verdict_mod = "PASS" if ms["modify"] < TARGET_MS else "FAIL"
    verdict_all = "PASS" if total < TARGET_MS else "FAIL"
    rows = [
        {
            "stage": name,
            "median_ms": round(v, 2),
            "min_ms": round(min(ts) * 1e3, 2),
            "max_ms": round(max(ts) * 1e3, 2),
            "runs": len(ts),
        }
        for (name, v), ts in zip(ms.items(), (all_res, all_mod, all_ref), strict=True)
    ]
    rows.append(
        {"stage": "resolve+modify", "median_ms": round(total, 2), "min_ms": "", "max_ms": "", "runs": ""}
    )
    write_csv(RESULTS / "cost_pipeline.csv", rows)

    holding = directives.assignments
    lines = header(
        "Instantaneous cost pipeline: 1,000 robots x 10,000 tasks, 1,000 commands",
        "bench.cost_pipeline",
        [f"Repeats: {args.repeats} (median; one warm-up run first), seed {args.seed}"],
    )
    lines += [
        f"**modify_costs: {ms['modify']:.1f} ms — {verdict_mod}** (target < {TARGET_MS:.0f} ms).  ",
        f"**resolve + modify: {total:.1f} ms — {verdict_all}** (target < {TARGET_MS:.0f} ms).",
        "",
        *md_table(
            ["stage", "median ms", "min ms", "max ms", "runs"],
            [[r["stage"], r["median_ms"], r["min_ms"], r["max_ms"], r["runs"]] for r in rows],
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
        "Where `CommandLog.resolve` spends its time (one run under a line timer, "
        f"{traced * 1e3:.0f} ms traced; lines of `tasking/command_log.py`, the time of calls made from a "
        "line, e.g. to its nested `robots_of`/`tasks_of` helpers and numpy, charged to the line):",
        "",
        *md_table(["line", "ms", "%", "code"], hot_rows),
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
