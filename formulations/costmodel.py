"""Shared cost and time matrices: one matrix per robot class, one start row per robot.

The dense form of the thesis is ``K[i, a, b]`` of shape ``(n, m + 1, m)``: row ``a = 0`` is
robot ``i``'s current configuration, row ``a = j + 1`` "after task j".  Robots of one class
(same type, same speed) share the rows ``a >= 1``, so :class:`CostModel` stores

- ``type_of[i]``: the class of robot ``i`` (``T`` classes),
- ``table`` of shape ``(n + T * m, m)``: rows ``0..n-1`` are the robots' start rows, then one
  ``(m, m)`` block per class (``between[t, a, b]`` = move from after task ``a`` to task ``b``),
- optional per-robot, per-task factors ``factor[i, b]`` (soft commands: a prefer), and sparse
  per-(robot, row, task) factors ``pairs`` (exclusions, pair preferences),

so memory is ``T * m**2 + n * m`` instead of ``n * m**2``.  Any element is found by index
arithmetic, ``table[row(i, a), b] * factor[i, b] * pair(i, a, b)`` with
``row(i, a) = i`` if ``a == 0`` else ``n + type_of[i] * m + a - 1``; :meth:`CostModel.rows`
returns those table rows, :meth:`CostModel.at` looks elements up vectorized, and indexing
(``cm[i, a, b]`` with integers, slices, index arrays or masks) follows numpy's rules exactly
while materializing only the selection.  ``np.asarray(cm)`` is the dense array (small
instances only).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["CostModel", "CostModelError"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class CostModelError(ValueError):
    """Invalid cost-model data; ``field`` names the offending array (e.g. ``"between[1][3][4]"``)."""

    def __init__(self, field: str, problem: str) -> None:
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}")


def _check_values(arr: FloatArray, name: str) -> None:
    nan = np.argwhere(np.isnan(arr))
    if nan.size:
        raise CostModelError(f"{name}{''.join(f'[{int(k)}]' for k in nan[0])}", "is NaN")
    neg = np.argwhere(arr < 0)
    if neg.size:
        at = tuple(int(k) for k in neg[0])
        raise CostModelError(f"{name}{''.join(f'[{k}]' for k in at)}", f"is negative ({arr[at]:g})")


def _frozen(a: ArrayLike, dtype: Any) -> Any:
    out = np.array(a, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class CostModel(np.lib.mixins.NDArrayOperatorsMixin):
    """Cost (or time) matrices of a team, stored per robot class.

    Parameters
    ----------
    type_of : array of int, shape (n,)
        Class of each robot, ``0 <= type_of[i] < T``.
    table : array, shape (n + T * m, m)
        Start rows of the robots, then one ``(m, m)`` block per class; ``inf`` marks an
        impossible move; no NaN, nothing negative.
    m : int
        Number of tasks (needed when ``m == 0``).
    factor : array, shape (n, m), optional
        Per-robot, per-target-task multiplicative factor (>= 0, ``inf`` allowed).
    pairs : tuple of arrays (i, a, b, f), optional
        Sparse multiplicative factors of single moves ``(i, a, b)``; repeated moves multiply.

    Use :meth:`from_parts`, :meth:`from_dense` or :meth:`geometric` to build one.
    """

    type_of: IntArray
    table: FloatArray
    m: int
    factor: FloatArray | None = None
    pairs: tuple[IntArray, IntArray, IntArray, FloatArray] | None = None
    _keys: IntArray = field(init=False, repr=False)
    _T: int = field(init=False, repr=False)
    _nm: tuple[int, int] = field(init=False, repr=False)
    _tl: list[int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        type_of = _frozen(self.type_of, np.int64)
        if type_of.ndim != 1 or type_of.size == 0:
            raise CostModelError("type_of", f"must be a non-empty 1-D array, got shape {type_of.shape}")
        n, m = int(type_of.size), int(self.m)
        if m < 0:
            raise CostModelError("m", f"must be >= 0, got {m}")
        table = np.asarray(self.table, dtype=np.float64)
        if (
            table.ndim != 2
            or table.shape[1] != m
            or (table.shape[0] - n) < 0
            or (m and (table.shape[0] - n) % m)
        ):
            raise CostModelError("table", f"shape {table.shape} is not (n + T*m, m) with n={n}, m={m}")
        T = (table.shape[0] - n) // m if m else int(type_of.max()) + 1
        if type_of.min() < 0 or type_of.max() >= max(T, 1):
            raise CostModelError("type_of", f"classes must lie in 0..{T - 1}")
        _check_values(table[:n], "start")
        if m:
            _check_values(table[n:].reshape(T, m, m), "between")
        if not table.flags.writeable and table.dtype == np.float64:
            pass
        else:
            table = np.array(table, dtype=np.float64)
            table.setflags(write=False)
        object.__setattr__(self, "type_of", type_of)
        object.__setattr__(self, "table", table)
        object.__setattr__(self, "m", m)
        object.__setattr__(self, "_T", T)
        object.__setattr__(self, "_nm", (n, m))
        object.__setattr__(self, "_tl", type_of.tolist())
        if self.factor is not None:
            f = _frozen(self.factor, np.float64)
            if f.shape != (n, m):
                raise CostModelError("factor", f"shape {f.shape} is not (n, m) = {(n, m)}")
            _check_values(f, "factor")
            object.__setattr__(self, "factor", f)
        keys = np.zeros(0, dtype=np.int64)
        if self.pairs is not None:
            pi, pa, pb = (np.asarray(x, dtype=np.int64).ravel() for x in self.pairs[:3])
            pf = np.asarray(self.pairs[3], dtype=np.float64).ravel()
            if not (pi.size == pa.size == pb.size == pf.size):
                raise CostModelError("pairs", "i, a, b and f must have one entry each per pair")
            if pi.size and (
                pi.min() < 0 or pi.max() >= n or pa.min() < 0 or pa.max() > m or pb.min() < 0 or pb.max() >= m
            ):
                raise CostModelError("pairs", "an index lies outside (n, m + 1, m)")
            _check_values(pf, "pairs.f")
            raw = (pi * (m + 1) + pa) * m + pb
            keys, inv = np.unique(raw, return_inverse=True)
            fac = np.ones(keys.size)
            np.multiply.at(fac, inv, pf)
            flat = np.unravel_index(keys, (n, m + 1, max(m, 1)))
            object.__setattr__(
                self, "pairs", tuple(_frozen(x, np.int64) for x in flat) + (_frozen(fac, np.float64),)
            )
            if not keys.size:
                object.__setattr__(self, "pairs", None)
        keys.setflags(write=False)
        object.__setattr__(self, "_keys", keys)

    # ----------------------------------------------------------------- building
    @classmethod
    def from_parts(cls, type_of: ArrayLike, start: ArrayLike, between: ArrayLike) -> CostModel:
        """Build from the class of each robot, the ``(n, m)`` start rows and the ``(T, m, m)`` blocks."""
        s = np.asarray(start, dtype=np.float64)
        b = np.asarray(between, dtype=np.float64)
        if s.ndim != 2:
            raise CostModelError("start", f"must be (n, m), got shape {s.shape}")
        m = s.shape[1]
        if b.ndim != 3 or b.shape[1:] != (m, m):
            raise CostModelError("between", f"shape {b.shape} is not (T, m, m) with m={m}")
        if m == 0:
            return cls(np.asarray(type_of), s, 0)
        return cls(np.asarray(type_of), np.concatenate([s, b.reshape(-1, m)], axis=0), m)

    @classmethod
    def from_dense(cls, K: ArrayLike) -> CostModel:
        """Build from per-robot ``(n, m + 1, m)`` matrices, sharing identical ``(m, m)`` parts."""
        arr = np.asarray(K, dtype=np.float64)
        if arr.ndim != 3 or arr.shape[1] != arr.shape[2] + 1:
            raise CostModelError("costs", f"shape {arr.shape} is not (n, m+1, m)")
        n, m = arr.shape[0], arr.shape[2]
        _check_values(arr, "costs")
        type_of = np.zeros(n, dtype=np.int64)
        reps: list[int] = []
        seen: dict[bytes, list[int]] = {}
        for i in range(n):
            blk = np.ascontiguousarray(arr[i, 1:])
            key = blk.tobytes()
            for t in seen.get(key, []):
                if np.array_equal(arr[reps[t], 1:], blk):
                    type_of[i] = t
                    break
            else:
                type_of[i] = len(reps)
                seen.setdefault(key, []).append(len(reps))
                reps.append(i)
        return cls.from_parts(type_of, arr[:, 0, :], arr[reps, 1:, :] if m else np.zeros((len(reps), 0, 0)))

    @classmethod
    def geometric(
        cls, robot_xy: ArrayLike, speed: ArrayLike, task_xy: ArrayLike, service: ArrayLike
    ) -> CostModel:
        """Distance / speed plus the target's service time; robots of one speed share a class."""
        rxy = np.asarray(robot_xy, dtype=np.float64)
        txy = np.asarray(task_xy, dtype=np.float64)
        sp = np.asarray(speed, dtype=np.float64)
        sv = np.asarray(service, dtype=np.float64)
        speeds, type_of = np.unique(sp, return_inverse=True)
        m = txy.shape[0]
        if m == 0:
            return cls(type_of, np.zeros((rxy.shape[0], 0)), 0)
        start = np.linalg.norm(rxy[:, None, :] - txy[None, :, :], axis=-1) / sp[:, None] + sv[None, :]
        d = np.linalg.norm(txy[:, None, :] - txy[None, :, :], axis=-1)
        between = d[None, :, :] / speeds[:, None, None] + sv[None, None, :]
        return cls.from_parts(type_of, start, between)

    # ------------------------------------------------------------------ shape
    @property
    def n(self) -> int:
        """Number of robots."""
        return int(self.type_of.size)

    @property
    def types(self) -> int:
        """Number of classes ``T``."""
        return int(self._T)

    @property
    def shape(self) -> tuple[int, int, int]:
        """Shape of the dense form, ``(n, m + 1, m)``."""
        return (self.n, self.m + 1, self.m)

    ndim = 3
    dtype = np.dtype(np.float64)

    @property
    def size(self) -> int:
        """Number of elements of the dense form."""
        n, a, b = self.shape
        return n * a * b

    @property
    def nbytes(self) -> int:
        """Bytes held by the arrays (``types * m**2 + n * m`` floats plus the factors)."""
        out = self.type_of.nbytes + self.table.nbytes + self._keys.nbytes
        if self.factor is not None:
            out += self.factor.nbytes
        if self.pairs is not None:
            out += sum(x.nbytes for x in self.pairs)
        return int(out)

    @property
    def start(self) -> FloatArray:
        """Start rows, shape ``(n, m)`` (without the factors)."""
        return self.table[: self.n]

    @property
    def between(self) -> FloatArray:
        """Class blocks, shape ``(T, m, m)`` (without the factors)."""
        if self.m == 0:
            return np.zeros((self.types, 0, 0))
        return self.table[self.n :].reshape(self.types, self.m, self.m)

    @property
    def plain(self) -> bool:
        """True when no factor applies (every element is a table entry)."""
        return self.factor is None and self.pairs is None

    # ----------------------------------------------------------------- lookups
    def rows(self, i: ArrayLike, a: ArrayLike) -> IntArray:
        """Table row of robot ``i`` in configuration ``a`` (vectorized, broadcast)."""
        ii = np.asarray(i, dtype=np.int64)
        aa = np.asarray(a, dtype=np.int64)
        return np.where(aa == 0, ii, self.n + self.type_of[ii] * self.m + aa - 1)

    def at(self, i: ArrayLike, a: ArrayLike, b: ArrayLike) -> FloatArray:
        """Elements ``K[i, a, b]`` for broadcast index arrays."""
        ii = np.asarray(i, dtype=np.int64)
        bb = np.asarray(b, dtype=np.int64)
        out = self.table[self.rows(ii, a), bb]
        if self.plain:
            return np.asarray(out, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            if self.factor is not None:
                out = out * self.factor[ii, bb]
            if self.pairs is not None:
                aa = np.asarray(a, dtype=np.int64)
                key = (ii * (self.m + 1) + aa) * self.m + bb
                pos = np.searchsorted(self._keys, key)
                pos = np.minimum(pos, self._keys.size - 1)
                hit = self._keys[pos] == key
                out = np.where(hit, out * self.pairs[3][pos], out)
            out = np.where(np.isnan(out), np.inf, out)  # 0 * inf: a forbidden move stays forbidden
        return np.asarray(out, dtype=np.float64)

    def robot(self, i: int) -> FloatArray:
        """Dense ``(m + 1, m)`` matrix of robot ``i``."""
        return self[int(i)]  # type: ignore[no-any-return]

    def __getitem__(self, key: Any) -> Any:
        if type(key) is tuple and len(key) == 3:
            i, a, b = key  # the scalar fast path of the formulations' inner loops
            if type(i) is int and type(a) is int and type(b) is int and self.plain:
                n, m = self._nm
                if 0 <= i < n and 0 <= a <= m and 0 <= b < m:
                    return float(self.table[i if a == 0 else n + self._tl[i] * m + a - 1, b])
        shape = self.shape
        grids = [
            np.broadcast_to(
                np.arange(k, dtype=np.int64).reshape([-1 if d == ax else 1 for d in range(3)]), shape
            )
            for ax, k in enumerate(shape)
        ]
        i, a, b = (g[key] for g in grids)
        out = self.at(i, a, b)
        return float(out) if out.ndim == 0 else out

    def __array__(self, dtype: Any = None, copy: Any = None) -> FloatArray:
        out: FloatArray = self.at(*np.ogrid[: self.n, : self.m + 1, : self.m])
        return out if dtype is None else np.asarray(out, dtype=dtype)

    def __array_ufunc__(self, ufunc: Any, method: str, *inputs: Any, **kwargs: Any) -> Any:
        # arithmetic and comparisons see the dense form (small instances; the methods that scale
        # use rows/at/indexing instead)
        args = [np.asarray(x) if isinstance(x, CostModel) else x for x in inputs]
        return getattr(ufunc, method)(*args, **kwargs)

    def copy(self) -> FloatArray:
        """A writable dense ``(n, m + 1, m)`` copy (small instances), as ``ndarray.copy`` gives."""
        return np.array(self)

    def tolist(self) -> list[Any]:
        """Dense nested lists (small instances)."""
        return np.asarray(self).tolist()  # type: ignore[no-any-return]

    def __len__(self) -> int:
        return self.n

    def equals(self, other: CostModel) -> bool:
        """Equal dense forms (``==`` is elementwise, as on arrays); no dense copy when structures agree."""
        if self.shape != other.shape:
            return False
        if (
            np.array_equal(self.type_of, other.type_of)
            and self.table.shape == other.table.shape
            and np.array_equal(self.table, other.table)
            and self.plain
            and other.plain
        ):
            return True
        return all(np.array_equal(self.robot(i), other.robot(i)) for i in range(self.n))

    __hash__ = None  # type: ignore[assignment]

    def finite_max(self) -> float | None:
        """Largest finite element (``None`` if there is none); no dense copy."""
        if self.plain:
            vals = self.table
            top = float(np.max(vals, where=np.isfinite(vals), initial=-np.inf))
        else:
            top = max(
                (
                    float(np.max(k, where=np.isfinite(k), initial=-np.inf))
                    for k in map(self.robot, range(self.n))
                ),
                default=-np.inf,
            )
        return top if np.isfinite(top) else None

    def first_above(self, hi: float) -> tuple[int, int, int] | None:
        """First ``(i, a, b)`` (C order) whose finite element exceeds ``hi``, or ``None``; no dense copy."""

        def first(mat: FloatArray) -> tuple[int, ...] | None:
            bad = np.isfinite(mat) & (mat > hi)
            if not bad.any():
                return None
            return tuple(int(k) for k in np.unravel_index(int(np.argmax(bad)), bad.shape))

        if self.plain:  # each class block checked once
            in_class = [first(self.between[t]) if self.m else None for t in range(self.types)]
            for i in range(self.n):
                s = first(self.start[i])
                if s is not None:
                    return (i, 0, s[0])
                c = in_class[int(self.type_of[i])]
                if c is not None:
                    return (i, c[0] + 1, c[1])
            return None
        for i in range(self.n):
            got = first(self.robot(i))
            if got is not None:
                return (i, got[0], got[1])
        return None

    def allclose(self, other: CostModel) -> bool:
        """``np.allclose`` of the dense forms, compared class by class when the structures agree."""
        if self.shape != other.shape:
            return False
        if (
            self.plain
            and other.plain
            and np.array_equal(self.type_of, other.type_of)
            and self.table.shape == other.table.shape
        ):
            return bool(np.allclose(self.table, other.table))
        return all(np.allclose(self.robot(i), other.robot(i)) for i in range(self.n))

    # ---------------------------------------------------------------- derived
    def scaled(
        self,
        factor: ArrayLike | None = None,
        pairs: tuple[ArrayLike, ArrayLike, ArrayLike, ArrayLike] | None = None,
    ) -> CostModel:
        """The model with per-(robot, task) ``factor`` and sparse move ``pairs`` multiplied in.

        The table is shared, not copied.
        """
        f = self.factor
        if factor is not None and not np.all(np.asarray(factor) == 1.0):  # a factor of 1 changes nothing
            f = (
                np.asarray(factor, dtype=np.float64)
                if f is None
                else f * np.asarray(factor, dtype=np.float64)
            )
        p: Any = self.pairs
        if pairs is not None and np.asarray(pairs[0]).size:
            new = tuple(np.asarray(x).ravel() for x in pairs)
            p = new if p is None else tuple(np.concatenate([o, x]) for o, x in zip(p, new, strict=True))
        if f is self.factor and p is self.pairs:
            return self
        return CostModel(self.type_of, self.table, self.m, f, p)

    def min_over_robots(self, allowed: ArrayLike | None = None) -> FloatArray:
        """``min_i K[i, 1:, :]`` over robots (of the class blocks), shape ``(m, m)``.

        ``allowed`` (n, m) masks robots per target task; factors are ignored (a relatedness measure).
        """
        m = self.m
        out = np.full((m, m), np.inf)
        ok = None if allowed is None else np.asarray(allowed, dtype=np.bool_)
        for t in range(self.types):
            members = self.type_of == t
            if not members.any():
                continue
            blk = self.between[t]
            if ok is not None:
                cols = ok[members].any(axis=0)
                blk = np.where(cols[None, :], blk, np.inf)
            np.minimum(out, blk, out=out)
        return out

    def select(self, cols: ArrayLike, start_rows: ArrayLike | None = None) -> CostModel:
        """Keep tasks ``cols`` (in that order); robot ``i`` starts from row ``start_rows[i]`` (default 0).

        This is :meth:`tasking.instance.Instance.advance`'s restriction: the new start row of a robot
        that moved to task ``j`` is its old row ``j + 1``.
        """
        c = np.asarray(cols, dtype=np.int64)
        n, m = self.n, self.m
        sr = np.zeros(n, dtype=np.int64) if start_rows is None else np.asarray(start_rows, dtype=np.int64)
        start = self.table[self.rows(np.arange(n), sr)][:, c]
        between = self.between[:, c][:, :, c] if m else np.zeros((self.types, 0, 0))
        used, type_of = np.unique(self.type_of, return_inverse=True)
        out = CostModel.from_parts(type_of, start, between[used])
        f = None if self.factor is None else self.factor[:, c]
        pairs = None
        if self.pairs is not None:
            pi, pa, pb, pf = self.pairs
            newcol = np.full(m, -1, dtype=np.int64)
            newcol[c] = np.arange(c.size)
            newrow = np.full(m + 1, -1, dtype=np.int64)
            newrow[c + 1] = np.arange(1, c.size + 1)
            moved = pa == sr[pi]  # the robot's new start row is its old row sr[i]
            na = np.where(moved, 0, newrow[pa])
            na = np.where((pa == 0) & (sr[pi] != 0), -1, na)  # its old start row is gone
            nb = newcol[pb]
            keep = (na >= 0) & (nb >= 0)
            pairs = (pi[keep], na[keep], nb[keep], pf[keep])
        return out.scaled(f, pairs) if (f is not None or pairs is not None) else out

    def with_start(self, start: ArrayLike) -> CostModel:
        """The model with new start rows ``(n, m)`` (factors kept)."""
        s = np.asarray(start, dtype=np.float64)
        table = np.concatenate([s, self.table[self.n :]], axis=0)
        return CostModel(self.type_of, table, self.m, self.factor, self.pairs)
