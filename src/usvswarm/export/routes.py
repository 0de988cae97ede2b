"""Per-vehicle planned routes for autopilots: formation offsets in the path frame.

Pure helpers (arrays in, arrays out) plus the run-level route builder shared by the QGC WPL
and MOOS writers. See the :mod:`usvswarm.export` docstring for the rule
``w_k + R(psi_f(w_k)) [along_i, cross_i]``.
"""

from __future__ import annotations

import math

import numpy as np

_MAX_PAIRS = 65_536  # pairs per brute-force block (cache-sized: 3x faster than 2e6)


def nearest_sample(points, samples) -> np.ndarray:
    """Index of the nearest of ``samples`` (S, 2) for each of ``points`` (M, 2), Euclidean.

    Brute force in blocks of at most ``_MAX_PAIRS`` pairs (no scipy import; a few thousand
    path samples against a few thousand instants is a few tens of ms); ties take the
    lowest index.
    """
    p = np.asarray(points, float).reshape(-1, 2)
    s = np.asarray(samples, float).reshape(-1, 2)
    out = np.empty(p.shape[0], dtype=np.intp)
    step = max(1, _MAX_PAIRS // max(1, s.shape[0]))
    for a in range(0, p.shape[0], step):
        blk = p[a:a + step]
        d2 = (blk[:, None, 0] - s[None, :, 0]) ** 2 + (blk[:, None, 1] - s[None, :, 1]) ** 2
        out[a:a + step] = np.argmin(d2, axis=1)
    return out


def formation_offsets(positions, active, path_xy, path_psi, tail_fraction: float = 0.5):
    """Mean offset of each vehicle from the barycentre in the path frame -> (N, 2) [along, cross] m.

    positions (T, N, 2) m, active (T, N) bool, path samples ``path_xy`` (S, 2) with tangent
    angle ``path_psi`` (S,) rad. At each sample the barycentre of the active vehicles is
    projected on the nearest path sample, and ``d_i = x_i - x_bar`` is rotated into that
    sample's frame: ``along = d . t``, ``cross = d . n`` with ``t = (cos psi, sin psi)`` and
    ``n = (-sin psi, cos psi)`` (left positive, as ``ParametricPath.nearest``). The mean is
    over the last ``tail_fraction`` of the samples where the vehicle is active (NaN if never).
    """
    pos = np.asarray(positions, float)
    act = np.asarray(active, bool) & np.all(np.isfinite(pos), axis=-1)
    path_xy = np.asarray(path_xy, float).reshape(-1, 2)
    psi = np.asarray(path_psi, float).ravel()
    T, N = act.shape
    cnt = act.sum(axis=1)
    ok = cnt > 0
    if T == 0 or not ok.any():
        return np.full((N, 2), np.nan)
    first = int(math.floor((1.0 - tail_fraction) * T))
    sel = np.zeros(T, bool)
    sel[min(first, T - 1):] = True
    sel &= ok
    pos = pos[sel]
    act = act[sel]
    masked = np.where(act[..., None], pos, 0.0)
    bary = masked.sum(axis=1) / act.sum(axis=1)[:, None]
    k = nearest_sample(bary, path_xy)
    c, s = np.cos(psi[k]), np.sin(psi[k])
    d = pos - bary[:, None, :]
    along = d[..., 0] * c[:, None] + d[..., 1] * s[:, None]
    cross = -d[..., 0] * s[:, None] + d[..., 1] * c[:, None]
    n = act.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_along = np.where(act, along, 0.0).sum(axis=0) / n
        mean_cross = np.where(act, cross, 0.0).sum(axis=0) / n
    out = np.column_stack([mean_along, mean_cross])
    out[n == 0] = np.nan
    return out


def offset_route(waypoints_xy, psi_rad, offset_along_cross):
    """Waypoints shifted by a path-frame offset: ``w_k + R(psi_k) [along, cross]`` -> (M, 2) m."""
    w = np.asarray(waypoints_xy, float).reshape(-1, 2)
    psi = np.broadcast_to(np.asarray(psi_rad, float), (w.shape[0],))
    a, cr = (float(v) for v in np.asarray(offset_along_cross, float).ravel()[:2])
    c, s = np.cos(psi), np.sin(psi)
    return np.column_stack([w[:, 0] + a * c - cr * s, w[:, 1] + a * s + cr * c])


def subsample_idx(s: np.ndarray, spacing_m: float) -> np.ndarray:
    """Indices of path rows at least ``spacing_m`` apart in s; first and last always kept.

    A greedy O(n) pass over path.csv's few thousand rows (about 1 ms; the rule depends on the
    last kept row, so it is sequential).
    """
    n = s.size
    if spacing_m <= 0 or n <= 2:
        return np.arange(n)
    keep = [0]
    last = s[0]
    for i, si in enumerate(s[1:n - 1].tolist(), start=1):
        if si - last >= spacing_m:
            keep.append(i)
            last = si
    keep.append(n - 1)
    return np.asarray(keep)


def vehicle_routes(run, opt) -> dict[int, np.ndarray]:
    """vehicle id -> planned route (M, 2) map metres (computed once per run and options)."""
    return run.memo(("routes", opt), lambda: _vehicle_routes(run, opt))


def _route_base(run, opt):
    """Base route (M, 2) m and tangent angle at each point (M,) rad."""
    s, pxy, psi = run.path_arrays
    if opt.route_spacing_m is not None:
        idx = subsample_idx(s, opt.route_spacing_m)
        return pxy[idx], psi[idx]
    w = run.waypoints
    if w is None or len(w) < 2:
        w = pxy[[0, -1]] if len(pxy) > 1 else pxy
    return w, psi[nearest_sample(w, pxy)]


def _vehicle_routes(run, opt) -> dict[int, np.ndarray]:
    base, psi = _route_base(run, opt)
    ids, pos, act = run.position_block
    if opt.offset_routes:
        _, pxy, ppsi = run.path_arrays
        off = formation_offsets(pos, act, pxy, ppsi, opt.offset_tail_fraction)
    else:
        off = np.zeros((ids.size, 2))
    routes = {}
    for i, vid in enumerate(ids.tolist()):  # one per vehicle
        o = off[i] if np.isfinite(off[i]).all() else np.zeros(2)
        routes[int(vid)] = offset_route(base, psi, o)
    return routes
