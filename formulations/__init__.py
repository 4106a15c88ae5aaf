"""MILP formulations of time-extended multi-robot task assignment.

This package speaks arrays and indices only: robots are ``0..n-1`` and tasks
``0..m-1``.  Each module holds one formulation with its equations in the
module docstring:

- :mod:`formulations.thesis` -- (5.1)-(5.25) exactly as the thesis writes them;
- :mod:`formulations.exact` -- the default, a layered arc-flow model that
  fixes the thesis's defects;
- :mod:`formulations.circuit` -- per-robot circuits for CP-SAT, same optimum
  as ``exact``;
- :mod:`formulations.routes` -- set partitioning over whole routes, solved by
  column generation and route enumeration (its own algorithm, not a
  :class:`Formulation`; :func:`tasking.planning.colgen.colgen_plan` calls it).
"""

from __future__ import annotations

from typing import Any

from formulations.base import Formulation, Routes
from formulations.model import Block, MilpModel, ModelBuilder, ProblemArrays

__all__ = [
    "Block",
    "Formulation",
    "MilpModel",
    "ModelBuilder",
    "ProblemArrays",
    "Routes",
    "get_formulation",
    "FORMULATION_NAMES",
    "MODEL_KIND",
]

FORMULATION_NAMES = ("exact", "thesis", "circuit")
MODEL_KIND = {"exact": "milp", "thesis": "milp", "circuit": "circuit"}
"""The kind of model each formulation builds (a backend declares the kind it solves)."""


def get_formulation(name: str) -> Formulation[Any]:
    """Return the formulation registered as ``name``.

    Raises
    ------
    ValueError
        If ``name`` is not one of :data:`FORMULATION_NAMES`.
    """
    if name == "exact":
        from formulations.exact import ExactFormulation

        return ExactFormulation()
    if name == "thesis":
        from formulations.thesis import ThesisFormulation

        return ThesisFormulation()
    if name == "circuit":
        from formulations.circuit import CircuitFormulation

        return CircuitFormulation()
    raise ValueError(f"unknown formulation {name!r}; choose one of {', '.join(FORMULATION_NAMES)}")
