"""Time series and decimation for the interactive replay (pure numpy, no I/O).

The replay's strip plots, per recorded instant, the minimum pairwise separation (from
:func:`usvswarm.metrics.pair_distance_stats`, the numbers behind ``metrics.json``) and the
minimum distance of any vehicle to land (the map's clearance, ``GridMap.clearance_at_xy``,
as ``metrics.json``'s ``min_shore_distance_m``). The page holds fewer instants than a run
records when the screen cannot show more: :func:`frame_indices` picks them and
:func:`envelope_min` reduces a series to screen columns without losing its minima.
"""

from __future__ import annotations

import numpy as np


def shore_distance_series(positions: np.ndarray, grid) -> np.ndarray:
    """(T,) minimum over vehicles of the distance (m) to the nearest land cell centre.

    ``positions`` (T, N, 2) map metres. One vectorised ``grid.clearance_at_xy`` call over all
    samples; every vehicle counts (a lost one drifting ashore still grounds), as in
    ``metrics.json``. ``inf`` where the map has no land, NaN where no position is finite.
    """
    pos = np.asarray(positions, float)
    T, N = pos.shape[:2]
    if T == 0 or N == 0:
        return np.full(T, np.nan)
    flat = pos.reshape(-1, 2)
    ok = np.isfinite(flat).all(axis=1)
    d = np.full(flat.shape[0], np.nan)
    if ok.any():
        d[ok] = np.asarray(grid.clearance_at_xy(flat[ok, 0], flat[ok, 1]), float)
    d = d.reshape(T, N)
    out = np.full(T, np.nan)
    has = np.isfinite(d).any(axis=1) | np.isinf(d).any(axis=1)
    out[has] = np.nanmin(np.where(np.isnan(d[has]), np.inf, d[has]), axis=1)
    return out


def min_separation_series(positions: np.ndarray) -> np.ndarray:
    """(T,) minimum pairwise distance (m) per instant, NaN where fewer than two vehicles.

    Delegates to :func:`usvswarm.metrics.pair_distance_stats` (lost vehicles count, as in
    ``metrics.json``); rows with a non-finite position are NaN.
    """
    from usvswarm.metrics import pair_distance_stats

    pos = np.asarray(positions, float)
    T = pos.shape[0]
    out = np.full(T, np.nan)
    if pos.shape[1] < 2 or T == 0:
        return out
    ok = np.isfinite(pos).all(axis=(1, 2))
    if ok.any():
        m, _ = pair_distance_stats(pos[ok])
        out[ok] = np.where(np.isfinite(m), m, np.nan)
    return out


def frame_indices(n_samples: int, n_vehicles: int, *, max_frames: int,
                  max_vehicle_samples: int) -> np.ndarray:
    """Indices of the recorded instants the page keeps: evenly strided, first and last kept.

    At most ``max_frames`` instants (no more than a slider can address) and at most
    ``max_vehicle_samples`` (instants x vehicles: the page's size budget).
    """
    if n_samples <= 0:
        return np.zeros(0, np.int64)
    cap = max(2, min(int(max_frames), int(max_vehicle_samples) // max(1, int(n_vehicles))))
    if n_samples <= cap:
        return np.arange(n_samples, dtype=np.int64)
    stride = int(np.ceil((n_samples - 1) / (cap - 1)))
    idx = np.arange(0, n_samples, stride, dtype=np.int64)
    if idx[-1] != n_samples - 1:
        idx = np.append(idx, n_samples - 1)
    return idx


def envelope_min(t: np.ndarray, values: np.ndarray, n_bins: int):
    """Reduce a series to at most ``n_bins`` points: the minimum of each bin, at its time.

    Returns ``(t_b, v_b)``; a bin's time is that of its minimum (its first sample when the bin
    is all NaN, which then stays NaN). No minimum of the series is lost, so a close pass
    shorter than a screen column still shows. Vectorised with ``np.minimum.reduceat``.
    """
    t = np.asarray(t, float)
    v = np.asarray(values, float)
    T = len(t)
    if T <= n_bins:
        return t.copy(), v.copy()
    starts = np.unique(np.floor(np.arange(n_bins) * (T / n_bins)).astype(np.int64))
    filled = np.where(np.isnan(v), np.inf, v)
    vmin = np.minimum.reduceat(filled, starts)
    # position of each bin's minimum: first index in the bin reaching it
    bin_of = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, T)))
    hit = filled == vmin[bin_of]
    first_hit = np.full(len(starts), -1, np.int64)
    where = np.flatnonzero(hit)
    # reversed assignment keeps the first hit of each bin
    first_hit[bin_of[where[::-1]]] = where[::-1]
    first_hit = np.where(first_hit < 0, starts, first_hit)
    allnan = np.minimum.reduceat(np.isnan(v).astype(np.int8), starts).astype(bool)
    vout = np.where(allnan, np.nan, vmin)
    return t[first_hit], vout
