"""The paper's smoothed path, Eq. (1): a polynomial ``y(x)`` through the Table 1 waypoints."""

from __future__ import annotations

import numpy as np

from usvswarm.errors import PlanningError
from usvswarm.planning.arclength import (
    _ArcLengthPath,
    _as_points,
    _cumulative_arclength,
    _hermite,
    _positive,
)

__all__ = ["PAPER_TABLE1_PX", "PolynomialPath"]

#: Table 1 of Singh et al. (2020): start, WP1, WP2, WP3, goal as image pixels (col, row),
#: row 0 at the top (north) of the 800 x 800 px, 3.6 m/px Portsmouth map.
PAPER_TABLE1_PX: tuple[tuple[int, int], ...] = (
    (238, 212),
    (261, 251),
    (272, 271),
    (285, 284),
    (299, 312),
)


# ---------------------------------------------------------------------------------------
# Paper polynomial, Eq. (1)
# ---------------------------------------------------------------------------------------
class PolynomialPath(_ArcLengthPath):
    """The paper's smoothed path, Eq. (1): ``y = p(x)`` travelled from ``x_start`` to ``x_end``.

    ``coeffs`` are highest power first (``numpy.polyfit`` order) in map metres. The arc
    length ``s(x) = int sqrt(1 + p'^2) dx`` is integrated by Gauss-Legendre on a fine table
    and inverted by a cubic Hermite interpolant with the exact slope ``dx/ds``; tangent and
    curvature are analytic, ``kappa = +-p'' / (1 + p'^2)^1.5`` (sign of the travel direction).

    >>> p = PolynomialPath([1.0, 0.0], 0.0, 3.0)   # y = x
    >>> round(p.length, 12) == round(3 * 2 ** 0.5, 12), round(float(p.tangent_angle(1.0)), 12)
    (True, 0.785398163397)
    """

    _N_TABLE = 2048

    def __init__(self, coeffs, x_start: float, x_end: float):
        c = np.atleast_1d(np.asarray(coeffs, dtype=np.float64))
        if c.ndim != 1 or c.size < 1 or not np.isfinite(c).all():
            raise PlanningError(f"coeffs must be a finite 1-D sequence, got {coeffs!r}")
        x0, x1 = float(x_start), float(x_end)
        if not (np.isfinite(x0) and np.isfinite(x1)) or x0 == x1:
            raise PlanningError(f"x_start and x_end must be finite and differ, got {x_start!r}, {x_end!r}")
        self.coeffs = c
        self.x_start = x0
        self.x_end = x1
        self._sgn = 1.0 if x1 > x0 else -1.0
        self._p = np.poly1d(c)
        self._dp = self._p.deriv(1)
        self._ddp = self._p.deriv(2)
        # u = sgn * (x - x_start) increases with s
        u_span = abs(x1 - x0)
        u_nodes = np.linspace(0.0, u_span, self._N_TABLE + 1)
        s_nodes = _cumulative_arclength(self._speed_u, u_nodes)
        self._length = float(s_nodes[-1])
        self._u_of_s = _hermite(s_nodes, u_nodes, 1.0 / self._speed_u(u_nodes))
        self._u_span = u_span
        self._s_ref = s_nodes
        d1 = self._d1(u_nodes)
        self._psi_ref = np.unwrap(np.arctan2(d1[:, 1], d1[:, 0]))

    @classmethod
    def fit(cls, points, degree: int = 3) -> PolynomialPath:
        """Least-squares ``y(x)`` of ``degree`` through ``points`` (M, 2), first to last x.

        The x values must be strictly monotone (a polynomial y(x) cannot turn back in x;
        use :class:`SplinePath` for such paths).
        """
        pts = _as_points(points)
        if isinstance(degree, bool) or int(degree) != degree or degree < 1:
            raise PlanningError(f"degree must be an integer >= 1, got {degree!r}")
        degree = int(degree)
        if pts.shape[0] < degree + 1:
            raise PlanningError(f"degree {degree} needs >= {degree + 1} points, got {pts.shape[0]}")
        dx = np.diff(pts[:, 0])
        if not (np.all(dx > 0) or np.all(dx < 0)):
            raise PlanningError(
                f"x of the points must be strictly monotone for a polynomial y(x), got {pts[:, 0].tolist()}"
            )
        coeffs = np.polyfit(pts[:, 0], pts[:, 1], degree)
        return cls(coeffs, pts[0, 0], pts[-1, 0])

    @classmethod
    def paper_eq1(cls, resolution_m: float = 3.6, map_height_px: int = 800) -> PolynomialPath:
        """Eq. (1) of Singh et al. (2020): the cubic through Table 1, in map metres.

        Pixel (col, row) -> cell centre ``x = (col + 0.5) res``, ``y = (H - row - 0.5) res``;
        the path runs from the start's x to the goal's x (gamma in [0, 61] px).
        """
        res = _positive(resolution_m, "resolution_m")
        if isinstance(map_height_px, bool) or int(map_height_px) != map_height_px or map_height_px < 1:
            raise PlanningError(f"map_height_px must be a positive integer, got {map_height_px!r}")
        px = np.asarray(PAPER_TABLE1_PX, dtype=np.float64)
        xy = np.column_stack([(px[:, 0] + 0.5) * res, (map_height_px - px[:, 1] - 0.5) * res])
        return cls.fit(xy, degree=3)

    def y(self, x) -> np.ndarray:
        """p(x) (m) for any x (not clamped)."""
        return self._p(np.asarray(x, float))

    def _x(self, u):
        return self.x_start + self._sgn * u

    def _speed_u(self, u):
        return np.sqrt(1.0 + self._dp(self._x(u)) ** 2)

    def _d1(self, u):
        x = self._x(u)
        return np.column_stack([np.full(np.shape(x), self._sgn), self._sgn * self._dp(x)])

    def _geometry(self, s):
        u = np.clip(self._u_of_s(s), 0.0, self._u_span)
        x = self._x(u)
        r = np.column_stack([x, self._p(x)])
        d1 = np.column_stack([np.full(x.shape, self._sgn), self._sgn * self._dp(x)])
        d2 = np.column_stack([np.zeros(x.shape), self._ddp(x)])
        return r, d1, d2

    def __repr__(self) -> str:
        return (f"PolynomialPath(coeffs={self.coeffs.tolist()!r}, x_start={self.x_start!r}, "
                f"x_end={self.x_end!r}, length_m={self._length:.3f})")

