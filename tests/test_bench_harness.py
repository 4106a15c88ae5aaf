"""The benchmark harness: spec expansion, one job -> one validated row, ratios, report files, CLI."""

from __future__ import annotations

import csv
import importlib.util
import math
import pickle
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from bench.__main__ import main
from bench.harness.executor import DaskExecutor, PoolExecutor, SerialExecutor
from bench.harness.report import command_pairs, quality_ratio, quality_table, summarize
from bench.harness.runner import UNAVAILABLE, UNSUPPORTED, Row, run_job
from bench.harness.specs import (
    CaseSpec,
    CommandSpec,
    InstanceSpec,
    Job,
    SolverSpec,
    SpecError,
    Suite,
    planner,
    random_commands,
)
from bench.harness.suites import SUITES, get_suite
from bench.harness.sweep import collect, run_suite
from tasking.commands.application import prepare
from tasking.families import generate
from tasking.plan import Plan, Status, plan_from_routes, validate
from tasking.planning.milp import Planner

TINY = InstanceSpec(file="instances/tiny_line.json")  # hand-computed optimum -23 (a, b, c)
SMALL = InstanceSpec(family="uniform", n=2, m=4, seed=0)


# --- fake route solvers, referenced as custom solvers "module:function" -------------------------


def fake_double(instance: Any, horizon: int, commands: Any, *, time_limit: float, seed: int) -> Plan:
    """A plan that schedules one task on two robots (or twice on one)."""
    first = instance.tasks[0].id
    routes = {r.id: (first,) for r in instance.robots}
    if instance.n == 1:
        routes = {instance.robots[0].id: (first, first)}
    return plan_from_routes(instance, routes, horizon)


def fake_lies(instance: Any, horizon: int, commands: Any, *, time_limit: float, seed: int) -> Plan:
    """A feasible route whose reported objective is wrong."""
    plan = plan_from_routes(instance, {instance.robots[0].id: (instance.tasks[0].id,)}, horizon)
    return replace(plan, objective=plan.objective - 1000.0)


def fake_routes(instance: Any, horizon: int, commands: Any, *, time_limit: float, seed: int) -> Any:
    """Plain routes (a mapping): every robot idle except the first, which does task 1."""
    return {instance.robots[0].id: (instance.tasks[0].id,)}


def fake_idle(instance: Any, horizon: int, commands: Any, *, time_limit: float, seed: int) -> Any:
    """No task at all (valid, but breaks any hard assignment)."""
    return {}


def fake_unsupported(instance: Any, horizon: int, commands: Any, *, time_limit: float, seed: int) -> Any:
    from tasking.errors import UnsupportedCommandError  # matched by class, not by name

    raise UnsupportedCommandError("hard groups are not supported")


def fake_crash(instance: Any, horizon: int, commands: Any, *, time_limit: float, seed: int) -> Any:
    raise RuntimeError("boom")


def custom(fn: str) -> SolverSpec:
    return SolverSpec("custom", name=f"{__name__}:{fn}")


def job(case: CaseSpec, solver: SolverSpec, repeat: int = 0, time_limit: float = 10.0) -> Job:
    return Job("t", 0, case, solver, repeat, time_limit, repeat)


# --- specs ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(SUITES))
@pytest.mark.parametrize("quick", [False, True])
def test_suites_expand_deterministically(name: str, quick: bool) -> None:
    a, b = get_suite(name, quick), get_suite(name, quick)
    jobs = a.jobs()
    assert jobs == b.jobs()
    assert len(jobs) == len(a.cases) * len(a.solvers) * a.repeats
    assert [j.index for j in jobs] == list(range(len(jobs)))
    assert pickle.loads(pickle.dumps(jobs)) == jobs  # shippable to processes / Dask
    assert a.quick is quick
    # repeats outermost, every (case, solver) once per repeat
    for r in range(a.repeats):
        sel = [(j.case.name, j.solver.label) for j in jobs if j.repeat == r]
        assert len(set(sel)) == len(a.cases) * len(a.solvers)


