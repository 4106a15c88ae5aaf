"""Documented CLI options and small public API pieces that had no test (issue 19).

`solve --gap/--threads/--t-veto/--backend`, `mission --commit`, `events replay --start`,
`stats` (human output, `--formulation exact`), exit code 3 (`solve` without a plan, `mission`),
mission exit 2, `save_instance`, `Evaluation.makespan`, `ModelStats`.  Every `--json` output is
parsed strictly.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from conftest import strict_json

from tasking import load_instance, solve
from tasking.cli import main
from tasking.io import save_instance
from tasking.plan import ModelStats, Plan, Status, evaluate
from tasking.planning.backends import available_backends
from tasking.planning.milp import Planner

ROOT = Path(__file__).resolve().parents[1]
TWO = str(ROOT / "instances" / "two_robots_explicit.json")
ROOMS = str(ROOT / "instances" / "two_rooms.json")


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, Any]:
    code, out, err = run(capsys, *argv, "--json")
    return code, strict_json(out)


def one_line_error(code: int, out: str, err: str, needle: str) -> None:
    assert code == 1 and out == "" and "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], err


# --------------------------------------------------------------------------- solve options


def test_solve_gap_stops_at_the_requested_gap(capsys):
    code, tight = run_json(capsys, "solve", ROOMS, "--horizon", "5")
    code2, loose = run_json(capsys, "solve", ROOMS, "--horizon", "5", "--gap", "0.3")
    assert code == code2 == 0
    assert tight["status"] == "optimal" and tight["gap"] <= 1e-6
    # HiGHS stops once the proven gap is within 0.3: a worse plan, a gap above the default
    assert 1e-4 < loose["gap"] <= 0.3 and loose["objective"] > tight["objective"] + 1e-6
    assert loose["bound"] <= tight["objective"] + 1e-6  # the bound is still a bound
    one_line_error(*run(capsys, "solve", TWO, "--gap", "-0.1"), "gap")


def test_solve_threads_is_passed_and_checked(capsys):
    code, one = run_json(capsys, "solve", TWO)
    code2, two = run_json(capsys, "solve", TWO, "--threads", "2")
    assert code == code2 == 0 and one["objective"] == two["objective"] == pytest.approx(-29.0)
    for bad in ("0", "-1", "x"):
        one_line_error(*run(capsys, "solve", TWO, "--threads", bad), "--threads")


@pytest.mark.parametrize(
    ("backend", "formulation"),
    [("scip", "exact"), ("cpsat", "circuit"), ("cvxpy-highs", "exact"), ("highs", "thesis")],
)
def test_solve_with_a_non_default_backend(capsys, backend, formulation):
    if backend not in available_backends():
        pytest.skip(f"{backend} not installed")
    code, data = run_json(capsys, "solve", TWO, "--backend", backend, "--formulation", formulation)
    assert code == 0 and data["status"] == "optimal"
    assert data["backend"] == backend and data["formulation"] == formulation
    assert data["objective"] == pytest.approx(-29.0)  # meta.expected_optimum of the instance
    ev = evaluate(load_instance(TWO), data["routes"])
    assert ev.violations == () and ev.objective == pytest.approx(-29.0)


def test_solve_unknown_backend_is_bad_input(capsys):
    one_line_error(*run(capsys, "solve", TWO, "--backend", "cplex"), "--backend")


def test_t_veto_is_checked_and_reaches_the_incumbent_queries(capsys):
    for bad in ("0", "-1", "inf"):
        one_line_error(*run(capsys, "solve", TWO, "--supervise", "--t-veto", bad), "--t-veto")
    from tasking.cli.incumbent_watch import build_watch

    watch, cleanup = build_watch(
        load_instance(TWO),
        incumbents=None,
        stop_when=None,
        supervise=True,
        t_veto=3.5,
        show=sys.stderr,
        answers=None,
    )
    try:
        assert watch is not None and watch.supervisor is not None
        assert watch.supervisor.t_veto == 3.5
    finally:
        cleanup()


def test_supervise_with_nobody_answering_continues_to_the_optimum():
    # standard input closed at once: every incumbent query continues after --t-veto
    proc = subprocess.run(
        [sys.executable, "-m", "tasking.cli", "solve", TWO, "--supervise", "--t-veto", "0.01", "--json"],
        input="",
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr
    assert "incumbent 1:" in proc.stderr
    data = strict_json(proc.stdout)
    assert data["status"] == "optimal" and data["objective"] == pytest.approx(-29.0)


# --------------------------------------------------------------------------- exit code 3 and 2


def test_solve_at_a_tiny_limit_still_returns_a_valid_plan(capsys):
    # 1 ms is far too short for HiGHS to find a plan of the p = 9 two-rooms model by itself: it starts
    # from the greedy plan (issue 15: always a plan), so the limit leaves it with that incumbent
    code, data = run_json(
        capsys, "solve", ROOMS, "--horizon", "9", "--time-limit", "0.001", "--method", "exact/highs"
    )
    assert code == 0 and data["status"] in ("feasible", "optimal") and data["method"]
    plan = Plan(
        status=Status(data["status"]),
        routes={r: tuple(ts) for r, ts in data["routes"].items()},
        horizon=data["horizon"],
        objective=data["objective"],
    )
    assert not evaluate(load_instance(ROOMS), plan.routes, 9).violations
    assert any(data["routes"].values())


def test_mission_at_a_tiny_limit_still_plans_every_step(capsys):
    code, data = run_json(capsys, "mission", ROOMS, "--horizon", "9", "--time-limit", "0.001")
    assert code == 0 and data["status"] == "complete"


class _NoPlan:
    """A registered method's stand-in that ends without a plan, or raises (injected: no timing)."""

    def __init__(self, name: str, capabilities: Any, fail: bool) -> None:
        self.name, self.capabilities, self.fail = name, capabilities, fail

    def plan(self, instance: Any, request: Any) -> Plan:
        if self.fail:
            raise RuntimeError("injected solver crash")
        robots = {r.id: () for r in instance.robots}
        return Plan(Status.NO_SOLUTION, robots, horizon=request.horizon or 1, message="injected")


