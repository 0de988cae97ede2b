"""Sea-current fields sampled at map-frame positions.

Frame: map frame x east / y north in metres (see ``usvswarm.maps.grid``); a current is a
water velocity ``(c_e, c_n)`` in m/s, the term ``[x_c', y_c']`` of the paper's Eq. (2),
assumed irrotational and (locally) constant.

Direction convention (oceanographic): a current *direction* is where the water flows
**to**, in degrees clockwise from north. A current setting north-east at 1 m/s is
``UniformCurrent.from_speed_direction(1.0, 45.0)`` = ``(0.7071, 0.7071)`` m/s.

Two implementations share the :class:`CurrentField` protocol (``.at(points) -> (M, 2)``);
:func:`check_current_field` is its conformance check (STYLE rule 10). For numba loops,
:func:`sample_grid_current` samples gridded arrays and ``UniformCurrent.vector`` is a plain
``(2,)`` array.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numba
import numpy as np

from usvswarm.errors import ScenarioError

__all__ = [
    "CurrentField",
    "UniformCurrent",
    "GridCurrent",
    "sample_grid_current",
    "check_current_field",
    "direction_to_vector",
    "vector_to_direction",
]


def _as_points(points) -> np.ndarray:
    """Validate map-frame points -> float64 (M, 2) (a single (2,) point is accepted)."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 1 and p.shape[0] == 2:
        p = p.reshape(1, 2)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ScenarioError(f"points must have shape (M, 2), got {p.shape}")
    return p


def direction_to_vector(speed_mps, direction_deg) -> np.ndarray:
    """(speed, direction to, deg clockwise from north) -> (east, north) m/s, shape (..., 2).

    east = U sin(theta), north = U cos(theta) (oceanographic "flowing to" convention).

    >>> direction_to_vector(1.0, 90.0).round(12).tolist()
    [1.0, 0.0]
    """
    th = np.deg2rad(np.asarray(direction_deg, dtype=np.float64))
    u = np.asarray(speed_mps, dtype=np.float64)
    return np.stack([u * np.sin(th), u * np.cos(th)], axis=-1)


def vector_to_direction(east_mps, north_mps) -> tuple[np.ndarray, np.ndarray]:
    """(east, north) m/s -> (speed_mps, direction_deg in [0, 360), flowing to, CW from north)."""
    e = np.asarray(east_mps, dtype=np.float64)
    n = np.asarray(north_mps, dtype=np.float64)
    speed = np.hypot(e, n)
    direction = np.mod(np.rad2deg(np.arctan2(e, n)), 360.0)
    return speed, direction


@runtime_checkable
class CurrentField(Protocol):
    """A water-velocity field: ``at(points (M, 2) map-frame m) -> (M, 2) (east, north) m/s``."""

    def at(self, points) -> np.ndarray: ...


