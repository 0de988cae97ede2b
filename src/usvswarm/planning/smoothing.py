"""Clearance of a path to land and safe smoothing of A* waypoints into a :class:`SplinePath`."""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING

import numpy as np

from usvswarm.errors import PlanningError
from usvswarm.planning.arclength import _as_points, _positive
from usvswarm.planning.path_protocol import ParametricPath
from usvswarm.planning.spline_path import SplinePath

if TYPE_CHECKING:  # pragma: no cover
    from usvswarm.maps.grid import GridMap

__all__ = ["path_clearance_m", "smooth_path"]


# ---------------------------------------------------------------------------------------
# Clearance and safe smoothing
# ---------------------------------------------------------------------------------------
def _clearance_profile(path: ParametricPath, grid: GridMap, ds_m: float | None):
    ds = 0.25 * grid.resolution_m if ds_m is None else _positive(ds_m, "ds_m")
    n = max(2, int(math.ceil(path.length / ds)) + 1)
    s = np.linspace(0.0, path.length, n)
    p = path.position(s)
    return s, p, np.asarray(grid.clearance_at_xy(p[:, 0], p[:, 1]), float)


def path_clearance_m(path: ParametricPath, grid: GridMap, ds_m: float | None = None) -> float:
    """Minimum distance (m) from the path, sampled every ``ds_m`` (default res/4), to land.

    Uses :meth:`GridMap.clearance_at_xy` (distance to the nearest land cell centre; points
    off the map count 0).
    """
    _, _, c = _clearance_profile(path, grid, ds_m)
    return float(c.min())


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index ranges where ``mask`` is True."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def smooth_path(waypoints_xy, grid: GridMap, safety_m: float, cells_xy=None,
                tol_m: float | None = None, max_iter: int = 50) -> SplinePath:
    """Arc-length spline through ``waypoints_xy`` that keeps ``safety_m`` from land.

    Fits :class:`SplinePath`; wherever its clearance (sampled every res/4) falls below
    ``safety_m - tol_m`` (default ``tol_m = 0.5 * resolution``: A* only guarantees cell
    centres), inserts, between the waypoints around the worst point of each violating
    stretch, the point of ``cells_xy`` (the full A* cell path in metres, in order) nearest
    to it -- or, if ``cells_xy`` is None, the midpoint of that waypoint segment -- and refits,
    at most ``max_iter`` times. The result records its clearance in ``min_clearance_m``;
    a ``UserWarning`` is issued if the safety distance could not be restored.
    """
    wp = _as_points(waypoints_xy, "waypoints_xy")
    safety = float(safety_m)
    if not np.isfinite(safety) or safety < 0:
        raise PlanningError(f"safety_m must be a non-negative number, got {safety_m!r}")
    tol = 0.5 * grid.resolution_m if tol_m is None else float(tol_m)
    if not np.isfinite(tol) or tol < 0:
        raise PlanningError(f"tol_m must be a non-negative number, got {tol_m!r}")
    if isinstance(max_iter, bool) or int(max_iter) != max_iter or max_iter < 0:
        raise PlanningError(f"max_iter must be a non-negative integer, got {max_iter!r}")
    cells = None
    if cells_xy is not None:
        cells = _as_points(cells_xy, "cells_xy", min_count=1)
    threshold = safety - tol

    # waypoint list as (point, index into cells or -1)
    pts = wp.copy()
    if cells is not None:
        from scipy.spatial import cKDTree

        tree = cKDTree(cells)
        _, ci = tree.query(pts)
        ci = np.maximum.accumulate(np.asarray(ci, dtype=np.int64))
    else:
        ci = None

    pts, ci = _dedupe(pts, ci)
    path = SplinePath(pts)
    s, p, c = _clearance_profile(path, grid, None)
    for _ in range(int(max_iter)):
        bad = c < threshold
        if not bad.any():
            break
        knots = path.knot_s  # arc length of each (deduplicated) waypoint
        if knots.size != pts.shape[0]:  # duplicates were dropped: keep lists aligned
            pts, ci = _dedupe(pts, ci)
            knots = path.knot_s
        inserts: dict[int, tuple[np.ndarray, int]] = {}
        for a, b in _runs(bad):
            worst = a + int(np.argmin(c[a:b]))
            pv = p[worst]
            seg = int(np.clip(np.searchsorted(knots, s[worst], side="right") - 1, 0, pts.shape[0] - 2))
            if seg in inserts:
                continue
            if ci is not None:
                lo, hi = int(ci[seg]) + 1, int(ci[seg + 1])
                if hi <= lo:
                    continue  # no cell strictly between these waypoints
                cand = cells[lo:hi]
                k = int(np.argmin(np.hypot(cand[:, 0] - pv[0], cand[:, 1] - pv[1])))
                inserts[seg] = (cand[k], lo + k)
            else:
                inserts[seg] = (0.5 * (pts[seg] + pts[seg + 1]), -1)
        if not inserts:
            break
        order = sorted(inserts)
        new_pts = np.insert(pts, [j + 1 for j in order], np.array([inserts[j][0] for j in order]), axis=0)
        if ci is not None:
            ci = np.insert(ci, [j + 1 for j in order], [inserts[j][1] for j in order])
        pts = new_pts
        path = SplinePath(pts)
        s, p, c = _clearance_profile(path, grid, None)
    clearance = float(c.min())
    if clearance < threshold:
        warnings.warn(
            f"smoothed path clearance {clearance:.2f} m is below safety_m - tol_m = {threshold:.2f} m",
            UserWarning,
            stacklevel=2,
        )
    path.min_clearance_m = clearance
    return path


def _dedupe(pts: np.ndarray, ci):
    scale = float(np.ptp(pts, axis=0).max()) + 1.0
    keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > 1e-9 * scale])
    return pts[keep], (None if ci is None else ci[keep])
