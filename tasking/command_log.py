"""Deprecated import path: moved to :mod:`tasking.commands.recency`.

This shim stays for one release.
"""

import importlib
import warnings
from typing import Any

from tasking.commands.recency import *  # noqa: F403
from tasking.commands.recency import __all__  # noqa: F401

warnings.warn(
    "tasking.command_log moved to tasking.commands.recency; import it from there",
    DeprecationWarning,
    stacklevel=2,
)


def __getattr__(name: str) -> Any:
    # names outside ``__all__`` (constants, helpers) still resolve through the old path
    return getattr(importlib.import_module("tasking.commands.recency"), name)
