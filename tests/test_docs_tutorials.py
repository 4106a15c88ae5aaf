"""Every Python example of the documentation pages runs and prints what the page says.

The pages under ``docs/`` (tutorials, guide, concepts, formats) hold the examples the README used to
hold; each page's ``python`` blocks run in order in one namespace, from the repository root, and a
comment after a ``print(...)`` (on its line, or alone on the next line) is the documented output:
``...`` stands for anything, commas and spacing are not compared (``tests/test_readme.py`` has the
same rule). The command lines the tutorials show are run too, and the console tutorial's server is
started on a free port and asked for its state.
"""

from __future__ import annotations

import json
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Any

import pytest
from test_readme import documented_outputs, matches

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SKIP_DIRS = {"_build", "auto_gallery", "generated", "_templates", "gallery"}
FENCE = re.compile(r"^```python\n(.*?)^```", flags=re.S | re.M)


def pages() -> list[Path]:
    """The documentation pages with Python examples."""
    out = []
    for p in sorted(DOCS.rglob("*.md")):
        if SKIP_DIRS & set(p.relative_to(DOCS).parts):
            continue
        if FENCE.search(p.read_text()):
            out.append(p)
    return out


def blocks(text: str) -> list[tuple[int, str]]:
    """(first line number in the page, code) of every ``python`` block."""
    return [(text.count("\n", 0, m.start(1)) + 1, m.group(1)) for m in FENCE.finditer(text)]


def run_page(path: Path) -> int:
    """Run the page's blocks in one namespace; return how many documented outputs were checked."""
    text = path.read_text()
    name = str(path.relative_to(ROOT))
    namespace: dict[str, Any] = {"__name__": "__docs__"}
    checked = 0
    for first, code in blocks(text):
        padded = "\n" * (first - 1) + code  # line numbers are the page's
        printed: dict[int, list[str]] = {}

        def record(*args: object, sep: str = " ", printed: dict[int, list[str]] = printed, **_: Any) -> None:
            frame = sys._getframe(1)
            while frame.f_code.co_filename != name and frame.f_back is not None:
                frame = frame.f_back  # a print inside a function of the page: the page's line
            printed.setdefault(frame.f_lineno, []).append(sep.join(str(a) for a in args))

        namespace["print"] = record
        exec(compile(padded, name, "exec", dont_inherit=True), namespace)
        for line, documented in documented_outputs(padded).items():
            got = "\n".join(printed.get(line, []))
            assert matches(got, documented), f"{name} line {line}: printed {got!r}, the page: {documented!r}"
            checked += 1
    return checked


@pytest.mark.parametrize("page", pages(), ids=lambda p: str(p.relative_to(DOCS)))
def test_page_examples_print_what_the_page_says(page: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)
    monkeypatch.syspath_prepend(str(ROOT))  # bench/ is imported from the repository
    run_page(page)


def test_every_tutorial_checks_outputs(monkeypatch: pytest.MonkeyPatch) -> None:
    # a tutorial that prints nothing documented would check nothing; a broken extraction finds none
    tutorials = sorted((DOCS / "tutorials").glob("*.md"))
    names = {p.stem for p in tutorials}
    assert {"solve", "steer", "constraint", "console", "events", "benchmark"} <= names
    for p in tutorials:
        if p.stem == "index":
            continue
        text = p.read_text()
        outputs = sum(len(documented_outputs("\n" * (first - 1) + code)) for first, code in blocks(text))
        assert outputs >= 3, f"{p.name}: {outputs} documented outputs"


def test_the_moved_readme_checks_are_all_still_checked() -> None:
    # the README's examples moved into these pages; the count of documented outputs only grows
    total = 0
    for p in pages():
        total += sum(len(documented_outputs(code)) for _, code in blocks(p.read_text()))
    assert total >= 60


def _cli_lines() -> list[str]:
    """``tasking ...`` command lines of the tutorials' ``sh`` blocks (not the console server)."""
    out = []
    for p in sorted((DOCS / "tutorials").glob("*.md")):
        for block in re.findall(r"^```sh\n(.*?)^```", p.read_text(), flags=re.S | re.M):
            for cmd in block.replace("\\\n", " ").splitlines():
                cmd = cmd.split("#", 1)[0].strip()
                if cmd.startswith("tasking ") and not cmd.startswith("tasking console"):
                    out.append(cmd)
    return out


@pytest.mark.parametrize("command", _cli_lines())
def test_tutorial_command_lines_run(command: str) -> None:
    argv = [sys.executable, "-m", "tasking.cli", *command.split()[1:]]
    res = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    if "--json" in command:
        last = res.stdout.strip().splitlines()[-1]
        assert isinstance(json.loads(last), dict)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_console_tutorial_command_serves_the_mission() -> None:
    pytest.importorskip("fastapi")
    pytest.importorskip("uvicorn")
    text = (DOCS / "tutorials" / "console.md").read_text()
    command = re.search(r"^tasking console .*$", text, flags=re.M)
    assert command is not None
    port = _free_port()
    argv = [sys.executable, "-m", "tasking.cli", *command.group(0).split()[1:], "--port", str(port)]
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        state = None
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/state", timeout=5) as r:
                    state = json.loads(r.read())
                break
            except OSError:
                time.sleep(0.2)  # polling for the server to come up, not a timing assertion
        assert state is not None, proc.stderr.read() if proc.poll() is not None else "no answer"
        assert [r["id"] for r in state["robots"]] == ["wheeled", "tracked", "uav"]
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            code = proc.wait()
    assert code == 0, proc.stderr.read()
