"""Time series and decimation for the interactive replay (pure numpy, no I/O).

The replay's strip plots, per recorded instant, the minimum pairwise separation and the
minimum distance of any vehicle to land, computed by :mod:`usvswarm.metrics`
(``min_separation_per_instant``, ``min_shore_distance_per_instant``) and handed in by the
caller (:func:`usvswarm.outputs.write_replay`): viz draws, metrics derives. The page
holds fewer instants than a run records when the screen cannot show more:
:func:`frame_indices` picks them and
:func:`envelope_min` reduces a series to screen columns without losing its minima.
"""

from __future__ import annotations

import numpy as np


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
