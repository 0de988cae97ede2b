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

Kernel layout: blocks of ``OTTER_BLOCK`` vehicles are copied into a buffer of columns and
sub-stepped there by a branch-free body, so LLVM runs vehicles on SIMD lanes (about 3x the
scalar kernel, same numbers). The module is a little over 400 lines because that body
spells out its branch-free selects and its sin/cos and wrap, and the block driver repeats
its argument lists rather than taking the buffer in an inlined helper (numba's inlining of
array arguments adds reference counting that stops the vectoriser).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usvswarm.numerics import sincos as _sincos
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
#: vehicles advanced together, sub-step by sub-step, in a block-local buffer of columns:
#: the vehicle loop over it has no branches, so LLVM runs it on SIMD lanes (one vehicle
#: per lane; every lane does the same operations, so the numbers do not depend on the lane)
OTTER_BLOCK = 32
_LANES = 4  # a block's vehicle loop runs over a multiple of this (padded with idle vehicles)
# rows of the block buffer (each OTTER_BLOCK long): the 10 state columns, then the inputs
_B_UREF, _B_PSIREF, _B_CE, _B_CN, _B_ON = 10, 11, 12, 13, 14
_B_ROWS = 15

PI = math.pi
TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _wrap_near(a):
    """``_wrap`` (to [-pi, pi)) without branches, bit for bit equal to it for |a| < 3 pi:
    there ``(a + pi) % 2 pi`` is ``a + pi - 2 pi`` (exact) or ``a + pi + 2 pi``."""
    t = a + PI
    w = (t - TWO_PI) - PI if t >= TWO_PI else (t + TWO_PI) - PI
    return a if (a >= -PI) & (a < PI) else w


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _thrust(n, k_pos, k_neg):
    """Propeller thrust T = k n |n| (N), k_pos forward, k_neg reverse (PVS)."""
    k = k_pos if n > 0.0 else -k_neg
    return k * n * n


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _shaft_speed(t, inv_k_pos, inv_k_neg):
    """Inverse of ``_thrust``: n = sign(T) sqrt(|T| / k) (rad/s), given 1 / k."""
    fwd = t >= 0.0
    s = math.sqrt((t if fwd else -t) * (inv_k_pos if fwd else inv_k_neg))
    return s if fwd else -s


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _crossflow_piece(a, b, v, r):
    """(int |w| w dx, int x |w| w dx) over [a, b] where w = v + r x keeps one sign.

    Both integrands are cubic or lower there, so 2-point Gauss-Legendre is exact; a = b
    gives (0, 0).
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


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _crossflow_exact(v, r, a):
    """Exact cross-flow integrals over [a, -a] without branches: split at the sign change
    x0 = -v / r of v + x r when it lies inside, else at x0 = a (an empty first piece)."""
    x0 = -v / (r if r != 0.0 else 1.0)
    x0 = x0 if (r != 0.0) & (a < x0) & (x0 < -a) else a
    y1, n1 = _crossflow_piece(a, x0, v, r)
    y2, n2 = _crossflow_piece(x0, -a, v, r)
    return y1 + y2, n1 + n2


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _crossflow_strips(v, r, a, length, n_strips):
    """Midpoint rule over ``n_strips`` strips of the cross-flow integrals over [a, -a]."""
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


@numba.njit(cache=True, error_model="numpy")
def _crossflow(v, r, length, n_strips):
    """Strip-theory cross-flow integrals (F21 Ch. 6) over the hull x in [-L/2, L/2]:
    (int |v + x r| (v + x r) dx, int x |v + x r| (v + x r) dx).

    ``n_strips`` = 0: exact (split where v + x r changes sign, Gauss-Legendre per piece);
    ``n_strips`` >= 1: midpoint rule over that many strips (not PVS's sum, which takes 21
    points from -L/2 to L/2 inclusive, each weighted L/20).
    """
    if n_strips == 0:
        return _crossflow_exact(v, r, -0.5 * length)
    return _crossflow_strips(v, r, -0.5 * length, length, n_strips)


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _constants(p):
    """The parameters the sub-step uses, as one tuple of floats, with the reciprocals of the
    constant divisors (1/m11, 1/(m22 m33 - m23^2), 1/k_pos, 1/k_neg, 1/(2 l)) computed once
    per step: explicit, not by fastmath, so no number depends on inlining or threads."""
    return (p[P_M11], p[P_M22], p[P_M23], p[P_M33], p[P_D11], p[P_D22], p[P_D33], p[P_NRR],
            p[P_CF], p[P_LEN], p[P_LEVER], p[P_KPOS], p[P_KNEG], p[P_T_FWD], p[P_T_REV],
            p[P_KP_U], p[P_KI_U], p[P_ZU_MAX], p[P_ZU_BAND],
            p[P_KP_PSI], p[P_KI_PSI], p[P_ZPSI_MAX], p[P_KR], p[P_RMAX],
            1.0 / p[P_M11], 1.0 / (p[P_M22] * p[P_M33] - p[P_M23] * p[P_M23]),
            1.0 / p[P_KPOS], 1.0 / p[P_KNEG], 0.5 / p[P_LEVER])


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _accelerations(u, v, r, t_port, t_stbd, yq, nq, q):
    """nu_r' from M nu_r' = tau - C(nu_r) nu_r - D nu_r - d_nl(nu_r) (3-DOF, F21 Ch. 6),
    given the cross-flow integrals (yq, nq); M is inverted in closed form (1/m11, 1/det)."""
    (m11, m22, m23, m33, d11, d22, d33, nrr, cf, _, lever, _, _, _, _,
     _, _, _, _, _, _, _, _, _, inv_m11, inv_det, _, _, _) = q
    yh = -cf * yq
    nh = -cf * nq
    x_force = t_port + t_stbd - d11 * u + (m22 * v + m23 * r) * r
    y_force = -d22 * v - m11 * u * r + yh
    n_force = (lever * (t_stbd - t_port) - d33 * r - nrr * abs(r) * r + nh
               - (m22 * v + m23 * r) * u + m11 * u * v)
    udot = x_force * inv_m11
    vdot = (m33 * y_force - m23 * n_force) * inv_det
    rdot = (m22 * n_force - m23 * y_force) * inv_det
    return udot, vdot, rdot


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _otter_substep(x, y, psi, u, v, r, n_p, n_s, z_psi, z_u, uref, psiref, ce, cn, on,
                   h, a_n, n_strips, q):
    """One sub-step of ``h`` s of one vehicle (state in, state out; ``on`` 1.0 / 0.0).

    No branches: both outcomes of every condition are computed and one is selected, so
    LLVM can run vehicles on SIMD lanes. ``q`` from :func:`_constants`.
    """
    (m11, _, _, m33, d11, _, d33, nrr, _, length, _, k_pos, k_neg, t_fwd, t_rev,
     kp_u, ki_u, zu_max, zu_band, kp_psi, ki_psi, zpsi_max, kr, rmax,
     _, _, inv_k_pos, inv_k_neg, inv_2lever) = q
    d_half_max = 0.5 * (t_fwd + t_rev)
    # --- speed PI with steady-state feedforward (X_ff = d11 u_ref) ---
    e_u = uref - u
    x_cmd = d11 * uref + m11 * (kp_u * e_u + ki_u * z_u)
    # --- PI auto-heading with yaw-rate loop; error wrapped to [-pi, pi) ---
    e_psi = _wrap_near(psiref - psi)
    rd_raw = kp_psi * e_psi + ki_psi * z_psi
    rd = min(max(rd_raw, -rmax), rmax)
    n_cmd = m33 * kr * (rd - r) + d33 * rd + nrr * abs(rd) * rd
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
    u_sat = ((c > c_hi) & (e_u > 0.0)) | ((c < c_lo) & (e_u < 0.0))
    z_u_new = min(max(z_u + h * e_u, -zu_max), zu_max)
    z_u = z_u_new if (abs(e_u) < zu_band) & (not u_sat) else z_u
    yaw_sat = (((rd_raw > rmax) & (e_psi > 0.0)) | ((rd_raw < -rmax) & (e_psi < 0.0))
               | ((d != d_sat) & (d * e_psi > 0.0)))
    z_psi_new = min(max(z_psi + h * e_psi, -zpsi_max), zpsi_max)
    z_psi = z_psi if yaw_sat else z_psi_new
    np_cmd = _shaft_speed(tp_cmd, inv_k_pos, inv_k_neg)
    ns_cmd = _shaft_speed(ts_cmd, inv_k_pos, inv_k_neg)
    # --- inactive: zero commands, integrators reset ---
    act = on != 0.0
    np_cmd = np_cmd if act else 0.0
    ns_cmd = ns_cmd if act else 0.0
    z_u = z_u if act else 0.0
    z_psi = z_psi if act else 0.0
    # --- propeller dynamics (exact first-order lag, stays within limits) ---
    n_p += (np_cmd - n_p) * a_n
    n_s += (ns_cmd - n_s) * a_n
    t_p = _thrust(n_p, k_pos, k_neg)
    t_s = _thrust(n_s, k_pos, k_neg)
    # --- rigid-body dynamics: midpoint (RK2), thrust held over the sub-step ---
    a = -0.5 * length
    if n_strips == 0:
        yq, nq = _crossflow_exact(v, r, a)
    else:
        yq, nq = _crossflow_strips(v, r, a, length, n_strips)
    du1, dv1, dr1 = _accelerations(u, v, r, t_p, t_s, yq, nq, q)
    um = u + 0.5 * h * du1
    vm = v + 0.5 * h * dv1
    rm = r + 0.5 * h * dr1
    psim = psi + 0.5 * h * r
    if n_strips == 0:
        yq, nq = _crossflow_exact(vm, rm, a)
    else:
        yq, nq = _crossflow_strips(vm, rm, a, length, n_strips)
    du2, dv2, dr2 = _accelerations(um, vm, rm, t_p, t_s, yq, nq, q)
    sps, cps = _sincos(psim)
    x += h * (um * cps - vm * sps + ce)
    y += h * (um * sps + vm * cps + cn)
    psi = _wrap_near(psi + h * rm)
    u += h * du2
    v += h * dv2
    r += h * dr2
    return x, y, psi, u, v, r, n_p, n_s, z_psi, z_u


@numba.njit(cache=True, error_model="numpy")
def _advance_block(buf, n_lanes, n_sub, h, a_n, n_strips, q):
    """``n_sub`` sub-steps of the ``n_lanes`` vehicles of a block buffer (rows of
    ``OTTER_BLOCK``: state columns 0-9, then u_ref, psi_ref, c_e, c_n, on), in place.

    A separate function, not inlined by numba (an inlined array argument brings reference
    counting calls into the loop, which stops LLVM's vectoriser): its vehicle loops touch
    only ``buf``, at compile-time row offsets, and call nothing, so LLVM vectorises them.
    A full block with the exact cross-flow integral runs lanes j and j + OTTER_BLOCK / 2 in
    one iteration (two independent dependency chains for the out-of-order core; 5 % faster).
    ``error_model="numpy"``: the one division (the cross-flow split point) has no
    ZeroDivisionError branch; its divisor is never 0.
    """
    B = OTTER_BLOCK
    H = OTTER_BLOCK // 2
    for _ in range(n_sub):
        if n_strips == 0 and n_lanes == B:
            for j in range(H):
                out = _otter_substep(
                    buf[j], buf[B + j], buf[2 * B + j], buf[3 * B + j], buf[4 * B + j],
                    buf[5 * B + j], buf[6 * B + j], buf[7 * B + j], buf[8 * B + j],
                    buf[9 * B + j], buf[_B_UREF * B + j], buf[_B_PSIREF * B + j],
                    buf[_B_CE * B + j], buf[_B_CN * B + j], buf[_B_ON * B + j],
                    h, a_n, 0, q)
                k = j + H
                out2 = _otter_substep(
                    buf[k], buf[B + k], buf[2 * B + k], buf[3 * B + k], buf[4 * B + k],
                    buf[5 * B + k], buf[6 * B + k], buf[7 * B + k], buf[8 * B + k],
                    buf[9 * B + k], buf[_B_UREF * B + k], buf[_B_PSIREF * B + k],
                    buf[_B_CE * B + k], buf[_B_CN * B + k], buf[_B_ON * B + k],
                    h, a_n, 0, q)
                for c in range(OTTER_NX):
                    buf[c * B + j] = out[c]
                for c in range(OTTER_NX):
                    buf[c * B + k] = out2[c]
        elif n_strips == 0:  # the literal 0, not n_strips: the tail block vectorises too
            # (merged into the loop below, 20 Otters take 8.9 instead of 3.4 us a step)
            for j in range(n_lanes):
                out = _otter_substep(
                    buf[j], buf[B + j], buf[2 * B + j], buf[3 * B + j], buf[4 * B + j],
                    buf[5 * B + j], buf[6 * B + j], buf[7 * B + j], buf[8 * B + j],
                    buf[9 * B + j], buf[_B_UREF * B + j], buf[_B_PSIREF * B + j],
                    buf[_B_CE * B + j], buf[_B_CN * B + j], buf[_B_ON * B + j],
                    h, a_n, 0, q)
                for c in range(OTTER_NX):
                    buf[c * B + j] = out[c]
        else:
            for j in range(n_lanes):
                out = _otter_substep(
                    buf[j], buf[B + j], buf[2 * B + j], buf[3 * B + j], buf[4 * B + j],
                    buf[5 * B + j], buf[6 * B + j], buf[7 * B + j], buf[8 * B + j],
                    buf[9 * B + j], buf[_B_UREF * B + j], buf[_B_PSIREF * B + j],
                    buf[_B_CE * B + j], buf[_B_CN * B + j], buf[_B_ON * B + j],
                    h, a_n, n_strips, q)
                for c in range(OTTER_NX):
                    buf[c * B + j] = out[c]


@numba.njit(cache=True, inline="always")
def otter_step(state, speed_ref, heading_ref, currents, active, dt_s, p):
    """Advance all N Otters by ``dt_s`` in place: autopilots + allocation + 3-DOF dynamics.

    ``currents`` is (1, 2) (same for all) or (N, 2) (per vehicle), east/north m/s. The step
    is split into ``ceil(dt_s / max_substep)`` sub-steps; each runs the controllers, the
    exact first-order propeller lag and a midpoint (RK2) step of the rigid-body dynamics.
    Vehicles are independent: they are advanced in blocks of ``OTTER_BLOCK`` (copied into a
    buffer of columns, sub-stepped there together, copied back); the loop over blocks is a
    ``prange`` (threads when inlined into a ``parallel=True`` caller, a plain loop
    otherwise). A heading outside [-pi, pi) or a heading reference outside [-2 pi, 2 pi) is
    wrapped first (the same angle).
    """
    n_veh = state.shape[0]
    stride = current_stride(currents, n_veh)
    n_sub = max(1, int(math.ceil(dt_s / p[P_HMAX] - 1e-9)))
    h = dt_s / n_sub
    a_n = -math.expm1(-h / p[P_TN])  # exact discretisation of n' = (n_cmd - n) / T_n
    n_strips = int(p[P_NSTRIPS])
    q = _constants(p)
    B = OTTER_BLOCK
    n_blocks = (n_veh + B - 1) // B
    for b in numba.prange(n_blocks):
        lo = b * B
        m = min(B, n_veh - lo)
        n_lanes = min(B, (m + _LANES - 1) // _LANES * _LANES)
        buf = np.empty(_B_ROWS * B)
        for j in range(m):
            i = lo + j
            kc = i * stride
            for c in range(OTTER_NX):
                buf[c * B + j] = state[i, c]
            psi = state[i, COL_PSI]
            if not (-PI <= psi < PI):
                buf[COL_PSI * B + j] = _wrap(psi)
            psiref = heading_ref[i]
            if not (-TWO_PI <= psiref < TWO_PI):
                psiref = _wrap(psiref)
            buf[_B_UREF * B + j] = speed_ref[i]
            buf[_B_PSIREF * B + j] = psiref
            buf[_B_CE * B + j] = currents[kc, 0]
            buf[_B_CN * B + j] = currents[kc, 1]
            buf[_B_ON * B + j] = 1.0 if active[i] else 0.0
        for j in range(m, n_lanes):  # idle lanes: a vehicle at rest, switched off
            for c in range(_B_ROWS):
                buf[c * B + j] = 0.0
        _advance_block(buf, n_lanes, n_sub, h, a_n, n_strips, q)
        for j in range(m):
            for c in range(OTTER_NX):
                state[lo + j, c] = buf[c * B + j]


def otter_thrust(state: np.ndarray, params: OtterParams | None = None) -> np.ndarray:
    """Actual propeller thrusts (N, 2) [port, starboard] in newtons from an Otter state."""
    params = OtterParams() if params is None else params
    n = np.asarray(state, dtype=np.float64)[:, [COL_N_PORT, COL_N_STBD]]
    return np.where(n > 0.0, params.k_pos_Ns2 * n * n, -params.k_neg_Ns2 * n * n)
