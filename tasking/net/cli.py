"""Deprecated alias of :mod:`tasking.cli.net` (moved there); it goes in the next release."""

import warnings

from tasking.cli.net import (
    add_parsers,
    add_transport_args,
    run_robot,
    run_supervise,
)

__all__ = ["add_parsers", "add_transport_args", "run_robot", "run_supervise"]

warnings.warn(
    "tasking.net.cli is deprecated: import tasking.cli.net instead",
    DeprecationWarning,
    stacklevel=2,
)
