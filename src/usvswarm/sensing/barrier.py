"""The safety filter of ``safety = "barrier"``: a minimally invasive change of each
vehicle's velocity reference that keeps every neighbour outside an uncertainty- and
lag-aware margin (control barrier function; Wang, Ames & Egerstedt 2017, IEEE T-RO 33(3)).

For vehicle i and each neighbour j it perceives within ``range_m`` (position p^_j, velocity
v^_j, age a_j, all from :mod:`usvswarm.sensing.comm`):

* lag: positions are predicted ``lag_s`` ahead with the measured velocities,
  r = (p_i - p^_j) + lag (v_i - v^_j), d = |r|, n = r / d (the vehicle reaches a new
  reference only after its response time);
* margin D_ij = collision_m + z sigma + closing lag + a_j dv, with sigma the pair's
  relative position error std along n (GNSS or relative sensor, ``pair_sigma_m``),
  closing = max(0, -n . (v_i - v^_j)), and dv = ``velocity_uncertainty_mps`` when the state
  is dead-reckoned (|v^_j| when it is held);
* barrier h = d - D and the constraint n . (v - c) >= -gain h / 2 (responsibility shared
  with a neighbour that runs the same filter; c = u^g, the common term, which does not
  change the pair's distance) or n . (v - v^_j) >= -gain h (a lost neighbour: all of it).

The reference v is projected (Euclidean, i.e. minimally changed) on the intersection of
these half-planes by Dykstra's cyclic projections, ``iterations`` passes; a reference that
already satisfies them is returned unchanged (the usual case: the filter acts only when a
pair is about to breach its margin). With ideal sensing and the paper's spacing (>= 7 m,
margin 2 m + closing lag) the constraints are inactive, so the paper's figures of merit
are kept.
"""

from __future__ import annotations

import math

import numba

from usvswarm.params.sensing import (
    BR_COLLISION,
    BR_DV,
    BR_GAIN,
    BR_LAG,
    BR_RANGE,
    BR_SIGMA,
    BR_Z,
)


@numba.njit(cache=True, inline="always")
def constraints(i, meas, vel, active, ugx, ugy, offsets, index, p_pos, p_vel, p_age, p_ok,
                p_act, direct, dead_reckoning, barrier, cn):
    """Half-planes n . v >= b of vehicle i into ``cn[e] = (n_x, n_y, b, on)``; count on.

    ``direct``: ideal sensing, neighbour j is where it measures itself (``meas[j]``,
    ``vel[j]``, ``active[j]``, age 0) and the ``p_*`` arrays are not read.
    """
    rng2 = barrier[BR_RANGE] ** 2
    lag = barrier[BR_LAG]
    gain = barrier[BR_GAIN]
    base = barrier[BR_COLLISION] + barrier[BR_Z] * barrier[BR_SIGMA]
    dv = barrier[BR_DV]
    m = 0
    for e in range(offsets[i], offsets[i + 1]):
        cn[e, 3] = 0.0
        if direct:
            j = index[e]
            qx = meas[j, 0]
            qy = meas[j, 1]
            ux = vel[j, 0]
            uy = vel[j, 1]
            age = 0.0
            act = active[j]
        else:
            if not p_ok[e]:
                continue
            qx = p_pos[e, 0]
            qy = p_pos[e, 1]
            ux = p_vel[e, 0]
            uy = p_vel[e, 1]
            age = p_age[e]
            act = p_act[e]
        rx = meas[i, 0] - qx
        ry = meas[i, 1] - qy
        if rx * rx + ry * ry > rng2:
            continue
        wx = vel[i, 0] - ux
        wy = vel[i, 1] - uy
        rx += lag * wx
        ry += lag * wy
        d = math.sqrt(rx * rx + ry * ry)
        if d > 1e-9:
            nx = rx / d
            ny = ry / d
        else:
            nx = 1.0 if i < index[e] else -1.0
            ny = 0.0
        closing = max(0.0, -(nx * wx + ny * wy))
        drift = dv if dead_reckoning else math.sqrt(ux * ux + uy * uy)
        h = d - (base + closing * lag + age * drift)
        if act:
            b = nx * ugx + ny * ugy - 0.5 * gain * h
        else:
            b = nx * ux + ny * uy - gain * h
        cn[e, 0] = nx
        cn[e, 1] = ny
        cn[e, 2] = b
        cn[e, 3] = 1.0
        m += 1
    return m


@numba.njit(cache=True, inline="always")
def project(i, vx, vy, offsets, cn, corr, iterations):
    """Dykstra's projection of (vx, vy) on {v : n_e . v >= b_e, e on}; unchanged if inside."""
    lo = offsets[i]
    hi = offsets[i + 1]
    inside = True
    for e in range(lo, hi):
        if cn[e, 3] != 0.0 and cn[e, 0] * vx + cn[e, 1] * vy < cn[e, 2]:
            inside = False
            break
    if inside:
        return vx, vy, False
    for e in range(lo, hi):
        corr[e, 0] = 0.0
        corr[e, 1] = 0.0
    for _ in range(iterations):
        for e in range(lo, hi):
            if cn[e, 3] == 0.0:
                continue
            # y = x + correction; project y on the half-plane; new correction = y - P(y)
            yx = vx + corr[e, 0]
            yy = vy + corr[e, 1]
            s = cn[e, 0] * yx + cn[e, 1] * yy - cn[e, 2]
            if s < 0.0:
                px = yx - s * cn[e, 0]
                py = yy - s * cn[e, 1]
            else:
                px = yx
                py = yy
            corr[e, 0] = yx - px
            corr[e, 1] = yy - py
            vx = px
            vy = py
    return vx, vy, True
