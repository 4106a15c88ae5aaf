"""``tasking supervise`` (in-process robots) and ``tasking robot``: results and one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tasking.cli import main

SCENARIO = str(Path(__file__).resolve().parent.parent / "instances" / "scenarios" / "two_rooms.json")


def _strict(text: str) -> dict[str, object]:
    def bad(name: str) -> object:
        raise ValueError(name)

    out = json.loads(text, parse_constant=bad)
    assert isinstance(out, dict)
    return out


def test_supervise_in_process_runs_every_robot_agent_to_the_end(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["supervise", SCENARIO, "--speed", "40", "--allocator", "greedy", "--json"]) == 0
    out = _strict(capsys.readouterr().out)
    assert out["finished"] == "complete"
    assert out["tasks_done"] == 18 and out["remaining"] == []
    net = out["network"]
    assert isinstance(net, dict) and net["rejected"] == 0
    robots = net["robots"]
    assert set(robots) == {"uav1", "uav2"}
    assert all(
        r["duplicates"] == 0 and r["received"] > 0 and r["plan_applied"] == r["plan"] for r in robots.values()
    )
    assert out["policies_robots"] == {"uav1": 1, "uav2": 1}
    # each task done exactly once, by one robot
    from tasking.sim import load_scenario

    routes = out["routes"]
    assert isinstance(routes, dict)
    assert sorted(t for ts in routes.values() for t in ts) == sorted(
        t.id for t in load_scenario(SCENARIO).world.tasks
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["supervise", SCENARIO, "--transport", "zenoh"], "--listen: is required with --transport zenoh"),
        (["supervise", SCENARIO, "--listen", "tcp/127.0.0.1:1"], "--listen: applies to --transport zenoh"),
        (
            ["robot", SCENARIO, "--robot", "nobody", "--connect", "tcp/127.0.0.1:1"],
            "robot: no robot 'nobody'",
        ),
        (
            ["robot", SCENARIO, "--robot", "uav1", "--connect", "localhost"],
            "connect: must be a Zenoh endpoint",
        ),
        (
            ["console", "--replay", "x.sqlite", "--transport", "zenoh"],
            "--transport: does not apply to a replay",
        ),
    ],
)
def test_bad_input_is_one_line(argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
