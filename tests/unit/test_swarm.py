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


# -- one enum for the neighbour search; the old use_cell_list key -----------------------------
def test_neighbours_enum_toml_strings_and_legacy_key():
    from usvswarm.config import from_dict, to_dict
    from usvswarm.errors import ScenarioError
    from usvswarm.params.guidance import SW_METHOD

    assert [m.value for m in NeighbourMethod] == ["auto", "all-pairs", "cell-list", "verlet"]
    assert SwarmParams().neighbours is NeighbourMethod.AUTO
    assert SwarmParams(neighbours="cell_list").neighbours is NeighbourMethod.CELL_LIST
    assert NeighbourMethod(2) is NeighbourMethod.VERLET  # kernel code
    assert SwarmParams(neighbours="verlet").as_array()[SW_METHOD] == 2.0
    # the deprecated key is folded into neighbours and never written back
    assert SwarmParams(use_cell_list=True) == SwarmParams(neighbours="cell-list")
    assert SwarmParams(use_cell_list=False).neighbours is NeighbourMethod.ALL_PAIRS
    assert SwarmParams(use_cell_list=True).use_cell_list is None
    with pytest.raises(GuidanceError, match="contradicts"):
        SwarmParams(use_cell_list=True, neighbours="verlet")
    with pytest.raises(GuidanceError, match="neighbours must be one of"):
        SwarmParams(neighbours="kd-tree")
    old = from_dict(SwarmParams, {"use_cell_list": True, "alpha": 0.3})
    assert old.neighbours is NeighbourMethod.CELL_LIST
    dumped = to_dict(old)
    assert dumped["neighbours"] == "cell-list" and "use_cell_list" not in dumped
    assert from_dict(SwarmParams, dumped) == old  # round trip
    assert to_dict(SwarmParams(neighbours="verlet"))["neighbours"] == "verlet"
    with pytest.raises(ScenarioError, match="verlet"):  # the error names the allowed values
        from_dict(SwarmParams, {"neighbours": "fast"}, where="s.toml: ", prefix="swarm.")
    assert SwarmParams().to_dict()["neighbours"] == "auto"


def test_params_are_numba_free_and_old_paths_work():
    import subprocess
    import sys

    code = ("import sys; import usvswarm.params.guidance as p; "
            "assert 'numba' not in sys.modules, 'numba imported'; "
            "assert p.SwarmParams().as_array().shape == (p.SW_NPARAMS,)")
    subprocess.run([sys.executable, "-c", code], check=True)
    import importlib

    import usvswarm.guidance.swarm as old
    from usvswarm.errors import GuidanceError as E

    vt = importlib.import_module("usvswarm.guidance.virtual_target")  # the attribute is the function

    assert old.SwarmParams is SwarmParams and old.NeighbourMethod is NeighbourMethod
    assert vt.VirtualTargetParams().as_array()[vt.VT_SPEED] == 1.0
    assert GuidanceError is E and old.GuidanceError is E


# -- Verlet list -------------------------------------------------------------------------------
def test_verlet_rebuilds_only_beyond_half_the_skin():
    from usvswarm.guidance import VerletList

    rng = np.random.default_rng(11)
    p = SwarmParams(visibility_m=20.0, verlet_skin_m=2.0)
    pos = rng.uniform(0, 150, (120, 2))
    v = VerletList(120, p)
    v.interaction_sum(pos)
    assert v.stats["builds"] == 1
    moved = pos.copy()
    moved[7] += [0.99, 0.0]  # < skin/2: the list still holds every neighbour
    s = v.interaction_sum(moved)
    assert v.stats["builds"] == 1
    np.testing.assert_allclose(s, interaction_sum(moved, p, method=NeighbourMethod.CELL_LIST), atol=1e-12)
    moved[7] += [0.02, 0.0]  # now 1.01 m > skin/2: rebuilt
    v.interaction_sum(moved)
    assert v.stats["builds"] == 2
    act = np.ones(120, bool)
    act[3] = False  # a loss rebuilds too (inactive neighbours are listed apart)
    s = v.interaction_sum(moved, act)
    assert v.stats["builds"] == 3
    np.testing.assert_allclose(s, interaction_sum(moved, p, act, NeighbourMethod.CELL_LIST), atol=1e-12)


