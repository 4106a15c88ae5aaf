"""Every input path survives mutated and extreme input (issue 17).

The shipped files are mutated at random (a wrong type at any path, a deleted field, NaN, +-1e308,
"inf", a long string, nested lists, a wrapped value) and fed to the loaders, to the CLI verbs that
read them (in process, plus two subprocess runs for the exit code and stderr) and to the console
API.  Each mutated document gives either a valid result or a one-line error naming the problem:
never a traceback, never a warning, never a partial output file, never a changed input file.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tasking.arena import ArenaError, arena_from_dict, load_arena, parse_arena
from tasking.cli import main
from tasking.commands import CommandError, load_commands
from tasking.events import EventError, load_policies, load_rules
from tasking.events.replay import read_stream
from tasking.events.tags import TagRegistry
from tasking.instance import InstanceError
from tasking.io import load_instance
from tasking.jsonfile import MAX_BYTES, MAX_DEPTH, read_json
from tasking.planning.peers import PeerError
from tasking.sim import SimError, load_scenario

ROOT = Path(__file__).resolve().parents[1]
INST = ROOT / "instances"
FUZZ = settings(  # derandomized: the same documents on every run (the suite stays deterministic)
    max_examples=25,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[
        HealthCheck.function_scoped_fixture,
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
    ],
)
ERRORS = (InstanceError, CommandError, SimError, EventError, ArenaError, PeerError)

# a small command file over instances/two_robots_explicit.json: every kind with numbers
COMMANDS = [
    {"kind": "assign", "task": "t1", "robot": "a", "within_first": 1, "hard": True},
    {"kind": "assign", "task": "t2", "deadline": 60},
    {"kind": "forbid", "robots": ["b"], "tasks": ["t3"], "hard": True},
    {"kind": "prefer", "robots": ["a"], "task_types": ["explore"], "factor": 0.5},
    {"kind": "add_task", "task": {"id": "t9", "type": "explore", "revenue": 40, "t_max": 50}},
    {"kind": "modify_task", "task": "t4", "set": {"revenue": 12}},
    {"kind": "precede", "before": "t1", "after": "t2", "lag": 0},
    {"kind": "different_robots", "tasks": ["t3", "t4"], "hard": False, "penalty": 50},
    {"kind": "route_limit", "robots": ["b"], "max_cost": 120, "max_time": 600},
]

SPECIAL: list[Any] = [
    None,
    True,
    0,
    -1,
    1e308,
    -1e308,
    math.nan,
    math.inf,
    -math.inf,
    "inf",
    "NaN",
    "",
    "x" * 3000,
    [],
    {},
    [[[[[1]]]]],
    {"a": {"b": [1, 2]}},
    10**30,
    0.5,
    "t1",
]
values = st.sampled_from(SPECIAL) | st.integers(-(2**64), 2**64) | st.floats() | st.text(max_size=12)


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for k, v in enumerate(doc):
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))


@st.composite
def mutated(draw: st.DrawFn, doc: Any) -> Any:
    """``doc`` with one to three random mutations (replace, delete, wrap in a list, duplicate)."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(doc))
        if not paths:
            return copy.deepcopy(draw(values))
        path = draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        key = path[-1]
        op = draw(st.sampled_from(["replace", "replace", "delete", "wrap", "duplicate"]))
        if op == "delete":
            del parent[key]
        elif op == "wrap":
            parent[key] = [parent[key]]
        elif op == "duplicate" and isinstance(parent, list):
            parent.insert(key, copy.deepcopy(parent[key]))
        else:
            parent[key] = copy.deepcopy(draw(values))  # never the shared SPECIAL object itself
    return doc


def _digest(d: Path) -> dict[str, str]:
    return {
        str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest() for p in d.rglob("*") if p.is_file()
    }


def _write(path: Path, doc: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc), encoding="utf-8")  # NaN/Infinity kept: loaders must refuse them


def _one_line(msg: str) -> None:
    assert msg.strip() and "\n" not in msg.strip() and "Traceback" not in msg, msg


