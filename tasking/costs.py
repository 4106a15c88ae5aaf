"""Deprecated import path: moved to :mod:`tasking.allocation.modifiers`.

This shim stays for one release.
"""

import importlib
import warnings
from typing import Any

from tasking.allocation.modifiers import *  # noqa: F403
from tasking.allocation.modifiers import __all__  # noqa: F401

warnings.warn(
    "tasking.costs moved to tasking.allocation.modifiers; import it from there",
    DeprecationWarning,
    stacklevel=2,
)


def __getattr__(name: str) -> Any:
    # names outside ``__all__`` (constants, helpers) still resolve through the old path
    return getattr(importlib.import_module("tasking.allocation.modifiers"), name)