def test_named_suites_have_the_fixed_settings() -> None:
    tr = get_suite("two_rooms")
    assert [s.label for s in tr.solvers] == ["exact/highs", "circuit/cpsat", "thesis/highs"]
    assert tr.baseline == "thesis/highs" and tr.time_limit == 60.0
    assert get_suite("two_rooms", True).time_limit == 5.0
    assert tr.cases[0].instance.horizon == 9
    rs = get_suite("random_small")
    assert {c.instance.size for c in rs.cases} == {"3x25"} and len(rs.cases) == 20
    lg, lq = get_suite("large"), get_suite("large", True)
    assert lg.baseline == "ortools" and lg.time_limit == 10.0 and lq.time_limit == 2.0
    assert {c.instance.size for c in lg.cases} == {"10x100", "20x200"}
    assert {c.instance.size for c in lq.cases} == {"10x30"}
    cm = get_suite("commands", True)
    assert {c.variant for c in cm.cases} == {"none", "3 random (seed 0)"}
    assert get_suite("quick") == get_suite("smoke")


def test_overrides_and_spec_errors() -> None:
    s = get_suite("two_rooms", True, repeats=2, time_limit=1.5, baseline="exact/highs")
    assert (s.repeats, s.time_limit, s.baseline) == (2, 1.5, "exact/highs")
    with pytest.raises(SpecError, match="^suite: unknown suite 'nope'"):
        get_suite("nope")
    with pytest.raises(SpecError, match="^baseline: 'gurobi' is not a solver"):
        get_suite("two_rooms", baseline="gurobi")
    with pytest.raises(SpecError, match="^repeats:"):
        get_suite("two_rooms", repeats=0)
    with pytest.raises(SpecError, match="^family: unknown family"):
        InstanceSpec(family="mars", n=1, m=1)
    with pytest.raises(SpecError, match="^family: give exactly one"):
        InstanceSpec()
    with pytest.raises(SpecError, match="^m: must be an integer >= 1"):
        InstanceSpec(family="uniform", n=1, m=0)
    with pytest.raises(SpecError, match="^kind:"):
        SolverSpec("gurobi")
    with pytest.raises(SpecError, match="^name: must be 'module:function'"):
        SolverSpec("custom", name="nocolon")


def test_random_commands_are_deterministic_and_feasible() -> None:
    inst = generate("clustered", 3, 8, 4, horizon=3)
    cmds = random_commands(inst, 3, 4)
    assert cmds == random_commands(inst, 3, 4)
    assert [c.kind for c in cmds] == ["assign", "forbid", "group"]
    named = [c.task for c in cmds if c.kind == "assign"] + [
        t for c in cmds if c.kind != "assign" for t in c.tasks
    ]
    assert len(named) == len(set(named)) == 5  # no task named twice: no conflict between them
    plan = Planner("exact", "highs").solve(inst, inst.horizon, cmds)
    assert plan.status is Status.OPTIMAL and not plan.refused
    prep = prepare(inst, cmds)
    assert validate(prep.instance, plan) == []
    assert prep.directives.violations(prep.instance, plan.routes) == []


# --- one job -> one row --------------------------------------------------------------------------


def test_planner_row_is_validated_and_proven() -> None:
    row = run_job(job(CaseSpec(TINY), planner("exact", "highs")))
    assert (row.status, row.proven, row.valid, row.problems) == ("optimal", True, True, "")
    assert row.objective == pytest.approx(-23.0)
    assert (row.n, row.m, row.horizon, row.family, row.size) == (1, 3, 3, "tiny_line", "file")
    assert row.wall_s > 0 and math.isfinite(row.time_to_best)


def test_route_solver_mapping_result_is_scored_by_the_library() -> None:
    row = run_job(job(CaseSpec(TINY), custom("fake_routes")))
    # route a alone: cost 1, revenue 10
    assert (row.status, row.valid, row.objective) == ("feasible", True, pytest.approx(-9.0))


@pytest.mark.parametrize(
    ("fn", "needle"), [("fake_double", "scheduled twice"), ("fake_lies", "objective: reported")]
)
def test_invalid_plans_are_flagged(fn: str, needle: str) -> None:
    row = run_job(job(CaseSpec(SMALL), custom(fn)))
    assert row.status == "feasible" and not row.valid and not row.proven and needle in row.problems
    (s,) = summarize([row], None)
    assert (s.runs, s.valid, s.invalid) == (1, 0, 1) and math.isnan(s.obj_median)


