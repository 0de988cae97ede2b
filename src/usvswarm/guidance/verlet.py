"""Verlet neighbour list of the interaction sum S_i (Eq. 13): built once, reused across steps.

The list holds, for every active vehicle, the vehicles within ``R + skin`` (``R`` =
``visibility_m``, ``skin`` = ``verlet_skin_m``) of it when it was built, found with the
cell list of :mod:`usvswarm.guidance.cell_list` (bins of ``R + skin``). Vehicles are kept
in bin order (slots), so neighbours are near in memory; each step gathers the current
positions into that order and sums the pair terms of :mod:`usvswarm.guidance.interaction`
over the listed candidates (branch-free, vectorised: about ``((R + skin)/R)^2``
candidates per in-range pair instead of the cell list's 9/pi).

**Rebuild rule.** Let ``D_i`` be vehicle i's displacement since the last build
(measured on the positions the guidance is given, noise included) and ``c`` the mean of
the ``D_i``. A pair's distance has changed by at most ``|D_i - D_j| <= |D_i - c| +
|D_j - c|`` (a common shift changes no distance), so while every ``|D_i - c| <= skin/2``
a pair not listed (more than ``R + skin`` apart at the build) is still more than ``R``
apart: the listed candidates are all the neighbours and S_i equals the cell list's to
rounding (1e-12). A swarm moving together along its path (the common term u^g is the
same for every vehicle) thus keeps its list for many steps. The list is rebuilt before a
step when some ``|D_i - c|`` exceeds ``skin/2 (1 - 1e-6)`` (the factor covers rounding
of the distances), when the set of active vehicles changed, when a position is
non-finite, or when ``R`` or the skin changed.
Each candidate list has the active neighbours first and the inactive ones (repulsion only)
after, so the inner loops need no per-candidate cap.

**Fall-back rule** (noise that forces rebuilds). Steps are counted in windows of
``WINDOW`` (16) steps; if more than ``WINDOW_MAX_BUILDS`` (8) of a window's steps
rebuilt the list (white GNSS noise larger than about skin/8 does this: the largest of N
noise displacements exceeds skin/2 every step), a rebuild costs more than the steps the
list is reused for, and the next ``COOL_STEPS`` (256) steps use the cell list; then the
Verlet list is tried again (one build and one window). The counters are in the state
(``info``), so the rule is deterministic: the same positions give the same builds.

**State** (a tuple of arrays, allocated once by :func:`neighbour_state` and passed to
every step; the engine keeps it across steps)::

    ref (N, 2) float64     positions at the last build
    act_ref (N,) bool      active flags at the last build
    perm (N,) int64        vehicle in slot k (slots = finite vehicles, bin order)
    ptr (N + 1,) int64     slot k owns nbr[ptr[k]:ptr[k + 1]]; its candidates are
    pmid, pend (N,) int64  nbr[ptr[k]:pmid[k]] (active) and nbr[pmid[k]:pend[k]] (inactive)
    nbr (C,) int32         candidate slots (capacity C, grown by 3/2 when short)
    xs, ys (N,) float64    current positions by slot (scratch)
    info (I_NINFO,) int64  counters, see the ``I_*`` indices
    fpar (2,) float64      R and skin of the last build

A build that needs more than C candidates allocates a larger ``nbr`` and returns the new
tuple; ``info[I_BUILT_CAP]`` records the capacity the list was built in, so a caller still
holding the old tuple sees a mismatch and rebuilds (never reads a stale list). Threads:
the build and the sum are ``prange`` loops over slots in kernels marked
``inline="always"`` and each slot writes only its own entries, so thread count never
changes a number (serial == threaded bit for bit).
"""

from __future__ import annotations

import numba
import numpy as np

from usvswarm.guidance.cell_list import interaction_sum_cell_list
from usvswarm.guidance.interaction import _FASTMATH, coincident_or_zero, g_weight, pair_params
from usvswarm.params.guidance import SW_SKIN, SW_VISIBILITY
from usvswarm.sensing.neighbours import build_cells as _build_cells
from usvswarm.sensing.neighbours import moved_apart
from usvswarm.sensing.neighbours import row_range as _row_range
from usvswarm.sensing.neighbours import stencil as _stencil

