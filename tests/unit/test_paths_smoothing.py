"""smooth_path / path_clearance_m on a synthetic L-shaped corridor map."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from usvswarm.errors import PlanningError
from usvswarm.maps.grid import GridMap
from usvswarm.planning.paths import SplinePath, path_clearance_m, smooth_path

RES_M = 1.0
HALF_WIDTH_M = 13.0
SAFETY_M = 10.0


@pytest.fixture(scope="module")
def corridor():
    """200 x 200 m map, water only in an L: east along y = 40.5, then north along x = 150.5."""
    h = w = 200
    xc = (np.arange(w) + 0.5) * RES_M
    yc = (h - np.arange(h) - 0.5) * RES_M
    X, Y = np.meshgrid(xc, yc)
    water = ((np.abs(Y - 40.5) <= HALF_WIDTH_M) & (X >= 5) & (X <= 150.5 + HALF_WIDTH_M)) | (
        (np.abs(X - 150.5) <= HALF_WIDTH_M) & (Y >= 40.5 - HALF_WIDTH_M) & (Y <= 195)
    )
    grid = GridMap(~water, RES_M)
    wp = np.array([[20.5, 40.5], [150.5, 40.5], [150.5, 180.5]])
    cells = np.vstack(
        [
            np.column_stack([np.arange(20.5, 150.5, 1.0), np.full(130, 40.5)]),
            np.column_stack([np.full(141, 150.5), np.arange(40.5, 181.0, 1.0)]),
        ]
    )
    return grid, wp, cells


def test_centreline_is_safe_but_plain_spline_cuts_the_margin(corridor):
    grid, wp, cells = corridor
    assert grid.clearance_at_xy(cells[:, 0], cells[:, 1]).min() >= SAFETY_M + 3
    plain = SplinePath.from_waypoints(wp)
    assert path_clearance_m(plain, grid) < SAFETY_M - 0.5 * RES_M - 5  # overshoots into the walls


@pytest.mark.parametrize("use_cells", [True, False])
def test_smooth_path_restores_the_safety_distance(corridor, use_cells):
    grid, wp, cells = corridor
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sm = smooth_path(wp, grid, SAFETY_M, cells_xy=cells if use_cells else None)
    assert sm.min_clearance_m >= SAFETY_M - 0.5 * RES_M
    assert sm.min_clearance_m == pytest.approx(path_clearance_m(sm, grid), abs=1e-12)
    assert sm.waypoints.shape[0] > wp.shape[0]  # points were inserted
    # original waypoints kept, in order, and the path still ends at the goal
    for p in wp:
        assert np.min(np.hypot(*(sm.waypoints - p).T)) < 1e-12
    np.testing.assert_allclose(sm.position(sm.length), wp[-1], atol=1e-9)
    if use_cells:  # inserted points are cells of the A* path
        for q in sm.waypoints:
            assert np.min(np.hypot(*(cells - q).T)) < 1e-12


def test_already_safe_path_unchanged(corridor):
    grid, wp, cells = corridor
    sm = smooth_path(wp[:2], grid, SAFETY_M, cells_xy=cells)
    np.testing.assert_array_equal(sm.waypoints, wp[:2])
    assert sm.min_clearance_m == pytest.approx(HALF_WIDTH_M + 1, abs=0.01)


def test_impossible_safety_warns(corridor):
    grid, wp, cells = corridor
    with pytest.warns(UserWarning, match="below safety_m"):
        sm = smooth_path(wp, grid, 30.0, cells_xy=cells, max_iter=3)
    assert sm.min_clearance_m < 30.0


def test_clearance_sampling_and_validation(corridor):
    grid, wp, cells = corridor
    seg = SplinePath.from_waypoints([[20.5, 40.5], [100.5, 40.5]])
    assert path_clearance_m(seg, grid) == pytest.approx(14.0)
    assert path_clearance_m(seg, grid, ds_m=5.0) == pytest.approx(14.0)
    off_map = SplinePath.from_waypoints([[-10.0, 40.5], [100.5, 40.5]])
    assert path_clearance_m(off_map, grid) == 0.0
    with pytest.raises(PlanningError, match="safety_m"):
        smooth_path(wp, grid, -1.0)
    with pytest.raises(PlanningError, match="tol_m"):
        smooth_path(wp, grid, 10.0, tol_m=np.nan)
    with pytest.raises(PlanningError, match="cells_xy"):
        smooth_path(wp, grid, 10.0, cells_xy=np.zeros((3, 3)))
