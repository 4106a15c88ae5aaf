"""Public functions the whole suite never ran (issue 19, coverage report): models, costs, planning.

Each test calls the function through its public import and pins what it returns, so that a
one-line break of the function fails it.  Events, queries and the mission layer are in
``test_guard_coverage_events.py``.
"""

from __future__ import annotations

import importlib
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from formulations.circuit import CircuitFormulation
from formulations.costmodel import CostModel
from formulations.thesis import ThesisFormulation
from tasking.arena import paths
from tasking.arena.grid import parse_arena
from tasking.arena.paths import clear_cache, travel_times
from tasking.arena.terrain import WHEELED, Terrain
from tasking.commands import Assign, UnlockTask, prepare
from tasking.constraints import Constraint, DifferentRobots, Precede, UnsupportedConstraintError
from tasking.constraints.base import Routes
from tasking.instance import Instance, Robot, Task
from tasking.plan import Evaluation, evaluate
from tasking.planning.entry import MethodPlanner, solve
from tasking.planning.milp import Planner
from tasking.testing.brute_force import brute_force, brute_force_routes

ROOT = Path(__file__).resolve().parents[1]
INF = np.inf


def _line(positions: list[float], robots: list[float], horizon: int = 3) -> Instance:
    """Robots and tasks on a line (cost = distance + 1 service)."""
    return Instance(
        robots=tuple(Robot(f"r{i + 1}", location=(x, 0.0)) for i, x in enumerate(robots)),
        tasks=tuple(
            Task(f"t{j + 1}", revenue=50.0, location=(x, 0.0), service_time=1.0)
            for j, x in enumerate(positions)
        ),
        horizon=horizon,
        name="line",
    )


# ----------------------------------------------------------------------------- formulations


def _small_model_data() -> Instance:
    return _line([1.0, 2.0, 9.0], [0.0, 10.0], horizon=2)


def test_circuit_col_name_names_each_arc_by_robot_tail_and_head() -> None:
    model = CircuitFormulation().build(_small_model_data().arrays(2))
    arc = model.col_block("arc")
    assert arc.stop - arc.start == len(model.arc_robot) > 0
    names = [model.col_name(arc.start + k) for k in range(arc.stop - arc.start)]
    want = [
        f"arc[i={i}, from={a}, to={b}]"
        for i, a, b in zip(
            model.arc_robot.tolist(), model.arc_tail.tolist(), model.arc_head.tolist(), strict=True
        )
    ]
    assert names == want
    assert len(set(names)) == len(names)  # every arc literal has its own name
    # outside the arcs: the block name with its axes (BlockLookup.col_name)
    y = model.col_block("y")
    assert model.col_name(y.start) == "y[i=0, b=0]"
    assert model.col_name(y.start + y.shape[1] + 2) == "y[i=1, b=2]"
    with pytest.raises(IndexError, match="outside every block"):
        model.col_name(model.col_blocks[-1].stop)


def test_milp_col_name_unravels_the_block_index_in_c_order() -> None:
    model = ThesisFormulation().build(_small_model_data().arrays(2))
    x, y = model.col_block("x"), model.col_block("y")
    assert (x.shape, x.axes) == ((2, 3), ("i", "j"))
    assert model.col_name(x.start) == "x[i=0, j=0]"
    assert model.col_name(x.start + 4) == "x[i=1, j=1]"
    assert model.col_name(x.stop - 1) == "x[i=1, j=2]"
    assert model.col_name(y.start + 1) == "y[i=0, j=0, k=1]"
    with pytest.raises(IndexError, match="index -1 is outside every block"):
        model.col_name(-1)


def _cost_model() -> CostModel:
    # robots 0 and 2 are class 0, robot 1 is class 1; 2 tasks
    start = [[1, 2], [3, 4], [5, 6]]
    between = [[[INF, 2], [3, INF]], [[INF, 1], [7, INF]]]
    return CostModel.from_parts([0, 1, 0], start, between)


def test_cost_model_copy_is_a_writable_dense_array_independent_of_the_model() -> None:
    cm = _cost_model()
    dense = cm.copy()
    assert isinstance(dense, np.ndarray) and dense.shape == (3, 3, 2) and dense.flags.writeable
    np.testing.assert_array_equal(dense[1], [[3, 4], [INF, 1], [7, INF]])
    np.testing.assert_array_equal(dense[2], [[5, 6], [INF, 2], [3, INF]])
    dense[0, 0, 0] = 99.0
    assert cm.copy()[0, 0, 0] == 1.0  # the model is not changed through the copy


