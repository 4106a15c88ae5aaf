"""tasking solve --incumbents / --stop-when / --supervise."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import strict_json

from tasking.cli import main
from tasking.cli.incumbent_watch import parse_rule
from tasking.io import load_instance

ROOT = Path(__file__).resolve().parents[1]
TWO_ROOMS = str(ROOT / "instances" / "two_rooms.json")


def test_stop_when_rooms_separated_returns_a_separated_plan(capsys):
    code = main(["solve", TWO_ROOMS, "--horizon", "9", "--stop-when", "rooms-separated", "--json"])
    data = strict_json(capsys.readouterr().out)
    assert code == 0 and data["status"] == "stopped"  # the rule stopped it (optimal: rule ignored)
    right = {str(k) for k in range(1, 10)}
    rooms = [set(r) <= right or not set(r) & right for r in data["routes"].values()]
    assert all(rooms) and all(data["routes"].values())


def test_stop_when_gap(capsys):
    code = main(["solve", TWO_ROOMS, "--horizon", "5", "--stop-when", "gap<50%", "--json"])
    data = strict_json(capsys.readouterr().out)
    assert code == 0 and data["status"] == "stopped" and 0 < data["gap"] < 0.5  # before the proof


@pytest.mark.parametrize("rule", ["gap<x", "gap<2", "speed>3", "gap<-1"])
def test_bad_rules_are_named(capsys, rule):
    code = main(["solve", TWO_ROOMS, "--stop-when", rule])
    err = capsys.readouterr().err
    assert code == 1 and rule in err and len(err.strip().splitlines()) == 1


def test_parse_rule_accepts_fractions_and_percentages():
    inst = load_instance(TWO_ROOMS)
    assert parse_rule("gap<0.01", inst) is not None and parse_rule("gap < 1%", inst) is not None


def test_incumbents_dir_gets_json_and_png(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "inc"
    code = main(["solve", TWO_ROOMS, "--horizon", "3", "--incumbents", str(out), "--json"])
    plan = strict_json(capsys.readouterr().out)
    files = sorted(p.name for p in out.iterdir())
    assert code == 0 and files and len(files) % 2 == 0
    last = strict_json((out / files[-2]).read_text())
    assert last["objective"] == pytest.approx(plan["objective"])
    assert (out / files[-1]).read_bytes().startswith(b"\x89PNG")


def test_supervise_reads_stop_from_standard_input():
    proc = subprocess.run(
        [sys.executable, "-m", "tasking.cli", "solve", TWO_ROOMS, "--horizon", "9", "--supervise", "--json"],
        input="stop\n",
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    data = strict_json(proc.stdout)
    assert proc.returncode == 0
    assert "incumbent 1:" in proc.stderr and "type stop or continue" in proc.stderr
    assert data["status"] == "stopped"  # stopped on the first incumbent shown


def test_supervise_continue_runs_to_the_optimum(capsys, monkeypatch):
    monkeypatch.setattr(sys, "stdin", io.StringIO("continue\nnonsense\n"))
    code = main(["solve", TWO_ROOMS, "--horizon", "3", "--supervise", "--json"])
    data = strict_json(capsys.readouterr().out)
    assert code == 0 and data["status"] == "optimal"
