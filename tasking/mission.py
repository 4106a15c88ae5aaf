"""Deprecated import path: moved to :mod:`tasking.planning.mission`.

This shim stays for one release.
"""

import importlib
import warnings
from typing import Any

from tasking.planning.mission import *  # noqa: F403
from tasking.planning.mission import __all__  # noqa: F401

warnings.warn(
    "tasking.mission moved to tasking.planning.mission; import it from there",
    DeprecationWarning,
    stacklevel=2,
)


def __getattr__(name: str) -> Any:
    # names outside ``__all__`` (constants, helpers) still resolve through the old path
    return getattr(importlib.import_module("tasking.planning.mission"), name)
