"""Property tests of the interaction kernels (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from usvswarm.guidance import NeighbourMethod, SwarmParams, interaction_sum, swarm_velocity

SW = SwarmParams()
coord = st.floats(min_value=-300.0, max_value=300.0, allow_nan=False, allow_infinity=False)


def swarms(max_n=60):
    return st.integers(1, max_n).flatmap(lambda n: arrays(np.float64, (n, 2), elements=coord))


def snapped(pos):
    """Quantise to 1 cm and duplicate some vehicles so coincident pairs occur."""
    p = np.round(pos, 2)
    if p.shape[0] > 3:
        p[-1] = p[0]
    return p


@settings(max_examples=60, deadline=None)
@given(swarms())
def test_sum_of_interactions_is_zero(pos):
    """g is odd: sum_i S_i = 0 before saturation (all vehicles active)."""
    pos = snapped(pos)
    for method in (NeighbourMethod.ALL_PAIRS, NeighbourMethod.CELL_LIST):
        s = interaction_sum(pos, method=method)
        scale = 1.0 + np.abs(s).sum()
        assert np.all(np.abs(s.sum(axis=0)) <= 1e-12 * scale)


@settings(max_examples=60, deadline=None)
@given(swarms(), st.floats(0.01, 5.0))
def test_saturated_term_below_k_sat(pos, k_sat):
    us = swarm_velocity(snapped(pos), SwarmParams(k_sat=k_sat))
    assert np.all(np.isfinite(us))
    assert np.all(np.hypot(us[:, 0], us[:, 1]) < k_sat)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 400), st.floats(20.0, 2000.0), st.integers(0, 2**32 - 1),
       st.floats(0.0, 0.3))
def test_cell_list_equals_all_pairs(n, side_m, seed, lost_fraction):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, side_m, (n, 2))
    if n > 2:
        pos[1] = pos[0]  # a coincident pair
    active = rng.random(n) >= lost_fraction
    a = interaction_sum(pos, SW, active, NeighbourMethod.ALL_PAIRS)
    b = interaction_sum(pos, SW, active, NeighbourMethod.CELL_LIST)
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 300), st.floats(20.0, 1500.0), st.integers(0, 2**32 - 1),
       st.floats(0.0, 0.3), st.floats(0.1, 8.0), st.integers(0, 3))
def test_verlet_equals_cell_list_along_a_trajectory(n, side_m, seed, lost_fraction, skin_m,
                                                    n_coincident):
    """A Verlet list kept across steps gives the cell list's S_i at every step (1e-12): random
    swarms moving by random steps (some beyond skin/2, forcing rebuilds), vehicles lost on the
    way, coincident vehicles."""
    from usvswarm.guidance import VerletList

    rng = np.random.default_rng(seed)
    params = SwarmParams(visibility_m=float(rng.choice([12.0, 30.0, 60.0])), verlet_skin_m=skin_m)
    pos = rng.uniform(0.0, side_m, (n, 2))
    active = np.ones(n, bool)
    verlet = VerletList(n, params)
    for step in range(12):
        if step == 4:
            active &= rng.random(n) >= lost_fraction  # losses on the way
        for c in range(min(n_coincident, n - 1)):
            pos[c + 1] = pos[0]  # coincident with vehicle 0
        a = interaction_sum(pos, params, active, NeighbourMethod.CELL_LIST)
        b = verlet.interaction_sum(pos, active)
        # 1e-12, relative to |S| where it exceeds 1 (packed swarms sum terms of beta/eps = 24)
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * max(1.0, np.abs(a).max()))
        scale = rng.choice([0.05, 0.2, 0.6]) * skin_m  # per-axis step: often below skin/2
        pos = pos + rng.normal(0.0, scale, pos.shape)
    assert verlet.stats["steps"] == 12 and verlet.stats["builds"] >= 1


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 200), st.floats(20.0, 600.0), st.integers(0, 2**32 - 1), st.floats(0.0, 0.3))
def test_verlet_one_off_equals_all_pairs(n, side_m, seed, lost_fraction):
    rng = np.random.default_rng(seed)
    pos = np.round(rng.uniform(0.0, side_m, (n, 2)), 1)  # coarse grid: coincident pairs happen
    active = rng.random(n) >= lost_fraction
    a = interaction_sum(pos, SW, active, NeighbourMethod.ALL_PAIRS)
    b = interaction_sum(pos, SW, active, NeighbourMethod.VERLET)
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * max(1.0, np.abs(a).max()))