def test_verlet_falls_back_to_the_cell_list_under_white_noise():
    """White position noise beyond the skin forces a rebuild every step: after one window the
    cell list takes over for COOL_STEPS steps, with the same numbers."""
    from usvswarm.guidance import VerletList
    from usvswarm.guidance.verlet import COOL_STEPS, WINDOW

    rng = np.random.default_rng(12)
    p = SwarmParams(visibility_m=20.0, verlet_skin_m=1.0)
    base = rng.uniform(0, 200, (150, 2))
    v = VerletList(150, p)
    for _ in range(WINDOW + 10):
        pos = base + rng.normal(0.0, 1.0, base.shape)
        s = v.interaction_sum(pos)
        np.testing.assert_allclose(s, interaction_sum(pos, p, method=NeighbourMethod.CELL_LIST), atol=1e-12)
    st = v.stats
    assert st["fallbacks"] == 1 and st["builds"] == WINDOW and st["cell_list_steps"] == 10
    # slow motion: the list is reused (one build per many steps) once the fall-back is over
    quiet = VerletList(150, p)
    for k in range(3 * WINDOW):
        quiet.interaction_sum(base + 0.01 * k)
    assert quiet.stats["builds"] <= 2 and quiet.stats["fallbacks"] == 0
    assert COOL_STEPS > WINDOW


def test_verlet_grows_its_candidate_array_and_skips_non_finite():
    from usvswarm.guidance import neighbour_state
    from usvswarm.guidance.step import interaction_sum_neighbours

    rng = np.random.default_rng(13)
    pos = rng.uniform(0, 60, (90, 2))
    prm = SwarmParams(neighbours="verlet").as_array()
    nb = neighbour_state(90, capacity=0)
    out = np.empty((90, 2))
    nb2 = interaction_sum_neighbours(pos, np.ones(90, bool), prm, out, nb)
    assert nb2[6].shape[0] > 0 and nb[6].shape[0] == 0  # a new, larger candidate array
    np.testing.assert_allclose(out, interaction_sum(pos, method=NeighbourMethod.ALL_PAIRS), atol=1e-12)
    # the caller still holding the old tuple gets a rebuild, never a stale list
    out2 = np.empty((90, 2))
    interaction_sum_neighbours(pos, np.ones(90, bool), prm, out2, nb)
    np.testing.assert_allclose(out2, out, atol=1e-12)
    bad = pos.copy()
    bad[5] = np.nan
    interaction_sum_neighbours(bad, np.ones(90, bool), prm, out2, nb2)
    assert np.all(out2[5] == 0.0) and np.all(np.isfinite(out2))


def test_engine_verlet_threaded_equals_serial_and_cell_list(monkeypatch):
    """The engine keeps the Verlet state across steps: serial == threaded bit for bit, and the
    run stays within rounding-driven drift of the cell-list run."""
    import numba

    import usvswarm.sim.engine as eng
    from usvswarm.planning.paths import SplinePath
    from usvswarm.sim.engine import SimConfig, initial_formation, simulate

    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [300.0, 80.0], [600.0, 0.0]]))
    pos, psi = initial_formation(path, 80, "grid", spacing_m=7.0)
    monkeypatch.setattr(eng, "THREADED_MIN_N", 4)

    def run(method, threads):
        sw = SwarmParams(visibility_m=25.0, neighbours=method)
        cfg = SimConfig(t_max_s=20.0, record_dt_s=0.5, threads=threads, losses=((3, 8.0),))
        return simulate(path, None, pos, psi, vehicle="kinematic", swarm=sw, config=cfg)

    v1 = run("verlet", 1)
    c1 = run("cell-list", 1)
    assert np.abs(v1.positions - c1.positions).max() < 1e-6
    if numba.config.NUMBA_NUM_THREADS >= 2:
        v2 = run("verlet", 2)
        for field in ("positions", "headings", "speed_ref", "heading_ref", "centroid"):
            assert np.array_equal(getattr(v1, field), getattr(v2, field)), field


def test_shore_quick_rejection_changes_nothing():
    """The one-lookup test that a vehicle is far from land gives the 3 x 3 search's result."""
    from usvswarm.guidance.shore import _surely_beyond, nearest_land_point

    rng = np.random.default_rng(21)
    land = rng.random((80, 90)) < 0.01
    land[30:40, 50:70] = True
    grid = GridMap(land, resolution_m=2.0)
    idx = np.ascontiguousarray(grid.nearest_land_index, dtype=np.int64)
    pts = rng.uniform(-20.0, 200.0, (4000, 2))
    for rng_m in (3.0, 15.0, 40.0):
        for x, y in pts:
            if _surely_beyond(x, y, idx, 2.0, rng_m):
                assert nearest_land_point(x, y, idx, 2.0)[0] >= rng_m
    f, on, d = shore_repulsion(pts, grid)
    assert np.array_equal(on, d < SW.shore_range_m)
    assert np.all(f[~on] == 0.0)


