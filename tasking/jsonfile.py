"""Reading JSON files with errors that name the file (shared by every loader).

Every document is bounded before and after parsing so that a hostile or broken file is refused
quickly with a named error instead of exhausting memory or the interpreter's stack:

========================  ===========================================================
``MAX_BYTES``             16 MiB per file (checked on the file's size, before reading)
``MAX_CONTAINERS``        1,000,000 ``[``/``{`` in a document (counted before parsing)
``MAX_DEPTH``             64 levels of nested lists/objects
``MAX_ITEMS``             200,000 entries in one list or object
``MAX_STRING``            1,000,000 characters in one string
========================  ===========================================================
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = [
    "MAX_BYTES",
    "MAX_CONTAINERS",
    "MAX_DEPTH",
    "MAX_ITEMS",
    "MAX_STRING",
    "check_shape",
    "parse_json",
    "read_json",
]

MAX_BYTES = 16 * 1024 * 1024
MAX_CONTAINERS = 1_000_000
MAX_DEPTH = 64
MAX_ITEMS = 200_000
MAX_STRING = 1_000_000


def read_json(path: str | Path, error: Callable[[str, str], Exception]) -> Any:
    """Parse a JSON file; a missing, oversized or bad file raises ``error(path, problem)``."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        raise error(str(p), f"cannot be read ({exc.strerror or exc})") from None
    except ValueError:  # a NUL byte in the path
        raise error(repr(str(p)), "is not a valid file name") from None
    if len(raw) > MAX_BYTES:
        raise error(str(p), f"is larger than {MAX_BYTES // (1024 * 1024)} MiB")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(str(p), f"is not UTF-8 text (byte {exc.start})") from None
    return parse_json(text, lambda problem: error(str(p), problem))


def parse_json(text: str, error: Callable[[str], Exception]) -> Any:
    """Parse ``text`` within the bounds above; a problem raises ``error(problem)``."""
    if len(text) > MAX_BYTES:
        raise error(f"is larger than {MAX_BYTES // (1024 * 1024)} MiB")
    if text.count("[") + text.count("{") > MAX_CONTAINERS:
        raise error(f"holds more than {MAX_CONTAINERS} lists/objects")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"is not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except RecursionError:
        raise error(f"is nested deeper than {MAX_DEPTH} levels") from None
    problem = check_shape(data)
    if problem:
        raise error(problem)
    return data


def check_shape(data: Any) -> str | None:
    """The first bound a parsed document breaks (depth, list/object size, string length), or None."""
    stack: list[tuple[Any, int]] = [(data, 1)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, str):
            if len(node) > MAX_STRING:
                return f"holds a string longer than {MAX_STRING} characters"
            continue
        if not isinstance(node, list | dict):
            continue
        if depth > MAX_DEPTH:
            return f"is nested deeper than {MAX_DEPTH} levels"
        if len(node) > MAX_ITEMS:
            return f"holds a list or object of more than {MAX_ITEMS} entries"
        if isinstance(node, dict):
            for key, value in node.items():
                if len(key) > MAX_STRING:
                    return f"holds a string longer than {MAX_STRING} characters"
                stack.append((value, depth + 1))
        else:
            stack.extend((value, depth + 1) for value in node)
    return None
