"""Neighbour search primitives shared by guidance and sensing: square bins and CSR lists.

:func:`build_cells` counting-sorts the vehicles into row-major square bins (the cell list
and Verlet list of :mod:`usvswarm.guidance` scan a vehicle's 3 x 3 bins with
:func:`row_range`). ``csr_within(positions, radius_m)`` lists, for every vehicle i, every
j != i with ||x_i - x_j|| <= radius_m, in increasing j (a deterministic order, so sums
over the list do not depend on threads), from bins of side ``radius_m``: O(N K).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def build_cells(positions, cell_m):
    """Counting sort of the finite vehicles into row-major square bins of side ``cell_m``.

    Returns (perm, xs, ys, cx, cy, ncx, ncy, start, sorted_keys, dense): ``perm[k]`` is the
    vehicle at sorted slot k; ``start`` (ncells + 1) indexes the slots of each bin when
    ``dense``; otherwise (bins > max(4 N, 4096), widely spread swarm) the slots are sorted by
    key and bin ranges are found by binary search in ``sorted_keys``.
    """
    n = positions.shape[0]
    xmin = np.inf
    ymin = np.inf
    xmax = -np.inf
    ymax = -np.inf
    nf = 0
    for i in range(n):
        x = positions[i, 0]
        y = positions[i, 1]
        if math.isfinite(x) and math.isfinite(y):
            nf += 1
            xmin = min(xmin, x)
            xmax = max(xmax, x)
            ymin = min(ymin, y)
            ymax = max(ymax, y)
    if nf == 0:
        xmin = 0.0
        ymin = 0.0
        xmax = 0.0
        ymax = 0.0
    ncx = int((xmax - xmin) / cell_m) + 1
    ncy = int((ymax - ymin) / cell_m) + 1
    ncells = ncx * ncy
    dense = ncells <= max(4 * n, 4096)
    keys = np.empty(n, np.int64)
    ccx = np.empty(n, np.int64)
    ccy = np.empty(n, np.int64)
    for i in range(n):
        x = positions[i, 0]
        y = positions[i, 1]
        if math.isfinite(x) and math.isfinite(y):
            a = min(int((x - xmin) / cell_m), ncx - 1)
            b = min(int((y - ymin) / cell_m), ncy - 1)
            ccx[i] = a
            ccy[i] = b
            keys[i] = b * ncx + a
        else:
            ccx[i] = -1
            ccy[i] = -1
            keys[i] = -1
    perm = np.empty(nf, np.int64)
    if dense:
        start = np.zeros(ncells + 1, np.int64)
        for i in range(n):
            if keys[i] >= 0:
                start[keys[i] + 1] += 1
        for c in range(ncells):
            start[c + 1] += start[c]
        fill = start[:-1].copy()
        for i in range(n):
            k = keys[i]
            if k >= 0:
                perm[fill[k]] = i
                fill[k] += 1
        sorted_keys = np.empty(0, np.int64)
    else:
        start = np.zeros(1, np.int64)
        order = np.argsort(keys, kind="mergesort")  # stable: deterministic slot order
        m = 0
        for t in range(n):
            i = order[t]
            if keys[i] >= 0:
                perm[m] = i
                m += 1
        sorted_keys = np.empty(nf, np.int64)
        for k in range(nf):
            sorted_keys[k] = keys[perm[k]]
    xs = np.empty(nf)
    ys = np.empty(nf)
    cxs = np.empty(nf, np.int64)
    cys = np.empty(nf, np.int64)
    for k in range(nf):
        i = perm[k]
        xs[k] = positions[i, 0]
        ys[k] = positions[i, 1]
        cxs[k] = ccx[i]
        cys[k] = ccy[i]
    return perm, xs, ys, cxs, cys, ncx, ncy, start, sorted_keys, dense


@numba.njit(cache=True)
def sparse_row_range(row, c0, c1, ncx, sorted_keys):
    """Slots [lo, hi) of bins (c0..c1, row) by binary search (sparse layout)."""
    lo = np.searchsorted(sorted_keys, row * ncx + c0, side="left")
    hi = np.searchsorted(sorted_keys, row * ncx + c1, side="right")
    return lo, hi


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def row_range(row, c0, c1, ncx, start, sorted_keys, dense):
    """Slots [lo, hi) of bins (c0..c1, row): from the bin table (dense) or by binary search."""
    if dense:
        return start[row * ncx + c0], start[row * ncx + c1 + 1]
    return sparse_row_range(row, c0, c1, ncx, sorted_keys)


_BLOCK = 1024


@numba.njit(cache=True, inline="always")
def moved_apart(positions, ref, threshold_m):
    """True if some vehicle moved more than ``threshold_m`` from ``ref`` relative to the mean
    displacement c (a common shift changes no distance: a pair's distance changed by at most
    |D_i - c| + |D_j - c|), or a position is not finite: the rebuild rule of the Verlet
    lists. The mean is a serial sum and the test runs in blocks, so thread count never
    changes the answer."""
    n = positions.shape[0]
    mx = 0.0
    my = 0.0
    for i in range(n):
        mx += positions[i, 0] - ref[i, 0]
        my += positions[i, 1] - ref[i, 1]
    mx /= max(n, 1)
    my /= max(n, 1)
    thr2 = threshold_m * threshold_m
    nblk = (n + _BLOCK - 1) // _BLOCK
    moved = np.zeros(nblk, np.bool_)
    for b in numba.prange(nblk):
        f = False
        for i in range(b * _BLOCK, min(n, (b + 1) * _BLOCK)):
            dx = positions[i, 0] - ref[i, 0] - mx
            dy = positions[i, 1] - ref[i, 1] - my
            f |= not (dx * dx + dy * dy <= thr2)  # NaN: moved
        moved[b] = f
    for b in range(nblk):
        if moved[b]:
            return True
    return False


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def stencil(k, cxs, cys, ncx, ncy):
    """(c0, c1, r0, r1): the columns and rows of the 3 x 3 bins around slot k's bin, clipped
    to the grid."""
    cx = cxs[k]
    cy = cys[k]
    return max(cx - 1, 0), min(cx + 1, ncx - 1), max(cy - 1, 0), min(cy + 1, ncy - 1)


@numba.njit(cache=True)
def _scan(k, perm, xs, ys, cxs, cys, ncx, ncy, start, sorted_keys, dense, r2, out, at):
    """Neighbours of the vehicle in slot k within sqrt(r2): their count, and (at >= 0) their
    vehicle indices written to ``out[at:]``."""
    xi = xs[k]
    yi = ys[k]
    c0, c1, r0, r1 = stencil(k, cxs, cys, ncx, ncy)
    m = 0
    for row in range(r0, r1 + 1):
        lo, hi = row_range(row, c0, c1, ncx, start, sorted_keys, dense)
        for q in range(lo, hi):
            dx = xs[q] - xi
            dy = ys[q] - yi
            if q != k and dx * dx + dy * dy <= r2:
                if at >= 0:
                    out[at + m] = perm[q]
                m += 1
    return m


@numba.njit(cache=True)
def csr_within(positions, radius_m):
    """(offsets (N+1,) int64, index (nnz,) int64): neighbours j of i within radius_m, j
    sorted ascending within each row. Non-finite positions have no neighbours."""
    n = positions.shape[0]
    perm, xs, ys, cxs, cys, ncx, ncy, start, sorted_keys, dense = build_cells(
        positions, max(radius_m, 1e-9))
    r2 = radius_m * radius_m
    nf = perm.shape[0]
    counts = np.zeros(n, np.int64)
    dummy = np.empty(0, np.int64)
    for k in range(nf):
        counts[perm[k]] = _scan(k, perm, xs, ys, cxs, cys, ncx, ncy, start, sorted_keys, dense,
                                r2, dummy, -1)
    offsets = np.zeros(n + 1, np.int64)
    for i in range(n):
        offsets[i + 1] = offsets[i] + counts[i]
    index = np.empty(offsets[n], np.int64)
    for k in range(nf):
        i = perm[k]
        _scan(k, perm, xs, ys, cxs, cys, ncx, ncy, start, sorted_keys, dense, r2, index,
              offsets[i])
        index[offsets[i]:offsets[i + 1]].sort()
    return offsets, index
