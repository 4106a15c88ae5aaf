"""Deprecated alias of :mod:`tasking.cli.incumbent_watch` (moved there); it goes in the next release."""

import warnings

from tasking.cli.incumbent_watch import (
    IncumbentWriter,
    SolveWatch,
    build_watch,
    parse_rule,
)

__all__ = ["IncumbentWriter", "SolveWatch", "build_watch", "parse_rule"]

warnings.warn(
    "tasking.supervise is deprecated: import tasking.cli.incumbent_watch instead",
    DeprecationWarning,
    stacklevel=2,
)
