"""Reading JSON files with errors that name the file (shared by every loader)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["read_json"]


def read_json(path: str | Path, error: Callable[[str, str], Exception]) -> Any:
    """Parse a JSON file; a missing file or bad JSON raises ``error(path, problem)``."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise error(str(p), f"cannot be read ({exc.strerror or exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(str(p), f"is not valid JSON (line {exc.lineno}: {exc.msg})") from None
