"""metrics.py on synthetic results with known answers."""

import numpy as np
import pytest

from usvswarm.maps.grid import GridMap
from usvswarm.metrics import compute_metrics, count_pair_events, pair_distance_stats, rising_edges
from usvswarm.planning.paths import SplinePath
from usvswarm.sim.result import SimResult


def _result(pos, t=None, speeds=None, sref=None):
    T, N, _ = pos.shape
    t = np.arange(T, dtype=float) if t is None else t
    speeds = np.ones((T, N)) if speeds is None else speeds
    return SimResult(
        t=t, positions=pos, headings=np.zeros((T, N)), speeds=speeds,
        ground_velocity=np.zeros((T, N, 2)), speed_ref=speeds if sref is None else sref,
        heading_ref=np.zeros((T, N)), centroid=pos.mean(axis=1), vt_s=np.zeros(T),
        along_track_m=np.zeros(T), cross_track_m=np.zeros(T), active=np.ones((T, N), bool),
        shore_active=np.zeros((T, N), bool), arrived=True, path_length_m=100.0, dt_s=1.0,
    )


def test_pair_events_count_entries_not_samples():
    # distance between two vehicles: 10, 5, 4, 8, 5, 1, 10 m
    d = np.array([10.0, 5.0, 4.0, 8.0, 5.0, 1.0, 10.0])
    pos = np.zeros((len(d), 2, 2))
    pos[:, 1, 0] = d
    assert count_pair_events(pos, 6.0) == 2
    assert count_pair_events(pos, 2.0) == 1
    min_t, nn = pair_distance_stats(pos)
    np.testing.assert_allclose(min_t, d)
    m = compute_metrics(_result(pos), eta_m=3.0, collision_m=2.0)
    assert m["min_separation_m"] == pytest.approx(1.0)
    assert m["near_misses"] == 2 and m["collisions"] == 1


def test_rising_edges():
    f = np.array([[0, 1], [1, 1], [0, 0], [1, 0]], bool)
    assert rising_edges(f) == 3


def test_grounding_shore_distance_and_cross_track():
    land = np.zeros((20, 40), bool)
    land[:5, 10:12] = True  # a pier from the north edge, cells rows 0-4, cols 10-11 (1 m cells)
    grid = GridMap(land, 1.0)
    x = np.linspace(0.5, 30.5, 31)
    y_track = np.full_like(x, 17.5)  # passes through the pier (y 15..20 is rows 0-4)
    pos = np.stack([np.column_stack([x, y_track]), np.column_stack([x, y_track - 10])], axis=1)
    path = SplinePath.from_waypoints(np.array([[0.0, 10.0], [40.0, 10.0]]))
    m = compute_metrics(_result(pos), grid, path)
    assert m["groundings"] == 1
    assert m["min_shore_distance_m"] == pytest.approx(0.0)
    # centroid at y = 12.5, path at y = 10: cross-track error 2.5 m everywhere
    assert m["centroid_xte_rms_m"] == pytest.approx(2.5, abs=1e-6)
    assert m["centroid_xte_final_m"] == pytest.approx(2.5, abs=1e-6)
    pv = m["per_vehicle"]
    assert pv[0]["distance_m"] == pytest.approx(30.0)
    assert pv[0]["energy_proxy_m3ps2"] == pytest.approx(30.0)  # u = 1 m/s for 30 s


def test_speed_reference_bounds_and_tracking():
    pos = np.zeros((3, 1, 2))
    m = compute_metrics(_result(pos, speeds=np.array([[0.2], [1.0], [1.5]]),
                                sref=np.array([[0.2], [1.2], [1.5]])))
    assert m["speed_ref_min_mps"] == 0.2 and m["speed_ref_max_mps"] == 1.5
    assert m["speed_tracking_rms_mps"] == pytest.approx(np.sqrt(0.04 / 3))
    assert m["min_separation_m"] is None