def _load_ok(fn: Callable[[], Any]) -> None:
    """``fn`` returns, or raises one of the named input errors in one line; no warning either way."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            fn()
        except ERRORS as exc:
            _one_line(str(exc))


def _cli(capsys: pytest.CaptureFixture[str], argv: list[str], workdir: Path) -> tuple[int, str]:
    """Run the CLI in process: an answer with an empty stderr, or exit 1 with one error line."""
    before = _digest(workdir)
    capsys.readouterr()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse
            rc = int(exc.code or 0)
    out, err = capsys.readouterr()
    assert rc in (0, 1, 2, 3), (argv, rc, err)  # ok, bad input, infeasible, no plan (cli.EXIT_*)
    if rc != 1:
        assert err == "" and out, (rc, err)
    else:
        _one_line(err)
        assert err.startswith("tasking") and ": error: " in err, err
    assert _digest(workdir) == before  # no input changed, no partial output written
    return rc, out


def _json(text: str) -> Any:
    def no(name: str) -> Any:
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=no)


# -- instances and commands ----------------------------------------------------------------------

BASE = json.loads((INST / "two_robots_explicit.json").read_text())
WINDOWS = json.loads((INST / "time_windows.json").read_text())


def test_the_command_file_of_the_fuzz_is_valid():
    with tempfile.TemporaryDirectory() as d:
        _write(Path(d) / "c.json", COMMANDS)
        assert len(load_commands(Path(d) / "c.json")) == len(COMMANDS)


@FUZZ
@given(st.one_of(mutated(BASE), mutated(WINDOWS)), mutated(COMMANDS))
def test_instance_and_command_loaders(inst, cmds):
    with tempfile.TemporaryDirectory() as d:
        _write(Path(d) / "i.json", inst)
        _write(Path(d) / "c.json", cmds)
        _load_ok(lambda: load_instance(Path(d) / "i.json"))
        _load_ok(lambda: load_commands(Path(d) / "c.json"))


@settings(FUZZ, max_examples=40)
@given(mutated(BASE), st.booleans())
def test_solve_and_assign_verbs(capsys, inst, verb_solve):
    with tempfile.TemporaryDirectory() as d:
        _write(Path(d) / "i.json", inst)
        argv = (
            ["solve", f"{d}/i.json", "--backend", "highs", "--json"]
            if verb_solve
            else ["assign", f"{d}/i.json", "--json"]
        )
        rc, out = _cli(capsys, argv, Path(d))
        if rc == 0:
            plan = _json(out)
            if verb_solve and plan["status"] == "optimal":
                assert plan["gap"] is None or plan["gap"] <= 1e-6


@settings(FUZZ, max_examples=30)
@given(mutated(COMMANDS), st.sampled_from(["solve", "assign", "mission"]))
def test_verbs_with_a_mutated_command_file(capsys, cmds, verb):
    with tempfile.TemporaryDirectory() as d:
        _write(Path(d) / "c.json", cmds)
        _write(Path(d) / "i.json", BASE)
        extra = ["--backend", "highs"] if verb != "assign" else []
        _cli(capsys, [verb, f"{d}/i.json", "--commands", f"{d}/c.json", *extra, "--json"], Path(d))


@settings(FUZZ, max_examples=12)
@given(mutated(BASE), st.sampled_from(["lns", "pyvrp", "ortools"]))
def test_anytime_verb(capsys, inst, method):
    with tempfile.TemporaryDirectory() as d:
        _write(Path(d) / "i.json", inst)
        _cli(capsys, ["anytime", f"{d}/i.json", "--method", method, "--time-limit", "0.2", "--json"], Path(d))


@pytest.mark.parametrize("value", [1e6, 1e7, 1e308])
@pytest.mark.parametrize("field", ["revenue", "cost", "idle"])
def test_extremes_are_refused_beyond_the_range_and_solved_inside(capsys, field, value):
    doc = copy.deepcopy(BASE)
    if field == "revenue":
        doc["tasks"][0]["revenue"] = value
    elif field == "cost":
        doc["costs"]["a"][1][1] = value
    else:
        doc["penalties"]["idle"] = value / 1e3 + 0.001
    with tempfile.TemporaryDirectory() as d:
        _write(Path(d) / "i.json", doc)
        for argv in (
            ["solve", "--backend", "highs"],
            ["anytime", "--method", "pyvrp", "--time-limit", "0.2"],
        ):
            rc, out = _cli(capsys, [argv[0], f"{d}/i.json", *argv[1:], "--json"], Path(d))
            inside = value <= 1e6 if field != "idle" else value / 1e3 <= 1e4
            if not inside:
                assert rc == 1  # named in the error line (checked by _cli)
            elif rc == 0:
                plan = _json(out)
                assert plan["status"] in ("optimal", "feasible", "stopped")
                assert plan["status"] != "optimal" or (plan["gap"] or 0.0) <= 1e-6


# -- scenarios and arenas -------------------------------------------------------------------------

SCENARIO = json.loads((INST / "scenarios" / "two_rooms.json").read_text())
ARENA_TEXT = (INST / "arenas" / "two_rooms.txt").read_text()
SCENARIO_FULL = {  # every optional section, so mutations reach their parsers too
    **SCENARIO,
    "planner": {"allocator": "greedy"},
    "victims": [{"task": "1", "location": [3.0, 3.0]}],
    "faults": [
        {"kind": "stuck", "time": 5.0, "robot": "uav1", "duration": 3.0},
        {"kind": "lost", "time": 9.0, "robot": "uav2"},
    ],
    "config": {"revisit_interval": 30.0, "random_victims": 1, "battery_period": 30.0, "delta_l": 0.4},
    "script": [
        {"at": 2.0, "command": {"kind": "forbid", "robots": ["uav1"], "tasks": ["2"]}},
        {
            "on": "victim.found",
            "delay": 1.0,
            "command": {"kind": "assign", "task": "{task}", "robot": "uav2"},
        },
    ],
    "commands": [{"kind": "prefer", "robots": ["uav1"], "task_types": ["explore"], "factor": 0.5}],
    "until": 100.0,
}


def _arena_doc() -> Any:
    from tasking.arena.grid import arena_to_dict

    return arena_to_dict(parse_arena(ARENA_TEXT))


def _scenario_dir(d: Path, scenario: Any, arena_text: str = ARENA_TEXT) -> Path:
    (d / "arenas").mkdir()
    (d / "arenas" / "two_rooms.txt").write_text(arena_text)
    (d / "two_rooms.json").write_text((INST / "two_rooms.json").read_text())
    _write(d / "scenarios" / "s.json", scenario)
    return d / "scenarios" / "s.json"


def test_the_full_scenario_of_the_fuzz_is_valid():
    with tempfile.TemporaryDirectory() as d:
        assert load_scenario(_scenario_dir(Path(d), SCENARIO_FULL)).until == 100.0


@settings(FUZZ, max_examples=60)
@given(st.one_of(mutated(SCENARIO), mutated(SCENARIO_FULL)))
def test_scenario_loader(scenario):
    with tempfile.TemporaryDirectory() as d:
        path = _scenario_dir(Path(d), scenario)
        _load_ok(lambda: load_scenario(path))


@settings(FUZZ, max_examples=8)
@given(mutated(SCENARIO_FULL))
def test_sim_verb(capsys, scenario):
    with tempfile.TemporaryDirectory() as d:
        path = _scenario_dir(Path(d), scenario)
        _cli(capsys, ["sim", str(path), "--allocator", "greedy", "--until", "20", "--json"], Path(d))


@FUZZ
@given(st.data())
def test_arena_files_json_and_text(data):
    doc = data.draw(mutated(_arena_doc()))
    lines = ARENA_TEXT.splitlines()
    k = data.draw(st.integers(0, len(lines) - 1))
    lines[k] = data.draw(
        st.sampled_from(
            ["", "cell: 1e308", "cell: nan", "room x: 0 0 1e308 2", "grid:", "#" * 500, "cell: -1"]
        )
    )
    with tempfile.TemporaryDirectory() as d:
        _write(Path(d) / "a.json", doc)
        (Path(d) / "a.txt").write_text("\n".join(lines))
        _load_ok(lambda: load_arena(Path(d) / "a.json"))
        _load_ok(lambda: load_arena(Path(d) / "a.txt"))
        _load_ok(lambda: arena_from_dict(doc))


# -- event files: rules, policies, tags, streams --------------------------------------------------

RULES = json.loads((INST / "events" / "usar_rules.json").read_text())
POLICIES = json.loads((INST / "events" / "usar_policies.json").read_text())
STREAM = [json.loads(x) for x in (INST / "events" / "usar_stream.jsonl").read_text().splitlines()[:40]]


@FUZZ
@given(mutated(RULES), mutated(POLICIES), mutated(RULES["tags"]))
def test_rules_policies_and_tags_loaders(rules, policies, tags):
    with tempfile.TemporaryDirectory() as d:
        _write(Path(d) / "r.json", rules)
        _write(Path(d) / "p.json", policies)
        _write(Path(d) / "t.json", tags)
        _load_ok(lambda: load_rules(Path(d) / "r.json"))
        _load_ok(lambda: load_policies(Path(d) / "p.json"))
        _load_ok(lambda: TagRegistry.load(Path(d) / "t.json"))


def _stream_text(events: list[Any]) -> str:
    return "".join(json.dumps(e) + "\n" for e in events)


@settings(FUZZ, max_examples=30)
@given(mutated(STREAM), st.sampled_from(["stream", "rules", "policies"]), mutated(RULES), mutated(POLICIES))
def test_events_replay_verb(capsys, stream, which, rules, policies):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d)
        (p / "s.jsonl").write_text(_stream_text(stream if which == "stream" else STREAM))
        _write(p / "r.json", rules if which == "rules" else RULES)
        _write(p / "p.json", policies if which == "policies" else POLICIES)
        _load_ok(lambda: read_stream(p / "s.jsonl"))
        argv = [
            "events",
            "replay",
            f"{d}/s.jsonl",
            "--rules",
            f"{d}/r.json",
            "--policies",
            f"{d}/p.json",
            "--json",
        ]
        rc, out = _cli(capsys, argv, p)
        if rc == 0:
            for line in out.splitlines():
                _json(line)


# -- the console: argument parsing and API bodies ----------------------------------------------


@settings(FUZZ, max_examples=15)
@given(mutated(POLICIES), mutated(RULES))
def test_console_verb_refuses_bad_files_before_serving(capsys, policies, rules):
    from tasking.cli.console import _mission

    with tempfile.TemporaryDirectory() as d:
        p = Path(d)
        _write(p / "p.json", policies)
        _write(p / "r.json", rules)
        scenario = str(INST / "scenarios" / "robocup2009.json")
        import argparse

        from tasking.cli.dispatch import build_parser as _parser

        args = _parser().parse_args(
            ["console", scenario, "--policies", f"{d}/p.json", "--rules", f"{d}/r.json"]
        )
        assert isinstance(args, argparse.Namespace)

        def build() -> None:
            live = _mission(args)
            live.close()

        _load_ok(build)


def test_console_verb_with_a_bad_file_prints_one_line(capsys):
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "p.json").write_text('{"default": 1e308, "policies": [[[[]]]]}')
        _cli(
            capsys,
            ["console", str(INST / "scenarios" / "robocup2009.json"), "--policies", f"{d}/p.json"],
            Path(d),
        )


@pytest.fixture(scope="module")
def console():
    pytest.importorskip("fastapi")
    pytest.importorskip("httpx")
    from dataclasses import replace

    from fastapi.testclient import TestClient

    from tasking.console.app import create_app
    from tasking.sim.live import LiveMission

    sc = load_scenario(INST / "scenarios" / "robocup2009.json")
    live = LiveMission(
        sc.world, allocator="greedy", name=sc.name, config=replace(sc.config, random_victims=0)
    )
    with TestClient(create_app(live)) as client:
        yield client, live
    live.close()


ROBOCUP_COMMANDS = [
    {"kind": "forbid", "robots": ["uav"], "tasks": ["7"]},
    {"kind": "prefer", "robots": ["uav"], "task_types": ["explore"], "factor": 2.0},
    {"kind": "add_task", "task": {"id": "x1", "type": "explore", "location": [5.5, 6.5]}},
]


@settings(FUZZ, max_examples=40)
@given(
    st.sampled_from(["/api/commands", "/api/events", "/api/policies", "/api/mission/speed"]),
    mutated(ROBOCUP_COMMANDS),
    mutated([{"type": "robot.stuck", "time": 1.0, "robot": "uav", "params": {"duration": 3.0}}]),
    mutated(POLICIES),
    mutated({"speed": 2.0}),
)
def test_console_api_bodies(console, url, cmds, events, policies, speed):
    client, live = console
    body = {
        "/api/commands": cmds,
        "/api/events": events,
        "/api/policies": policies,
        "/api/mission/speed": speed,
    }[url]
    text = json.dumps(body)
    put = url in ("/api/policies", "/api/mission/speed")
    r = (client.put if put else client.post)(
        url, content=text.encode(), headers={"content-type": "application/json"}
    )
    assert r.status_code < 500, r.text
    if r.status_code >= 400:
        detail = _json(r.text)["detail"]
        _one_line(str(detail))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        live.advance(live.snapshot()["mission"]["time"] + 0.5)  # the mission goes on with what was accepted


def test_console_api_refuses_deep_and_long_bodies(console):
    client, _ = console
    deep = "[" * 10_000 + "]" * 10_000
    r = client.post("/api/commands", content=deep.encode(), headers={"content-type": "application/json"})
    assert r.status_code == 400 and "nested" in r.json()["detail"]


# -- huge and deep documents ----------------------------------------------------------------------


def _error(path: str, problem: str) -> Exception:
    return InstanceError(path, problem)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[" * 10_000 + "]" * 10_000, f"nested deeper than {MAX_DEPTH}"),
        ('{"name": "' + "x" * 2_000_000 + '"}', "string longer than"),
        ("[" + ",".join(['{"kind": "delete_task", "task": "t1"}'] * 300_000) + "]", "more than"),
    ],
    ids=["deep", "long-string", "many-commands"],
)
def test_deep_and_huge_documents_are_refused_by_name(text, needle):
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "x.json").write_text(text)
        with pytest.raises(InstanceError, match=needle):
            read_json(Path(d) / "x.json", _error)
        with pytest.raises(CommandError):
            load_commands(Path(d) / "x.json")


def test_a_file_beyond_the_size_limit_is_refused_before_parsing():
    with tempfile.TemporaryDirectory() as d:
        big = Path(d) / "big.json"
        with big.open("wb") as fh:  # a 100 MB string: refused on its size, never parsed
            fh.write(b'{"name": "')
            fh.seek(100 * 1024 * 1024)
            fh.write(b'"}')
        assert big.stat().st_size > MAX_BYTES
        with pytest.raises(InstanceError, match="larger than 16 MiB"):
            load_instance(big)


def test_a_million_tasks_in_a_command_list_are_refused():
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "c.json"
        p.write_text("[" + ",".join(['{"kind":"delete_task","task":"t"}'] * 1_000_000) + "]")
        with pytest.raises(CommandError, match="larger than|more than"):
            load_commands(p)


# -- subprocess runs: the exit code and stderr of the real program -------------------------------


@pytest.mark.parametrize(
    ("doc", "needle"),
    [
        (
            {**BASE, "tasks": [{"id": "t1", "revenue": 1e308}, *BASE["tasks"][1:]]},
            "task t1.revenue: must be <= 1e+06",
        ),
        ([{"kind": {"a": 1}, "task": "t1"}], "commands[0].kind: must be a kind name"),
    ],
)
def test_subprocess_exit_code_and_one_line(doc, needle):
    with tempfile.TemporaryDirectory() as d:
        p = Path(d)
        if isinstance(doc, dict):
            _write(p / "i.json", doc)
            argv = ["solve", str(p / "i.json")]
        else:
            _write(p / "i.json", BASE)
            _write(p / "c.json", doc)
            argv = ["solve", str(p / "i.json"), "--commands", str(p / "c.json")]
        r = subprocess.run(
            [sys.executable, "-m", "tasking.cli", *argv], capture_output=True, text=True, timeout=120
        )
        assert r.returncode == 1 and r.stdout == ""
        assert r.stderr.count("\n") == 1 and needle in r.stderr, r.stderr
