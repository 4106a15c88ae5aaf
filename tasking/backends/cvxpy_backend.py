"""Deprecated import path: moved to :mod:`tasking.planning.backends.cvxpy_backend`.

This shim stays for one release.
"""

import importlib
import warnings
from typing import Any

from tasking.planning.backends.cvxpy_backend import *  # noqa: F403
from tasking.planning.backends.cvxpy_backend import __all__  # noqa: F401

warnings.warn(
    "tasking.backends.cvxpy_backend moved to tasking.planning.backends.cvxpy_backend; import it from there",
    DeprecationWarning,
    stacklevel=2,
)


def __getattr__(name: str) -> Any:
    # names outside ``__all__`` (constants, helpers) still resolve through the old path
    return getattr(importlib.import_module("tasking.planning.backends.cvxpy_backend"), name)
