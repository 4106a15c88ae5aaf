"""Deprecated alias of :mod:`tasking.cli.assign` (moved there); it goes in the next release."""

import warnings

from tasking.cli.assign import (
    DEFAULT_ALLOCATOR,
    EXIT_CONFLICT,
    EXIT_INPUT,
    EXIT_OK,
    add_parser,
    assignment_report,
    run,
)

__all__ = [
    "DEFAULT_ALLOCATOR",
    "EXIT_CONFLICT",
    "EXIT_INPUT",
    "EXIT_OK",
    "add_parser",
    "assignment_report",
    "run",
]

warnings.warn(
    "tasking.assign_cli is deprecated: import tasking.cli.assign instead",
    DeprecationWarning,
    stacklevel=2,
)
