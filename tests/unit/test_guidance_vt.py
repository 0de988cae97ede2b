"""Virtual-target guidance (Eqs. 8-12) and the whole guidance step with ideal kinematics."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import pytest

from usvswarm.guidance import (
    GuidanceError,
    SwarmParams,
    VirtualTargetParams,
    guidance,
    guidance_step,
    land_lookup,
    virtual_target,
)


@dataclass(frozen=True)
class Table:
    """Local stand-in for planning.paths.PathTable (uniform in s, linear interpolation)."""

    ds_m: float
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    kappa: np.ndarray


def straight_table(length_m=3000.0, ds_m=1.0, heading_rad=0.0, origin=(0.0, 0.0)):
    s = np.arange(0.0, length_m + 0.5 * ds_m, ds_m)
    return Table(ds_m, origin[0] + s * math.cos(heading_rad), origin[1] + s * math.sin(heading_rad),
                 np.full_like(s, heading_rad), np.zeros_like(s))


def circle_table(radius_m=100.0, laps=3, ds_m=0.5):
    """Counter-clockwise circle about the origin starting at (R, 0) heading north."""
    n = int(round(2 * math.pi * radius_m * laps / ds_m))
    s = np.arange(n + 1) * ds_m
    th = s / radius_m
    return Table(ds_m, radius_m * np.cos(th), radius_m * np.sin(th), th + math.pi / 2,
                 np.full_like(s, 1.0 / radius_m))


NO_LAND, NO_LAND_RES = land_lookup(None)
VT = VirtualTargetParams()
SW = SwarmParams()


def simulate(pos, s0, table, t_end_s, dt_s=0.05, vt=VT, sw=SW, current=(0.0, 0.0)):
    """Ideal kinematics: through-water velocity = the reference, ground = that + current.

    The barycentre velocity fed to Eq. (9) is the one applied in the same step (measured
    exactly). Returns time series of rho, nu and the final positions.
    """
    pos = np.array(pos, float)
    n = pos.shape[0]
    act = np.ones(n, np.bool_)
    heads = np.zeros(n)
    c = np.array(current, float).reshape(1, 2)
    vta, swa = vt.as_array(), sw.as_array()
    s = float(s0)
    vel = np.zeros((n, 2))
    rhos, nus = [], []
    args = (table.ds_m, table.x, table.y, table.psi, NO_LAND, NO_LAND_RES, c, vta, swa)
    for _ in range(int(round(t_end_s / dt_s))):
        _, rho, nu, _, sp, hd, _, _ = guidance_step(pos, vel, heads, act, s, *args)
        vel = sp[:, None] * np.column_stack([np.cos(hd), np.sin(hd)]) + c
        s_dot = guidance_step(pos, vel, heads, act, s, *args)[0]
        rhos.append(rho)
        nus.append(nu)
        pos = pos + dt_s * vel
        heads = hd
        s = min(s + dt_s * s_dot, (table.x.size - 1) * table.ds_m)
    return np.array(rhos), np.array(nus), pos, s


def line_abreast(n, centre, spacing_m=10.0, heading_rad=0.0):
    """Vehicles side by side across the heading, symmetric about ``centre``."""
    k = np.arange(n) - (n - 1) / 2
    nrm = np.array([-math.sin(heading_rad), math.cos(heading_rad)])
    return np.asarray(centre, float) + spacing_m * k[:, None] * nrm


# -- parameters -----------------------------------------------------------------------------
def test_params_defaults_and_layout():
    a = VT.as_array()
    assert a[:7].tolist() == [1.0, 0.8, math.pi / 3, 1.0, 2.0, 0.0, 5.0]
    assert a.shape == (8,) and math.isnan(a[7])  # VT_COURSE: no course held for COLREGs
    assert VirtualTargetParams(compensate_current=True).as_array()[5] == 1.0


@pytest.mark.parametrize("kw", [{"k_rho": 0.0}, {"speed_mps": -1.0}, {"psi_a_rad": 2.0},
                                {"capture_radius_m": float("nan")}])
def test_params_reject_bad_values(kw):
    name = next(iter(kw))
    with pytest.raises(GuidanceError, match=name):
        VirtualTargetParams(**kw)


# -- Eqs. (8)-(10) ---------------------------------------------------------------------------
def test_errors_in_serret_frenet_frame():
    t = straight_table(heading_rad=math.pi / 2)  # path going north from the origin
    r = virtual_target([-3.0, 10.5], [0.0, 1.0], 10.0, t)  # 0.5 m ahead, 3 m left (west)
    assert r["rho_m"] == pytest.approx(0.5)
    assert r["nu_m"] == pytest.approx(3.0)
    # left of the path: steer right, by psi_a tanh(K_nu nu)
    assert r["psi_star_rad"] == pytest.approx(math.pi / 2 - math.pi / 3 * math.tanh(0.8 * 3.0))
    assert r["s_dot_mps"] == pytest.approx(1.0 * 0.5 + 1.0)  # K_rho rho + U cos beta


def test_sdot_clamped():
    t = straight_table()
    ahead = virtual_target([160.0, 0.0], [1.0, 0.0], 100.0, t)
    assert ahead["s_dot_mps"] == pytest.approx(2.0)  # not 61 m/s
    behind = virtual_target([40.0, 0.0], [0.0, 0.0], 100.0, t)
    assert behind["s_dot_mps"] == 0.0  # not negative


def test_interpolation_between_samples():
    t = circle_table(radius_m=50.0, laps=1, ds_m=2.0)
    on_circle = [50.0 * math.cos(0.02), 50.0 * math.sin(0.02)]  # s = 1 m, between samples 0, 1
    r = virtual_target(on_circle, [0.0, 0.0], 1.0, t)
    sag = 50.0 * (1.0 - math.cos(0.02))  # chord sag of linear interpolation, 0.01 m
    assert abs(r["rho_m"]) < 1e-6 and r["nu_m"] == pytest.approx(-sag, rel=1e-3)  # right of the chord


def test_path_end_arrival():
    t = straight_table(length_m=100.0)
    far = virtual_target([80.0, 0.0], [1.0, 0.0], 100.0, t)
    assert not far["arrived"] and far["s_dot_mps"] == 0.0
    near = virtual_target([97.0, 2.0], [1.0, 0.0], 100.0, t)
    assert near["arrived"] and np.all(near["ug"] == 0.0)
    past = virtual_target([110.0, 30.0], [1.0, 0.0], 100.0, t)
    assert past["arrived"]
    mid = virtual_target([50.0, 0.0], [1.0, 0.0], 50.0, t)
    assert not mid["arrived"]


def test_simulation_stops_at_path_end():
    t = straight_table(length_m=120.0)
    pos = line_abreast(3, [0.0, 8.0], spacing_m=12.0)
    p = pos.copy()
    vel = np.zeros_like(p)
    s = 0.0
    for _ in range(4000):
        g = guidance(p, vel, np.zeros(3), s, t)
        if g.arrived:
            break
        vel = g.velocity_ref
        p = p + 0.05 * vel
        s = min(s + 0.05 * guidance(p, vel, np.zeros(3), s, t).s_dot_mps, 120.0)
    assert g.arrived
    assert np.hypot(*(p.mean(axis=0) - [120.0, 0.0])) <= VT.capture_radius_m + 0.1


# -- Lyapunov and convergence ----------------------------------------------------------------
@pytest.mark.parametrize("n", range(1, 11))
def test_lyapunov_non_increasing_straight_path(n):
    """V = (rho^2 + nu^2)/2 never increases with ideal kinematics on a straight path."""
    t = straight_table(heading_rad=0.3)
    tangent = np.array([math.cos(0.3), math.sin(0.3)])
    normal = np.array([-tangent[1], tangent[0]])
    for rho0, nu0 in [(0.0, 30.0), (-20.0, -15.0), (25.0, 5.0), (60.0, -25.0)]:
        s0 = 200.0
        centre = s0 * tangent + rho0 * tangent + nu0 * normal
        rho, nu, _, _ = simulate(line_abreast(n, centre, heading_rad=0.3), s0, t, 45.0)
        v = 0.5 * (rho**2 + nu**2)
        assert v[0] == pytest.approx(0.5 * (rho0**2 + nu0**2))
        assert np.all(np.diff(v) <= 1e-9 * (1.0 + v[:-1])), (n, rho0, nu0, np.diff(v).max())
        assert v[-1] < 1e-2 * v[0]


def test_barycentre_converges_on_circle():
    t = circle_table(radius_m=100.0)
    rng = np.random.default_rng(3)
    pos = np.array([80.0, -20.0]) + rng.uniform(-15, 15, (4, 2))
    rho, nu, p, s = simulate(pos, 0.0, t, 300.0)
    b = p.mean(axis=0)
    assert abs(np.hypot(*b) - 100.0) < 0.1
    assert abs(nu[-1]) < 0.1 and abs(rho[-1]) < 0.1
    assert np.abs(nu[:200]).max() > 5.0  # it did start off the path


# -- current --------------------------------------------------------------------------------
def test_cross_current_offset_and_compensation():
    """Without compensation nu -> atanh(c/(psi_a u*))/K_nu (NOTES: 0.24 m); with it -> 0."""
    t = straight_table()
    pos = line_abreast(3, [100.0, 0.0], spacing_m=12.0)
    c = (0.0, 0.2)
    _, nu_plain, _, _ = simulate(pos, 100.0, t, 60.0, current=c)
    expected = math.atanh(0.2 / (math.pi / 3 * 1.0)) / 0.8
    assert expected == pytest.approx(0.2418, abs=1e-4)
    assert nu_plain[-1] == pytest.approx(expected, rel=0.10)
    vt_c = VirtualTargetParams(compensate_current=True)
    _, nu_comp, _, _ = simulate(pos, 100.0, t, 60.0, vt=vt_c, current=c)
    assert abs(nu_comp[-1]) < 0.05


def test_compensation_crabs_into_the_current():
    t = straight_table()
    c = np.array([0.0, -0.3])
    g = guidance([[100.0, 0.0]], [[1.0, 0.0]], [0.0], 100.0, t,
                 vt_params=VirtualTargetParams(compensate_current=True), current_en=c)
    w = g.velocity_ref[0]
    np.testing.assert_allclose(w + c, [1.0, 0.0], atol=1e-12)  # ground velocity = u^g
    assert g.heading_ref_rad[0] > 0  # crab angle to the left, into a current setting right


# -- the kernel -----------------------------------------------------------------------------
def test_inactive_vehicles_not_steered_and_not_in_barycentre():
    t = straight_table()
    pos = np.array([[100.0, 0.0], [100.0, 500.0]])
    g = guidance(pos, np.zeros((2, 2)), [0.1, 0.7], 100.0, t, active=[True, False])
    assert g.nu_m == pytest.approx(0.0) and g.rho_m == pytest.approx(0.0)
    assert g.speed_ref_mps[1] == 0.0 and g.heading_ref_rad[1] == 0.7
    assert g.speed_ref_mps[0] == pytest.approx(1.0)


def test_speed_bounds_and_heading_kept_at_zero_velocity():
    t = straight_table(length_m=10.0)
    g = guidance([[10.0, 0.0]], [[0.0, 0.0]], [1.25], 10.0, t)
    assert g.arrived
    assert g.speed_ref_mps[0] == SW.speed_min_mps and g.heading_ref_rad[0] == 1.25


def test_guidance_front_rejects_bad_inputs():
    t = straight_table()
    with pytest.raises(GuidanceError, match="positions"):
        guidance([[0.0, np.nan]], [[0.0, 0.0]], [0.0], 0.0, t)
    with pytest.raises(GuidanceError, match="current_en"):
        guidance([[0.0, 0.0]], [[0.0, 0.0]], [0.0], 0.0, t, current_en=[1.0, 2.0, 3.0])
    with pytest.raises(GuidanceError, match="headings"):
        guidance([[0.0, 0.0]], [[0.0, 0.0]], [0.0, 1.0], 0.0, t)


@numba.njit
def _njit_loop(pos, s, ds, x, y, psi, land, res, cur, vt, sw, steps, dt):
    n = pos.shape[0]
    vel = np.zeros((n, 2))
    heads = np.zeros(n)
    act = np.ones(n, np.bool_)
    for _ in range(steps):
        s_dot, rho, nu, psi_star, sp, hd, shore, arrived = guidance_step(
            pos, vel, heads, act, s, ds, x, y, psi, land, res, cur, vt, sw)
        for i in range(n):
            vel[i, 0] = sp[i] * np.cos(hd[i])
            vel[i, 1] = sp[i] * np.sin(hd[i])
            pos[i, 0] += dt * vel[i, 0]
            pos[i, 1] += dt * vel[i, 1]
        heads[:] = hd
        s += dt * s_dot
    return s, rho, nu


def test_callable_from_njit_loop():
    t = straight_table()
    pos = line_abreast(4, [50.0, 20.0])
    s, rho, nu = _njit_loop(pos, 50.0, t.ds_m, t.x, t.y, t.psi, NO_LAND, NO_LAND_RES,
                            np.zeros((1, 2)), VT.as_array(), SW.as_array(), 1200, 0.05)
    assert abs(nu) < 0.5 and s > 90.0
