"""Peer solvers (OR-Tools routing, PyVRP) on the library's instances and objective."""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

from tasking.commands import Assign, Command, ExcludeSequence, Forbid, Group
from tasking.commands.application import prepare
from tasking.families import generate
from tasking.instance import Instance, Robot, Task
from tasking.io import load_instance
from tasking.plan import Status, evaluate, validate
from tasking.planning.peers import PEERS, PeerError, PeerUnavailableError, peer_available, solve_peer
from tasking.testing.brute_force import brute_force, feasible_routes
from tasking.testing.strategies import instances, time_window_instances

ROOT = Path(__file__).resolve().parent.parent
TL = 0.3  # seconds per solve: both peers search until the limit


def _need(peer: str) -> None:
    pytest.importorskip("ortools" if peer == "ortools" else "pyvrp")


def _line(positions: list[float], robots: list[float], revenue: float = 50.0, horizon: int = 3) -> Instance:
    """Robots and tasks on a line, costs = distance (+ 1 service)."""
    return Instance(
        robots=tuple(Robot(f"r{i + 1}", location=(x, 0.0)) for i, x in enumerate(robots)),
        tasks=tuple(
            Task(f"t{j + 1}", revenue=revenue, location=(x, 0.0), service_time=1.0)
            for j, x in enumerate(positions)
        ),
        horizon=horizon,
        name="line",
    )


def _constrained_optimum(instance: Instance, commands: Sequence[Command], horizon: int) -> float:
    """Brute force over every plan, keeping those that honour the hard commands."""
    prep = prepare(instance, commands)
    inst = prep.instance
    ids = [r.id for r in inst.robots]
    options = [[route for route, _ in feasible_routes(inst, rid, horizon)] for rid in ids]
    best = math.inf
    for combo in itertools.product(*options):
        used = [t for route in combo for t in route]
        if len(used) != len(set(used)):
            continue
        routes = dict(zip(ids, combo, strict=True))
        if prep.directives.violations(inst, routes):
            continue
        ev = evaluate(inst, routes, horizon)
        if not ev.violations:
            best = min(best, ev.objective)
    return best


# ---------------------------------------------------------------- names and availability


