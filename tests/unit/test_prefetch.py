"""``numerics.prefetch``: a hint only, on any array and any index."""

import numba
import numpy as np

from usvswarm.numerics import prefetch


@numba.njit
def _gather_with_hints(a2, a1, idx, ahead):
    s = 0.0
    for k in range(idx.shape[0]):
        j = idx[k + ahead] if k + ahead < idx.shape[0] else -(10**9)  # far out of bounds too
        prefetch(a2, j)
        prefetch(a1, j)
        s += a2[idx[k], 0] + a2[idx[k], 1] + a1[idx[k]]
    return s


@numba.njit
def _gather(a2, a1, idx):
    s = 0.0
    for k in range(idx.shape[0]):
        s += a2[idx[k], 0] + a2[idx[k], 1] + a1[idx[k]]
    return s


def test_prefetch_changes_no_value_and_never_faults():
    rng = np.random.default_rng(3)
    a2 = rng.random((1000, 2))
    a1 = rng.random(1000)
    idx = rng.permutation(1000)
    assert _gather_with_hints(a2, a1, idx, 16) == _gather(a2, a1, idx)
    assert _gather_with_hints(a2, a1, idx, 0) == _gather(a2, a1, idx)