def test_min_over_robots_takes_the_cheapest_class_block_and_masks_disallowed_targets() -> None:
    cm = _cost_model()
    np.testing.assert_array_equal(cm.min_over_robots(), [[INF, 1], [3, INF]])
    # only task 0 allowed for everyone: column 1 drops out of both classes
    np.testing.assert_array_equal(cm.min_over_robots([[1, 0], [1, 0], [1, 0]]), [[INF, INF], [3, INF]])
    # class 1 (robot 1) may only go to task 1; class 0 only to task 0
    np.testing.assert_array_equal(cm.min_over_robots([[1, 0], [0, 1], [1, 0]]), [[INF, 1], [3, INF]])
    # robots 0 and 2 (class 0) between them may go to both tasks: the whole class block counts
    np.testing.assert_array_equal(cm.min_over_robots([[1, 0], [0, 0], [0, 1]]), [[INF, 2], [3, INF]])
    # class 1 alone may go anywhere: its block
    np.testing.assert_array_equal(cm.min_over_robots([[0, 0], [1, 1], [0, 0]]), [[INF, 1], [7, INF]])
    # a class with no robot left (its block stays in the table) is skipped
    two = CostModel.from_parts([0, 0], [[1, 2], [5, 6]], [[[INF, 2], [3, INF]], [[INF, 0.5], [0.5, INF]]])
    assert two.types == 2
    np.testing.assert_array_equal(two.min_over_robots(), [[INF, 2], [3, INF]])


# ----------------------------------------------------------------------------- arena


def test_clear_cache_forgets_graphs_and_distances_and_travel_times_recompute_the_same() -> None:
    arena = parse_arena("cell: 1.0\ngrid:\n..../\n.##..\n.....\n", source="test")
    pts = [arena.centres()[0], arena.centres()[14]]
    first = travel_times(arena, WHEELED, pts)
    assert (arena, WHEELED) in paths._GRAPHS and (arena, WHEELED) in paths._DISTANCES
    clear_cache()
    assert paths._GRAPHS == {} and paths._DISTANCES == {}
    np.testing.assert_array_equal(travel_times(arena, WHEELED, pts), first)
    assert (arena, WHEELED) in paths._GRAPHS


def test_terrain_char_is_the_text_format_character_and_parses_back() -> None:
    assert [t.char for t in Terrain] == [".", "/", "^", "s", "l", "h", "#"]
    row = "".join(t.char for t in Terrain)
    arena = parse_arena(f"cell: 1.0\ngrid:\n{row}\n", source="test")
    assert arena.grid.ravel().tolist() == [int(t) for t in Terrain]


# ----------------------------------------------------------------------------- commands and constraints


def test_unlock_task_describe_names_the_task_and_the_fields() -> None:
    assert UnlockTask(task="t3").describe() == "unlock task t3"
    assert (
        UnlockTask(task="t3", fields=("t_max", "revenue")).describe()
        == "unlock task t3 fields t_max, revenue"
    )
    assert UnlockTask(task="t3", fields=("t_max",), stamp=4).label == "#4 unlock task t3 fields t_max"


def test_different_robots_route_ok_accepts_at_most_one_of_its_tasks() -> None:
    inst = _line([1.0, 2.0, 3.0], [0.0])
    c = DifferentRobots(tasks=("t1", "t2"))
    assert c.route_ok(inst, "r1", ()) is True
    assert c.route_ok(inst, "r1", ("t1", "t3")) is True
    assert c.route_ok(inst, "r1", ("t3", "t2")) is True
    assert c.route_ok(inst, "r1", ("t1", "t2")) is False
    assert c.route_ok(inst, "r1", ("t2", "t3", "t1")) is False
    assert "route" in c.forms()


class _OnlyCheck(Constraint):
    """A user constraint with only :meth:`check`: two breaches whenever t1 is on r1."""

    kind = "only_check"

    def check(self, instance: Instance, routes: Routes, evaluation: Evaluation) -> list[str]:
        on = "t1" in routes.get("r1", ())
        return [f"'{self.label}': t1 on r1", f"'{self.label}': again"] if on else []


def test_a_constraint_subclass_gets_the_documented_defaults_of_the_base_class() -> None:
    inst = _line([1.0, 2.0], [0.0, 5.0])
    c = _OnlyCheck(stamp=1)
    bad: Routes = {"r1": ("t1",), "r2": ("t2",)}
    good: Routes = {"r1": ("t2",), "r2": ("t1",)}
    assert c.violation(inst, bad, evaluate(inst, bad)) == 2.0  # the number of breaches
    assert c.violation(inst, good, evaluate(inst, good)) == 0.0
    assert c.route_ok(inst, "r1", ("t1",)) is None  # no route-level form
    assert c.schedule_precedences(inst) == ()
    assert c.forms() == frozenset({"check"})
    with pytest.raises(UnsupportedConstraintError) as e:
        c.requirements(inst)
    assert "a model-based method" in str(e.value) and "#1 only_check" in str(e.value)
    with pytest.raises(UnsupportedConstraintError, match="colgen"):
        c.route_rules(inst)


def test_the_base_check_must_be_overridden() -> None:
    class _Nothing(Constraint):
        kind = "nothing"

    inst = _line([1.0], [0.0])
    routes: Routes = {"r1": ()}
    with pytest.raises(NotImplementedError, match="_Nothing must implement check"):
        _Nothing().check(inst, routes, evaluate(inst, routes))
    with pytest.raises(NotImplementedError, match="_Nothing must implement check"):
        _Nothing().violation(inst, routes, evaluate(inst, routes))


