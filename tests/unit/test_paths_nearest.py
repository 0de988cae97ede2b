"""ParametricPath.nearest against a brute-force reference: every path sampled densely in
``s``, the closest sample, then the root of ``(r(s) - p) . t(s)`` bracketed by its
neighbours (brentq). Both path classes, random points near and far (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from usvswarm.planning.paths import PolynomialPath, SplinePath

_N_DENSE = 100_000


def _reference(path, p):
    """(s, signed offset, tie) of the point of ``path`` nearest to ``p`` (2,), by brute force.

    ``tie``: another local minimum of the distance, elsewhere on the path, is within 1e-6 m
    (then only the distance is defined, not which ``s``).
    """
    L = path.length
    s = np.linspace(0.0, L, _N_DENSE + 1)
    d = np.hypot(*(path.position(s) - p).T)
    k = int(np.argmin(d))

    def g(u):
        r = path.position(u)
        psi = path.tangent_angle(u)
        return float((r[0] - p[0]) * np.cos(psi) + (r[1] - p[1]) * np.sin(psi))

    lo, hi = s[max(k - 1, 0)], s[min(k + 1, _N_DENSE)]
    if g(lo) >= 0.0 and k <= 1:
        s_ref = 0.0 if g(0.0) >= 0.0 else brentq(g, 0.0, hi, xtol=1e-14, rtol=1e-15)
    elif g(hi) <= 0.0 and k >= _N_DENSE - 1:
        s_ref = L if g(L) <= 0.0 else brentq(g, lo, L, xtol=1e-14, rtol=1e-15)
    else:
        s_ref = brentq(g, lo, hi, xtol=1e-14, rtol=1e-15)
    r = path.position(s_ref)
    psi = path.tangent_angle(s_ref)
    diff = p - r
    side = np.cos(psi) * diff[1] - np.sin(psi) * diff[0]
    off = np.hypot(*diff) * (-1.0 if side < 0 else 1.0)
    # local minima of the sampled distance away from k
    interior = np.flatnonzero((d[1:-1] <= d[:-2]) & (d[1:-1] <= d[2:])) + 1
    cand = np.concatenate([[0, _N_DENSE], interior])
    gap = np.abs(cand - k)
    if getattr(path, "bc_type", None) == "periodic":
        gap = np.minimum(gap, _N_DENSE - gap)
    far = cand[gap > 50]
    tie = far.size > 0 and float(d[far].min()) < abs(off) + 1e-6
    return s_ref, off, tie


_PATHS = {
    "paper_eq1": PolynomialPath.paper_eq1(),
    "poly_s_curve": PolynomialPath([1e-4, -0.02, 0.5, 3.0], 150.0, -20.0),
    "spline_hairpin": SplinePath.from_waypoints(
        [[0, 0], [40, 10], [60, 50], [20, 70], [-10, 40], [30, 30]]),
    "spline_loop": SplinePath.from_waypoints(
        [[0, 0], [50, 0], [60, 40], [10, 50], [0, 0]], "periodic"),
}


def _check(path, pts):
    s, off = path.nearest(pts)
    L = path.length
    for i, p in enumerate(pts):
        s_ref, off_ref, tie = _reference(path, p)
        assert abs(abs(off[i]) - abs(off_ref)) <= 1e-9, (i, p, s[i], off[i], s_ref, off_ref)
        if not tie:
            ds = abs(s[i] - s_ref)
            if getattr(path, "bc_type", None) == "periodic":
                ds = min(ds, L - ds)
            assert ds <= 1e-6 * max(1.0, abs(off_ref)), (i, p, s[i], s_ref)
            assert abs(off[i] - off_ref) <= 1e-9, (i, p, off[i], off_ref)


@pytest.mark.parametrize("name", sorted(_PATHS))
@settings(max_examples=15, deadline=None)
@given(data=st.data())
def test_nearest_matches_brute_force(name, data):
    path = _PATHS[name]
    xy = path.sample(400)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    margin = 0.5 * float(np.max(hi - lo))
    coord = st.floats(0.0, 1.0, allow_nan=False)
    u = np.array(data.draw(st.lists(st.tuples(coord, coord), min_size=1, max_size=6)))
    pts = (lo - margin) + u * (hi - lo + 2 * margin)
    _check(path, pts)


@settings(max_examples=10, deadline=None)
@given(
    wp=st.lists(st.tuples(st.floats(-200, 200), st.floats(-200, 200)), min_size=3, max_size=7,
                unique=True),
    u=st.lists(st.tuples(st.floats(-0.3, 1.3), st.floats(-0.3, 1.3)), min_size=1, max_size=4),
)
def test_nearest_on_random_splines(wp, u):
    wp = np.asarray(wp)
    seg = np.diff(wp, axis=0)
    if np.min(np.hypot(*seg.T)) < 5.0:
        return  # waypoints this close make cusps; the planner never produces them
    turn = np.sum(seg[:-1] * seg[1:], axis=1) / np.hypot(*seg[:-1].T) / np.hypot(*seg[1:].T)
    if np.min(turn) < -0.98:
        return  # nor does it turn back on itself (a cusp: two nearest points a hair apart)
    path = SplinePath.from_waypoints(wp)
    lo, hi = wp.min(axis=0), wp.max(axis=0)
    _check(path, lo + np.asarray(u) * (hi - lo + 1.0))


def test_nearest_on_points_along_the_path_is_exact():
    path = _PATHS["spline_hairpin"]
    s = np.linspace(0.0, path.length, 301)
    s_back, off = path.nearest(path.position(s))
    assert np.max(np.abs(s_back - s)) < 1e-9
    assert np.max(np.abs(off)) < 1e-9


def test_nearest_across_the_seam_of_a_loop():
    """The nearest point just past s = 0 of a closed loop, seen from near its end: the
    search must not stop at s = length (a KD-tree seed refined in its bracket did)."""
    path = SplinePath.from_waypoints([[0, 0], [50, 0], [50, 50], [0, 50], [0, 0]], "periodic")
    p = np.array([[-46.94126731437577, -47.485337070898055]])
    _check(path, p)


@pytest.mark.parametrize("name", ["poly_s_curve", "spline_hairpin"])
def test_nearest_near_centres_of_curvature(name):
    """Points just inside a centre of curvature, where the distance along the path is
    almost flat (f' = 1 - kappa |offset| -> 0): Newton alone crawls there, so the refinement
    must still converge to the true nearest point."""
    path = _PATHS[name]
    s = np.linspace(0.05, 0.95, 7) * path.length
    r, psi, kap = path.frame(s)
    keep = np.abs(kap) > 1e-3
    s, r, psi, kap = s[keep], r[keep], psi[keep], kap[keep]
    normal = np.stack([-np.sin(psi), np.cos(psi)], axis=1) * np.sign(kap)[:, None]
    for frac in (0.95, 0.99, 0.999):
        _check(path, r + (frac / np.abs(kap))[:, None] * normal)


def test_nearest_of_points_no_distance_reaches_terminates():
    """A point so far that every distance overflows (1e300 m) ends the ring search once
    every cell is scanned (it looped for ever: found by fuzzing, a 1e300 m/s current flung a
    swarm there), with an arc length on the path; a finite point nearby keeps its answer."""
    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [100.0, 30.0], [200.0, 0.0]]))
    pts = np.array([[-1e300, 5.0], [1e300, -1e300], [100.0, 40.0]])
    s, _ = path.nearest(pts)
    assert np.all((s[:2] >= 0.0) & (s[:2] <= path.length))
    assert s[2] == path.nearest(pts[2:])[0][0]
