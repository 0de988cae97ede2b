"""Property tests of planning/paths.py on random waypoint sequences and polynomials."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from usvswarm.planning.paths import PolynomialPath, SplinePath

SETTINGS = settings(max_examples=25, deadline=None)


@st.composite
def waypoint_walks(draw):
    """Random walks of 2-8 steps of 20-200 m with turns up to 150 degrees."""
    n = draw(st.integers(1, 7))
    steps = draw(st.lists(st.floats(20.0, 200.0), min_size=n, max_size=n))
    turns = draw(st.lists(st.floats(-2.6, 2.6), min_size=n, max_size=n))
    head0 = draw(st.floats(-np.pi, np.pi))
    heading = head0 + np.concatenate([[0.0], np.cumsum(turns[1:])])
    d = np.column_stack([np.cos(heading), np.sin(heading)]) * np.asarray(steps)[:, None]
    x0 = draw(st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)))
    return np.vstack([[0.0, 0.0], np.cumsum(d, axis=0)]) + np.asarray(x0)


@SETTINGS
@given(waypoint_walks())
def test_spline_arc_length_property(pts):
    p = SplinePath.from_waypoints(pts)
    h = 1e-3
    s = np.linspace(h, p.length - h, 4001)
    d = (p.position(s + h) - p.position(s - h)) / (2 * h)
    # unit speed; a central difference of a unit-speed curve reads sin(kappa h) / (kappa h)
    # ~ 1 - (kappa h)^2 / 6, not 1, where it turns sharply (hypothesis found a 3.6 cm radius
    # near a waypoint: 1.3e-4 below 1 at h = 1 mm): allowed twice that
    fd = (h * p.curvature(s)) ** 2 / 3
    assert np.all(np.abs(np.hypot(d[:, 0], d[:, 1]) - 1.0) <= 1e-4 + fd)
    np.testing.assert_allclose(p.position([0.0, p.length]), pts[[0, -1]], atol=1e-8)
    np.testing.assert_allclose(p.position(p.knot_s), pts, atol=1e-8)
    # length >= chord polyline length (a curve through the points is never shorter)
    assert p.length >= np.hypot(*np.diff(pts, axis=0).T).sum() * (1 - 1e-12)


@SETTINGS
@given(waypoint_walks())
def test_spline_psi_kappa_continuous_and_consistent(pts):
    p = SplinePath.from_waypoints(pts)
    # sample finely enough to resolve the sharpest turn (kappa ds <= 0.002 rad per sample);
    # random walks with 150 deg turns can give radii of a few decimetres
    k_est = np.max(np.abs(p.curvature(np.linspace(0.0, p.length, 20001))))
    n = int(np.clip(p.length * k_est / 0.002, 8000, 2_000_000)) + 1
    s = np.linspace(0.0, p.length, n)
    ds = s[1] - s[0]
    r, psi, kap = p.frame(s)
    kmax = np.max(np.abs(kap))
    # psi continuous (no 2 pi jumps) and its derivative is the curvature
    assert np.max(np.abs(np.diff(psi))) <= 1.01 * kmax * ds + 1e-9
    np.testing.assert_allclose(np.diff(psi) / ds, 0.5 * (kap[1:] + kap[:-1]), atol=0.02 * kmax + 1e-9)
    # C2: curvature continuous, jumps only by the local change over ds
    dk = np.abs(np.diff(kap))
    assert np.max(dk) < 0.05 * kmax + 1e-9
    # tangent angle agrees with the direction of motion
    d = np.diff(r, axis=0)
    ang = np.arctan2(d[:, 1], d[:, 0])
    mid = 0.5 * (psi[1:] + psi[:-1])
    assert np.max(np.abs((ang - mid + np.pi) % (2 * np.pi) - np.pi)) < 1e-3


@SETTINGS
@given(waypoint_walks(), st.integers(0, 2**32 - 1))
def test_nearest_is_a_global_minimum(pts, seed):
    p = SplinePath.from_waypoints(pts)
    rng = np.random.default_rng(seed)
    lo, hi = pts.min(0) - 50, pts.max(0) + 50
    q = rng.uniform(lo, hi, (60, 2))
    s, off = p.nearest(q)
    assert np.all((s >= 0) & (s <= p.length))
    r = p.position(s)
    np.testing.assert_allclose(np.hypot(*(q - r).T), np.abs(off), rtol=1e-12, atol=1e-9)
    dense = p.sample(20001)
    brute = np.sqrt(((q[:, None, :] - dense[None]) ** 2).sum(-1)).min(1)
    h = p.length / 20000
    # never farther than the densely sampled minimum (up to near-ties between branches)
    assert np.all(np.abs(off) <= brute + 1e-3)
    assert np.all(np.abs(off) >= brute - h)
    # sign: left of the tangent is positive
    psi = p.tangent_angle(s)
    left = -np.sin(psi) * (q[:, 0] - r[:, 0]) + np.cos(psi) * (q[:, 1] - r[:, 1])
    far = np.abs(left) > 1e-6
    assert np.all(np.sign(left[far]) == np.sign(off[far]))


@SETTINGS
@given(
    st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4),
    st.floats(-300.0, 300.0),
    st.floats(10.0, 400.0),
    st.booleans(),
)
def test_polynomial_length_and_offsets(c_unit, x0, span, reverse):
    # moderate slopes over the span: y = 50 m * q((x - x0) / span), q a random cubic
    c = (50.0 * np.poly1d(c_unit)(np.poly1d([1.0 / span, -x0 / span]))).coeffs
    xs, xe = (x0 + span, x0) if reverse else (x0, x0 + span)
    p = PolynomialPath(c, xs, xe)
    dp = np.polyder(c)
    want, _ = quad(lambda x: np.sqrt(1 + np.polyval(dp, x) ** 2), x0, x0 + span, epsabs=1e-12, limit=200)
    assert abs(p.length - want) < 1e-8 * max(1.0, want)
    # points offset along the normal come back with their s and offset
    s0 = np.linspace(0.05, 0.95, 19) * p.length
    r, psi, kap = p.frame(s0)
    # small enough that no other part of the curve is closer (the span bounds the geometry)
    d0 = np.linspace(-1.0, 1.0, 19) * np.minimum(0.02 * span, 0.3 / (np.abs(kap) + 1e-12))
    q = r + d0[:, None] * np.column_stack([-np.sin(psi), np.cos(psi)])
    s, off = p.nearest(q)
    np.testing.assert_allclose(s, s0, atol=1e-6)
    np.testing.assert_allclose(off, d0, atol=1e-6)
