"""The API reference (``docs/reference/*.rst``) names every public name of every public module.

No Sphinx build: the ``currentmodule``, ``automodule`` and ``autosummary`` directives of the
reference pages are read as text, every entry is resolved the way autosummary resolves it (first
under the current module, then as an absolute name), and every public module of ``tasking`` and
``formulations`` is imported and its ``__all__`` compared with what the entries reach. A name
re-exported under a shorter public path (``tasking.solve`` for ``tasking.planning.entry.solve``)
counts once: it is reached when the same object is documented under the same name anywhere.
"""

from __future__ import annotations

import importlib
import pkgutil
import re
import subprocess
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "docs" / "reference"
PACKAGES = ("tasking", "formulations")

#: Modules deliberately left out of the reference, each with the reason. A prefix ending in "."
#: excludes the whole subpackage.
EXCLUDED: dict[str, str] = {
    # Deprecated shims at the old paths (issue 20): they re-export the new modules for one release.
    "tasking.planner": "deprecated shim of tasking.planning.milp",
    "tasking.command_log": "deprecated shim of tasking.commands.recency",
    "tasking.costs": "deprecated shim of tasking.allocation.modifiers",
    "tasking.allocators": "deprecated shim of tasking.allocation.allocators",
    "tasking.local_search": "deprecated shim of tasking.planning.lns",
    "tasking.colgen": "deprecated shim of tasking.planning.colgen",
    "tasking.portfolio": "deprecated shim of tasking.planning.portfolio",
    "tasking.heuristics": "deprecated shim of tasking.planning.greedy",
    "tasking.mission": "deprecated shim of tasking.planning.mission",
    "tasking.backends.": "deprecated shim of tasking.planning.backends",
    "tasking.backends": "deprecated shim of tasking.planning.backends",
    "tasking.peers.": "deprecated shim of tasking.planning.peers",
    "tasking.peers": "deprecated shim of tasking.planning.peers",
    "tasking.cli_types": "deprecated shim of tasking.cli.argtypes",
    "tasking.assign_cli": "deprecated shim of tasking.cli.assign",
    "tasking.sim_cli": "deprecated shim of tasking.cli.sim",
    "tasking.supervise": "deprecated shim of tasking.cli.net",
    "tasking.console.cli": "deprecated shim of tasking.cli.console",
    "tasking.net.cli": "deprecated shim of tasking.cli.net",
    "tasking.events.cli": "deprecated shim of tasking.cli.events",
    # The command line is documented on docs/cli.md (its verbs and options), not as Python API.
    "tasking.cli": "the command line: documented on docs/cli.md",
    "tasking.cli.": "the command line: documented on docs/cli.md",
}

#: Public modules without ``__all__``: namespace packages whose names are their submodules'.
NO_ALL: dict[str, str] = {
    "tasking.allocation": "a namespace: the names are in allocation.allocators and allocation.modifiers",
    "tasking.scenarios": "a namespace: the names are in scenarios.soccer and scenarios.production_hall",
}

#: ``__all__`` names left out: type aliases (a subscripted generic), which autodoc takes for a class
#: and cannot document ("error while formatting signature"); their meaning is in the docstrings of
#: the functions that take them.
ALIASES: dict[str, str] = {
    "formulations.Routes": "list[list[int]]",
    "formulations.base.Routes": "list[list[int]]",
    "formulations.schedule.Precedences": "tuple of arrays",
    "tasking.plan.Precedence": "tuple alias",
    "tasking.events.policies.Decision": "tuple alias",
}


@dataclass(frozen=True)
class Entry:
    """One name the reference documents: the page, the line and the name as resolved."""

    page: str
    line: int
    written: str
    resolved: str


_DIRECTIVE = re.compile(r"^\.\.\s+(currentmodule|automodule|module|autosummary)::\s*(\S*)\s*$")


def reference_entries() -> list[Entry]:
    """Every module and name the reference pages document, resolved against ``currentmodule``."""
    entries: list[Entry] = []
    for page in sorted(REFERENCE.glob("*.rst")):
        current = ""
        in_summary = False
        for number, raw in enumerate(page.read_text().splitlines(), start=1):
            line = raw.rstrip()
            match = _DIRECTIVE.match(line)
            if match:
                kind, arg = match.groups()
                in_summary = kind == "autosummary"
                if kind in ("currentmodule", "module", "automodule"):
                    current = "" if arg == "None" else arg
                if kind == "automodule":
                    entries.append(Entry(page.name, number, arg, arg))
                continue
            if in_summary:
                stripped = line.strip()
                if not stripped or stripped.startswith(":"):
                    continue
                if not raw.startswith((" ", "\t")):
                    in_summary = False
                    continue
                name = stripped.lstrip("~")
                entries.append(Entry(page.name, number, name, _resolve_name(current, name)))
    return entries


