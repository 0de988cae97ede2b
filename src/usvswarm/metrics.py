"""Metrics of safety, accuracy and effort: pure functions of a :class:`SimResult`.

All distances in metres. Separation uses every recorded sample; event counts
(near misses, collisions, groundings) count *entries* into the unsafe state, so a pair that
stays close for a minute is one event.
"""

from __future__ import annotations

import numpy as np

from usvswarm.geometry import wrap_angle
from usvswarm.sim.result import SimResult


def pair_distance_stats(positions: np.ndarray):
    """Per-sample minimum pairwise distance (T,) and the nearest-neighbour distance (T, N).

    Every vehicle counts, lost ones included: a vehicle that stopped responding still floats
    there and can be hit. KD-tree per sample, O(N log N); inf where fewer than two vehicles.
    """
    from scipy.spatial import cKDTree

    T, N, _ = positions.shape
    nn = np.full((T, N), np.inf)
    if N < 2:
        return np.full(T, np.inf), nn
    for k in range(T):
        tree = cKDTree(positions[k])
        d, _ = tree.query(positions[k], k=2)
        nn[k] = d[:, 1]
    return nn.min(axis=1), nn


def count_pair_events(positions: np.ndarray, threshold_m: float) -> int:
    """Number of times a pair of vehicles comes closer than ``threshold_m`` (entries)."""
    from scipy.spatial import cKDTree

    T, N, _ = positions.shape
    if N < 2 or threshold_m <= 0:
        return 0
    events = 0
    previous: set = set()
    for k in range(T):
        pairs = cKDTree(positions[k]).query_pairs(threshold_m, output_type="ndarray")
        current = set(map(tuple, pairs.tolist()))
        events += len(current - previous)
        previous = current
    return events


def rising_edges(flags: np.ndarray) -> int:
    """Count False->True transitions along axis 0 of a (T, ...) boolean array (start counts)."""
    f = np.asarray(flags, bool)
    if f.size == 0:
        return 0
    prev = np.vstack([np.zeros((1,) + f.shape[1:], bool), f[:-1]])
    return int(np.count_nonzero(f & ~prev))


def compute_metrics(
    result: SimResult,
    grid=None,
    path=None,
    *,
    eta_m: float = 3.0,
    collision_m: float = 2.0,
) -> dict:
    """The ``metrics.json`` dictionary of a run (see the README for each key)."""
    pos = result.positions
    T, N, _ = pos.shape
    min_sep_t, nn = pair_distance_stats(pos)
    min_sep = float(np.min(min_sep_t)) if N > 1 else None
    out: dict = {
        "arrived": bool(result.arrived),
        "duration_s": float(result.duration_s),
        "n_vehicles": int(N),
        "path_length_m": float(result.path_length_m),
        "min_separation_m": min_sep,
        "near_misses": count_pair_events(pos, 2.0 * eta_m),
        "collisions": count_pair_events(pos, collision_m),
        "near_miss_threshold_m": 2.0 * eta_m,
        "collision_threshold_m": float(collision_m),
    }
    if N > 1:
        out["final_mean_nn_spacing_m"] = float(np.mean(nn[-1]))
    if grid is not None:
        flat = pos.reshape(-1, 2)
        clearance = grid.clearance_at_xy(flat[:, 0], flat[:, 1]).reshape(T, N)
        on_land = grid.is_land_xy(flat[:, 0], flat[:, 1]).reshape(T, N)
        out["min_shore_distance_m"] = float(np.min(clearance)) if np.isfinite(clearance).any() else None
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
    act = result.active
    sref = np.where(act, result.speed_ref, np.nan)
    out["speed_ref_min_mps"] = float(np.nanmin(sref))
    out["speed_ref_max_mps"] = float(np.nanmax(sref))
    err = np.where(act, result.speeds - result.speed_ref, np.nan)
    out["speed_tracking_rms_mps"] = float(np.sqrt(np.nanmean(err**2)))
    herr = wrap_angle(result.headings - result.heading_ref)
    out["heading_tracking_rms_deg"] = float(np.degrees(np.sqrt(np.nanmean(np.where(act, herr, np.nan) ** 2))))
    step = np.linalg.norm(np.diff(pos, axis=0), axis=2)
    dt = np.diff(result.t)
    u = np.abs(result.speeds)
    per_vehicle = []
    for i in range(N):
        per_vehicle.append(
            {
                "vehicle": i,
                "distance_m": float(step[:, i].sum()),
                # Drag power of quadratic damping scales with u^3: integral of u^3 dt (m^3/s^2).
                "energy_proxy_m3ps2": float(np.sum(0.5 * (u[1:, i] ** 3 + u[:-1, i] ** 3) * dt)),
                "active_at_end": bool(act[-1, i]),
            }
        )
    out["per_vehicle"] = per_vehicle
    if "traffic" in result.extras:  # ships (usvswarm.traffic.metrics)
        from usvswarm.traffic.metrics import traffic_metrics

        out.update(traffic_metrics(result, collision_m=collision_m))
    return out