def test_peer_available_does_not_import_the_packages() -> None:
    code = (
        "import sys; from tasking.planning.peers import peer_available, PEERS\n"
        "print([peer_available(p) for p in PEERS]); print('ortools' in sys.modules, 'pyvrp' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.splitlines()[-1] == "False False"


def test_unknown_peer_is_a_clear_error() -> None:
    inst = _line([1.0], [0.0])
    with pytest.raises(ValueError, match="unknown peer 'gurobi'.*ortools, pyvrp"):
        solve_peer("gurobi", inst, time_limit=TL)
    with pytest.raises(PeerError, match="unknown peer 'cplex'"):
        peer_available("cplex")
    assert PEERS == ("ortools", "pyvrp")


@pytest.mark.parametrize("peer", PEERS)
def test_missing_package_names_it(peer: str, monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None)
    assert not peer_available(peer)
    with pytest.raises(PeerUnavailableError, match=f"peer '{peer}' needs the package '{peer}'") as err:
        solve_peer(peer, _line([1.0], [0.0]), time_limit=TL)
    assert isinstance(err.value, ValueError) and err.value.package == peer


@pytest.mark.parametrize("bad", [0, -1.0, math.nan, "1", True])
def test_bad_time_limit(bad: object) -> None:
    with pytest.raises(PeerError, match="time_limit"):
        solve_peer("ortools", _line([1.0], [0.0]), time_limit=bad)  # type: ignore[arg-type]


# ---------------------------------------------------------------- objective vs brute force


@pytest.mark.parametrize("peer", PEERS)
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(inst=instances(max_robots=2, max_tasks=4, max_horizon=3))
def test_random_instances_validate_and_are_not_below_optimum(peer: str, inst: Instance) -> None:
    _need(peer)
    res = solve_peer(peer, inst, inst.horizon, time_limit=0.2, seed=1)
    assert res.plan.status is Status.FEASIBLE, res.plan.message
    assert validate(inst, res.plan) == []
    assert res.plan.backend == peer and res.peer == peer
    best, _ = brute_force(inst, inst.horizon)
    assert res.plan.objective >= best - 1e-6


@pytest.mark.parametrize("peer", PEERS)
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(inst=time_window_instances(max_robots=2, max_tasks=4, max_horizon=3))
def test_time_window_instances_validate_and_are_not_below_optimum(peer: str, inst: Instance) -> None:
    _need(peer)
    res = solve_peer(peer, inst, inst.horizon, time_limit=0.2, seed=1)
    assert res.plan.status is Status.FEASIBLE, res.plan.message
    assert validate(inst, res.plan) == []  # no inf move, no missed hard deadline, figures recomputed
    best, _ = brute_force(inst, inst.horizon)
    assert res.plan.objective >= best - 1e-6


def _hand_cases() -> list[tuple[str, Instance, int, float]]:
    # two robots on a line (move = distance + 1 service): r1 at 0 takes t1, t2 (2 + 2), r2 at 10
    # takes t3 (2) then t4 at 30 (21 + 1), still worth its revenue 50
    line = _line([1.0, 2.0, 9.0, 30.0], [0.0, 10.0])
    # heterogeneous: r2 cannot do t1 (inf) and is cheap on t2; t3 is not worth its cost
    inf = math.inf
    het = Instance(
        robots=(Robot("a"), Robot("b")),
        tasks=(Task("t1", revenue=10), Task("t2", revenue=10), Task("t3", revenue=1)),
        costs={
            "a": [[2, 6, 5], [0, 3, 4], [3, 0, 4], [4, 4, 0]],
            "b": [[inf, 1, 5], [inf, 3, 4], [inf, 0, 6], [inf, 4, 0]],
        },
        horizon=2,
    )
    # windows: t1 cannot complete before 5 (idle 4 with alpha_idle 1), t2 due at 3 (soft);
    # doing t2 first then t1 is on time: cost 1 + 1, idle 5 - 2 = 3 -> -20 + 2 + 3 = -15
    win = Instance(
        robots=(Robot("r", location=(0.0, 0.0)),),
        tasks=(
            Task("t1", revenue=10, location=(1.0, 0.0), t_min=5.0),
            Task("t2", revenue=10, location=(0.0, 1.0), t_max=3.0),
        ),
        costs=[[[1, 1], [0, 2], [2, 0]]],
        alpha_idle=1.0,
        alpha_late=10.0,
        horizon=2,
    )
    return [
        ("line", line, 3, -200 + (2 + 2) + (2 + 22)),
        ("het", het, 2, -20 + 2 + 1),
        ("win", win, 2, -15.0),
        ("tiny_line", load_instance(ROOT / "instances/tiny_line.json"), 3, math.nan),
    ]


@pytest.mark.parametrize("peer", PEERS)
@pytest.mark.parametrize("case", _hand_cases(), ids=lambda c: c[0])
def test_hand_cases_reach_the_optimum(peer: str, case: tuple[str, Instance, int, float]) -> None:
    _need(peer)
    _, inst, p, expected = case
    best, _ = brute_force(inst, p)
    if not math.isnan(expected):
        assert best == pytest.approx(expected)
    res = solve_peer(peer, inst, p, time_limit=TL)
    assert validate(inst, res.plan) == []
    assert res.plan.objective == pytest.approx(best, abs=1e-6)


@pytest.mark.parametrize("peer", PEERS)
def test_two_rooms_and_families_validate(peer: str) -> None:
    _need(peer)
    for inst, p in (
        (load_instance(ROOT / "instances/two_rooms.json"), 4),
        (load_instance(ROOT / "instances/robocup2009_deadline14.json"), 3),
        (generate("heterogeneous", 3, 12, 0), None),
        (generate("time_windows", 3, 12, 1), None),
    ):
        res = solve_peer(peer, inst, p, time_limit=TL)
        assert res.plan.status is Status.FEASIBLE
        assert validate(inst, res.plan) == []
        assert res.plan.objective < 0  # every family has tasks worth doing


@pytest.mark.parametrize("peer", PEERS)
def test_no_tasks(peer: str) -> None:
    _need(peer)
    inst = Instance(robots=(Robot("r", location=(0.0, 0.0)),), tasks=(), horizon=2)
    res = solve_peer(peer, inst, time_limit=TL)
    assert res.plan.status is Status.FEASIBLE and res.plan.routes == {"r": ()}
    assert validate(inst, res.plan) == []


# ---------------------------------------------------------------- hard commands


def _commands_case() -> tuple[Instance, list[Command], int]:
    # r1 at 0 would take t1 t2 t3, r2 at 10 would take t6 t5 t4: every command below binds
    inst = _line([1.0, 2.0, 3.0, 7.0, 8.0, 9.0], [0.0, 10.0])
    cmds = [
        Forbid(robots=("r1",), tasks=("t1",)),
        Assign(task="t4", robot="r1", within_first=1),
        ExcludeSequence(pairs=(("t6", "t5"),)),
    ]
    return inst, cmds, 3


@pytest.mark.parametrize("peer", PEERS)
def test_translated_commands_hold_and_reach_the_constrained_optimum(peer: str) -> None:
    _need(peer)
    inst, cmds, p = _commands_case()
    res = solve_peer(peer, inst, p, cmds, time_limit=0.5)
    plan = res.plan
    assert plan.status is Status.FEASIBLE and validate(inst, plan) == []
    assert res.untranslated == ()
    labels = tuple(dict.fromkeys(r.label for r in prepare(inst, cmds).requirements))
    assert res.translated == labels and len(labels) == 3
    assert "t1" not in plan.routes["r1"]
    assert plan.routes["r1"][0] == "t4"
    for route in plan.routes.values():
        assert ("t6", "t5") not in set(zip(route[:-1], route[1:], strict=False))
    assert plan.objective == pytest.approx(_constrained_optimum(inst, cmds, p))


@pytest.mark.parametrize("peer", PEERS)
def test_group_command(peer: str) -> None:
    _need(peer)
    inst = _line([1.0, 2.0, 3.0, 7.0, 8.0, 9.0], [0.0, 10.0])
    cmds = [Group(tasks=("t2", "t6"), min_tasks=2)]
    res = solve_peer(peer, inst, 3, cmds, time_limit=0.5)
    assert validate(inst, res.plan) == []
    if peer == "ortools":
        assert len(res.translated) == 1 and res.untranslated == ()
        owner = [r for r, route in res.plan.routes.items() if {"t2", "t6"} <= set(route)]
        assert len(owner) == 1
        assert res.plan.objective == pytest.approx(_constrained_optimum(inst, cmds, 3))
    else:
        assert res.translated == ()
        assert len(res.untranslated) == 1 and "same-vehicle" in res.untranslated[0]
        # the natural plan splits the group: the message says so, nothing is hidden
        assert "untranslated commands broken" in res.plan.message


def test_ortools_partial_group_and_deadline() -> None:
    _need("ortools")
    inst = _line([1.0, 2.0, 3.0, 7.0, 8.0, 9.0], [0.0, 10.0])
    # one robot takes 3 of the 4 grouped tasks (only r2 can, as r1 must rush to t3: 4 <= 4.5)
    cmds = [Group(tasks=("t1", "t2", "t5", "t6"), min_tasks=3), Assign(task="t3", deadline=4.5)]
    res = solve_peer("ortools", inst, 3, cmds, time_limit=0.5)
    prep = prepare(inst, cmds)
    assert res.plan.status is Status.FEASIBLE, res.plan.message
    assert validate(prep.instance, res.plan) == []
    assert prep.directives.violations(prep.instance, res.plan.routes) == []
    assert res.plan.completion_times["t3"] <= 4.5
    assert res.plan.objective == pytest.approx(_constrained_optimum(inst, cmds, 3))


def test_pyvrp_lists_within_first_it_cannot_express() -> None:
    _need("pyvrp")
    inst, _, p = _commands_case()
    cmds = [Assign(task="t4", robot="r1", within_first=2)]
    res = solve_peer("pyvrp", inst, p, cmds, time_limit=TL)
    assert res.translated == () and "within_first=2" in res.untranslated[0]
    assert validate(inst, res.plan) == []
    assert "t4" in res.plan.routes["r1"]  # the mandatory visit and the allowed robot are modelled


# ---------------------------------------------------------------- warm starts and seeds


@pytest.mark.parametrize("peer", PEERS)
def test_start_routes(peer: str) -> None:
    _need(peer)
    inst, cmds, p = _commands_case()
    start = {"r1": ("t4", "t3", "t2"), "r2": ("t5", "t6", "gone")}
    res = solve_peer(peer, inst, p, cmds, time_limit=TL, start=start)
    assert validate(inst, res.plan) == [] and res.plan.status is Status.FEASIBLE
    assert "left out unknown tasks gone" in res.plan.message
    assert res.plan.objective == pytest.approx(_constrained_optimum(inst, cmds, p))
    with pytest.raises(PeerError, match="unknown robot 'r9'"):
        solve_peer(peer, inst, p, time_limit=TL, start={"r9": ()})


def test_ortools_reports_a_start_it_rejects() -> None:
    _need("ortools")
    inst, cmds, p = _commands_case()
    res = solve_peer("ortools", inst, p, cmds, time_limit=TL, start={"r1": ("t1",)})  # t1 forbidden for r1
    assert "start routes rejected" in res.plan.message
    assert validate(inst, res.plan) == []


def test_pyvrp_seed_is_deterministic_on_a_converged_search() -> None:
    _need("pyvrp")
    inst = generate("uniform", 2, 8, 3)
    a = solve_peer("pyvrp", inst, time_limit=TL, seed=5)
    b = solve_peer("pyvrp", inst, time_limit=TL, seed=5)
    assert a.plan.routes == b.plan.routes


@pytest.mark.parametrize("peer", PEERS)
def test_unmeetable_hard_command_gives_no_plan(peer: str) -> None:
    _need(peer)
    inst = _line([1.0, 2.0, 3.0, 7.0, 8.0, 9.0], [0.0, 10.0])
    res = solve_peer(peer, inst, 3, [Assign(task="t3", deadline=3.5)], time_limit=TL)  # 4 at the earliest
    assert res.plan.status in (Status.NO_SOLUTION, Status.INFEASIBLE)
    assert not any(res.plan.routes.values()) and validate(inst, res.plan) == []
    assert len(res.translated) == 1
