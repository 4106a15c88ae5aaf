"""Deprecated import path: moved to :mod:`tasking.allocation.allocators`.

This shim stays for one release.
"""

import importlib
import warnings
from typing import Any

from tasking.allocation.allocators import *  # noqa: F403
from tasking.allocation.allocators import __all__  # noqa: F401

warnings.warn(
    "tasking.allocators moved to tasking.allocation.allocators; import it from there",
    DeprecationWarning,
    stacklevel=2,
)


def __getattr__(name: str) -> Any:
    # names outside ``__all__`` (constants, helpers) still resolve through the old path
    return getattr(importlib.import_module("tasking.allocation.allocators"), name)
