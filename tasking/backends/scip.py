"""Deprecated import path: moved to :mod:`tasking.planning.backends.scip`.

This shim stays for one release.
"""

import importlib
import warnings
from typing import Any

from tasking.planning.backends.scip import *  # noqa: F403
from tasking.planning.backends.scip import __all__  # noqa: F401

warnings.warn(
    "tasking.backends.scip moved to tasking.planning.backends.scip; import it from there",
    DeprecationWarning,
    stacklevel=2,
)


def __getattr__(name: str) -> Any:
    # names outside ``__all__`` (constants, helpers) still resolve through the old path
    return getattr(importlib.import_module("tasking.planning.backends.scip"), name)
