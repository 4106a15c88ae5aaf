"""The one interface every formulation implements."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from formulations.model import ProblemArrays
from formulations.requirements import Requirement

__all__ = ["Formulation", "Routes"]

Routes = list[list[int]]
"""Task indices in execution order, one list per robot index."""


ModelT = TypeVar("ModelT")


class Formulation(Protocol[ModelT]):
    """A mapping from :class:`ProblemArrays` to a model and back.

    ``ModelT`` is the model type: :class:`~formulations.model.MilpModel` for
    the MILP formulations, ``CircuitModel`` for the CP-SAT one.

    Attributes
    ----------
    name : str
        Registry name (``"thesis"``, ``"exact"``).
    """

    name: str

    def build(self, data: ProblemArrays, requirements: Sequence[Requirement] = ()) -> ModelT:
        """Build the MILP for ``data``, with supervisor ``requirements``."""
        ...

    def extend(self, data: ProblemArrays, model: ModelT, requirements: Sequence[Requirement]) -> ModelT:
        """Append ``requirements`` to an already built ``model``."""
        ...

    def decode(self, data: ProblemArrays, model: ModelT, x: NDArray[np.float64]) -> Routes:
        """Turn a solution vector of ``model`` into routes (task indices per robot)."""
        ...

    def encode(self, data: ProblemArrays, model: ModelT, routes: Routes) -> NDArray[np.float64]:
        """Turn routes into a (possibly partial) solution vector, for MIP starts."""
        ...
