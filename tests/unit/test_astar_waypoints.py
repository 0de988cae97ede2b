"""Line-of-sight pruning of A* cell paths."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, box

from usvswarm.errors import PlanningError
from usvswarm.planning.astar import astar
from usvswarm.planning.waypoints import prune_waypoints, segment_visible, supercover_cells


@pytest.mark.parametrize("width", [1, 2, 5, 10])
def test_l_shaped_corridor_gives_three_waypoints(width):
    mask = np.zeros((40, 40), bool)
    mask[2 : 2 + width, 2:36] = True  # arm running east along the top
    mask[2:38, 36 - width : 36] = True  # arm running south along the right
    s, t = (2, 2), (37, 36 - width)
    res = astar(mask, s, t, 1.0)
    for cells, ends in ((res.cells, (s, t)), (res.cells[::-1], (t, s))):
        wps = prune_waypoints(cells, mask)
        assert len(wps) == 3
        assert tuple(wps[0]) == ends[0] and tuple(wps[-1]) == ends[1]
        assert mask[wps[:, 0], wps[:, 1]].all()
        for a, b in zip(wps[:-1], wps[1:]):
            assert segment_visible(mask, a, b)
    if width == 1:
        assert prune_waypoints(res.cells, mask).tolist() == [[2, 2], [2, 35], [37, 35]]


def test_u_turn_round_a_wall_tip():
    # the optimal path cuts the wall tip's corners twice; pruning goes round it on row 1
    mask = np.ones((12, 12), bool)
    mask[2:12, 5] = False
    res = astar(mask, (11, 0), (11, 11), 1.0)
    wps = prune_waypoints(res.cells, mask)
    assert wps.tolist() == [[11, 0], [1, 4], [1, 6], [11, 11]]


def test_squeeze_between_two_blocked_cells_is_kept_as_a_move():
    mask = np.array([[1, 1, 0], [1, 0, 1], [0, 1, 1]], bool)
    cells = np.array([[0, 0], [0, 1], [1, 2], [2, 2]])
    assert prune_waypoints(cells, mask).tolist() == [[0, 0], [0, 1], [1, 2], [2, 2]]


def test_straight_open_path_gives_two_waypoints():
    mask = np.ones((20, 50), bool)
    for s, t in [((3, 1), (3, 45)), ((0, 0), (19, 49)), ((19, 2), (0, 40))]:
        res = astar(mask, s, t, 1.0)
        assert len(res.cells) > 2
        assert prune_waypoints(res.cells, mask).tolist() == [list(s), list(t)]


def test_short_paths_and_bad_input():
    mask = np.ones((3, 3), bool)
    assert prune_waypoints(np.array([[1, 1]]), mask).tolist() == [[1, 1]]
    assert prune_waypoints(np.array([[0, 0], [1, 1]]), mask).tolist() == [[0, 0], [1, 1]]
    mask[0, 1] = False  # a single corner-cutting move goes round the blocked corner
    assert prune_waypoints(np.array([[0, 0], [1, 1]]), mask).tolist() == [[0, 0], [1, 0], [1, 1]]
    with pytest.raises(PlanningError, match="shape"):
        prune_waypoints(np.zeros((3, 3), int), mask)
    with pytest.raises(PlanningError, match=r"row 5, col 0"):
        prune_waypoints(np.array([[0, 0], [5, 0]]), mask)


def test_corner_touch_counts_as_blocked():
    # segment (0,0)->(2,2) passes exactly through the corners of (0,1)/(1,0) ... cells
    mask = np.ones((3, 3), bool)
    mask[0, 1] = False
    assert not segment_visible(mask, (0, 0), (2, 2))
    assert segment_visible(np.ones((3, 3), bool), (0, 0), (2, 2))


def _touched_by_shapely(r0, c0, r1, c1):
    seg = LineString([(c0 + 0.5, r0 + 0.5), (c1 + 0.5, r1 + 0.5)])
    lo_r, hi_r = sorted((r0, r1))
    lo_c, hi_c = sorted((c0, c1))
    out = set()
    for r in range(lo_r - 1, hi_r + 2):
        for c in range(lo_c - 1, hi_c + 2):
            cell = box(c, r, c + 1, r + 1)
            if seg.intersects(cell) and not seg.touches(cell):  # crosses the interior
                out.add((r, c))
            elif seg.intersects(cell):
                # touches the boundary only: corner point or along an edge
                inter = seg.intersection(cell)
                if inter.geom_type == "Point":
                    out.add((r, c))  # corner touch: conservatively included
    return out


@settings(max_examples=60, deadline=None)
@given(st.integers(-12, 12), st.integers(-12, 12))
def test_supercover_matches_exact_geometry(dr, dc):
    cells = supercover_cells(0, 0, dr, dc)
    got = {tuple(x) for x in cells.tolist()}
    assert len(got) == len(cells), "no duplicates"
    assert tuple(cells[0]) == (0, 0) and tuple(cells[-1]) == (dr, dc)
    assert got == _touched_by_shapely(0, 0, dr, dc)
