"""Deprecated import path: moved to :mod:`tasking.planning.peers.ortools_routing`.

This shim stays for one release.
"""

import importlib
import warnings
from typing import Any

from tasking.planning.peers.ortools_routing import *  # noqa: F403
from tasking.planning.peers.ortools_routing import __all__  # noqa: F401

warnings.warn(
    "tasking.peers.ortools_routing moved to tasking.planning.peers.ortools_routing; import it from there",
    DeprecationWarning,
    stacklevel=2,
)


def __getattr__(name: str) -> Any:
    # names outside ``__all__`` (constants, helpers) still resolve through the old path
    return getattr(importlib.import_module("tasking.planning.peers.ortools_routing"), name)
