"""Cost model: safety mask, ground speed of the current triangle, move costs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usvswarm.errors import PlanningError
from usvswarm.maps.grid import GridMap
from usvswarm.planning.cost import (
    MOVES_RC,
    ground_speed,
    move_costs,
    move_directions_en,
    move_lengths_m,
    traversable_mask,
)


def test_safety_mask_uses_cell_centre_edt_with_ge():
    land = np.zeros((1, 30), bool)
    land[0, 0] = True
    g = GridMap(land, resolution_m=3.6)
    m = traversable_mask(g, safety_m=72.0)  # 72 m = 20 px at 3.6 m
    assert not m[0, :20].any()
    assert m[0, 20:].all()  # exactly 20 px = 72 m away is admissible (>=)
    assert traversable_mask(g, 0.0).tolist() == (~land).tolist()


def test_safety_mask_is_euclidean_not_chebyshev():
    land = np.zeros((30, 30), bool)
    land[0, 0] = True
    m = traversable_mask(GridMap(land, 1.0), safety_m=10.0)
    assert not m[7, 7]  # hypot 9.9 < 10
    assert m[8, 6]  # hypot 10.0
    assert m[0, 10] and not m[0, 9]


def test_safety_mask_no_land_and_bad_values():
    g = GridMap(np.zeros((4, 4), bool), 1.0)
    assert traversable_mask(g, 1e6).all()
    for bad in (-1.0, np.nan, np.inf):
        with pytest.raises(PlanningError, match="safety"):
            traversable_mask(g, bad)


def test_moves_frame_convention():
    d = move_directions_en()
    # MOVES_RC[2] is row - 1 = north, MOVES_RC[0] is col + 1 = east
    assert MOVES_RC[0].tolist() == [0, 1] and d[0].tolist() == [1.0, 0.0]
    assert MOVES_RC[2].tolist() == [-1, 0] and d[2].tolist() == [0.0, 1.0]
    assert np.allclose(np.hypot(d[:, 0], d[:, 1]), 1.0)
    assert move_lengths_m(2.0)[1] == pytest.approx(2.0 * math.sqrt(2))


def test_ground_speed_analytic():
    v = 1.0
    assert ground_speed([1.0, 0.0], [0.4, 0.0], v) == pytest.approx(1.4)  # following
    assert ground_speed([-1.0, 0.0], [0.4, 0.0], v) == pytest.approx(0.6)  # head current
    assert ground_speed([0.0, 1.0], [0.6, 0.0], v) == pytest.approx(0.8)  # crab angle
    # stronger than the boat: upstream impossible, downstream possible
    assert np.isnan(ground_speed([-1.0, 0.0], [1.5, 0.0], v))
    assert ground_speed([1.0, 0.0], [1.5, 0.0], v) == pytest.approx(2.5)
    assert np.isnan(ground_speed([0.0, 1.0], [1.5, 0.0], v))  # imaginary root
    assert np.isnan(ground_speed([-1.0, 0.0], [1.0, 0.0], v))  # Vg = 0


@settings(max_examples=60, deadline=None)
@given(st.floats(0, 2 * math.pi), st.floats(0, 0.99), st.floats(0, 2 * math.pi), st.floats(0.1, 5))
def test_ground_speed_closes_the_current_triangle(th_d, frac, th_c, v):
    # heading through water h with |h| = V such that h + c is parallel to d with speed Vg
    d = np.array([math.cos(th_d), math.sin(th_d)])
    c = frac * v * np.array([math.cos(th_c), math.sin(th_c)])
    vg = float(ground_speed(d, c, v))
    assert vg > 0
    h = vg * d - c
    assert np.hypot(*h) == pytest.approx(v, rel=1e-9)
    assert v - np.hypot(*c) - 1e-9 <= vg <= v + np.hypot(*c) + 1e-9


def test_move_costs():
    assert move_costs(3.0).tolist() == move_lengths_m(3.0).tolist()
    c = move_costs(3.0, (0.5, 0.0), 1.0)
    assert c[0] == pytest.approx(3.0 / 1.5) and c[4] == pytest.approx(3.0 / 0.5)
    c = move_costs(3.0, (2.0, 0.0), 1.0)
    assert np.isinf(c[4]) and np.isfinite(c[0])
    with pytest.raises(PlanningError):
        move_costs(3.0, (0.5, 0.0), None)
