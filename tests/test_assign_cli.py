"""``tasking assign``: JSON keys, exit codes and error lines (parser built here, as cli.py will)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import strict_json

from tasking.allocation.allocators import ALLOCATOR_NAMES, get_allocator
from tasking.cli import assign as assign_cli

ROOT = Path(__file__).resolve().parents[1]
INF = math.inf

# row 0 of each robot's matrix (the costs that matter here); other rows 1
ROW0 = {"r0": [4.0, 2.0, None, 7.0], "r1": [3.0, 5.0, 1.0, 2.0], "r2": [6.0, 1.5, 2.5, None]}


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="tasking")
    sub = p.add_subparsers(dest="command", required=True)
    assign_cli.add_parser(sub)
    return p


def instance_file(tmp_path: Path, row0: dict[str, list[float | None]] | None = None) -> Path:
    row0 = row0 or ROW0
    data = {
        "name": "cli",
        "robots": [{"id": r} for r in row0],
        "tasks": [
            {"id": "a", "type": "victim"},
            {"id": "b", "type": "explore"},
            {"id": "c", "type": "explore"},
            {"id": "d", "type": "victim"},
        ],
        "costs": {r: [row, *[[1.0] * 4 for _ in range(4)]] for r, row in row0.items()},
    }
    path = tmp_path / "inst.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def commands_file(tmp_path: Path, commands: object) -> Path:
    path = tmp_path / "cmds.json"
    path.write_text(json.dumps(commands), encoding="utf-8")
    return path


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    args = parser().parse_args(["assign", *map(str, argv)])
    rc = args.handler(args)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def run_json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, dict]:
    rc, out, err = run([*argv, "--json"], capsys)
    assert err == ""
    return rc, strict_json(out)


KEYS = {
    "instance",
    "allocator",
    "robots",
    "tasks",
    "assignment",
    "total_cost",
    "calculated_cost",
    "costs",
    "conflicts",
    "refused",
    "lapsed",
    "unmet",
    "explain",
}


@pytest.mark.parametrize("name", ALLOCATOR_NAMES)
def test_json_without_commands(tmp_path, capsys, name):
    rc, out = run_json([instance_file(tmp_path), "--allocator", name], capsys)
    assert rc == 0
    assert set(out) == KEYS
    assert out["allocator"] == name
    assert out["robots"] == ["r0", "r1", "r2"] and out["tasks"] == ["a", "b", "c", "d"]
    assert out["costs"] == [ROW0["r0"], ROW0["r1"], ROW0["r2"]]  # null for inf, instance order
    C = np.array([[INF if v is None else v for v in ROW0[r]] for r in ROW0])
    expected = get_allocator(name).allocate(C).to_ids(out["robots"], out["tasks"])
    assert out["assignment"] == expected
    assert out["conflicts"] == out["refused"] == out["lapsed"] == out["unmet"] == []
    assert out["explain"] == {}


def test_hungarian_is_the_default_and_optimal(tmp_path, capsys):
    rc, out = run_json([instance_file(tmp_path)], capsys)
    assert rc == 0 and out["allocator"] == "hungarian"
    assert out["assignment"] == {"r0": "b", "r1": "d", "r2": "c"}  # 2 + 2 + 2.5
    assert out["total_cost"] == out["calculated_cost"] == 6.5


def test_commands_modify_costs_and_steer_the_allocation(tmp_path, capsys):
    cmds = [
        {"kind": "forbid", "robots": ["r0"], "task_types": ["explore"]},
        {"kind": "interrupt", "robot": "r2"},
        {"kind": "assign", "task": "b", "robot": "r2"},
        {"kind": "prefer", "robots": ["r1"], "tasks": ["a"], "factor": 0.5},
    ]
    for name in ALLOCATOR_NAMES:
        rc, out = run_json(
            [instance_file(tmp_path), "--commands", commands_file(tmp_path, cmds), "--allocator", name],
            capsys,
        )
        assert rc == 0
        assert out["assignment"]["r2"] == "b"  # the interrupted robot does its newer assignment only
        assert out["assignment"]["r0"] in ("a", "d")  # r0 may not explore
        assert out["costs"][2] == [None, 0.0, None, None]
        assert out["costs"][0] == [4.0, None, None, 7.0]
        assert out["costs"][1] == [1.5, None, 1.0, 2.0]
        assert out["explain"]["r2"]["a"] == "#1 interrupt r2"
        assert out["explain"]["r1"]["a"] == "soft cost factor x0.5"
        assert out["explain"]["r0"]["b"] == "#2 assign b to r2"
        assert out["unmet"] == []


def test_conflicting_hard_commands_exit_2_refusing_the_newest(tmp_path, capsys):
    cmds = [
        {"kind": "assign", "task": "a", "robot": "r0"},
        {"kind": "assign", "task": "c", "robot": "r1"},
        {"kind": "assign", "task": "d", "robot": "r0"},  # r0 cannot do a and d at once
    ]
    rc, out = run_json([instance_file(tmp_path), "--commands", commands_file(tmp_path, cmds)], capsys)
    assert rc == 2
    assert out["refused"] == ["#2 assign d to r0"]
    assert out["conflicts"] == [
        "'#0 assign a to r0', '#2 assign d to r0' cannot all hold: "
        "a robot does one task at a time, and the allowed robots are bound to other tasks"
    ]
    assert out["assignment"] == {"r0": "a", "r1": "c", "r2": "b"}  # allocated with the kept commands
    assert out["costs"][0] == [0.0, None, None, None]
    assert out["unmet"] == []


def test_a_task_assigned_to_two_robots_conflicts(tmp_path, capsys):
    cmds = [{"kind": "assign", "task": "a", "robot": "r0"}, {"kind": "assign", "task": "a", "robot": "r2"}]
    rc, out = run_json([instance_file(tmp_path), "--commands", commands_file(tmp_path, cmds)], capsys)
    assert rc == 2 and out["refused"] == ["#1 assign a to r2"]
    assert out["assignment"]["r0"] == "a"


def test_lapsed_and_deleted(tmp_path, capsys):
    cmds = [
        {"kind": "assign", "task": "a", "robot": "r0"},
        {"kind": "interrupt", "robot": "r0"},  # the assignment lapses
        {"kind": "assign", "task": "d", "robot": "r1"},
        {"kind": "delete_task", "task": "d"},  # commands about a deleted task lapse
        {
            "kind": "add_task",
            "task": {"id": "e"},
            "costs_from": {"r0": [9, 1, 1, 1], "r1": [0.5, 1, 1, 1], "r2": [8, 1, 1, 1]},  # m = 3 by now
            "costs_to": {"r0": [1, 1, 1], "r1": [1, 1, 1], "r2": [1, 1, 1]},
        },
    ]
    rc, out = run_json([instance_file(tmp_path), "--commands", commands_file(tmp_path, cmds)], capsys)
    assert rc == 0
    assert out["tasks"] == ["a", "b", "c", "e"]
    assert sorted(out["lapsed"]) == [
        "#0 assign a to r0: overridden by a newer forbid or interrupt",
        "#2 assign d to r1: task d is done",
    ]
    assert out["assignment"]["r0"] is None
    assert out["assignment"]["r1"] == "e"


def test_text_output(tmp_path, capsys):
    cmds = [{"kind": "assign", "task": "a", "robot": "r0"}, {"kind": "assign", "task": "b", "robot": "r0"}]
    rc, out, err = run([instance_file(tmp_path), "--commands", commands_file(tmp_path, cmds)], capsys)
    assert rc == 2 and err == ""
    lines = out.splitlines()
    assert lines[0] == "instance cli: 3 robots, 4 tasks; allocator hungarian"
    assert lines[1] == "  r0 -> a  cost 0  (#0 assign a to r0)"
    assert "  refused: #1 assign b to r0" in lines
    assert any(x.startswith("  conflict: '#0 assign a to r0', '#1 assign b to r0'") for x in lines)


def test_shipped_instance(capsys):
    rc, out = run_json([ROOT / "instances" / "two_robots_explicit.json", "--allocator", "auction"], capsys)
    assert rc == 0 and None in [v for row in out["costs"] for v in row]  # an impossible move prints null


@pytest.mark.parametrize(
    ("setup", "message"),
    [
        (lambda tmp: ["missing.json"], "missing.json: cannot be read"),
        (
            lambda tmp: [instance_file(tmp), "--commands", commands_file(tmp, [{"kind": "teleport"}])],
            "commands[0].kind: unknown kind 'teleport'",
        ),
        (
            lambda tmp: [
                instance_file(tmp),
                "--commands",
                commands_file(tmp, [{"kind": "assign", "task": "zz"}]),
            ],
            "unknown task 'zz'",
        ),
        (
            lambda tmp: [
                instance_file(tmp),
                "--commands",
                commands_file(tmp, [{"kind": "interrupt", "robot": "r9"}]),
            ],
            "unknown robot 'r9'",
        ),
        (lambda tmp: [instance_file(tmp), "--commands", tmp / "none.json"], "none.json: cannot be read"),
        (
            lambda tmp: [instance_file(tmp), "--commands", commands_file(tmp, {"kind": "assign"})],
            "must be a JSON list",
        ),
    ],
)
def test_bad_input_exits_1_with_one_line(tmp_path, capsys, setup, message):
    rc, out, err = run(setup(tmp_path), capsys)
    assert rc == 1 and out == ""
    assert err.startswith("tasking: error: ") and err.count("\n") == 1
    assert message in err
    assert "Traceback" not in err


def test_bad_instance_json(tmp_path, capsys):
    path = tmp_path / "bad.json"
    path.write_text('{"robots": [{"id": "r0"}], "tasks": [{"id": "a", "revenue": -1}]}', encoding="utf-8")
    rc, _, err = run([path], capsys)
    assert rc == 1 and "task a.revenue: must be >= 0" in err and err.count("\n") == 1


def test_parser_options():
    p = parser()
    args = p.parse_args(["assign", "x.json", "--allocator", "priority", "--commands", "c.json", "--json"])
    assert args.allocator == "priority" and args.commands == Path("c.json") and args.json
    assert args.handler is assign_cli.run
    with pytest.raises(SystemExit):
        p.parse_args(["assign", "x.json", "--allocator", "optimal"])
