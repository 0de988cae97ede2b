"""The vectorised metrics against the per-instant implementation they replaced.

``_ref_*`` are the functions of usvswarm.metrics as they were before the vectorisation
(one KD-tree per recorded instant, a Python loop over time), kept here verbatim as the
independent implementation. The new near-miss rule differs from the old count only at the
start (a pair already inside 2 eta at t = 0 is no entry), which the tests account for.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usvswarm.maps.grid import GridMap
from usvswarm.metrics import (
    compute_metrics,
    count_pair_events,
    min_shore_distance,
    pair_distance_stats,
    separation_series,
    shore_distance_series,
)
from usvswarm.metrics import pairs as pairs_mod
from usvswarm.sim.result import SimResult


# -- today's implementation (reference) ---------------------------------------------------
def _ref_pair_distance_stats(positions):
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


def _ref_count_pair_events(positions, threshold_m):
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


def _inside_at_start(positions, threshold_m):
    from scipy.spatial.distance import pdist

    if positions.shape[1] < 2:
        return 0
    return int(np.count_nonzero(pdist(positions[0]) <= threshold_m))


def _random_run(seed, T, N, spread_m=30.0, step_m=1.5):
    """A random walk of N vehicles: pairs come and go across the thresholds."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(0.0, spread_m, (1, N, 2))
    return start + np.cumsum(rng.normal(0.0, step_m, (T, N, 2)), axis=0)


def _result(pos, active=None):
    T, N, _ = pos.shape
    return SimResult(
        t=np.arange(T, dtype=float), positions=pos, headings=np.zeros((T, N)),
        speeds=np.ones((T, N)), ground_velocity=np.zeros((T, N, 2)),
        speed_ref=np.ones((T, N)), heading_ref=np.zeros((T, N)), centroid=pos.mean(axis=1),
        vt_s=np.zeros(T), along_track_m=np.zeros(T), cross_track_m=np.zeros(T),
        active=np.ones((T, N), bool) if active is None else active,
        shore_active=np.zeros((T, N), bool), arrived=True, path_length_m=1.0, dt_s=1.0,
    )


# -- same numbers on random runs ------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 60), st.integers(1, 12),
       st.floats(0.5, 12.0))
def test_small_swarms_match_the_reference(seed, T, N, threshold):
    pos = _random_run(seed, T, N)
    m_new, nn_new = pair_distance_stats(pos)
    m_ref, nn_ref = _ref_pair_distance_stats(pos)
    np.testing.assert_array_equal(nn_new, nn_ref)  # bit for bit
    np.testing.assert_array_equal(m_new, m_ref)
    ref = _ref_count_pair_events(pos, threshold)
    assert count_pair_events(pos, threshold) == ref
    assert count_pair_events(pos, threshold, count_initial=False) == (
        ref - _inside_at_start(pos, threshold))


@settings(max_examples=12, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 25), st.integers(41, 150),
       st.floats(0.5, 6.0))
def test_large_swarms_kd_tree_path_matches_the_reference(seed, T, N, threshold):
    assert N > pairs_mod.BRUTE_MAX_N  # the stacked KD-tree method
    pos = _random_run(seed, T, N, spread_m=60.0)
    m_new, nn_new = pair_distance_stats(pos)
    m_ref, nn_ref = _ref_pair_distance_stats(pos)
    np.testing.assert_array_equal(nn_new, nn_ref)
    np.testing.assert_array_equal(m_new, m_ref)
    ref = _ref_count_pair_events(pos, threshold)
    assert count_pair_events(pos, threshold) == ref
    assert count_pair_events(pos, threshold, count_initial=False) == (
        ref - _inside_at_start(pos, threshold))


@pytest.mark.parametrize("N", [5, 80])
def test_chunk_boundaries_do_not_change_the_counts(monkeypatch, N):
    pos = _random_run(7, 90, N)
    want = (_ref_count_pair_events(pos, 4.0), _ref_pair_distance_stats(pos)[1])
    monkeypatch.setattr(pairs_mod, "_BRUTE_ELEMS", 3 * N * N)  # 3 instants per chunk
    monkeypatch.setattr(pairs_mod, "_TREE_POINTS", 4 * N)
    assert count_pair_events(pos, 4.0) == want[0]
    np.testing.assert_array_equal(pair_distance_stats(pos)[1], want[1])


def test_far_apart_instants_are_never_paired():
    # vehicles spread over kilometres: the stacking gap must exceed every in-instant distance
    rng = np.random.default_rng(3)
    pos = rng.uniform(-5000.0, 5000.0, (6, 60, 2))
    np.testing.assert_array_equal(pair_distance_stats(pos)[1], _ref_pair_distance_stats(pos)[1])
    assert count_pair_events(pos, 800.0) == _ref_count_pair_events(pos, 800.0)


# -- the near-miss rule (issue 10 item 4) ----------------------------------------------------
def _line_of_two(distances):
    d = np.asarray(distances, float)
    pos = np.zeros((len(d), 2, 2))
    pos[:, 1, 0] = d
    return pos


