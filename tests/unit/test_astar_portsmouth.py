"""Constrained A* on the built-in Portsmouth Harbour map with the paper's Table 1 endpoints."""

from __future__ import annotations

import math

import numpy as np
import pytest

coastline = pytest.importorskip("usvswarm.maps.coastline")

from usvswarm.planning.astar import plan_route  # noqa: E402
from usvswarm.planning.cost import traversable_mask  # noqa: E402
from usvswarm.planning.waypoints import prune_waypoints  # noqa: E402

# Singh et al. (2020) Table 1, image pixels (x = col, y = row): start, WP1-WP3, goal
TABLE1_PX = [(238, 212), (261, 251), (272, 271), (285, 284), (299, 312)]
SAFETY_M = 72.0  # 20 px at 3.6 m, Section 3


@pytest.fixture(scope="module")
def grid():
    return coastline.portsmouth()


def test_table1_route_respects_the_safety_distance(grid):
    start = grid.px_to_xy(*TABLE1_PX[0])
    goal = grid.px_to_xy(*TABLE1_PX[-1])
    res = plan_route(grid, start, goal, safety_m=SAFETY_M)
    assert res.cost_unit == "m"
    assert tuple(res.cells[0]) == (212, 238) and tuple(res.cells[-1]) == (312, 299)
    assert grid.clearance_m[res.cells[:, 0], res.cells[:, 1]].min() >= SAFETY_M
    # never shorter than the straight line, never longer than the octile distance would be
    # with a detour of one safety radius
    straight = math.hypot(299 - 238, 312 - 212) * grid.resolution_m
    assert straight <= res.cost <= straight * 1.1 + 2 * SAFETY_M
    # the paper's chosen waypoints lie within one safety radius of the planned cells
    cells = res.cells
    for col, row in TABLE1_PX:
        d_px = np.hypot(cells[:, 0] - row, cells[:, 1] - col).min()
        assert d_px * grid.resolution_m <= SAFETY_M
    wps = prune_waypoints(cells, traversable_mask(grid, SAFETY_M))
    assert tuple(wps[0]) == (212, 238) and tuple(wps[-1]) == (312, 299)


def test_table1_route_with_a_current_takes_time(grid):
    start = grid.px_to_xy(*TABLE1_PX[0])
    goal = grid.px_to_xy(*TABLE1_PX[-1])
    still = plan_route(grid, start, goal, SAFETY_M)
    ebb = plan_route(grid, start, goal, SAFETY_M, current_en=(0.0, 0.5), speed_mps=1.0)
    flood = plan_route(grid, start, goal, SAFETY_M, current_en=(0.0, -0.5), speed_mps=1.0)
    # the goal is south (larger row) of the start: a southward current helps
    assert ebb.cost_unit == flood.cost_unit == "s"
    assert flood.cost < still.cost / 1.0 < ebb.cost  # still water: metres at 1 m/s = seconds
