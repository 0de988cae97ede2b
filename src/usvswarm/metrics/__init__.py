"""Metrics of safety, accuracy and effort: pure functions of a :class:`SimResult`.

``metrics`` is the one place that derives numbers from a run: :func:`compute_metrics` gives
the ``metrics.json`` dictionary, :mod:`usvswarm.metrics.series` the time series that figures
draw (:func:`separation_series`, :func:`shore_distance_series`). Figures and reports only
draw and print what these return.

All distances in metres. Separation uses every recorded sample; event counts count
*entries* into the unsafe state, so a pair that stays close for a minute is one event:

* ``near_misses``: entries of a pair into the 2 eta zone (distance <= 2 eta) during the
  run; a pair that starts at (to rounding, :data:`NEAR_MISS_REL_TOL`) or inside 2 eta has
  not entered it, and counts only if it comes back after leaving;
* ``collisions``: entries within the collision distance, a pair already that close at the
  start counting as one (a collision state must never exist);
* ``groundings``: entries of a vehicle onto land, the start included.

Lost vehicles (one rule, see :mod:`usvswarm.metrics.series`): physical quantities
(separation, shore distance, groundings, distance, energy) count them, since a vehicle that
stopped responding still floats there and can be hit; control quantities (references,
tracking errors) are taken while a vehicle responds.

Nothing here loops over recorded instants: pair distances are vectorised over time in
chunks (:mod:`usvswarm.metrics.pairs`), O(N * neighbours) per instant for large swarms.
"""

from __future__ import annotations

import numpy as np

from usvswarm.geometry import wrap_angle
from usvswarm.metrics.pairs import count_pair_entries, nearest_neighbour_distances
from usvswarm.metrics.series import (
    SeparationSeries,
    ShoreSeries,
    min_shore_distance,
    sample_index,
    separation_series,
    shore_distance,
    shore_distance_series,
)

#: Relative slack of the near-miss threshold: a swarm placed at exactly 2 eta is at it,
#: whatever the rounding of the placement (6 m * 1e-9 = 6 nm).
NEAR_MISS_REL_TOL = 1e-9


def pair_distance_stats(positions: np.ndarray):
    """Per-sample minimum pairwise distance (T,) and the nearest-neighbour distance (T, N).

    Every vehicle counts, lost ones included: a vehicle that stopped responding still floats
    there and can be hit. inf where fewer than two vehicles.
    """
    nn = nearest_neighbour_distances(positions)
    if nn.shape[1] < 2:
        return np.full(nn.shape[0], np.inf), nn
    return nn.min(axis=1), nn


def count_pair_events(positions: np.ndarray, threshold_m: float, *,
                      count_initial: bool = True) -> int:
    """Number of times a pair of vehicles comes within ``threshold_m`` (entries).

    ``count_initial``: a pair already within at the first sample counts as one event (the
    collision rule); ``False`` is the near-miss rule (entries during the run only).
    """
    return count_pair_entries(positions, threshold_m, count_initial=count_initial)


def rising_edges(flags: np.ndarray) -> int:
    """Count False->True transitions along axis 0 of a (T, ...) boolean array (start counts)."""
    f = np.asarray(flags, bool)
    if f.size == 0:
        return 0
    prev = np.vstack([np.zeros((1,) + f.shape[1:], bool), f[:-1]])
    return int(np.count_nonzero(f & ~prev))


