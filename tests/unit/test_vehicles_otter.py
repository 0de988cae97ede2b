"""Otter 3-DOF model and autopilots: published parameters, step responses, limits, tracking."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usvswarm.vehicles import (
    OtterParams,
    VehicleModel,
    ground_velocity,
    initial_state,
    otter_thrust,
    vehicle_step,
)

OID = int(VehicleModel.OTTER)
P = OtterParams()
PA = P.as_array()


def _run(x0, uref, psiref, t_s, dt=0.1, cur=(0.0, 0.0), params=None):
    """Single-vehicle run; uref/psiref are callables of t. Returns (states, refs, thrusts)."""
    pa = PA if params is None else params.as_array()
    pr = P if params is None else params
    s = x0.copy()
    n = int(round(t_s / dt))
    hist = np.empty((n, s.shape[1]))
    refs = np.empty((n, 2))
    thr = np.empty((n, 2))
    act = np.ones(1, np.bool_)
    c = np.asarray(cur, float)
    for k in range(n):
        t = k * dt
        refs[k] = uref(t), psiref(t)
        vehicle_step(OID, s, refs[k, :1].copy(), refs[k, 1:].copy(), c, dt, pa, act)
        hist[k] = s[0]
        thr[k] = otter_thrust(s, pr)[0]
    return hist, refs, thr


def _wrap_deg(a):
    return np.degrees((a + np.pi) % (2 * np.pi) - np.pi)


def test_published_parameters():
    """Regression against Fossen (2021) / PVS otter.py numbers."""
    assert P.mass_kg == 80.0
    assert math.isclose(P.n_max_radps, 103.93, abs_tol=0.01)  # sqrt(0.5*24.4*g / k_pos)
    assert math.isclose(P.n_min_radps, -101.74, abs_tol=0.01)
    assert math.isclose(P.bollard_forward_N, 119.682) and math.isclose(P.bollard_reverse_N,
                                                                       66.708)
    assert math.isclose(P.k_pos_Ns2, 0.01108) and math.isclose(P.k_neg_Ns2, 0.006445)
    m = P.mass_matrix
    np.testing.assert_allclose(np.diag(m), [85.5, 162.5, 42.651], atol=1e-3)
    assert math.isclose(m[1, 2], 80 * 0.153125)  # m x_g with the payload-corrected CG
    np.testing.assert_allclose(P.linear_damping, [77.554, 162.5, 42.651], atol=1e-3)
    assert math.isclose(P.draft_m, 0.19512, abs_tol=1e-5)
    assert math.isclose(P.max_speed_mps, 6 * 0.5144)


def test_speed_step_response():
    """0 -> 1 m/s: 90 % in < 10 s, overshoot < 10 %."""
    h, _, _ = _run(initial_state(OID, [[0.0, 0.0]], [0.0], [0.0]), lambda t: 1.0,
                   lambda t: 0.0, 30.0)
    u = h[:, 3]
    t = np.arange(1, len(u) + 1) * 0.1
    t90 = t[np.argmax(u >= 0.9)]
    assert t90 < 10.0
    assert u.max() < 1.10
    assert abs(u[-1] - 1.0) < 0.01
    assert 1.0 < t90 < 3.0  # regression: 1.5 s with the default gains
    assert np.abs(h[:, 2]).max() < 1e-9  # straight: no yaw


def test_heading_step_90deg():
    """psi 0 -> 90 deg at 1 m/s settles within 5 deg in < 15 s; turns to port (CCW)."""
    h, _, thr = _run(initial_state(OID, [[0.0, 0.0]], [0.0], [1.0]), lambda t: 1.0,
                     lambda t: math.pi / 2, 40.0)
    err = np.abs(_wrap_deg(h[:, 2] - math.pi / 2))
    t = np.arange(1, len(err) + 1) * 0.1
    late = np.where(err > 5.0)[0]
    t_settle = t[late[-1] + 1]
    assert t_settle < 15.0
    assert err[-1] < 0.5
    assert _wrap_deg(h[:, 2]).max() < 95.0  # overshoot < 5 deg
    assert thr[5, 1] > thr[5, 0]  # starboard pushes harder to turn to port
    assert np.all(h[:50, 5] >= -1e-9)  # yaw rate positive (CCW) during the turn
    assert np.abs(h[:, 5]).max() <= P.max_yaw_rate_radps * 1.15


def test_max_speed_at_full_thrust():
    h, _, thr = _run(initial_state(OID, [[0.0, 0.0]], [0.0], [0.0]), lambda t: 10.0,
                     lambda t: 0.0, 40.0)
    assert abs(h[-1, 3] - 3.0) < 0.2 * 3.0
    assert math.isclose(h[-1, 3], P.max_speed_mps, rel_tol=1e-3)
    np.testing.assert_allclose(thr[-1], P.bollard_forward_N, rtol=1e-6)


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_thrust_never_exceeds_limits_and_no_nan(seed):
    rng = np.random.default_rng(seed)
    n = 8
    s = initial_state(OID, rng.uniform(-100, 100, (n, 2)), rng.uniform(-3, 3, n),
                      rng.uniform(0, 2, n))
    act = np.ones(n, np.bool_)
    cur = rng.uniform(-0.5, 0.5, 2)
    for k in range(600):
        if k % 20 == 0:
            sref = rng.uniform(-2.0, 6.0, n)  # includes infeasible references
            href = rng.uniform(-10.0, 10.0, n)
            act = rng.random(n) < 0.9
        vehicle_step(OID, s, sref, href, cur, 0.1, PA, act)
        thr = otter_thrust(s)
        assert thr.max() <= P.bollard_forward_N * (1 + 1e-12)
        assert thr.min() >= -P.bollard_reverse_N * (1 + 1e-12)
    assert np.isfinite(s).all()
    assert np.all((s[:, 2] >= -np.pi) & (s[:, 2] < np.pi))
    assert np.all(np.abs(s[:, 8]) <= P.heading_integrator_limit_rads)
    assert np.all(np.abs(s[:, 9]) <= P.speed_integrator_limit_m)


def test_long_random_reference_run_finite():
    rng = np.random.default_rng(42)
    n = 20
    s = initial_state(OID, np.zeros((n, 2)), np.zeros(n), np.full(n, 1.0))
    act = np.ones(n, np.bool_)
    for k in range(20_000):  # 2000 s
        if k % 37 == 0:
            sref = rng.uniform(0.2, 1.5, n)
            href = rng.uniform(-np.pi, np.pi, n)
        vehicle_step(OID, s, sref, href, np.array([0.3, 0.2]), 0.1, PA, act)
    assert np.isfinite(s).all()
    assert np.abs(s[:, 3]).max() < 3.5 and np.abs(s[:, 4]).max() < 1.0


def _pattern(t):
    """Guidance-like references: speed in [0.2, 1.5] m/s, heading swings of +-63 deg."""
    u = 0.85 + 0.65 * math.sin(2 * math.pi * t / 60.0)
    psi = 0.8 * math.sin(2 * math.pi * t / 90.0) + 0.3 * math.sin(2 * math.pi * t / 37.0)
    return u, psi


@pytest.mark.parametrize("cur", [(0.0, 0.0), (0.4, -0.3)])
def test_tracking_rms_on_pattern(cur):
    """Speed and heading tracking for a 400 s pattern (first 20 s excluded).

    Measured with the default gains: RMS speed error 0.030 m/s, RMS heading error 2.3 deg,
    max heading error 4.6 deg, independent of a uniform current (relative-velocity model)."""
    x0 = initial_state(OID, [[0.0, 0.0]], [0.0], [0.85])
    h, refs, _ = _run(x0, lambda t: _pattern(t)[0], lambda t: _pattern(t)[1], 400.0, cur=cur)
    m = np.arange(len(h)) * 0.1 > 20.0
    rms_u = float(np.sqrt(np.mean((h[m, 3] - refs[m, 0]) ** 2)))
    e_psi = _wrap_deg(h[m, 2] - refs[m, 1])
    rms_psi = float(np.sqrt(np.mean(e_psi**2)))
    assert rms_u < 0.05
    assert rms_psi < 3.5
    assert np.abs(e_psi).max() < 7.0


def test_heading_steps_with_speed_changes():
    """45-deg heading steps every 50 s while the speed ref changes: every step settles."""
    def psiref(t):
        return math.radians(45.0) * (int(t // 50) % 8)

    def uref(t):
        return [0.3, 1.5, 0.8, 1.2][int(t // 50) % 4]

    h, refs, _ = _run(initial_state(OID, [[0.0, 0.0]], [0.0], [0.3]), uref, psiref, 400.0)
    t = np.arange(len(h)) * 0.1
    for k in range(8):
        sel = (t > 50 * k + 15) & (t < 50 * (k + 1))  # 15 s after each step
        assert np.abs(_wrap_deg(h[sel, 2] - refs[sel, 1])).max() < 5.0
        assert np.abs(h[sel, 3] - refs[sel, 0]).max() < 0.05


def test_current_enters_through_relative_velocity():
    """At rest over ground and unpowered, the Otter is carried up to the current velocity."""
    cur = np.array([0.5, 0.0])
    s = initial_state(OID, [[0.0, 0.0]], [math.pi / 2], [0.0])  # heading north, beam current
    s[0, 4] = 0.5  # body sway to port = water flows west relative to the hull -> at rest
    np.testing.assert_allclose(ground_velocity(s, cur)[0], [0.0, 0.0], atol=1e-12)
    act = np.zeros(1, np.bool_)
    speeds = []
    for _ in range(100):
        vehicle_step(OID, s, np.zeros(1), np.zeros(1), cur, 0.1, PA, act)
        speeds.append(ground_velocity(s, cur)[0, 0])
    assert np.all(np.diff(speeds) > -1e-12)  # monotone spin-up, no overshoot
    assert 0.45 < speeds[-1] <= 0.5 + 1e-9  # T_sway = 1 s plus quadratic cross-flow


def test_timestep_convergence():
    """The default 0.02 s sub-step agrees with a 0.002 s sub-step to < 5 cm over a 60 s
    manoeuvre (RK2 + exact propeller lag converge)."""
    x0 = initial_state(OID, [[0.0, 0.0]], [0.0], [0.5])
    ha, _, _ = _run(x0, lambda t: 1.2, lambda t: 2.0, 60.0, dt=0.1)
    fine = replace(P, max_substep_s=0.002)
    hb, _, _ = _run(x0, lambda t: 1.2, lambda t: 2.0, 60.0, dt=0.1, params=fine)
    assert np.hypot(*(ha[-1, :2] - hb[-1, :2])) < 0.05
    # dt = 1 s is sub-stepped internally and stays stable
    hc, _, _ = _run(x0, lambda t: 1.2, lambda t: 2.0, 60.0, dt=1.0)
    assert np.isfinite(hc).all() and np.hypot(*(hc[-1, :2] - hb[-1, :2])) < 1.0


def test_gains_are_parameters():
    """A much weaker speed loop (no feedforward cannot be removed, but kp can) is slower."""
    slow = replace(P, speed_kp_1ps=0.01, speed_ki_1ps2=0.001)
    h, _, _ = _run(initial_state(OID, [[0.0, 0.0]], [0.0], [0.0]), lambda t: 1.0,
                   lambda t: 0.0, 10.0, params=slow)
    hf, _, _ = _run(initial_state(OID, [[0.0, 0.0]], [0.0], [0.0]), lambda t: 1.0,
                    lambda t: 0.0, 10.0)
    t = np.arange(1, 101) * 0.1
    assert t[np.argmax(h[:, 3] >= 0.9)] > t[np.argmax(hf[:, 3] >= 0.9)]


def test_coriolis_terms_conserve_kinetic_energy():
    """Without damping and thrust, C(nu) does no work: 0.5 nu^T M nu is constant (F21 Ch. 6,
    skew-symmetry of C)."""
    ideal = replace(P, design_speed_mps=1e9, sway_time_constant_s=1e9, yaw_time_constant_s=1e9,
                    yaw_quadratic_factor=1e-12, crossflow_cd_2d=1e-12, max_substep_s=0.001)
    s = initial_state(OID, [[0.0, 0.0]], [0.0], [0.0])
    s[0, 3:6] = [1.0, 0.2, 0.3]
    m = ideal.mass_matrix

    def energy(x):
        nu = x[0, 3:6]
        return 0.5 * nu @ m @ nu

    e0 = energy(s)
    pa = ideal.as_array()
    for _ in range(100):
        vehicle_step(OID, s, np.zeros(1), np.zeros(1), np.zeros(2), 0.1, pa,
                     np.zeros(1, np.bool_))
    assert abs(energy(s) / e0 - 1.0) < 1e-5
    assert abs(s[0, 5] - 0.3) > 1e-3  # the terms are active (Munk moment changes r)


def test_speed_anti_windup():
    """After 60 s saturated at full thrust (u_ref = 10 m/s), a step down to 1 m/s settles
    as fast as from a fresh start: the integrator did not wind up."""
    def uref(t):
        return 10.0 if t < 60.0 else 1.0

    h, _, _ = _run(initial_state(OID, [[0.0, 0.0]], [0.0], [0.0]), uref, lambda t: 0.0, 75.0)
    assert abs(h[int(68 / 0.1), 3] - 1.0) < 0.05
    assert abs(h[int(59 / 0.1), 9]) < 0.5  # z_u frozen while saturated


# ------------------------------------------------------------------ cross-flow integral
def _crossflow(v, r, length=2.0, strips=0):
    from usvswarm.vehicles.dynamic import _crossflow as kernel

    return kernel(v, r, length, strips)


def test_crossflow_analytic_pure_sway_and_pure_yaw():
    """int |w| w dx over [-L/2, L/2]: pure sway gives L |v| v and no yaw moment; pure yaw
    gives no sway force and int x |r x| r x dx = |r| r L^4 / 32."""
    y, n = _crossflow(0.3, 0.0)
    assert y == pytest.approx(2.0 * 0.09, rel=1e-14) and n == 0.0
    y, n = _crossflow(0.0, -0.5)
    assert abs(y) < 1e-15
    assert n == pytest.approx(-0.25 * 16.0 / 32.0, rel=1e-14)


@settings(max_examples=200, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(-2.0, 2.0), st.floats(0.5, 5.0))
def test_crossflow_exact_equals_fine_strips(v, r, length):
    """The exact integral is the limit of the midpoint strip sum."""
    exact = np.array(_crossflow(v, r, length, 0))
    fine = np.array(_crossflow(v, r, length, 4000))
    scale = max(abs(v), abs(r) * length) ** 2 * length * (1.0 + length)
    assert np.all(np.abs(exact - fine) <= 1e-6 * scale + 1e-15)


def test_crossflow_strips_option_is_the_midpoint_sum():
    """crossflow_strips = 10 is the midpoint sum over 10 strips (not PVS's 21-point sum)."""
    v, r, length = 0.4, 0.3, 2.0
    dx = length / 10
    xs = -length / 2 + (np.arange(10) + 0.5) * dx
    w = v + r * xs
    q = np.abs(w) * w * dx
    y, n = _crossflow(v, r, length, 10)
    assert y == pytest.approx(q.sum(), rel=1e-13)
    assert n == pytest.approx((xs * q).sum(), rel=1e-13)


def test_pvs_crossflow_sum_is_21_points_of_l_over_20():
    """PVS crossFlowDrag (gnc.py) sums x = -L/2 .. L/2 in steps of L/20 (21 points, endpoints
    included, each weighted L/20): for pure sway that is 21/20 of the exact integral L |v| v,
    which the exact integral (the default) and the midpoint option both avoid."""
    v, length = 0.3, 2.0
    dx = length / 20
    xs = -length / 2 + np.arange(21) * dx
    pvs = float((np.abs(v + 0 * xs) * v * dx).sum())
    exact, _ = _crossflow(v, 0.0, length, 0)
    assert pvs == pytest.approx(21 / 20 * exact, rel=1e-13)
    assert _crossflow(v, 0.0, length, 10)[0] == pytest.approx(exact, rel=1e-13)