def _inject(monkeypatch: pytest.MonkeyPatch, fail: bool) -> list[str]:
    # every method of the chain (the named one, then the LNS and greedy fallbacks) gets the stand-in
    import tasking.planning.entry as entry

    real = entry.get_method
    called: list[str] = []

    def fake(name: str) -> Any:
        called.append(name)
        return _NoPlan(name, real(name).capabilities, fail)

    monkeypatch.setattr(entry, "get_method", fake)
    return called


@pytest.mark.parametrize("fail", [False, True], ids=["no_solution", "solver_error"])
def test_solve_without_any_plan_exits_3(capsys, monkeypatch, fail):
    called = _inject(monkeypatch, fail)
    code, data = run_json(capsys, "solve", TWO, "--method", "exact/highs")
    assert code == 3 and data["status"] == "no_solution"
    assert not any(data["routes"].values())
    assert {"exact/highs", "lns", "greedy"} <= set(called)  # the fallbacks were tried too
    assert ("injected solver crash" in data["message"]) == fail


@pytest.mark.parametrize("fail", [False, True], ids=["no_solution", "solver_error"])
def test_mission_without_any_plan_exits_3(capsys, monkeypatch, fail):
    _inject(monkeypatch, fail)
    code, data = run_json(capsys, "mission", TWO, "--horizon", "1")
    assert code == 3 and data["status"] == "no_solution"
    assert data["remaining"]


def test_mission_with_conflicting_commands_exits_2(capsys, tmp_path):
    cmds = tmp_path / "c.json"
    cmds.write_text(
        json.dumps(
            [
                {"kind": "assign", "task": "t1", "robot": "a", "within_first": 1},
                {"kind": "assign", "task": "t1", "robot": "b", "within_first": 1},
            ]
        )
    )
    code, data = run_json(
        capsys, "mission", TWO, "--horizon", "1", "--commands", str(cmds), "--on-infeasible", "explain"
    )
    assert code == 2 and data["status"] == "infeasible"
    code, data = run_json(capsys, "mission", TWO, "--horizon", "1", "--commands", str(cmds))
    assert code == 0 and data["status"] == "complete"  # reject: the newer one is refused


# --------------------------------------------------------------------------- mission --commit


def test_mission_commit_executes_only_the_first_k_tasks_per_step(capsys):
    code, whole = run_json(capsys, "mission", TWO, "--horizon", "2")
    code2, first = run_json(capsys, "mission", TWO, "--horizon", "2", "--commit", "1")
    assert code == code2 == 0 and whole["status"] == first["status"] == "complete"
    assert len(whole["steps"]) == 1 and max(len(ts) for ts in whole["steps"][0]["executed"].values()) == 2
    assert len(first["steps"]) > 1
    for step in first["steps"]:
        assert all(len(ts) <= 1 for ts in step["executed"].values())
        for rid, ts in step["executed"].items():
            assert list(ts) == step["routes"][rid][: len(ts)]  # the first tasks of the plan
    done = sorted(t for ts in first["routes"].values() for t in ts)
    assert done == ["t1", "t2", "t3", "t4"]
    one_line_error(*run(capsys, "mission", TWO, "--commit", "x"), "--commit")


