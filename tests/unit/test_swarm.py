"""Swarm aggregation (Eqs. 13-18), neighbour search and shore term."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usvswarm.guidance import (
    GuidanceError,
    NeighbourMethod,
    SwarmParams,
    guidance,
    interaction_sum,
    shore_repulsion,
    swarm_velocity,
)
from usvswarm.guidance.swarm import interaction_sum_all_pairs, saturate_kernel
from usvswarm.maps.grid import GridMap

SW = SwarmParams()


def aggregate(pos, t_end_s, dt_s=0.05, params=SW):
    """Aggregation only, ideal kinematics x_i' = u_i^s, explicit Euler."""
    pos = np.array(pos, float)
    n = pos.shape[0]
    act = np.ones(n, np.bool_)
    prm = params.as_array()
    s = np.empty((n, 2))
    us = np.empty((n, 2))
    for _ in range(int(round(t_end_s / dt_s))):
        interaction_sum_all_pairs(pos, act, prm, s)
        saturate_kernel(s, params.k_sat, us)
        pos += dt_s * us
    return pos


def nn_distances(pos):
    d = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


def test_params_layout_and_validation():
    a = SW.as_array()
    assert a[:9].tolist() == [0.2, 1.2, 3.0, 0.5, 60.0, 0.05, 1.0, 0.2, 1.5]
    assert SW.equilibrium_spacing_m == pytest.approx(12.0) and SW.shore_range_m == 15.0
    with pytest.raises(GuidanceError, match="eta_m"):
        SwarmParams(eta_m=0.0)
    with pytest.raises(GuidanceError, match="speed_min_mps"):
        SwarmParams(speed_min_mps=2.0)


@pytest.mark.parametrize("d0", [20.0, 9.0, 5.0, 3.0])
def test_pair_settles_at_12_m_from_any_start(d0):
    """The sound reading of Eq. (18): 2 eta + beta/alpha = 12 m, also from inside 2 eta."""
    pos = aggregate([[0.0, 0.0], [d0, 0.0]], 80.0)
    assert np.hypot(*(pos[1] - pos[0])) == pytest.approx(12.0, abs=1e-3)


@pytest.mark.parametrize("n, expected_m", [(4, 10.5), (6, 8.3), (10, 7.2)])
def test_larger_swarms_settle_between_2eta_and_12_m(n, expected_m):
    rng = np.random.default_rng(n)
    pos = aggregate(rng.uniform(0.0, 25.0, (n, 2)), 200.0)
    nn = nn_distances(pos)
    assert nn.min() > 2 * SW.eta_m and nn.max() <= 12.0 + 1e-3
    assert nn.mean() == pytest.approx(expected_m, abs=1.0)  # NOTES.md reference simulation


def test_saturation_bound_and_direction():
    rng = np.random.default_rng(1)
    pos = rng.uniform(0, 100, (40, 2))
    s = interaction_sum(pos)
    us = swarm_velocity(pos)
    mag = np.hypot(us[:, 0], us[:, 1])
    assert np.all(mag < SW.k_sat)
    np.testing.assert_allclose(mag, SW.k_sat * np.hypot(s[:, 0], s[:, 1]) / (1 + np.hypot(s[:, 0], s[:, 1])))


def test_pair_term_analytic():
    # d = 20: g = -y (alpha - beta/(d - 2 eta)) with y = x_0 - x_1 = (-20, 0)
    s = interaction_sum([[0.0, 0.0], [20.0, 0.0]])
    expected = 20.0 * (0.2 - 1.2 / 14.0)
    np.testing.assert_allclose(s, [[expected, 0.0], [-expected, 0.0]], rtol=1e-13)
    # beyond the visibility range: nothing
    assert np.all(interaction_sum([[0.0, 0.0], [60.5, 0.0]]) == 0.0)
    assert interaction_sum([[0.0, 0.0], [60.0, 0.0]])[0, 0] > 0.0  # edge inclusive
    # inside 2 eta: the floored repulsion beta/eps
    s = interaction_sum([[0.0, 0.0], [4.0, 0.0]])
    assert s[0, 0] == pytest.approx(-4.0 * (1.2 / 0.05 - 0.2))


