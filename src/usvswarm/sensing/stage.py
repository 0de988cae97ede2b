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

from usvswarm.numerics import prefetch, sincos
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
    deviation2,
    near_slots,
    project,
    screen_slots,
    screen_slots_bound,
    screen_slots_near,
    violated,
    within_bound,
)
from usvswarm.sensing.comm import RING, broadcast, perceive
from usvswarm.sensing.neighbours import csr_within, moved_apart

#: Verlet skin of the candidate list (m): rebuilt when a vehicle moved skin / 2 relative to
#: the swarm's mean displacement
SKIN_M = 3.0
# flags
F_PERCEIVE, F_BARRIER, F_COMM, F_NFLAGS = 0, 1, 2, 3
#: slots per block of the screening loop (:func:`block_stride`)
SLOT_BLOCK = 256
#: candidates per slot the work space's filter scratch holds (more: allocated per step)
FILTER_CAP = 64


def workspace(n: int, comm_state=None):
    """Engine-owned arrays: (ref_pos (N,2), built (1,) bool, ring, count, next_send,
    barrier_acted (N,) bool: the filter changed the reference since the last record, and the
    state of :func:`barrier_stage_slots`: slot_state (N,4), slot_active (N,), slack bound
    (N,), spread (N,), the last mean position and velocity (4,), kept at (step, builds,
    slots) (3,) int64, the references as ground velocities by vehicle (2, N), a free place
    ((2, 0): the screen reads the references by vehicle), scratch (N,) int64, the far bound (N,), the near candidates' slots (N, NEAR_CAP)
    int32, scratch (N,) int64 (both :func:`_carry_bounds`), the slot order of the
    bounds (N,) int64, the slot state before a new list (N, 4), the last step's reach and
    W (:func:`slots_reach`) (2,), how many near candidates (N,) int64, and the bounds, near
    candidates and their counts before a new list ((2, N), (N, NEAR_CAP) int32, (N,)
    int64), |v - u^g|^2 of the references by slot (N,), the slots each block of the
    screening loop screens (blocks, SLOT_BLOCK) int32, the filter's scratch
    (:func:`filter_scratch`, blocks x ``FILTER_CAP``: nine arrays) and which slots to
    screen (N,) bool).
    Allocated once: a step allocates nothing (in a VM each fresh page is a fault)."""
    if comm_state is None:
        comm_state = (np.zeros((n, RING, 6)), np.zeros(n, np.int64), np.zeros(n))
    ring, count, nxt = comm_state
    nblk = (n + SLOT_BLOCK - 1) // SLOT_BLOCK
    return (np.full((n, 2), np.nan), np.zeros(1, np.bool_), ring, count, nxt,
            np.zeros(n, np.bool_), np.empty((n, 4)), np.empty(n, np.bool_), np.full(n, -np.inf),
            np.zeros(n), np.zeros(4), np.full(3, -2, np.int64), np.empty((2, n)),
            np.empty((2, 0)), np.empty(n, np.int64), np.full(n, -np.inf),
            np.zeros((n, NEAR_CAP), np.int32), np.empty(n, np.int64), np.zeros(n, np.int64),
            np.empty((n, 4)), np.zeros(2), np.zeros(n, np.int64), np.empty((2, n)),
            np.empty((n, NEAR_CAP), np.int32), np.empty(n, np.int64), np.empty(n),
            np.empty((nblk, SLOT_BLOCK), np.int32), *filter_scratch(nblk, FILTER_CAP),
            np.zeros(n, np.bool_))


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


@numba.njit(cache=True, forceinline=True, error_model="numpy")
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


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _reference_velocity(i, speed_ref, heading_ref, cur, stride, comp):
    """(v_x, v_y, c_x, c_y): vehicle i's reference as a ground velocity and the current
    added to it (when guidance compensates the current)."""
    cx = cur[i * stride, 0] if comp else 0.0
    cy = cur[i * stride, 1] if comp else 0.0
    vx = speed_ref[i] * math.cos(heading_ref[i]) + cx
    vy = speed_ref[i] * math.sin(heading_ref[i]) + cy
    return vx, vy, cx, cy


