"""The layers: import-linter contracts (pyproject ``[tool.importlinter]``) and who prints."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PRINTERS = ("tasking/cli/", "tasking/console/")
"""The only code that prints (the console prints its URL and token)."""


def _lint_imports() -> str | None:
    exe = shutil.which("lint-imports")
    if exe is None:
        candidate = Path(sys.executable).with_name("lint-imports")
        exe = str(candidate) if candidate.exists() else None
    return exe


def test_import_contracts_are_kept():
    exe = _lint_imports()
    if exe is None:
        pytest.skip("import-linter is not installed (extra dev)")
    res = subprocess.run([exe, "--no-cache"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]
    assert "Contracts: 5 kept, 0 broken." in res.stdout


def _is_main_guard(node: ast.AST) -> bool:
    """``if __name__ == "__main__":`` (a script's entry, run only with ``python -m``)."""
    return (
        isinstance(node, ast.If)
        and isinstance(node.test, ast.Compare)
        and isinstance(node.test.left, ast.Name)
        and node.test.left.id == "__name__"
        and any(isinstance(c, ast.Constant) and c.value == "__main__" for c in node.test.comparators)
    )


def prints_outside_main_guard(source: str) -> list[int]:
    """Line numbers of ``print(...)`` calls not under a ``__main__`` guard."""
    tree = ast.parse(source)
    guarded = {id(n) for g in ast.walk(tree) if _is_main_guard(g) for n in ast.walk(g)}
    return [
        n.lineno
        for n in ast.walk(tree)
        if isinstance(n, ast.Call)
        and isinstance(n.func, ast.Name)
        and n.func.id == "print"
        and id(n) not in guarded
    ]


def test_the_print_finder_sees_a_print_and_skips_the_main_guard():
    src = 'def f():\n    print("x")\n\n\nif __name__ == "__main__":\n    print(f())\n'
    assert prints_outside_main_guard(src) == [2]
    assert prints_outside_main_guard('"""\n>>> print(1)\n"""\n') == []  # a docstring example is no call


def test_only_the_cli_and_the_console_print():
    found = []
    for folder in ("tasking", "formulations"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel.startswith(PRINTERS):
                continue
            text = path.read_text(encoding="utf-8")
            if "print" in text:  # parse only the candidates (parsing every module is slow)
                found += [f"{rel}:{line}" for line in prints_outside_main_guard(text)]
    assert found == []


# --- lazy package attributes (PEP 562): importing the package imports none of its modules --------


@pytest.mark.parametrize("package", ["tasking", "tasking.events"])
def test_importing_the_package_imports_no_module_until_a_name_is_used(package):
    code = (
        f"import sys, {package} as p\n"
        "heavy = sorted(m for m in sys.modules if m.split('.')[0] in ('numpy', 'scipy', 'formulations')"
        " or m.count('.') > p.__name__.count('.') and m.startswith('tasking.') and m != 'tasking._lazy')\n"
        "print(heavy)\n"
        "getattr(p, p.__all__[0])\n"
        "print(p.__all__[0] in vars(p))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert res.stdout.split("\n")[:2] == ["[]", "True"], res.stdout + res.stderr


def test_a_peer_child_process_imports_no_scipy():
    # the portfolio's peer child unpickles an Instance and runs PyVRP: scipy (a third of that
    # process's start) is only needed where a MILP is built (ModelBuilder.build)
    code = (
        "import sys, tasking.planning.peers.pyvrp_peer\n"
        "from tasking.planning.peers import solve_peer\n"
        "from tasking.io import load_instance\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert res.stdout.split("\n")[0] == "[]", res.stdout + res.stderr


@pytest.mark.parametrize("package", ["tasking", "tasking.events"])
def test_every_public_name_resolves_and_is_listed(package):
    import importlib

    p = importlib.import_module(package)
    for name in p.__all__:
        assert getattr(p, name) is not None
    assert set(p.__all__) <= set(dir(p))
    with pytest.raises(AttributeError, match="no_such_name"):
        p.no_such_name  # noqa: B018
