"""Cell-list neighbour search of the interaction sum S_i (Eq. 13), O(N K), rebuilt every step.

Uniform square bins of side ``visibility_m``, counting-sorted row-major, each vehicle
scanning the three contiguous slot ranges of its 3 x 3 bins (binary search instead of a
dense bin table when the swarm is spread over > max(4 N, 4096) bins): about 9/pi
candidates per in-range pair, one sqrt and one divide each (the pair terms of
:mod:`usvswarm.guidance.interaction`). Symmetric evaluation (each pair once, added to
both) was measured slower: the scatter to the second vehicle stops vectorisation, so each
vehicle sums its own neighbours, which also keeps the threaded sum equal to the serial one
bit for bit. Non-finite positions are left out (S = 0, not a neighbour).

The loop over vehicles is a ``numba.prange`` in a kernel marked ``inline="always"``: a
plain loop from Python or a serial kernel, threads when inlined into a ``parallel=True``
entry point such as :func:`interaction_sum_cell_list_parallel` (only top-level entry points
are ``parallel=True``; see docs/INTERFACES.md). The Verlet list
(:mod:`usvswarm.guidance.verlet`) reuses :func:`_build_cells`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usvswarm.guidance.interaction import _span, _span_coincident
from usvswarm.params.guidance import SW_ALPHA, SW_BETA, SW_EPS, SW_ETA, SW_VISIBILITY


@numba.njit(cache=True)
def _build_cells(positions, cell_m):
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
def _sparse_row_range(row, c0, c1, ncx, sorted_keys):
    """Slots [lo, hi) of bins (c0..c1, row) by binary search (sparse layout)."""
    lo = np.searchsorted(sorted_keys, row * ncx + c0, side="left")
    hi = np.searchsorted(sorted_keys, row * ncx + c1, side="right")
    return lo, hi


@numba.njit(cache=True)
def _cell_coincident(k, perm, xs, ys, caps, cxs, cys, ncx, ncy, start, sorted_keys, dense, prm):
    """Coincident-pair terms (rare path) of the vehicle in slot k over its 3 x 3 bins."""
    cx = cxs[k]
    cy = cys[k]
    c0 = max(cx - 1, 0)
    c1 = min(cx + 1, ncx - 1)
    sx = 0.0
    sy = 0.0
    eps = prm[SW_EPS]
    for row in range(max(cy - 1, 0), min(cy + 1, ncy - 1) + 1):
        if dense:
            lo = start[row * ncx + c0]
            hi = start[row * ncx + c1 + 1]
        else:
            lo, hi = _sparse_row_range(row, c0, c1, ncx, sorted_keys)
        gx, gy = _span_coincident(perm[k], k, xs[k], ys[k], lo, hi, xs, ys, caps, perm, prm[SW_ALPHA],
                                  prm[SW_BETA], 2.0 * prm[SW_ETA], eps * eps, eps)
        sx += gx
        sy += gy
    return sx, sy


@numba.njit(cache=True)
def _cell_setup(positions, active, swarm_params, out):
    perm, xs, ys, cxs, cys, ncx, ncy, start, sorted_keys, dense = _build_cells(
        positions, swarm_params[SW_VISIBILITY]
    )
    nf = perm.shape[0]
    caps = np.empty(nf)
    act = np.empty(nf, np.bool_)
    for k in range(nf):
        act[k] = active[perm[k]]
        caps[k] = np.inf if act[k] else 0.0
    out[:, :] = 0.0  # inactive and non-finite vehicles: S = 0
    return perm, xs, ys, caps, act, cxs, cys, ncx, ncy, start, sorted_keys, dense


@numba.njit(cache=True, inline="always")
def interaction_sum_cell_list(positions, active, swarm_params, out):
    """Cell-list S_i of Eqs. (13), (14), (17) into ``out`` (N, 2): O(N K).

    Each vehicle scans the three row ranges of its 3 x 3 bins (contiguous slots); the loop
    over vehicles is a ``prange`` (threads when inlined into a ``parallel=True`` caller).
    """
    perm, xs, ys, caps, act, cxs, cys, ncx, ncy, start, sorted_keys, dense = _cell_setup(
        positions, active, swarm_params, out
    )
    alpha = swarm_params[SW_ALPHA]
    beta = swarm_params[SW_BETA]
    two_eta = 2.0 * swarm_params[SW_ETA]
    r2 = swarm_params[SW_VISIBILITY] ** 2
    eps = swarm_params[SW_EPS]
    eps2 = eps * eps
    for k in numba.prange(perm.shape[0]):
        if not act[k]:
            continue
        xi = xs[k]
        yi = ys[k]
        cx = cxs[k]
        cy = cys[k]
        c0 = max(cx - 1, 0)
        c1 = min(cx + 1, ncx - 1)
        sx = 0.0
        sy = 0.0
        nc = 0
        for row in range(max(cy - 1, 0), min(cy + 1, ncy - 1) + 1):
            if dense:
                lo = start[row * ncx + c0]
                hi = start[row * ncx + c1 + 1]
            else:
                lo, hi = _sparse_row_range(row, c0, c1, ncx, sorted_keys)
            gx, gy, c = _span(k, xi, yi, lo, hi, xs, ys, caps, alpha, beta, two_eta, r2, eps, eps2)
            sx += gx
            sy += gy
            nc += c
        if nc > 1:  # the vehicle itself counts once: other coincident vehicles present
            gx, gy = _cell_coincident(k, perm, xs, ys, caps, cxs, cys, ncx, ncy, start, sorted_keys,
                                      dense, swarm_params)
            sx += gx
            sy += gy
        out[perm[k], 0] = sx
        out[perm[k], 1] = sy


@numba.njit(cache=True, parallel=True)
def interaction_sum_cell_list_parallel(positions, active, swarm_params, out):
    """:func:`interaction_sum_cell_list` on all numba threads (its ``prange`` over vehicles).

    Deterministic: each vehicle sums its own neighbours in a fixed order (no cross-thread
    reductions), so the result equals the serial kernel's bit for bit.
    """
    interaction_sum_cell_list(positions, active, swarm_params, out)
