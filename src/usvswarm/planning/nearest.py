"""Nearest segment of a dense polyline to many points: a uniform bucket grid over the
segments and a ring search per point (numba), the coarse stage of
:meth:`~usvswarm.planning.arclength._ArcLengthPath.nearest`.

Each segment is registered in every cell its bounding box touches (cells at least as large
as the longest segment, so at most 2 x 2 cells). For a point the search scans rings of
cells around its (clamped) cell until the unscanned cells are farther than the best
segment plus ``tol_m``; it returns the best segment's projection and, when another local
minimum of the polyline distance lies within ``tol_m`` of the best (another branch of the
path almost as close), that one too, so the refinement on the true curve can decide.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["SegmentGrid", "nearest_seeds"]

#: Cells of a grid per segment (a path fills few of a rectangle's cells) and at most.
_CELLS_PER_SEGMENT = 16
_MAX_CELLS = 1 << 20


class SegmentGrid:
    """Bucket grid over the segments ``p[j] -> p[j+1]`` of a polyline ``p`` (n+1, 2) m."""

    def __init__(self, p: np.ndarray):
        p = np.ascontiguousarray(p, dtype=np.float64)
        a, b = p[:-1], p[1:]
        lo = np.minimum(a, b)
        hi = np.maximum(a, b)
        x0, y0 = p.min(axis=0)
        span = p.max(axis=0) - p.min(axis=0)
        longest = float(np.max(np.hypot(*(b - a).T))) if a.shape[0] else 0.0
        area = (span[0] + longest + 1e-9) * (span[1] + longest + 1e-9)
        cells = min(_CELLS_PER_SEGMENT * a.shape[0], _MAX_CELLS)
        c = max(longest * (1.0 + 1e-9), math.sqrt(area / cells), 1e-9)
        nx = int(span[0] // c) + 1
        ny = int(span[1] // c) + 1
        i0 = np.clip(((lo - (x0, y0)) // c).astype(np.int64), 0, (nx - 1, ny - 1))
        i1 = np.clip(((hi - (x0, y0)) // c).astype(np.int64), 0, (nx - 1, ny - 1))
        seg = np.arange(a.shape[0], dtype=np.int64)
        corners = [(ix, iy) for ix in (i0[:, 0], i1[:, 0]) for iy in (i0[:, 1], i1[:, 1])]
        cells = np.concatenate([ix + nx * iy for ix, iy in corners])
        keys = np.unique(cells * a.shape[0] + np.tile(seg, 4))
        cell, segs = keys // a.shape[0], keys % a.shape[0]
        counts = np.bincount(cell, minlength=nx * ny)
        self.start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.segs = segs.astype(np.int64)
        self.p = p
        self.x0, self.y0, self.cell_m, self.nx, self.ny = float(x0), float(y0), float(c), nx, ny


def nearest_seeds(grid: SegmentGrid, s_c: np.ndarray, pts: np.ndarray, tol_m: float):
    """(s1 (M,), s2 (M,)): arc length of the projection on the nearest segment, and on the
    nearest other local minimum within ``tol_m`` of it (NaN where there is none)."""
    s1 = np.empty(pts.shape[0])
    s2 = np.empty(pts.shape[0])
    _seeds(np.ascontiguousarray(pts, dtype=np.float64), grid.p, s_c, grid.x0, grid.y0, grid.cell_m,
           grid.nx, grid.ny, grid.start, grid.segs, float(tol_m), s1, s2)
    return s1, s2


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _seg_d2(px, py, p, j):
    """(squared distance, fraction w in [0, 1]) from (px, py) to segment p[j] -> p[j+1]."""
    ax, ay = p[j, 0], p[j, 1]
    sx, sy = p[j + 1, 0] - ax, p[j + 1, 1] - ay
    L2 = sx * sx + sy * sy
    w = ((px - ax) * sx + (py - ay) * sy) / (L2 if L2 > 0 else 1.0)
    w = min(max(w, 0.0), 1.0)
    dx, dy = px - (ax + w * sx), py - (ay + w * sy)
    return dx * dx + dy * dy, w


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _unscanned_bound(px, py, x0, y0, c, nx, ny, cx, cy, r):
    """Lower bound of the distance from (px, py) to any cell outside the block of radius
    ``r`` around (cx, cy); inf when the block covers the grid."""
    b = np.inf
    if cx - r > 0:
        b = min(b, max(0.0, px - (x0 + (cx - r) * c)))
    if cx + r < nx - 1:
        b = min(b, max(0.0, x0 + (cx + r + 1) * c - px))
    if cy - r > 0:
        b = min(b, max(0.0, py - (y0 + (cy - r) * c)))
    if cy + r < ny - 1:
        b = min(b, max(0.0, y0 + (cy + r + 1) * c - py))
    return b


@numba.njit(cache=True)
def _seeds(pts, p, s_c, x0, y0, c, nx, ny, start, segs, tol, s1, s2):
    nseg = p.shape[0] - 1
    for k in range(pts.shape[0]):  # per query point; each scans a few cells
        px, py = pts[k, 0], pts[k, 1]
        cx = min(max(int(math.floor((px - x0) / c)), 0), nx - 1)
        cy = min(max(int(math.floor((py - y0) / c)), 0), ny - 1)
        best, bw, bj = np.inf, 0.0, 0
        r = 0
        while True:
            for iy in range(max(cy - r, 0), min(cy + r, ny - 1) + 1):
                edge = iy == cy - r or iy == cy + r
                step = 1 if edge else 2 * r
                ix = cx - r
                while ix <= cx + r:
                    if 0 <= ix < nx:
                        cell = ix + nx * iy
                        for q in range(start[cell], start[cell + 1]):
                            j = segs[q]
                            d2, w = _seg_d2(px, py, p, j)
                            if d2 < best or (d2 == best and j < bj):
                                best, bw, bj = d2, w, j
                    ix += step
            bound = _unscanned_bound(px, py, x0, y0, c, nx, ny, cx, cy, r)
            if bound > math.sqrt(best) + tol or bound == np.inf:  # inf: every cell scanned
                break  # (also when no distance is finite: a point at 1e300 m or NaN)
            r += 1
        s1[k] = s_c[bj] + bw * (s_c[bj + 1] - s_c[bj])
        # another local minimum of the segment distance, away from the best one
        lim = (math.sqrt(best) + tol) ** 2
        best2, bw2, bj2 = np.inf, 0.0, -1
        for iy in range(max(cy - r, 0), min(cy + r, ny - 1) + 1):
            for ix in range(max(cx - r, 0), min(cx + r, nx - 1) + 1):
                cell = ix + nx * iy
                for q in range(start[cell], start[cell + 1]):
                    j = segs[q]
                    if abs(j - bj) <= 2:
                        continue
                    d2, w = _seg_d2(px, py, p, j)
                    if d2 > lim or d2 >= best2:
                        continue
                    if j > 0 and _seg_d2(px, py, p, j - 1)[0] < d2:
                        continue
                    if j < nseg - 1 and _seg_d2(px, py, p, j + 1)[0] < d2:
                        continue
                    best2, bw2, bj2 = d2, w, j
        s2[k] = s_c[bj2] + bw2 * (s_c[bj2 + 1] - s_c[bj2]) if bj2 >= 0 else np.nan
