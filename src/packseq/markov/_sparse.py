"""A minimal compressed-sparse-row matrix in numpy, so that loading and planning with a chain need no scipy.

The chain only stores its transition tables and reads rows, single entries and row sums; scipy's
``csr_matrix`` is imported (lazily) only to hand a matrix to a caller (:meth:`CSR.to_scipy`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["CSR"]


class CSR:
    """``data[indptr[i]:indptr[i + 1]]`` are row ``i``'s values at columns ``indices[...]`` (sorted, no duplicates)."""

    __slots__ = ("data", "indices", "indptr", "shape")

    def __init__(self, data: np.ndarray, indices: np.ndarray, indptr: np.ndarray, shape: tuple[int, int]) -> None:
        self.data = data
        self.indices = indices
        self.indptr = indptr
        self.shape = (int(shape[0]), int(shape[1]))

    @classmethod
    def from_coo(cls, values: Any, rows: Any, cols: Any, shape: tuple[int, int], *, dtype: Any = np.float64) -> CSR:
        """From ``(value, row, column)`` triples; duplicates are summed (as scipy does), explicit zeros kept.

        ``shape`` must have at least one column.
        """
        values = np.asarray(values, dtype=dtype).ravel()
        rows = np.asarray(rows, dtype=np.int64).ravel()
        cols = np.asarray(cols, dtype=np.int64).ravel()
        n_rows, n_cols = shape
        if rows.size and (rows.min() < 0 or rows.max() >= n_rows or cols.min() < 0 or cols.max() >= n_cols):
            raise ValueError(f"an entry lies outside the {n_rows}x{n_cols} matrix")
        key = rows * n_cols + cols
        order = np.argsort(key, kind="stable")
        key, values = key[order], values[order]
        if key.size and np.any(key[1:] == key[:-1]):
            first = np.concatenate(([True], key[1:] != key[:-1]))
            values = np.add.reduceat(values, np.flatnonzero(first))
            key = key[first]
        indptr = np.concatenate(([0], np.cumsum(np.bincount(key // n_cols, minlength=n_rows)))).astype(np.int64)
        return cls(values, key % n_cols, indptr, shape)

    @classmethod
    def of(cls, matrix: Any) -> CSR:
        """A :class:`CSR` (returned as is) or any scipy sparse matrix (copied, with sorted indices)."""
        if isinstance(matrix, CSR):
            return matrix
        m = matrix.tocsr(copy=True)
        m.sort_indices()
        return cls(np.asarray(m.data), np.asarray(m.indices, np.int64), np.asarray(m.indptr, np.int64), tuple(m.shape))

    @property
    def nnz(self) -> int:
        """Stored entries (explicit zeros included)."""
        return int(self.indptr[-1])

    def rows(self) -> np.ndarray:
        """The row of every stored entry."""
        return np.repeat(np.arange(self.shape[0]), np.diff(self.indptr))

    def get(self, i: int, j: int) -> Any:
        """Entry ``(i, j)`` (0 when not stored)."""
        a, b = int(self.indptr[i]), int(self.indptr[i + 1])
        k = a + int(np.searchsorted(self.indices[a:b], j))
        return self.data[k] if k < b and self.indices[k] == j else self.data.dtype.type(0)

    def row_sums(self) -> np.ndarray:
        """Sum of each row (added in column order, as scipy does; integer matrices give integer sums)."""
        if self.data.dtype.kind in "iu":  # exact (no detour through floats), like scipy's integer sums
            sums = np.zeros(self.shape[0], dtype=self.data.dtype)
            filled = np.flatnonzero(np.diff(self.indptr))
            if filled.size:
                sums[filled] = np.add.reduceat(self.data, self.indptr[filled])
            return sums
        return np.bincount(self.rows(), weights=self.data, minlength=self.shape[0]).astype(np.float64)

    def same_pattern(self, other: CSR) -> bool:
        """Whether both store exactly the same positions (so their ``data`` arrays line up)."""
        return bool(np.array_equal(self.indptr, other.indptr) and np.array_equal(self.indices, other.indices))

    def at(self, pattern: CSR) -> CSR:
        """The values at ``pattern``'s positions (0 where this matrix stores nothing), with its sparsity."""
        n_cols = self.shape[1]
        mine = self.rows() * n_cols + self.indices
        wanted = pattern.rows() * n_cols + pattern.indices
        values = np.zeros(wanted.size, dtype=self.data.dtype)
        if mine.size:
            k = np.minimum(np.searchsorted(mine, wanted), mine.size - 1)
            found = mine[k] == wanted
            values[found] = self.data[k[found]]
        return CSR(values, pattern.indices.copy(), pattern.indptr.copy(), pattern.shape)

    def copy(self) -> CSR:
        return CSR(self.data.copy(), self.indices.copy(), self.indptr.copy(), self.shape)

    def to_scipy(self) -> Any:
        """The same matrix as a ``scipy.sparse.csr_matrix`` (a copy)."""
        from scipy.sparse import csr_matrix

        return csr_matrix((self.data.copy(), self.indices.copy(), self.indptr.copy()), shape=self.shape)
