"""3-DOF surge-sway-yaw model of the Maritime Robotics Otter USV with its autopilots.

Physics reference: T. I. Fossen, *Handbook of Marine Craft Hydrodynamics and Motion
Control*, 2nd ed., Wiley 2021 (below "F21"), and the Otter model ``vehicles/otter.py`` of
Fossen's Python Vehicle Simulator (below "PVS"), reduced to the horizontal plane
(DOFs 1, 2, 6). Own implementation; every constant below names its source.

Frames: map frame x east / y north; body frame x forward, y to port, z up (so psi is
counter-clockwise from east and r > 0 turns to port). The 3-DOF equations of F21 (NED/FRD)
are invariant under this reflection (v, r, Y, N change sign together) for a port-starboard
symmetric craft, so the published matrices apply unchanged.

Equations (relative velocity nu_r = [u, v, r] through the water; irrotational, constant
current: M_RB nu' + C_RB(nu) nu = M_RB nu_r' + C_RB(nu_r) nu_r, F21 ocean-current
models chapter; PVS otter.py applies the current the same way)::

    eta'  = R(psi) nu_r + [c_e, c_n, 0]                         (paper Eq. 2)
    M nu_r' + C(nu_r) nu_r + D nu_r + d_nl(nu_r) = tau           (F21 Ch. 6, 3-DOF)
    M = [[m11, 0, 0], [0, m22, m23], [0, m23, m33]]             (rigid body + added mass)
    C(nu) nu = [-(m22 v + m23 r) r,  m11 u r,  (m22 v + m23 r) u - m11 u v]
    D = diag(d11, d22, d33);  d_nl = quadratic yaw damping (N_rr = 10 N_r, PVS)
        + strip-theory cross-flow drag in sway/yaw (F21 Ch. 6), integrated exactly over
          the hull (PVS ``crossFlowDrag`` sums 21 points x = -L/2, -L/2 + L/20, ..., L/2,
          each weighted L/20; ``crossflow_strips = n`` is instead the midpoint rule over n
          strips, which converges to the same exact integral)
    tau = [T_p + T_s, 0, l (T_s - T_p)],  T_i = k n_i |n_i|,  n_i' = (n_cmd,i - n_i) / T_n

Against PVS: run side by side with the same propeller commands, PVS's 6-DOF Otter goes 4 %
faster at full thrust and 8 % faster at the 1 m/s command, because its payload weight
(restoring forces of the 6-DOF model) trims the bow down and pushes it forward; without that
term the two agree to 4 digits. This 3-DOF model has no heave, roll or pitch, so no trim.

Because the state holds velocities through the water, the current only enters the
kinematics: a vehicle at rest in the water drifts at exactly the current velocity, and a
vehicle at rest over ground accelerates (through damping) to the current's velocity.

State columns (float64 (N, 10)); 0-5 as in ``usvswarm.vehicles.kinematic``:

====  ===============  =====================================================
col   name             meaning
====  ===============  =====================================================
0-5   x, y, psi, u, v, r (u, v through the water; psi wrapped to [-pi, pi))
6     n_port_radps     actual port (left, y = +0.395 m) propeller speed (rad/s)
7     n_stbd_radps     actual starboard propeller speed (rad/s)
8     z_psi_rads       heading-error integrator of the PI auto-heading (rad s)
9     z_u_m            surge-speed-error integrator of the speed PI (m)
====  ===============  =====================================================

Controllers (run at the internal sub-step, own design in the spirit of F21's autopilots):

* speed PI with steady-state feedforward:
  ``X = d11 u_ref + m11 (kp_u e_u + ki_u z_u)``, ``e_u = u_ref - u``;
* PI auto-heading with yaw-rate feedback (cascade):
  ``r_d = sat(kp_psi e_psi + ki_psi z_psi, r_max)``, ``e_psi = wrap(psi_ref - psi)`` in
  [-pi, pi); ``N = m33 k_r (r_d - r) + d33 r_d + n_rr |r_d| r_d``;
* allocation by the inverse of ``[X, N] = [[1, 1], [-l, l]] [T_p, T_s]`` with yaw priority:
  the differential thrust is clipped first, then the common thrust, to the forward/reverse
  bollard limits; thrust -> shaft speed via ``n = sign(T) sqrt(|T| / k)``;
* anti-windup: conditional integration (an integrator is frozen while its output is
  saturated in the direction of its error; the speed integrator also outside an error band
  of 0.2 m/s, so large reference steps are handled by P + feedforward alone) plus hard
  integrator limits.

Inactive vehicles get zero propeller commands (shafts spin down with T_n) and reset
integrators: they coast, decay and drift with the current.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usvswarm.params.vehicles import (  # noqa: F401 - P_* re-exported for the kernels' users
    G_MPS2,
    KNOT_MPS,
    P_CF,
    P_D11,
    P_D22,
    P_D33,
    P_HMAX,
    P_KI_PSI,
    P_KI_U,
    P_KNEG,
    P_KP_PSI,
    P_KP_U,
    P_KPOS,
    P_KR,
    P_LEN,
    P_LEN_ARRAY,
    P_LEVER,
    P_M11,
    P_M22,
    P_M23,
    P_M33,
    P_NRR,
    P_NSTRIPS,
    P_RMAX,
    P_T_FWD,
    P_T_REV,
    P_TN,
    P_ZPSI_MAX,
    P_ZU_BAND,
    P_ZU_MAX,
    OtterParams,
)
from usvswarm.vehicles.kinematic import (
    COL_PSI,
    COL_R,
    COL_U,
    COL_V,
    COL_X,
    COL_Y,
    _wrap,
    current_stride,
)

__all__ = [
    "OtterParams",
    "otter_step",
    "otter_thrust",
    "OTTER_NX",
    "COL_N_PORT",
    "COL_N_STBD",
    "COL_Z_PSI",
    "COL_Z_U",
]

COL_N_PORT, COL_N_STBD, COL_Z_PSI, COL_Z_U = 6, 7, 8, 9
OTTER_NX = 10
#: vehicles advanced together, sub-step by sub-step, so their work interleaves
OTTER_BLOCK = 32

@numba.njit(cache=True, inline="always")
def _thrust(n, k_pos, k_neg):
    """Propeller thrust T = k n |n| (N), k_pos forward, k_neg reverse (PVS)."""
    if n > 0.0:
        return k_pos * n * n
    return -k_neg * n * n


@numba.njit(cache=True, inline="always")
def _shaft_speed(t, inv_k_pos, inv_k_neg):
    """Inverse of ``_thrust``: n = sign(T) sqrt(|T| / k) (rad/s), given 1 / k."""
    if t >= 0.0:
        return math.sqrt(t * inv_k_pos)
    return -math.sqrt(-t * inv_k_neg)


@numba.njit(cache=True, inline="always")
def _crossflow_piece(a, b, v, r):
    """(int |w| w dx, int x |w| w dx) over [a, b] where w = v + r x keeps one sign.

    Both integrands are cubic or lower there, so 2-point Gauss-Legendre is exact.
    """
    mid = 0.5 * (a + b)
    half = 0.5 * (b - a)
    off = half * 0.5773502691896258  # 1 / sqrt(3)
    x1 = mid - off
    x2 = mid + off
    w1 = v + r * x1
    w2 = v + r * x2
    q1 = abs(w1) * w1
    q2 = abs(w2) * w2
    return half * (q1 + q2), half * (x1 * q1 + x2 * q2)


@numba.njit(cache=True, inline="always")
def _crossflow(v, r, length, n_strips):
    """Strip-theory cross-flow integrals (F21 Ch. 6) over the hull x in [-L/2, L/2]:
    (int |v + x r| (v + x r) dx, int x |v + x r| (v + x r) dx).

    ``n_strips`` = 0: exact (split where v + x r changes sign, Gauss-Legendre per piece);
    ``n_strips`` >= 1: midpoint rule over that many strips (not PVS's sum, which takes 21
    points from -L/2 to L/2 inclusive, each weighted L/20).
    """
    a = -0.5 * length
    b = 0.5 * length
    if n_strips == 0:
        if r != 0.0:
            x0 = -v / r
            if a < x0 < b:
                y1, n1 = _crossflow_piece(a, x0, v, r)
                y2, n2 = _crossflow_piece(x0, b, v, r)
                return y1 + y2, n1 + n2
        return _crossflow_piece(a, b, v, r)
    dx = length / n_strips
    yh = 0.0
    nh = 0.0
    for j in range(n_strips):
        xs = a + (j + 0.5) * dx
        vs = v + xs * r
        q = abs(vs) * vs * dx
        yh += q
        nh += xs * q
    return yh, nh


@numba.njit(cache=True, inline="always")
def _accelerations(u, v, r, t_port, t_stbd, p, inv_m11, inv_det):
    """nu_r' from M nu_r' = tau - C(nu_r) nu_r - D nu_r - d_nl(nu_r) (3-DOF, F21 Ch. 6).

    ``inv_m11`` = 1 / m11, ``inv_det`` = 1 / (m22 m33 - m23^2): M is inverted in closed form.
    """
    m11 = p[P_M11]
    m22 = p[P_M22]
    m23 = p[P_M23]
    m33 = p[P_M33]
    yq, nq = _crossflow(v, r, p[P_LEN], int(p[P_NSTRIPS]))
    yh = -p[P_CF] * yq
    nh = -p[P_CF] * nq
    lever = p[P_LEVER]
    x_force = t_port + t_stbd - p[P_D11] * u + (m22 * v + m23 * r) * r
    y_force = -p[P_D22] * v - m11 * u * r + yh
    n_force = (lever * (t_stbd - t_port) - p[P_D33] * r - p[P_NRR] * abs(r) * r + nh
               - (m22 * v + m23 * r) * u + m11 * u * v)
    udot = x_force * inv_m11
    vdot = (m33 * y_force - m23 * n_force) * inv_det
    rdot = (m22 * n_force - m23 * y_force) * inv_det
    return udot, vdot, rdot


@numba.njit(cache=True, inline="always")
def _reciprocals(p):
    """Reciprocals of the constant divisors (1/m11, 1/(m22 m33 - m23^2), 1/k_pos, 1/k_neg,
    1/(2 l)), computed once per step: explicit, not by fastmath, so the numbers do not
    depend on how the kernel is inlined or threaded."""
    return (1.0 / p[P_M11], 1.0 / (p[P_M22] * p[P_M33] - p[P_M23] * p[P_M23]),
            1.0 / p[P_KPOS], 1.0 / p[P_KNEG], 0.5 / p[P_LEVER])


@numba.njit(cache=True, inline="always")
def _otter_substep(state, i, uref, psiref, ce, cn, on, h, a_n, p, inv):
    """Advance vehicle ``i`` (row of ``state``) by one sub-step of ``h`` s.

    ``inv`` = (1/m11, 1/det, 1/k_pos, 1/k_neg, 1/(2 l)) from :func:`_reciprocals`.
    """
    inv_m11, inv_det, inv_k_pos, inv_k_neg, inv_2lever = inv
    k_pos = p[P_KPOS]
    k_neg = p[P_KNEG]
    t_fwd = p[P_T_FWD]
    t_rev = p[P_T_REV]
    m11 = p[P_M11]
    m33 = p[P_M33]
    d_half_max = 0.5 * (t_fwd + t_rev)
    x = state[i, COL_X]
    y = state[i, COL_Y]
    psi = state[i, COL_PSI]
    u = state[i, COL_U]
    v = state[i, COL_V]
    r = state[i, COL_R]
    n_p = state[i, COL_N_PORT]
    n_s = state[i, COL_N_STBD]
    z_psi = state[i, COL_Z_PSI]
    z_u = state[i, COL_Z_U]
    if on:
        # --- speed PI with steady-state feedforward (X_ff = d11 u_ref) ---
        e_u = uref - u
        x_cmd = p[P_D11] * uref + m11 * (p[P_KP_U] * e_u + p[P_KI_U] * z_u)
        # --- PI auto-heading with yaw-rate loop; error wrapped to [-pi, pi) ---
        e_psi = _wrap(psiref - psi)
        rd_raw = p[P_KP_PSI] * e_psi + p[P_KI_PSI] * z_psi
        rmax = p[P_RMAX]
        rd = min(max(rd_raw, -rmax), rmax)
        n_cmd = (m33 * p[P_KR] * (rd - r) + p[P_D33] * rd
                 + p[P_NRR] * abs(rd) * rd)
        # --- allocation, yaw priority: T_p = c - d, T_s = c + d ---
        d = n_cmd * inv_2lever
        d_sat = min(max(d, -d_half_max), d_half_max)
        c = 0.5 * x_cmd
        c_hi = t_fwd - abs(d_sat)
        c_lo = -t_rev + abs(d_sat)
        c_sat = min(max(c, c_lo), c_hi)
        tp_cmd = c_sat - d_sat
        ts_cmd = c_sat + d_sat
        # --- anti-windup: conditional integration + limits ---
        u_sat = (c > c_hi and e_u > 0.0) or (c < c_lo and e_u < 0.0)
        if abs(e_u) < p[P_ZU_BAND] and not u_sat:
            z_u = min(max(z_u + h * e_u, -p[P_ZU_MAX]), p[P_ZU_MAX])
        yaw_sat = (rd_raw > rmax and e_psi > 0.0) or (rd_raw < -rmax and e_psi < 0.0)
        yaw_sat = yaw_sat or (d != d_sat and d * e_psi > 0.0)
        if not yaw_sat:
            z_psi = min(max(z_psi + h * e_psi, -p[P_ZPSI_MAX]), p[P_ZPSI_MAX])
        np_cmd = _shaft_speed(tp_cmd, inv_k_pos, inv_k_neg)
        ns_cmd = _shaft_speed(ts_cmd, inv_k_pos, inv_k_neg)
    else:
        np_cmd = 0.0
        ns_cmd = 0.0
        z_u = 0.0
        z_psi = 0.0
    # --- propeller dynamics (exact first-order lag, stays within limits) ---
    n_p += (np_cmd - n_p) * a_n
    n_s += (ns_cmd - n_s) * a_n
    t_p = _thrust(n_p, k_pos, k_neg)
    t_s = _thrust(n_s, k_pos, k_neg)
    # --- rigid-body dynamics: midpoint (RK2), thrust held over the sub-step ---
    du1, dv1, dr1 = _accelerations(u, v, r, t_p, t_s, p, inv_m11, inv_det)
    um = u + 0.5 * h * du1
    vm = v + 0.5 * h * dv1
    rm = r + 0.5 * h * dr1
    psim = psi + 0.5 * h * r
    du2, dv2, dr2 = _accelerations(um, vm, rm, t_p, t_s, p, inv_m11, inv_det)
    cps = math.cos(psim)
    sps = math.sin(psim)
    x += h * (um * cps - vm * sps + ce)
    y += h * (um * sps + vm * cps + cn)
    psi = _wrap(psi + h * rm)
    u += h * du2
    v += h * dv2
    r += h * dr2
    state[i, COL_X] = x
    state[i, COL_Y] = y
    state[i, COL_PSI] = psi
    state[i, COL_U] = u
    state[i, COL_V] = v
    state[i, COL_R] = r
    state[i, COL_N_PORT] = n_p
    state[i, COL_N_STBD] = n_s
    state[i, COL_Z_PSI] = z_psi
    state[i, COL_Z_U] = z_u


@numba.njit(cache=True, inline="always")
def otter_step(state, speed_ref, heading_ref, currents, active, dt_s, p):
    """Advance all N Otters by ``dt_s`` in place: autopilots + allocation + 3-DOF dynamics.

    ``currents`` is (1, 2) (same for all) or (N, 2) (per vehicle), east/north m/s. The step
    is split into ``ceil(dt_s / max_substep)`` sub-steps; each runs the controllers, the
    exact first-order propeller lag and a midpoint (RK2) step of the rigid-body dynamics.
    Vehicles are independent: the loop is a ``prange`` (threads when inlined into a
    ``parallel=True`` caller, a plain loop otherwise).
    """
    n_veh = state.shape[0]
    stride = current_stride(currents, n_veh)
    n_sub = max(1, int(math.ceil(dt_s / p[P_HMAX] - 1e-9)))
    h = dt_s / n_sub
    a_n = -math.expm1(-h / p[P_TN])  # exact discretisation of n' = (n_cmd - n) / T_n
    inv = _reciprocals(p)
    n_blocks = (n_veh + OTTER_BLOCK - 1) // OTTER_BLOCK
    for b in numba.prange(n_blocks):
        lo = b * OTTER_BLOCK
        hi = min(lo + OTTER_BLOCK, n_veh)
        # sub-steps outside, vehicles inside: the vehicles of a block are independent
        # dependency chains the CPU overlaps (same operations per vehicle, same numbers)
        for _ in range(n_sub):
            for i in range(lo, hi):
                kc = i * stride
                _otter_substep(state, i, speed_ref[i], heading_ref[i], currents[kc, 0],
                               currents[kc, 1], active[i], h, a_n, p, inv)


def otter_thrust(state: np.ndarray, params: OtterParams | None = None) -> np.ndarray:
    """Actual propeller thrusts (N, 2) [port, starboard] in newtons from an Otter state."""
    params = OtterParams() if params is None else params
    n = np.asarray(state, dtype=np.float64)[:, [COL_N_PORT, COL_N_STBD]]
    return np.where(n > 0.0, params.k_pos_Ns2 * n * n, -params.k_neg_Ns2 * n * n)