@dataclass(frozen=True)
class UniformCurrent:
    """Constant, irrotational current (paper Eq. 2), east/north components in m/s.

    >>> c = UniformCurrent.from_speed_direction(0.5, 180.0)   # flowing to the south
    >>> c.vector.round(12).tolist(), c.speed_mps
    ([0.0, -0.5], 0.5)
    """

    east_mps: float = 0.0
    north_mps: float = 0.0

    def __post_init__(self):
        for name in ("east_mps", "north_mps"):
            val = getattr(self, name)
            try:
                fval = float(val)
            except (TypeError, ValueError):
                raise ScenarioError(f"current.{name} must be a number, got {val!r}") from None
            if not math.isfinite(fval):
                raise ScenarioError(f"current.{name} must be finite, got {val!r}")
            object.__setattr__(self, name, fval)

    @classmethod
    def from_speed_direction(cls, speed_mps: float, direction_deg: float) -> UniformCurrent:
        """Build from speed (m/s, >= 0) and direction flowing TO (deg clockwise from north)."""
        if not (math.isfinite(float(speed_mps)) and float(speed_mps) >= 0.0):
            raise ScenarioError(f"current speed_mps must be finite and >= 0, got {speed_mps!r}")
        if not math.isfinite(float(direction_deg)):
            raise ScenarioError(f"current direction_deg must be finite, got {direction_deg!r}")
        e, n = direction_to_vector(float(speed_mps), float(direction_deg))
        return cls(float(e), float(n))

    @property
    def vector(self) -> np.ndarray:
        """``[east_mps, north_mps]`` as a float64 (2,) array (for numba kernels)."""
        return np.array([self.east_mps, self.north_mps], dtype=np.float64)

    @property
    def speed_mps(self) -> float:
        """Current speed (m/s)."""
        return float(math.hypot(self.east_mps, self.north_mps))

    @property
    def direction_deg(self) -> float:
        """Direction the water flows to, degrees clockwise from north, in [0, 360)."""
        return float(vector_to_direction(self.east_mps, self.north_mps)[1])

    def at(self, points) -> np.ndarray:
        """The current at map-frame points (M, 2) -> (M, 2), the same everywhere."""
        p = _as_points(points)
        return np.broadcast_to(self.vector, p.shape).copy()


@numba.njit(cache=True)
def sample_grid_current(u_mps, v_mps, resolution_m, points, out):
    """Bilinear sample of gridded (H, W) east/north currents at map-frame points (M, 2) -> out.

    Cell (row, col) centre is ``((col + 0.5) res, (H - row - 0.5) res)`` (row 0 north), as for
    ``GridMap``. Outside the grid the nearest edge value is used (constant extrapolation).
    Non-finite grid values (e.g. land) count as 0 m/s.
    """
    h, w = u_mps.shape
    for k in range(points.shape[0]):
        fc = points[k, 0] / resolution_m - 0.5  # fractional column
        fr = (h - 0.5) - points[k, 1] / resolution_m  # fractional row (row 0 north)
        fc = min(max(fc, 0.0), w - 1.0)
        fr = min(max(fr, 0.0), h - 1.0)
        c0 = min(int(math.floor(fc)), w - 1)
        r0 = min(int(math.floor(fr)), h - 1)
        c1 = min(c0 + 1, w - 1)
        r1 = min(r0 + 1, h - 1)
        tc = fc - c0
        tr = fr - r0
        for comp in range(2):
            g = u_mps if comp == 0 else v_mps
            a = g[r0, c0]
            b = g[r0, c1]
            c = g[r1, c0]
            d = g[r1, c1]
            a = a if math.isfinite(a) else 0.0
            b = b if math.isfinite(b) else 0.0
            c = c if math.isfinite(c) else 0.0
            d = d if math.isfinite(d) else 0.0
            top = a + (b - a) * tc
            bot = c + (d - c) * tc
            out[k, comp] = top + (bot - top) * tr