@numba.njit(cache=True, forceinline=True, error_model="numpy")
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


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def slots_cover(cover, barrier):
    """True if a Verlet list of the guidance whose left-out pairs are at least reach apart
    (``cover`` = :func:`slots_reach`) lists every pair the filter must see (ideal sensing:
    measured distance <= range)."""
    return cover[0] >= barrier[BR_RANGE]


#: the slack bounds are kept only for a margin base >= this (m) (their tolerance has 1/base)
BOUND_BASE_MIN_M = 0.01


@numba.njit(cache=True, forceinline=True, error_model="numpy")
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


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _spread(x, y, u, v, x0, y0, u0, v0, c, lag):
    """s = |dq - c_q| + lag |dv - c_v| of a vehicle from (x0, y0, u0, v0) to (x, y, u, v)
    (:func:`_gather_slots`)."""
    cx, cy, cu, cv = c
    dx = x - x0 - cx
    dy = y - y0 - cy
    du = u - u0 - cu
    dv = v - v0 - cv
    qx = dx + lag * du
    qy = dy + lag * dv
    return math.sqrt(qx * qx + qy * qy) + lag * math.sqrt(du * du + dv * dv)


#: how far ahead (slots) :func:`_gather_slots` asks for the rows it will read by vehicle
PREFETCH_SLOTS = 32


@numba.njit(cache=True, inline="always")
def _gather_slots(meas, vel, active, perm, nf, st, acts, spread, lag, kept, c, rv, ugx, ugy,
                  dev2):
    """Measured x, y, v_x, v_y and activity by slot into ``st`` and ``acts``, and
    |v - u^g|^2 of each reference (``rv`` (2, N): the references as ground velocities by
    vehicle) by slot into ``dev2``: the slack-bound test then reads nothing by vehicle.
    Returns the largest spread (0 unless ``kept``).

    When ``kept`` (``st`` holds the last step's state in the same slot order) each slot's
    spread s_k = |dq_k - c_q| + lag |dv_k - c_v| goes into ``spread``, with q = x + lag v the
    lag-predicted position: a pair's kappa (:func:`~usvswarm.sensing.barrier._bound_key`)
    is gain/2 (|q_k - q_j| - base - lag |v_k - v_j|) less a tolerance that only grows with
    the distance, so it falls by at most gain/2 (|dq_k - dq_j| + lag |dv_k - dv_j|) in the
    step, with |dq_k - dq_j| <= |dq_k - c_q| + |dq_j - c_q| for any c_q (a common shift
    changes no distance; likewise dv): at most gain/2 (s_k + s_j). c, c_v: the swarm's
    mean changes (:func:`_shift`), c_q = c + lag c_v. The largest spread is a max
    reduction: the same in any order, so on any thread count.

    The rows by vehicle are asked for ``PREFETCH_SLOTS`` slots ahead (:func:`prefetch`):
    ``perm`` runs through several rows of the swarm at once, which the hardware's
    prefetcher does not follow."""
    big = 0.0
    rvx = rv[0]
    rvy = rv[1]
    for k in numba.prange(nf):
        if k + PREFETCH_SLOTS < nf:
            ia = perm[k + PREFETCH_SLOTS]
            prefetch(meas, ia)
            prefetch(vel, ia)
            prefetch(rvx, ia)
            prefetch(rvy, ia)
        i = perm[k]
        x = meas[i, 0]
        y = meas[i, 1]
        u = vel[i, 0]
        v = vel[i, 1]
        if kept:
            s = _spread(x, y, u, v, st[k, 0], st[k, 1], st[k, 2], st[k, 3], c, lag)
            spread[k] = s
            big = max(big, s)
        st[k, 0] = x
        st[k, 1] = y
        st[k, 2] = u
        st[k, 3] = v
        acts[k] = active[i]
        dev2[k] = deviation2(rvx[i], rvy[i], ugx, ugy)
    return big


