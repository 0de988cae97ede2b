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
(:mod:`usvswarm.guidance.verlet`) and the sensing candidate lists use the same bins
(:func:`usvswarm.sensing.neighbours.build_cells`).
"""

from __future__ import annotations

import numba
import numpy as np

from usvswarm.guidance.interaction import _span, _span_coincident, pair_params
from usvswarm.params.guidance import SW_ALPHA, SW_BETA, SW_EPS, SW_PAIR_FLOOR, SW_VISIBILITY
from usvswarm.sensing.neighbours import build_cells as _build_cells
from usvswarm.sensing.neighbours import row_range as _row_range
from usvswarm.sensing.neighbours import stencil as _stencil


@numba.njit(cache=True)
def _cell_coincident(k, perm, xs, ys, caps, cxs, cys, ncx, ncy, start, sorted_keys, dense, prm):
    """Coincident-pair terms (rare path) of the vehicle in slot k over its 3 x 3 bins."""
    c0, c1, r0, r1 = _stencil(k, cxs, cys, ncx, ncy)
    sx = 0.0
    sy = 0.0
    eps = prm[SW_EPS]
    for row in range(r0, r1 + 1):
        lo, hi = _row_range(row, c0, c1, ncx, start, sorted_keys, dense)
        gx, gy = _span_coincident(perm[k], k, xs[k], ys[k], lo, hi, xs, ys, caps, perm, prm[SW_ALPHA],
                                  prm[SW_BETA], prm[SW_PAIR_FLOOR], eps * eps, eps)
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
    alpha, beta, two_eta, r2, eps, eps2 = pair_params(swarm_params)
    for k in numba.prange(perm.shape[0]):
        if not act[k]:
            continue
        xi = xs[k]
        yi = ys[k]
        c0, c1, r0, r1 = _stencil(k, cxs, cys, ncx, ncy)
        sx = 0.0
        sy = 0.0
        nc = 0
        for row in range(r0, r1 + 1):
            lo, hi = _row_range(row, c0, c1, ncx, start, sorted_keys, dense)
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
