import json
from pathlib import Path

import pytest
from conftest import strict_json

from tasking.cli import EXIT_INFEASIBLE, main
from tasking.cli.common import exit_code as _exit_code
from tasking.io import load_instance
from tasking.plan import Plan, Status, evaluate, validate

ROOT = Path(__file__).resolve().parents[1]
TWO = str(ROOT / "instances" / "two_robots_explicit.json")


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_json_has_the_documented_keys(capsys):
    code, out, err = run(capsys, "solve", TWO, "--json")
    assert code == 0, err
    data = strict_json(out)
    for key in (
        "status",
        "objective",
        "routes",
        "completion_times",
        "model",
        "solve_seconds",
        "backend",
        "formulation",
    ):
        assert key in data
    assert data["status"] == "optimal"
    assert data["objective"] == pytest.approx(-29.0)
    assert data["routes"] == {"a": ["t3", "t4"], "b": ["t1", "t2"]}
    assert set(data["model"]) >= {"rows", "cols", "nnz"}
    # the default method is auto: CP-SAT on the circuit model for a small instance without time windows
    assert data["method"] == "circuit/cpsat" and data["reason"].startswith("auto (small)")
    assert data["formulation"] == "circuit" and data["backend"] == "cpsat"


def test_solve_json_plan_validates(capsys):
    code, out, _ = run(capsys, "solve", TWO, "--json", "--horizon", "1")
    data = strict_json(out)
    inst = load_instance(TWO)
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
    assert code == 0 and validate(inst, plan) == []
    assert data["objective"] == pytest.approx(-16.0)


