"""Candidate neighbour lists in CSR form (offsets, indices), built from a cell list.

``csr_within(positions, radius_m)`` lists, for every vehicle i, every j != i with
||x_i - x_j|| <= radius_m, in increasing j (a deterministic order, so sums over the list
do not depend on threads). O(N K): vehicles are counting-sorted into square bins of side
``radius_m`` and each scans its 3 x 3 bins; a widely spread swarm (more bins than
max(4 N, 4096)) falls back to a sort by bin key with binary search.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def _bins(positions, cell_m):
    n = positions.shape[0]
    xmin = np.inf
    ymin = np.inf
    xmax = -np.inf
    ymax = -np.inf
    for i in range(n):
        x = positions[i, 0]
        y = positions[i, 1]
        if math.isfinite(x) and math.isfinite(y):
            xmin = min(xmin, x)
            xmax = max(xmax, x)
            ymin = min(ymin, y)
            ymax = max(ymax, y)
    if not math.isfinite(xmin):
        xmin = ymin = xmax = ymax = 0.0
    ncx = int((xmax - xmin) / cell_m) + 1
    ncy = int((ymax - ymin) / cell_m) + 1
    cx = np.full(n, -1, np.int64)
    cy = np.full(n, -1, np.int64)
    keys = np.full(n, -1, np.int64)
    for i in range(n):
        x = positions[i, 0]
        y = positions[i, 1]
        if math.isfinite(x) and math.isfinite(y):
            a = min(int((x - xmin) / cell_m), ncx - 1)
            b = min(int((y - ymin) / cell_m), ncy - 1)
            cx[i] = a
            cy[i] = b
            keys[i] = b * ncx + a
    order = np.argsort(keys, kind="mergesort")  # stable: slots in increasing vehicle id
    first = 0
    while first < n and keys[order[first]] < 0:
        first += 1
    perm = order[first:].copy()
    skeys = keys[perm]
    return perm, skeys, cx, cy, ncx, ncy


@numba.njit(cache=True)
def _row(skeys, row, c0, c1, ncx):
    lo = np.searchsorted(skeys, row * ncx + c0, side="left")
    hi = np.searchsorted(skeys, row * ncx + c1, side="right")
    return lo, hi


@numba.njit(cache=True)
def _scan(i, positions, perm, skeys, cx, cy, ncx, ncy, r2, out, start):
    """Count (out is None-like: start < 0) or write the neighbours of i; returns the count."""
    if cx[i] < 0:
        return 0
    xi = positions[i, 0]
    yi = positions[i, 1]
    c0 = max(cx[i] - 1, 0)
    c1 = min(cx[i] + 1, ncx - 1)
    m = 0
    for row in range(max(cy[i] - 1, 0), min(cy[i] + 1, ncy - 1) + 1):
        lo, hi = _row(skeys, row, c0, c1, ncx)
        for k in range(lo, hi):
            j = perm[k]
            if j == i:
                continue
            dx = positions[j, 0] - xi
            dy = positions[j, 1] - yi
            if dx * dx + dy * dy <= r2:
                if start >= 0:
                    out[start + m] = j
                m += 1
    return m


@numba.njit(cache=True)
def csr_within(positions, radius_m):
    """(offsets (N+1,) int64, index (nnz,) int64): neighbours j of i within radius_m, j
    sorted ascending within each row. Non-finite positions have no neighbours."""
    n = positions.shape[0]
    perm, skeys, cx, cy, ncx, ncy = _bins(positions, max(radius_m, 1e-9))
    r2 = radius_m * radius_m
    counts = np.zeros(n, np.int64)
    dummy = np.empty(0, np.int64)
    for i in range(n):
        counts[i] = _scan(i, positions, perm, skeys, cx, cy, ncx, ncy, r2, dummy, -1)
    offsets = np.zeros(n + 1, np.int64)
    for i in range(n):
        offsets[i + 1] = offsets[i] + counts[i]
    index = np.empty(offsets[n], np.int64)
    for i in range(n):
        _scan(i, positions, perm, skeys, cx, cy, ncx, ncy, r2, index, offsets[i])
        index[offsets[i]:offsets[i + 1]].sort()
    return offsets, index
