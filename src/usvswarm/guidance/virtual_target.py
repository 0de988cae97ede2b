"""Virtual-target (VT) path following of the swarm barycentre, Singh et al. (2020) Eqs. (8)-(12).

The "vehicle" that follows the path is the swarm barycentre ``p`` (mean position of the
active vehicles) with its measured ground velocity ``v`` (mean ground velocity of the active
vehicles). The VT is the point ``p_f(s)`` of the path at arc length ``s``; the engine owns
``s`` and integrates ``s += s_dot * dt`` with the ``s_dot`` returned here.

Serret-Frenet errors (Eq. 8)::

    [rho, nu] = R(psi_f)^T (p - p_f(s))      rho along-track (ahead > 0), nu cross-track (left > 0)

Guidance (Eqs. 9, 10, 12)::

    psi*   = psi_f + phi(nu),   phi(nu) = -psi_a tanh(K_nu nu)
    s_dot* = K_rho rho + U cos(beta),   U cos(beta) = v . t_f   (t_f = unit tangent)
    u^g    = u* [cos psi*, sin psi*]

Decisions on the pitfalls of ``NOTES.md``:

* The paper's ``V_rho' = -K_rho nu^2`` is a typo for ``-K_rho rho^2``.
* ``U cos beta`` uses the *measured* barycentre ground velocity (current included); it is
  computed as the projection ``v . t_f``, identical to ``U cos(course - psi_f)``.
* Eq. (9) is unbounded (60 m/s with the barycentre 60 m ahead, negative from rest):
  ``s_dot`` is clamped to ``[0, sdot_max_factor * u*]``. The clamp keeps ``V = (rho^2+nu^2)/2``
  non-increasing whenever ``U <= sdot_max_factor * u*``.
* ``s`` is clamped to ``[0, L]``; at ``s >= L`` the VT is parked at the path end
  (``s_dot = 0``).
* Path end: Eq. (12) never stops the swarm. The swarm has *arrived* when the VT is parked
  at the end and the barycentre is within ``capture_radius_m`` of the end point, or has
  passed the end line (``rho >= 0``, so it cannot overshoot forever). On arrival
  ``u^g = 0`` (the common term stops; the engine stops the run).
* Current compensation is beyond the paper and lives in :func:`usvswarm.guidance.step
  .guidance_step` (the reference is turned into a through-water velocity ``w = v - c``).
  Without it the steady cross-track offset under a cross current ``c`` is
  ``atanh(sin^-1(c/u*)/psi_a)/K_nu ~= atanh(c/(psi_a u*))/K_nu`` (0.24 m at c = 0.2,
  u* = 1 m/s).
* Curvature is not needed by Eqs. (9)-(10), so the kernels only read ``x, y, psi`` of the
  path table. The table is uniform in ``s`` with spacing ``ds_m`` and ``K`` samples, so the
  path length is taken as ``L = (K - 1) * ds_m`` (the table's ``ds_m`` must be the actual
  spacing); values between samples are linearly interpolated (``psi`` is unwrapped).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usvswarm.errors import GuidanceError
from usvswarm.params.guidance import (  # noqa: F401  (re-exported: old import paths)
    VT_CAPTURE,
    VT_COMPENSATE,
    VT_K_NU,
    VT_K_RHO,
    VT_NPARAMS,
    VT_PSI_A,
    VT_SDOT_MAX_FACTOR,
    VT_SPEED,
    VirtualTargetParams,
)


@numba.njit(cache=True)
def path_length(ds_m, n_samples):
    """Length (m) of a uniform path table: ``(K - 1) * ds``."""
    return ds_m * (n_samples - 1)


@numba.njit(cache=True)
def path_point(ds_m, px, py, ppsi, s_m):
    """Linearly interpolated (x, y, psi_f) of the path table at arc length s (clamped to [0, L])."""
    k = px.shape[0]
    if k == 1:
        return px[0], py[0], ppsi[0]
    u = s_m / ds_m
    if u <= 0.0:
        return px[0], py[0], ppsi[0]
    i0 = int(u)
    if i0 >= k - 1:
        return px[k - 1], py[k - 1], ppsi[k - 1]
    t = u - i0
    return (
        px[i0] + t * (px[i0 + 1] - px[i0]),
        py[i0] + t * (py[i0 + 1] - py[i0]),
        ppsi[i0] + t * (ppsi[i0 + 1] - ppsi[i0]),
    )


@numba.njit(cache=True)
def vt_guidance(bx, by, bvx, bvy, s_m, ds_m, px, py, ppsi, vt_params):
    """VT law of Eqs. (8)-(10) for a barycentre at (bx, by) with ground velocity (bvx, bvy).

    Returns ``(s_dot, rho, nu, psi_star, arrived)``: Eq. (8) errors, Eq. (10) heading,
    Eq. (9) VT speed clamped to [0, sdot_max] (0 at the path end), and the arrival flag
    (VT parked at L and barycentre within the capture radius of the end, or past it).
    """
    k_rho = vt_params[VT_K_RHO]
    k_nu = vt_params[VT_K_NU]
    psi_a = vt_params[VT_PSI_A]
    u_star = vt_params[VT_SPEED]
    sdot_max = vt_params[VT_SDOT_MAX_FACTOR] * u_star
    capture = vt_params[VT_CAPTURE]

    length = path_length(ds_m, px.shape[0])
    s = min(max(s_m, 0.0), length)
    fx, fy, psi_f = path_point(ds_m, px, py, ppsi, s)
    c = math.cos(psi_f)
    sn = math.sin(psi_f)
    dx = bx - fx
    dy = by - fy
    rho = c * dx + sn * dy  # Eq. (8): R(psi_f)^T (p - p_f)
    nu = -sn * dx + c * dy
    psi_star = psi_f - psi_a * math.tanh(k_nu * nu)  # Eq. (10)
    u_cos_beta = bvx * c + bvy * sn  # U cos(beta), beta = course - psi_f
    s_dot = k_rho * rho + u_cos_beta  # Eq. (9)
    s_dot = min(max(s_dot, 0.0), sdot_max)
    arrived = False
    if s >= length:
        s_dot = 0.0
        ex = bx - px[px.shape[0] - 1]
        ey = by - py[py.shape[0] - 1]
        if ex * ex + ey * ey <= capture * capture or rho >= 0.0:
            arrived = True
    return s_dot, rho, nu, psi_star, arrived


def _table_arrays(path_table):
    try:
        ds = float(path_table.ds_m)
        x = np.ascontiguousarray(path_table.x, dtype=np.float64)
        y = np.ascontiguousarray(path_table.y, dtype=np.float64)
        psi = np.ascontiguousarray(path_table.psi, dtype=np.float64)
    except AttributeError as exc:
        raise GuidanceError(f"path_table must have ds_m, x, y, psi; got {type(path_table).__name__}") from exc
    if not (math.isfinite(ds) and ds > 0):
        raise GuidanceError(f"path_table.ds_m must be a positive number of metres, got {ds!r}")
    if x.ndim != 1 or x.shape != y.shape or x.shape != psi.shape or x.size < 1:
        raise GuidanceError(
            f"path_table x, y, psi must be 1-D arrays of one length, got {x.shape}, {y.shape}, {psi.shape}"
        )
    return ds, x, y, psi


def virtual_target(barycentre_xy, velocity_xy, s_m, path_table, params=None) -> dict:
    """Python front of :func:`vt_guidance`: Eqs. (8)-(12) for one barycentre.

    Returns a dict with ``s_dot_mps, rho_m, nu_m, psi_star_rad, arrived`` and the common
    term ``ug`` (2,) in m/s (zero on arrival).

    >>> from types import SimpleNamespace
    >>> t = SimpleNamespace(ds_m=1.0, x=np.arange(11.0), y=np.zeros(11), psi=np.zeros(11))
    >>> r = virtual_target([2.0, 0.0], [1.0, 0.0], 0.0, t)
    >>> round(r["rho_m"], 6), round(r["s_dot_mps"], 6)
    (2.0, 2.0)
    """
    params = VirtualTargetParams() if params is None else params
    ds, x, y, psi = _table_arrays(path_table)
    b = np.asarray(barycentre_xy, float).reshape(2)
    v = np.asarray(velocity_xy, float).reshape(2)
    s_dot, rho, nu, psi_star, arrived = vt_guidance(
        b[0], b[1], v[0], v[1], float(s_m), ds, x, y, psi, params.as_array()
    )
    ug = np.zeros(2) if arrived else params.speed_mps * np.array([np.cos(psi_star), np.sin(psi_star)])
    return {
        "s_dot_mps": float(s_dot),
        "rho_m": float(rho),
        "nu_m": float(nu),
        "psi_star_rad": float(psi_star),
        "arrived": bool(arrived),
        "ug": ug,
    }
