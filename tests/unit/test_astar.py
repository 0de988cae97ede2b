"""Constrained A*: analytic cases, endpoint diagnostics, currents, workspace reuse."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from usvswarm.errors import BlockedEndpointError, NoPathError, PlanningError
from usvswarm.maps.grid import GridMap
from usvswarm.planning.astar import AStarResult, astar, nearest_admissible_xy, plan_route
from usvswarm.planning.cost import traversable_mask

SQ2 = math.sqrt(2.0)


def octile(dr, dc):
    a, b = sorted((abs(dr), abs(dc)))
    return (b - a) + SQ2 * a


def assert_valid(res, mask, s, t):
    c = res.cells
    assert tuple(c[0]) == tuple(s) and tuple(c[-1]) == tuple(t)
    assert mask[c[:, 0], c[:, 1]].all()
    assert (np.abs(np.diff(c, axis=0)).max(axis=1) == 1).all()


# --- length cost (jump-point search) ----------------------------------------------------
@pytest.mark.parametrize(
    "s, t",
    [((0, 0), (0, 9)), ((0, 0), (9, 9)), ((9, 0), (0, 9)), ((2, 1), (7, 9)), ((5, 5), (5, 4))],
)
def test_open_grid_cost_is_octile_distance(s, t):
    mask = np.ones((10, 10), bool)
    res = astar(mask, s, t, resolution_m=3.6)
    assert isinstance(res, AStarResult)
    assert res.cost_unit == "m"
    assert res.cost == pytest.approx(3.6 * octile(t[0] - s[0], t[1] - s[1]), rel=1e-12)
    assert len(res.cells) == max(abs(t[0] - s[0]), abs(t[1] - s[1])) + 1
    assert res.cells.dtype == np.int64
    assert_valid(res, mask, s, t)


def test_wall_with_gap_goes_through_gap():
    mask = np.ones((11, 11), bool)
    mask[:, 5] = False
    mask[9, 5] = True  # the gap
    res = astar(mask, (1, 0), (1, 10), 1.0)
    assert [9, 5] in res.cells.tolist()
    # (1,0) -> (9,5): 8 rows, 5 cols; (9,5) -> (1,10): 8 rows, 5 cols
    assert res.cost == pytest.approx(2 * octile(8, 5), rel=1e-12)
    assert_valid(res, mask, (1, 0), (1, 10))


def test_diagonal_squeeze_between_blocked_corners_is_allowed():
    # a diagonal move needs only its two end cells traversable
    mask = np.array([[1, 0], [0, 1]], bool)
    res = astar(mask, (0, 0), (1, 1), 2.0)
    assert res.cost == pytest.approx(2.0 * SQ2)
    assert res.cells.tolist() == [[0, 0], [1, 1]]


def test_start_equals_goal():
    res = astar(np.ones((3, 3), bool), (1, 1), (1, 1), 1.0)
    assert res.cells.tolist() == [[1, 1]] and res.cost == 0.0


def test_forward_equals_reverse_on_maze():
    rng = np.random.default_rng(3)
    mask = rng.random((60, 70)) > 0.3
    mask[0, 0] = mask[-1, -1] = True
    fwd = astar(mask, (0, 0), (59, 69), 1.0)
    rev = astar(mask, (59, 69), (0, 0), 1.0)
    assert fwd.cost == pytest.approx(rev.cost, rel=1e-12)
    assert fwd.expanded > 0


def test_no_path_raises():
    mask = np.ones((5, 5), bool)
    mask[:, 2] = False
    with pytest.raises(NoPathError, match=r"row 0, col 0.*row 4, col 4"):
        astar(mask, (0, 0), (4, 4), 1.0)


def test_blocked_or_off_map_cells_raise():
    mask = np.ones((5, 5), bool)
    mask[2, 2] = False
    with pytest.raises(
        BlockedEndpointError, match=r"goal cell \(row 2, col 2\) is not traversable"
    ):
        astar(mask, (0, 0), (2, 2), 1.0)
    with pytest.raises(BlockedEndpointError, match=r"start cell \(row -1, col 0\) is off the map"):
        astar(mask, (-1, 0), (4, 4), 1.0)
    with pytest.raises(PlanningError, match=r"start must be a \(row, col\) pair of integers"):
        astar(mask, (0.5, 0), (4, 4), 1.0)
    with pytest.raises(PlanningError, match="resolution"):
        astar(mask, (0, 0), (4, 4), 0.0)
    with pytest.raises(PlanningError, match="2-D"):
        astar(np.ones(5, bool), (0, 0), (4, 4), 1.0)


def test_workspace_reuse_gives_independent_queries():
    # same shape, different masks: buffers are shared between queries, results must not leak
    rng = np.random.default_rng(11)
    mask_a = np.ones((40, 40), bool)
    mask_b = rng.random((40, 40)) > 0.35
    mask_b[0, 0] = mask_b[39, 39] = True
    first = astar(mask_a, (0, 0), (39, 39), 1.0).cost
    for _ in range(3):
        try:
            astar(mask_b, (0, 0), (39, 39), 1.0)
        except NoPathError:
            pass
        assert astar(mask_a, (0, 0), (39, 39), 1.0).cost == first == pytest.approx(39 * SQ2)


# --- travel time with a current ---------------------------------------------------------
def test_still_water_time_is_length_over_speed():
    mask = np.ones((8, 8), bool)
    res = astar(mask, (0, 0), (7, 5), 2.0, current_en=(0.0, 0.0), speed_mps=0.5)
    assert res.cost_unit == "s"
    assert res.cost == pytest.approx(2.0 * octile(7, 5) / 0.5)


def test_following_and_opposing_current_on_a_straight_channel():
    mask = np.zeros((3, 12), bool)
    mask[1, :] = True  # a one-cell channel running east
    east = astar(mask, (1, 0), (1, 11), 3.0, current_en=(0.5, 0.0), speed_mps=1.0)
    west = astar(mask, (1, 11), (1, 0), 3.0, current_en=(0.5, 0.0), speed_mps=1.0)
    assert east.cost == pytest.approx(33.0 / 1.5)
    assert west.cost == pytest.approx(33.0 / 0.5)
    cross = astar(mask, (1, 0), (1, 11), 3.0, current_en=(0.0, 0.6), speed_mps=1.0)
    assert cross.cost == pytest.approx(33.0 / 0.8)  # sqrt(1 - 0.36)


def test_gridded_current_changes_the_route():
    # two routes between the ends of row 0: the direct one against a 0.9 m/s head current,
    # a 2x longer detour via row 10 with a 0.9 m/s following current
    mask = np.zeros((11, 21), bool)
    mask[0, :] = mask[10, :] = mask[:, 0] = mask[:, 20] = True
    u = np.zeros(mask.shape)
    u[0, 1:20] = -0.9
    u[10, 1:20] = 0.9
    field = np.stack([u, np.zeros_like(u)])
    short = astar(mask, (0, 0), (0, 20), 1.0)
    fast = astar(mask, (0, 0), (0, 20), 1.0, current_field=field, speed_mps=1.0)
    assert short.cost == pytest.approx(20.0) and (short.cells[:, 0] == 0).all()
    assert (fast.cells[:, 0] == 10).any()
    # 9 + 9 moves down/up col 0/20 at 1 m/s, a diagonal into and out of row 10 at the mean
    # current 0.45 m/s east (c.d = 0.45 / sqrt 2), 18 moves along row 10 at 1.9 m/s
    cd = 0.45 / SQ2
    vg_diag = cd + math.sqrt(1.0 - 0.45**2 + cd**2)
    assert fast.cost == pytest.approx(18 + 2 * SQ2 / vg_diag + 18 / 1.9, rel=1e-12)


def test_constant_field_equals_uniform_current():
    rng = np.random.default_rng(5)
    mask = rng.random((30, 30)) > 0.25
    mask[0, 0] = mask[29, 29] = True
    c = (0.3, -0.45)
    field = np.stack([np.full(mask.shape, c[0]), np.full(mask.shape, c[1])])
    try:
        uni = astar(mask, (0, 0), (29, 29), 2.0, current_en=c, speed_mps=1.0)
    except NoPathError:
        pytest.skip("seeded map disconnected")
    fld = astar(mask, (0, 0), (29, 29), 2.0, current_field=field, speed_mps=1.0)
    assert fld.cost == pytest.approx(uni.cost, rel=1e-12)


def test_field_object_with_u_v_attributes():
    class Field:
        u = np.full((4, 4), 0.2)
        v = np.zeros((4, 4))

    res = astar(np.ones((4, 4), bool), (0, 0), (0, 3), 1.0, current_field=Field(), speed_mps=1.0)
    assert res.cost == pytest.approx(3.0 / 1.2)


def test_current_errors_name_the_values():
    mask = np.ones((4, 4), bool)
    with pytest.raises(PlanningError, match=r"current speed 1\.25 m/s .*>= USV speed 1 m/s"):
        astar(mask, (0, 0), (3, 3), 1.0, current_en=(0.75, 1.0), speed_mps=1.0)
    with pytest.raises(PlanningError, match="speed_mps=None"):
        astar(mask, (0, 0), (3, 3), 1.0, current_en=(0.1, 0.0))
    with pytest.raises(PlanningError, match=r"> 0 and <= 100 m/s, got -1"):
        astar(mask, (0, 0), (3, 3), 1.0, current_en=(0.1, 0.0), speed_mps=-1)
    with pytest.raises(PlanningError, match="finite"):
        astar(mask, (0, 0), (3, 3), 1.0, current_en=(np.nan, 0.0), speed_mps=1.0)
    with pytest.raises(PlanningError, match="not both"):
        astar(
            mask,
            (0, 0),
            (3, 3),
            1.0,
            current_en=(0, 0),
            current_field=np.zeros((2, 4, 4)),
            speed_mps=1,
        )
    with pytest.raises(PlanningError, match=r"shape \(4, 4\)"):
        astar(mask, (0, 0), (3, 3), 1.0, current_field=np.zeros((2, 3, 3)), speed_mps=1)
    with pytest.raises(PlanningError, match="every traversable cell"):
        astar(mask, (0, 0), (3, 3), 1.0, current_field=np.full((2, 4, 4), 2.0), speed_mps=1)


def test_field_with_locally_too_strong_current_only_allows_downstream():
    # a channel whose middle cell current (2 m/s east) exceeds the USV speed: east is
    # possible (drifted), west is not
    mask = np.zeros((3, 5), bool)
    mask[1, :] = True
    u = np.zeros((3, 5))
    u[1, 2] = 3.0
    field = np.stack([u, np.zeros_like(u)])
    east = astar(mask, (1, 0), (1, 4), 1.0, current_field=field, speed_mps=1.0)
    # moves: 0->1 (c 0), 1->2 (1.5), 2->3 (1.5), 3->4 (0)
    assert east.cost == pytest.approx(1 + 1 / 2.5 + 1 / 2.5 + 1)
    with pytest.raises(NoPathError):
        astar(mask, (1, 4), (1, 0), 1.0, current_field=field, speed_mps=1.0)


# --- plan_route on a GridMap: endpoint diagnostics --------------------------------------
@pytest.fixture
def island_map():
    land = np.zeros((60, 60), bool)
    land[25:35, 25:35] = True
    return GridMap(land, resolution_m=3.6, name="island")


def test_plan_route_basic(island_map):
    g = island_map
    res = plan_route(g, (5.0, 5.0), (210.0, 210.0), safety_m=18.0)
    mask = traversable_mask(g, 18.0)
    assert_valid(res, mask, g.xy_to_cell(5.0, 5.0), g.xy_to_cell(210.0, 210.0))
    assert res.cost_unit == "m"
    assert g.clearance_m[res.cells[:, 0], res.cells[:, 1]].min() >= 18.0


def test_plan_route_endpoint_inside_safety_zone_message(island_map):
    g = island_map
    x, y = g.cell_center(24, 30)  # one cell north of the island: 3.6 m from land
    with pytest.raises(BlockedEndpointError) as ei:
        plan_route(g, (x, y), (5.0, 5.0), safety_m=18.0)
    msg = str(ei.value)
    assert "\n" not in msg
    assert msg.startswith("start (x 109.8 m, y 127.8 m; cell row 24, col 30)")
    assert "is 3.6 m from land, safety 18.0 m" in msg
    nx, ny = map(
        float, re.search(r"nearest admissible point \(x ([\d.]+) m, y ([\d.]+) m\)", msg).groups()
    )
    r, c = g.xy_to_cell(nx, ny)
    mask = traversable_mask(g, 18.0)
    assert mask[r, c]
    # nearest: no traversable cell closer to (24, 30) than the suggested one
    rr, cc = np.nonzero(mask)
    assert math.hypot(r - 24, c - 30) == pytest.approx(np.hypot(rr - 24, cc - 30).min())


def test_plan_route_endpoint_on_land_and_off_map(island_map):
    g = island_map
    land_xy = g.cell_center(30, 30)
    with pytest.raises(
        BlockedEndpointError, match=r"^goal .* is on land; nearest admissible point"
    ):
        plan_route(g, (5.0, 5.0), land_xy, safety_m=18.0)
    with pytest.raises(
        BlockedEndpointError, match=r"^start \(x -10\.0 m, y 5\.0 m; .*is off the map"
    ):
        plan_route(g, (-10.0, 5.0), (5.0, 5.0), safety_m=18.0)
    with pytest.raises(PlanningError, match="finite"):
        plan_route(g, (np.nan, 5.0), (5.0, 5.0))


def test_endpoint_messages_of_absurd_numbers_stay_short(island_map, recwarn):
    """Found by fuzzing `usvswarm plan`: a start at 1e300 m printed 300 digits and numpy's
    cast warning, and suggested the wrong corner; a safety of 1e300 m printed 300 digits."""
    g = island_map
    with pytest.raises(BlockedEndpointError) as ei:
        plan_route(g, (1e300, 5.0), (5.0, 5.0), safety_m=18.0)
    msg = str(ei.value)
    assert msg.startswith("start (x 1e+300 m, y 5.0 m) is off the map") and len(msg) < 200
    nx, _ = map(float, re.search(r"point \(x ([\d.]+) m, y ([\d.]+) m\)", msg).groups())
    assert nx > 0.5 * g.width * g.resolution_m  # on the east side, where the point is
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]
    with pytest.raises(BlockedEndpointError, match=r"safety 1e\+300 m; no admissible cell"):
        plan_route(g, (5.0, 5.0), (210.0, 210.0), safety_m=1e300)


@pytest.mark.parametrize("speed", [1e300, 100.5])
def test_usv_speed_past_any_craft_is_refused(island_map, speed):
    with pytest.raises(PlanningError, match="must be > 0 and <= 100 m/s"):
        plan_route(island_map, (5.0, 5.0), (210.0, 210.0), current_en=(0.1, 0.0),
                   speed_mps=speed)


def test_plan_route_no_admissible_cell_at_all():
    g = GridMap(np.pad(np.zeros((5, 5), bool), 1, constant_values=True), 1.0)
    with pytest.raises(
        BlockedEndpointError, match="no admissible cell on the map with safety 72.0 m"
    ):
        plan_route(g, (3.0, 3.0), (4.0, 4.0))


def test_plan_route_with_current_and_caching(island_map):
    g = island_map
    a = plan_route(
        g, (5.0, 5.0), (210.0, 210.0), safety_m=18.0, current_en=(0.2, 0.1), speed_mps=1.0
    )
    b = plan_route(
        g, (5.0, 5.0), (210.0, 210.0), safety_m=18.0, current_en=(0.2, 0.1), speed_mps=1.0
    )
    assert a.cost_unit == "s" and a.cost == b.cost
    assert np.array_equal(a.cells, b.cells)


def test_nearest_admissible_xy_on_admissible_point_is_its_cell_centre(island_map):
    mask = traversable_mask(island_map, 18.0)
    assert nearest_admissible_xy(island_map, mask, 5.0, 5.0) == island_map.cell_center(58, 1)


# --- heuristic of the current-aware search ----------------------------------------------
@pytest.mark.parametrize("c_en", [(0.0, 0.0), (0.3, -0.2), (-0.7, 0.5), (0.0, 0.95)])
def test_free_space_heuristic_is_exact_and_consistent(c_en):
    from usvswarm.planning.astar import _free_space_vertices
    from usvswarm.planning.cost import MOVES_RC, move_costs

    cost8 = move_costs(2.0, c_en, 1.0) if any(c_en) else move_costs(2.0)
    verts = _free_space_vertices(cost8)

    def h(de, dn):
        return max(0.0, float((verts @ np.array([de, dn], float)).max()))

    if not any(c_en):
        assert h(5, 2) == pytest.approx(2.0 * octile(5, 2))
    rng = np.random.default_rng(0)
    for de, dn in rng.integers(-15, 16, size=(40, 2)):
        # consistency: h(n) <= c(n, m) + h(m) for each of the 8 moves
        for k, (dr, dc) in enumerate(MOVES_RC):
            assert h(de, dn) <= cost8[k] + h(de - dc, dn + dr) + 1e-9
    # exact on an open grid: A* cost equals h(start)
    mask = np.ones((16, 16), bool)
    kw = {"current_en": c_en, "speed_mps": 1.0}
    res = astar(mask, (15, 0), (3, 12), 2.0, **kw)
    assert res.cost == pytest.approx(h(12, 12), rel=1e-9)


def test_mask_stats_analytic_cases():
    from usvswarm.planning.search_choice import LengthSearch, mask_stats, sampled_columns

    open_water = np.ones((100, 120), bool)
    st = mask_stats(open_water)
    assert st.blocked_fraction == 0.0 and st.long_run_share == 0.0
    assert st.search == LengthSearch.OCTILE_ASTAR
    rocks = np.ones((100, 120), bool)
    rocks[::10, ::10] = False  # single-cell rocks: short runs only
    st = mask_stats(rocks)
    assert st.long_run_share == 0.0 and st.search == LengthSearch.OCTILE_ASTAR
    wall = np.ones((100, 120), bool)
    wall[:, 50:60] = False  # a wall 10 wide across the map: every row run is 10 < 16 cells,
    st = mask_stats(wall)  # every column run is 100 cells
    rows = np.unique(np.linspace(0, 99, 64).astype(int))
    cols = sampled_columns(120)
    n_long = 100 * np.count_nonzero((cols >= 50) & (cols < 60))
    n_short = 10 * rows.size
    assert st.blocked_fraction == pytest.approx((n_long + n_short) / (rows.size * 120 + cols.size * 100))
    assert st.long_run_share == pytest.approx(n_long / (n_long + n_short))
    assert st.search == LengthSearch.OCTILE_THEN_JPS


def test_gridded_lower_costs_bound_every_move():
    """The per-direction lower bounds of the gridded heuristic are below every move's cost."""
    from usvswarm.planning.cost import MOVES_RC, move_directions_en, move_lengths_m
    from usvswarm.planning.time_cost import gridded_lower_costs

    rng = np.random.default_rng(3)
    u, v = rng.uniform(-0.8, 0.8, (2, 30, 30))
    lower = gridded_lower_costs(u, v, 1.0, 3.6)
    d8, l8 = move_directions_en(), move_lengths_m(3.6)
    for k, (dr, dc) in enumerate(MOVES_RC):
        a = (slice(max(0, -dr), 30 - max(0, dr)), slice(max(0, -dc), 30 - max(0, dc)))
        b = (slice(max(0, dr), 30 + min(0, dr)), slice(max(0, dc), 30 + min(0, dc)))
        cx, cy = 0.5 * (u[a] + u[b]), 0.5 * (v[a] + v[b])
        cd = cx * d8[k, 0] + cy * d8[k, 1]
        disc = 1.0 - (cx**2 + cy**2) + cd**2
        ok = disc >= 0
        vg = cd[ok] + np.sqrt(disc[ok])
        cost = l8[k] / vg[vg > 0]
        assert cost.min() >= lower[k] * (1 - 1e-12)


def test_cost_unit_is_one_enum_with_the_file_strings():
    import json

    from usvswarm.errors import PlanningError
    from usvswarm.planning.astar import CostUnit

    r = astar(np.ones((3, 3), bool), (0, 0), (2, 2), 1.0)
    assert r.cost_unit is CostUnit.METRES and r.cost_unit == "m"
    assert json.dumps({"cost_unit": r.cost_unit}) == '{"cost_unit": "m"}'
    assert f"{r.cost_unit}" == "m"
    c = astar(np.ones((3, 3), bool), (0, 0), (2, 2), 1.0, current_en=(0.0, 0.0), speed_mps=2.0)
    assert c.cost_unit is CostUnit.SECONDS and c.cost == pytest.approx(r.cost / 2.0)
    assert AStarResult(r.cells, 1.0, "s", 0).cost_unit is CostUnit.SECONDS
    with pytest.raises(PlanningError, match="cost_unit must be one of"):
        AStarResult(r.cells, 1.0, "km", 0)
