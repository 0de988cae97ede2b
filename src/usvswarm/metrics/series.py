"""Time series derived from a run, for figures and reports (which only draw them).

The rule for lost vehicles (one rule, everywhere in usvswarm): a vehicle that stopped
responding still floats there (it drifts with the current), so every *physical* quantity
counts it: separations (it can be hit), shore distance and groundings, distance travelled.
*Control* quantities (reference speed and heading, tracking errors) exist only while a
vehicle responds, so they are taken over active samples only (``SimResult.while_active``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from usvswarm.metrics.pairs import nearest_neighbour_distances


def sample_index(n_samples: int, max_samples: int | None = None) -> np.ndarray:
    """Indices of at most ``max_samples`` samples, evenly spread, first and last included."""
    if max_samples is None or n_samples <= max_samples:
        return np.arange(n_samples)
    return np.unique(np.linspace(0, n_samples - 1, int(max_samples)).round().astype(int))


def _nan_reduce(fn, a: np.ndarray, axis: int) -> np.ndarray:
    """``fn`` (nanmin, nanmedian, ...) along ``axis``; NaN (no warning) where all NaN."""
    if a.shape[axis] == 0:
        shape = list(a.shape)
        del shape[axis]
        return np.full(shape, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return fn(a, axis=axis)


@dataclass(frozen=True)
class SeparationSeries:
    """Inter-vehicle distances over a run (every vehicle counts, lost ones included).

    Attributes: ``index`` (S,) sample indices into ``result.t``; ``t_s`` (S,) times, s;
    ``min_m`` (S,) minimum pairwise distance, m; ``nn_m`` (S, N) each vehicle's
    nearest-neighbour distance, m; ``median_nn_m`` (S,) median over vehicles of ``nn_m``;
    ``per_vehicle_min_nn_m`` (N,) each vehicle's smallest ``nn_m`` over the samples. NaN
    where fewer than two vehicles.
    """

    index: np.ndarray
    t_s: np.ndarray
    min_m: np.ndarray
    nn_m: np.ndarray
    median_nn_m: np.ndarray
    per_vehicle_min_nn_m: np.ndarray

    @property
    def n_vehicles(self) -> int:
        return int(self.nn_m.shape[1])


@dataclass(frozen=True)
class ShoreSeries:
    """Distance of every vehicle (lost ones included) to the nearest land cell centre.

    Attributes: ``index`` (S,), ``t_s`` (S,) as in :class:`SeparationSeries`;
    ``distance_m`` (S, N), m, ``inf`` where the map has no land; ``min_m`` and ``median_m``
    (S,) over vehicles.
    """

    index: np.ndarray
    t_s: np.ndarray
    distance_m: np.ndarray
    min_m: np.ndarray
    median_m: np.ndarray

    @property
    def n_vehicles(self) -> int:
        return int(self.distance_m.shape[1])


def separation_series(result, max_samples: int | None = None) -> SeparationSeries:
    """Minimum pairwise separation and nearest-neighbour distances at (sampled) instants."""
    pos = np.asarray(result.positions, float)
    idx = sample_index(pos.shape[0], max_samples)
    nn = nearest_neighbour_distances(pos[idx])
    nn = np.where(np.isfinite(nn), nn, np.nan)
    return SeparationSeries(
        index=idx,
        t_s=np.asarray(result.t, float)[idx],
        min_m=_nan_reduce(np.nanmin, nn, 1),
        nn_m=nn,
        median_nn_m=_nan_reduce(np.nanmedian, nn, 1),
        per_vehicle_min_nn_m=_nan_reduce(np.nanmin, nn, 0),
    )


def shore_distance(result, grid, index=None) -> np.ndarray:
    """(S, N) distance (m) of every vehicle to the nearest land cell centre at ``index``.

    One vectorised ``grid.clearance_at_xy`` call; ``index`` defaults to every sample.
    """
    pos = np.asarray(result.positions, float)
    idx = np.arange(pos.shape[0]) if index is None else np.asarray(index, int)
    p = pos[idx]
    d = grid.clearance_at_xy(p[..., 0].ravel(), p[..., 1].ravel())
    return np.asarray(d, float).reshape(len(idx), pos.shape[1])


def min_shore_distance(positions, grid) -> float:
    """Smallest ``grid.clearance_at_xy`` over all points (..., 2), m (inf if no land).

    The same number as the minimum of the full evaluation, from a fraction of the points:
    a point in cell c has a clearance of at least the cell centre's (``grid.clearance_m[c]``)
    minus half a cell diagonal, so only points whose lower bound reaches the exact clearance
    of the point in the clearest-looking cell can hold the minimum; those few are evaluated
    exactly.
    """
    pts = np.asarray(positions, float).reshape(-1, 2)
    if len(pts) == 0 or not np.asarray(grid.land).any():
        return float("inf")
    x, y = pts[:, 0], pts[:, 1]
    inside = np.asarray(grid.contains_xy(x, y), bool)
    if not inside.all():
        return 0.0  # clearance_at_xy gives 0 off the map
    row, col = grid.xy_to_cell(x, y)
    row = np.clip(np.atleast_1d(row), 0, grid.height - 1)
    col = np.clip(np.atleast_1d(col), 0, grid.width - 1)
    centre = np.asarray(grid.clearance_m, float)[row, col]
    half_diag = 0.5 * np.sqrt(2.0) * float(grid.resolution_m)
    best = int(np.argmin(centre))  # its exact clearance bounds the minimum from above
    upper = float(grid.clearance_at_xy(x[best:best + 1], y[best:best + 1])[0])
    cand = centre - half_diag <= upper + 1e-9 * max(upper, 1.0)
    return float(np.min(grid.clearance_at_xy(x[cand], y[cand])))


def shore_distance_series(result, grid, max_samples: int | None = None) -> ShoreSeries:
    """Each vehicle's distance to land at (sampled) instants, with min and median."""
    idx = sample_index(np.asarray(result.positions).shape[0], max_samples)
    d = shore_distance(result, grid, idx)
    return ShoreSeries(
        index=idx,
        t_s=np.asarray(result.t, float)[idx],
        distance_m=d,
        min_m=_nan_reduce(np.nanmin, d, 1),
        median_m=_nan_reduce(np.nanmedian, d, 1),
    )


# --- per-instant minima over raw position arrays (the replay page's strip) ---
def min_shore_distance_per_instant(positions: np.ndarray, grid) -> np.ndarray:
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


def min_separation_per_instant(positions: np.ndarray) -> np.ndarray:
    """(T,) minimum pairwise distance (m) per instant, NaN where fewer than two vehicles.

    The minimum over vehicles of the nearest-neighbour distance (lost vehicles count, as in
    ``metrics.json``); rows with a non-finite position are NaN.
    """
    pos = np.asarray(positions, float)
    T = pos.shape[0]
    out = np.full(T, np.nan)
    if pos.ndim != 3 or pos.shape[1] < 2 or T == 0:
        return out
    ok = np.isfinite(pos).all(axis=(1, 2))
    if ok.any():
        nn = nearest_neighbour_distances(pos[ok])
        out[ok] = _nan_reduce(np.nanmin, np.where(np.isfinite(nn), nn, np.nan), 1)
    return out
