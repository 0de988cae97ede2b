"""Reference shaping between guidance and the vehicles' autopilots (issue #10 item 3).

A saturated second-order heading reference model and an acceleration-limited speed
reference (Fossen 2021, Sect. 12.1; parameters and decision in
:class:`usvswarm.params.reference.ReferenceParams`). State per vehicle: ``ref_state``
(N, 3) = psi_d (rad), r_d (rad/s), u_d (m/s). Lost vehicles keep their raw references.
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
    """Initial (N, 3) shaping state: the vehicles' headings, zero rate, their speeds."""
    h = np.asarray(headings, float).reshape(-1)
    out = np.zeros((h.shape[0], 3))
    out[:, 0] = h
    out[:, 2] = np.broadcast_to(np.asarray(speeds, float), h.shape)
    return out


@numba.njit(cache=True, inline="always")
def _wrap(a):
    """Angle to [-pi, pi)."""
    if -math.pi <= a < math.pi:
        return a
    return (a + math.pi) % TWO_PI - math.pi


@numba.njit(cache=True, inline="always")
def shape_one(i, speed_ref, heading_ref, ref_state, dt, rp):
    """Advance vehicle i's shaped references by dt towards the raw ones; in place."""
    omega = rp[RF_OMEGA]
    zeta = rp[RF_ZETA]
    rate = rp[RF_RATE]
    acc = rp[RF_ACCEL]
    psi_d = ref_state[i, 0]
    r_d = ref_state[i, 1]
    a = omega * omega * _wrap(heading_ref[i] - psi_d) - 2.0 * zeta * omega * r_d
    a = min(max(a, -acc), acc)
    r_d = min(max(r_d + a * dt, -rate), rate)
    psi_d = _wrap(psi_d + r_d * dt)
    du = speed_ref[i] - ref_state[i, 2]
    lim = rp[RF_SPEED_ACCEL] * dt
    u_d = ref_state[i, 2] + min(max(du, -lim), lim)
    ref_state[i, 0] = psi_d
    ref_state[i, 1] = r_d
    ref_state[i, 2] = u_d
    heading_ref[i] = psi_d
    speed_ref[i] = u_d


@numba.njit(cache=True, inline="always")
def shape_references(speed_ref, heading_ref, active, ref_state, dt, rp, cmd_h):
    """Shape every active vehicle's references in place (``prange`` over vehicles) and, in
    the same pass, the heading the autopilot gets into ``cmd_h`` (N,): the shaped reference
    plus the lead r_d ``RF_LEAD`` (s); a (0,) ``cmd_h``: none."""
    lead = rp[RF_LEAD]
    command = cmd_h.shape[0] > 0
    for i in numba.prange(speed_ref.shape[0]):
        if active[i]:
            shape_one(i, speed_ref, heading_ref, ref_state, dt, rp)
        else:
            ref_state[i, 0] = heading_ref[i]
            ref_state[i, 1] = 0.0
            ref_state[i, 2] = speed_ref[i]
        if command:
            cmd_h[i] = heading_ref[i] + lead * ref_state[i, 1]
