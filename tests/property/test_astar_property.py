"""Optimality of the constrained A* against scipy's Dijkstra on the same graph: every length
search (jump points, bucket A*, bucket A* handing over), the selection rule, the currents."""

from __future__ import annotations

import math
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from usvswarm.errors import NoPathError, PlanningError
from usvswarm.planning.astar import _astar, astar
from usvswarm.planning.search_choice import LengthSearch, mask_stats
from usvswarm.planning.waypoints import prune_waypoints, segment_visible

# (d_row, d_col): written out independently of the package
MOVES = [(0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1)]
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def move_weight(dr, dc, res, c_en=None, speed=None):
    """Cost of one move (array-friendly in c_en (..., 2)); nan if impossible."""
    length = res * math.hypot(dr, dc)
    if c_en is None:
        return np.float64(length)
    d = np.array([dc, -dr], float) / math.hypot(dr, dc)
    cd = c_en[..., 0] * d[0] + c_en[..., 1] * d[1]
    disc = speed**2 - (c_en[..., 0] ** 2 + c_en[..., 1] ** 2) + cd**2
    with np.errstate(invalid="ignore"):
        vg = cd + np.sqrt(disc)
    vg = np.where((disc >= 0) & (vg > 0), vg, np.nan)
    return length / vg


def reference_cost(trav, s, t, res, current_en=None, speed=None, field=None):
    """Dijkstra cost on the 8-connected graph, built with numpy (no Python loop over cells)."""
    h, w = trav.shape
    idx = np.arange(h * w).reshape(h, w)
    src, dst, wts = [], [], []
    for dr, dc in MOVES:
        r0, r1 = max(0, -dr), h - max(0, dr)
        c0, c1 = max(0, -dc), w - max(0, dc)
        if r1 <= r0 or c1 <= c0:
            continue
        a = (slice(r0, r1), slice(c0, c1))
        b = (slice(r0 + dr, r1 + dr), slice(c0 + dc, c1 + dc))
        ok = trav[a] & trav[b]
        if field is not None:
            cm = 0.5 * (
                np.stack([field[0][a], field[1][a]], -1) + np.stack([field[0][b], field[1][b]], -1)
            )
            wt = move_weight(dr, dc, res, cm, speed)
        elif current_en is not None:
            wt = np.full(ok.shape, move_weight(dr, dc, res, np.asarray(current_en, float), speed))
        else:
            wt = np.full(ok.shape, move_weight(dr, dc, res))
        ok &= np.isfinite(wt)
        src.append(idx[a][ok])
        dst.append(idx[b][ok])
        wts.append(wt[ok])
    g = csr_matrix(
        (np.concatenate(wts), (np.concatenate(src), np.concatenate(dst))), shape=(h * w, h * w)
    )
    d = dijkstra(g, directed=True, indices=s[0] * w + s[1])
    return d[t[0] * w + t[1]]


def check_path(res_obj, trav, s, t, res, current_en=None, speed=None, field=None):
    cells = res_obj.cells
    assert cells.dtype == np.int64 and cells.ndim == 2 and cells.shape[1] == 2
    assert tuple(cells[0]) == tuple(s) and tuple(cells[-1]) == tuple(t)
    assert trav[cells[:, 0], cells[:, 1]].all()
    steps = np.diff(cells, axis=0)
    assert (np.abs(steps).max(axis=1) == 1).all(), "consecutive cells must be 8-neighbours"
    total = 0.0
    for (r, c), (dr, dc) in zip(cells[:-1], steps):
        if field is not None:
            cm = 0.5 * np.array(
                [
                    field[0][r, c] + field[0][r + dr, c + dc],
                    field[1][r, c] + field[1][r + dr, c + dc],
                ]
            )
            total += float(move_weight(dr, dc, res, cm, speed))
        else:
            total += float(
                move_weight(
                    dr,
                    dc,
                    res,
                    None if current_en is None else np.asarray(current_en, float),
                    speed,
                )
            )
    assert total == pytest.approx(res_obj.cost, rel=1e-9)


