"""Regression against Singh et al. (2020), Table 1 and Eq. (1).

Table 1 gives the waypoints as image pixels ``(x, y) = (col, row)``, y **down**. Eq. (1) is
printed with y **up** and x = gamma + 238 (gamma in [0, 61]):

    y(x) = -0.000325 x^3 + 0.2637 x^2 - 72.5508 x + 6505.

``numpy.polyfit(col, row, 3)`` gives ``3.2553e-4, -0.26373, 72.5508, -6505.07``: the same
numbers with every sign flipped, i.e. the paper's ``y_Eq1 = -row`` (pixel rows negated, no
offset by the map height). Eq. (1) truncates the cubic coefficient to 3 digits, which moves
y by ~7 px at x = 238, so we compare against the fitted (printed-digit) values, not by
evaluating the printed polynomial.
"""

from __future__ import annotations

import numpy as np
import pytest

from usvswarm.planning.paths import PAPER_TABLE1_PX, PolynomialPath, check_path

RES_M = 3.6
H_PX = 800
EQ1_PIXEL_COEFFS = (3.2553e-4, -0.26373, 72.5508, -6505.07)  # polyfit(col, row), printed digits


def _px():
    return np.asarray(PAPER_TABLE1_PX, dtype=float)


def test_table1_values():
    assert PAPER_TABLE1_PX == ((238, 212), (261, 251), (272, 271), (285, 284), (299, 312))


def test_polyfit_of_table1_gives_eq1_coefficients():
    px = _px()
    c = np.polyfit(px[:, 0], px[:, 1], 3)
    for got, want in zip(c, EQ1_PIXEL_COEFFS):
        digits = len(f"{abs(want):e}".split("e")[0].replace(".", "").rstrip("0"))
        assert float(f"{got:.{digits - 1}e}") == pytest.approx(want, rel=1e-12), (got, want)
    # Eq. (1) as printed (y up) is the negated fit: its rounded coefficients agree in sign
    printed = np.array([-0.000325, 0.2637, -72.5508, 6505.0])
    np.testing.assert_allclose(-c, printed, rtol=2e-3)


def test_paper_eq1_path_in_map_metres():
    path = PolynomialPath.paper_eq1(resolution_m=RES_M, map_height_px=H_PX)
    check_path(path)
    px = _px()
    xy = np.column_stack([(px[:, 0] + 0.5) * RES_M, (H_PX - px[:, 1] - 0.5) * RES_M])
    # travelled from the start's x to the goal's x (gamma in [0, 61] px)
    assert path.x_start == pytest.approx(xy[0, 0]) and path.x_end == pytest.approx(xy[-1, 0])
    assert path.x_end - path.x_start == pytest.approx(61 * RES_M)
    # same polynomial as the pixel fit, mapped affinely to metres
    c_px = np.polyfit(px[:, 0], px[:, 1], 3)
    x = np.linspace(path.x_start, path.x_end, 50)
    y_from_px = (H_PX - np.polyval(c_px, x / RES_M - 0.5) - 0.5) * RES_M
    np.testing.assert_allclose(path.y(x), y_from_px, atol=1e-6)
    # it passes the waypoints within the fit residual (perpendicular <= vertical distance)
    resid_m = np.abs(path.y(xy[:, 0]) - xy[:, 1])
    np.testing.assert_allclose(resid_m / RES_M, [0.1916, 1.8617, 3.2723, 2.0924, 0.4903], atol=1e-4)
    _, off = path.nearest(xy)
    assert np.all(np.abs(off) <= resid_m + 1e-9)
    assert np.all(np.abs(off) >= 0.35 * resid_m)  # slope ~ -1.6: perpendicular ~ 0.5 vertical
    # heading south-east (rows grow downwards = south), about 420 m long
    assert path.length == pytest.approx(421.9, abs=0.1)
    psi = path.tangent_angle(np.linspace(0, path.length, 200))
    assert np.all((psi < 0) & (psi > -np.pi / 2))