# --------------------------------------------------------------------------- events replay --start


def test_replay_start_sets_the_initial_clock(capsys, tmp_path):
    stream = tmp_path / "s.jsonl"
    stream.write_text('{"type": "x.ping", "time": 10.0, "robot": "r1"}\n')
    rules = tmp_path / "r.json"
    # r2 is expected from the start: silent for factor * period = 3 s after the clock starts
    rules.write_text(
        json.dumps({"operators": [{"op": "watchdog", "period": 1.0, "factor": 3.0, "periods": {"r2": 1.0}}]})
    )

    def missing(*extra: str) -> list[float]:
        code, out, _ = run(
            capsys, "events", "replay", str(stream), "--rules", str(rules), "--until", "20", *extra, "--json"
        )
        assert code == 0
        lines = [strict_json(line) for line in out.strip().splitlines()]
        assert "summary" in lines[-1]
        return [e["time"] for e in lines[:-1] if e["type"] == "signOfLife.missing"]

    assert missing() == [13.0]  # the clock starts at the first event
    assert missing("--start", "0") == [3.0]
    one_line_error(*run(capsys, "events", "replay", str(stream), "--start", "11"), "--start")


# --------------------------------------------------------------------------- stats


def test_stats_human_output_matches_the_json(capsys):
    code, rows = run_json(capsys, "stats", TWO, "--horizons", "1-2")
    code2, out, _ = run(capsys, "stats", TWO, "--horizons", "1-2")
    assert code == code2 == 0
    lines = out.strip().splitlines()
    assert lines[0].startswith("thesis formulation, instance two_robots_explicit (2 robots, 4 tasks)")
    head = lines[1].split()
    assert head == ["horizon", "rows", "cols", "nnz", "presolved_rows", "presolved_cols", "presolved_nnz"]
    table = [[int(x) for x in line.split()] for line in lines[2:]]
    assert table == [[r[h] for h in head] for r in rows]


def test_stats_exact_formulation_is_the_exact_model(capsys):
    code, exact = run_json(capsys, "stats", TWO, "--formulation", "exact", "--horizons", "1-2")
    code2, thesis = run_json(capsys, "stats", TWO, "--formulation", "thesis", "--horizons", "1-2")
    assert code == code2 == 0
    inst = load_instance(TWO)
    for p, row in zip((1, 2), exact, strict=True):
        model = Planner("exact").build(inst, p)
        assert (row["horizon"], row["rows"], row["cols"], row["nnz"]) == (
            p,
            model.num_rows,
            model.num_cols,
            model.nnz,
        )
        assert 0 < row["presolved_rows"] <= row["rows"]
    assert [r["rows"] for r in exact] != [r["rows"] for r in thesis]


# --------------------------------------------------------------------------- API


def test_save_instance_round_trips(tmp_path):
    inst = load_instance(ROOMS)
    path = tmp_path / "copy.json"
    save_instance(inst, path)
    back = load_instance(path)
    assert back.robots == inst.robots and back.tasks == inst.tasks and back.horizon == inst.horizon
    assert (back.costs == inst.costs).all() and (back.times == inst.times).all()
    assert (back.alpha_idle, back.alpha_late, back.t_now) == (inst.alpha_idle, inst.alpha_late, inst.t_now)
    strict_json(path.read_text())  # the file is strict JSON (impossible moves are not Infinity)


def test_evaluation_makespan_is_the_latest_completion():
    inst = load_instance(TWO)
    ev = evaluate(inst, {"a": ("t3", "t4"), "b": ("t1",)})
    assert ev.makespan == max(ev.completion_times.values())
    assert ev.makespan == ev.completion_times["t4"] or ev.makespan == ev.completion_times["t1"]
    assert math.isnan(evaluate(inst, {}).makespan)


def test_model_stats_of_a_solved_plan():
    inst = load_instance(TWO)
    plan = solve(inst, backend="highs")  # the former keywords: presolved sizes as before
    model = Planner().build(inst, inst.horizon)
    assert isinstance(plan.model, ModelStats)
    assert (plan.model.rows, plan.model.cols, plan.model.nnz) == (model.num_rows, model.num_cols, model.nnz)
    assert plan.model.presolved_rows is not None and 0 < plan.model.presolved_rows <= plan.model.rows
    assert plan.to_dict()["model"]["rows"] == model.num_rows
    with pytest.raises(TypeError):
        ModelStats(1, 2)  # type: ignore[call-arg]  # nnz is required