def compute_metrics(
    result,
    grid=None,
    path=None,
    *,
    eta_m: float = 3.0,
    collision_m: float = 2.0,
) -> dict:
    """The ``metrics.json`` dictionary of a :class:`SimResult` (see the README for each key)."""
    pos = np.asarray(result.positions, float)
    T, N, _ = pos.shape
    min_sep_t, nn = pair_distance_stats(pos)
    min_sep = float(np.min(min_sep_t)) if N > 1 else None
    out: dict = {
        "arrived": bool(result.arrived),
        "duration_s": float(result.duration_s),
        "n_vehicles": int(N),
        "path_length_m": float(result.path_length_m),
        "min_separation_m": min_sep,
        "near_misses": count_pair_entries(pos, 2.0 * eta_m, count_initial=False,
                                          rel_tol=NEAR_MISS_REL_TOL),
        "collisions": count_pair_entries(pos, collision_m, count_initial=True),
        "near_miss_threshold_m": 2.0 * eta_m,
        "collision_threshold_m": float(collision_m),
    }
    if N > 1:
        out["final_mean_nn_spacing_m"] = float(np.mean(nn[-1]))
    if result.barrier_active is not None:  # safety = "barrier": how often the filter acted
        out["barrier_active_fraction"] = float(np.mean(result.barrier_active))
    if grid is not None:
        flat = pos.reshape(-1, 2)
        clearance = min_shore_distance(flat, grid)
        on_land = grid.is_land_xy(flat[:, 0], flat[:, 1]).reshape(T, N)
        out["min_shore_distance_m"] = clearance if np.isfinite(clearance) else None
        out["groundings"] = rising_edges(on_land)
        out["shore_term_active_fraction"] = float(np.mean(result.shore_active))
    else:
        out["min_shore_distance_m"] = None
        out["groundings"] = 0
    if path is not None:
        _, xte = path.nearest(result.centroid)
        out["centroid_xte_rms_m"] = float(np.sqrt(np.mean(xte**2)))
        out["centroid_xte_max_m"] = float(np.max(np.abs(xte)))
        out["centroid_xte_final_m"] = float(abs(xte[-1]))
        half = T // 2
        out["centroid_xte_rms_second_half_m"] = float(np.sqrt(np.mean(xte[half:] ** 2)))
    out["vt_cross_track_final_m"] = float(abs(result.cross_track_m[-1]))
    out["vt_along_track_final_m"] = float(result.along_track_m[-1])
    act = np.asarray(result.active, bool)
    # control quantities: while the vehicle responds (the one rule, SimResult.while_active)
    sref = result.while_active(result.speed_ref)
    out["speed_ref_min_mps"] = float(np.nanmin(sref))
    out["speed_ref_max_mps"] = float(np.nanmax(sref))
    err = result.while_active(result.speeds - result.speed_ref)
    out["speed_tracking_rms_mps"] = float(np.sqrt(np.nanmean(err**2)))
    herr = result.while_active(wrap_angle(result.headings - result.heading_ref))
    out["heading_tracking_rms_deg"] = float(np.degrees(np.sqrt(np.nanmean(herr**2))))
    # per-vehicle sums over time on contiguous rows (the same summation as a 1-D sum)
    dxy = np.diff(pos, axis=0)
    dx, dy = dxy[..., 0], dxy[..., 1]
    step = np.sqrt(dx * dx + dy * dy)
    distance = np.ascontiguousarray(step.T).sum(axis=1)
    dt = np.diff(result.t)
    u3 = np.abs(np.asarray(result.speeds, float)) ** 3
    # Drag power of quadratic damping scales with u^3: integral of u^3 dt (m^3/s^2), trapezoid.
    power = 0.5 * (u3[1:] + u3[:-1]) * dt[:, None]
    energy = np.ascontiguousarray(power.T).sum(axis=1)
    out["per_vehicle"] = [
        {
            "vehicle": i,
            "distance_m": float(distance[i]),
            "energy_proxy_m3ps2": float(energy[i]),
            "active_at_end": bool(act[-1, i]),
        }
        for i in range(N)
    ]
    if "traffic" in result.extras:  # ships (usvswarm.traffic.metrics)
        from usvswarm.traffic.metrics import traffic_metrics

        out.update(traffic_metrics(result, collision_m=collision_m))
    return out


__all__ = [
    "NEAR_MISS_REL_TOL",
    "SeparationSeries",
    "ShoreSeries",
    "compute_metrics",
    "min_shore_distance",
    "count_pair_events",
    "pair_distance_stats",
    "rising_edges",
    "sample_index",
    "separation_series",
    "shore_distance",
    "shore_distance_series",
]