@dataclass(frozen=True, eq=False)
class GridCurrent:
    """Gridded current: east ``u_mps`` and north ``v_mps`` (H, W) on the map's cell grid.

    Same layout as ``GridMap`` (row 0 north, cell size ``resolution_m``), sampled bilinearly
    between cell centres; constant extrapolation outside; NaN (land) counts as 0 m/s.

    >>> import numpy as np
    >>> g = GridCurrent(np.array([[0.0, 1.0]]), np.zeros((1, 2)), resolution_m=10.0)
    >>> g.at([[10.0, 5.0]]).tolist()   # half-way between the two cell centres
    [[0.5, 0.0]]
    """

    u_mps: np.ndarray
    v_mps: np.ndarray
    resolution_m: float
    _finite_max: float = field(init=False, repr=False, default=0.0)

    def __post_init__(self):
        u = np.ascontiguousarray(self.u_mps, dtype=np.float64)
        v = np.ascontiguousarray(self.v_mps, dtype=np.float64)
        if u.ndim != 2 or u.shape != v.shape or u.size == 0:
            raise ScenarioError(
                f"GridCurrent u_mps and v_mps must be non-empty (H, W) arrays of equal shape, "
                f"got {np.shape(self.u_mps)} and {np.shape(self.v_mps)}"
            )
        res = float(self.resolution_m)
        if not (math.isfinite(res) and res > 0.0):
            raise ScenarioError(f"GridCurrent resolution_m must be > 0, got {self.resolution_m!r}")
        if np.isinf(u).any() or np.isinf(v).any():
            raise ScenarioError("GridCurrent u_mps/v_mps contain infinite values")
        u.setflags(write=False)
        v.setflags(write=False)
        object.__setattr__(self, "u_mps", u)
        object.__setattr__(self, "v_mps", v)
        object.__setattr__(self, "resolution_m", res)
        speed = np.hypot(np.nan_to_num(u), np.nan_to_num(v))
        object.__setattr__(self, "_finite_max", float(speed.max()))

    @classmethod
    def on_grid(cls, u_mps, v_mps, grid) -> GridCurrent:
        """Build on the cell grid of a ``GridMap`` (anything with ``resolution_m`` and
        ``land`` of the same (H, W) shape)."""
        shape = np.shape(grid.land)
        if np.shape(u_mps) != shape:
            raise ScenarioError(f"GridCurrent shape {np.shape(u_mps)} != map shape {shape}")
        return cls(u_mps, v_mps, grid.resolution_m)

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W) of the grid."""
        return self.u_mps.shape

    @property
    def max_speed_mps(self) -> float:
        """Largest current speed on the grid (m/s), NaN counted as 0."""
        return self._finite_max

    def at(self, points) -> np.ndarray:
        """Bilinearly interpolated current at map-frame points (M, 2) -> (M, 2) m/s."""
        p = _as_points(points)
        if not np.isfinite(p).all():
            raise ScenarioError("GridCurrent.at: points must be finite")
        out = np.empty_like(p)
        sample_grid_current(self.u_mps, self.v_mps, self.resolution_m, np.ascontiguousarray(p),
                            out)
        return out


def check_current_field(current, bbox_m=(0.0, 0.0, 1000.0, 1000.0), n_points: int = 64,
                        rng: np.random.Generator | None = None) -> dict:
    """Conformance check for a current field (STYLE rule 10); raises ``ScenarioError``.

    Checks: ``at`` accepts (M, 2) and returns finite float (M, 2); M = 0 and M = 1 work;
    results are deterministic and do not depend on batching (point-wise field).
    Returns measured numbers (``max_speed_mps``).
    """
    rng = np.random.default_rng(0) if rng is None else rng
    x0, y0, x1, y1 = bbox_m
    pts = np.column_stack([rng.uniform(x0, x1, n_points), rng.uniform(y0, y1, n_points)])
    out = np.asarray(current.at(pts))
    if out.shape != (n_points, 2):
        raise ScenarioError(f"{type(current).__name__}.at returned shape {out.shape}, "
                            f"expected {(n_points, 2)}")
    if not np.isfinite(out).all():
        raise ScenarioError(f"{type(current).__name__}.at returned non-finite values")
    if not np.array_equal(out, np.asarray(current.at(pts))):
        raise ScenarioError(f"{type(current).__name__}.at is not deterministic")
    one = np.asarray(current.at(pts[:1]))
    if one.shape != (1, 2) or not np.allclose(one, out[:1], rtol=0, atol=1e-12):
        raise ScenarioError(f"{type(current).__name__}.at depends on batching")
    empty = np.asarray(current.at(np.zeros((0, 2))))
    if empty.shape != (0, 2):
        raise ScenarioError(f"{type(current).__name__}.at(empty) returned {empty.shape}")
    return {"max_speed_mps": float(np.hypot(out[:, 0], out[:, 1]).max())}
