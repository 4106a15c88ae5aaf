"""Recency on pairs, mission edits and supervisor authority (thesis 5.3.2, 5.3.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tasking.commands import (
    AddTask,
    Assign,
    CommandError,
    DeleteTask,
    Forbid,
    Interrupt,
    ModifyTask,
    Prefer,
    Resume,
    UnlockTask,
    command_from_dict,
    command_to_dict,
    commands_from_json,
)
from tasking.commands.application import prepare
from tasking.commands.recency import CommandLog, MissionState
from tasking.instance import Instance, Robot, Task


def inst() -> Instance:
    robots = (Robot("r0", location=(0.0, 0.0)), Robot("r1", location=(5.0, 0.0)))
    tasks = (
        Task("a", "victim", revenue=10, location=(1.0, 0.0)),
        Task("b", "explore", revenue=10, location=(2.0, 0.0)),
        Task("c", "victim", revenue=10, location=(3.0, 0.0)),
    )
    return Instance(robots=robots, tasks=tasks, horizon=2)


def resolve(*cmds, done=()):
    return CommandLog(cmds).resolve(inst(), done)


def test_forbid_then_prefer_means_prefer_and_back():
    d = resolve(
        Forbid(robots=("r0",), task_types=("victim",)), Prefer(robots=("r0",), tasks=("a",), factor=0.5)
    )
    assert not d.forbidden[0, 0] and d.cost_factor[0, 0] == 0.5
    assert d.forbidden[0, 2]  # the pair the prefer did not touch stays forbidden
    d = resolve(Prefer(robots=("r0",), tasks=("a",), factor=0.5), Forbid(robots=("r0",), tasks=("a",)))
    assert d.forbidden[0, 0] and d.cost_factor[0, 0] == 1.0


def test_newest_preference_sets_the_factor():
    d = resolve(Prefer(tasks=("b",), factor=0.5), Prefer(tasks=("b",), factor=2.0))
    assert np.all(d.cost_factor[:, 1] == 2.0)


def test_interrupt_then_assign_holds_for_that_task_only():
    d = resolve(Interrupt(robot="r1"), Assign(task="b", robot="r1"))
    assert d.interrupted[1]
    assert list(d.forbidden[1]) == [True, False, True]
    assert [a.task for a in d.assignments] == [1]
    # once b is done, r1 is interrupted for everything again and the assignment lapses
    left = inst().advance(["b"], {"r1": "b"}, 3.0)
    d2 = CommandLog((Interrupt(robot="r1"), Assign(task="b", robot="r1"))).resolve(left, done=["b"])
    assert d2.forbidden[1].all() and d2.assignments == ()
    assert d2.lapsed == ("#1 assign b to r1: task b is done",)


def test_assign_then_interrupt_lapses():
    d = resolve(Assign(task="b", robot="r1"), Interrupt(robot="r1"))
    assert d.assignments == () and d.forbidden[1].all()
    assert d.lapsed == ("#0 assign b to r1: overridden by a newer forbid or interrupt",)
    d = resolve(Assign(task="b", robot="r1"), Interrupt(robot="r1"), Resume(robot="r1"))
    assert not d.forbidden.any() and d.assignments == () and not d.interrupted.any()


def test_assign_newer_than_forbid_holds_on_that_pair():
    d = resolve(Forbid(robots=("r0",)), Assign(task="c", robot="r0"))
    assert list(d.forbidden[0]) == [True, True, False]
    assert d.assignments[0].robots == (0,)
    assert d.labels[d.forbid_source[0, 0]] == "#0 forbid r0 from all tasks"


def test_assign_to_any_robot_keeps_the_robots_it_may_use():
    d = resolve(Forbid(robots=("r0",), tasks=("a",)), Assign(task="a"))
    assert d.assignments[0].robots == (0, 1)  # newer than the forbid on (r0, a)
    d = resolve(Assign(task="a"), Forbid(robots=("r0",), tasks=("a",)))
    assert d.assignments[0].robots == (1,)


def test_hard_commands_become_labelled_requirements():
    d = resolve(Forbid(robots=("r1",), tasks=("a", "b")), Assign(task="c", robot="r0", within_first=1))
    reqs = d.requirements()
    assert [r.label for r in reqs] == ["#0 forbid r1 from tasks a, b", "#1 assign c to r0 within its first 1"]


def test_unknown_ids_are_named():
    with pytest.raises(CommandError, match="unknown robot 'zz'"):
        resolve(Interrupt(robot="zz"))
    with pytest.raises(CommandError, match="unknown task 'q'"):
        resolve(Assign(task="q"))
    with pytest.raises(CommandError, match="no task has type 'cargo'"):
        resolve(Prefer(task_types=("cargo",)))


def test_mission_edits_add_delete_modify():
    log = CommandLog(
        (
            AddTask(task=Task("d", "explore", revenue=5, location=(4.0, 0.0))),
            DeleteTask(task="a"),
            ModifyTask(task="b", set={"t_max": 12.0, "location": (2.0, 1.0)}),
        )
    )
    st = log.apply_edits(inst())
    assert [t.id for t in st.instance.tasks] == ["b", "c", "d"]
    b = st.instance.tasks[0]
    assert b.t_max == 12.0 and b.location == (2.0, 1.0)
    assert st.instance.costs[0, 0, 0] == pytest.approx(math.hypot(2.0, 1.0))  # geometry recomputed
    assert st.locks == {"b": frozenset({"t_max", "location"})}


def test_add_task_with_explicit_costs():
    base = Instance(robots=(Robot("r"),), tasks=(Task("a"),), costs=[[[3.0], [0.0]]])
    st = MissionState(base).apply(
        AddTask(task=Task("n"), costs_from={"r": [4.0, 2.0]}, costs_to={"r": [1.0]})
    )
    assert st.instance.costs[0].tolist() == [[3.0, 4.0], [0.0, 2.0], [1.0, 0.0]]
    with pytest.raises(CommandError, match="needs costs_from and costs_to"):
        MissionState(base).apply(AddTask(task=Task("n")))


def test_supervisor_fields_are_locked_against_robot_updates():
    st = CommandLog((ModifyTask(task="b", set={"location": (9.0, 9.0)}),)).apply_edits(inst())
    st2, refused = st.robot_update("b", {"location": (2.5, 0.0), "revenue": 20})
    assert refused == ("location",)
    assert st2.instance.tasks[1].location == (9.0, 9.0) and st2.instance.tasks[1].revenue == 20
    st3 = st2.apply(UnlockTask(task="b"))
    st4, refused = st3.robot_update("b", {"location": (2.5, 0.0)})
    assert refused == () and st4.instance.tasks[1].location == (2.5, 0.0)


def test_modify_errors_name_the_field():
    with pytest.raises(CommandError, match="set.speed"):
        ModifyTask(task="b", set={"speed": 3})
    with pytest.raises(CommandError, match="t_min"):
        CommandLog((ModifyTask(task="b", set={"t_min": 50.0, "t_max": 10.0}),)).apply_edits(inst())


def test_json_round_trip_of_every_kind():
    data = [
        {"kind": "assign", "task": "a", "robot": "r0", "within_first": 1, "hard": True},
        {"kind": "forbid", "robots": ["r1"], "tasks": ["a"], "task_types": ["victim"], "hard": True},
        {"kind": "interrupt", "robot": "r1"},
        {"kind": "resume", "robot": "r1"},
        {"kind": "prefer", "robots": ["r0"], "task_types": ["explore"], "factor": 0.5},
        {"kind": "group", "tasks": ["a", "b"], "min_tasks": 2, "hard": True},
        {"kind": "exclude_sequence", "pairs": [["a", "b"]], "hard": True},
        {"kind": "add_task", "task": {"id": "t99", "type": "explore", "revenue": 40, "location": [3, 4]}},
        {"kind": "delete_task", "task": "c"},
        {"kind": "modify_task", "task": "b", "set": {"t_max": 120}},
        {"kind": "unlock_task", "task": "b", "fields": ["t_max"]},
    ]
    cmds = commands_from_json(data)
    again = [command_from_dict(command_to_dict(c)) for c in cmds]
    assert again == cmds
    with pytest.raises(CommandError, match="two commands share a stamp"):
        CommandLog((Resume(robot="r0", stamp=1), Resume(robot="r1", stamp=1)))


def test_commands_about_a_deleted_task_lapse():

    prep = prepare(inst(), [Assign(task="a", robot="r0"), DeleteTask(task="a")])
    assert prep.directives.lapsed == ("#0 assign a to r0: task a is done",)
    assert [t.id for t in prep.instance.tasks] == ["b", "c"]


def test_newer_soft_interrupt_replaces_a_hard_one():
    d = resolve(Interrupt(robot="r0"), Interrupt(robot="r0", hard=False, factor=3.0))
    assert not d.interrupted[0] and not d.forbidden[0].any()
    assert np.all(d.cost_factor[0] == 3.0)


def test_all_robot_and_subset_commands_combine_by_recency():
    d = resolve(
        Prefer(tasks=("a",), factor=0.5),
        Forbid(robots=("r1",), tasks=("a",)),
        Prefer(task_types=("victim",), factor=2.0),
    )
    assert d.cost_factor[:, 0].tolist() == [2.0, 2.0] and not d.forbidden.any()
    d = resolve(Prefer(robots=("r1",), tasks=("a",), factor=0.5), Forbid(tasks=("a",)))
    assert d.forbidden[:, 0].tolist() == [True, True]
    d = resolve(Forbid(tasks=("a",)), Prefer(robots=("r1",), tasks=("a",), factor=0.5))
    assert d.forbidden[:, 0].tolist() == [True, False] and d.cost_factor[1, 0] == 0.5
