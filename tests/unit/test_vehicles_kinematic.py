"""Kinematic model (paper Eq. 2-3 with first-order lags): analytic cases and properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usvswarm.vehicles import KinematicParams, VehicleModel, initial_state, params_array
from usvswarm.vehicles import vehicle_step as vstep

K = int(VehicleModel.KINEMATIC)


def _run(state, sref, href, cur, dt, steps, params=None):
    p = params_array(K, params)
    act = np.ones(state.shape[0], np.bool_)
    for _ in range(steps):
        vstep(K, state, np.asarray(sref, float), np.asarray(href, float),
              np.asarray(cur, float), dt, p, act)
    return state


def test_speed_lag_is_exact_first_order():
    s = initial_state(K, [[0.0, 0.0]], [0.0], [0.0])
    _run(s, [1.0], [0.0], [0.0, 0.0], 0.1, 25)
    assert math.isclose(s[0, 3], 1.0 - math.exp(-2.5 / 1.0), rel_tol=1e-12)
    # position is the integral of u(t) = 1 - exp(-t), t - (1 - exp(-t)), to O(dt^2)
    assert abs(s[0, 0] - (2.5 - (1.0 - math.exp(-2.5)))) < 2e-3


def test_heading_lag_and_rate_limit():
    # small step: pure first-order lag, error decays as exp(-t / tau_heading)
    s = initial_state(K, [[0.0, 0.0]], [0.0], [0.0])
    _run(s, [0.0], [0.2], [0.0, 0.0], 0.1, 10)
    assert math.isclose(s[0, 2], 0.2 * (1 - math.exp(-1.0)), rel_tol=1e-12)
    # large step: rate limited to 0.5 rad/s
    s = initial_state(K, [[0.0, 0.0]], [0.0], [0.0])
    _run(s, [0.0], [3.0], [0.0, 0.0], 0.1, 20)
    assert math.isclose(s[0, 2], 1.0, rel_tol=1e-12) and math.isclose(s[0, 5], 0.5)


def test_straight_run_with_current_eq2():
    s = initial_state(K, [[0.0, 0.0]], [math.pi / 2], [1.0])
    _run(s, [1.0], [math.pi / 2], [0.3, 0.0], 0.1, 100)  # 10 s north, current east
    np.testing.assert_allclose(s[0, :2], [3.0, 10.0], atol=1e-9)


def test_speed_ref_is_clipped():
    s = initial_state(K, [[0.0, 0.0]], [0.0], [0.0])
    _run(s, [50.0], [0.0], [0.0, 0.0], 0.1, 300, KinematicParams(max_speed_mps=2.0))
    assert math.isclose(s[0, 3], 2.0, rel_tol=1e-9)


@settings(max_examples=40, deadline=None)
@given(psi0=st.floats(-math.pi, math.pi - 1e-9), delta=st.floats(-3.1, 3.1))
def test_turns_the_short_way(psi0, delta):
    """Property: the heading moves monotonically along the shortest arc to the reference and
    converges, whatever the wrap-around (psi stays in [-pi, pi))."""
    ref = (psi0 + delta + math.pi) % (2 * math.pi) - math.pi
    s = initial_state(K, [[0.0, 0.0]], [psi0], [0.0])
    p = params_array(K)
    act = np.ones(1, np.bool_)
    travelled = 0.0
    for _ in range(200):
        before = s[0, 2]
        vstep(K, s, np.zeros(1), np.array([ref]), np.zeros(2), 0.1, p, act)
        step = (s[0, 2] - before + math.pi) % (2 * math.pi) - math.pi
        assert step * delta >= -1e-12  # never turns the long way
        travelled += step
        assert -math.pi <= s[0, 2] < math.pi
    assert abs(travelled - delta) < 1e-3


@settings(max_examples=300, deadline=None)
@given(st.floats(-50.0, 50.0))
def test_wrap_in_range_and_identity_inside(a):
    """_wrap maps to [-pi, pi), returns in-range angles unchanged and keeps the direction."""
    from usvswarm.vehicles.kinematic import _wrap

    w = _wrap(a)
    assert -math.pi <= w < math.pi
    if -math.pi <= a < math.pi:
        assert w == a
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-12)
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-12)