#: a slot's vehicle id and slot in one sort key (id * SLOT_KEY + slot, :func:`_filter_slot`)
SLOT_KEY = 2**31


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _insertion_sort(a, m):
    """Sort ``a[:m]`` in place (a filter's few candidates: faster than ``np.sort`` there)."""
    for x in range(1, m):
        v = a[x]
        y = x - 1
        while y >= 0 and a[y] > v:
            a[y + 1] = a[y]
            y -= 1
        a[y + 1] = v


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _filter_slot(k, perm, lo, hi, nbr, st, acts, meas, vel, ugx, ugy, barrier, vmax, cur, stride,
                 comp, speed_ref, heading_ref, scratch):
    """The exact filter (:func:`_filter_one`) of the vehicle in slot k, which a screen
    flagged, on its candidates in range (of the slots ``nbr[lo:hi]``), read from the slot
    state ``st`` and ``acts`` (:func:`_gather_slots`: the measured values, copied, so the
    numbers of :func:`fill_direct`; near in memory, where ``meas`` by vehicle is not) and
    taken by vehicle, as the CSR list has them: the same half-planes in the same cyclic
    order (those out of range are off there), the same numbers. ``scratch``: one row of
    :func:`filter_scratch` (at least ``hi - lo`` long). True if it changed the
    references."""
    i = perm[k]
    vx, vy, cx, cy = _reference_velocity(i, speed_ref, heading_ref, cur, stride, comp)
    rng2 = barrier[BR_RANGE] ** 2
    mx = meas[i, 0]
    my = meas[i, 1]
    keys, ids, p_pos, p_vel, p_age, p_ok, p_act, cn, corr = scratch
    m = 0
    for q in range(lo, hi):
        s = nbr[q]
        rx = mx - st[s, 0]
        ry = my - st[s, 1]
        keys[m] = perm[s] * SLOT_KEY + s
        m += rx * rx + ry * ry <= rng2  # the test of constraints(): the others are off
    if m == 0:
        return False
    _insertion_sort(keys, m)
    for e in range(m):
        ids[e] = keys[e] // SLOT_KEY
        q = keys[e] - ids[e] * SLOT_KEY
        p_pos[e, 0] = st[q, 0]
        p_pos[e, 1] = st[q, 1]
        p_vel[e, 0] = st[q, 2]
        p_vel[e, 1] = st[q, 3]
        p_act[e] = acts[q]
    return _filter_one(i, vx, vy, cx, cy, 0, m, meas, vel, ugx, ugy, ids, p_pos, p_vel, p_age,
                       p_ok, p_act, False, barrier, vmax, cn, corr, speed_ref, heading_ref)


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def filter_scratch(rows, length):
    """Scratch of :func:`_filter_slot`, one row per block of slots (a block's filters run one
    after the other, on one thread): sort keys, ids, positions, velocities, ages (0), heard
    (True), activity, constraint rows and Dykstra corrections, each ``length`` long (the
    most candidates a slot has): held by the work space (:func:`workspace`), instead of
    nine allocations per filtered vehicle."""
    return (np.empty((rows, length), np.int64), np.empty((rows, length), np.int64),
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
def _carry_bounds(meas, vel, perm, pmid, pend, nf, ws, lag, gain, base, c):
    """Carry the slack bounds over a new Verlet list (one built since the last step, whose
    list left out no pair nearer than its reach, :func:`slots_reach`): slot k of the new
    list (vehicle i) takes K = min(K of i's old slot, K_new) and F = min(F of i's old slot,
    K_new), K_new (:func:`new_pair_bound`) for the pairs new to i's list, which were at
    least reach apart at the last step; its near candidates are the old ones, in their new
    slots (an old one no longer listed is screened all the same: out of range, it is never
    screened in). A slot with an inactive candidate keeps nothing (the bounds are those of
    shared half-planes). The spreads against each vehicle's old slot go into ``spread``
    (the step's kappa falls, as for a kept list). False (nothing carried) when a vehicle
    has no old slot or K_new is not positive."""
    st = ws[6]
    bound = ws[8]
    spread = ws[9]
    inv = ws[14]  # scratch: old slot by vehicle
    far = ws[15]
    near = ws[16]
    inv_new = ws[17]  # scratch: new slot by vehicle
    nf_old = ws[11][2]
    perm_old = ws[18]
    st_old = ws[19]
    near_n = ws[21]
    old = ws[22]  # scratch: K and F by old slot
    near_old = ws[23]
    near_n_old = ws[24]
    k_new = new_pair_bound(ws[20][0], ws[20][1], lag, gain, base)
    if not (k_new > 0.0 and 0 <= nf_old <= perm_old.shape[0]):
        return False
    n = meas.shape[0]
    for i in range(n):
        inv[i] = -1
        inv_new[i] = -1
    for k in range(nf_old):
        inv[perm_old[k]] = k
    missing = 0
    for k in range(nf):
        inv_new[perm[k]] = k
        missing += inv[perm[k]] < 0
    if missing > 0:
        return False
    for k in numba.prange(nf_old):
        for q in range(4):
            st_old[k, q] = st[k, q]
        old[0, k] = bound[k]
        old[1, k] = far[k]
        near_n_old[k] = near_n[k]
        for j in range(NEAR_CAP):
            near_old[k, j] = near[k, j]
    for k in numba.prange(nf):
        i = perm[k]
        ko = inv[i]
        spread[k] = _spread(meas[i, 0], meas[i, 1], vel[i, 0], vel[i, 1], st_old[ko, 0],
                            st_old[ko, 1], st_old[ko, 2], st_old[ko, 3], c, lag)
        shared = pmid[k] == pend[k]  # every candidate active
        bound[k] = min(old[0, ko], k_new) if shared else -np.inf
        f = min(old[1, ko], k_new) if shared else -np.inf
        m = near_n_old[ko] if f > -np.inf else 0
        lost = 0
        for j in range(m):
            q = inv_new[perm_old[near_old[ko, j]]]
            near[k, j] = q
            lost += q < 0  # no longer a slot (not finite): no split
        near_n[k] = m
        far[k] = f if lost == 0 else -np.inf
    return True


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def block_stride(nblk):
    """A stride coprime with ``nblk`` near 0.618 ``nblk``: block j of a ``prange`` over
    blocks is block (j stride) mod nblk, so the contiguous share of blocks each thread gets
    is spread over the whole slot range, where the screens are not (they gather where the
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


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _prefetch_screens(todo, cnt, near, near_n, far, st, perm, rv):
    """Ask for what the screens of one block read (:func:`prefetch`), before the first:
    each listed slot's (``todo[:cnt]``) near candidates, count, far bound and state row,
    then its reference by vehicle (``rv`` at ``perm[k]``) and the state rows of its near
    candidates (the slots its near row names, whatever screen the slot gets: a row not yet
    stored names slots all the same). A screen's time is that of its scattered loads;
    asked for together, they overlap."""
    rvx = rv[0]
    rvy = rv[1]
    for t in range(cnt):
        k = todo[t]
        prefetch(near, k)
        prefetch(near_n, k)
        prefetch(far, k)
        prefetch(st, k)
    for t in range(cnt):
        k = todo[t]
        prefetch(rvx, perm[k])
        prefetch(rvy, perm[k])
        for q in range(min(max(near_n[k], 0), NEAR_CAP)):
            prefetch(st, near[k, q])


#: the near band (m): a full screen marks as near the candidates whose kappa is below
#: |v - u^g| + gain/2 NEAR_BAND_M (:func:`~usvswarm.sensing.barrier.screen_slots_bound`)
NEAR_BAND_M = 6.0


@numba.njit(cache=True, inline="always")
def barrier_stage_slots(meas, vel, active, ugx, ugy, cur, comp, perm, ptr, pmid, pend, nbr, nf,
                        builds, step, cover, barrier, swarm_params, speed_ref, heading_ref, ref_vel,
                        acted, ws):
    """:func:`barrier_stage` with ideal sensing over the guidance's Verlet list (slot k is
    vehicle ``perm[k]``, its candidates the slots ``nbr[ptr[k]:pend[k]]``, the active ones
    before ``pmid[k]``), when :func:`slots_cover` holds: no candidate list of its own.
    Measured positions, velocities, activity and the references are gathered by slot for
    the screen (:func:`~usvswarm.sensing.barrier.screen_slots_bound`); a vehicle it flags
    is filtered exactly on its own candidates, as :func:`barrier_stage` would. ``ref_vel``
    (2, N): the references as ground velocities if the guidance gave them for these
    references (``ref_vel`` of :func:`~usvswarm.guidance.step.guidance_step_neighbours`),
    else (2, 0): made here from speed and heading. ``ws``: the engine's work space
    (:func:`workspace`), whose scratch arrays it uses. Returns how many slots were
    screened in full and how many on their near candidates only.

    **Slack bounds** (they save screens and change no result). A screened slot whose
    candidates are all active keeps K_k = min_j kappa_kj over its candidates
    (:func:`~usvswarm.sensing.barrier.screen_slots_bound`): while |v - u^g| <= K_k the
    screen finds nothing. Each later step lowers K_k by the most a kappa can have fallen,
    gain/2 (s_k + max_j s_j) (:func:`_gather_slots`), and a vehicle still within its bound
    is not screened. The bounds hold while the steps are consecutive (``step``: the step
    index); otherwise every slot is screened afresh. A new list (``builds``: the guidance's
    count of Verlet builds) keeps them by vehicle (:func:`_carry_bounds`, with ``cover``:
    :func:`slots_reach` of this step: the list's reach, kept for the next, and the mean
    velocity).

    **Near candidates.** A full screen also splits the slot's candidates at
    |v - u^g| + gain/2 ``NEAR_BAND_M``: the near ones (their slots, at most ``NEAR_CAP``;
    more: no split) and F_k, the least kappa of the others, lowered each step as K_k. A
    vehicle past K_k but within F_k can only be screened in by a near candidate, so only
    those are screened (and K_k becomes the least of their kappas and F_k); past F_k, the
    slot is screened in full again. A new list carries both (:func:`_carry_bounds`)."""
    vmax = swarm_params[SW_SPEED_MAX]
    stride = 0 if cur.shape[0] == 1 else 1
    rng2, lag, gain, base, _ = barrier_terms(barrier)
    n = meas.shape[0]
    st = ws[6]  # measured x, y, v_x, v_y by slot (one cache line per candidate)
    acts = ws[7]
    bound = ws[8]  # K_k by slot (m/s)
    spread = ws[9]  # s_k by slot (m)
    drift = ws[10]  # the swarm's mean position and velocity at the last step
    keep = ws[11]  # (step, Verlet builds, slots) of the bounds
    kept = keep[0] == step - 1 and base >= BOUND_BASE_MIN_M
    moved = kept and keep[1] != builds  # a new list since the last step
    kept = kept and keep[1] == builds and keep[2] == nf
    given = ref_vel.shape[1] == n
    rv = ref_vel if given else ws[12]  # the reference as a ground velocity (rows x, y)
    far = ws[15]  # F_k by slot (m/s)
    near = ws[16]  # the near candidates' slots by slot
    near_n = ws[21]  # how many near candidates
    if given:
        for i in numba.prange(n):
            acted[i] = False
    else:
        for i in numba.prange(n):  # vectorises (sincos; x and y in rows of their own; the
            acted[i] = False       # current in a loop of its own: a select here stops that)
            sn, cs = sincos(heading_ref[i])
            rv[0, i] = speed_ref[i] * cs
            rv[1, i] = speed_ref[i] * sn
        if comp:
            for i in numba.prange(n):
                rv[0, i] += cur[i * stride, 0]
                rv[1, i] += cur[i * stride, 1]
    c = _shift(cover, drift)
    finite = math.isfinite(c[0] + c[1] + c[2] + c[3])
    kept = kept and finite
    moved = moved and finite
    if moved:
        moved = _carry_bounds(meas, vel, perm, pmid, pend, nf, ws, lag, gain, base, c)
    dev2 = ws[25]  # |v - u^g|^2 by slot
    big = _gather_slots(meas, vel, active, perm, nf, st, acts, spread, lag, kept, c, rv, ugx, ugy,
                        dev2)
    if moved:  # the spreads against the old slots (_carry_bounds)
        for k in numba.prange(nf):
            big = max(big, spread[k])
    kept = kept or moved
    if keep[1] != builds or keep[2] != nf:
        perm_old = ws[18]  # the slot order the bounds are kept in
        for k in range(nf):
            perm_old[k] = perm[k]
    keep[0] = step
    keep[1] = builds
    keep[2] = nf
    ws[20][0] = cover[0]
    ws[20][1] = cover[1]
    fall = 0.5 * gain * (1.0 + 1e-9)
    band = 0.5 * gain * NEAR_BAND_M
    screened = 0
    screened_near = 0
    nblk = (nf + SLOT_BLOCK - 1) // SLOT_BLOCK
    sb = block_stride(nblk)
    most = 0
    for k in range(nf):  # an integer max: vectorises
        most = max(most, pend[k] - ptr[k])
    fits = nblk <= ws[26].shape[0]  # always for the engine's own work space (nf <= N)
    todo = ws[26] if fits else np.empty((nblk, SLOT_BLOCK), np.int32)  # row j: block j's slots
    if fits and most <= ws[27].shape[1]:  # row j: block j's filters
        fs = (ws[27], ws[28], ws[29], ws[30], ws[31], ws[32], ws[33], ws[34], ws[35])
    else:  # more candidates than the work space holds (a dense swarm)
        fs = filter_scratch(nblk, most)
    screen = ws[36] if ws[36].shape[0] >= nf else np.empty(nf, np.bool_)  # slots to screen
    for k in numba.prange(nf):  # the slack-bound test: no branch, one flat loop (it
        drop = fall * (spread[k] + big) + 1e-12  # vectorises; nested in a loop over
        b = bound[k] - drop                      # blocks it did not)
        f = far[k] - drop
        b = b if kept else -np.inf
        f = f if kept else -np.inf
        a = acts[k]
        within = a & within_bound(dev2[k], b)  # the screen would find nothing
        screen[k] = a & (not within)
        bound[k] = b if within else -np.inf  # a screened slot's is set below
        far[k] = f if a else -np.inf  # ... which reads this f
    for jj in numba.prange(nblk):  # the screens, by blocks spread over the threads (they
        j = (jj * sb) % nblk       # gather where the swarm is tight)
        b0 = j * SLOT_BLOCK
        cnt = 0
        for k in range(b0, min(nf, b0 + SLOT_BLOCK)):  # block j's slots to screen
            todo[j, cnt] = k
            cnt += screen[k]
        _prefetch_screens(todo[j], cnt, near, near_n, far, st, perm, rv)
        for t in range(cnt):
            k = todo[j, t]
            f = far[k]
            rvx = rv[0, perm[k]]
            rvy = rv[1, perm[k]]
            e2 = dev2[k]
            lo = ptr[k]
            hi = pend[k]
            if within_bound(e2, f):  # only a near candidate can be screened in
                c, key = screen_slots_near(k, rvx, rvy, near, near_n[k], st, ugx, ugy, rng2,
                                           lag, gain, base)
                bound[k] = min(key / KEY_SCALE, f)
                far[k] = f
                screened_near += 1
            elif pmid[k] == hi:  # every candidate active: screen and keep the bounds
                t_key = (math.sqrt(e2) + band) * KEY_SCALE
                # NaN too: all near (any split is valid: F_k is the least kappa of the
                # candidates left out)
                t_key = t_key if t_key < KEY_CLAMP else KEY_CLAMP
                c, key, fk, mask = screen_slots_bound(k, rvx, rvy, lo, hi, nbr, st, ugx, ugy,
                                                      rng2, lag, gain, base, np.int32(t_key))
                bound[k] = key / KEY_SCALE  # used only when kept (base >= BOUND_BASE_MIN_M)
                m = near_slots(k, lo, mask, nbr, near) if fk > -np.int32(KEY_CLAMP) else -1
                near_n[k] = m
                far[k] = fk / KEY_SCALE if m >= 0 else -np.inf
                screened += 1
            else:
                c = screen_slots(k, rvx, rvy, lo, hi, nbr, st, acts, ugx, ugy, rng2, lag, gain,
                                 base)
                bound[k] = -np.inf
                far[k] = -np.inf
                screened += 1
            if c > 0:
                acted[perm[k]] = _filter_slot(k, perm, lo, hi, nbr, st, acts, meas, vel, ugx,
                                              ugy, barrier, vmax, cur, stride, comp,
                                              speed_ref, heading_ref,
                                              (fs[0][j], fs[1][j], fs[2][j], fs[3][j],
                                               fs[4][j], fs[5][j], fs[6][j], fs[7][j],
                                               fs[8][j]))
    return screened, screened_near