def test_broken_hard_command_is_flagged() -> None:
    case = CaseSpec(SMALL, CommandSpec(count=1, seed=0))  # one hard assignment
    assert case.commands is not None and case.commands.build(SMALL.build())[0].kind == "assign"
    row = run_job(job(case, custom("fake_idle")))
    assert row.status == "feasible" and not row.valid and row.commands == 1
    assert "does not hold" in row.problems and "not on an allowed robot" in row.problems
    assert run_job(job(CaseSpec(SMALL), custom("fake_idle"))).valid  # the same plan is fine without it


def test_unavailable_unsupported_and_errors_are_rows() -> None:
    case = CaseSpec(TINY)
    for spec in (
        SolverSpec("custom", name="no_such_module_xyz:solve"),
        SolverSpec("custom", name="bench.harness.specs:no_such_function"),
    ):
        row = run_job(job(case, spec))
        assert row.status == UNAVAILABLE and not row.valid and row.message
    assert run_job(job(case, custom("fake_unsupported"))).status == UNSUPPORTED
    crashed = run_job(job(case, custom("fake_crash")))
    assert crashed.status == "error" and "RuntimeError: boom" in crashed.message
    bad_file = run_job(job(CaseSpec(InstanceSpec(file="instances/no_such.json")), planner("exact", "highs")))
    assert bad_file.status == "error" and bad_file.message.startswith("instance:")
    (s,) = summarize([row], None)
    assert (s.unavailable, s.valid) == (1, 0) and math.isnan(s.wall_median)


# --- ratios on hand-made rows --------------------------------------------------------------------


def make_row(case: str, solver: str, obj: float, wall: float, proven: bool = True, **kw: Any) -> Row:
    fields: dict[str, Any] = dict(
        suite="t",
        case=case,
        base=case,
        variant="none",
        family="uniform",
        size="3x9",
        n=3,
        m=9,
        horizon=4,
        commands=0,
        solver=solver,
        repeat=0,
        seed=0,
        time_limit=10.0,
        status="optimal" if proven else "feasible",
        objective=obj,
        bound=obj,
        gap=0.0,
        proven=proven,
        time_to_best=math.nan,
        wall_s=wall,
        solve_s=wall,
        valid=True,
        problems="",
        message="",
        index=0,
    )
    fields.update(kw)
    return Row(**fields)


def test_quality_ratio_definition() -> None:
    assert quality_ratio(50.0, 40.0) == pytest.approx(1.25)  # obj / ref for positive ref
    assert quality_ratio(-110.0, -100.0) == pytest.approx(0.9)  # better by 10 %: below 1 though negative
    assert quality_ratio(-90.0, -100.0) == pytest.approx(1.1)
    assert quality_ratio(0.7, 0.5) == pytest.approx(1.4)  # a positive reference: plain ratio
    # with revenue R the costs to collect are compared: -9570 vs -9580 of R = 10000 is 430 / 420
    assert quality_ratio(-9570.0, -9580.0, 10000.0) == pytest.approx(430.0 / 420.0)
    assert quality_ratio(-9590.0, -9580.0, 10000.0) < 1.0
    assert quality_ratio(-3.0, 0.0) == pytest.approx(-2.0)
    assert quality_ratio(-100.0, -100.0) == 1.0
    assert math.isnan(quality_ratio(math.nan, 1.0))


