"""The registry of planning methods, like the backends' (:mod:`tasking.planning.backends`).

Each method is a name, an adapter class of :mod:`tasking.planning.methods`
and its :class:`MethodCapabilities`; availability is checked with
``importlib.util.find_spec`` on the native packages, never by importing them.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from typing import Any

from tasking.errors import MissingExtraError
from tasking.planning.base import HARD_COMMANDS, Method, MethodCapabilities
from tasking.planning.methods import (
    ColgenMethod,
    GreedyMethod,
    LnsMethod,
    MilpMethod,
    PeerMethod,
    PortfolioMethod,
)
from tasking.planning.race import RaceMethod

__all__ = [
    "METHODS",
    "MethodSpec",
    "MethodUnavailableError",
    "available_methods",
    "get_method",
    "is_available",
    "method_name",
]

_POLICIES = ("reject", "explain", "slack")
_NO_GROUP = HARD_COMMANDS - {"Group"}
COLGEN_MAX_TASKS = 62  # formulations.routes.MAX_TASKS (a test keeps them equal; that module imports scipy)


@dataclass(frozen=True)
class MethodSpec:
    """A registered method: its adapter class, the adapter's fixed arguments and its capabilities."""

    factory: type
    capabilities: MethodCapabilities
    args: tuple[Any, ...] = ()
    summary: str = ""

    def build(self, name: str) -> Method:
        """The adapter, named ``name``."""
        method: Method = self.factory(name, self.capabilities, *self.args)
        return method


# backend -> (packages, extra, callbacks/MIP start/IIS through the backend)
_MILP_BACKENDS: dict[str, tuple[tuple[str, ...], str | None, bool]] = {
    "highs": (("highspy",), None, True),
    "scip": (("pyscipopt",), "scip", True),
    "cvxpy-highs": (("cvxpy",), "cvxpy", False),
    "cvxpy-scip": (("cvxpy", "pyscipopt"), "cvxpy", False),
}


def _milp_methods() -> dict[str, MethodSpec]:
    out: dict[str, MethodSpec] = {}
    for backend, (packages, extra, native) in _MILP_BACKENDS.items():
        out[f"exact/{backend}"] = MethodSpec(
            MilpMethod,
            MethodCapabilities(
                exact=True,
                constraint_form="exact",
                hard_commands=HARD_COMMANDS,
                callbacks=native,
                mip_start=native,
                policies=_POLICIES,
                extra=extra,
                packages=packages,
            ),
            ("exact", backend),
            "layered arc-flow MILP; proves the optimum of the library objective",
        )
        out[f"thesis/{backend}"] = MethodSpec(
            MilpMethod,
            MethodCapabilities(
                exact=False,  # it proves bounds on the thesis model, not on the library objective
                time_windows=False,  # (5.1)-(5.25) as written: completion at (arrival + t_min)/2
                hard_commands=HARD_COMMANDS,
                callbacks=native,
                mip_start=native,
                policies=_POLICIES,
                extra=extra,
                packages=packages,
            ),
            ("thesis", backend),
            "equations (5.1)-(5.25) as written, for reproduction",
        )
    out["circuit/cpsat"] = MethodSpec(
        MilpMethod,
        MethodCapabilities(
            exact=True,
            constraint_form="circuit",
            hard_commands=HARD_COMMANDS,
            callbacks=True,
            mip_start=True,
            policies=_POLICIES,
            extra="ortools",
            packages=("ortools",),
        ),
        ("circuit", "cpsat"),
        "per-robot circuits on CP-SAT; proves the optimum (integer-scaled data)",
    )
    return out


