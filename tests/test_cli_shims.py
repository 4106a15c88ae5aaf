"""The old import paths of the CLI modules: deprecated aliases of ``tasking.cli.*`` for one release."""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SHIMS = {
    "tasking.cli_types": "tasking.cli.argtypes",
    "tasking.assign_cli": "tasking.cli.assign",
    "tasking.sim_cli": "tasking.cli.sim",
    "tasking.supervise": "tasking.cli.incumbent_watch",
    "tasking.console.cli": "tasking.cli.console",
    "tasking.net.cli": "tasking.cli.net",
    "tasking.events.cli": "tasking.cli.events",
}


@pytest.mark.parametrize("old", sorted(SHIMS))
def test_old_path_warns_and_reexports(old, monkeypatch):
    monkeypatch.delitem(sys.modules, old, raising=False)  # import it afresh: the warning is on import
    with pytest.warns(DeprecationWarning, match=f"{old} is deprecated: import {SHIMS[old]}"):
        shim = importlib.import_module(old)
    new = importlib.import_module(SHIMS[old])
    assert shim.__all__ == sorted(new.__all__)
    for name in new.__all__:
        assert getattr(shim, name) is getattr(new, name)


def test_entry_point_main_is_the_dispatcher():
    from tasking.cli import main
    from tasking.cli.dispatch import main as dispatch_main

    assert callable(main) and main is not dispatch_main  # the package's main stays cheap to import
    assert main(["stats", str(ROOT / "instances" / "two_rooms.json"), "--json"]) == 0


_OLD = "|".join(re.escape(old) for old in SHIMS)
_IMPORT = re.compile(
    rf"^\s*(?:from\s+(?:{_OLD})\s+import|import\s+(?:{_OLD})\b"
    r"|from\s+tasking\s+import\s+.*\b(?:cli_types|assign_cli|sim_cli|supervise)\b"
    r"|from\s+tasking\.(?:console|net|events)\s+import\s+.*\bcli\b)",
    re.MULTILINE,
)


def test_the_import_pattern_sees_each_form():
    for line in (
        "from tasking.supervise import build_watch",
        "import tasking.sim_cli",
        "from tasking import assign_cli",
        "    from tasking.net import cli as net_cli",
    ):
        assert _IMPORT.search(line), line
    assert not _IMPORT.search("from tasking.cli.net import run_robot")


def test_nothing_imports_the_shims():
    shim_files = {ROOT / (old.replace(".", "/") + ".py") for old in SHIMS}
    users = [
        str(path.relative_to(ROOT))
        for folder in ("tasking", "formulations", "tests", "bench")
        for path in sorted((ROOT / folder).rglob("*.py"))
        if path not in shim_files
        and path.name != Path(__file__).name
        and _IMPORT.search(path.read_text(encoding="utf-8"))
    ]
    assert users == []


# --- events.Sequence / events.Collection: renamed (they shadowed collections.abc), aliases for one release


@pytest.mark.parametrize(
    ("module", "old", "new"),
    [
        ("tasking.events", "Sequence", "FollowedBy"),
        ("tasking.events", "Collection", "Gather"),
        ("tasking.events.sequence", "Sequence", "FollowedBy"),
        ("tasking.events.windows", "Collection", "Gather"),
    ],
)
def test_old_operator_names_warn_and_are_the_new_classes(module, old, new):
    mod = importlib.import_module(module)
    with pytest.warns(DeprecationWarning, match=f"{old} is deprecated: use {new}"):
        alias = getattr(mod, old)
    assert alias is getattr(mod, new)
    assert old not in mod.__all__ and new in mod.__all__


def test_the_rules_file_kinds_are_unchanged():
    from tasking.events import OPERATORS, FollowedBy, Gather

    assert OPERATORS["sequence"] is FollowedBy and OPERATORS["collection"] is Gather
