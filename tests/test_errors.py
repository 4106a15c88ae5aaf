"""tasking.errors: one hierarchy; the CLI reports only bad input and missing extras as one line."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from bench.harness.runner import UNAVAILABLE, UNSUPPORTED, run_job
from bench.harness.specs import CaseSpec, InstanceSpec, Job, SolverSpec
from tasking.errors import InputError, MissingExtraError, UnsupportedCommandError, UnsupportedError

ROOT = Path(__file__).resolve().parents[1]
TWO_ROOMS = str(ROOT / "instances" / "two_rooms.json")


def test_validation_errors_are_input_errors_and_still_value_errors():
    from tasking.arena.terrain import ArenaError
    from tasking.commands import CommandError
    from tasking.constraints import UnsupportedConstraintError
    from tasking.events.errors import EventError
    from tasking.instance import InstanceError
    from tasking.net.protocol import NetError
    from tasking.planning.peers.base import PeerError
    from tasking.queries.errors import QueryError
    from tasking.sim.world import SimError

    for cls in (
        InstanceError,
        CommandError,
        EventError,
        QueryError,
        NetError,
        PeerError,
        SimError,
        ArenaError,
    ):
        assert issubclass(cls, InputError) and issubclass(cls, ValueError), cls
    assert issubclass(UnsupportedConstraintError, UnsupportedError)
    assert issubclass(UnsupportedCommandError, UnsupportedError) and issubclass(UnsupportedError, InputError)


def test_unsupported_command_error_keeps_its_old_import_path():
    import tasking.planning.lns

    assert tasking.planning.lns.UnsupportedCommandError is UnsupportedCommandError


def test_missing_extra_errors_share_a_base_and_keep_their_builtin_one():
    from tasking.console.app import ConsoleUnavailableError
    from tasking.events.bag_import import BagUnavailableError
    from tasking.planning import MethodUnavailableError
    from tasking.planning.backends import BackendUnavailableError
    from tasking.planning.peers.base import PeerError, PeerUnavailableError
    from tasking.queries.incumbent import PlotUnavailableError
    from tasking.sim.mcap import McapUnavailableError

    old_bases = {
        BackendUnavailableError: RuntimeError,
        MethodUnavailableError: RuntimeError,
        PeerUnavailableError: PeerError,
        McapUnavailableError: ImportError,
        BagUnavailableError: ImportError,
        ConsoleUnavailableError: ImportError,
        PlotUnavailableError: ImportError,
    }
    for cls, base in old_bases.items():
        assert issubclass(cls, MissingExtraError) and issubclass(cls, base), cls


# --- the CLI: exit 1 and one line for bad input and missing extras, a traceback for bugs ------------


@pytest.mark.parametrize("bug", [TypeError("a bug"), ValueError("a plain ValueError is a bug too")])
def test_a_programming_error_in_a_command_is_not_reported_as_bad_input(monkeypatch, bug):
    from tasking.cli import main, stats

    def broken(args):
        raise bug

    monkeypatch.setattr(stats, "run", broken)
    with pytest.raises(type(bug), match=str(bug)):
        main(["stats", TWO_ROOMS])


@pytest.mark.parametrize(
    "error", [InputError("--thing: must be > 0"), MissingExtraError("needs foo: pip install 'tasking[foo]'")]
)
def test_bad_input_and_a_missing_extra_are_one_line_exit_1(monkeypatch, capsys, error):
    from tasking.cli import main, stats

    def refuse(args):
        raise error

    monkeypatch.setattr(stats, "run", refuse)
    assert main(["stats", TWO_ROOMS]) == 1
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == f"tasking: error: {error}\n"


def test_a_missing_backend_is_one_line(monkeypatch, capsys):
    from tasking.cli import main

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "pyscipopt" else real(name, *a)
    )
    assert main(["solve", TWO_ROOMS, "--horizon", "2", "--method", "exact/scip"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("tasking: error: ") and err.count("\n") == 1 and "scip" in err


def test_bench_dask_without_dask_is_one_line(monkeypatch, capsys):
    from bench.__main__ import main

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name.split(".")[0] in ("distributed", "dask") else real(name, *a),
    )
    monkeypatch.setitem(sys.modules, "distributed", None)  # and importing it fails, as when not installed
    assert main(["run", "smoke", "--dask", "local", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--dask local" in err and "pip install 'tasking[dask]'" in err


# --- bench: rows classified by class, not by the class's name -----------------------------------


class LooksUnavailableError(Exception):
    """Named like a missing extra, but is not one: a bug in a solver must be an error row."""


class UnsupportedLookalikeError(Exception):
    """Named like an unsupported command, but is not one."""


def raises_missing_extra(instance, horizon, commands, *, time_limit, seed):
    from tasking.planning.peers.base import PeerUnavailableError

    raise PeerUnavailableError("pyvrp", "pyvrp", "'tasking[peers]'")


def raises_unsupported(instance, horizon, commands, *, time_limit, seed):
    from tasking.constraints import UnsupportedConstraintError

    raise UnsupportedConstraintError("c1", "custom", ["exact/highs"])


def raises_lookalike_unavailable(instance, horizon, commands, *, time_limit, seed):
    raise LooksUnavailableError("not a missing extra")


def raises_lookalike_unsupported(instance, horizon, commands, *, time_limit, seed):
    raise UnsupportedLookalikeError("not an unsupported command")


@pytest.mark.parametrize(
    ("fn", "status"),
    [
        ("raises_missing_extra", UNAVAILABLE),
        ("raises_unsupported", UNSUPPORTED),
        ("raises_lookalike_unavailable", "error"),
        ("raises_lookalike_unsupported", "error"),
    ],
)
def test_bench_rows_by_error_class(fn, status):
    case = CaseSpec(InstanceSpec(file="instances/tiny_line.json"))
    row = run_job(Job("t", 0, case, SolverSpec("custom", name=f"{__name__}:{fn}"), 0, 10.0, 0))
    assert row.status == status, row.message


def test_the_console_without_its_extra_is_one_line(monkeypatch, capsys):
    from tasking.cli import main

    monkeypatch.setitem(sys.modules, "uvicorn", None)  # importing it fails, as when not installed
    scenario = str(ROOT / "instances" / "scenarios" / "robocup2009.json")
    assert main(["console", scenario, "--port", "0"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'tasking[console]'" in err


def test_rendering_an_arena_without_matplotlib_names_the_extra(monkeypatch):
    from tasking.arena import load_arena, render_arena
    from tasking.errors import PlotUnavailableError

    arena = load_arena(ROOT / "instances" / "arenas" / "two_rooms.txt")
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)
    with pytest.raises(PlotUnavailableError, match=r"tasking\[plot\]"):
        render_arena(arena)
