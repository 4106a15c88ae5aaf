"""The documentation builds without a warning, and the docstring examples run.

``python -m sphinx -W -b html docs docs/_build/html`` is the documentation build; here it writes
into a temporary directory, on both cores (``-j 2``), with ``TASKING_DOCS_QUICK=1`` so every gallery
script takes its smallest variant and the per-object reference pages skip the navigation sidebar
(``docs/conf.py``). A broken cross-reference, a docstring numpydoc cannot parse, a page left out of
every table of contents or a gallery script that raises is a warning, and ``-W`` makes it an error.
It is the slowest test of the suite.
"""

from __future__ import annotations

import doctest
import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: Modules whose docstring examples are doctests (``>>>``); each example runs from the repository root.
DOCTEST_MODULES = (
    "tasking.io",
    "tasking.plan",
    "tasking.planning.entry",
    "tasking.families",
    "tasking.events.replay",
    "tasking.planning.peers",
)


def test_sphinx_build_has_no_warning(tmp_path: Path) -> None:
    for name in ("sphinx", "numpydoc", "myst_parser", "pydata_sphinx_theme", "sphinx_gallery", "matplotlib"):
        if os.environ.get("CI"):
            importlib.import_module(name)  # CI installs the dev extra: a missing tool fails, never skips
        else:
            pytest.importorskip(name)
    env = {**os.environ, "TASKING_DOCS_QUICK": "1", "MPLBACKEND": "Agg"}
    out = str(tmp_path / "html")
    # -j 2: the read and write phases on both cores (pytest itself runs on one)
    argv = [sys.executable, "-m", "sphinx", "-j", "2", "-W", "--keep-going", "-q", "-b", "html", "docs", out]
    res = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True, timeout=1800)
    assert res.returncode == 0, res.stderr[-20000:]
    html = tmp_path / "html"
    for page in (
        "index.html",
        "reference/generated/tasking.solve.html",
        "tutorials/solve.html",
        "formats/instances.html",
        "auto_gallery/plot_fig7_8.html",
    ):
        assert (html / page).is_file(), page
    assert "sphx-glr-single-img" in (html / "auto_gallery" / "plot_fig7_8.html").read_text()  # the figure


@pytest.mark.parametrize("module", DOCTEST_MODULES)
def test_docstring_examples(module: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    mod = importlib.import_module(module)
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    failed, attempted = doctest.testmod(mod, optionflags=flags, verbose=False, report=True)
    assert failed == 0
    assert attempted > 0, f"{module} has no docstring example"
