"""Validated Python fronts of the guidance kernels (not for the simulation loop).

Each checks its inputs (:class:`~usvswarm.errors.GuidanceError` naming the value), calls
the numba kernel and returns numpy arrays. :class:`VerletList` keeps a Verlet neighbour
state across calls, as the engine does inside its compiled loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usvswarm.errors import GuidanceError
from usvswarm.guidance.interaction import saturate_kernel
from usvswarm.guidance.shore import _shore_distances, shore_kernel
from usvswarm.guidance.step import guidance_step, interaction_sum_kernel, interaction_sum_neighbours
from usvswarm.guidance.verlet import I_BUILDS, I_CELL_STEPS, I_FALLBACKS, I_STEPS, neighbour_state
from usvswarm.guidance.virtual_target import _table_arrays
from usvswarm.params.guidance import SW_METHOD, NeighbourMethod, SwarmParams, VirtualTargetParams


def _positions(positions, name="positions") -> np.ndarray:
    p = np.ascontiguousarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2:
        raise GuidanceError(f"{name} must be an (N, 2) array of metres, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(p), axis=1))[0])
        raise GuidanceError(f"{name} must be finite; vehicle {bad} has {p[bad].tolist()}")
    return p


def _active(active, n) -> np.ndarray:
    if active is None:
        return np.ones(n, np.bool_)
    a = np.ascontiguousarray(active, dtype=np.bool_)
    if a.shape != (n,):
        raise GuidanceError(f"active must be a ({n},) bool array, got shape {a.shape}")
    return a


def _with_method(params: SwarmParams, method: NeighbourMethod | None) -> np.ndarray:
    arr = params.as_array()
    if method is not None:
        arr[SW_METHOD] = float(NeighbourMethod(method).code)
    return arr


def interaction_sum(positions, params: SwarmParams | None = None, active=None,
                    method: NeighbourMethod | None = None) -> np.ndarray:
    """S_i = sum over neighbours of g(x_i - x_j), Eqs. (13), (14), (17), before saturation.

    >>> s = interaction_sum([[0.0, 0.0], [20.0, 0.0]])
    >>> bool(s[0, 0] > 0)  # 20 m > 12 m: vehicle 0 is attracted towards +x
    True
    """
    params = SwarmParams() if params is None else params
    p = _positions(positions)
    out = np.empty_like(p)
    interaction_sum_kernel(p, _active(active, p.shape[0]), _with_method(params, method), out)
    return out


def saturate(s, k_sat: float) -> np.ndarray:
    """Eq. (16) applied row-wise to an (N, 2) array."""
    s = np.ascontiguousarray(s, dtype=np.float64).reshape(-1, 2)
    out = np.empty_like(s)
    saturate_kernel(s, float(k_sat), out)
    return out


def swarm_velocity(positions, params: SwarmParams | None = None, active=None,
                   method: NeighbourMethod | None = None) -> np.ndarray:
    """u_i^s = k_sat S_i / (1 + ||S_i||) (Eq. 16), (N, 2) m/s."""
    params = SwarmParams() if params is None else params
    return saturate(interaction_sum(positions, params, active, method), params.k_sat)


def land_lookup(grid=None) -> tuple[np.ndarray, float]:
    """(land_index (2, H, W) int64, resolution_m) for :func:`guidance_step`.

    ``grid`` is a :class:`usvswarm.maps.grid.GridMap` or None (no shore: a (2, 1, 1) array of -1).
    """
    if grid is None or not np.any(grid.land):
        return np.full((2, 1, 1), -1, np.int64), 1.0
    return np.ascontiguousarray(grid.nearest_land_index, dtype=np.int64), float(grid.resolution_m)


def shore_repulsion(positions, grid, params: SwarmParams | None = None, active=None):
    """Shore term outside the saturation: returns (f (N, 2) m/s, shore_active (N,), d_m (N,)).

    ``d_m`` is the distance to the nearest land cell centre (inf without land).
    """
    params = SwarmParams() if params is None else params
    p = _positions(positions)
    n = p.shape[0]
    idx, res = land_lookup(grid)
    f = np.empty((n, 2))
    nrm = np.empty((n, 2))
    on = np.empty(n, np.bool_)
    shore_kernel(p, _active(active, n), idx, res, params.eta_m, params.shore_gain, f, nrm, on)
    return f, on, _shore_distances(p, idx, res)


@dataclass(frozen=True)
class GuidanceOutput:
    """Result of :func:`guidance` (one step): VT scalars and per-vehicle references.

    s_dot_mps: VT speed (m/s); rho_m, nu_m: barycentre errors (m); psi_star_rad: Eq. (10);
    speed_ref_mps (N,), heading_ref_rad (N,), shore_active (N,); arrived: path end reached.
    """

    s_dot_mps: float
    rho_m: float
    nu_m: float
    psi_star_rad: float
    speed_ref_mps: np.ndarray
    heading_ref_rad: np.ndarray
    shore_active: np.ndarray
    arrived: bool

    @property
    def velocity_ref(self) -> np.ndarray:
        """(N, 2) through-water velocity reference speed_ref [cos, sin] heading_ref (m/s)."""
        return self.speed_ref_mps[:, None] * np.column_stack(
            [np.cos(self.heading_ref_rad), np.sin(self.heading_ref_rad)]
        )


def guidance(positions, velocities, headings, s_m, path_table, vt_params: VirtualTargetParams | None = None,
             swarm_params: SwarmParams | None = None, active=None, grid=None, current_en=None) -> GuidanceOutput:
    """Python front of :func:`guidance_step` with validated inputs.

    ``current_en`` is None, (2,) (uniform) or (N, 2) (at each vehicle), m/s.
    """
    vt_params = VirtualTargetParams() if vt_params is None else vt_params
    swarm_params = SwarmParams() if swarm_params is None else swarm_params
    p = _positions(positions)
    n = p.shape[0]
    v = _positions(velocities, "velocities")
    if v.shape != p.shape:
        raise GuidanceError(f"velocities must have shape {p.shape}, got {v.shape}")
    h = np.ascontiguousarray(headings, dtype=np.float64)
    if h.shape != (n,):
        raise GuidanceError(f"headings must be a ({n},) array of radians, got shape {h.shape}")
    c = np.zeros((1, 2)) if current_en is None else np.ascontiguousarray(current_en, dtype=np.float64)
    if c.shape == (2,):
        c = c.reshape(1, 2)
    if c.ndim != 2 or c.shape[1] != 2 or c.shape[0] not in (1, n):
        raise GuidanceError(f"current_en must be (2,) or ({n}, 2) m/s, got shape {c.shape}")
    s_m = float(s_m)
    if not math.isfinite(s_m):
        raise GuidanceError(f"s_m must be finite, got {s_m!r}")
    ds, x, y, psi = _table_arrays(path_table)
    idx, res = land_lookup(grid)
    out = guidance_step(p, v, h, _active(active, n), s_m, ds, x, y, psi, idx, res, c,
                        vt_params.as_array(), swarm_params.as_array())
    s_dot, rho, nu, psi_star, speed_ref, heading_ref, shore_active, arrived = out
    return GuidanceOutput(float(s_dot), float(rho), float(nu), float(psi_star), speed_ref,
                          heading_ref, shore_active, bool(arrived))


class VerletList:
    """A Verlet neighbour list kept across calls of :meth:`interaction_sum` (Python front).

    Same numbers as :func:`interaction_sum` with the cell list (to rounding, 1e-12), with
    the rebuild and fall-back rules of :mod:`usvswarm.guidance.verlet`. ``n``: number of
    vehicles (fixed); ``params``: :class:`SwarmParams` (its ``visibility_m`` and
    ``verlet_skin_m``; the method is forced to Verlet).
    """

    def __init__(self, n: int, params: SwarmParams | None = None):
        if not (isinstance(n, (int, np.integer)) and n >= 1):
            raise GuidanceError(f"VerletList needs n >= 1 vehicles, got {n!r}")
        self.n = int(n)
        self.params = SwarmParams() if params is None else params
        self._prm = _with_method(self.params, NeighbourMethod.VERLET)
        self._state = neighbour_state(self.n)

    def interaction_sum(self, positions, active=None) -> np.ndarray:
        """S_i (N, 2) of Eqs. (13), (14), (17) at ``positions`` (finite, (n, 2) m)."""
        p = _positions(positions)
        if p.shape[0] != self.n:
            raise GuidanceError(f"positions must have {self.n} rows, got {p.shape[0]}")
        out = np.empty_like(p)
        self._state = interaction_sum_neighbours(p, _active(active, self.n), self._prm, out, self._state)
        return out

    @property
    def stats(self) -> dict:
        """Counters: ``steps`` (calls), ``builds``, ``fallbacks`` (to the cell list) and
        ``cell_list_steps`` (calls served by the cell list during fall-backs)."""
        info = self._state[9]
        return {"steps": int(info[I_STEPS]), "builds": int(info[I_BUILDS]),
                "fallbacks": int(info[I_FALLBACKS]), "cell_list_steps": int(info[I_CELL_STEPS])}
