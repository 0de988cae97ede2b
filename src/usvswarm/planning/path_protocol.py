"""What a reference path offers the guidance: the :class:`ParametricPath` protocol, the
uniform-in-``s`` :class:`PathTable` the numba kernels interpolate, and :func:`check_path`,
the conformance check every implementation passes (paper Eq. 8-10 quantities)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from usvswarm.errors import PlanningError
from usvswarm.geometry import wrap_angle

__all__ = ["ParametricPath", "PathTable", "check_path"]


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
    dpsi = wrap_angle(ang - psi[1:-1])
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