def test_coincident_vehicles_finite_and_pushed_apart():
    pos = np.array([[5.0, 5.0], [5.0, 5.0], [5.0, 5.0], [30.0, 5.0]])
    for method in (NeighbourMethod.ALL_PAIRS, NeighbourMethod.CELL_LIST):
        s = interaction_sum(pos, method=method)
        assert np.all(np.isfinite(s))
        assert np.all(np.hypot(s[:3, 0], s[:3, 1]) > 0.1)
        np.testing.assert_allclose(s.sum(axis=0), 0.0, atol=1e-12)
    two = interaction_sum([[1.0, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(two[0], -two[1])
    assert np.hypot(*two[0]) == pytest.approx(1.2 - 0.2 * 0.05)  # beta - alpha eps
    # aggregation separates them to the equilibrium
    pos = aggregate([[0.0, 0.0], [0.0, 0.0]], 80.0)
    assert np.hypot(*(pos[1] - pos[0])) == pytest.approx(12.0, abs=1e-3)


def test_inactive_vehicle_repels_but_does_not_attract():
    act = np.array([True, False])
    far = interaction_sum([[0.0, 0.0], [20.0, 0.0]], active=act)
    assert np.all(far == 0.0)  # no attraction to a lost vehicle; lost vehicle not steered
    near = interaction_sum([[0.0, 0.0], [8.0, 0.0]], active=act)
    full = interaction_sum([[0.0, 0.0], [8.0, 0.0]])
    np.testing.assert_allclose(near[0], full[0])
    assert near[0, 0] < 0 and np.all(near[1] == 0.0)
    cell = interaction_sum([[0.0, 0.0], [8.0, 0.0]], active=act, method=NeighbourMethod.CELL_LIST)
    np.testing.assert_allclose(cell, near, atol=1e-12)


def test_cell_list_sparse_layout_matches_all_pairs():
    """Two clusters 100 km apart: too many bins for the dense layout (binary-search path)."""
    rng = np.random.default_rng(7)
    pos = np.vstack([rng.uniform(0, 150, (80, 2)), 1e5 + rng.uniform(0, 150, (80, 2))])
    a = interaction_sum(pos, method=NeighbourMethod.ALL_PAIRS)
    b = interaction_sum(pos, method=NeighbourMethod.CELL_LIST)
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12)


def test_parallel_kernel_equals_serial():
    from usvswarm.guidance.swarm import interaction_sum_cell_list_parallel

    rng = np.random.default_rng(8)
    pos = rng.uniform(0, 400, (300, 2))
    a = interaction_sum(pos, SwarmParams(use_cell_list=True))
    b = np.empty_like(a)
    interaction_sum_cell_list_parallel(pos, np.ones(len(pos), bool),
                                       SwarmParams(use_cell_list=True).as_array(), b)
    assert np.array_equal(a, b)


# -- shore ------------------------------------------------------------------------------------
def shore_map():
    land = np.zeros((60, 60), bool)
    land[:, :10] = True  # land west of x = 10 m (1 m cells): nearest land centre x = 9.5 m
    return GridMap(land, resolution_m=1.0)


def test_shore_term_pushes_away_and_vanishes_beyond_5_eta():
    grid = shore_map()
    pos = np.array([[14.5, 30.5], [9.5 + 14.9, 30.5], [9.5 + 15.2, 30.5], [11.0, 12.5]])
    f, on, d = shore_repulsion(pos, grid)
    np.testing.assert_allclose(d, grid.clearance_at_xy(pos[:, 0], pos[:, 1]), atol=1e-12)
    assert d[0] == pytest.approx(5.0, abs=1e-9)
    np.testing.assert_allclose(f[0], [10.0, 0.0], atol=1e-9)  # magnitude 5 eta - d, eastward
    assert on.tolist() == [True, True, False, True]
    assert f[1, 0] == pytest.approx(0.1, abs=1e-9) and np.all(f[2] == 0.0)
    assert f[3, 0] > 0 and f[3, 0] == pytest.approx(15.0 - 1.5)
    no_land, off, dinf = shore_repulsion(pos, None)
    assert np.all(no_land == 0.0) and not off.any() and np.all(np.isinf(dinf))


def test_guidance_does_not_steer_into_the_shore():
    """u^g points at the shore: its shoreward part is removed and f pushes the vehicle off."""
    grid = shore_map()
    from types import SimpleNamespace

    s = np.arange(0.0, 201.0)
    west = SimpleNamespace(ds_m=1.0, x=200.0 - s, y=np.full_like(s, 30.5), psi=np.full_like(s, math.pi))
    g = guidance([[20.0, 30.5]], [[-1.0, 0.0]], [math.pi], 180.0, west, grid=grid)
    assert g.shore_active[0]
    assert abs(g.heading_ref_rad[0]) < 1e-9  # heading east, away from the shore
    assert g.speed_ref_mps[0] == SW.speed_max_mps  # |f| = 15 - 10.5 = 4.5 m/s, clipped
    far = guidance([[40.0, 30.5]], [[-1.0, 0.0]], [math.pi], 160.0, west, grid=grid)
    assert not far.shore_active[0] and abs(abs(far.heading_ref_rad[0]) - math.pi) < 1e-9
