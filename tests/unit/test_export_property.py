"""Property tests of the export helpers (formation offsets, routes, format parsing)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from usvswarm.export import ALL, ExportFormat, formation_offsets, offset_route, parse_formats

finite = st.floats(-50.0, 50.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(psi=st.floats(-np.pi, np.pi), n=st.integers(2, 6), seed=st.integers(0, 2**31 - 1))
def test_formation_offsets_recovers_any_rigid_formation(psi, n, seed):
    """Barycentre on a straight path, rigid formation in the path frame: offsets recovered."""
    rng = np.random.default_rng(seed)
    off = rng.uniform(-20, 20, (n, 2))
    off -= off.mean(axis=0)  # offsets about the barycentre sum to zero
    t_hat = np.array([np.cos(psi), np.sin(psi)])
    s = np.linspace(0.0, 200.0, 401)
    path_xy = np.outer(s, t_hat) + [100.0, 50.0]
    bary = np.outer(np.linspace(10.0, 150.0, 60), t_hat) + [100.0, 50.0]
    rot = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
    pos = bary[:, None, :] + (off @ rot.T)[None]
    got = formation_offsets(pos, np.ones(pos.shape[:2], bool), path_xy, np.full(s.size, psi))
    np.testing.assert_allclose(got, off, atol=1e-9)
    # the offset route of each vehicle sits at that vehicle's place in the formation
    route = offset_route(bary[:3], psi, got[0])
    np.testing.assert_allclose(route, pos[:3, 0], atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(w=st.lists(st.tuples(finite, finite), min_size=1, max_size=6),
       psi=st.floats(-10.0, 10.0), a=finite, c=finite)
def test_offset_route_is_rigid(w, psi, a, c):
    w = np.array(w)
    r = offset_route(w, psi, [a, c])
    np.testing.assert_allclose(np.hypot(*(r - w).T), np.hypot(a, c), atol=1e-9)
    # left of the heading for positive cross offset
    cross = -(r - w)[:, 0] * np.sin(psi) + (r - w)[:, 1] * np.cos(psi)
    np.testing.assert_allclose(cross, c, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.sampled_from(list(ExportFormat)), min_size=1, max_size=10),
       st.booleans())
def test_parse_formats_roundtrip(fmts, upper):
    spec = ",".join(f.value.upper() if upper else f.value for f in fmts)
    out = parse_formats(spec)
    assert list(out) == list(dict.fromkeys(fmts))
    assert parse_formats(spec + ",all")[: len(out)] == out
    assert set(parse_formats(spec + ",all")) == set(ALL)
