"""Reference paths for the online guidance: arc-length parametrised curves in map metres.

Every path is a curve ``r(s)`` in the map frame (x east, y north, metres) parametrised by
arc length ``s`` in ``[0, length]`` (values outside are clamped). It offers the
Serret-Frenet quantities the virtual-target guidance needs (paper Eq. 8-10): the tangent
angle ``psi_f(s)`` (rad, east = 0, counter-clockwise, unwrapped so it is continuous along
``s``) and the signed curvature ``c_c(s)`` (1/m, left turn positive).

Two implementations:

* :class:`PolynomialPath` -- the paper's smoothed path, Eq. (1): a cubic ``y(x)`` fitted to
  the Table 1 waypoints, travelled from ``x_start`` to ``x_end``.
* :class:`SplinePath` -- a C2 cubic spline through any waypoint sequence (also paths that
  turn back in ``x`` and loops), re-parametrised by arc length.

:func:`smooth_path` fits a :class:`SplinePath` to pruned A* waypoints and inserts points of
the A* cell path until the smoothed curve keeps the safety distance from land
(:func:`path_clearance_m`). :meth:`ParametricPath.table` gives a :class:`PathTable`, the
uniform-in-``s`` arrays the numba guidance kernel interpolates linearly.

>>> import numpy as np
>>> p = SplinePath.from_waypoints(np.array([[0.0, 0.0], [30.0, 40.0]]))
>>> round(p.length, 9), p.position(25.0).round(9).tolist(), float(p.curvature(10.0))
(50.0, [15.0, 20.0], 0.0)
"""

from __future__ import annotations

import math
import warnings
from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from usvswarm.errors import PlanningError

if TYPE_CHECKING:  # pragma: no cover
    from usvswarm.maps.grid import GridMap

__all__ = [
    "PAPER_TABLE1_PX",
    "ParametricPath",
    "PathTable",
    "PolynomialPath",
    "SplinePath",
    "check_path",
    "path_clearance_m",
    "smooth_path",
]

#: Table 1 of Singh et al. (2020): start, WP1, WP2, WP3, goal as image pixels (col, row),
#: row 0 at the top (north) of the 800 x 800 px, 3.6 m/px Portsmouth map.
PAPER_TABLE1_PX: tuple[tuple[int, int], ...] = (
    (238, 212),
    (261, 251),
    (272, 271),
    (285, 284),
    (299, 312),
)

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)  # 8-point Gauss-Legendre on [-1, 1]


# ---------------------------------------------------------------------------------------
# Table for the numba kernels
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PathTable:
    """Uniform-in-``s`` samples of a path for numba kernels (linear interpolation).

    ``s[i] = i * ds_m`` from 0 to the path length (last sample exactly at the length);
    ``x``, ``y`` in metres, ``psi`` tangent angle (rad, unwrapped), ``kappa`` curvature
    (1/m, left positive). All are contiguous float64 arrays of one length ``n >= 2``.
    """

    ds_m: float
    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    kappa: np.ndarray

    def __post_init__(self):
        n = None
        for name in ("s", "x", "y", "psi", "kappa"):
            arr = np.ascontiguousarray(np.asarray(getattr(self, name), dtype=np.float64))
            if arr.ndim != 1 or arr.size < 2:
                raise PlanningError(f"PathTable.{name} must be 1-D with >= 2 samples, got shape {arr.shape}")
            if n is not None and arr.size != n:
                raise PlanningError(f"PathTable.{name} has {arr.size} samples, expected {n}")
            n = arr.size
            object.__setattr__(self, name, arr)
        ds = float(self.ds_m)
        if not np.isfinite(ds) or ds <= 0:
            raise PlanningError(f"PathTable.ds_m must be positive, got {self.ds_m!r}")
        object.__setattr__(self, "ds_m", ds)

    @property
    def length(self) -> float:
        """Path length (m), the last ``s`` sample."""
        return float(self.s[-1])

    def __len__(self) -> int:
        return self.s.size

    def at(self, s):
        """Linear interpolation ``(x, y, psi, kappa)`` at arc length(s) ``s`` (m), clamped."""
        s = np.clip(np.asarray(s, float), 0.0, self.length)
        return tuple(np.interp(s, self.s, a) for a in (self.x, self.y, self.psi, self.kappa))

    def to_frame(self):
        """pandas DataFrame with the ``path.csv`` columns s_m, x_m, y_m, psi_rad, kappa_1pm."""
        import pandas as pd

        return pd.DataFrame(
            {"s_m": self.s, "x_m": self.x, "y_m": self.y, "psi_rad": self.psi, "kappa_1pm": self.kappa}
        )


