"""The chain's numpy CSR agrees with scipy's csr_matrix on everything the chain uses."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import csr_matrix

from packseq.markov._sparse import CSR


@pytest.mark.parametrize("seed", range(5))
def test_csr_matches_scipy(seed):
    rng = np.random.default_rng(seed)
    n, m, k = int(rng.integers(1, 8)), int(rng.integers(1, 8)), int(rng.integers(0, 30))
    rows, cols = rng.integers(0, n, k), rng.integers(0, m, k)  # duplicates are summed
    vals = rng.integers(0, 4, k).astype(float)  # explicit zeros are kept
    mine, ref = CSR.from_coo(vals, rows, cols, (n, m)), csr_matrix((vals, (rows, cols)), shape=(n, m))
    ref.sum_duplicates()
    assert np.array_equal(mine.indptr, ref.indptr) and np.array_equal(mine.indices, ref.indices)
    assert np.array_equal(mine.data, ref.data) and mine.nnz == ref.nnz
    assert np.allclose(mine.row_sums(), np.asarray(ref.sum(axis=1)).ravel())
    assert all(mine.get(i, j) == ref[i, j] for i in range(n) for j in range(m))
    assert (mine.to_scipy() != ref).nnz == 0
    again = CSR.of(ref)
    assert again.same_pattern(mine) and np.array_equal(again.data, mine.data)
    pattern = CSR.from_coo(np.ones(n * m), np.repeat(np.arange(n), m), np.tile(np.arange(m), n), (n, m))
    assert np.array_equal(mine.at(pattern).data, ref.toarray().ravel())
    assert CSR.from_coo([], [], [], (n, m)).row_sums().dtype == np.float64
    counts = CSR.from_coo(vals.astype(np.int64), rows, cols, (n, m), dtype=np.int64)
    assert np.array_equal(counts.row_sums(), np.asarray(ref.sum(axis=1)).ravel().astype(np.int64))


def test_integer_row_sums_are_exact():
    big = 2**62 + 1  # not representable as a float64
    assert CSR.from_coo([big, 1], [1, 1], [0, 2], (3, 3), dtype=np.int64).row_sums().tolist() == [0, big + 1, 0]
