"""A C2 cubic spline through any waypoint sequence, re-parametrised by arc length."""

from __future__ import annotations

import math

import numpy as np

from usvswarm.errors import PlanningError
from usvswarm.planning.arclength import _ArcLengthPath, _as_points, _cumulative_arclength, _hermite

__all__ = ["SplinePath"]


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

