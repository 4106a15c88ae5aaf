"""``tasking console``: bad input is one line; a real server starts, serves and stops on Ctrl-C."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from conftest import strict_json

from tasking.cli import main

pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")

SCENARIO = "instances/scenarios/robocup2009.json"
ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["console"], "give a scenario file"),
        (["console", "missing.json"], "missing.json"),
        (["console", SCENARIO, "--replay", "x.sqlite"], "--replay: takes no scenario"),
        (["console", "--replay", "nowhere.sqlite"], "nowhere.sqlite"),
        (["console", "--replay", "x.sqlite", "--allocator", "greedy"], "--allocator: does not apply"),
        (["console", SCENARIO, "--token", "short"], "--token: must have at least 8"),
        (
            ["console", SCENARIO, "--allocator", "greedy", "--backend", "highs"],
            "--allocator: cannot be combined",
        ),
        (["console", SCENARIO, "--policies", "nope.json"], "nope.json"),
        (["console", SCENARIO, "--speed", "0"], "--speed"),
    ],
)
def test_bad_input_is_one_line_and_exit_1(argv, needle, capsys):
    assert main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err


def test_a_token_is_required_off_the_loopback():
    from tasking.cli.console import token_for

    assert token_for("127.0.0.1", None, lambda: "generated!") is None
    assert token_for("::1", None, lambda: "generated!") is None
    assert token_for("0.0.0.0", None, lambda: "generated!") == "generated!"
    assert token_for("192.168.1.5", "my-own-token", lambda: "generated!") == "my-own-token"
    assert token_for("127.0.0.1", "my-own-token", lambda: "generated!") == "my-own-token"


def test_existing_log_is_refused(tmp_path, capsys):
    log = tmp_path / "old.sqlite"
    log.write_bytes(b"")
    assert main(["console", SCENARIO, "--log", str(log), "--port", "0"]) == 1
    assert "exists already" in capsys.readouterr().err


def _start(args: list[str]) -> tuple[subprocess.Popen[str], str]:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "tasking.cli", "console", *args, "--port", "0"],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    line = proc.stdout.readline()  # the URL is printed once the socket listens
    m = re.search(r"(http://127\.0\.0\.1:\d+/)", line)
    if m is None:
        proc.kill()
        raise AssertionError(f"no URL in {line!r}; stderr: {proc.stderr.read() if proc.stderr else ''}")
    return proc, m.group(1)


def _get(url: str) -> dict:
    deadline = time.monotonic() + 20
    while True:  # bounded poll until the server answers
        try:
            with urllib.request.urlopen(url, timeout=5) as r:
                return strict_json(r.read().decode())
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def _interrupt(proc: subprocess.Popen[str]) -> tuple[int, str, str]:
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    return proc.returncode, out, err


def test_server_runs_the_mission_and_stops_cleanly_on_ctrl_c(tmp_path):
    log = tmp_path / "mission.sqlite"
    proc, url = _start([SCENARIO, "--allocator", "greedy", "--speed", "50", "--log", str(log)])
    try:
        first = _get(url + "api/state")
        assert first["mission"]["method"] == "greedy" and not first["mission"]["read_only"]
        deadline = time.monotonic() + 20
        while _get(url + "api/state")["mission"]["time"] <= first["mission"]["time"]:
            assert time.monotonic() < deadline, "mission time does not move"
            time.sleep(0.1)
        req = urllib.request.Request(
            url + "api/commands",
            data=json.dumps({"kind": "resume", "robot": "uav"}).encode(),
            headers={"content-type": "application/json"},
            method="POST",
        )
        with urllib.request.urlopen(req, timeout=5) as r:
            assert json.loads(r.read())["outcomes"][0]["status"] == "pending"
    finally:
        code, out, err = _interrupt(proc)
    assert code == 0, err
    assert "stopped at mission time" in out and "Traceback" not in err
    from tasking.sim.live import MissionReplay

    rep = MissionReplay(log)  # the log was closed with a final snapshot
    try:
        assert rep.snapshot()["mission"]["status"] in ("stopped", "complete")
    finally:
        rep.close()
    proc, url = _start(["--replay", str(log)])
    try:
        assert _get(url + "api/state")["mission"]["read_only"] is True
    finally:
        code, out, err = _interrupt(proc)
    assert code == 0, err
