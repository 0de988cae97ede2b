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
  is dead-reckoned (|v^_j| + dv when it is held);
* barrier h = d - D and the constraint n . (v - c) >= -gain h / 2 (responsibility shared
  with a neighbour that runs the same filter; c = u^g, the common term, which does not
  change the pair's distance) or n . (v - v^_j) >= -gain h (a lost neighbour: all of it);
  inside the margin (h < 0) the right-hand side is capped at ``recovery_mps``, the
  separation speed demanded (the screens below test the uncapped half-planes, which
  imply the capped ones).

The reference v is projected (Euclidean, i.e. minimally changed) on the intersection of
these half-planes by Dykstra's cyclic projections, ``iterations`` passes; a reference that
already satisfies them is returned unchanged (the usual case: the filter acts only when a
pair is about to breach its margin). Half-planes with no common point (a vehicle hemmed in
inside its margins) get the reference that breaks them least (summed squares) instead.
With ideal sensing and the paper's spacing (>= 7 m, margin 2 m + closing lag) the
constraints are inactive, so the paper's figures of merit are kept.

With ideal sensing the screen runs over the guidance's Verlet list
(:func:`usvswarm.sensing.stage.barrier_stage_slots`), and a screened vehicle keeps a slack
bound, the least kappa_ij = gain/2 (d - margin - lag |w|) over its candidates: while its
|v - u^g| stays below that bound, lowered each step by the most relative motion can have
taken from it, no half-plane can break and the screen is skipped (no result changes);
a new Verlet list keeps the bounds by vehicle (pairs new to a list were far apart).
A full screen also marks the candidates whose kappa is within a band of |v - u^g| as near
and keeps the least kappa of the others (the far bound): past its slack bound but within
the far bound, a vehicle is screened on its near candidates only.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba.cpython.unsafe.numbers import trailing_zeros

from usvswarm.params.sensing import (
    BR_COLLISION,
    BR_DV,
    BR_GAIN,
    BR_ITER,  # noqa: F401 - re-exported: the kernel tests read barrier.BR_ITER
    BR_LAG,
    BR_RANGE,
    BR_RECOVERY,
    BR_SIGMA,
    BR_Z,
)


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _drift(ux, uy, dv, dead_reckoning):
    """How fast (m/s) what is known of a neighbour (its last heard velocity ``u``) drifts
    from where it is: dv when dead-reckoned, |u| + dv when held (the half-plane and its
    screen, :func:`_half_plane` and :func:`_screen`, share it)."""
    return dv if dead_reckoning else dv + math.sqrt(ux * ux + uy * uy)


@numba.njit(cache=True)
def _half_plane(rx, ry, wx, wy, ux, uy, age, act, tie, ugx, ugy, lag, gain, base, dv,
                dead_reckoning, recovery):
    """(n_x, n_y, b) of the half-plane n . v >= b of a vehicle against one neighbour.

    ``r = (rx, ry)`` = p_i - p^_j and ``w`` = v_i - v^_j (measured), ``u`` = v^_j, ``age``
    and ``act`` what is known of j; ``tie`` (+1 if i < j else -1) orients n for coincident
    predicted positions; inside the margin the separation demanded is at most ``recovery``.
    """
    rx += lag * wx
    ry += lag * wy
    d = math.sqrt(rx * rx + ry * ry)
    apart = d > 1e-9
    dd = d if apart else 1.0
    nx = rx / dd if apart else tie
    ny = ry / dd if apart else 0.0
    closing = max(0.0, -(nx * wx + ny * wy))
    drift = _drift(ux, uy, dv, dead_reckoning)
    h = d - (base + closing * lag + age * drift)
    b_shared = nx * ugx + ny * ugy + min(-0.5 * gain * h, recovery)
    b_whole = nx * ux + ny * uy + min(-gain * h, recovery)
    return nx, ny, b_shared if act else b_whole


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def barrier_terms(barrier):
    """(range^2, lag, gain, base margin collision + z sigma, velocity uncertainty)."""
    return (barrier[BR_RANGE] ** 2, barrier[BR_LAG], barrier[BR_GAIN],
            barrier[BR_COLLISION] + barrier[BR_Z] * barrier[BR_SIGMA], barrier[BR_DV])


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def constraints(i, lo, hi, meas, vel, index, p_pos, p_vel, p_age, p_ok, p_act, ugx, ugy,
                dead_reckoning, barrier, cn):
    """Half-planes n . v >= b of vehicle i against its candidates e in [lo, hi) (vehicle
    ``index[e]``, known to i as ``p_*[e]``: position, velocity, age, heard at all, active;
    see :func:`usvswarm.sensing.stage.fill_direct` for ideal sensing) into
    ``cn[e] = (n_x, n_y, b, on)``; returns how many are on."""
    rng2, lag, gain, base, dv = barrier_terms(barrier)
    recovery = barrier[BR_RECOVERY]
    m = 0
    for e in range(lo, hi):
        cn[e, 3] = 0.0
        ux = p_vel[e, 0]
        uy = p_vel[e, 1]
        rx = meas[i, 0] - p_pos[e, 0]
        ry = meas[i, 1] - p_pos[e, 1]
        if not p_ok[e] or rx * rx + ry * ry > rng2:
            continue
        nx, ny, b = _half_plane(rx, ry, vel[i, 0] - ux, vel[i, 1] - uy, ux, uy, p_age[e],
                                p_act[e], 1.0 if i < index[e] else -1.0, ugx, ugy, lag, gain,
                                base, dv, dead_reckoning, recovery)
        cn[e, 0] = nx
        cn[e, 1] = ny
        cn[e, 2] = b
        cn[e, 3] = 1.0
        m += 1
    return m


#: tolerance of the screen :func:`_maybe_broken` (relative to the pair's d^2 + 1)
SCREEN_TOL = 1e-9


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _maybe_broken(rx, ry, wx, wy, ux, uy, age, act, vx, vy, ugx, ugy, rng2, lag, gain, base,
                  drift):
    """True if the half-plane of :func:`_half_plane` may be broken by v (the pair within
    range): its test n . v < b multiplied by d = |r + lag w| > 0, so one square root and no
    division, widened by ``SCREEN_TOL`` so that rounding never clears a broken one; a pair
    at d ~ 0 is always screened in. Scalar arguments only: the screening loops vectorise.
    """
    in_range = rx * rx + ry * ry <= rng2
    rx += lag * wx
    ry += lag * wy
    d2 = rx * rx + ry * ry
    d = math.sqrt(d2)
    hd = d2 - (base + age * drift) * d - lag * max(0.0, -(rx * wx + ry * wy))  # h d
    lhs_shared = rx * (vx - ugx) + ry * (vy - ugy)
    lhs_whole = rx * (vx - ux) + ry * (vy - uy)
    lhs = lhs_shared if act else lhs_whole
    rhs = -0.5 * gain * hd if act else -gain * hd
    return in_range & ((d2 < 1e-18) | (lhs < rhs + SCREEN_TOL * (d2 + 1.0)))


@numba.njit(cache=True, error_model="numpy")
def _screen(i, vx, vy, lo, hi, meas, vel, p_pos, p_vel, p_age, p_ok, p_act, ugx, ugy, rng2, lag,
            gain, base, dv, dead_reckoning):
    """How many half-planes of vehicle i (candidates [lo, hi) as it knows them, ``p_*``) the
    reference (vx, vy) may break (:func:`_maybe_broken`)."""
    mx = meas[i, 0]
    my = meas[i, 1]
    vix = vel[i, 0]
    viy = vel[i, 1]
    c = 0
    for e in range(lo, hi):
        ux = p_vel[e, 0]
        uy = p_vel[e, 1]
        drift = _drift(ux, uy, dv, dead_reckoning)
        c += p_ok[e] & _maybe_broken(mx - p_pos[e, 0], my - p_pos[e, 1], vix - ux, viy - uy,
                                     ux, uy, p_age[e], p_act[e], vx, vy, ugx, ugy, rng2, lag,
                                     gain, base, drift)
    return c


#: fixed-point unit of the slack bound (1/KEY_SCALE m/s): integer min-reductions vectorise,
#: floating-point ones do not in numba
KEY_SCALE = float(2**20)
#: clamp of the bound in KEY_SCALE units (+-1024 m/s)
KEY_CLAMP = float(2**30)


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _bound_key(rx, ry, wx, wy, lag, half_gain, base, inv_base):
    """kappa_ij = gain/2 (d - base - lag |w|) - 2 SCREEN_TOL (d + 1/base) (d = |r + lag w|)
    in ``KEY_SCALE`` units, rounded down. A reference with |v - u^g| <= kappa_ij keeps the
    pair's shared half-plane with room to spare: n . (v - u^g) >= -|v - u^g| >=
    -gain/2 (d - base - lag closing) + 2 SCREEN_TOL (d + 1/d) (kappa_ij > 0 needs d > base),
    so :func:`_maybe_broken`, whose test is widened by SCREEN_TOL (d^2 + 1), clears it too."""
    px = rx + lag * wx
    py = ry + lag * wy
    d = math.sqrt(px * px + py * py)
    kap = (half_gain * (d - base - lag * math.sqrt(wx * wx + wy * wy))
           - 2.0 * SCREEN_TOL * (d + inv_base))
    x = kap * KEY_SCALE
    x = x if x > -KEY_CLAMP else -KEY_CLAMP  # NaN too: no room
    x = x if x < KEY_CLAMP else KEY_CLAMP
    return np.int32(x) - np.int32(1)


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _slot_key(mx, my, vix, viy, m, st, lag, half, base, inv_base):
    """:func:`_bound_key` of the pair of a vehicle (measured mx, my, vix, viy) with the
    candidate in slot m of ``st``, for the slot screens."""
    return _bound_key(mx - st[m, 0], my - st[m, 1], vix - st[m, 2], viy - st[m, 3], lag, half,
                      base, inv_base)


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _slot_broken(mx, my, vix, viy, m, st, vx, vy, ugx, ugy, rng2, lag, gain, base):
    """:func:`_maybe_broken` of the shared half-plane of that pair (an active candidate)."""
    ux = st[m, 2]
    uy = st[m, 3]
    return _maybe_broken(mx - st[m, 0], my - st[m, 1], vix - ux, viy - uy, ux, uy, 0.0, True, vx,
                         vy, ugx, ugy, rng2, lag, gain, base, 0.0)


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def deviation2(vx, vy, ugx, ugy):
    """|v - u^g|^2 of a reference v: what the slack bounds are tested against."""
    ex = vx - ugx
    ey = vy - ugy
    return ex * ex + ey * ey


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def within_bound(e2, b):
    """True if |v - u^g| <= b (m/s) for ``e2`` = :func:`deviation2` and a positive bound b
    (a least kappa: then no half-plane it bounds is screened in; NaN: not within)."""
    return (b > 0.0) & (e2 <= b * b)


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _clear_by_key(vx, vy, ugx, ugy, key):
    """True if |v - u^g| <= the least kappa (``key``, ``KEY_SCALE`` units) of a slot's
    candidates: then :func:`_maybe_broken` clears each of them (:func:`_bound_key`), and
    the screen need not test them (NaN: not clear)."""
    return within_bound(deviation2(vx, vy, ugx, ugy), key / KEY_SCALE)


#: most candidates a slot may have for a near mask (one bit each, :func:`screen_slots_bound`)
NEAR_MAX = 64


@numba.njit(cache=True, error_model="numpy")
def screen_slots_bound(k, vx, vy, lo, hi, nbr, st, ugx, ugy, rng2, lag, gain, base, t_key):
    """The screen of :func:`violated` for the vehicle in slot k of a slot-ordered candidate
    list whose candidates are all active (``nbr[lo:hi]`` slots; ``st`` (slots, 4) = measured
    x, y, v_x, v_y by slot, one cache line per candidate: the guidance's Verlet list, read
    by the filter with ideal sensing), and the least :func:`_bound_key` over them, in range
    or not: in ``KEY_SCALE`` units, how large |v - u^g| may be with none of the slot's
    half-planes screened in (``base`` > 0).

    Also the near split at ``t_key`` (``KEY_SCALE`` units): ``mask`` has bit q - lo set for
    the candidates whose key is <= t_key, and ``far`` is the least key of the others (the
    clamp if none); while |v - u^g| <= far, only the near ones can be screened in
    (:func:`screen_slots_near`). More than ``NEAR_MAX`` candidates: no split (far = -clamp).
    The keys come first: a reference within the least of them breaks none
    (:func:`_clear_by_key`), and only otherwise are the half-planes tested (most screens
    follow a bound that fell with the swarm's motion, and find it clear again).
    Returns (count screened in, key, far, mask)."""
    mx = st[k, 0]
    my = st[k, 1]
    vix = st[k, 2]
    viy = st[k, 3]
    c = 0
    key = np.int32(KEY_CLAMP)
    far = np.int32(KEY_CLAMP)
    mask = np.uint64(0)
    half = 0.5 * gain
    inv_base = 1.0 / base
    split = hi - lo <= NEAR_MAX
    for q in range(lo, hi):
        kj = _slot_key(mx, my, vix, viy, nbr[q], st, lag, half, base, inv_base)
        key = min(key, kj)
        near = kj <= t_key
        far = min(far, np.int32(KEY_CLAMP) if near else kj)
        # bits past NEAR_MAX are never read (split is False)
        mask |= np.uint64(near) << np.uint64((q - lo) & (NEAR_MAX - 1))
    if not split:
        far = -np.int32(KEY_CLAMP)
    if not _clear_by_key(vx, vy, ugx, ugy, key):
        for q in range(lo, hi):
            c += _slot_broken(mx, my, vix, viy, nbr[q], st, vx, vy, ugx, ugy, rng2, lag, gain,
                              base)
    return c, key, far, mask


#: most near candidates a slot keeps (their slots, :func:`near_slots`); more: no split
NEAR_CAP = 12


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def near_slots(k, lo, mask, nbr, near):
    """The slots of the near candidates of slot k (bit q - lo of ``mask``: ``nbr[q]``) into
    ``near[k]``; returns how many, or -1 if more than ``NEAR_CAP`` (then none is kept)."""
    j = 0
    while mask != np.uint64(0) and j < NEAR_CAP:
        near[k, j] = nbr[lo + trailing_zeros(mask)]
        mask &= mask - np.uint64(1)
        j += 1
    return j if mask == np.uint64(0) else -1


@numba.njit(cache=True, error_model="numpy")
def screen_slots_near(k, vx, vy, near, count, st, ugx, ugy, rng2, lag, gain, base):
    """:func:`screen_slots_bound` over the near candidates of slot k only (the slots
    ``near[k, :count]``, :func:`near_slots`): (count screened in, least key over them);
    keys first, as there."""
    mx = st[k, 0]
    my = st[k, 1]
    vix = st[k, 2]
    viy = st[k, 3]
    c = 0
    key = np.int32(KEY_CLAMP)
    half = 0.5 * gain
    inv_base = 1.0 / base
    for j in range(count):
        key = min(key, _slot_key(mx, my, vix, viy, near[k, j], st, lag, half, base, inv_base))
    if not _clear_by_key(vx, vy, ugx, ugy, key):
        for j in range(count):
            c += _slot_broken(mx, my, vix, viy, near[k, j], st, vx, vy, ugx, ugy, rng2, lag,
                              gain, base)
    return c, key


@numba.njit(cache=True, error_model="numpy")
def screen_slots(k, vx, vy, lo, hi, nbr, st, acts, ugx, ugy, rng2, lag, gain, base):
    """:func:`screen_slots_bound` (without the bound) for a slot with lost candidates:
    ``acts`` is the activity by slot; against a lost one the whole half-plane holds."""
    mx = st[k, 0]
    my = st[k, 1]
    vix = st[k, 2]
    viy = st[k, 3]
    c = 0
    for q in range(lo, hi):
        m = nbr[q]
        ux = st[m, 2]
        uy = st[m, 3]
        c += _maybe_broken(mx - st[m, 0], my - st[m, 1], vix - ux, viy - uy, ux, uy, 0.0,
                           acts[m], vx, vy, ugx, ugy, rng2, lag, gain, base, 0.0)
    return c


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def violated(i, vx, vy, lo, hi, meas, vel, p_pos, p_vel, p_age, p_ok, p_act, ugx, ugy,
             dead_reckoning, barrier):
    """True if the reference (vx, vy) of vehicle i may break one of its half-planes (those
    of :func:`constraints` over [lo, hi); to rounding, see :func:`_maybe_broken`), with
    nothing written: most vehicles, most steps, need no filtering, and this screen is one
    vectorised pass over the candidates; :func:`project` then tests exactly."""
    rng2, lag, gain, base, dv = barrier_terms(barrier)
    return _screen(i, vx, vy, lo, hi, meas, vel, p_pos, p_vel, p_age, p_ok, p_act, ugx, ugy,
                   rng2, lag, gain, base, dv, dead_reckoning) > 0


#: summed squared violation (m/s)^2 past which :func:`project` takes the least-violation
#: reference (the half-planes have no common point)
INFEASIBLE_TOL2 = 1e-6
#: averaged-projection iterations of :func:`least_violation`
LS_ITER = 32


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def violation2(vx, vy, lo, hi, cn):
    """Sum over the on half-planes [lo, hi) of ``cn`` of (b - n . v)_+^2."""
    s = 0.0
    for e in range(lo, hi):
        if cn[e, 3] != 0.0:
            g = cn[e, 2] - (cn[e, 0] * vx + cn[e, 1] * vy)
            s += g * g if g > 0.0 else 0.0
    return s


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def least_violation(vx, vy, lo, hi, cn):
    """A reference of least summed squared violation of the on half-planes, from (vx, vy):
    ``LS_ITER`` averaged projections (each step the mean of the moves onto the broken
    half-planes; Cimmino's method, which for half-planes with no common point tends to a
    least-squares point, where a cyclic projection cycles)."""
    for _ in range(LS_ITER):
        gx = 0.0
        gy = 0.0
        m = 0
        for e in range(lo, hi):
            if cn[e, 3] != 0.0:
                g = cn[e, 2] - (cn[e, 0] * vx + cn[e, 1] * vy)
                if g > 0.0:
                    gx += g * cn[e, 0]
                    gy += g * cn[e, 1]
                    m += 1
        if m == 0:
            break
        vx += gx / m
        vy += gy / m
    return vx, vy


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def project(vx, vy, lo, hi, cn, corr, iterations):
    """Dykstra's projection of (vx, vy) on {v : n_e . v >= b_e, e in [lo, hi) on}; unchanged
    (and False) if inside. ``iterations`` passes, fewer when a pass leaves the iterate and
    every correction as they were, bit for bit: every later pass would repeat it. Within a
    pass, a half-plane that holds with no correction is passed over (its step would leave
    everything as it is): most of a vehicle's half-planes are slack. If the passes end
    outside some half-plane by more than ``INFEASIBLE_TOL2`` (squared, summed), the
    half-planes have no common point (or were not reached): Dykstra's iterate then sits
    on the last ones it visited, wherever the candidate order put them, and the
    reference of least squared violation (:func:`least_violation`) is taken instead if
    it breaks them less (a vehicle hemmed in on all sides keeps to the common term
    instead of dashing at one neighbour to leave another)."""
    v0x = vx
    v0y = vy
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
        moved = False
        for e in range(lo, hi):
            if cn[e, 3] == 0.0:
                continue
            # y = x + correction; project y on the half-plane; new correction = y - P(y)
            ox = corr[e, 0]
            oy = corr[e, 1]
            yx = vx + ox
            yy = vy + oy
            s = cn[e, 0] * yx + cn[e, 1] * yy - cn[e, 2]
            if not s < 0.0:  # y inside (or NaN): P(y) = y, the new correction 0
                if ox == 0.0 and oy == 0.0:
                    continue  # ... and so was the old one (never -0.0): nothing changes
                corr[e, 0] = 0.0
                corr[e, 1] = 0.0
                vx = yx
                vy = yy
                moved = True
                continue
            px = yx - s * cn[e, 0]
            py = yy - s * cn[e, 1]
            qx = yx - px
            qy = yy - py
            moved |= (qx != ox) | (qy != oy) | (px != vx) | (py != vy)
            corr[e, 0] = qx
            corr[e, 1] = qy
            vx = px
            vy = py
        if not moved:
            break
    left = violation2(vx, vy, lo, hi, cn)
    if left > INFEASIBLE_TOL2:  # no v meets them all (or not yet)
        lx, ly = least_violation(v0x, v0y, lo, hi, cn)
        if violation2(lx, ly, lo, hi, cn) < left:
            vx = lx
            vy = ly
    return vx, vy, True
