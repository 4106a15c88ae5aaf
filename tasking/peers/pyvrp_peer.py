"""Deprecated import path: moved to :mod:`tasking.planning.peers.pyvrp_peer`.

This shim stays for one release.
"""

import importlib
import warnings
from typing import Any

from tasking.planning.peers.pyvrp_peer import *  # noqa: F403
from tasking.planning.peers.pyvrp_peer import __all__  # noqa: F401

warnings.warn(
    "tasking.peers.pyvrp_peer moved to tasking.planning.peers.pyvrp_peer; import it from there",
    DeprecationWarning,
    stacklevel=2,
)


def __getattr__(name: str) -> Any:
    # names outside ``__all__`` (constants, helpers) still resolve through the old path
    return getattr(importlib.import_module("tasking.planning.peers.pyvrp_peer"), name)
