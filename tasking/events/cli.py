"""Deprecated alias of :mod:`tasking.cli.events` (moved there); it goes in the next release."""

import warnings

from tasking.cli.events import (
    EXIT_INPUT,
    EXIT_OK,
    add_parser,
    run,
)

__all__ = ["EXIT_INPUT", "EXIT_OK", "add_parser", "run"]

warnings.warn(
    "tasking.events.cli is deprecated: import tasking.cli.events instead",
    DeprecationWarning,
    stacklevel=2,
)
