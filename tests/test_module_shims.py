"""The old module paths of the layout move are deprecated shims for one release (issue 20)."""

from __future__ import annotations

import importlib
import sys
import warnings

import pytest

MOVED = {
    "tasking.command_log": "tasking.commands.recency",
    "tasking.costs": "tasking.allocation.modifiers",
    "tasking.allocators": "tasking.allocation.allocators",
    "tasking.planner": "tasking.planning.milp",
    "tasking.mission": "tasking.planning.mission",
    "tasking.local_search": "tasking.planning.lns",
    "tasking.colgen": "tasking.planning.colgen",
    "tasking.portfolio": "tasking.planning.portfolio",
    "tasking.heuristics": "tasking.planning.greedy",
    "tasking.backends": "tasking.planning.backends",
    "tasking.backends.highs": "tasking.planning.backends.highs",
    "tasking.backends.cpsat": "tasking.planning.backends.cpsat",
    "tasking.peers": "tasking.planning.peers",
    "tasking.peers.base": "tasking.planning.peers.base",
}


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_path_warns_and_gives_the_same_objects(old: str) -> None:
    new = importlib.import_module(MOVED[old])
    sys.modules.pop(old, None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        shim = importlib.import_module(old)
    assert any(issubclass(w.category, DeprecationWarning) and MOVED[old] in str(w.message) for w in caught)
    assert list(shim.__all__) == list(new.__all__)
    for name in new.__all__:
        assert getattr(shim, name) is getattr(new, name), name


def test_names_outside_all_still_resolve_through_the_old_path() -> None:
    from tasking.allocation.modifiers import ZERO_COST

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from tasking.costs import ZERO_COST as OLD_ZERO
    assert OLD_ZERO == ZERO_COST and "ZERO_COST" not in importlib.import_module("tasking.costs").__all__
    with pytest.raises(AttributeError):
        importlib.import_module("tasking.costs").no_such_name  # noqa: B018


def test_the_old_lns_name_is_the_new_function() -> None:
    from tasking.planning.lns import anytime_plan, lns_plan

    assert anytime_plan is lns_plan


def test_nothing_in_the_project_imports_a_layout_shim() -> None:
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    olds = sorted({old.split(".")[1] for old in MOVED})
    pattern = re.compile(rf"^\s*(?:from|import)\s+tasking\.(?:{'|'.join(olds)})\b", re.MULTILINE)
    also = re.compile(rf"^\s*from\s+tasking\s+import\s+.*\b(?:{'|'.join(olds)})\b", re.MULTILINE)
    shims = {root / "tasking" / f"{name}.py" for name in olds} | {
        p for name in ("backends", "peers") for p in (root / "tasking" / name).glob("*.py")
    }
    users = [
        str(path.relative_to(root))
        for folder in ("tasking", "formulations", "tests", "bench", "docs")
        for path in sorted((root / folder).rglob("*.py"))
        if path not in shims
        and path.name != Path(__file__).name
        and (pattern.search(text := path.read_text(encoding="utf-8")) or also.search(text))
    ]
    assert users == []


@pytest.mark.parametrize(
    "package", ["tasking", "tasking.commands", "tasking.events", "tasking.planning", "tasking.testing"]
)
def test_no_public_name_of_a_package_is_shadowed_by_a_submodule(package: str) -> None:
    # importing a submodule sets it as an attribute of its package: a lazily exported function of the
    # same name (``tasking.commands.prepare`` once was) would then resolve to the module
    import pkgutil
    import types

    pkg = importlib.import_module(package)
    submodules = {info.name for info in pkgutil.iter_modules(pkg.__path__)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # the old paths among them are shims
        for sub in sorted(submodules):
            importlib.import_module(f"{package}.{sub}")
    wrong = [
        name
        for name in pkg.__all__
        if isinstance(getattr(pkg, name), types.ModuleType) and (package, name) not in MODULES_BY_INTENT
    ]
    assert wrong == []


MODULES_BY_INTENT = {("tasking.testing", "strategies")}  # the strategies module is the public name
