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
    BR_ITER,  # noqa: F401 - re-exported: the kernel tests read barrier.BR_ITER
    BR_LAG,
    BR_RANGE,
    BR_SIGMA,
    BR_Z,
)


@numba.njit(cache=True, inline="always")
def _neighbour(e, meas, vel, active, index, p_pos, p_vel, p_age, p_ok, p_act, direct):
    """(ok, q_x, q_y, u_x, u_y, age, active) of candidate e: what i knows of neighbour j."""
    if direct:
        j = index[e]
        return True, meas[j, 0], meas[j, 1], vel[j, 0], vel[j, 1], 0.0, active[j]
    return p_ok[e], p_pos[e, 0], p_pos[e, 1], p_vel[e, 0], p_vel[e, 1], p_age[e], p_act[e]


@numba.njit(cache=True, inline="always")
def _half_plane(i, j, meas, vel, qx, qy, ux, uy, age, act, ugx, ugy, lag, gain, base, dv,
                dead_reckoning):
    """(n_x, n_y, b) of the half-plane n . v >= b of vehicle i against neighbour j."""
    rx = meas[i, 0] - qx
    ry = meas[i, 1] - qy
    wx = vel[i, 0] - ux
    wy = vel[i, 1] - uy
    rx += lag * wx
    ry += lag * wy
    d = math.sqrt(rx * rx + ry * ry)
    if d > 1e-9:
        nx = rx / d
        ny = ry / d
    else:
        nx = 1.0 if i < j else -1.0
        ny = 0.0
    closing = max(0.0, -(nx * wx + ny * wy))
    drift = dv if dead_reckoning else math.sqrt(ux * ux + uy * uy)
    h = d - (base + closing * lag + age * drift)
    if act:
        b = nx * ugx + ny * ugy - 0.5 * gain * h
    else:
        b = nx * ux + ny * uy - gain * h
    return nx, ny, b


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
        ok, qx, qy, ux, uy, age, act = _neighbour(e, meas, vel, active, index, p_pos, p_vel,
                                                  p_age, p_ok, p_act, direct)
        if not ok:
            continue
        rx = meas[i, 0] - qx
        ry = meas[i, 1] - qy
        if rx * rx + ry * ry > rng2:
            continue
        nx, ny, b = _half_plane(i, index[e], meas, vel, qx, qy, ux, uy, age, act, ugx, ugy,
                                lag, gain, base, dv, dead_reckoning)
        cn[e, 0] = nx
        cn[e, 1] = ny
        cn[e, 2] = b
        cn[e, 3] = 1.0
        m += 1
    return m


#: Relative slack of :func:`violated`'s sufficient test (a pair within it is computed).
_SLACK = 1e-6


@numba.njit(cache=True, inline="always")
def violated(i, vx, vy, meas, vel, active, ugx, ugy, offsets, index, p_pos, p_vel, p_age,
             p_ok, p_act, direct, dead_reckoning, barrier):
    """True if the reference (vx, vy) of vehicle i breaks one of its half-planes (exactly
    the test :func:`project` starts with, on the half-planes of :func:`constraints`), with
    nothing written: most vehicles, most steps, need no filtering.

    A pair is computed only if a sufficient test does not already clear it: against an
    active neighbour, n . (u^g - v) <= |u^g - v| =: a, and h >= |r| - 2 lag |w| - base -
    age drift (|r + lag w| >= |r| - lag |w|, closing <= |w|), so the half-plane holds if
    |r| >= 2 a / gain + base + age drift + 2 lag |w|; with |w| <= 1/4 + |w|^2 (m/s) the
    test needs no square root. It is widened by ``_SLACK`` so that rounding never clears a
    pair the exact test would not.
    """
    rng2 = barrier[BR_RANGE] ** 2
    lag = barrier[BR_LAG]
    gain = barrier[BR_GAIN]
    base = barrier[BR_COLLISION] + barrier[BR_Z] * barrier[BR_SIGMA]
    dv = barrier[BR_DV]
    ax = ugx - vx
    ay = ugy - vy
    a = math.sqrt(ax * ax + ay * ay)
    clear0 = (2.0 * a / gain + base + 0.5 * lag) * (1.0 + _SLACK) + _SLACK
    lag2 = 2.0 * lag * (1.0 + _SLACK)
    mx = meas[i, 0]
    my = meas[i, 1]
    vix = vel[i, 0]
    viy = vel[i, 1]
    for e in range(offsets[i], offsets[i + 1]):
        ok, qx, qy, ux, uy, age, act = _neighbour(e, meas, vel, active, index, p_pos, p_vel,
                                                  p_age, p_ok, p_act, direct)
        if not ok:
            continue
        rx = mx - qx
        ry = my - qy
        r2 = rx * rx + ry * ry
        if r2 > rng2:
            continue
        if act:
            wx = vix - ux
            wy = viy - uy
            clear = clear0 + lag2 * (wx * wx + wy * wy)
            if age > 0.0:
                drift = dv if dead_reckoning else math.sqrt(ux * ux + uy * uy)
                clear += age * drift * (1.0 + _SLACK)
            if r2 >= clear * clear:
                continue
        nx, ny, b = _half_plane(i, index[e], meas, vel, qx, qy, ux, uy, age, act, ugx, ugy,
                                lag, gain, base, dv, dead_reckoning)
        if nx * vx + ny * vy < b:
            return True
    return False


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
