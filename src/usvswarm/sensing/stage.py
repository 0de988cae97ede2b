"""The sensing and safety stages of one simulation step (called from the engine's kernel).

:func:`candidate_list` keeps the candidate neighbour list (CSR, on true positions, radius +
skin, rebuilt when a vehicle has moved more than skin / 2 relative to the swarm's mean
displacement since the last build: a Verlet list). :func:`perceive_stage` (before
guidance) lets every vehicle broadcast and fills what each vehicle perceives of each
candidate; with non-ideal sensing it also sums Eqs. (13)-(17) over the
perceived neighbours. :func:`barrier_stage` (after guidance): the barrier filter on each
vehicle's velocity reference, then speed and heading references again.

``ws`` (work space) is a tuple of arrays owned by the engine, see :func:`workspace`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usvswarm.numerics import sincos
from usvswarm.params.guidance import SW_SPEED_MAX
from usvswarm.params.sensing import BR_ITER, BR_RANGE, SN_DEAD_RECKONING, SN_PERIOD
from usvswarm.sensing.aggregate import aggregate_perceived
from usvswarm.sensing.barrier import (
    KEY_CLAMP,
    KEY_SCALE,
    NEAR_CAP,
    SCREEN_TOL,
    barrier_terms,
    constraints,
    near_slots,
    project,
    screen_slots,
    screen_slots_bound,
    screen_slots_near,
    violated,
)
from usvswarm.sensing.comm import RING, broadcast, perceive
from usvswarm.sensing.neighbours import csr_within, moved_apart

#: Verlet skin of the candidate list (m): rebuilt when a vehicle moved skin / 2 relative to
#: the swarm's mean displacement
SKIN_M = 3.0
# flags
F_PERCEIVE, F_BARRIER, F_COMM, F_NFLAGS = 0, 1, 2, 3
#: vehicles per block of the screening loop (:func:`block_stride`)
SLOT_BLOCK = 256
#: candidates per vehicle the work space's filter scratch holds (more: allocated per filter)
FILTER_CAP = 64


def workspace(n: int, comm_state=None):
    """Engine-owned arrays, allocated once (a step allocates nothing: in a VM each fresh
    page is a fault): ref_pos (N, 2), built (1,) bool, ring, count, next_send (those of
    :func:`candidate_list` and :func:`perceive_stage`), barrier_acted (N,) bool (the filter
    changed the reference since the last record), then the state of
    :func:`barrier_stage_slots` at the ``W_*`` indices: measured x, y, v_x, v_y by vehicle
    (N, 4), the slack and far bounds plus their offset (2, N), each vehicle's summed falls
    (N,), scalars (``SC_*``), the (step, builds, slots) they are kept at (3,) int64, the
    slot of each vehicle (N,) int64, the near candidates (N, ``NEAR_CAP``) int32 and their
    counts (N,) int64, the references as ground velocities (2, N) (when the guidance does
    not give them), the vehicles each block of the screening loop screens (blocks,
    ``SLOT_BLOCK``) int32, and the filter's scratch (:func:`filter_scratch`, blocks x
    ``FILTER_CAP``: eight arrays)."""
    if comm_state is None:
        comm_state = (np.zeros((n, RING, 6)), np.zeros(n, np.int64), np.zeros(n))
    ring, count, nxt = comm_state
    nblk = (n + SLOT_BLOCK - 1) // SLOT_BLOCK
    return (np.full((n, 2), np.nan), np.zeros(1, np.bool_), ring, count, nxt,
            np.zeros(n, np.bool_), np.empty((n, 4)), np.full((2, n), -np.inf), np.zeros(n),
            np.zeros(SC_N), np.full(3, -2, np.int64), np.full(n, -1, np.int64),
            np.zeros((n, NEAR_CAP), np.int32), np.zeros(n, np.int64), np.empty((2, n)),
            np.empty((nblk, SLOT_BLOCK), np.int32), *filter_scratch(nblk, FILTER_CAP))


# indices of the work space (:func:`workspace`)
W_ST, W_BOUND, W_CUM, W_SC, W_KEEP, W_INV, W_NEAR, W_NEAR_N, W_RV, W_TODO, W_FS = range(6, 17)
# (numba indexes a tuple of mixed arrays only by literals: the scratch is read as ws[16:24])


@numba.njit(cache=True)
def candidate_list(true_pos, radius_m, ref_pos, built, offsets, index):
    """The CSR candidate list, rebuilt if needed (returns (offsets, index, rebuilt)).

    Candidates are the vehicles within ``radius_m + SKIN_M`` at the build; while no
    vehicle has moved more than ``SKIN_M / 2`` relative to the mean displacement, every
    pair within ``radius_m`` is among them.
    """
    if built[0] and not moved_apart(true_pos, ref_pos, 0.5 * SKIN_M * (1.0 - 1e-6)):
        return offsets, index, False
    offsets, index = csr_within(true_pos, radius_m + SKIN_M)
    for i in range(true_pos.shape[0]):
        ref_pos[i, 0] = true_pos[i, 0]
        ref_pos[i, 1] = true_pos[i, 1]
    built[0] = True
    return offsets, index, True


@numba.njit(cache=True)
def no_lists(n):
    """Empty candidate lists: (offsets, index, p_pos, p_vel, p_age, p_ok, p_act, cn, corr)."""
    return (np.zeros(n + 1, np.int64), np.empty(0, np.int64), np.empty((0, 2)),
            np.empty((0, 2)), np.empty(0), np.empty(0, np.bool_), np.empty(0, np.bool_),
            np.empty((0, 4)), np.empty((0, 2)))


@numba.njit(cache=True, inline="always")
def fill_direct(meas, vel, active, index, p_pos, p_vel, p_age, p_ok, p_act):
    """What each vehicle knows of each candidate ``index[e]`` with ideal sensing: where it
    measures itself, heard now (age 0), its activity.

    A plain loop, not a ``prange``: inlined into the threaded engine next to the filter's
    ``prange`` over vehicles, a parallel version gave thread-dependent results (numba's
    parfor passes); the copy is O(candidates) and this is the fallback path (the Verlet
    list serves large swarms)."""
    for e in range(index.shape[0]):
        j = index[e]
        p_pos[e, 0] = meas[j, 0]
        p_pos[e, 1] = meas[j, 1]
        p_vel[e, 0] = vel[j, 0]
        p_vel[e, 1] = vel[j, 1]
        p_age[e] = 0.0
        p_ok[e] = True
        p_act[e] = active[j]


@numba.njit(cache=True)
def staged_lists(true_pos, radius_m, ws, lists):
    """The candidate list (:func:`candidate_list`) and the arrays sized by it: what each
    vehicle knows of each candidate and the filter's constraint rows; ``lists`` as
    :func:`no_lists`, returned unchanged if not rebuilt."""
    offsets, index, rebuilt = candidate_list(true_pos, radius_m, ws[0], ws[1], lists[0],
                                             lists[1])
    if not rebuilt:
        return lists
    ne = index.shape[0]
    return (offsets, index, np.empty((ne, 2)), np.empty((ne, 2)), np.empty(ne),
            np.empty(ne, np.bool_), np.empty(ne, np.bool_), np.empty((ne, 4)), np.empty((ne, 2)))


@numba.njit(cache=True, inline="always")
def perceive_stage(t, seed, true_pos, meas, vel, active, flags, sensing, swarm_params, ws,
                   offsets, index, p_pos, p_vel, p_age, p_ok, p_act, s_out):
    """Broadcast, perceive every candidate, and (if perceiving) S_i into ``s_out``."""
    ring = ws[2]
    count = ws[3]
    nxt = ws[4]
    if not flags[F_PERCEIVE]:
        return  # ideal sensing: the filter reads the candidates directly (fill_direct)
    if flags[F_COMM]:
        broadcast(t, meas, vel, active, sensing[SN_PERIOD], ring, count, nxt)
    perceive(t, seed, true_pos, meas, vel, active, offsets, index, sensing, ring, count,
             p_pos, p_vel, p_age, p_ok, p_act)
    aggregate_perceived(meas, active, offsets, index, p_pos, p_ok, p_act, swarm_params, s_out)


@numba.njit(cache=True, inline="always")
def _reference_velocity(i, speed_ref, heading_ref, cur, stride, comp):
    """(v_x, v_y, c_x, c_y): vehicle i's reference as a ground velocity and the current
    added to it (when guidance compensates the current)."""
    cx = cur[i * stride, 0] if comp else 0.0
    cy = cur[i * stride, 1] if comp else 0.0
    vx = speed_ref[i] * math.cos(heading_ref[i]) + cx
    vy = speed_ref[i] * math.sin(heading_ref[i]) + cy
    return vx, vy, cx, cy


@numba.njit(cache=True, inline="always")
def _filter_one(i, vx, vy, cx, cy, lo, hi, meas, vel, ugx, ugy, index, p_pos, p_vel, p_age,
                p_ok, p_act, dr, barrier, vmax, cn, corr, speed_ref, heading_ref):
    """Project vehicle i's reference on its half-planes (candidates [lo, hi), constraint
    rows ``cn[lo:hi]``) and rewrite its speed and heading; True if it changed."""
    m = constraints(i, lo, hi, meas, vel, index, p_pos, p_vel, p_age, p_ok, p_act, ugx, ugy, dr,
                    barrier, cn)
    if m == 0:
        return False
    fx, fy, changed = project(vx, vy, lo, hi, cn, corr, int(barrier[BR_ITER]))
    if not changed:
        return False
    wx = fx - cx
    wy = fy - cy
    sp = math.sqrt(wx * wx + wy * wy)
    if sp > 1e-9:
        heading_ref[i] = math.atan2(wy, wx)
    speed_ref[i] = min(sp, vmax)
    return True


@numba.njit(cache=True, inline="always")
def barrier_stage(meas, vel, active, ugx, ugy, cur, comp, offsets, index, p_pos, p_vel, p_age,
                  p_ok, p_act, sensing, barrier, swarm_params, cn, corr, speed_ref, heading_ref,
                  acted):
    """Filter each active vehicle's velocity reference over the CSR candidate list (what
    each vehicle knows of each candidate: ``p_*``, from :func:`perceive_stage` or
    :func:`fill_direct`); rewrite its speed and heading.

    The reference is rebuilt as a ground velocity (speed_ref along heading_ref, plus the
    current when guidance compensates it), screened (:func:`~usvswarm.sensing.barrier.violated`:
    most are left as they are, as :func:`project` would), projected and turned back into
    references; a filtered reference may be slower than the paper's lower bound (stopping is
    how a USV gives way), never faster than its upper bound.
    """
    dr = sensing[SN_DEAD_RECKONING] != 0.0
    vmax = swarm_params[SW_SPEED_MAX]
    stride = 0 if cur.shape[0] == 1 else 1
    for i in numba.prange(meas.shape[0]):
        acted[i] = False
        if not active[i]:
            continue
        vx, vy, cx, cy = _reference_velocity(i, speed_ref, heading_ref, cur, stride, comp)
        lo = offsets[i]
        hi = offsets[i + 1]
        if violated(i, vx, vy, lo, hi, meas, vel, p_pos, p_vel, p_age, p_ok, p_act, ugx, ugy, dr,
                    barrier):
            acted[i] = _filter_one(i, vx, vy, cx, cy, lo, hi, meas, vel, ugx, ugy, index, p_pos,
                                   p_vel, p_age, p_ok, p_act, dr, barrier, vmax, cn, corr,
                                   speed_ref, heading_ref)


@numba.njit(cache=True, inline="always")
def slots_reach(meas, vel, visibility_m, predict_s):
    """(reach, W, mean v_x, mean v_y, mean x, mean y): a pair that a Verlet list of the
    guidance, valid on the positions predicted ``predict_s`` ahead (p + predict_s v) for
    ``visibility_m``, leaves out is farther than R on the predicted positions, so at least
    R - predict_s |v_i - v_j| >= reach = R - 2 predict_s W apart on the measured ones (less
    1e-6 for rounding), with W = max_i |v_i - mean v| (|v_i - v_j| <= 2 W for every pair).
    The mean measured position rides along (:func:`_shift`): one pass for both means."""
    n = vel.shape[0]
    mx = 0.0
    my = 0.0
    sx = 0.0
    sy = 0.0
    for i in range(n):
        mx += vel[i, 0]
        my += vel[i, 1]
        sx += meas[i, 0]
        sy += meas[i, 1]
    m = max(n, 1)
    mx /= m
    my /= m
    w2 = 0.0
    for i in numba.prange(n):  # a max: the same in any order, so on any thread count
        dx = vel[i, 0] - mx
        dy = vel[i, 1] - my
        w2 = max(w2, dx * dx + dy * dy)
    w = math.sqrt(w2)
    return visibility_m - 2.0 * predict_s * w - 1e-6, w, mx, my, sx / m, sy / m


@numba.njit(cache=True, inline="always")
def slots_cover(cover, barrier):
    """True if a Verlet list of the guidance whose left-out pairs are at least reach apart
    (``cover`` = :func:`slots_reach`) lists every pair the filter must see (ideal sensing:
    measured distance <= range)."""
    return cover[0] >= barrier[BR_RANGE]


#: the slack bounds are kept only for a margin base >= this (m) (their tolerance has 1/base)
BOUND_BASE_MIN_M = 0.01
#: the bounds' common offset (m/s) past which they are rebased (:func:`_rebase`): their
#: rounding stays far below the 1e-12 m/s each step adds
REBASE_MPS = 64.0
# the work space's scalars (ws[W_SC]): the swarm's mean position and velocity at the last
# step (4), the last step's reach and W (:func:`slots_reach`) and the bounds' offset O
SC_REACH, SC_W, SC_OFF, SC_N = 4, 5, 6, 7


@numba.njit(cache=True, inline="always")
def _shift(cover, drift):
    """(c_x, c_y, c_u, c_v): the change of the swarm's mean measured position and velocity
    (those of ``cover``, :func:`slots_reach`) since the last call, whose means ``drift``
    keeps."""
    c = (cover[4] - drift[0], cover[5] - drift[1], cover[2] - drift[2], cover[3] - drift[3])
    drift[0] = cover[4]
    drift[1] = cover[5]
    drift[2] = cover[2]
    drift[3] = cover[3]
    return c


@numba.njit(cache=True, inline="always")
def _spread(x, y, u, v, x0, y0, u0, v0, c, lag):
    """s = |dq - c_q| + lag |dv - c_v| of a vehicle from (x0, y0, u0, v0) to (x, y, u, v)
    (:func:`_step_state`)."""
    cx, cy, cu, cv = c
    dx = x - x0 - cx
    dy = y - y0 - cy
    du = u - u0 - cu
    dv = v - v0 - cv
    qx = dx + lag * du
    qy = dy + lag * dv
    return math.sqrt(qx * qx + qy * qy) + lag * math.sqrt(du * du + dv * dv)


@numba.njit(cache=True, inline="always")
def _step_state(meas, vel, st, kb, cum, acted, cont, c, lag, fall):
    """One pass by vehicle: measured x, y, v_x, v_y into ``st`` (N, 4) (what the screens
    and the filter read, one cache line per vehicle), ``acted`` cleared, and, when ``cont``
    (``st`` holds the last step's state), each vehicle's spread s_i = |dq_i - c_q| +
    lag |dv_i - c_v| added, times ``fall`` (gain/2), to its sum ``cum``; returns the
    largest spread (times ``fall``). Without ``cont`` every bound is dropped (-inf); a
    vehicle whose spread is not finite drops its own.

    With q = x + lag v the lag-predicted position, a pair's kappa
    (:func:`~usvswarm.sensing.barrier._bound_key`) is gain/2 (|q_i - q_j| - base -
    lag |v_i - v_j|) less a tolerance that only grows with the distance, so it falls by at
    most gain/2 (|dq_i - dq_j| + lag |dv_i - dv_j|) in the step, with |dq_i - dq_j| <=
    |dq_i - c_q| + |dq_j - c_q| for any c_q (a common shift changes no distance; likewise
    dv): at most gain/2 (s_i + s_j) <= gain/2 (s_i + max_j s_j). c, c_v: the swarm's mean
    changes (:func:`_shift`), c_q = c + lag c_v. The largest spread is a max reduction: the
    same in any order, so on any thread count."""
    big = 0.0
    for i in numba.prange(meas.shape[0]):
        acted[i] = False
        x = meas[i, 0]
        y = meas[i, 1]
        u = vel[i, 0]
        v = vel[i, 1]
        if cont:
            s = fall * _spread(x, y, u, v, st[i, 0], st[i, 1], st[i, 2], st[i, 3], c, lag)
            ok = s <= 1e300  # NaN too
            cum[i] += s if ok else 0.0
            big = max(big, s if ok else 0.0)
            if not ok:
                kb[0, i] = -np.inf
                kb[1, i] = -np.inf
        else:
            kb[0, i] = -np.inf
            kb[1, i] = -np.inf
        st[i, 0] = x
        st[i, 1] = y
        st[i, 2] = u
        st[i, 3] = v
    return big


@numba.njit(cache=True, inline="always")
def _rebase(kb, cum, sc):
    """Fold the bounds' offset into them (:func:`barrier_stage_slots`: K_i = kb[0, i] -
    (cum_i + O)): cum = 0, O = 0, the same bounds."""
    off = sc[SC_OFF]
    for i in numba.prange(cum.shape[0]):
        o = cum[i] + off
        kb[0, i] -= o
        kb[1, i] -= o
        cum[i] = 0.0
    sc[SC_OFF] = 0.0


@numba.njit(cache=True, inline="always")
def _insertion_sort(a, m):
    """Sort ``a[:m]`` in place (a filter's few candidates: faster than ``np.sort`` there)."""
    for x in range(1, m):
        v = a[x]
        y = x - 1
        while y >= 0 and a[y] > v:
            a[y + 1] = a[y]
            y -= 1
        a[y + 1] = v


@numba.njit(cache=True, inline="always")
def _filter_slot(i, perm, lo, hi, nbr, st, active, meas, vel, ugx, ugy, barrier, vmax, cur,
                 stride, comp, speed_ref, heading_ref, scratch):
    """The exact filter (:func:`_filter_one`) of vehicle i, which a screen flagged, on its
    candidates in range (the vehicles of the slots ``nbr[lo:hi]``), read from ``st``
    (:func:`_step_state`: the measured values, copied, so the numbers of
    :func:`fill_direct`) and taken in vehicle order, as the CSR list has them: the same
    half-planes in the same cyclic order (those out of range are off there), the same
    numbers. ``scratch``: one row of :func:`filter_scratch` (at least ``hi - lo`` long).
    True if it changed the references."""
    vx, vy, cx, cy = _reference_velocity(i, speed_ref, heading_ref, cur, stride, comp)
    rng2 = barrier[BR_RANGE] ** 2
    mx = meas[i, 0]
    my = meas[i, 1]
    ids, p_pos, p_vel, p_age, p_ok, p_act, cn, corr = scratch
    m = 0
    for q in range(lo, hi):
        j = perm[nbr[q]]
        rx = mx - st[j, 0]
        ry = my - st[j, 1]
        ids[m] = j
        m += rx * rx + ry * ry <= rng2  # the test of constraints(): the others are off
    if m == 0:
        return False
    _insertion_sort(ids, m)
    for e in range(m):
        j = ids[e]
        p_pos[e, 0] = st[j, 0]
        p_pos[e, 1] = st[j, 1]
        p_vel[e, 0] = st[j, 2]
        p_vel[e, 1] = st[j, 3]
        p_act[e] = active[j]
    return _filter_one(i, vx, vy, cx, cy, 0, m, meas, vel, ugx, ugy, ids, p_pos, p_vel, p_age,
                       p_ok, p_act, False, barrier, vmax, cn, corr, speed_ref, heading_ref)


@numba.njit(cache=True, inline="always")
def filter_scratch(rows, length):
    """Scratch of :func:`_filter_slot`, one row per block of vehicles (a block's filters run
    one after the other, on one thread): ids, positions, velocities, ages (0), heard
    (True), activity, constraint rows and Dykstra corrections, each ``length`` long: held
    by the work space (:func:`workspace`), instead of eight allocations per filtered
    vehicle."""
    return (np.empty((rows, length), np.int64),
            np.empty((rows, length, 2)), np.empty((rows, length, 2)), np.zeros((rows, length)),
            np.ones((rows, length), np.bool_), np.empty((rows, length), np.bool_),
            np.empty((rows, length, 4)), np.empty((rows, length, 2)))


@numba.njit(cache=True)
def new_pair_bound(reach_m, w_mps, lag, gain, base):
    """A lower bound of kappa (:func:`~usvswarm.sensing.barrier._bound_key`, m/s) of any pair
    at least ``reach_m`` apart whose relative velocity is at most 2 ``w_mps``: d = |r + lag w|
    >= reach - 2 lag W, and kappa = gain/2 (d - base - lag |w|) - 2 SCREEN_TOL (d + 1/base)
    grows with d (less a rounding margin)."""
    d = reach_m - 2.0 * lag * w_mps
    k = 0.5 * gain * (d - base - 2.0 * lag * w_mps) - 2.0 * SCREEN_TOL * (d + 1.0 / base)
    return k - 1e-9 * (abs(k) + 1.0)


@numba.njit(cache=True, inline="always")
def _slots_of(perm, nf, inv):
    """``inv[i]``: the slot of vehicle i in the list (slot k is vehicle ``perm[k]``), -1 if
    none (a non-finite vehicle)."""
    for i in numba.prange(inv.shape[0]):
        inv[i] = -1
    for k in range(nf):
        inv[perm[k]] = k


@numba.njit(cache=True, inline="always")
def _carry_bounds(active, pmid, pend, inv, kb, cum, near, near_n, sc, lag, gain, base):
    """Keep the slack bounds over a new Verlet list (one built since the last step, whose
    list left out no pair nearer than its reach at the last step, :func:`slots_reach`; before
    this step's spreads are added): vehicle i keeps K_i = min(K_i, K_new) and F_i =
    min(F_i, K_new), K_new (:func:`new_pair_bound`) for the pairs new to its list, which
    were at least reach apart; its near candidates are kept (one no longer listed is
    screened all the same: out of range, it is never screened in; one that is no longer a
    slot, non-finite, drops F_i). A vehicle that is lost, not a slot, or has a lost
    candidate keeps nothing (the bounds are those of shared half-planes); nothing is kept
    if K_new is not positive."""
    k_new = new_pair_bound(sc[SC_REACH], sc[SC_W], lag, gain, base)
    carry = k_new > 0.0
    for i in numba.prange(inv.shape[0]):
        k = inv[i]
        keep = carry and k >= 0 and active[i]
        keep = keep and pmid[k] == pend[k]  # every candidate active
        o = cum[i] + sc[SC_OFF]
        f = min(kb[1, i], k_new + o) if keep else -np.inf
        kb[0, i] = min(kb[0, i], k_new + o) if keep else -np.inf
        m = near_n[i] if f > -np.inf else 0
        lost = 0
        for j in range(m):
            lost += inv[near[i, j]] < 0
        kb[1, i] = f if lost == 0 else -np.inf


@numba.njit(cache=True, inline="always")
def block_stride(nblk):
    """A stride coprime with ``nblk`` near 0.618 ``nblk``: block j of a ``prange`` over
    blocks is block (j stride) mod nblk, so the contiguous share of blocks each thread gets
    is spread over the whole vehicle range, where the screens are not (they gather where the
    swarm is tight). The blocks' results do not depend on their order. (Not asked of
    ``numba.get_num_threads``: that would keep the caller out of numba's cache.)"""
    if nblk <= 2:
        return 1
    s = int(0.618 * nblk)
    while True:
        x = s
        y = nblk
        while y:
            x, y = y, x % y
        if x == 1:
            return s
        s += 1


#: the near band (m): a full screen marks as near the candidates whose kappa is below
#: |v - u^g| + gain/2 NEAR_BAND_M (:func:`~usvswarm.sensing.barrier.screen_slots_bound`)
NEAR_BAND_M = 6.0


@numba.njit(cache=True, inline="always")
def _screen_one(i, kept, inv, perm, ptr, pmid, pend, nbr, st, active, ugx, ugy, rv, kb, cum,
                near, near_n, sc, rng2, lag, gain, base, band):
    """Screen vehicle i, past its slack bound, and set its bounds: on its near candidates
    only while |v - u^g| is within its far bound (its slot in the list is not read: a
    vehicle with no slot has no finite bound), else on all of them, keeping the bounds
    when every candidate is active. Returns (count screened in, 0: in full, 1: near only,
    -1: not a slot, no candidates)."""
    o = cum[i] + sc[SC_OFF]
    f = kb[1, i] - o if kept else -np.inf
    rvx = rv[0, i]
    rvy = rv[1, i]
    ex = rvx - ugx
    ey = rvy - ugy
    e2 = ex * ex + ey * ey
    if (f > 0.0) & (e2 <= f * f):  # only a near candidate can be screened in
        c, key = screen_slots_near(i, rvx, rvy, near, near_n[i], st, ugx, ugy, rng2, lag, gain,
                                   base)
        kb[0, i] = min(key / KEY_SCALE, f) + o
        return c, 1
    k = inv[i]
    if k < 0:  # not finite at the list's build
        return 0, -1
    lo = ptr[k]
    hi = pend[k]
    if pmid[k] == hi:  # every candidate active: screen and keep the bounds
        t_key = (math.sqrt(e2) + band) * KEY_SCALE
        # NaN too: all near (any split is valid: F_i is the least kappa of the candidates
        # left out)
        t_key = t_key if t_key < KEY_CLAMP else KEY_CLAMP
        c, key, fk, mask = screen_slots_bound(i, rvx, rvy, lo, hi, nbr, perm, st, ugx, ugy,
                                              rng2, lag, gain, base, np.int32(t_key))
        kb[0, i] = key / KEY_SCALE + o  # used only when kept (base >= BOUND_BASE_MIN_M)
        m = near_slots(i, lo, mask, nbr, perm, near) if fk > -np.int32(KEY_CLAMP) else -1
        near_n[i] = m
        kb[1, i] = fk / KEY_SCALE + o if m >= 0 else -np.inf
        return c, 0
    kb[0, i] = -np.inf
    kb[1, i] = -np.inf
    return screen_slots(i, rvx, rvy, lo, hi, nbr, perm, st, active, ugx, ugy, rng2, lag, gain,
                        base), 0


@numba.njit(cache=True, inline="always")
def barrier_stage_slots(meas, vel, active, ugx, ugy, cur, comp, perm, ptr, pmid, pend, nbr, nf,
                        builds, step, cover, barrier, swarm_params, speed_ref, heading_ref, ref_vel,
                        acted, ws):
    """:func:`barrier_stage` with ideal sensing over the guidance's Verlet list (slot k is
    vehicle ``perm[k]``, its candidates the slots ``nbr[ptr[k]:pend[k]]``, the active ones
    before ``pmid[k]``), when :func:`slots_cover` holds: no candidate list of its own.
    Measured positions and velocities are copied by vehicle for the screens
    (:func:`~usvswarm.sensing.barrier.screen_slots_bound`); a vehicle it flags is filtered
    exactly on its own candidates, as :func:`barrier_stage` would. ``ref_vel`` (2, N): the
    references as ground velocities if the guidance gave them for these references
    (``ref_vel`` of :func:`~usvswarm.guidance.step.guidance_step_neighbours`), else
    (2, 0): made here from speed and heading. ``ws``: the engine's work space
    (:func:`workspace`), whose arrays it uses. Returns how many vehicles were screened in
    full and how many on their near candidates only.

    **Slack bounds** (they save screens and change no result). A screened vehicle whose
    candidates are all active keeps K_i = min_j kappa_ij over its candidates
    (:func:`~usvswarm.sensing.barrier.screen_slots_bound`): while |v - u^g| <= K_i the
    screen finds nothing. Each later step lowers K_i by the most a kappa can have fallen,
    gain/2 (s_i + max_j s_j) (:func:`_step_state`), and a vehicle still within its bound
    is not screened. The falls are summed, not subtracted: K_i = kb[0, i] - (cum_i + O),
    cum_i the vehicle's own (gain/2 s_i) and O the swarm's (gain/2 max_j s_j, plus 1e-12
    m/s a step for rounding), so a step writes one sum per vehicle and tests the others
    without writing them. The bounds hold while the steps are consecutive (``step``: the
    step index) on the same list or on a new one (``builds``: the guidance's count of
    Verlet builds; :func:`_carry_bounds`, with ``cover``: :func:`slots_reach` of this step,
    the list's reach, kept for the next, and the mean velocity); otherwise every vehicle is
    screened afresh.

    **Near candidates.** A full screen also splits the vehicle's candidates at
    |v - u^g| + gain/2 ``NEAR_BAND_M``: the near ones (at most ``NEAR_CAP``; more: no
    split) and F_i, the least kappa of the others, lowered each step as K_i. A vehicle past
    K_i but within F_i can only be screened in by a near candidate, so only those are
    screened (and K_i becomes the least of their kappas and F_i); past F_i, it is screened
    in full again. A new list keeps both (:func:`_carry_bounds`)."""
    vmax = swarm_params[SW_SPEED_MAX]
    stride = 0 if cur.shape[0] == 1 else 1
    rng2, lag, gain, base, _ = barrier_terms(barrier)
    n = meas.shape[0]
    st = ws[W_ST]  # measured x, y, v_x, v_y by vehicle (one cache line per candidate)
    kb = ws[W_BOUND]  # K_i and F_i (plus the offset) by vehicle (m/s)
    cum = ws[W_CUM]  # the vehicle's falls, summed (m/s)
    sc = ws[W_SC]
    keep = ws[W_KEEP]  # (step, Verlet builds, slots) of the bounds
    inv = ws[W_INV]  # the slot of each vehicle
    near = ws[W_NEAR]  # the near candidates (vehicles)
    near_n = ws[W_NEAR_N]  # how many near candidates
    kept = keep[0] == step - 1 and base >= BOUND_BASE_MIN_M
    moved = kept and keep[1] != builds  # a new list since the last step
    kept = kept and keep[1] == builds and keep[2] == nf
    given = ref_vel.shape[1] == n
    rv = ref_vel if given else ws[W_RV]  # the reference as a ground velocity (rows x, y)
    if not given:
        for i in numba.prange(n):  # vectorises (sincos; x and y in rows of their own; the
            sn, cs = sincos(heading_ref[i])  # current in a loop of its own: a select here
            rv[0, i] = speed_ref[i] * cs     # stops that)
            rv[1, i] = speed_ref[i] * sn
        if comp:
            for i in numba.prange(n):
                rv[0, i] += cur[i * stride, 0]
                rv[1, i] += cur[i * stride, 1]
    c = _shift(cover, sc)
    finite = math.isfinite(c[0] + c[1] + c[2] + c[3])
    kept = kept and finite
    moved = moved and finite
    if not kept:
        _slots_of(perm, nf, inv)
    if moved:
        _carry_bounds(active, pmid, pend, inv, kb, cum, near, near_n, sc, lag, gain, base)
    cont = kept or moved
    fall = 0.5 * gain * (1.0 + 1e-9)
    big = _step_state(meas, vel, st, kb, cum, acted, cont, c, lag, fall)
    sc[SC_OFF] += big + 1e-12
    if sc[SC_OFF] > REBASE_MPS:
        _rebase(kb, cum, sc)
    keep[0] = step
    keep[1] = builds
    keep[2] = nf
    sc[SC_REACH] = cover[0]
    sc[SC_W] = cover[1]
    band = 0.5 * gain * NEAR_BAND_M
    off = sc[SC_OFF]
    screened = 0
    screened_near = 0
    nblk = (n + SLOT_BLOCK - 1) // SLOT_BLOCK
    sb = block_stride(nblk)
    fits = nblk <= ws[W_TODO].shape[0]  # always for the engine's own work space
    todo = ws[W_TODO] if fits else np.empty((nblk, SLOT_BLOCK), np.int32)  # block j's screens
    fs = (ws[16], ws[17], ws[18], ws[19], ws[20], ws[21], ws[22], ws[23])  # W_FS on
    cap = fs[0].shape[1] if fits else 0
    for j in numba.prange(nblk):  # by blocks of vehicles spread over the threads: the
        b0 = (j * sb) % nblk * SLOT_BLOCK  # slack-bound test of the block's vehicles (no
        cnt = 0                            # branch, no write), then the screens it asks for
        for i in range(b0, min(n, b0 + SLOT_BLOCK)):
            o = cum[i] + off
            b = kb[0, i] - o if cont else -np.inf
            ex = rv[0, i] - ugx
            ey = rv[1, i] - ugy
            a = active[i]
            within = (b > 0.0) & (ex * ex + ey * ey <= b * b)  # the screen would find nothing
            todo[j, cnt] = i
            cnt += a & (not within)
        for t in range(cnt):
            i = todo[j, t]
            hits, kind = _screen_one(i, cont, inv, perm, ptr, pmid, pend, nbr, st, active, ugx,
                                     ugy, rv, kb, cum, near, near_n, sc, rng2, lag, gain, base,
                                     band)
            screened += 1 if kind == 0 else 0
            screened_near += 1 if kind == 1 else 0
            if hits > 0:
                k = inv[i]
                lo = ptr[k]
                hi = pend[k]
                if hi - lo <= cap:
                    row = (fs[0][j], fs[1][j], fs[2][j], fs[3][j], fs[4][j], fs[5][j], fs[6][j],
                           fs[7][j])
                else:  # more candidates than the work space holds (a dense swarm)
                    more = filter_scratch(1, hi - lo)
                    row = (more[0][0], more[1][0], more[2][0], more[3][0], more[4][0],
                           more[5][0], more[6][0], more[7][0])
                acted[i] = _filter_slot(i, perm, lo, hi, nbr, st, active, meas, vel, ugx, ugy,
                                        barrier, vmax, cur, stride, comp, speed_ref,
                                        heading_ref, row)
    return screened, screened_near
