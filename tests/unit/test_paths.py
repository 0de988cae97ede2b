"""Unit tests of planning/paths.py: analytic cases for both path kinds, table, nearest."""

from __future__ import annotations

import time

import numpy as np
import pytest

from usvswarm.errors import PlanningError
from usvswarm.planning.paths import (
    ParametricPath,
    PathTable,
    PolynomialPath,
    SplinePath,
    check_path,
)


def _circle(radius_m=50.0, n=65, center=(10.0, -5.0), turns=1.0):
    th = np.linspace(0.0, 2 * np.pi * turns, n)
    return np.column_stack([center[0] + radius_m * np.cos(th), center[1] + radius_m * np.sin(th)])


# -- protocol / conformance ---------------------------------------------------------------
@pytest.mark.parametrize(
    "path",
    [
        PolynomialPath([1e-4, -0.02, 0.5, 3.0], 0.0, 150.0),
        PolynomialPath([1e-4, -0.02, 0.5, 3.0], 150.0, -20.0),
        SplinePath.from_waypoints([[0, 0], [40, 10], [60, 50], [20, 70], [-10, 40]]),
        SplinePath.from_waypoints(_circle(), "periodic"),
        SplinePath.from_waypoints([[0, 0], [10, 5]]),
    ],
    ids=["poly+x", "poly-x", "spline", "circle", "segment"],
)
def test_conformance(path):
    assert isinstance(path, ParametricPath)
    check_path(path)


def test_check_path_catches_a_broken_path():
    class Bad(SplinePath):
        def curvature(self, s):  # wrong sign convention
            return -super().curvature(s)

    with pytest.raises(PlanningError, match="curvature"):
        check_path(Bad([[0, 0], [50, 20], [80, 80]]))


# -- straight segment ------------------------------------------------------------------------
def test_straight_segment_is_exact():
    p = SplinePath.from_waypoints([[1.0, 2.0], [4.0, 6.0]])
    assert p.length == pytest.approx(5.0, abs=1e-12)
    s = np.linspace(0, 5, 11)
    np.testing.assert_allclose(p.position(s), np.array([1.0, 2.0]) + np.outer(s, [0.6, 0.8]), atol=1e-12)
    np.testing.assert_allclose(p.tangent_angle(s), np.arctan2(4, 3), atol=1e-12)
    np.testing.assert_allclose(p.curvature(s), 0.0, atol=1e-12)


def test_collinear_waypoints_give_a_straight_line():
    p = SplinePath.from_waypoints([[0, 0], [10, 10], [25, 25], [40, 40]])
    assert p.length == pytest.approx(40 * np.sqrt(2), rel=1e-12)
    np.testing.assert_allclose(p.curvature(np.linspace(0, p.length, 50)), 0.0, atol=1e-12)


def test_nearest_on_a_straight_line_is_exact():
    p = SplinePath.from_waypoints([[0.0, 0.0], [100.0, 0.0]])
    pts = np.array([[30.0, 5.0], [70.0, -2.5], [-10.0, 3.0], [120.0, -4.0], [50.0, 0.0]])
    s, off = p.nearest(pts)
    np.testing.assert_allclose(s, [30, 70, 0, 100, 50], atol=1e-9)
    # beyond the ends the offset is the signed distance to the end point
    np.testing.assert_allclose(off, [5, -2.5, np.hypot(10, 3), -np.hypot(20, 4), 0], atol=1e-9)
    s1, o1 = p.nearest([30.0, 5.0])  # a single (2,) point is accepted
    assert s1.shape == (1,) and o1[0] == pytest.approx(5.0)


# -- circle, loops, U-turn ----------------------------------------------------------------
def test_circle_length_and_curvature():
    R = 50.0
    p = SplinePath.from_waypoints(_circle(R), "periodic")
    assert p.length == pytest.approx(2 * np.pi * R, rel=1e-6)
    s = np.linspace(0, p.length, 1001)
    np.testing.assert_allclose(p.curvature(s), 1.0 / R, rtol=2e-3)
    psi = p.tangent_angle(s)
    assert psi[-1] - psi[0] == pytest.approx(2 * np.pi, abs=1e-9)  # unwrapped, CCW
    np.testing.assert_allclose(p.position(p.length), p.position(0.0), atol=1e-9)