@pytest.mark.parametrize("compensate", [False, True])
def test_guidance_gives_the_references_as_ground_velocities(compensate):
    """``ref_vel`` of guidance_step_neighbours is speed_ref along heading_ref (plus the
    current when it is compensated) to rounding: clipped speeds, the shore term and lost
    vehicles included."""
    from types import SimpleNamespace

    from usvswarm.guidance.swarm import land_lookup
    from usvswarm.guidance.verlet import neighbour_state
    from usvswarm.guidance.virtual_target import VirtualTargetParams
    from usvswarm.sim.stages import guidance as guidance_step_neighbours  # the engine's kernel

    g = np.random.default_rng(3)
    n = 40
    pos = g.uniform(12.0, 50.0, (n, 2))
    pos[1] = pos[0] + 0.5  # a close pair: fast references, clipped
    vel = g.normal(0.0, 0.3, (n, 2))
    act = g.uniform(size=n) > 0.15
    cur = g.normal(0.0, 0.1, (n, 2))
    s = np.arange(0.0, 201.0)
    path = SimpleNamespace(ds_m=1.0, x=s, y=np.full_like(s, 30.5), psi=np.zeros_like(s))
    idx, res = land_lookup(shore_map())
    vt = VirtualTargetParams(compensate_current=compensate).as_array()
    rv = np.full((2, n), np.nan)
    out = guidance_step_neighbours(pos, vel, np.zeros(n), act, 20.0, path.ds_m, path.x, path.y,
                                   path.psi, idx, res, cur, vt, SW.as_array(), neighbour_state(0),
                                   np.empty((0, 2)), rv)
    sref, href, shore = out[4], out[5], out[6]
    assert shore.any() and np.any(sref[act] == SW.speed_max_mps)
    c = cur.T if compensate else 0.0
    want = np.vstack([sref * np.cos(href), sref * np.sin(href)]) + c
    np.testing.assert_allclose(rv, want, rtol=0, atol=1e-13)


@pytest.mark.parametrize("compensate", [False, True])
def test_ref_vel_of_a_vehicle_with_no_desired_velocity(compensate):
    """A vehicle whose desired velocity is zero (the swarm has arrived: u^g = 0; no
    aggregation, no shore, no current to compensate) keeps its heading at the slowest
    speed, and ``ref_vel`` says so: speed_min along the kept heading (plus its current when
    compensated). Vehicles with a current to compensate have a desired velocity: -c."""
    from types import SimpleNamespace

    from usvswarm.guidance.swarm import land_lookup
    from usvswarm.guidance.verlet import neighbour_state
    from usvswarm.guidance.virtual_target import VirtualTargetParams
    from usvswarm.sim.stages import guidance as guidance_step_neighbours  # the engine's kernel

    g = np.random.default_rng(5)
    n = 12
    pos = g.uniform(50.0, 56.0, (n, 2))  # past the end of the path, 40 m from the land
    heading = g.uniform(-math.pi, math.pi, n)
    act = np.ones(n, bool)
    act[3] = False
    cur = np.zeros((n, 2))
    cur[n // 2:] = g.normal(0.0, 0.2, (n - n // 2, 2))
    s = np.arange(0.0, 41.0)
    path = SimpleNamespace(ds_m=1.0, x=s + 10.0, y=np.full_like(s, 30.5), psi=np.zeros_like(s))
    idx, res = land_lookup(shore_map())
    vt = VirtualTargetParams(compensate_current=compensate).as_array()
    rv = np.full((2, n), np.nan)
    out = guidance_step_neighbours(pos, g.normal(0.0, 0.3, (n, 2)), heading, act, 40.0,
                                   path.ds_m, path.x, path.y, path.psi, idx, res, cur, vt,
                                   SW.as_array(), neighbour_state(0), np.zeros((n, 2)), rv)
    sref, href, shore, arrived = out[4], out[5], out[6], out[7]
    assert arrived and not shore.any()
    still = act.copy()
    if compensate:
        still[n // 2:] = False  # w = -c: these steer against their current
        np.testing.assert_allclose(href[n // 2:], np.arctan2(-cur[n // 2:, 1], -cur[n // 2:, 0]))
    assert np.array_equal(href[still], heading[still])
    assert np.all(sref[still] == SW.speed_min_mps)
    c = cur.T if compensate else 0.0
    want = np.vstack([sref * np.cos(href), sref * np.sin(href)]) + c
    np.testing.assert_allclose(rv, want, rtol=0, atol=1e-13)
    assert np.array_equal(rv[:, still], (np.vstack([np.cos(heading), np.sin(heading)])
                                         * SW.speed_min_mps + c)[:, still])