METHODS: dict[str, MethodSpec] = {
    **_milp_methods(),
    "colgen": MethodSpec(
        ColgenMethod,
        MethodCapabilities(
            exact=True,
            constraint_form="colgen",  # route rules; precedences refused (they couple routes)
            hard_commands=_NO_GROUP,
            max_tasks=COLGEN_MAX_TASKS,
            mip_start=True,
            packages=("scipy",),
        ),
        summary="column generation + route enumeration; proves optima with time windows",
    ),
    "lns": MethodSpec(
        LnsMethod,
        MethodCapabilities(
            exact=False, constraint_form="lns", hard_commands=_NO_GROUP, mip_start=True, needs_time_limit=True
        ),
        summary="ruin-and-recreate local search, one core, until the time limit",
    ),
    "portfolio": MethodSpec(
        PortfolioMethod,
        MethodCapabilities(
            exact=False,
            constraint_form="portfolio",
            hard_commands=_NO_GROUP,
            threads=2,
            mip_start=True,
            needs_time_limit=True,
            extra="peers",  # PyVRP beside the LNS; without it the LNS alone
        ),
        summary="the LNS and PyVRP side by side, restarted from the best plan every epoch",
    ),
    "greedy": MethodSpec(
        GreedyMethod,
        MethodCapabilities(exact=False),
        summary="best marginal append; instant; a plan breaking a hard command is refused",
    ),
    "race": MethodSpec(
        RaceMethod,
        MethodCapabilities(
            exact=True,
            constraint_form="colgen",  # what both racers enforce: colgen's forms are the narrower
            hard_commands=_NO_GROUP,
            max_tasks=COLGEN_MAX_TASKS,
            threads=2,
            mip_start=True,
            extra="ortools",
            packages=("scipy", "ortools"),
        ),
        (("colgen", "circuit/cpsat"),),
        "colgen and circuit/CP-SAT in two processes: the first proof wins, else the best plan and bound",
    ),
    "ortools": MethodSpec(
        PeerMethod,
        MethodCapabilities(
            exact=False, mip_start=True, needs_time_limit=True, extra="peers", packages=("ortools",)
        ),
        summary="OR-Tools routing (peer; hard commands it cannot express are named)",
    ),
    "pyvrp": MethodSpec(
        PeerMethod,
        MethodCapabilities(
            exact=False, mip_start=True, needs_time_limit=True, extra="peers", packages=("pyvrp",)
        ),
        summary="PyVRP (peer; hard commands it cannot express are named)",
    ),
}
"""Every planning method by name (``formulation/backend`` for the model-based ones)."""

TAKES_DONE = frozenset(name for name, spec in METHODS.items() if spec.factory in (MilpMethod, GreedyMethod))
"""Methods that let commands about already-done tasks lapse (``done=``, the rolling horizon's need)."""


class MethodUnavailableError(MissingExtraError, RuntimeError):
    """The method's native package is not installed."""


def method_name(formulation: str | None, backend: str | None) -> str:
    """The registered name of ``formulation`` on ``backend`` (defaults as ``Planner``'s)."""
    b = backend or "highs"
    f = formulation or ("circuit" if b == "cpsat" else "exact")
    return f"{f}/{b}"


def is_available(name: str) -> bool:
    """Tell whether method ``name`` exists and its packages are installed, without importing them."""
    spec = METHODS.get(name)
    return spec is not None and all(
        importlib.util.find_spec(p) is not None for p in spec.capabilities.packages
    )


def available_methods() -> list[str]:
    """Names of the methods that can run here."""
    return [n for n in METHODS if is_available(n)]


def get_method(name: str) -> Method:
    """The method ``name``.

    Raises
    ------
    ValueError
        Unknown name (the message lists the registered ones).
    MethodUnavailableError
        A package is missing; the message names the extra to install.
    """
    spec = METHODS.get(name)
    if spec is None:
        raise ValueError(f"unknown method {name!r}; choose auto or one of {', '.join(METHODS)}")
    if not is_available(name):
        missing = [p for p in spec.capabilities.packages if importlib.util.find_spec(p) is None]
        extra = spec.capabilities.extra
        how = f"pip install 'tasking[{extra}]'" if extra else f"pip install {' '.join(missing)}"
        raise MethodUnavailableError(f"method {name!r} needs the package {', '.join(missing)}: {how}")
    return spec.build(name)