def test_clockwise_double_loop_natural():
    R = 30.0
    pts = _circle(R, n=129, turns=2.0)[:, ::-1]  # swap x, y: clockwise, two turns
    p = SplinePath.from_waypoints(pts)
    s = np.linspace(0, p.length, 4001)
    psi = p.tangent_angle(s)
    assert np.all(np.diff(psi) < 0)  # monotone, continuous through +-pi twice
    assert psi[0] - psi[-1] == pytest.approx(4 * np.pi, abs=0.1)  # natural ends tilt a bit
    inner = (s > 0.1 * p.length) & (s < 0.9 * p.length)
    np.testing.assert_allclose(p.curvature(s[inner]), -1.0 / R, rtol=2e-3)
    assert p.length == pytest.approx(4 * np.pi * R, rel=1e-3)


def test_nearest_on_a_circle_is_exact_for_offset_points():
    R = 50.0
    p = SplinePath.from_waypoints(_circle(R), "periodic")
    rng = np.random.default_rng(1)
    s0 = rng.uniform(0.02, 0.98, 200) * p.length
    d0 = rng.uniform(-2 * R, 0.8 * R, 200)  # left (inside) only up to 0.8 R
    r, psi, _ = p.frame(s0)
    pts = r + d0[:, None] * np.column_stack([-np.sin(psi), np.cos(psi)])
    s, off = p.nearest(pts)
    np.testing.assert_allclose(s, s0, atol=1e-6)
    np.testing.assert_allclose(off, d0, atol=1e-6)  # inside the circle = left = positive


def test_u_turn():
    p = SplinePath.from_waypoints([[0, 0], [100, 0], [130, 30], [100, 60], [0, 60]])
    s = np.linspace(0, p.length, 2001)
    psi = p.tangent_angle(s)
    assert np.max(np.abs(np.diff(psi))) < 0.05  # continuous: no 2 pi jumps
    # heads east, ends heading west, having turned left through north (not back through south)
    assert np.cos(psi[0]) > 0.95 and np.cos(psi[-1]) < -0.95
    assert psi[-1] - psi[0] == pytest.approx(np.pi, abs=0.6)
    k = p.curvature(s)
    mid = np.abs(s - p.length / 2) < 20
    assert np.all(k[mid] > 0)  # left turn
    np.testing.assert_allclose(p.position(p.length), [0, 60], atol=1e-9)
    np.testing.assert_allclose(p.position(0.0), [0, 0], atol=1e-12)
    # x turns back: a polynomial y(x) refuses these points
    with pytest.raises(PlanningError, match="monotone"):
        PolynomialPath.fit([[0, 0], [100, 0], [130, 30], [100, 60], [0, 60]])


def test_spline_is_c2_and_unit_speed():
    p = SplinePath.from_waypoints([[0, 0], [35, 12], [50, 40], [45, 80], [80, 95], [120, 90]])
    h = 1e-3
    s = np.linspace(h, p.length - h, 20001)
    d = (p.position(s + h) - p.position(s - h)) / (2 * h)
    np.testing.assert_allclose(np.hypot(d[:, 0], d[:, 1]), 1.0, atol=1e-4)
    # curvature continuous across the knots
    for sk in p.knot_s[1:-1]:
        k = p.curvature([sk - 1e-6, sk + 1e-6])
        assert abs(k[1] - k[0]) < 1e-5
    np.testing.assert_allclose(p.position(p.knot_s), p.waypoints, atol=1e-9)


def test_duplicate_waypoints_dropped_and_degenerate_rejected():
    p = SplinePath.from_waypoints([[0, 0], [0, 0], [10, 0], [10, 0], [20, 5]])
    assert p.waypoints.shape == (3, 2)
    with pytest.raises(PlanningError, match="distinct"):
        SplinePath.from_waypoints([[1, 1], [1, 1]])
    with pytest.raises(PlanningError, match="shape"):
        SplinePath.from_waypoints([1, 2, 3])
    with pytest.raises(PlanningError, match="at least 2"):
        SplinePath.from_waypoints([[1, 1]])
    with pytest.raises(PlanningError, match="bc_type"):
        SplinePath.from_waypoints([[0, 0], [1, 1]], bc_type="clamped")
    with pytest.raises(PlanningError, match="periodic"):
        SplinePath.from_waypoints([[0, 0], [1, 1], [2, 0]], bc_type="periodic")
    with pytest.raises(PlanningError, match="non-finite"):
        SplinePath.from_waypoints([[0, 0], [np.nan, 1]])


# -- polynomial -------------------------------------------------------------------------------
def test_parabola_analytic_length_and_curvature():
    # y = x^2 / 2 from 0 to 2: s = [x sqrt(1+x^2) + asinh x] / 2, kappa = 1 / (1+x^2)^1.5
    p = PolynomialPath([0.5, 0.0, 0.0], 0.0, 2.0)
    assert p.length == pytest.approx((2 * np.sqrt(5) + np.arcsinh(2)) / 2, rel=1e-13)
    x = np.array([0.0, 0.5, 1.0, 1.7, 2.0])
    s = (x * np.sqrt(1 + x**2) + np.arcsinh(x)) / 2
    np.testing.assert_allclose(p.position(s), np.column_stack([x, x**2 / 2]), atol=1e-10)
    np.testing.assert_allclose(p.tangent_angle(s), np.arctan(x), atol=1e-10)
    np.testing.assert_allclose(p.curvature(s), (1 + x**2) ** -1.5, atol=1e-10)