# indices of the state's info array
I_BUILT_CAP = 0  #: capacity of the nbr array the current list lives in (-1: no list)
I_NF = 1  #: number of slots (finite vehicles) of the current list
I_STEPS = 2  #: interaction sums done with this state
I_BUILDS = 3  #: list builds
I_WIN_STEPS = 4  #: steps in the current window
I_WIN_BUILDS = 5  #: builds in the current window
I_COOL = 6  #: cell-list steps left (fall-back)
I_FALLBACKS = 7  #: fall-backs to the cell list
I_CELL_STEPS = 8  #: steps done by the cell list in fall-back
I_NINFO = 9

WINDOW = 16
WINDOW_MAX_BUILDS = 8
COOL_STEPS = 256
#: rebuild margin: displacement threshold is skin/2 (1 - REBUILD_MARGIN)
REBUILD_MARGIN = 1e-6


def neighbour_state(n: int, capacity: int = 0):
    """A fresh Verlet-list state for ``n`` vehicles (no list yet; ``n = 0``: no state).

    ``capacity``: initial number of candidate slots (grown on demand).
    """
    info = np.zeros(I_NINFO, np.int64)
    info[I_BUILT_CAP] = -1
    return (np.zeros((n, 2)), np.zeros(n, np.bool_), np.zeros(n, np.int64),
            np.zeros(n + 1, np.int64), np.zeros(n, np.int64), np.zeros(n, np.int64),
            np.zeros(max(int(capacity), 0), np.int32), np.zeros(n), np.zeros(n), info, np.zeros(2))


@numba.njit(cache=True)
def _empty_state():
    info = np.zeros(I_NINFO, np.int64)
    info[I_BUILT_CAP] = -1
    return (np.zeros((0, 2)), np.zeros(0, np.bool_), np.zeros(0, np.int64), np.zeros(1, np.int64),
            np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int32), np.zeros(0), np.zeros(0),
            info, np.zeros(2))


@numba.njit(cache=True)
def _fresh_state(n):
    info = np.zeros(I_NINFO, np.int64)
    info[I_BUILT_CAP] = -1
    return (np.zeros((n, 2)), np.zeros(n, np.bool_), np.zeros(n, np.int64), np.zeros(n + 1, np.int64),
            np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(0, np.int32), np.zeros(n), np.zeros(n),
            info, np.zeros(2))


@numba.njit(cache=True)
def _fill_span(k, xi, yi, lo, hi, xs, ys, act_s, want_active, rc2, nbr, p):
    """Append to ``nbr[p:]`` the slots m != k of [lo, hi) within rc of (xi, yi) whose activity
    is ``want_active``; returns the new end. Branch-free: slot m is always written at p and p
    advances when it is kept (so nbr[p] may be written once past the kept entries)."""
    for m in range(lo, hi):
        dx = xi - xs[m]
        dy = yi - ys[m]
        keep = (dx * dx + dy * dy <= rc2) & (m != k) & (act_s[m] == want_active)
        nbr[p] = m
        p += keep
    return p


