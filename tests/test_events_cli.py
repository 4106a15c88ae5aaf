import argparse
import io
import json
from pathlib import Path

import pytest
from conftest import strict_json

from tasking.cli.events import EXIT_INPUT, EXIT_OK, add_parser, run
from tasking.events import Event, event_from_json, write_stream

ROOT = Path(__file__).resolve().parents[1]
INST = ROOT / "instances" / "events"


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # like the main CLI: argparse errors raise
        raise ValueError(message)


def parse(*argv):
    parser = _Parser(prog="tasking")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_parser(sub)
    return parser.parse_args(list(argv))


def call(*argv):
    out, err = io.StringIO(), io.StringIO()
    code = run(parse(*argv), out=out, err=err)
    return code, out.getvalue(), err.getvalue()


SOCCER = (
    "events",
    "replay",
    str(INST / "soccer_referee.jsonl"),
    "--rules",
    str(INST / "soccer_rules.json"),
    "--policies",
    str(INST / "soccer_policies.json"),
)


def test_replay_prints_the_sent_events_then_a_json_summary():
    code, out, err = call(*SOCCER, "--json")
    assert code == EXIT_OK and err == ""
    lines = out.splitlines()
    events = [event_from_json(line) for line in lines[:-1]]
    summary = strict_json(lines[-1])["summary"]
    assert [e.type for e in events[:5]] == [
        "goal.own",
        "goal.own",
        "goal.own",
        "run.own",
        "superiority.own.last3",
    ]
    assert events[3].tags == ("run", "trend")
    assert summary["events"] == 160 and summary["sent"] == len(events) == 33
    assert summary["suppressed"] == 127
    assert summary["by_type"]["run.opponent"] == {
        "events": 2,
        "sent": 2,
        "suppressed": 0,
        "bytes": summary["by_type"]["run.opponent"]["bytes"],
        "bytes_sent": summary["by_type"]["run.opponent"]["bytes"],
    }
    assert summary["by_criticality"]["warning"]["events"] == 2
    assert summary["by_tag"]["goal"]["sent"] == 16
    assert summary["bytes"]["sent"] == sum(len(line.encode()) for line in lines[:-1])
    assert summary["bytes"]["all"] > summary["bytes"]["sent"]
    assert "superiority.own.last2" in summary["conflicts"]


def test_replay_text_summary():
    code, out, _ = call(*SOCCER)
    assert code == EXIT_OK
    tail = out.splitlines()[33:]
    assert tail[0].startswith("summary: 160 events, 33 sent, 127 suppressed; ")
    assert "by criticality:" in tail and "by type:" in tail and "by tag:" in tail
    assert any(line.startswith("conflicts: ") for line in tail)


def test_replay_without_rules_or_policies_sends_everything(tmp_path):
    stream = tmp_path / "s.jsonl"
    write_stream(stream, [Event("a.b", 0.0, "r1"), Event("a.c", 1.0, "r1")])
    code, out, _ = call("events", "replay", str(stream), "--json")
    assert code == EXIT_OK
    lines = out.splitlines()
    assert [event_from_json(x).tags for x in lines[:2]] == [("a",), ("a",)]
    assert strict_json(lines[2])["summary"]["sent"] == 2


def test_until_fires_the_timeouts_after_the_last_event(tmp_path):
    stream = tmp_path / "s.jsonl"
    write_stream(stream, [Event("signOfLife", 0.0, "r1")])
    rules = tmp_path / "r.json"
    rules.write_text(json.dumps({"operators": [{"op": "watchdog", "period": 1.0, "factor": 2}]}))
    _, out, _ = call("events", "replay", str(stream), "--rules", str(rules), "--json")
    assert strict_json(out.splitlines()[-1])["summary"]["sent"] == 1
    _, out, _ = call("events", "replay", str(stream), "--rules", str(rules), "--until", "5", "--json")
    lines = out.splitlines()
    assert event_from_json(lines[1]).type == "signOfLife.missing"


@pytest.mark.parametrize(
    ("setup", "needle"),
    [
        ("missing", "missing.jsonl: cannot be read"),
        ("badline", "s.jsonl line 2: time: must be a number"),
        ("order", "s.jsonl line 2: time: 1 is before the previous event's 2"),
        ("badjson", "s.jsonl line 1: event: not valid JSON"),
        ("badrules", "r.json: operators[0].within: must be > 0"),
        ("badpolicies", "p.json: default: must be 'communicative' or 'silent'"),
        ("until", "--until: 0 is before the last event (2)"),
    ],
)
def test_bad_input_is_one_line_on_stderr_with_exit_1(tmp_path, setup, needle):
    stream = tmp_path / "s.jsonl"
    rules = tmp_path / "r.json"
    policies = tmp_path / "p.json"
    stream.write_text('{"type": "a", "time": 2, "robot": "r"}\n\n{"type": "a", "time": 3, "robot": "r"}\n')
    argv = ["events", "replay", str(stream)]
    if setup == "missing":
        argv[2] = str(tmp_path / "missing.jsonl")
    elif setup == "badline":
        stream.write_text(
            '{"type": "a", "time": 2, "robot": "r"}\n{"type": "a", "time": "x", "robot": "r"}\n'
        )
    elif setup == "order":
        stream.write_text('{"type": "a", "time": 2, "robot": "r"}\n{"type": "a", "time": 1, "robot": "r"}\n')
    elif setup == "badjson":
        stream.write_text("{oops\n")
    elif setup == "badrules":
        rules.write_text(json.dumps({"operators": [{"op": "not", "output": "x", "event": "a", "within": 0}]}))
        argv += ["--rules", str(rules)]
    elif setup == "badpolicies":
        policies.write_text(json.dumps({"default": "loud"}))
        argv += ["--policies", str(policies)]
    elif setup == "until":
        stream.write_text('{"type": "a", "time": 2, "robot": "r"}\n')
        argv += ["--until", "0"]
    code, out, err = call(*argv)
    assert code == EXIT_INPUT and out == ""
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("tasking events: error: ") and needle in err, err


def test_argparse_errors_raise_through_the_main_parser_class():
    with pytest.raises(ValueError, match="required"):
        parse("events", "replay")
    with pytest.raises(ValueError, match="expected a time"):
        parse("events", "replay", "s.jsonl", "--until", "soon")