def test_polynomial_reverse_direction():
    fwd = PolynomialPath([0.5, 0.0, 0.0], -1.0, 2.0)
    rev = PolynomialPath([0.5, 0.0, 0.0], 2.0, -1.0)
    assert rev.length == pytest.approx(fwd.length, rel=1e-13)
    s = np.linspace(0, fwd.length, 101)
    np.testing.assert_allclose(rev.position(s), fwd.position(fwd.length - s), atol=1e-9)
    np.testing.assert_allclose(rev.curvature(s), -fwd.curvature(fwd.length - s), atol=1e-9)
    psi_r = rev.tangent_angle(s)
    assert np.max(np.abs(np.diff(psi_r))) < 0.1  # continuous although it passes through pi
    np.testing.assert_allclose(
        np.cos(psi_r - (fwd.tangent_angle(fwd.length - s) + np.pi)), 1.0, atol=1e-12
    )
    # travelling -x on y = x^2/2 bends to the right
    assert np.all(rev.curvature(s) < 0)


def test_polynomial_fit_exact_and_validation():
    x = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    p = PolynomialPath.fit(np.column_stack([x, 2 * x**3 - x + 1]), degree=3)
    np.testing.assert_allclose(p.coeffs, [2, 0, -1, 1], atol=1e-9)
    assert (p.x_start, p.x_end) == (0.0, 4.0)
    with pytest.raises(PlanningError, match="degree"):
        PolynomialPath.fit([[0, 0], [1, 1], [2, 0]], degree=3)
    with pytest.raises(PlanningError, match="differ"):
        PolynomialPath([1.0, 0.0], 3.0, 3.0)
    with pytest.raises(PlanningError, match="coeffs"):
        PolynomialPath([np.inf, 0.0], 0.0, 3.0)


# -- table / sample / clamping ------------------------------------------------------------------
def test_table_uniform_and_ends_exact():
    p = SplinePath.from_waypoints([[0, 0], [40, 10], [60, 50]])
    tab = p.table(0.7)
    assert isinstance(tab, PathTable)
    n = len(tab)
    assert tab.ds_m <= 0.7 and (n - 1) * tab.ds_m == pytest.approx(p.length, rel=1e-12)
    assert tab.s[0] == 0.0 and tab.s[-1] == p.length
    np.testing.assert_allclose(np.diff(tab.s), tab.ds_m, rtol=1e-9)
    np.testing.assert_allclose([tab.x[-1], tab.y[-1]], [60, 50], atol=1e-9)
    for a in (tab.s, tab.x, tab.y, tab.psi, tab.kappa):
        assert a.dtype == np.float64 and a.flags.c_contiguous
    x, y, psi, kappa = tab.at(p.length / 3)
    np.testing.assert_allclose([x, y], p.position(p.length / 3), atol=0.01)
    assert list(tab.to_frame().columns) == ["s_m", "x_m", "y_m", "psi_rad", "kappa_1pm"]
    with pytest.raises(PlanningError, match="ds_m"):
        p.table(0.0)


def test_sample_and_clamp():
    p = PolynomialPath([0.01, 0.0, 0.0], 0.0, 50.0)
    pts = p.sample(7)
    assert pts.shape == (7, 2)
    np.testing.assert_allclose(pts[[0, -1]], [[0, 0], [50, 25]], atol=1e-9)
    np.testing.assert_allclose(p.position([-5.0, 1e9]), pts[[0, -1]], atol=1e-9)
    assert p.position(np.zeros((3, 4))).shape == (3, 4, 2)
    assert p.tangent_angle(np.zeros((3, 4))).shape == (3, 4)
    with pytest.raises(PlanningError, match="n must"):
        p.sample(1)
    with pytest.raises(PlanningError, match="NaN"):
        p.position(np.nan)


def test_vectorised_speed():
    p = SplinePath.from_waypoints(np.random.default_rng(0).uniform(0, 1000, (30, 2)).cumsum(0))
    s = np.linspace(0, p.length, 100_000)
    p.position(s[:10])  # warm up
    t0 = time.perf_counter()
    p.position(s)
    p.tangent_angle(s)
    p.curvature(s)
    assert time.perf_counter() - t0 < 0.5  # ~30 ms on one core
