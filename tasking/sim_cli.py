"""Deprecated alias of :mod:`tasking.cli.sim` (moved there); it goes in the next release."""

import warnings

from tasking.cli.sim import (
    add_parser,
    run,
)

__all__ = ["add_parser", "run"]

warnings.warn(
    "tasking.sim_cli is deprecated: import tasking.cli.sim instead",
    DeprecationWarning,
    stacklevel=2,
)