# ----------------------------------------------------------------------------- planning


def test_brute_force_routes_are_an_optimal_plan() -> None:
    inst = _line([1.0, 2.0, 3.0, 7.0], [0.0, 10.0], horizon=2)
    value, best = brute_force(inst, 2)
    routes = brute_force_routes(inst, 2)
    assert routes == best
    assert evaluate(inst, routes, 2).objective == pytest.approx(value)
    assert all(len(r) <= 2 for r in routes.values())
    # the horizon is passed on: with one task per robot, two of the four are left out
    one = brute_force_routes(inst, 1)
    assert sorted(len(r) for r in one.values()) == [1, 1]
    assert evaluate(inst, one, 1).objective == pytest.approx(brute_force(inst, 1)[0])


def test_method_planner_prepare_applies_the_commands_and_lets_commands_on_done_tasks_lapse() -> None:
    full = _line([1.0, 9.0], [0.0, 10.0])
    inst = Instance(robots=full.robots, tasks=full.tasks[1:], horizon=3)  # t1 is already done
    cmds = [Assign(task="t1", robot="r1"), Assign(task="t2", robot="r2")]
    prep = MethodPlanner().prepare(inst, cmds, done=("t1",))
    assert prep.directives.lapsed == ("#0 assign t1 to r1: task t1 is done",)
    assert [r.label for r in prep.requirements] == ["#1 assign t2 to r2"]
    assert prep.instance == prepare(inst, cmds, ("t1",)).instance
    with pytest.raises(Exception, match="unknown task 't1'"):
        MethodPlanner().prepare(inst, cmds)


def test_planner_conflict_names_a_minimal_set_or_a_precedence_cycle() -> None:
    inst = _line([1.0, 2.0, 9.0], [0.0, 10.0])
    # r1 reaches t1 at 2 and t2 at 4; r2 reaches t2 at 9: both deadlines cannot hold
    cmds = [Assign(task="t1", deadline=2.5), Assign(task="t2", deadline=3.5), Assign(task="t3", robot="r2")]
    assert Planner().conflict(prepare(inst, cmds)) == [
        "#0 assign t1 to any robot by t=2.5",
        "#1 assign t2 to any robot by t=3.5",
    ]
    cycle = [
        Precede(before="t1", after="t2"),
        Precede(before="t2", after="t1"),
        Assign(task="t3", robot="r2"),
    ]
    assert Planner().conflict(prepare(inst, cycle)) == ["#0 t1 before t2", "#1 t2 before t1"]
    assert Planner().conflict(prepare(inst, [Assign(task="t3", robot="r2")])) == []


def test_peer_method_plan_names_the_commands_it_could_not_translate() -> None:
    pytest.importorskip("ortools")
    inst = _line([1.0, 2.0, 9.0], [0.0, 10.0])
    soft = DifferentRobots(tasks=("t1", "t2"), hard=False)
    plan = solve(inst, 3, [soft], method="ortools", time_limit=0.5, seed=0)
    assert plan.message.endswith(
        "untranslated: #0 t1, t2 on different robots (soft): soft constraint objects have no routing form"
    )
    assert sorted(t for r in plan.routes.values() for t in r) == ["t1", "t2", "t3"]
    # with nothing untranslated the peer's own message is kept as is
    assert "untranslated" not in solve(inst, 3, [], method="ortools", time_limit=0.5, seed=0).message


# ----------------------------------------------------------------------------- deprecated shims


def _shims() -> list[tuple[str, str]]:
    out = []
    for path in sorted((ROOT / "tasking").rglob("*.py")):
        head = path.read_text(encoding="utf-8").split("\n", 1)[0]
        m = re.match(r'"""Deprecated import path: moved to :mod:`([\w.]+)`', head)
        if m:
            rel = path.relative_to(ROOT).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            out.append((".".join(parts), m.group(1)))
    return out


SHIMS = _shims()


def test_the_shim_list_is_complete() -> None:
    assert len(SHIMS) == 19 and ("tasking.backends.scip", "tasking.planning.backends.scip") in SHIMS


@pytest.mark.parametrize(("old", "new"), SHIMS, ids=[s[0] for s in SHIMS])
def test_every_shim_resolves_names_outside_all_through_the_new_module(old: str, new: str) -> None:
    try:
        target = importlib.import_module(new)
    except ImportError as exc:  # an optional extra (cvxpy, pyvrp) is missing
        pytest.skip(str(exc))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        shim = importlib.import_module(old)
    own = set(vars(shim))
    names = sorted(n for n in vars(target) if not n.startswith("__") and n not in own)
    assert names, f"{new} has no name outside __all__ to look up"
    for name in names:
        assert getattr(shim, name) is getattr(target, name), name
    with pytest.raises(AttributeError):
        shim.no_such_name_anywhere  # noqa: B018
