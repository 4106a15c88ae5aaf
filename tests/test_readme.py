import io
import re
import sys
import tokenize
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def documented_outputs(code: str) -> dict[int, str]:
    """Line -> documented output: a comment after a ``print(...)`` line, or on the line right after it."""
    comments = {
        tok.start[0]: tok.string[1:].strip()
        for tok in tokenize.generate_tokens(io.StringIO(code).readline)
        if tok.type == tokenize.COMMENT
    }
    lines = code.splitlines()
    out = {}
    for no, line in enumerate(lines, start=1):
        if not line.lstrip().startswith("print("):
            continue
        if no in comments:
            out[no] = comments[no]
        elif no < len(lines) and lines[no].lstrip().startswith("#") and no + 1 in comments:
            out[no] = comments[no + 1]
    return out


def matches(printed: str, documented: str) -> bool:
    """``...`` in the documented output stands for anything; commas and spacing are not compared."""

    def norm(s: str) -> str:
        return " ".join(s.replace(",", " ").split())

    pattern = ".*?".join(re.escape(part) for part in norm(documented).split("..."))
    return re.fullmatch(pattern, norm(printed)) is not None


def test_readme_examples_print_what_the_readme_documents(monkeypatch):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README has no python example"
    monkeypatch.chdir(ROOT)
    checked = 0
    for code in blocks:
        printed: dict[int, list[str]] = {}

        def record(*args: object, sep: str = " ", printed: dict[int, list[str]] = printed, **_: Any) -> None:
            line = sys._getframe(1).f_lineno  # the README line of the print call
            printed.setdefault(line, []).append(sep.join(str(a) for a in args))

        exec(compile(code, "README.md", "exec"), {"print": record})
        for line, documented in documented_outputs(code).items():
            got = "\n".join(printed.get(line, []))
            assert matches(got, documented), f"README line {line} of a block: {got!r} vs {documented!r}"
            checked += 1
    assert checked >= 2  # the landing page's example; the manual's run in tests/test_docs_tutorials.py


def test_readme_names_the_ci_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    assert "python -m pytest -q" in readme and "python -m pytest -q" in ci


def test_readme_links_into_the_docs_resolve():
    readme = (ROOT / "README.md").read_text()
    links = re.findall(r"\]\(([^)#]+)\)", readme)
    assert sum(link.startswith("docs/") for link in links) >= 10
    for link in links:
        if "://" not in link:
            assert (ROOT / link).exists(), link