@st.composite
def maps(draw, min_size=3, max_size=40):
    h = draw(st.integers(min_size, max_size))
    w = draw(st.integers(min_size, max_size))
    density = draw(st.sampled_from([0.0, 0.1, 0.25, 0.4, 0.55]))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    if draw(st.booleans()):
        trav = rng.random((h, w)) >= density
    else:  # blobs: disks of blocked cells
        trav = np.ones((h, w), bool)
        rr, cc = np.mgrid[:h, :w]
        for _ in range(int(density * 12)):
            r0, c0, rad = rng.uniform(0, h), rng.uniform(0, w), rng.uniform(0.5, max(h, w) / 5)
            trav &= (rr - r0) ** 2 + (cc - c0) ** 2 > rad**2
    free = np.argwhere(trav)
    if len(free) < 2:
        trav[0, 0] = trav[-1, -1] = True
        free = np.argwhere(trav)
    i, j = rng.choice(len(free), 2, replace=len(free) < 2)
    return trav, tuple(free[i]), tuple(free[j])


def _run(trav, s, t, res, **kw):
    ref = reference_cost(
        trav, s, t, res, kw.get("current_en"), kw.get("speed_mps"), kw.get("current_field")
    )
    if not np.isfinite(ref):
        with pytest.raises(NoPathError):
            astar(trav, s, t, res, **kw)
        return None
    out = astar(trav, s, t, res, **kw)
    assert out.cost == pytest.approx(ref, rel=1e-9, abs=1e-12)
    check_path(
        out, trav, s, t, res, kw.get("current_en"), kw.get("speed_mps"), kw.get("current_field")
    )
    return out


@SETTINGS
@given(maps(), st.sampled_from([1.0, 3.6]))
def test_length_cost_equals_dijkstra(case, res):
    trav, s, t = case
    out = _run(trav, s, t, res)
    if out is not None:
        assert out.cost_unit == "m"


@SETTINGS
@given(maps(), st.floats(0.0, 0.95), st.floats(-math.pi, math.pi), st.sampled_from([0.5, 1.0, 2.0]))
def test_uniform_current_time_equals_dijkstra(case, frac, angle, speed):
    trav, s, t = case
    c = (frac * speed * math.cos(angle), frac * speed * math.sin(angle))
    out = _run(trav, s, t, 3.6, current_en=c, speed_mps=speed)
    if out is not None:
        assert out.cost_unit == "s"


@SETTINGS
@given(maps(max_size=30), st.integers(0, 2**32 - 1), st.floats(0.2, 1.6))
def test_gridded_current_time_equals_dijkstra(case, seed, cmax):
    trav, s, t = case
    rng = np.random.default_rng(seed)
    # some cells have |c| > V: only downstream moves are possible there
    field = rng.uniform(-cmax, cmax, size=(2,) + trav.shape) / math.sqrt(2)
    if np.all(np.hypot(field[0], field[1])[trav] >= 1.0):
        # no cell where a course can be held: the planner says so (a tiny map drew it)
        with pytest.raises(PlanningError, match="no course can be held"):
            _run(trav, s, t, 2.0, current_field=field, speed_mps=1.0)
        return
    _run(trav, s, t, 2.0, current_field=field, speed_mps=1.0)


@SETTINGS
@given(maps())
def test_forward_equals_reverse(case):
    trav, s, t = case
    try:
        fwd = astar(trav, s, t, 1.0)
    except NoPathError:
        with pytest.raises(NoPathError):
            astar(trav, t, s, 1.0)
        return
    rev = astar(trav, t, s, 1.0)
    assert fwd.cost == pytest.approx(rev.cost, rel=1e-12)
    check_path(rev, trav, t, s, 1.0)


