"""Solver-neutral MILP form and a vectorized builder.

Every formulation in this package produces a :class:`MilpModel`:

    minimise    c @ x + offset
    subject to  row_lo <= A @ x <= row_hi
                col_lo <=     x <= col_hi
                x[j] integer where integrality[j]

Columns and rows are allocated in named *blocks* (one block per variable
family or per equation of the thesis).  A block stores its index shape, so a
row or column number can be turned back into ``"(5.17)[i=0, j1=3, j2=5]"``
without storing one string per row.  Every row block also carries a *label*,
the origin of the rows (an equation number, or later the supervisor command
that added them), which is how an infeasibility is explained in the
supervisor's words.

Rows are added as COO triplets computed with numpy index arithmetic; the
matrix is assembled once, in CSR form, when the model is finished.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

# scipy is imported by build() only: an Instance (and a peer's child process) needs none of it
if TYPE_CHECKING:
    import scipy.sparse as sp

__all__ = ["Block", "BlockLookup", "MilpModel", "ModelBuilder", "ProblemArrays"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class ProblemArrays:
    """The data of one time-extended assignment problem, in arrays only.

    Parameters
    ----------
    K : ndarray, shape (n, m + 1, m)
        Cost ``K[i, j1, j2]`` for robot ``i`` to execute task ``j2`` after
        ``j1``; ``j1 = 0`` is the robot's current configuration and
        ``j1 = j + 1`` means "after task j".  ``inf`` marks an impossible move.
    E : ndarray, shape (n, m + 1, m)
        Execution times, same layout as ``K``.
    revenue : ndarray, shape (m,)
        Revenue rho_j paid for completing task j.
    t_min, t_max : ndarray, shape (m,)
        Earliest completion without idle penalty and latest completion
        without lateness penalty (``t_max`` may be ``inf``).
    hard_deadline : ndarray of bool, shape (m,)
        Where true, a scheduled task must complete by ``t_max``.
    t_now : float
        Current time.
    alpha_idle, alpha_late : float
        Penalty factors alpha_1 and alpha_2 of (5.25).
    horizon : int
        Planning horizon p, the most tasks one robot may be given.
    """

    K: FloatArray
    E: FloatArray
    revenue: FloatArray
    t_min: FloatArray
    t_max: FloatArray
    hard_deadline: BoolArray
    t_now: float
    alpha_idle: float
    alpha_late: float
    horizon: int

    @property
    def n(self) -> int:
        """Number of robots."""
        return int(self.K.shape[0])

    @property
    def m(self) -> int:
        """Number of tasks."""
        return int(self.K.shape[2])

    @property
    def possible(self) -> BoolArray:
        """Mask of shape (n, m + 1, m): moves with finite cost and time."""
        return np.isfinite(self.K) & np.isfinite(self.E)


@dataclass(frozen=True)
class Block:
    """A contiguous range of rows or columns with a common meaning.

    Parameters
    ----------
    name : str
        Short family name, e.g. ``"z"`` or ``"(5.17)"``.
    start, stop : int
        Half-open index range in the model.
    shape : tuple of int
        Index shape; ``prod(shape) == stop - start`` and entries are laid out
        in C order.
    axes : tuple of str
        Name of each index axis, e.g. ``("i", "j1", "j2")``.
    label : str
        Where the rows come from (equation or command); equals ``name`` for
        columns.
    """

    name: str
    start: int
    stop: int
    shape: tuple[int, ...]
    axes: tuple[str, ...]
    label: str

    def describe(self, index: int) -> str:
        """Return a readable name for global index ``index`` in this block."""
        local = np.unravel_index(index - self.start, self.shape) if self.shape else ()
        inner = ", ".join(f"{a}={int(v)}" for a, v in zip(self.axes, local, strict=True))
        return f"{self.name}[{inner}]" if inner else self.name


def _find_block(blocks: tuple[Block, ...], index: int) -> Block:
    starts = np.fromiter((b.start for b in blocks), dtype=np.int64, count=len(blocks))
    pos = int(np.searchsorted(starts, index, side="right")) - 1
    if pos < 0 or not blocks[pos].start <= index < blocks[pos].stop:
        raise IndexError(f"index {index} is outside every block")
    return blocks[pos]


class BlockLookup:
    """Names of a model's index ranges: what every model with ``col_blocks`` and ``row_blocks`` shares.

    :class:`MilpModel` and :class:`formulations.circuit.CircuitModel` both number their
    variables and constraints in :class:`Block` ranges and look them up here.
    """

    col_blocks: tuple[Block, ...]
    row_blocks: tuple[Block, ...]

    def col_block(self, name: str) -> Block:
        """Return the first column block called ``name``."""
        for b in self.col_blocks:
            if b.name == name:
                return b
        raise KeyError(f"no column block {name!r}")

    def has_col_block(self, name: str) -> bool:
        """Tell whether the model has a column block called ``name``."""
        return any(b.name == name for b in self.col_blocks)

    def col_name(self, index: int) -> str:
        """Readable name of column ``index``."""
        return _find_block(self.col_blocks, index).describe(index)

    def row_name(self, index: int) -> str:
        """Readable name of row ``index``."""
        return _find_block(self.row_blocks, index).describe(index)

    def row_label(self, index: int) -> str:
        """Origin label (equation or command) of row ``index``."""
        return _find_block(self.row_blocks, index).label

    def block_values(self, x: ArrayLike, name: str) -> FloatArray:
        """Slice a solution vector to the column block ``name``, reshaped."""
        b = self.col_block(name)
        return np.asarray(x, dtype=np.float64)[b.start : b.stop].reshape(b.shape)


@dataclass(frozen=True)
class MilpModel(BlockLookup):
    """An immutable MILP in solver-neutral sparse form.

    Attributes
    ----------
    c : ndarray, shape (ncols,)
        Objective coefficients (minimisation).
    offset : float
        Constant added to the objective.
    A : scipy.sparse.csr_matrix, shape (nrows, ncols)
        Constraint matrix.
    row_lo, row_hi : ndarray, shape (nrows,)
        Row activity bounds (``-inf``/``inf`` where open).
    col_lo, col_hi : ndarray, shape (ncols,)
        Column bounds.
    integrality : ndarray of bool, shape (ncols,)
        True for integer columns.
    col_blocks, row_blocks : tuple of Block
        Named index ranges, in order.
    name : str
        Model name (used in exports).
    """

    c: FloatArray
    offset: float
    A: sp.csr_matrix
    row_lo: FloatArray
    row_hi: FloatArray
    col_lo: FloatArray
    col_hi: FloatArray
    integrality: BoolArray
    col_blocks: tuple[Block, ...]
    row_blocks: tuple[Block, ...]
    name: str = "tasking"

    @property
    def num_rows(self) -> int:
        """Number of constraint rows."""
        return int(self.A.shape[0])

    @property
    def num_cols(self) -> int:
        """Number of columns (variables)."""
        return int(self.A.shape[1])

    @property
    def nnz(self) -> int:
        """Number of structural nonzeros of ``A``."""
        return int(self.A.nnz)

    def col_names(self) -> list[str]:
        """Names of all columns, safe for MPS/LP files (no spaces)."""
        return _names(self.col_blocks)

    def row_names(self) -> list[str]:
        """Names of all rows, safe for MPS/LP files (no spaces)."""
        return _names(self.row_blocks)

    def row_activity(self, x: ArrayLike) -> FloatArray:
        """Return ``A @ x``."""
        return np.asarray(self.A @ np.asarray(x, dtype=np.float64), dtype=np.float64)

    def violations(self, x: ArrayLike, tol: float = 1e-6) -> list[str]:
        """List the rows, bounds and integrality requirements ``x`` breaks."""
        xv = np.asarray(x, dtype=np.float64)
        act = self.row_activity(xv)
        bad = np.flatnonzero((act < self.row_lo - tol) | (act > self.row_hi + tol))
        out = [f"row {self.row_name(int(r))}: activity {act[r]:g}" for r in bad]
        badc = np.flatnonzero((xv < self.col_lo - tol) | (xv > self.col_hi + tol))
        out += [f"bound {self.col_name(int(j))}: value {xv[j]:g}" for j in badc]
        frac = np.flatnonzero(self.integrality & (np.abs(xv - np.round(xv)) > tol))
        out += [f"integrality {self.col_name(int(j))}: value {xv[j]:g}" for j in frac]
        return out


def _sanitise(text: str) -> str:
    return text.replace(" ", "").replace("(", "").replace(")", "").replace(",", "_")


def _names(blocks: tuple[Block, ...]) -> list[str]:
    out: list[str] = []
    for b in blocks:
        base = _sanitise(b.name)
        if not b.shape:
            out.append(base)
            continue
        grids = np.indices(b.shape).reshape(len(b.shape), -1)
        parts = [np.char.add(f"_{a}", g.astype(str)) for a, g in zip(b.axes, grids, strict=True)]
        joined = parts[0]
        for p in parts[1:]:
            joined = np.char.add(joined, p)
        out.extend(np.char.add(base, joined).tolist())
    return out


@dataclass
class ModelBuilder:
    """Accumulate column blocks and COO row triplets, then freeze to a model.

    All methods take whole arrays; nothing here is called per nonzero.
    """

    name: str = "tasking"
    base: MilpModel | None = None
    _cols: list[tuple[Block, FloatArray, FloatArray, FloatArray, BoolArray]] = field(default_factory=list)
    _rows: list[tuple[Block, FloatArray, FloatArray]] = field(default_factory=list)
    _ri: list[IntArray] = field(default_factory=list)
    _ci: list[IntArray] = field(default_factory=list)
    _va: list[FloatArray] = field(default_factory=list)
    _ncols: int = 0
    _nrows: int = 0
    offset: float = 0.0
    first_col: int = 0

    def __post_init__(self) -> None:
        self._ncols = self.first_col  # a builder of columns only may continue another model's
        if self.base is not None:  # extend an existing model: new blocks go after its own
            self._ncols, self._nrows = self.base.num_cols, self.base.num_rows
            self.offset = self.base.offset
            self.name = self.base.name

    def add_cols(
        self,
        name: str,
        shape: tuple[int, ...],
        axes: tuple[str, ...],
        *,
        lb: ArrayLike = 0.0,
        ub: ArrayLike = np.inf,
        cost: ArrayLike = 0.0,
        integer: bool = False,
        label: str | None = None,
    ) -> IntArray:
        """Allocate a block of columns and return their indices in ``shape``.

        ``lb``, ``ub`` and ``cost`` broadcast to ``shape``; ``label`` (default
        ``name``) says where the columns come from (a command's slack).
        """
        size = int(np.prod(shape)) if shape else 1
        start = self._ncols
        self._ncols += size
        block = Block(name, start, start + size, shape, axes, label or name)

        def flat(v: ArrayLike) -> FloatArray:
            return np.broadcast_to(np.asarray(v, dtype=np.float64), shape).reshape(-1).copy()

        integ = np.full(size, integer, dtype=np.bool_)
        self._cols.append((block, flat(lb), flat(ub), flat(cost), integ))
        return np.arange(start, start + size, dtype=np.int64).reshape(shape)

    def add_rows(
        self,
        name: str,
        shape: tuple[int, ...],
        axes: tuple[str, ...],
        terms: Sequence[tuple[ArrayLike, ArrayLike, ArrayLike]],
        *,
        lo: ArrayLike = -np.inf,
        hi: ArrayLike = np.inf,
        label: str | None = None,
        slack: float | None = None,
    ) -> IntArray:
        """Add a block of rows.

        Parameters
        ----------
        name, shape, axes
            Block name and index shape of the rows.
        terms : list of (local_row, col, value)
            Each entry gives arrays (broadcast together) of local row numbers
            in ``[0, prod(shape))``, global column indices and coefficients.
            Duplicate (row, col) pairs are summed; exact zeros are dropped.
        lo, hi
            Row bounds, broadcast to ``shape``.
        label
            Origin of the rows; defaults to ``name``.
        slack
            If given, every row gets two non-negative slack columns (one per
            direction, blocks ``"slack+"``/``"slack-"`` with this label) costing
            ``slack`` per unit, so the rows may be violated at a price.

        Returns
        -------
        ndarray
            Global row indices, in ``shape``.
        """
        size = int(np.prod(shape)) if shape else 1
        start = self._nrows
        self._nrows += size
        block = Block(name, start, start + size, shape, axes, label or name)
        for r, c, v in terms:
            rb, cb, vb = np.broadcast_arrays(
                np.asarray(r, dtype=np.int64),
                np.asarray(c, dtype=np.int64),
                np.asarray(v, dtype=np.float64),
            )
            if rb.size and (rb.min() < 0 or rb.max() >= size):
                raise IndexError(f"row block {name}: local row out of range")
            self._ri.append(rb.reshape(-1) + start)
            self._ci.append(cb.reshape(-1))
            self._va.append(vb.reshape(-1).astype(np.float64))

        def flat(v: ArrayLike) -> FloatArray:
            a = np.asarray(v, dtype=np.float64)
            if a.ndim == 1 and a.size == size and len(shape) != 1:
                return a.copy()  # already laid out flat, in C order
            return np.broadcast_to(a, shape).reshape(-1).copy()

        self._rows.append((block, flat(lo), flat(hi)))
        if slack is not None and size:
            local = np.arange(size, dtype=np.int64)
            for sign, tag in ((1.0, "+"), (-1.0, "-")):
                cols = self.add_cols(f"slack{tag}", (size,), ("row",), cost=float(slack), label=block.label)
                self._ri.append(local + start)
                self._ci.append(cols.reshape(-1))
                self._va.append(np.full(size, sign))
        return np.arange(start, start + size, dtype=np.int64).reshape(shape)

    def col_arrays(self) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray, tuple[Block, ...]]:
        """Cost, bounds, integrality and blocks of the columns added so far (not the base's)."""

        def cat(parts: list[Any], dtype: Any) -> Any:
            return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype=dtype)

        return (
            cat([c[3] for c in self._cols], np.float64),
            cat([c[1] for c in self._cols], np.float64),
            cat([c[2] for c in self._cols], np.float64),
            cat([c[4] for c in self._cols], np.bool_),
            tuple(c[0] for c in self._cols),
        )

    def add_objective_offset(self, value: float) -> None:
        """Add a constant to the objective."""
        self.offset += float(value)

    def build(self) -> MilpModel:
        """Assemble the CSR matrix and return the immutable model."""
        import scipy.sparse as sp

        def cat(parts: list[Any], dtype: Any) -> Any:
            return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype=dtype)

        ri, ci, va = cat(self._ri, np.int64), cat(self._ci, np.int64), cat(self._va, np.float64)
        b = self.base
        r0, c0 = (b.num_rows, b.num_cols) if b is not None else (0, 0)
        A = sp.coo_matrix((va, (ri - r0, ci)), shape=(self._nrows - r0, self._ncols)).tocsr()
        A.sum_duplicates()
        A.eliminate_zeros()
        parts: dict[str, list[Any]] = {
            "c": [c[3] for c in self._cols],
            "row_lo": [r[1] for r in self._rows],
            "row_hi": [r[2] for r in self._rows],
            "col_lo": [c[1] for c in self._cols],
            "col_hi": [c[2] for c in self._cols],
            "integrality": [c[4] for c in self._cols],
        }
        col_blocks = tuple(c[0] for c in self._cols)
        row_blocks = tuple(r[0] for r in self._rows)
        if b is not None:
            # CSR rows of the base stay valid when only the column count grows.
            old = sp.csr_matrix((b.A.data, b.A.indices, b.A.indptr), shape=(r0, self._ncols))
            A = sp.vstack([old, A], format="csr")
            for key in parts:
                parts[key].insert(0, getattr(b, key))
            col_blocks = b.col_blocks + col_blocks
            row_blocks = b.row_blocks + row_blocks
        return MilpModel(
            c=cat(parts["c"], np.float64),
            offset=self.offset,
            A=A,
            row_lo=cat(parts["row_lo"], np.float64),
            row_hi=cat(parts["row_hi"], np.float64),
            col_lo=cat(parts["col_lo"], np.float64),
            col_hi=cat(parts["col_hi"], np.float64),
            integrality=cat(parts["integrality"], np.bool_),
            col_blocks=col_blocks,
            row_blocks=row_blocks,
            name=self.name,
        )