@numba.njit(cache=True, inline="always")
def verlet_build(positions, active, swarm_params, nb):
    """(Re)build the list of ``nb`` on ``positions``; returns the state (a new tuple if the
    candidate array had to grow).

    One distance pass: slot k owns ``nbr[ptr[k]:ptr[k + 1]]``, as many entries as slots in
    its 3 x 3 bins (known from the bin table), of which the first ``pend[k] - ptr[k]`` are
    its candidates (active ones before ``pmid[k]``); the rest is slack for the branch-free
    fill.
    """
    ref, act_ref, perm, ptr, pmid, pend, nbr, xs, ys, info, fpar = nb
    n = positions.shape[0]
    r = swarm_params[SW_VISIBILITY]
    skin = swarm_params[SW_SKIN]
    rc = r + skin
    rc2 = rc * rc
    perm_s, xs_s, ys_s, cxs, cys, ncx, ncy, start, sorted_keys, dense = _build_cells(positions, rc)
    nf = perm_s.shape[0]
    act_s = np.empty(nf, np.bool_)
    n_inactive = 0
    for k in range(nf):
        act_s[k] = active[perm_s[k]]
        n_inactive += not act_s[k]
    ptr[0] = 0
    for k in range(nf):
        c = 0
        if act_s[k]:
            c0, c1, r0, r1 = _stencil(k, cxs, cys, ncx, ncy)
            for row in range(r0, r1 + 1):
                lo, hi = _row_range(row, c0, c1, ncx, start, sorted_keys, dense)
                c += hi - lo
        ptr[k + 1] = ptr[k] + c
    total = ptr[nf]
    if total > nbr.shape[0]:
        nbr = np.empty(max(total + total // 2, 16), np.int32)
    for k in numba.prange(nf):
        p = ptr[k]
        if act_s[k]:
            c0, c1, r0, r1 = _stencil(k, cxs, cys, ncx, ncy)
            for row in range(r0, r1 + 1):
                lo, hi = _row_range(row, c0, c1, ncx, start, sorted_keys, dense)
                p = _fill_span(k, xs_s[k], ys_s[k], lo, hi, xs_s, ys_s, act_s, True, rc2, nbr, p)
            pmid[k] = p
            if n_inactive > 0:
                for row in range(r0, r1 + 1):
                    lo, hi = _row_range(row, c0, c1, ncx, start, sorted_keys, dense)
                    p = _fill_span(k, xs_s[k], ys_s[k], lo, hi, xs_s, ys_s, act_s, False, rc2, nbr, p)
        else:
            pmid[k] = p
        pend[k] = p
    for k in range(nf):
        perm[k] = perm_s[k]
    for i in range(n):
        ref[i, 0] = positions[i, 0]
        ref[i, 1] = positions[i, 1]
        act_ref[i] = active[i]
    info[I_NF] = nf
    info[I_BUILT_CAP] = nbr.shape[0]
    info[I_BUILDS] += 1
    fpar[0] = r
    fpar[1] = skin
    return ref, act_ref, perm, ptr, pmid, pend, nbr, xs, ys, info, fpar


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def verlet_in_use(nb, n):
    """True if ``nb`` holds a list for ``n`` vehicles that the last sum used (not in a
    fall-back, not stale): valid for the positions of that step."""
    return n > 0 and nb[0].shape[0] == n and nb[9][I_BUILT_CAP] == nb[6].shape[0]


@numba.njit(cache=True, inline="always")
def verlet_is_valid(positions, active, swarm_params, nb):
    """True if the list of ``nb`` still holds every neighbour of ``positions`` (rebuild rule)."""
    ref, act_ref, perm, ptr, pmid, pend, nbr, xs, ys, info, fpar = nb
    n = positions.shape[0]
    r = swarm_params[SW_VISIBILITY]
    skin = swarm_params[SW_SKIN]
    if (info[I_BUILT_CAP] != nbr.shape[0] or ref.shape[0] != n or fpar[0] != r
            or fpar[1] != skin):
        return False
    if moved_apart(positions, ref, 0.5 * skin * (1.0 - REBUILD_MARGIN)):
        return False
    for i in range(n):
        if active[i] != act_ref[i]:
            return False
    return True


@numba.njit(cache=True, fastmath=_FASTMATH, error_model="numpy")
def _list_span(xi, yi, lo, hi, nbr, xs, ys, cap, alpha, beta, two_eta, r2, eps, eps2):
    """Sum of g(x_i - x_m) over candidates nbr[lo:hi] with eps <= d <= R (weight capped at
    ``cap``: inf for active neighbours, 0 for inactive ones); count of candidates with d < eps."""
    sx = 0.0
    sy = 0.0
    nc = 0
    for q in range(lo, hi):
        m = nbr[q]
        dx = xi - xs[m]
        dy = yi - ys[m]
        d2 = dx * dx + dy * dy
        w = g_weight(d2, cap, alpha, beta, two_eta, r2, eps, eps2)
        sx -= dx * w
        sy -= dy * w
        nc += d2 < eps2
    return sx, sy, nc


@numba.njit(cache=True)
def _list_coincident(i, xi, yi, lo, hi, nbr, xs, ys, perm, cap, alpha, beta, two_eta, eps2, eps):
    """Coincident-pair terms (d < eps, rare path) of vehicle i from candidates nbr[lo:hi]."""
    sx = 0.0
    sy = 0.0
    for q in range(lo, hi):
        m = nbr[q]
        gx, gy = coincident_or_zero(i, perm[m], xi - xs[m], yi - ys[m], cap, alpha, beta, two_eta,
                                    eps, eps2)
        sx += gx
        sy += gy
    return sx, sy


@numba.njit(cache=True, inline="always")
def verlet_sum(positions, active, swarm_params, out, nb):
    """S_i of Eqs. (13), (14), (17) into ``out`` (N, 2) over the list of ``nb`` (must be valid)."""
    ref, act_ref, perm, ptr, pmid, pend, nbr, xs, ys, info, fpar = nb
    n = positions.shape[0]
    nf = info[I_NF]
    alpha, beta, two_eta, r2, eps, eps2 = pair_params(swarm_params)
    if nf < n:
        out[:, :] = 0.0  # non-finite vehicles: S = 0
    for k in numba.prange(nf):
        i = perm[k]
        xs[k] = positions[i, 0]
        ys[k] = positions[i, 1]
    for k in numba.prange(nf):
        i = perm[k]
        sx = 0.0
        sy = 0.0
        if active[i]:
            xi = xs[k]
            yi = ys[k]
            lo = ptr[k]
            mid = pmid[k]
            hi = pend[k]
            sx, sy, nc = _list_span(xi, yi, lo, mid, nbr, xs, ys, np.inf, alpha, beta, two_eta, r2,
                                    eps, eps2)
            if mid < hi:
                gx, gy, c = _list_span(xi, yi, mid, hi, nbr, xs, ys, 0.0, alpha, beta, two_eta, r2,
                                       eps, eps2)
                sx += gx
                sy += gy
                nc += c
            if nc > 0:  # coincident neighbours (rare)
                gx, gy = _list_coincident(i, xi, yi, lo, mid, nbr, xs, ys, perm, np.inf, alpha, beta,
                                          two_eta, eps2, eps)
                sx += gx
                sy += gy
                gx, gy = _list_coincident(i, xi, yi, mid, hi, nbr, xs, ys, perm, 0.0, alpha, beta,
                                          two_eta, eps2, eps)
                sx += gx
                sy += gy
        out[i, 0] = sx
        out[i, 1] = sy


@numba.njit(cache=True, inline="always")
def interaction_sum_verlet(positions, active, swarm_params, out, nb):
    """S_i into ``out`` with the Verlet list of ``nb``: check, rebuild or fall back; returns
    the state (see the module docstring for the rules)."""
    info = nb[9]
    info[I_STEPS] += 1
    if info[I_COOL] > 0:  # fall-back period: the cell list
        info[I_COOL] -= 1
        info[I_CELL_STEPS] += 1
        interaction_sum_cell_list(positions, active, swarm_params, out)
        return nb
    rebuilt = False
    if not verlet_is_valid(positions, active, swarm_params, nb):
        nb = verlet_build(positions, active, swarm_params, nb)
        rebuilt = True
    info[I_WIN_STEPS] += 1
    if rebuilt:
        info[I_WIN_BUILDS] += 1
    verlet_sum(positions, active, swarm_params, out, nb)
    if info[I_WIN_STEPS] >= WINDOW:
        if info[I_WIN_BUILDS] > WINDOW_MAX_BUILDS:
            info[I_COOL] = COOL_STEPS
            info[I_FALLBACKS] += 1
            info[I_BUILT_CAP] = -1  # the list is stale when the fall-back ends
        info[I_WIN_STEPS] = 0
        info[I_WIN_BUILDS] = 0
    return nb