def test_a_swarm_starting_at_or_inside_two_eta_is_no_near_miss():
    eta = 3.0
    for start in (2 * eta, 5.0):
        pos = _line_of_two([start, start, 7.0, 9.0, 12.0])  # starts there, then separates
        m = compute_metrics(_result(pos), eta_m=eta)
        assert m["near_misses"] == 0, start
    # a lattice at exactly 2 eta that holds still: no entry either
    lattice = np.array([[0.0, 0.0], [6.0, 0.0], [0.0, 6.0], [6.0, 6.0]])
    m = compute_metrics(_result(np.repeat(lattice[None], 20, axis=0)), eta_m=eta)
    assert m["near_misses"] == 0 and m["min_separation_m"] == pytest.approx(6.0)


def test_near_misses_count_entries_during_the_run():
    # inside at the start (no entry), out, back in (entry), out, in (entry)
    pos = _line_of_two([5.0, 7.0, 5.9, 6.5, 1.5, 8.0])
    m = compute_metrics(_result(pos), eta_m=3.0, collision_m=2.0)
    assert m["near_misses"] == 2
    assert m["collisions"] == 1
    # coming to exactly 2 eta is an entry (distance <= 2 eta), as in the old count
    assert compute_metrics(_result(_line_of_two([9.0, 6.0, 9.0])), eta_m=3.0)["near_misses"] == 1
    # a collision state at the start is a collision
    assert compute_metrics(_result(_line_of_two([1.0, 5.0])), collision_m=2.0)["collisions"] == 1


def test_a_pair_placed_at_two_eta_that_dips_inside_has_not_entered():
    # placed at 2 eta (off by rounding either way), then a fraction of a millimetre inside,
    # then out: the start, not an approach (issue 10 item 4)
    for start in (6.0, 6.0 + 4e-15, 6.0 - 4e-15):
        pos = _line_of_two([start, 5.9999, 5.998, 6.04, 9.0])
        assert compute_metrics(_result(pos), eta_m=3.0)["near_misses"] == 0, start
    # ... but coming back after leaving is an entry
    pos = _line_of_two([6.0, 5.999, 6.5, 5.5, 7.0])
    assert compute_metrics(_result(pos), eta_m=3.0)["near_misses"] == 1


# -- series: one rule for lost vehicles -----------------------------------------------------
def test_series_count_lost_vehicles_and_match_the_metrics():
    pos = _random_run(11, 40, 6)
    active = np.ones((40, 6), bool)
    active[10:, 2] = False
    res = _result(pos, active)
    sep = separation_series(res)
    m_ref, nn_ref = _ref_pair_distance_stats(pos)  # every vehicle, lost ones too
    np.testing.assert_array_equal(sep.min_m, m_ref)
    np.testing.assert_array_equal(sep.nn_m, nn_ref)
    np.testing.assert_allclose(sep.median_nn_m, np.median(nn_ref, axis=1))
    np.testing.assert_array_equal(sep.per_vehicle_min_nn_m, nn_ref.min(axis=0))
    assert compute_metrics(res)["min_separation_m"] == float(np.nanmin(sep.min_m))
    few = separation_series(res, max_samples=7)
    assert len(few.index) == 7 and few.index[0] == 0 and few.index[-1] == 39
    np.testing.assert_array_equal(few.nn_m, nn_ref[few.index])

    land = np.zeros((30, 30), bool)
    land[:, :3] = True
    grid = GridMap(land, 2.0)
    pos_map = np.clip(pos + 30.0, 7.0, 59.0)
    res = _result(pos_map, active)
    shore = shore_distance_series(res, grid)
    flat = pos_map.reshape(-1, 2)
    full = grid.clearance_at_xy(flat[:, 0], flat[:, 1]).reshape(40, 6)
    np.testing.assert_array_equal(shore.distance_m, full)  # lost vehicle 2 included
    np.testing.assert_array_equal(shore.min_m, full.min(axis=1))
    assert compute_metrics(res, grid)["min_shore_distance_m"] == float(full.min())


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.floats(0.3, 5.0))
def test_min_shore_distance_equals_the_full_evaluation(seed, res_m):
    rng = np.random.default_rng(seed)
    land = rng.random((25, 35)) < 0.08
    land[0, 0] = True
    grid = GridMap(land, res_m)
    w, h = 35 * res_m, 25 * res_m
    pts = rng.uniform([0.0, 0.0], [w * 0.9999, h * 0.9999], (rng.integers(1, 400), 2))
    full = grid.clearance_at_xy(pts[:, 0], pts[:, 1])
    assert min_shore_distance(pts, grid) == float(full.min())
    assert min_shore_distance(np.vstack([pts, [[-1.0, 2.0]]]), grid) == 0.0
    assert min_shore_distance(pts, GridMap(np.zeros((5, 5), bool), 1.0)) == float("inf")
