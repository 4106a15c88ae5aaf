"""MILP formulations of time-extended multi-robot task assignment.

This package speaks arrays and indices only: robots are ``0..n-1`` and tasks
``0..m-1``.  Each module holds one formulation with its equations in the
module docstring:

- :mod:`formulations.thesis` -- (5.1)-(5.25) exactly as the thesis writes them;
- :mod:`formulations.exact` -- the default, a layered arc-flow model that
  fixes the thesis's defects.
"""

from __future__ import annotations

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
]

FORMULATION_NAMES = ("exact", "thesis")


def get_formulation(name: str) -> Formulation:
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
    raise ValueError(f"unknown formulation {name!r}; choose one of {', '.join(FORMULATION_NAMES)}")
