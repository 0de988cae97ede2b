"""Kinematic USV: paper Eq. (2)-(3) with first-order speed and heading lags.

State columns (float64 (N, 6)), shared by every model in ``usvswarm.vehicles``:

====  =========  ==========================================================
col   name       meaning
====  =========  ==========================================================
0     x_m        east position, map frame (m)
1     y_m        north position, map frame (m)
2     psi_rad    heading, east = 0, counter-clockwise positive, in [-pi, pi)
3     u_mps      surge speed through the water (m/s)
4     v_mps      sway speed through the water (m/s); always 0 here
5     r_radps    yaw rate (rad/s) applied over the last step
====  =========  ==========================================================

Model (Eq. 2 with v_r = 0, Eq. 3)::

    x' = u cos psi + c_e,   y' = u sin psi + c_n,   psi' = r
    u' = (u_ref - u) / tau_speed
    r  = sat(wrap(psi_ref - psi) / tau_heading, max_yaw_rate)

The lags are integrated exactly over a step (exponential), position with the mid-step
speed and heading, so a vehicle at rest in the water drifts at exactly the current velocity.
Inactive vehicles get ``u_ref = 0`` and ``r = 0``.
"""

from __future__ import annotations

import math

import numba

from usvswarm.params.vehicles import (  # noqa: F401 - re-exported: usvswarm.vehicles.kinematic
    KP_LEN,
    KP_MAX_SPEED,
    KP_MAX_YAW_RATE,
    KP_TAU_HEADING,
    KP_TAU_SPEED,
    KinematicParams,
    _check_positive,
)

__all__ = [
    "KinematicParams",
    "kinematic_step",
    "KIN_NX",
    "COL_X",
    "COL_Y",
    "COL_PSI",
    "COL_U",
    "COL_V",
    "COL_R",
]

COL_X, COL_Y, COL_PSI, COL_U, COL_V, COL_R = 0, 1, 2, 3, 4, 5
KIN_NX = 6

TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _wrap(a):
    """Wrap an angle (rad) to [-pi, pi); angles already in range are returned unchanged
    (the float modulo is only paid when the angle is out of range)."""
    if -math.pi <= a < math.pi:
        return a
    return (a + math.pi) % TWO_PI - math.pi


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def current_stride(currents, n):
    """Row step into ``currents`` for vehicle i (row ``i * stride``): 1 for one current per
    vehicle ((N, 2), N > 1), 0 for one current shared by all ((1, 2))."""
    return 1 if (currents.shape[0] == n and n > 1) else 0


@numba.njit(cache=True, inline="always")
def kinematic_step(state, speed_ref, heading_ref, currents, active, dt_s, p):
    """Advance all N vehicles of the kinematic model by ``dt_s`` in place (Eq. 2-3).

    ``currents`` is (1, 2) (same current for all) or (N, 2) (per vehicle), east/north m/s.
    """
    n = state.shape[0]
    stride = current_stride(currents, n)
    tau_u = p[KP_TAU_SPEED]
    tau_h = p[KP_TAU_HEADING]
    rmax = p[KP_MAX_YAW_RATE]
    umax = p[KP_MAX_SPEED]
    a_u = -math.expm1(-dt_s / tau_u)  # 1 - exp(-dt/tau), exact first-order lag
    a_h = -math.expm1(-dt_s / tau_h)
    dpsi_max = rmax * dt_s
    for i in numba.prange(n):
        k = i * stride
        ce = currents[k, 0]
        cn = currents[k, 1]
        u = state[i, COL_U]
        psi = state[i, COL_PSI]
        if active[i]:
            uref = min(max(speed_ref[i], -umax), umax)
            err = _wrap(heading_ref[i] - psi)
        else:
            uref = 0.0
            err = 0.0
        u_new = u + (uref - u) * a_u
        dpsi = min(max(err * a_h, -dpsi_max), dpsi_max)
        psi_mid = psi + 0.5 * dpsi
        u_mid = 0.5 * (u + u_new)
        state[i, COL_X] += dt_s * (u_mid * math.cos(psi_mid) + ce)
        state[i, COL_Y] += dt_s * (u_mid * math.sin(psi_mid) + cn)
        state[i, COL_PSI] = _wrap(psi + dpsi)
        state[i, COL_U] = u_new
        state[i, COL_V] = 0.0
        state[i, COL_R] = dpsi / dt_s
