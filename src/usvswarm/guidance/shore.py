"""Shore term of the guidance: land cell centres as fixed repulsive points.

The paper's ``f = -(5 eta - d)/d`` (Singh et al. 2020, Sect. 4) is given without direction;
decisions (NOTES.md pitfalls):

* ``d`` is the distance to the nearest land cell centre, found from the map's nearest-land
  index over the vehicle's cell and its 8 neighbours. For ``d < 5 eta``:
  ``f = shore_gain (5 eta - d)/d (x_i - x_land)`` (away from shore, magnitude
  ``shore_gain (5 eta - d)``), added **outside** the saturation (inside it the term is
  < k_sat and cannot stop a vehicle driven by u* = 1 m/s); the guidance step also removes
  the shoreward component of ``u^g`` for that vehicle (``shore_active``).
* Vehicles exactly on a land centre are pushed along +x. Vehicles off the map use the
  nearest in-map cell. A map without land is a (2, 1, 1) index of -1 (no term).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def nearest_land_point(x, y, land_index, resolution_m):
    """(distance m, x_land, y_land) of the nearest land cell centre to (x, y).

    Uses the map's nearest-land index (2, H, W) over the point's cell and its 8
    neighbours (exact within the grid's accuracy); ``inf`` distance if the map has no land.
    """
    h = land_index.shape[1]
    w = land_index.shape[2]
    col = int(math.floor(x / resolution_m))
    row = h - 1 - int(math.floor(y / resolution_m))
    col = min(max(col, 0), w - 1)
    row = min(max(row, 0), h - 1)
    best = np.inf
    bx = np.nan
    by = np.nan
    for dr in range(-1, 2):
        r = min(max(row + dr, 0), h - 1)
        for dc in range(-1, 2):
            c = min(max(col + dc, 0), w - 1)
            lr = land_index[0, r, c]
            lc = land_index[1, r, c]
            if lr < 0:
                continue
            lx = (lc + 0.5) * resolution_m
            ly = (h - lr - 0.5) * resolution_m
            d2 = (x - lx) * (x - lx) + (y - ly) * (y - ly)
            if d2 < best:
                best = d2
                bx = lx
                by = ly
    return math.sqrt(best), bx, by


@numba.njit(cache=True)
def _shore_distances(positions, land_index, resolution_m):
    d = np.empty(positions.shape[0])
    for i in range(positions.shape[0]):
        d[i] = nearest_land_point(positions[i, 0], positions[i, 1], land_index, resolution_m)[0]
    return d


@numba.njit(cache=True, inline="always")
def shore_kernel(positions, active, land_index, resolution_m, eta_m, shore_gain, f_out, n_out, on_out):
    """Shore term f_i = shore_gain (5 eta - d)/d (x_i - x_land) for d < 5 eta, else 0.

    Also writes the unit outward normal ``n_out`` (zero when inactive) and the flag ``on_out``.
    """
    for i in numba.prange(positions.shape[0]):
        fx, fy, nx, ny, on = _shore_one(positions[i, 0], positions[i, 1], active[i], land_index,
                                        resolution_m, eta_m, shore_gain)
        f_out[i, 0] = fx
        f_out[i, 1] = fy
        n_out[i, 0] = nx
        n_out[i, 1] = ny
        on_out[i] = on


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _surely_beyond(x, y, land_index, resolution_m, rng):
    """True if (x, y) is certainly at least ``rng`` from every land cell centre (one lookup).

    The index is an exact Euclidean distance transform (``scipy.ndimage``), so the nearest
    land centre of the point's own cell centre c is at the true distance d(c), and the
    distance of the point is at least d(c) - |x - c| (it is 1-Lipschitz); a map without
    land has -1 everywhere. Where this holds the 3 x 3 search would find d >= rng too, so
    skipping it changes no result (a margin of 1e-9 relative covers rounding).
    """
    h = land_index.shape[1]
    w = land_index.shape[2]
    col = min(max(int(math.floor(x / resolution_m)), 0), w - 1)
    row = min(max(h - 1 - int(math.floor(y / resolution_m)), 0), h - 1)
    lr = land_index[0, row, col]
    if lr < 0:
        return True
    lc = land_index[1, row, col]
    cx = (col + 0.5) * resolution_m
    cy = (h - row - 0.5) * resolution_m
    dc = math.sqrt(((lc - col) * resolution_m) ** 2 + ((lr - row) * resolution_m) ** 2)
    dx = math.sqrt((x - cx) * (x - cx) + (y - cy) * (y - cy))
    return dc - dx >= rng * (1.0 + 1e-9) + 1e-9


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _shore_one(x, y, active, land_index, resolution_m, eta_m, shore_gain):
    """Shore term of one vehicle: (f_x, f_y, n_x, n_y, on); zeros when inactive or far."""
    if not active:
        return 0.0, 0.0, 0.0, 0.0, False
    rng = 5.0 * eta_m
    if _surely_beyond(x, y, land_index, resolution_m, rng):
        return 0.0, 0.0, 0.0, 0.0, False
    d, lx, ly = nearest_land_point(x, y, land_index, resolution_m)
    if d >= rng:
        return 0.0, 0.0, 0.0, 0.0, False
    if d > 0.0:
        nx = (x - lx) / d
        ny = (y - ly) / d
    else:
        nx = 1.0
        ny = 0.0
    mag = shore_gain * (rng - d)
    return mag * nx, mag * ny, nx, ny, True