# ---------------------------------------------------------------------------------------
# Protocol and shared machinery
# ---------------------------------------------------------------------------------------
@runtime_checkable
class ParametricPath(Protocol):
    """What the guidance needs from a reference path (all lengths in metres)."""

    @property
    def length(self) -> float:
        """Total arc length (m)."""
        ...

    def position(self, s) -> np.ndarray:
        """Point(s) ``(..., 2)`` at arc length ``s`` (m), clamped to ``[0, length]``."""
        ...

    def tangent_angle(self, s) -> np.ndarray:
        """psi_f(s) (rad), continuous along ``s``."""
        ...

    def curvature(self, s) -> np.ndarray:
        """c_c(s) (1/m), left turn positive."""
        ...

    def nearest(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Closest arc length ``s`` (M,) and signed offset (M,) (m, left positive)."""
        ...

    def sample(self, n: int) -> np.ndarray:
        """``n`` points ``(n, 2)`` uniformly spaced in ``s``."""
        ...

    def table(self, ds_m: float = 0.5) -> PathTable:
        """Uniform-in-``s`` table for numba kernels."""
        ...


def _hermite(xk, yk, dk):
    from scipy.interpolate import CubicHermiteSpline

    return CubicHermiteSpline(xk, yk, dk)


class _ArcLengthPath(ABC):
    """Shared implementation: subclasses give the curve in an internal parameter ``u``.

    Subclasses implement :meth:`_geometry` returning ``r(u)``, ``r'(u)``, ``r''(u)`` at the
    parameter values of arc lengths ``s`` (``u`` increasing with ``s``), and set
    ``self._length`` and the unwrap reference ``self._s_ref`` / ``self._psi_ref`` (fine
    enough that psi changes by much less than pi between nodes).
    """

    _length: float
    _s_ref: np.ndarray
    _psi_ref: np.ndarray

    @abstractmethod
    def _geometry(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(r, r', r'') each (n, 2) at clamped flat arc lengths ``s``."""

    # -- public API ----------------------------------------------------------------------
    @property
    def length(self) -> float:
        """Total arc length (m)."""
        return self._length

    def _clamp(self, s) -> tuple[np.ndarray, tuple[int, ...]]:
        s = np.asarray(s, dtype=np.float64)
        if np.isnan(s).any():
            raise PlanningError("arc length s contains NaN")
        return np.clip(s.ravel(), 0.0, self._length), s.shape

    def position(self, s) -> np.ndarray:
        """r(s) as ``(..., 2)`` metres; ``s`` (m) clamped to ``[0, length]``."""
        flat, shape = self._clamp(s)
        r, _, _ = self._geometry(flat)
        return r.reshape(shape + (2,))

    def tangent_angle(self, s) -> np.ndarray:
        """psi_f(s) = atan2(y', x') (rad), unwrapped so it is continuous along ``s``."""
        flat, shape = self._clamp(s)
        _, d1, _ = self._geometry(flat)
        return self._unwrapped(flat, d1).reshape(shape)

    def curvature(self, s) -> np.ndarray:
        """c_c(s) = (x'y'' - y'x'') / |r'|^3 (1/m), left turn positive."""
        flat, shape = self._clamp(s)
        _, d1, d2 = self._geometry(flat)
        return _curv(d1, d2).reshape(shape)

    def frame(self, s):
        """(position (..., 2), psi (...), kappa (...)) in one evaluation."""
        flat, shape = self._clamp(s)
        r, d1, d2 = self._geometry(flat)
        return (r.reshape(shape + (2,)), self._unwrapped(flat, d1).reshape(shape),
                _curv(d1, d2).reshape(shape))

    def sample(self, n: int) -> np.ndarray:
        """``n >= 2`` points ``(n, 2)`` at uniform arc length from 0 to ``length``."""
        n = _as_count(n, "n")
        return self.position(np.linspace(0.0, self._length, n))

    def table(self, ds_m: float = 0.5) -> PathTable:
        """Uniform table with step ``<= ds_m`` (m), adjusted so the last sample is at ``length``."""
        ds_m = _positive(ds_m, "ds_m")
        n_int = max(1, int(math.ceil(self._length / ds_m - 1e-9)))
        s = np.linspace(0.0, self._length, n_int + 1)
        s[-1] = self._length
        r, psi, kappa = self.frame(s)
        return PathTable(self._length / n_int, s, r[:, 0].copy(), r[:, 1].copy(), psi, kappa)

    def nearest(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Closest point of the path to each of ``points`` (M, 2).

        Returns ``s`` (M,) in metres and the signed offset (M,) in metres: the distance to
        ``r(s)``, positive when the point is left of the direction of travel. A KD-tree on a
        dense polyline gives candidates, which are projected on their polyline segments and
        refined by bracketed Newton on ``(r(s) - p) . t(s) = 0``; exact (to rounding) on
        straight lines and circles.
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim == 1 and pts.shape == (2,):
            pts = pts[None, :]
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise PlanningError(f"points must have shape (M, 2), got {pts.shape}")
        if not np.isfinite(pts).all():
            raise PlanningError("points contain non-finite values")
        m = pts.shape[0]
        if m == 0:
            return np.empty(0), np.empty(0)
        s_c, p_c, h, tree = self._coarse
        k = min(3, s_c.size)
        _, idx = tree.query(pts, k=k)
        idx = np.asarray(idx).reshape(m, k)
        best_s = np.zeros(m)
        best_d2 = np.full(m, np.inf)
        last = s_c.size - 1
        for j in range(k):  # k <= 3 candidate vertices, vectorised over the M points
            i = idx[:, j]
            for a, b in ((np.maximum(i - 1, 0), i), (i, np.minimum(i + 1, last))):
                pa, pb = p_c[a], p_c[b]
                seg = pb - pa
                L2 = np.einsum("ij,ij->i", seg, seg)
                safe = np.where(L2 > 0, L2, 1.0)
                w = np.clip(np.einsum("ij,ij->i", pts - pa, seg) / safe, 0.0, 1.0)
                q = pa + w[:, None] * seg
                d2 = np.einsum("ij,ij->i", pts - q, pts - q)
                better = d2 < best_d2
                best_s = np.where(better, s_c[a] + w * (s_c[b] - s_c[a]), best_s)
                best_d2 = np.where(better, d2, best_d2)
        best_s = self._refine(pts, best_s, h)
        r, d1, _ = self._geometry(best_s)
        diff = pts - r
        cross = d1[:, 0] * diff[:, 1] - d1[:, 1] * diff[:, 0]
        sign = np.where(cross < 0, -1.0, 1.0)
        return best_s, sign * np.hypot(diff[:, 0], diff[:, 1])

    # -- helpers -------------------------------------------------------------------------
    def _unwrapped(self, s: np.ndarray, d1: np.ndarray) -> np.ndarray:
        raw = np.arctan2(d1[:, 1], d1[:, 0])
        ref = np.interp(s, self._s_ref, self._psi_ref)
        return ref + ((raw - ref + np.pi) % (2.0 * np.pi) - np.pi)

    @cached_property
    def _coarse(self):
        """Dense polyline (s, points, spacing, KD-tree) for :meth:`nearest`."""
        from scipy.spatial import cKDTree

        probe = np.linspace(0.0, self._length, 4097)
        kmax = float(np.max(np.abs(self.curvature(probe))))
        h = self._length / 512.0
        if kmax > 0:
            h = min(h, 0.1 / kmax)
        n = int(min(max(math.ceil(self._length / h), 64), 200_000))
        s_c = np.linspace(0.0, self._length, n + 1)
        p_c = self.position(s_c)
        return s_c, p_c, self._length / n, cKDTree(p_c)

    def _refine(self, pts: np.ndarray, s: np.ndarray, h: float, iters: int = 8) -> np.ndarray:
        """Bracketed Newton on f(s) = (r(s) - p) . t(s); f'(s) = 1 + kappa (r - p) . n."""
        lo = np.maximum(s - 2.0 * h, 0.0)
        hi = np.minimum(s + 2.0 * h, self._length)
        for _ in range(iters):
            r, d1, d2 = self._geometry(s)
            sp = np.hypot(d1[:, 0], d1[:, 1])
            t = d1 / sp[:, None]
            kap = _curv(d1, d2)
            diff = r - pts
            f = np.einsum("ij,ij->i", diff, t)
            fp = 1.0 + kap * (t[:, 0] * diff[:, 1] - t[:, 1] * diff[:, 0])
            step = np.where(fp > 0.1, f / np.where(fp > 0.1, fp, 1.0), f)
            s_new = np.clip(s - step, lo, hi)
            if np.all(np.abs(s_new - s) <= 1e-13 * max(1.0, self._length)):
                return s_new
            s = s_new
        return s


def _curv(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    sp2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
    return (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / (sp2 * np.sqrt(sp2))


def _positive(v, name: str) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise PlanningError(f"{name} must be a positive number, got {v!r}") from None
    if not np.isfinite(f) or f <= 0:
        raise PlanningError(f"{name} must be a positive number, got {v!r}")
    return f


def _as_count(n, name: str) -> int:
    try:
        ok = not isinstance(n, bool) and int(n) == n and int(n) >= 2
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise PlanningError(f"{name} must be an integer >= 2, got {n!r}")
    return int(n)


def _as_points(points, name: str = "points", min_count: int = 2) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise PlanningError(f"{name} must have shape (M, 2), got {pts.shape}")
    if pts.shape[0] < min_count:
        raise PlanningError(f"{name} needs at least {min_count} points, got {pts.shape[0]}")
    if not np.isfinite(pts).all():
        raise PlanningError(f"{name} contain non-finite values")
    return pts


def _cumulative_arclength(speed, nodes: np.ndarray) -> np.ndarray:
    """s at ``nodes`` (increasing) of int |r'(u)| du by 8-point Gauss-Legendre per interval."""
    a, b = nodes[:-1], nodes[1:]
    half = 0.5 * (b - a)
    mid = 0.5 * (b + a)
    u = mid[:, None] + half[:, None] * _GL_X[None, :]
    seg = half * (speed(u.ravel()).reshape(u.shape) @ _GL_W)
    return np.concatenate([[0.0], np.cumsum(seg)])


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


# ---------------------------------------------------------------------------------------
# Arc-length cubic spline
# ---------------------------------------------------------------------------------------
_BC_TYPES = ("natural", "not-a-knot", "periodic")


class SplinePath(_ArcLengthPath):
    """C2 cubic spline through waypoints, re-parametrised by arc length.

    ``x(t), y(t)`` are a :class:`scipy.interpolate.CubicSpline` in the chord-length
    parameter ``t``; ``s(t) = int |r'(t)| dt`` by Gauss-Legendre on >= 32 sub-intervals per
    waypoint interval (more where it turns sharply), inverted by a cubic Hermite interpolant
    with slope ``1/|r'|``.
    Two waypoints give a straight segment. ``bc_type`` is ``"natural"`` (zero curvature at
    the ends), ``"not-a-knot"`` or ``"periodic"`` (closed loop; first == last waypoint).
    Consecutive duplicate waypoints are dropped. ``min_clearance_m`` is the clearance to
    land found by :func:`smooth_path` (None if not computed).
    """

    _N_SUB = 32

    def __init__(self, waypoints, bc_type: str = "natural", *, min_clearance_m: float | None = None):
        from scipy.interpolate import CubicSpline

        pts = _as_points(waypoints, "waypoints")
        if bc_type not in _BC_TYPES:
            raise PlanningError(f"bc_type must be one of {_BC_TYPES}, got {bc_type!r}")
        scale = float(np.ptp(pts, axis=0).max()) + 1.0
        keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > 1e-9 * scale])
        pts = pts[keep]
        if pts.shape[0] < 2:
            raise PlanningError("waypoints must contain at least two distinct points")
        if bc_type == "periodic":
            if pts.shape[0] < 3 or np.hypot(*(pts[0] - pts[-1])) > 1e-9 * scale:
                raise PlanningError("bc_type='periodic' needs >= 3 waypoints with first == last")
            pts[-1] = pts[0]
        self.bc_type = bc_type
        self.waypoints = pts
        self.waypoints.setflags(write=False)
        self.min_clearance_m = None if min_clearance_m is None else float(min_clearance_m)
        t = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        self._t = t
        bc = "natural" if pts.shape[0] == 2 else bc_type
        self._cs = CubicSpline(t, pts, axis=0, bc_type=bc)
        self._d1s = self._cs.derivative(1)
        self._d2s = self._cs.derivative(2)
        # fine node table in t, knots included
        t_nodes, knot_idx = self._node_table(t)
        speed = self._speed
        sp_nodes = speed(t_nodes)
        if sp_nodes.min() <= 1e-9 * sp_nodes.max():
            raise PlanningError("spline through the waypoints has a cusp (|r'| = 0); check the waypoints")
        s_nodes = _cumulative_arclength(speed, t_nodes)
        self._length = float(s_nodes[-1])
        self._t_of_s = _hermite(s_nodes, t_nodes, 1.0 / sp_nodes)
        self._s_ref = s_nodes
        d1 = self._d1s(t_nodes)
        self._psi_ref = np.unwrap(np.arctan2(d1[:, 1], d1[:, 0]))
        self._s_knots = s_nodes[knot_idx].copy()

    def _node_table(self, t: np.ndarray):
        """Nodes in t (knots included) equidistributing arc length, turning and log-speed.

        Per waypoint interval at least ``_N_SUB`` nodes; more where the spline turns sharply
        or its parametric speed |r'| varies (so the Hermite inverse t(s) stays accurate).
        """
        n_probe = 256
        frac = np.linspace(0.0, 1.0, n_probe + 1)
        tp = t[:-1, None] + np.diff(t)[:, None] * frac[None, :]  # (M-1, n_probe+1)
        d1 = self._d1s(tp.ravel()).reshape(tp.shape + (2,))
        ang = np.unwrap(np.arctan2(d1[..., 1], d1[..., 0]), axis=1)
        lsp = np.log(np.hypot(d1[..., 0], d1[..., 1]) + 1e-300)
        step = (1.0 / n_probe) * self._N_SUB + (np.abs(np.diff(ang, axis=1)) + np.abs(np.diff(lsp, axis=1))) / 0.01
        mon = np.concatenate([np.zeros((tp.shape[0], 1)), np.cumsum(step, axis=1)], axis=1)
        nodes = []
        knot_idx = [0]
        for i in range(tp.shape[0]):  # loop over waypoint intervals (few), not cells
            n = int(min(max(math.ceil(mon[i, -1]), self._N_SUB), 4096))
            nodes.append(np.interp(np.linspace(0.0, mon[i, -1], n + 1)[:-1], mon[i], tp[i]))
            knot_idx.append(knot_idx[-1] + n)
        nodes.append(t[-1:])
        return np.concatenate(nodes), np.asarray(knot_idx)

    @classmethod
    def from_waypoints(cls, points, bc_type: str = "natural") -> SplinePath:
        """C2 arc-length spline through ``points`` (M, 2) metres, M >= 2."""
        return cls(points, bc_type)

    @property
    def knot_s(self) -> np.ndarray:
        """Arc length (m) of each waypoint along the path (M,)."""
        return self._s_knots.copy()

    def _speed(self, t):
        d1 = self._d1s(t)
        return np.hypot(d1[..., 0], d1[..., 1])

    def _geometry(self, s):
        t = np.clip(self._t_of_s(s), 0.0, self._t[-1])
        return self._cs(t), self._d1s(t), self._d2s(t)

    def __repr__(self) -> str:
        return (f"SplinePath({self.waypoints.shape[0]} waypoints, bc_type={self.bc_type!r}, "
                f"length_m={self._length:.3f}, min_clearance_m={self.min_clearance_m!r})")


# ---------------------------------------------------------------------------------------
# Conformance check (one for every ParametricPath implementation)
# ---------------------------------------------------------------------------------------
def check_path(path: ParametricPath, n: int = 2001, tol: float = 1e-4) -> None:
    """Raise PlanningError unless ``path`` behaves as a :class:`ParametricPath`.

    Checks: positive finite length; shapes; clamping; ``|dr/ds| = 1`` and the tangent
    angle against central differences; ``kappa = dpsi/ds``; psi continuous; ``table``
    endpoints; ``nearest`` recovers on-path points (``tol`` relative to length).
    """
    L = float(path.length)
    if not np.isfinite(L) or L <= 0:
        raise PlanningError(f"path length must be positive and finite, got {L!r}")
    s = np.linspace(0.0, L, n)
    r = np.asarray(path.position(s))
    psi = np.asarray(path.tangent_angle(s))
    kap = np.asarray(path.curvature(s))
    if r.shape != (n, 2) or psi.shape != (n,) or kap.shape != (n,):
        raise PlanningError(f"bad shapes {r.shape}, {psi.shape}, {kap.shape} for {n} samples")
    if np.asarray(path.position(np.zeros((2, 3)))).shape != (2, 3, 2):
        raise PlanningError("position(s) must return shape s.shape + (2,)")
    if not np.allclose(path.position(-1.0), r[0]) or not np.allclose(path.position(L + 1.0), r[-1]):
        raise PlanningError("s outside [0, length] must be clamped")
    h = L / (n - 1)
    d = (r[2:] - r[:-2]) / (2 * h)
    speed = np.hypot(d[:, 0], d[:, 1])
    if np.max(np.abs(speed - 1.0)) > max(tol, 10 * h * h * np.max(np.abs(kap)) ** 2):
        raise PlanningError(f"|dr/ds| deviates from 1 by {np.max(np.abs(speed - 1.0)):.3g}")
    ang = np.arctan2(d[:, 1], d[:, 0])
    dpsi = (ang - psi[1:-1] + np.pi) % (2 * np.pi) - np.pi
    if np.max(np.abs(dpsi)) > max(tol, h * h * np.max(np.abs(kap)) ** 2 + 1e-6):
        raise PlanningError(f"tangent_angle disagrees with dr/ds by {np.max(np.abs(dpsi)):.3g} rad")
    jump = np.max(np.abs(np.diff(psi)))
    if jump > 0.5:
        raise PlanningError(f"tangent_angle jumps by {jump:.3g} rad between samples")
    kfd = (psi[2:] - psi[:-2]) / (2 * h)
    kerr = np.abs(kfd - kap[1:-1])
    if np.max(kerr) > max(1e-3, 0.05 * np.max(np.abs(kap))):
        raise PlanningError(f"curvature disagrees with dpsi/ds by {np.max(kerr):.3g} 1/m")
    tab = path.table(max(L / 257.0, 1e-6))
    if tab.s[0] != 0.0 or tab.s[-1] != L or not np.allclose([tab.x[-1], tab.y[-1]], r[-1]):
        raise PlanningError("table must span [0, length] with the last sample at length")
    sq = s[:: max(1, n // 50)]
    pq = path.position(sq)
    s_back, off = path.nearest(pq)
    miss = np.hypot(*(np.asarray(path.position(s_back)) - pq).T)
    if np.max(np.abs(off)) > tol * max(L, 1.0) or np.max(miss) > tol * max(L, 1.0):
        raise PlanningError("nearest() does not recover on-path points")


# ---------------------------------------------------------------------------------------
# Clearance and safe smoothing
# ---------------------------------------------------------------------------------------
def _clearance_profile(path: ParametricPath, grid: GridMap, ds_m: float | None):
    ds = 0.25 * grid.resolution_m if ds_m is None else _positive(ds_m, "ds_m")
    n = max(2, int(math.ceil(path.length / ds)) + 1)
    s = np.linspace(0.0, path.length, n)
    p = path.position(s)
    return s, p, np.asarray(grid.clearance_at_xy(p[:, 0], p[:, 1]), float)


def path_clearance_m(path: ParametricPath, grid: GridMap, ds_m: float | None = None) -> float:
    """Minimum distance (m) from the path, sampled every ``ds_m`` (default res/4), to land.

    Uses :meth:`GridMap.clearance_at_xy` (distance to the nearest land cell centre; points
    off the map count 0).
    """
    _, _, c = _clearance_profile(path, grid, ds_m)
    return float(c.min())


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index ranges where ``mask`` is True."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def smooth_path(waypoints_xy, grid: GridMap, safety_m: float, cells_xy=None,
                tol_m: float | None = None, max_iter: int = 50) -> SplinePath:
    """Arc-length spline through ``waypoints_xy`` that keeps ``safety_m`` from land.

    Fits :class:`SplinePath`; wherever its clearance (sampled every res/4) falls below
    ``safety_m - tol_m`` (default ``tol_m = 0.5 * resolution``: A* only guarantees cell
    centres), inserts, between the waypoints around the worst point of each violating
    stretch, the point of ``cells_xy`` (the full A* cell path in metres, in order) nearest
    to it -- or, if ``cells_xy`` is None, the midpoint of that waypoint segment -- and refits,
    at most ``max_iter`` times. The result records its clearance in ``min_clearance_m``;
    a ``UserWarning`` is issued if the safety distance could not be restored.
    """
    wp = _as_points(waypoints_xy, "waypoints_xy")
    safety = float(safety_m)
    if not np.isfinite(safety) or safety < 0:
        raise PlanningError(f"safety_m must be a non-negative number, got {safety_m!r}")
    tol = 0.5 * grid.resolution_m if tol_m is None else float(tol_m)
    if not np.isfinite(tol) or tol < 0:
        raise PlanningError(f"tol_m must be a non-negative number, got {tol_m!r}")
    if isinstance(max_iter, bool) or int(max_iter) != max_iter or max_iter < 0:
        raise PlanningError(f"max_iter must be a non-negative integer, got {max_iter!r}")
    cells = None
    if cells_xy is not None:
        cells = _as_points(cells_xy, "cells_xy", min_count=1)
    threshold = safety - tol

    # waypoint list as (point, index into cells or -1)
    pts = wp.copy()
    if cells is not None:
        from scipy.spatial import cKDTree

        tree = cKDTree(cells)
        _, ci = tree.query(pts)
        ci = np.maximum.accumulate(np.asarray(ci, dtype=np.int64))
    else:
        ci = None

    pts, ci = _dedupe(pts, ci)
    path = SplinePath(pts)
    s, p, c = _clearance_profile(path, grid, None)
    for _ in range(int(max_iter)):
        bad = c < threshold
        if not bad.any():
            break
        knots = path.knot_s  # arc length of each (deduplicated) waypoint
        if knots.size != pts.shape[0]:  # duplicates were dropped: keep lists aligned
            pts, ci = _dedupe(pts, ci)
            knots = path.knot_s
        inserts: dict[int, tuple[np.ndarray, int]] = {}
        for a, b in _runs(bad):
            worst = a + int(np.argmin(c[a:b]))
            pv = p[worst]
            seg = int(np.clip(np.searchsorted(knots, s[worst], side="right") - 1, 0, pts.shape[0] - 2))
            if seg in inserts:
                continue
            if ci is not None:
                lo, hi = int(ci[seg]) + 1, int(ci[seg + 1])
                if hi <= lo:
                    continue  # no cell strictly between these waypoints
                cand = cells[lo:hi]
                k = int(np.argmin(np.hypot(cand[:, 0] - pv[0], cand[:, 1] - pv[1])))
                inserts[seg] = (cand[k], lo + k)
            else:
                inserts[seg] = (0.5 * (pts[seg] + pts[seg + 1]), -1)
        if not inserts:
            break
        order = sorted(inserts)
        new_pts = np.insert(pts, [j + 1 for j in order], np.array([inserts[j][0] for j in order]), axis=0)
        if ci is not None:
            ci = np.insert(ci, [j + 1 for j in order], [inserts[j][1] for j in order])
        pts = new_pts
        path = SplinePath(pts)
        s, p, c = _clearance_profile(path, grid, None)
    clearance = float(c.min())
    if clearance < threshold:
        warnings.warn(
            f"smoothed path clearance {clearance:.2f} m is below safety_m - tol_m = {threshold:.2f} m",
            UserWarning,
            stacklevel=2,
        )
    path.min_clearance_m = clearance
    return path


def _dedupe(pts: np.ndarray, ci):
    scale = float(np.ptp(pts, axis=0).max()) + 1.0
    keep = np.concatenate([[True], np.hypot(*np.diff(pts, axis=0).T) > 1e-9 * scale])
    return pts[keep], (None if ci is None else ci[keep])