def test_solve_human_output_lists_routes(capsys):
    code, out, _ = run(capsys, "solve", TWO, "--formulation", "thesis")
    assert code == 0
    assert "status optimal" in out and "a:" in out and "b:" in out


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["solve", "missing.json"], "missing.json: cannot be read"),
        (["solve", "{nan}"], "costs.a[0][1]: is NaN"),
        (["solve", "{notjson}"], "is not valid JSON"),
        (["solve", TWO, "--horizon", "0"], "--horizon"),
        (["solve", TWO, "--time-limit", "-1"], "--time-limit"),
        (["solve", TWO, "--formulation", "nope"], "--formulation"),
        (["stats", TWO, "--horizons", "3-x"], "--horizons"),
        (["mission", TWO, "--commit", "0"], "--commit"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_exit_1(capsys, tmp_path, argv, needle):
    nan = tmp_path / "nan.json"
    nan.write_text(
        '{"robots": [{"id": "a"}], "tasks": [{"id": "t"}, {"id": "u"}],'
        ' "costs": {"a": [[1, NaN], [0, 1], [1, 0]]}}'
    )
    notjson = tmp_path / "bad.json"
    notjson.write_text("{robots")
    argv = [a.format(nan=nan, notjson=notjson) for a in argv]
    code, out, err = run(capsys, *argv)
    assert code == 1
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("tasking: error:") and needle in lines[0]
    assert "Traceback" not in err


def write(tmp_path, name, data):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return str(path)


def test_solve_with_commands(capsys, tmp_path):
    cmds = write(tmp_path, "c.json", [{"kind": "assign", "task": "t1", "robot": "a", "within_first": 1}])
    code, out, err = run(capsys, "solve", TWO, "--commands", cmds, "--json")
    data = strict_json(out)
    assert code == 0, err
    assert data["routes"]["a"][0] == "t1"
    assert data["refused"] == [] and data["lapsed"] == []


def test_conflicting_commands_exit_2_with_explanation(capsys, tmp_path):
    cmds = write(
        tmp_path,
        "c.json",
        [
            {"kind": "assign", "task": "t1", "robot": "a", "within_first": 1},
            {"kind": "forbid", "robots": ["a"], "tasks": ["t1"]},
            {"kind": "assign", "task": "t1", "robot": "a"},
            {"kind": "assign", "task": "t1", "robot": "b"},
        ],
    )
    code, out, _ = run(capsys, "solve", TWO, "--commands", cmds, "--on-infeasible", "explain", "--json")
    data = strict_json(out)
    assert code == 2 and data["status"] == "infeasible"
    assert data["explanation"] == [
        "conflicting command: #2 assign t1 to a",
        "conflicting command: #3 assign t1 to b",
    ]
    code, out, _ = run(capsys, "solve", TWO, "--commands", cmds, "--json")
    data = strict_json(out)
    assert code == 0 and data["status"] == "optimal" and "t1" in data["routes"]["a"]
    assert data["lapsed"] == [
        "#0 assign t1 to a within its first 1: overridden by a newer forbid or interrupt"
    ]
    assert len(data["refused"]) == 1 and data["refused"][0].startswith("#3 assign t1 to b")
    code, out, _ = run(capsys, "solve", TWO, "--commands", cmds, "--on-infeasible", "slack", "--json")
    data = strict_json(out)
    assert code == 0 and len(data["violated"]) == 1


@pytest.mark.parametrize(
    ("commands", "needle"),
    [
        ({"kind": "assign"}, "must be a JSON list"),
        ([{"kind": "teleport", "robot": "a"}], "commands[0].kind: unknown kind 'teleport'"),
        ([{"kind": "assign", "task": "t9", "robot": "a"}], "unknown task 't9'"),
        ([{"kind": "interrupt", "robot": "zz"}], "unknown robot 'zz'"),
        ([{"kind": "forbid", "task_types": ["nope"]}], "no task has type 'nope'"),
        ([{"kind": "assign", "task": "t1", "within_first": 0}], "commands[0].within_first"),
    ],
)
def test_bad_commands_are_one_line_errors(capsys, tmp_path, commands, needle):
    path = write(tmp_path, "c.json", commands)
    code, out, err = run(capsys, "solve", TWO, "--commands", path)
    assert code == 1 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err, err


def test_mission_with_commands_lapses_after_the_task_is_done(capsys, tmp_path):
    cmds = write(tmp_path, "c.json", [{"kind": "assign", "task": "t4", "robot": "b", "within_first": 1}])
    code, out, _ = run(capsys, "mission", TWO, "--horizon", "1", "--commands", cmds, "--json")
    data = strict_json(out)
    assert code == 0
    assert data["steps"][0]["executed"]["b"] == ["t4"]
    assert data["steps"][1]["lapsed"] == ["#0 assign t4 to b within its first 1: task t4 is done"]


def test_stats_json_for_thesis_matches_table_7_1_columns(capsys):
    code, out, _ = run(
        capsys,
        "stats",
        str(ROOT / "instances" / "two_rooms.json"),
        "--formulation",
        "thesis",
        "--horizons",
        "1-3",
        "--json",
    )
    assert code == 0
    rows = strict_json(out)
    assert [r["horizon"] for r in rows] == [1, 2, 3]
    assert [r["cols"] for r in rows] == [940, 978, 1016]
    assert [r["rows"] for r in rows] == [2262, 2952, 3642]
    for r in rows:
        assert {"nnz", "presolved_rows", "presolved_cols", "presolved_nnz"} <= set(r)
        assert 0 < r["presolved_rows"] <= r["rows"]


def test_mission_json(capsys):
    code, out, _ = run(capsys, "mission", TWO, "--horizon", "1", "--json")
    assert code == 0
    data = strict_json(out)
    for key in ("mission_time", "travel_cost", "calc_seconds", "steps", "routes"):
        assert key in data
    done = sorted(t for ts in data["routes"].values() for t in ts)
    assert done == ["t1", "t2", "t3", "t4"]
    assert len(data["steps"]) == 2 and all("routes" in s for s in data["steps"])


def test_write_model_mps_and_lp(capsys, tmp_path):
    for suffix in (".mps", ".lp"):
        path = tmp_path / f"model{suffix}"
        code, _, err = run(capsys, "solve", TWO, "--write-model", str(path), "--json")
        assert code == 0, err
        text = path.read_text()
        assert "f1_i0_b2" in text  # named columns
    code, _, err = run(capsys, "solve", TWO, "--write-model", str(tmp_path / "m.txt"))
    assert code == 1 and ".mps or .lp" in err


def test_exit_codes():
    assert _exit_code(Status.OPTIMAL) == 0 and _exit_code(Status.FEASIBLE) == 0
    assert _exit_code(Status.INFEASIBLE) == EXIT_INFEASIBLE == 2
    assert _exit_code(Status.NO_SOLUTION) == 3


def test_thesis_big_m_makes_zero_revenue_infeasible_and_explains_it(capsys, tmp_path):
    """Defect (b): with rho = 0 the thesis's M = t_now + rho*n*p is 0, so (5.17) binds
    for every ordered pair and the model is infeasible; the exact model is not."""
    path = tmp_path / "zero.json"
    path.write_text(
        json.dumps(
            {
                "horizon": 2,
                "robots": [{"id": "r", "location": [0, 0]}],
                "tasks": [{"id": "a", "location": [1, 0]}, {"id": "b", "location": [2, 0]}],
            }
        )
    )
    code, out, _ = run(capsys, "solve", str(path), "--formulation", "thesis", "--json")
    data = strict_json(out)
    assert code == 2 and data["status"] == "infeasible"
    assert any(line.startswith("(5.17)[") for line in data["explanation"])
    code, out, _ = run(capsys, "solve", str(path), "--json")
    assert code == 0 and strict_json(out)["objective"] == 0.0


def test_events_replay_is_wired_into_the_main_cli(capsys):
    ev = ROOT / "instances" / "events"
    code, out, _ = run(
        capsys,
        "events",
        "replay",
        str(ev / "soccer_referee.jsonl"),
        "--rules",
        str(ev / "soccer_rules.json"),
        "--policies",
        str(ev / "soccer_policies.json"),
        "--json",
    )
    assert code == 0
    assert strict_json(out.strip().splitlines()[-1])["summary"]["events"] == 160
    code, out, err = run(capsys, "events", "replay", "missing.jsonl")
    assert code == 1 and "missing.jsonl" in err and len(err.strip().splitlines()) == 1


LARGE = str(ROOT / "instances" / "uniform_10x100.json")


def _valid(path: str, data: dict) -> None:
    ev = evaluate(load_instance(path), data["routes"])
    assert ev.violations == () and ev.objective == pytest.approx(data["objective"])


def test_anytime_lns_plans_the_shipped_large_instance(capsys):
    code, out, err = run(capsys, "anytime", LARGE, "--method", "lns", "--time-limit", "0.5", "--json")
    assert code == 0, err
    data = strict_json(out)
    assert data["status"] == "feasible" and data["backend"] == "lns"
    assert sum(len(r) for r in data["routes"].values()) > 50
    _valid(LARGE, data)


def test_anytime_portfolio_is_the_default_and_names_its_winner(capsys):
    pytest.importorskip("pyvrp")
    code, out, err = run(capsys, "anytime", TWO, "--time-limit", "0.4", "--json")
    assert code == 0, err
    data = strict_json(out)
    assert data["backend"] == "portfolio" and data["formulation"].startswith("portfolio:")
    assert data["objective"] == pytest.approx(-29.0)  # the proven optimum of this instance
    _valid(TWO, data)


def test_anytime_colgen_proves_the_optimum_and_refuses_hard_commands(capsys, tmp_path):
    code, out, err = run(capsys, "anytime", TWO, "--method", "colgen", "--time-limit", "30", "--json")
    assert code == 0, err
    data = strict_json(out)
    assert data["status"] == "optimal" and data["backend"] == "colgen"
    assert data["objective"] == pytest.approx(-29.0) and data["bound"] == pytest.approx(-29.0)
    _valid(TWO, data)
    cmds = tmp_path / "c.json"
    cmds.write_text(json.dumps([{"kind": "group", "tasks": ["t1", "t2"]}]))
    code, out, err = run(capsys, "anytime", TWO, "--method", "colgen", "--commands", str(cmds))
    assert code == 1 and out == "" and len(err.strip().splitlines()) == 1
    assert "--method colgen" in err and "hard commands" in err
    code, out, err = run(capsys, "anytime", LARGE, "--method", "colgen")
    assert code == 1 and "at most 62 tasks" in err and len(err.strip().splitlines()) == 1


def test_anytime_peer_lists_the_commands_it_cannot_express(capsys, tmp_path):
    pytest.importorskip("pyvrp")
    cmds = tmp_path / "c.json"
    cmds.write_text(json.dumps([{"kind": "group", "tasks": ["t1", "t2"]}]))
    code, out, err = run(
        capsys, "anytime", TWO, "--method", "pyvrp", "--time-limit", "0.3", "--commands", str(cmds), "--json"
    )
    data = strict_json(out)
    assert any("group" in line.lower() for line in data["untranslated"]), data["untranslated"]


def test_anytime_bad_input_is_one_line(capsys, tmp_path, monkeypatch):
    cmds = tmp_path / "c.json"
    cmds.write_text(json.dumps([{"kind": "group", "tasks": ["t1", "t2"]}]))
    code, out, err = run(capsys, "anytime", TWO, "--method", "lns", "--commands", str(cmds))
    assert code == 1 and out == "" and len(err.strip().splitlines()) == 1 and "--method lns" in err
    code, out, err = run(capsys, "anytime", TWO, "--method", "cplex")
    assert code == 1 and "--method" in err and len(err.strip().splitlines()) == 1
    code, out, err = run(capsys, "anytime", TWO, "--seed", "-1")
    assert code == 1 and "--seed" in err
    import tasking.planning.peers

    monkeypatch.setattr(tasking.planning.peers, "peer_available", lambda name: False)
    code, out, err = run(capsys, "anytime", TWO, "--method", "ortools")
    assert code == 1 and "not installed" in err and len(err.strip().splitlines()) == 1
