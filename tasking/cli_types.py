"""Deprecated alias of :mod:`tasking.cli.argtypes` (moved there); it goes in the next release."""

import warnings

from tasking.cli.argtypes import (
    integer,
    number,
)

__all__ = ["integer", "number"]

warnings.warn(
    "tasking.cli_types is deprecated: import tasking.cli.argtypes instead",
    DeprecationWarning,
    stacklevel=2,
)
