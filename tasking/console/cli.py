"""Deprecated alias of :mod:`tasking.cli.console` (moved there); it goes in the next release."""

import warnings

from tasking.cli.console import (
    add_parser,
    run,
    token_for,
)

__all__ = ["add_parser", "run", "token_for"]

warnings.warn(
    "tasking.console.cli is deprecated: import tasking.cli.console instead",
    DeprecationWarning,
    stacklevel=2,
)
