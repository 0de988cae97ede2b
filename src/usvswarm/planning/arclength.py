"""Shared machinery of the arc-length parametrised paths: :class:`_ArcLengthPath` (position,
Serret-Frenet angle and curvature, nearest point, tables) and the argument checks and
Gauss-Legendre arc-length integral its subclasses use."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from functools import cached_property

import numpy as np

from usvswarm.errors import PlanningError
from usvswarm.geometry import wrap_angle
from usvswarm.planning.path_protocol import PathTable
from usvswarm.validate import positive

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)  # 8-point Gauss-Legendre on [-1, 1]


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
        ``r(s)``, positive when the point is left of the direction of travel. The nearest
        segment of a dense polyline (a bucket grid, :mod:`usvswarm.planning.nearest`) gives
        the seed, refined by bracketed Newton on ``(r(s) - p) . t(s) = 0``; where another
        branch of the path is almost as close its seed is refined too and the nearer wins.
        Exact (to rounding) on straight lines and circles.
        """
        pts = np.asarray(points, dtype=np.float64)
        if pts.ndim == 1 and pts.shape == (2,):
            pts = pts[None, :]
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise PlanningError(f"points must have shape (M, 2), got {pts.shape}")
        if not np.isfinite(pts).all():
            raise PlanningError("points contain non-finite values")
        if pts.shape[0] == 0:
            return np.empty(0), np.empty(0)
        from usvswarm.planning.nearest import nearest_seeds

        s_c, grid, h, tol = self._coarse
        seed, other = nearest_seeds(grid, s_c, pts, tol)
        s, r, d1 = self._refine(pts, seed, h)
        two = np.flatnonzero(np.isfinite(other))
        if two.size:  # another branch of the path almost as close: the true curve decides
            s2, r2, d12 = self._refine(pts[two], other[two], h)
            closer = np.einsum("ij,ij->i", pts[two] - r2, pts[two] - r2) < np.einsum(
                "ij,ij->i", pts[two] - r[two], pts[two] - r[two])
            pick = two[closer]
            s[pick], r[pick], d1[pick] = s2[closer], r2[closer], d12[closer]
        diff = pts - r
        cross = d1[:, 0] * diff[:, 1] - d1[:, 1] * diff[:, 0]
        sign = np.where(cross < 0, -1.0, 1.0)
        return s, sign * np.hypot(diff[:, 0], diff[:, 1])

    # -- helpers -------------------------------------------------------------------------
    def _unwrapped(self, s: np.ndarray, d1: np.ndarray) -> np.ndarray:
        raw = np.arctan2(d1[:, 1], d1[:, 0])
        ref = np.interp(s, self._s_ref, self._psi_ref)
        return ref + wrap_angle(raw - ref)

    @cached_property
    def _coarse(self):
        """Dense polyline for :meth:`nearest`: (s, its segment grid, spacing h, tolerance).

        Spacing ``h <= 0.1 / kappa_max``; a chord then strays at most ``kappa h^2 / 8``
        from the curve, so the curve's nearest point lies on a segment within twice that
        (the tolerance, with a margin) of the polyline's nearest.
        """
        from usvswarm.planning.nearest import SegmentGrid

        probe = np.linspace(0.0, self._length, 4097)
        kmax = float(np.max(np.abs(self.curvature(probe))))
        h = self._length / 512.0
        if kmax > 0:
            h = min(h, 0.1 / kmax)
        n = int(min(max(math.ceil(self._length / h), 64), 200_000))
        s_c = np.linspace(0.0, self._length, n + 1)
        h = self._length / n
        tol = 2.0 * (2.0 * kmax * h * h / 8.0) + 1e-9 * max(1.0, self._length)
        return s_c, SegmentGrid(self.position(s_c)), h, tol

    def _refine(self, pts: np.ndarray, s: np.ndarray, h: float, reopen: int = 8):
        """Safeguarded Newton on f(s) = (r(s) - p) . t(s); f'(s) = 1 + kappa (r - p) . n.

        Each point keeps a bracket, first +-2 h about its seed: f < 0 at an iterate moves
        its lower end there (the distance still falls ahead), f >= 0 its upper end. A
        Newton step that leaves the bracket, or a non-positive f', bisects instead, so the
        iterates converge also where the distance is flat (a point near a centre of
        curvature, f' -> 0). Stops when the step is below 1e-13 length; returns ``s`` and
        ``r``, ``r'`` there. A window is re-opened (up to ``reopen`` times) where the
        iterate ends on its edge (the minimum lies beyond it).
        """
        L = self._length
        w_lo = np.maximum(s - 2.0 * h, 0.0)
        w_hi = np.minimum(s + 2.0 * h, L)
        lo, hi = w_lo.copy(), w_hi.copy()
        s = s.copy()
        tol = 1e-13 * max(1.0, L)
        todo = np.arange(s.size)
        for _ in range(200):  # bisection alone needs < 40 halvings from 4 h to tol
            r, d1, d2 = self._geometry(s[todo])
            sp = np.hypot(d1[:, 0], d1[:, 1])
            t = d1 / sp[:, None]
            diff = r - pts[todo]
            f = np.einsum("ij,ij->i", diff, t)
            fp = 1.0 + _curv(d1, d2) * (t[:, 0] * diff[:, 1] - t[:, 1] * diff[:, 0])
            st = s[todo]
            ahead = f < 0.0
            lo[todo] = np.where(ahead, st, lo[todo])
            hi[todo] = np.where(ahead, hi[todo], st)
            a, b = lo[todo], hi[todo]
            newton = st - f / np.where(fp > 0.0, fp, 1.0)
            ok = (fp > 0.0) & (newton > a) & (newton < b)
            s_new = np.where(ok, newton, 0.5 * (a + b))
            s_new = np.where(f == 0.0, st, s_new)
            s[todo] = s_new
            todo = todo[(np.abs(s_new - st) > tol) & (b - a > tol)]
            if todo.size == 0:
                break
        r, d1, _ = self._geometry(s)
        edge = (((s - w_lo) <= tol) & (w_lo > 0.0)) | (((w_hi - s) <= tol) & (w_hi < L))
        if edge.any() and reopen > 0:
            i = np.flatnonzero(edge)
            s_e, r_e, d1_e = self._refine(pts[i], s[i], h, reopen - 1)
            r, d1 = r.copy(), d1.copy()
            s[i], r[i], d1[i] = s_e, r_e, d1_e
        return s, r, d1


def _curv(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    sp2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
    return (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / (sp2 * np.sqrt(sp2))


def _positive(v, name: str) -> float:
    """``v`` as a positive float, else :class:`PlanningError` (the shared validator)."""
    return positive(name, v, error=PlanningError)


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