@SETTINGS
@given(maps(max_size=30))
def test_pruned_waypoints_are_visible(case):
    trav, s, t = case
    try:
        out = astar(trav, s, t, 1.0)
    except NoPathError:
        return
    wps = prune_waypoints(out.cells, trav)
    assert tuple(wps[0]) == tuple(s) and tuple(wps[-1]) == tuple(t)
    assert trav[wps[:, 0], wps[:, 1]].all()
    # every waypoint is on the path or 4-adjacent to a path cell (an inserted corner cell)
    d = np.abs(wps[:, None, :] - out.cells[None, :, :]).sum(axis=2)
    assert (d.min(axis=1) <= 1).all()
    for a, b in zip(wps[:-1], wps[1:]):
        # collision-free, except a diagonal squeeze between two blocked cells (one A* move)
        squeeze = (np.abs(a - b) == 1).all() and not trav[a[0], b[1]] and not trav[b[0], a[1]]
        assert segment_visible(trav, a, b) or squeeze


# ---------------------------------------------------------------------------------------
# every length search, the budget hand-over and the selection rule
# ---------------------------------------------------------------------------------------
@st.composite
def wall_maps(draw, max_size=48):
    """Long straight walls with gaps (coast- and maze-like: long blocked runs) plus noise."""
    h = draw(st.integers(16, max_size))
    w = draw(st.integers(16, max_size))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    trav = rng.random((h, w)) >= draw(st.sampled_from([0.0, 0.02, 0.1]))
    for _ in range(draw(st.integers(1, 6))):
        if rng.random() < 0.5:
            r = rng.integers(0, h)
            trav[r, :] = False
            g = rng.integers(0, w - 2)
            trav[r, g : g + rng.integers(1, 4)] = True
        else:
            c = rng.integers(0, w)
            trav[:, c] = False
            g = rng.integers(0, h - 2)
            trav[g : g + rng.integers(1, 4), c] = True
    free = np.argwhere(trav)
    if len(free) < 2:
        trav[0, 0] = trav[-1, -1] = True
        free = np.argwhere(trav)
    i, j = rng.choice(len(free), 2, replace=False)
    return trav, tuple(free[i]), tuple(free[j])


def _run_search(trav, s, t, search):
    ref = reference_cost(trav, s, t, 1.0)
    if not np.isfinite(ref):
        with pytest.raises(NoPathError):
            _astar(trav, s, t, 1.0, search=search)
        return None
    out = _astar(trav, s, t, 1.0, search=search)
    assert out.cost == pytest.approx(ref, rel=1e-9, abs=1e-12)
    check_path(out, trav, s, t, 1.0)
    return out


@SETTINGS
@given(st.one_of(maps(), wall_maps()), st.sampled_from(list(LengthSearch)))
def test_every_length_search_equals_dijkstra(case, search):
    trav, s, t = case
    _run_search(trav, s, t, search)


@SETTINGS
@given(st.one_of(maps(), wall_maps()), st.integers(0, 5), st.sampled_from([0, 1, 3, 10**9]))
def test_budget_handovers_equal_dijkstra(case, budget, budget_jps):
    """The bucket A* out of budget after 0-5 expansions hands over to jump-point search,
    which hands back to the bucket A* after 0-3 jump points (or finishes)."""
    trav, s, t = case
    with mock.patch("usvswarm.planning.astar.bucket_budget", lambda _: budget), \
            mock.patch("usvswarm.planning.astar.jps_budget", lambda _: budget_jps):
        _run_search(trav, s, t, LengthSearch.OCTILE_THEN_JPS)


@SETTINGS
@given(st.one_of(maps(), wall_maps()))
def test_selected_search_equals_dijkstra_and_matches_the_rule(case):
    trav, s, t = case
    stats = mask_stats(trav)
    long_share = stats.long_run_share
    assert 0.0 <= long_share <= 1.0 and 0.0 <= stats.blocked_fraction <= 1.0
    expect = (LengthSearch.OCTILE_THEN_JPS if stats.blocked_fraction > 0 and long_share >= 0.25
              else LengthSearch.OCTILE_ASTAR)
    assert stats.search == expect
    _run(trav, s, t, 1.0)
