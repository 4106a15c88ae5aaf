"""The race method: two registered methods in two processes, the best plan and the best bound."""

from __future__ import annotations

import math

import pytest

from tasking.families import generate
from tasking.plan import Status, evaluate, validate
from tasking.planning import METHODS, get_method, is_available, solve
from tasking.planning.base import Request
from tasking.planning.race import RaceMethod
from tasking.testing.brute_force import brute_force

pytestmark = pytest.mark.skipif(not is_available("race"), reason="needs ortools and scipy")


def test_race_is_registered_as_data() -> None:
    spec = METHODS["race"]
    assert spec.capabilities.exact and spec.capabilities.threads == 2
    assert spec.args == (("colgen", "circuit/cpsat"),)
    assert spec.capabilities.max_tasks == METHODS["colgen"].capabilities.max_tasks


def test_race_returns_the_proven_optimum_with_the_winner_named() -> None:
    inst = generate("time_windows", 2, 5, 4)  # colgen once stopped at the empty plan here
    best, _ = brute_force(inst)
    plan = solve(inst, method="race", time_limit=30)
    assert validate(inst, plan) == []
    assert plan.method == "race"
    assert evaluate(inst, plan.routes, plan.horizon).objective == pytest.approx(best, abs=1e-6)
    assert plan.status is Status.OPTIMAL
    assert plan.bound <= best + 1e-6 and plan.gap <= 1e-6
    assert "race: plan of" in plan.message


def test_a_failing_racer_leaves_the_other_plan() -> None:
    caps = METHODS["race"].capabilities
    race = RaceMethod("race", caps, ("colgen", "no-such-method"))
    inst = generate("time_windows", 2, 5, 4)
    plan = race.plan(inst, Request(time_limit=30))
    assert validate(inst, plan) == []
    assert "no-such-method failed: ValueError" in plan.message
    assert plan.status is Status.OPTIMAL and math.isfinite(plan.bound)
    assert get_method("race").name == "race"