def _resolve_name(current: str, name: str) -> str:
    """The full name autosummary's page generator documents for ``name`` under ``current``.

    The generator prefixes the current module unless the name already starts with it, and does not
    fall back to the bare name: under ``currentmodule:: tasking.sim`` the entry ``tasking.arena`` is
    ``tasking.sim.tasking.arena``, which does not exist (and stops the build).
    """
    if current and not name.startswith(f"{current}."):
        return f"{current}.{name}"
    return name


_MISSING = object()


def _lookup(dotted: str) -> object:
    """The object a dotted name denotes, or ``_MISSING``, found as autosummary finds it.

    First ``MODULE.NAME`` (so ``tasking.events.replay`` is the function the package exports, not
    the submodule it shadows), then the longest importable module prefix and attributes below it.
    """
    parts = dotted.split(".")
    if len(parts) > 1:
        try:
            found = getattr(_import(".".join(parts[:-1])), parts[-1], _MISSING)
        except ImportError:
            found = _MISSING
        if found is not _MISSING:
            return found
    for cut in range(len(parts), 0, -1):
        try:
            obj: object = _import(".".join(parts[:cut]))
        except ImportError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr, _MISSING)
            if obj is _MISSING:
                return _MISSING
        return obj
    return _MISSING


def _import(name: str) -> ModuleType:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return importlib.import_module(name)


def is_excluded(module: str) -> bool:
    """Whether ``module`` is in :data:`EXCLUDED`, by name or under an excluded prefix."""
    return module in EXCLUDED or any(p.endswith(".") and module.startswith(p) for p in EXCLUDED)


def public_modules() -> list[str]:
    """Every importable module of the packages whose dotted path has no ``_`` component."""
    names: list[str] = []
    for package in PACKAGES:
        names.append(package)
        mod = _import(package)
        for info in pkgutil.walk_packages(mod.__path__, prefix=f"{package}."):
            parts = info.name.split(".")
            if any(part.startswith("_") for part in parts) or is_excluded(info.name):
                continue
            names.append(info.name)
    return sorted(n for n in names if not is_excluded(n))


def _documented() -> tuple[set[tuple[int, str]], set[str]]:
    """The (object id, name) pairs and the full names the reference reaches."""
    pairs: set[tuple[int, str]] = set()
    names: set[str] = set()
    for entry in reference_entries():
        obj = _lookup(entry.resolved)
        if obj is _MISSING:
            continue
        names.add(entry.resolved)
        pairs.add((id(obj), entry.resolved.rsplit(".", 1)[-1]))
    return pairs, names


def missing_from_reference() -> list[str]:
    """Every public module without ``__all__``, and ``module.name`` for every ``__all__`` name no
    reference entry reaches."""
    pairs, names = _documented()
    missing: list[str] = []
    for module in public_modules():
        mod = _import(module)
        if not hasattr(mod, "__all__") and module not in NO_ALL:
            missing.append(f"{module} (no __all__)")
        for name in getattr(mod, "__all__", ()):
            if f"{module}.{name}" in ALIASES:
                continue
            obj = getattr(mod, name)
            if f"{module}.{name}" in names or (id(obj), name) in pairs:
                continue
            # a submodule in __all__ (tasking.testing.strategies) is reached through its names:
            # its own page would list what it imports (hypothesis's settings), which is not reST
            if isinstance(obj, ModuleType) and any(n.startswith(f"{obj.__name__}.") for n in names):
                continue
            missing.append(f"{module}.{name}")
    return missing


@pytest.fixture(autouse=True)
def _bench_importable(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.syspath_prepend(str(ROOT))  # the benchmarks page documents bench.* (not installed)


def test_reference_pages_are_parsed() -> None:
    entries = reference_entries()
    assert {e.page for e in entries} >= {"instances.rst", "planning.rst", "events.rst", "formulations.rst"}
    assert any(e.resolved == "tasking.solve" for e in entries)


def test_every_public_name_is_in_the_reference() -> None:
    assert missing_from_reference() == []


def test_the_reference_names_only_what_exists() -> None:
    wrong = [
        f"{e.page}:{e.line}: {e.written}" for e in reference_entries() if _lookup(e.resolved) is _MISSING
    ]
    assert wrong == []


def test_the_reference_documents_no_shim_or_cli_module() -> None:
    hits = []
    for entry in reference_entries():
        module = entry.resolved
        while module:
            if is_excluded(module):
                hits.append(
                    f"{entry.page}:{entry.line}: {entry.written} ({EXCLUDED.get(module, 'excluded')})"
                )
                break
            module = module.rpartition(".")[0]
    assert hits == []


def test_exclusions_name_real_modules() -> None:
    for module in (*EXCLUDED, *NO_ALL):
        _import(module.rstrip("."))
    for alias in ALIASES:
        assert _lookup(alias) is not _MISSING, alias


def test_lazy_package_attributes_resolve_in_a_fresh_interpreter() -> None:
    # autosummary reaches tasking.testing.strategies as an attribute of the package before the
    # submodule is imported; the lazy __getattr__ once recursed forever there and stopped the build
    code = "import tasking.testing as t; assert t.strategies.__name__ == 'tasking.testing.strategies'"
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr[-2000:]