def test_summary_medians_and_ratios_against_the_baseline() -> None:
    rows = [
        make_row("c1", "base", -100.0, 4.0, index=0),
        make_row("c1", "base", -100.0, 6.0, index=1),
        make_row("c1", "base", -100.0, 8.0, index=2),
        make_row("c1", "fast", -110.0, 1.0, index=3),
        make_row("c1", "fast", -120.0, 2.0, index=4),
        make_row("c1", "fast", -130.0, 9.0, index=5, proven=False),
        make_row("c2", "base", 40.0, 2.0, proven=False, index=6),
        make_row("c2", "fast", 50.0, 1.0, index=7),
    ]
    by = {(s.case, s.solver): s for s in summarize(rows, "base")}
    base, fast = by[("c1", "base")], by[("c1", "fast")]
    assert (base.wall_median, base.wall_min, base.wall_max) == (6.0, 4.0, 8.0)
    assert math.isnan(base.time_ratio) and base.time_ratio_text == "-"
    assert (fast.wall_median, fast.obj_median, fast.obj_min, fast.obj_max) == (2.0, -120.0, -130.0, -110.0)
    assert (fast.runs, fast.proven, fast.valid) == (3, 2, 3)
    assert fast.time_ratio == pytest.approx(2.0 / 6.0)
    assert fast.time_ratio_text == ">= 0.333"  # not proven in every run: its time is a lower bound
    assert fast.quality_ratio == pytest.approx(0.8)  # 1 + (-120 + 100) / 100
    c2 = by[("c2", "fast")]
    assert c2.time_ratio_text == "<= 0.5" and c2.quality_ratio == pytest.approx(1.25)


def test_quality_table_and_command_pairs() -> None:
    rows = [
        make_row("a", "lns", -110.0, 10.0, False),
        make_row("a", "ortools", -100.0, 10.0, False),
        make_row("b", "lns", 30.0, 10.0, False),
        make_row("b", "ortools", 20.0, 10.0, False),
        make_row("c", "lns", -50.0, 10.0, False),
        make_row("c", "ortools", -40.0, 10.0, False),
    ]
    rows = [replace(r, index=k) for k, r in enumerate(rows)]
    (t,) = quality_table(summarize(rows, "ortools"), ["lns"], ["ortools"])
    # ratios 0.9, 1.5, 0.75 -> median 0.9; two at least as good
    assert (t["cases"], t["compared"], t["at_least_as_good"]) == (3, 3, 2)
    assert t["median_ratio"] == pytest.approx(0.9) and t["worst_ratio"] == pytest.approx(1.5)
    pairs_rows = [
        make_row("x", "exact/highs", -5.0, 4.0, index=0),
        make_row("x+cmd", "exact/highs", -4.0, 1.0, index=1, variant="3 random (seed 0)", base="x"),
    ]
    (p,) = command_pairs(summarize(pairs_rows, None))
    assert (p["without_s"], p["with_s"], p["ratio"], p["ratio_text"]) == (4.0, 1.0, 0.25, "0.25")


# --- end to end ----------------------------------------------------------------------------------


CSV_COLUMNS = {
    "suite",
    "case",
    "solver",
    "repeat",
    "status",
    "objective",
    "bound",
    "gap",
    "proven",
    "time_to_best",
    "wall_s",
    "valid",
}


def tiny_suite(**kw: Any) -> Suite:
    fields: dict[str, Any] = dict(
        name="tiny",
        description="test",
        cases=(CaseSpec(TINY), CaseSpec(SMALL), CaseSpec(SMALL, CommandSpec(count=2, seed=1))),
        solvers=(planner("exact", "highs"), custom("fake_routes"), custom("fake_double")),
        repeats=2,
        time_limit=10.0,
        baseline="exact/highs",
    )
    fields.update(kw)
    return Suite(**fields)


def test_tiny_suite_end_to_end(tmp_path: Path) -> None:
    suite = tiny_suite()
    res = run_suite(suite, SerialExecutor(), tmp_path, progress=False)
    assert [r.index for r in res.rows] == list(range(3 * 3 * 2))
    assert set(res.paths) >= {"md", "csv", "summary_csv"}
    with res.paths["csv"].open(encoding="utf-8") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 18 and set(table[0]) >= CSV_COLUMNS
    exact = [r for r in res.rows if r.solver == "exact/highs"]
    assert all(r.proven and r.valid for r in exact)
    assert [r.objective for r in exact if r.case == "tiny_line"] == [pytest.approx(-23.0)] * 2
    assert all(not r.valid for r in res.rows if r.solver == "fake_double")
    with res.paths["summary_csv"].open(encoding="utf-8") as fh:
        summary = list(csv.DictReader(fh))
    assert len(summary) == 9 and {"time_ratio", "quality_ratio", "wall_median"} <= set(summary[0])
    md = res.paths["md"].read_text(encoding="utf-8")
    assert "## Summary (case x solver)" in md and "INVALID PLAN" in md and "uniform-2x4-s0+cmd" in md
    assert "Load average" in md and res.paths["md"].name == "tiny.md"
    quick = run_suite(tiny_suite(quick=True, repeats=1), SerialExecutor(), tmp_path, progress=False)
    assert quick.paths["md"].name == "tiny_quick.md" and quick.paths["csv"].name == "tiny_quick.csv"


