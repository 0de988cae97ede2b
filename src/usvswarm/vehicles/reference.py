"""Reference shaping between guidance and the vehicles' autopilots (issue #10 item 3).

A saturated second-order heading reference model and an acceleration-limited speed
reference (Fossen 2021, Sect. 12.1; parameters and decision in
:class:`usvswarm.params.reference.ReferenceParams`). State per vehicle: ``ref_state``
(3, N), rows psi_d (rad), r_d (rad/s), u_d (m/s). Lost vehicles keep their raw references.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usvswarm.params.reference import (
    RF_ACCEL,
    RF_LEAD,
    RF_OMEGA,
    RF_RATE,
    RF_SPEED_ACCEL,
    RF_ZETA,
)

TWO_PI = 2.0 * math.pi


def reference_state(headings, speeds) -> np.ndarray:
    """Initial (3, N) shaping state, rows psi_d, r_d, u_d: the vehicles' headings, zero
    rate, their speeds (rows of their own: the shaping loop vectorises)."""
    h = np.asarray(headings, float).reshape(-1)
    out = np.zeros((3, h.shape[0]))
    out[0] = h
    out[2] = np.broadcast_to(np.asarray(speeds, float), h.shape)
    return out


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _wrap(a):
    """Angle to [-pi, pi)."""
    if -math.pi <= a < math.pi:
        return a
    return (a + math.pi) % TWO_PI - math.pi


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _wrap_near(a):
    """(:func:`_wrap` of a, True) for a in [-3 pi, 3 pi) (to rounding), where one period
    is added or taken: the same operations as Python's float ``%`` there (``fmod`` of
    a + pi is exact in that range), so the same bits, and no branch (the shaping loop
    vectorises); (anything, False) elsewhere and for an infinite a (NaN: (NaN, True))."""
    x = a + math.pi
    lo = x + TWO_PI
    hi = x - TWO_PI
    w = lo if x < 0.0 else (hi if x >= TWO_PI else x)
    inside = (-math.pi <= a) & (a < math.pi)
    ok = (x >= -TWO_PI) & (x < 2.0 * TWO_PI) | (x != x)
    return (a if inside else w - math.pi), ok


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _advance(psi_d, r_d, u_0, psi_r, u_r, dt, omega, zeta, rate, acc, lim, wrap_near):
    """One step of the heading model and the speed limit from (psi_d, r_d, u_0) towards
    (psi_r, u_r): (psi_d, r_d, u_d, ok); with ``wrap_near``, ``ok`` False if an angle was
    out of :func:`_wrap_near`'s range (then redo with ``wrap_near`` False)."""
    if wrap_near:
        e, ok1 = _wrap_near(psi_r - psi_d)
    else:
        e, ok1 = _wrap(psi_r - psi_d), True
    a = omega * omega * e - 2.0 * zeta * omega * r_d
    a = min(max(a, -acc), acc)
    r_d = min(max(r_d + a * dt, -rate), rate)
    if wrap_near:
        psi_d, ok2 = _wrap_near(psi_d + r_d * dt)
    else:
        psi_d, ok2 = _wrap(psi_d + r_d * dt), True
    u_d = u_0 + min(max(u_r - u_0, -lim), lim)
    return psi_d, r_d, u_d, ok1 & ok2


@numba.njit(cache=True, inline="always")
def shape_references(speed_ref, heading_ref, active, ref_state, dt, rp, cmd_h):
    """Shape every active vehicle's references in place (``prange`` over vehicles) and, in
    the same pass, the heading the autopilot gets into ``cmd_h`` (N,): the shaped reference
    plus the lead r_d ``RF_LEAD`` (s); a (0,) ``cmd_h``: none. ``ref_state`` (3, N): see
    :func:`reference_state`; a lost vehicle's state is its raw references (rate 0).

    The loop has no branch (it vectorises): a vehicle whose angles are beyond one period of
    [-pi, pi) (a heading given unwrapped) keeps its state there, and a second pass, run
    only then, shapes it with the general wrap: the same numbers either way."""
    omega = rp[RF_OMEGA]
    zeta = rp[RF_ZETA]
    rate = rp[RF_RATE]
    acc = rp[RF_ACCEL]
    lim = rp[RF_SPEED_ACCEL] * dt
    lead = rp[RF_LEAD]
    command = cmd_h.shape[0] > 0
    n = speed_ref.shape[0]
    far = 0
    for i in numba.prange(n):
        p0 = ref_state[0, i]
        r0 = ref_state[1, i]
        u0 = ref_state[2, i]
        h = heading_ref[i]
        u = speed_ref[i]
        psi_d, r_d, u_d, ok = _advance(p0, r0, u0, h, u, dt, omega, zeta, rate, acc, lim, True)
        a = active[i]
        keep = a & (not ok)  # beyond one period: the second pass
        far += keep
        psi_d = (p0 if keep else psi_d) if a else h
        r_d = (r0 if keep else r_d) if a else 0.0
        u_d = (u0 if keep else u_d) if a else u
        ref_state[0, i] = psi_d
        ref_state[1, i] = r_d
        ref_state[2, i] = u_d
        heading_ref[i] = h if keep else psi_d
        speed_ref[i] = u if keep else u_d
        if command:
            cmd_h[i] = psi_d + lead * r_d
    if far == 0:
        return
    for i in range(n):
        if not active[i]:
            continue
        p0 = ref_state[0, i]
        r0 = ref_state[1, i]
        u0 = ref_state[2, i]
        h = heading_ref[i]
        u = speed_ref[i]
        if _advance(p0, r0, u0, h, u, dt, omega, zeta, rate, acc, lim, True)[3]:
            continue
        psi_d, r_d, u_d, _ = _advance(p0, r0, u0, h, u, dt, omega, zeta, rate, acc, lim, False)
        ref_state[0, i] = psi_d
        ref_state[1, i] = r_d
        ref_state[2, i] = u_d
        heading_ref[i] = psi_d
        speed_ref[i] = u_d
        if command:
            cmd_h[i] = psi_d + lead * r_d
