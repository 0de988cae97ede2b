"""Current fields: conventions, bilinear sampling, validation, conformance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usvswarm.environment import (
    CurrentField,
    GridCurrent,
    UniformCurrent,
    check_current_field,
    direction_to_vector,
    vector_to_direction,
)
from usvswarm.errors import ScenarioError


@pytest.mark.parametrize(
    "direction_deg, expected",
    [(0.0, (0.0, 1.0)), (90.0, (1.0, 0.0)), (180.0, (0.0, -1.0)), (270.0, (-1.0, 0.0)),
     (45.0, (math.sqrt(0.5), math.sqrt(0.5)))],
)
def test_oceanographic_convention(direction_deg, expected):
    """Direction = where the water flows TO, degrees clockwise from north."""
    c = UniformCurrent.from_speed_direction(1.0, direction_deg)
    np.testing.assert_allclose(c.vector, expected, atol=1e-12)
    assert math.isclose(c.speed_mps, 1.0)
    assert math.isclose(c.direction_deg % 360.0, direction_deg % 360.0, abs_tol=1e-9)


@settings(max_examples=50, deadline=None)
@given(speed=st.floats(0.01, 5.0), direction=st.floats(0.0, 359.99))
def test_direction_round_trip(speed, direction):
    e, n = direction_to_vector(speed, direction)
    s, d = vector_to_direction(e, n)
    assert math.isclose(s, speed, rel_tol=1e-12)
    assert abs(((d - direction) + 180.0) % 360.0 - 180.0) < 1e-9


def test_uniform_at_and_validation():
    c = UniformCurrent(0.2, -0.1)
    out = c.at(np.zeros((5, 2)))
    assert out.shape == (5, 2) and np.all(out == [0.2, -0.1])
    assert c.at([1.0, 2.0]).shape == (1, 2)
    assert isinstance(c, CurrentField)
    with pytest.raises(ScenarioError, match="east_mps"):
        UniformCurrent(float("nan"), 0.0)
    with pytest.raises(ScenarioError, match="speed_mps"):
        UniformCurrent.from_speed_direction(-1.0, 0.0)
    with pytest.raises(ScenarioError, match=r"\(M, 2\)"):
        c.at(np.zeros((3, 3)))
    assert UniformCurrent().vector.tolist() == [0.0, 0.0]


def _cell_centres(h, w, res):
    cols, rows = np.meshgrid(np.arange(w), np.arange(h))
    return (cols + 0.5) * res, (h - rows - 0.5) * res


def test_grid_reproduces_values_at_cell_centres_and_orientation():
    h, w, res = 4, 5, 10.0
    rng = np.random.default_rng(1)
    u = rng.normal(size=(h, w))
    v = rng.normal(size=(h, w))
    g = GridCurrent(u, v, res)
    x, y = _cell_centres(h, w, res)
    out = g.at(np.column_stack([x.ravel(), y.ravel()]))
    np.testing.assert_allclose(out[:, 0], u.ravel(), atol=1e-12)
    np.testing.assert_allclose(out[:, 1], v.ravel(), atol=1e-12)
    # row 0 is north: a point near the top edge samples row 0
    assert math.isclose(g.at([[5.0, h * res - 5.0]])[0, 0], u[0, 0])


@settings(max_examples=30, deadline=None)
@given(a=st.floats(-1, 1), b=st.floats(-1, 1), c=st.floats(-1, 1),
       px=st.floats(5.0, 45.0), py=st.floats(5.0, 35.0))
def test_bilinear_is_exact_for_linear_fields(a, b, c, px, py):
    """Property: a field linear in (x, y) is reproduced exactly inside the centre hull."""
    h, w, res = 4, 5, 10.0
    x, y = _cell_centres(h, w, res)
    g = GridCurrent(a + b * x + c * y, c - a * x + b * y, res)
    out = g.at([[px, py]])[0]
    assert math.isclose(out[0], a + b * px + c * py, abs_tol=1e-9)
    assert math.isclose(out[1], c - a * px + b * py, abs_tol=1e-9)


def test_grid_edge_clamp_and_nan_as_zero():
    u = np.array([[1.0, 2.0], [3.0, np.nan]])
    g = GridCurrent(u, np.zeros((2, 2)), 1.0)
    # far outside: nearest edge value (constant extrapolation)
    assert g.at([[-100.0, 100.0]])[0, 0] == 1.0
    assert g.at([[100.0, 100.0]])[0, 0] == 2.0
    assert g.at([[-100.0, -100.0]])[0, 0] == 3.0
    assert g.at([[100.0, -100.0]])[0, 0] == 0.0  # NaN (land) counts as 0 m/s
    assert np.isfinite(g.at(np.random.default_rng(0).uniform(-1, 3, (50, 2)))).all()
    assert g.max_speed_mps == 3.0


def test_grid_validation():
    with pytest.raises(ScenarioError, match="equal shape"):
        GridCurrent(np.zeros((2, 2)), np.zeros((2, 3)), 1.0)
    with pytest.raises(ScenarioError, match="resolution_m"):
        GridCurrent(np.zeros((2, 2)), np.zeros((2, 2)), -3.0)
    with pytest.raises(ScenarioError, match="infinite"):
        GridCurrent(np.full((2, 2), np.inf), np.zeros((2, 2)), 1.0)

    class FakeGrid:
        land = np.zeros((3, 3), bool)
        resolution_m = 3.6

    g = GridCurrent.on_grid(np.ones((3, 3)), np.zeros((3, 3)), FakeGrid())
    assert g.resolution_m == 3.6 and g.shape == (3, 3)
    with pytest.raises(ScenarioError, match="map shape"):
        GridCurrent.on_grid(np.ones((2, 3)), np.zeros((2, 3)), FakeGrid())


@pytest.mark.parametrize(
    "field",
    [UniformCurrent(0.3, 0.1),
     GridCurrent(np.random.default_rng(2).normal(size=(20, 30)) * 0.2,
                 np.random.default_rng(3).normal(size=(20, 30)) * 0.2, 50.0)],
)
def test_conformance(field):
    out = check_current_field(field)
    assert out["max_speed_mps"] >= 0.0


def test_conformance_catches_a_bad_field():
    class Bad:
        def at(self, points):
            return np.zeros((len(points), 3))

    with pytest.raises(ScenarioError, match="shape"):
        check_current_field(Bad())