def test_progress_counter_without_tqdm(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "tqdm", None)  # import tqdm now raises ImportError
    jobs = tiny_suite(repeats=1, solvers=(custom("fake_routes"),), baseline=None).jobs()
    rows = collect(jobs, SerialExecutor(), progress=True, desc="tiny")
    assert len(rows) == 3
    assert "tiny: 3/3" in capsys.readouterr().err


def test_process_pool_gives_the_same_rows() -> None:
    suite = tiny_suite(cases=(CaseSpec(TINY),), solvers=(planner("exact", "highs"),), repeats=1)
    pool = PoolExecutor(1)
    try:
        rows = collect(suite.jobs(), pool, progress=False)
    finally:
        pool.close()
    serial = collect(suite.jobs(), SerialExecutor(), progress=False)
    assert [key(r) for r in rows] == [key(r) for r in serial]


def key(r: Row) -> tuple[Any, ...]:
    return (r.case, r.solver, r.repeat, r.status, round(r.objective, 6), r.valid, r.proven)


@pytest.mark.skipif(importlib.util.find_spec("distributed") is None, reason="dask.distributed not installed")
def test_dask_local_cluster_gives_the_same_rows() -> None:
    suite = tiny_suite(cases=(CaseSpec(TINY),), solvers=(planner("exact", "highs"),), repeats=2)
    ex = DaskExecutor("local", 1, processes=False)
    try:
        rows = collect(suite.jobs(), ex, progress=False)
    finally:
        ex.close()
    serial = collect(suite.jobs(), SerialExecutor(), progress=False)
    assert [key(r) for r in rows] == [key(r) for r in serial]
    assert "LocalCluster" in ex.description


# --- CLI -----------------------------------------------------------------------------------------


