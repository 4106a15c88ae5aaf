"""Deprecated import path: moved to :mod:`tasking.planning.milp`.

This shim stays for one release.
"""

import importlib
import warnings
from typing import Any

from tasking.planning.milp import *  # noqa: F403
from tasking.planning.milp import __all__  # noqa: F401

warnings.warn(
    "tasking.planner moved to tasking.planning.milp; import it from there",
    DeprecationWarning,
    stacklevel=2,
)


def __getattr__(name: str) -> Any:
    # names outside ``__all__`` (constants, helpers) still resolve through the old path
    return getattr(importlib.import_module("tasking.planning.milp"), name)
