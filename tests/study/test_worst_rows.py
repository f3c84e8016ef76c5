"""The worst cases of separation.nc are the same rows on every machine: largest first, exact ties in row order."""

import numpy as np
import pytest

from granular.study.separation_partials import worst_rows


@pytest.mark.parametrize("k", [1, 10, 37, 500, 600])
def test_worst_rows_are_the_largest_with_ties_in_row_order(k):
    rng = np.random.default_rng(k)
    key = rng.integers(0, 20, 500).astype(float)  # many exact ties
    key[rng.permutation(500)[:50]] = -np.inf  # invalid samples
    expected = sorted(range(500), key=lambda i: (-key[i], i))[:k]
    np.testing.assert_array_equal(worst_rows(key, k), expected)
