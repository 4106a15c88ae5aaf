"""The planning entry point: registry, auto rules, fallbacks, bounds, CLI (issue 15)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tasking import Assign, Group, load_instance
from tasking.cli import main
from tasking.commands.application import prepare
from tasking.constraints import METHOD_FORMS, Precede
from tasking.plan import Plan, Status, validate
from tasking.planning import (
    METHODS,
    RULES,
    Features,
    MethodPlanner,
    available_methods,
    choose,
    get_method,
    solve,
)
from tasking.planning.backends import BACKENDS
from tasking.planning.entry import _finish
from tasking.planning.greedy import greedy_plan
from tasking.planning.methods import MilpMethod
from tasking.planning.mission import run_mission
from tasking.testing import reference
from tasking.testing.strategies import instances, property_settings, seeded_instance, time_window_instances

ROOT = Path(__file__).resolve().parents[1]
TWO = str(ROOT / "instances" / "two_robots_explicit.json")


def strict(text: str) -> dict[str, object]:
    def bad(c: str) -> None:
        raise ValueError(f"non-finite JSON constant {c}")

    out: dict[str, object] = json.loads(text, parse_constant=bad)
    return out


def valid(instance, plan: Plan, commands=()) -> bool:
    prep = prepare(instance, list(commands))
    return validate(prep.instance, plan, constraints=prep.directives.all_constraints) == []


# ----------------------------------------------------------------------------- registry


def test_every_planning_method_is_registered():
    for backend in BACKENDS:
        kinds = ("circuit",) if backend == "cpsat" else ("exact", "thesis")
        for form in kinds:
            assert f"{form}/{backend}" in METHODS
    assert {"colgen", "lns", "portfolio", "greedy", "ortools", "pyvrp"} <= set(METHODS)


def test_capabilities_are_consistent_data():
    from formulations.routes import MAX_TASKS

    assert METHODS["colgen"].capabilities.max_tasks == MAX_TASKS
    for name, spec in METHODS.items():
        caps = spec.capabilities
        assert caps.constraint_form is None or caps.constraint_form in METHOD_FORMS, name
        assert get_method(name).capabilities is caps if name in available_methods() else True
    assert METHODS["portfolio"].capabilities.threads == 2
    assert not METHODS["thesis/highs"].capabilities.exact  # its bounds are on the thesis model
    assert "Group" not in METHODS["lns"].capabilities.hard_commands


def test_availability_imports_no_solver():
    code = (
        "import sys, tasking.planning as p; p.available_methods(); p.choose(p.Features(2, 5)); "
        "bad = [m for m in ('highspy', 'ortools', 'pyscipopt', 'pyvrp', 'cvxpy') if m in sys.modules]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_unknown_method_is_named():
    with pytest.raises(ValueError, match="unknown method 'cplex'"):
        solve(load_instance(TWO), method="cplex")
    with pytest.raises(ValueError, match="not both"):
        solve(load_instance(TWO), method="lns", backend="highs")


# ----------------------------------------------------------------------------- auto rules

SMALL, LARGE = (3, 25), (10, 100)
FORBID = frozenset({"Forbid"})

AUTO_TABLE = [
    # (features, method, rule)
    (Features(*SMALL), "circuit/cpsat", "small"),
    (Features(2, 18), "circuit/cpsat", "small"),
    (Features(*SMALL, time_windows=True), "colgen", "time-windows"),
    # colgen has no reject policy (refusing the newest of conflicting hard commands): CP-SAT has
    (Features(*SMALL, time_windows=True, hard_kinds=frozenset({"Assign"})), "circuit/cpsat", "small"),
    (Features(*SMALL, time_windows=True, hard_kinds=frozenset({"Group"})), "circuit/cpsat", "small"),
    (Features(*SMALL, time_windows=True, done=True), "circuit/cpsat", "small"),
    (
        Features(*SMALL, hard_kinds=frozenset({"Forbid"}), policy="explain"),
        "exact/highs",
        "policy-needs-milp",
    ),
    (Features(*SMALL, hard_kinds=frozenset({"Forbid"}), policy="slack"), "exact/highs", "policy-needs-milp"),
    (Features(*SMALL, policy="explain"), "circuit/cpsat", "small"),  # no command: nothing to explain
    (Features(5, 62), "circuit/cpsat", "small"),
    (Features(5, 63), "portfolio", "large"),
    (Features(*LARGE), "portfolio", "large"),
    (Features(*LARGE, time_windows=True, hard_kinds=frozenset({"Assign"})), "portfolio", "large"),
    (Features(*LARGE, hard_kinds=frozenset({"Group"})), "exact/highs", "fallback"),
    (Features(100, 2000), "lns", "large-one-core"),  # the LNS alone planned better there (scale_memory.md)
    (Features(50, 631), "portfolio", "large"),  # 50 x 632 x 631 moves, just inside the limit
    (Features(*LARGE, done=True), "exact/highs", "fallback"),
]


@pytest.mark.parametrize(("feats", "method", "rule"), AUTO_TABLE)
def test_auto_choice_follows_the_documented_rules(feats, method, rule):
    if not all(m in available_methods() for m in ("circuit/cpsat", "colgen", "pyvrp")):
        pytest.skip("the table assumes every extra installed")
    choice = choose(feats)
    assert (choice.method, choice.rule) == (method, rule)
    assert choice.reason == next(r.why for r in RULES if r.name == rule)


def test_auto_respects_constraint_forms():
    precede = Precede(before="t1", after="t2")
    feats = Features(*SMALL, time_windows=True, constraints=(precede,))
    assert choose(feats).method == "circuit/cpsat"  # colgen refuses precedences (they couple routes)


def test_auto_features_come_from_the_instance_and_commands():
    inst = load_instance(TWO)
    plan = solve(inst, commands=[Assign(task="t1", robot="a")], on_infeasible="explain")
    assert plan.method == "exact/highs" and plan.reason.startswith("auto (policy-needs-milp)")
    assert valid(inst, plan, [Assign(task="t1", robot="a")])


# ----------------------------------------------------------------------------- always a plan


@given(data=st.data())
@property_settings(max_examples=12)
def test_auto_never_returns_no_plan_when_greedy_finds_one(data):
    windows = data.draw(st.booleans())
    inst = data.draw(time_window_instances(max_tasks=5) if windows else instances(max_tasks=6))
    greedy = greedy_plan(inst)
    plan = solve(inst, time_limit=5.0)
    assert valid(inst, plan)
    if any(greedy.values()):
        assert plan.status.has_plan and plan.method, plan.message


def _crash(self, instance, request):
    raise RuntimeError("solver exploded")


def test_a_crashing_method_falls_back_with_a_valid_plan(monkeypatch):
    inst = load_instance(ROOT / "instances" / "two_rooms.json")
    monkeypatch.setattr(MilpMethod, "plan", _crash)
    plan = solve(inst, 4, method="circuit/cpsat", time_limit=1.0)
    assert plan.status is Status.FEASIBLE and plan.method == "lns"
    assert "circuit/cpsat failed: RuntimeError: solver exploded" in plan.message
    assert plan.reason.startswith("fallback after circuit/cpsat")
    assert valid(inst, plan) and any(plan.routes.values())


def test_an_exact_method_without_a_plan_lends_its_bound(monkeypatch):
    inst = seeded_instance(3, 2, 5, 3)
    ref = reference(inst)
    below = ref.value - 7.0

    def no_plan(self, instance, request):
        return Plan(Status.NO_SOLUTION, {r.id: () for r in instance.robots}, bound=below, horizon=3)

    monkeypatch.setattr(MilpMethod, "plan", no_plan)
    plan = solve(inst, method="exact/highs", time_limit=1.0)
    assert plan.method == "lns" and valid(inst, plan)
    assert plan.bound == pytest.approx(below)
    assert plan.gap == pytest.approx(abs(plan.objective - below) / max(1.0, abs(plan.objective)))
    assert plan.status is Status.FEASIBLE  # never optimal with a gap
    assert "exact/highs ended with no_solution" in plan.message


def test_a_plan_is_never_optimal_with_a_gap():
    plan = Plan(Status.OPTIMAL, {"a": ()}, objective=-10.0, bound=-11.0, gap=0.1)
    out = _finish(plan, "x", "why", [], [], 1e-6)
    assert out.status is Status.FEASIBLE and out.gap == pytest.approx(0.1)
    proven = Plan(Status.OPTIMAL, {"a": ()}, objective=-10.0, bound=-10.0, gap=0.0)
    ok = _finish(proven, "x", "why", [], [-12.0], 1e-6)
    assert ok.status is Status.OPTIMAL and ok.bound == -10.0


def test_the_exact_milp_starts_from_greedy_at_a_tiny_limit():
    inst = load_instance(ROOT / "instances" / "two_rooms.json")
    plan = solve(inst, 9, method="exact/highs", time_limit=0.001)
    assert plan.method == "exact/highs" and plan.status.has_plan and valid(inst, plan)


def test_a_named_method_that_cannot_take_the_commands_is_bad_input():
    inst = load_instance(TWO)
    with pytest.raises(ValueError, match="hard"):
        solve(inst, commands=[Group(tasks=("t1", "t2"), min_tasks=2)], method="lns")
    with pytest.raises(ValueError, match="at most 62 tasks"):
        solve(seeded_instance(0, 2, 63, 2), method="colgen")


# ----------------------------------------------------------------------------- exact methods


# the race (colgen and circuit/CP-SAT in two processes) is checked against brute force in test_planning_race
EXACT = [m for m in available_methods() if METHODS[m].capabilities.exact and "cvxpy" not in m and m != "race"]


@pytest.mark.parametrize("method", [*EXACT, "auto"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exact_methods_agree_with_brute_force(method, seed):
    inst = seeded_instance(seed, 2, 5, 3, windows=seed == 2)
    ref = reference(inst)
    plan = solve(inst, method=method, time_limit=60.0)
    assert plan.status is Status.OPTIMAL, plan.message
    assert plan.objective == pytest.approx(ref.value, abs=1e-6)
    assert plan.bound == pytest.approx(ref.value, abs=1e-3)
    assert valid(inst, plan)


# ----------------------------------------------------------------------------- planners


def test_rolling_horizon_plans_through_the_entry_point():
    inst = load_instance(ROOT / "instances" / "two_rooms.json")
    res = run_mission(inst, MethodPlanner("auto"), horizon=3)
    assert res.status == "complete"
    assert all(s.plan.method and s.plan.reason for s in res.steps)
    legacy = run_mission(inst, horizon=3)  # the default: exact/HiGHS through the same entry point
    assert {s.plan.method for s in legacy.steps} == {"exact/highs"}


def test_method_planner_fits_the_former_planner_arguments():
    pl = MethodPlanner.from_options("circuit", "cpsat")
    assert (pl.method, pl.formulation, pl.backend) == ("circuit/cpsat", "circuit", "cpsat")
    assert MethodPlanner.from_options().method == "exact/highs"
    with pytest.raises(ValueError, match="unknown method"):
        MethodPlanner("nope")


# ----------------------------------------------------------------------------- CLI


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("method", ["auto", "colgen", "greedy", "exact/highs"])
def test_cli_method_json_says_which_method_and_why(capsys, method):
    code, out, err = run(capsys, "solve", TWO, "--method", method, "--time-limit", "20", "--json")
    assert code == 0, err
    data = strict(out)
    assert data["method"] == (method if method != "auto" else "circuit/cpsat")
    assert isinstance(data["reason"], str) and data["reason"]
    plan = Plan(
        status=Status(data["status"]),
        routes={r: tuple(ts) for r, ts in data["routes"].items()},
        completion_times=data["completion_times"],
        idle=data["idle"],
        lateness=data["lateness"],
        travel_cost=data["travel_cost"],
        revenue=data["revenue"],
        objective=data["objective"],
        horizon=data["horizon"],
    )
    assert valid(load_instance(TWO), plan)


def test_cli_formulation_backend_are_aliases_of_method(capsys):
    code, out, _ = run(capsys, "solve", TWO, "--backend", "highs", "--json")
    data = strict(out)
    assert code == 0 and data["method"] == "exact/highs" and data["reason"] == "named by the caller"


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--method", "cplex"], "--method"),
        (["--method", "lns", "--backend", "highs"], "not both"),
    ],
)
def test_cli_bad_method_is_one_line(capsys, argv, needle):
    code, out, err = run(capsys, "solve", TWO, *argv)
    assert code == 1 and out == "" and len(err.strip().splitlines()) == 1 and needle in err


def test_auto_starts_a_mid_sized_exact_solve_from_the_lns():
    from tasking.families import generate

    inst = generate("uniform", 3, 30, 0)
    plan = solve(inst, time_limit=2.0)
    assert plan.method == "circuit/cpsat" and "started from an LNS plan" in plan.reason
    assert plan.status.has_plan and valid(inst, plan)
    assert not plan.bound > plan.objective + 1e-6  # a bound never above a valid plan


def test_a_bound_above_a_valid_plan_is_discarded():
    plan = Plan(Status.FEASIBLE, {"a": ()}, objective=-10.0)
    out = _finish(plan, "x", "why", [], [0.0], 1e-6)
    assert math.isnan(out.bound) and out.status is Status.FEASIBLE and "discarded" in out.message