def test_cli_unknown_suite(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("python -m bench: error: suite: unknown suite 'nope'")


@pytest.mark.parametrize(
    "argv",
    [["run"], ["frobnicate"], ["run", "smoke", "--repeats", "x"], ["run", "smoke", "--workers", "-1"]],
)
def test_cli_bad_arguments(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    try:
        code = main(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("python -m bench: error:")


def test_cli_list(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("two_rooms", "random_small", "large", "commands", "smoke", "quick"):
        assert name in out


def test_cli_run_writes_into_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["run", "two_rooms", "--quick", "--workers", "0", "--no-progress", "--out", str(tmp_path)]
    assert main([*argv, "--time-limit", "0.5", "--repeats", "1"]) == 0
    assert "## Summary" in capsys.readouterr().out
    assert (tmp_path / "two_rooms_quick.md").exists() and (tmp_path / "two_rooms_quick.csv").exists()


def test_large_and_commands_reports_from_hand_made_rows(tmp_path: Path) -> None:
    from bench.harness import report

    objs = {"lns": -110.0, "ortools": -100.0, "pyvrp": -105.0, "circuit/cpsat": math.nan}
    rows = [
        make_row("uniform-10x30-s0", s, o, 2.0, False, index=k, size="10x30", valid=math.isfinite(o))
        for k, (s, o) in enumerate(objs.items())
    ]
    load = (0.0, 0.0, 0.0)
    paths = report.write(
        get_suite("large", True), rows, tmp_path, executor="x", load_before=load, sweep_seconds=1
    )
    md = paths["md"].read_text(encoding="utf-8")
    assert "PASS (quick sizes): uniform 10x30: median quality ratio lns / ortools = 0.9000" in md
    assert "lns / pyvrp = 0.9524" in md  # 1 + (-110 + 105) / 105
    assert (tmp_path / "large_quick_quality.csv").exists()
    pairs = [
        make_row("uniform-3x12-s0", "exact/highs", -5.0, 4.0, index=0, base="uniform-3x12-s0"),
        make_row(
            "uniform-3x12-s0+cmd", "exact/highs", -4.0, 1.0, index=1, base="uniform-3x12-s0", variant="3"
        ),
    ]
    paths = report.write(
        get_suite("commands", True), pairs, tmp_path, executor="x", load_before=load, sweep_seconds=1
    )
    md = paths["md"].read_text(encoding="utf-8")
    assert "exact/highs: median time ratio with / without commands 0.25 over 1 instances" in md
    assert (tmp_path / "commands_quick_pairs.csv").exists()


def test_solvers_filter_keeps_labels_and_moves_the_baseline() -> None:
    from bench.harness.specs import SpecError
    from bench.harness.suites import get_suite

    s = get_suite("random_small", True, solvers=["circuit/cpsat"])
    assert [sv.label for sv in s.solvers] == ["circuit/cpsat"] and s.baseline == "circuit/cpsat"
    both = get_suite("large", True, solvers=["lns", "pyvrp"])
    assert [sv.label for sv in both.solvers] == ["lns", "pyvrp"] and both.references == ("pyvrp",)
    with pytest.raises(SpecError, match="solvers"):
        get_suite("large", True, solvers=["gurobi"])


def test_seeds_override_expands_every_random_case() -> None:
    large = get_suite("large", seeds=[3, 4])
    assert [c.instance.seed for c in large.cases[:4]] == [3, 4, 3, 4]
    assert len(large.cases) == 2 * len(get_suite("large").cases) // 3
    assert {(c.instance.family, c.instance.n) for c in large.cases} == {
        (c.instance.family, c.instance.n) for c in get_suite("large").cases
    }
    assert "3, 4" in large.notes[-1]
    cmds = get_suite("commands", seeds=[7])
    drawn = [c for c in cmds.cases if c.commands is not None]
    assert drawn and all(c.commands.seed == c.instance.seed == 7 for c in drawn)
    assert len(cmds.cases) == 2 * len(drawn)


@pytest.mark.parametrize("seeds", [[], [1, 1], [-2]])
def test_bad_seeds_name_the_option(seeds: list[int]) -> None:
    with pytest.raises(SpecError, match="seeds"):
        get_suite("large", seeds=seeds)


def test_seeds_on_file_suites_and_malformed_lists_are_one_line_errors(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["run", "two_rooms", "--seeds", "1"]) == 2
    assert main(["run", "large", "--seeds", "a-b"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("seeds" in line for line in err)


def test_random_small_target_counts_the_best_prover_per_case() -> None:
    from bench.harness.report import Summary, targets

    def row(case: str, family: str, solver: str, proven: int, wall: float) -> Summary:
        nan = math.nan
        return Summary(
            case,
            case,
            "none",
            family,
            "3x25",
            solver,
            1,
            "x",
            1,
            proven,
            0,
            0,
            0,
            wall,
            wall,
            wall,
            -1.0,
            -1.0,
            -1.0,
            -1.0,
            nan,
            nan,
            "-",
            nan,
        )

    summary = [
        row("a", "uniform", "circuit/cpsat", 1, 2.0),
        row("a", "uniform", "colgen", 1, 5.0),
        row("b", "time_windows", "circuit/cpsat", 0, 60.0),
        row("b", "time_windows", "colgen", 1, 30.0),
    ]
    lines = targets(get_suite("random_small"), summary)
    assert any("FAIL: circuit/cpsat proves 1 / 2" in ln for ln in lines)
    assert any("PASS: colgen proves 2 / 2" in ln for ln in lines)
    combined = [ln for ln in lines if "at least one of" in ln]
    assert combined == [
        "**PASS: at least one of circuit/cpsat, colgen proves 2 / 2 instances optimal within 60 s; "
        "per family, with the fastest prover: uniform 1/1 (circuit/cpsat); time_windows 1/1 (colgen).**"
    ]
