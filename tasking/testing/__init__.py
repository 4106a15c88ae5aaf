"""A public property-test kit for planners and constraint objects.

- :func:`brute_force`, :func:`reference`: an exact exhaustive reference for
  small instances that knows every built-in constraint kind (and any object
  of the constraint protocol), independent of every formulation;
- :mod:`tasking.testing.strategies`: hypothesis strategies for instances
  (sizes, time windows, heterogeneous robots, impossible moves) and for
  command sets of every kind, conflicting ones included;
- :func:`check_constraint`: checks a constraint factory's translation on the
  methods you name against the reference and the validator, and shrinks a
  failure to a minimal case.

The strategies and :func:`check_constraint` need hypothesis
(``pip install 'tasking[testing]'``); the reference does not.
"""

from __future__ import annotations

import importlib
from typing import Any

from tasking.testing.brute_force import (
    Reference,
    brute_force,
    brute_force_routes,
    feasible_routes,
    is_separable,
    reference,
)

__all__ = [
    "Reference",
    "brute_force",
    "brute_force_routes",
    "check_constraint",
    "feasible_routes",
    "is_separable",
    "reference",
    "strategies",
]


def __getattr__(name: str) -> Any:
    # hypothesis is an optional extra: imported only when the strategies or the checker are used
    if name in ("strategies", "check_constraint"):
        try:
            import hypothesis  # noqa: F401
        except ImportError:  # pragma: no cover - depends on the environment
            raise ImportError(
                "tasking.testing." + name + " needs hypothesis: pip install 'tasking[testing]'"
            ) from None
        if name == "strategies":
            # import_module, not "from tasking.testing import strategies": that looks the name up
            # on this package first, which calls this __getattr__ again (RecursionError)
            return importlib.import_module("tasking.testing.strategies")
        from tasking.testing.check import check_constraint

        return check_constraint
    raise AttributeError(f"module 'tasking.testing' has no attribute {name!r}")
