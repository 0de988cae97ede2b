"""The sensing and safety stages of one simulation step (called from the engine's kernel).

:func:`perceive_stage` (before guidance): keeps the candidate neighbour list (CSR, on true
positions, radius + skin, rebuilt when a vehicle has moved more than skin / 2 since the
last build: a Verlet list), lets every vehicle broadcast, and fills what each vehicle
perceives of each candidate; with non-ideal sensing it also sums Eqs. (13)-(17) over the
perceived neighbours. :func:`barrier_stage` (after guidance): the barrier filter on each
vehicle's velocity reference, then speed and heading references again.

``ws`` (work space) is a tuple of arrays owned by the engine, see :func:`workspace`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usvswarm.params.guidance import SW_SPEED_MAX
from usvswarm.params.sensing import BR_ITER, SN_DEAD_RECKONING, SN_PERIOD
from usvswarm.sensing.aggregate import aggregate_perceived
from usvswarm.sensing.barrier import constraints, project, violated
from usvswarm.sensing.comm import RING, broadcast, perceive
from usvswarm.sensing.neighbours import csr_within

#: Verlet skin of the candidate list (m): rebuilt when a vehicle moved skin / 2
SKIN_M = 6.0
# flags
F_PERCEIVE, F_BARRIER, F_COMM, F_NFLAGS = 0, 1, 2, 3


def workspace(n: int, comm_state=None):
    """Engine-owned arrays: (ref_pos (N,2), built (1,) bool, ring, count, next_send)."""
    if comm_state is None:
        comm_state = (np.zeros((n, RING, 6)), np.zeros(n, np.int64), np.zeros(n))
    ring, count, nxt = comm_state
    return (np.full((n, 2), np.nan), np.zeros(1, np.bool_), ring, count, nxt)


@numba.njit(cache=True)
def _moved(true_pos, ref_pos, half_skin2):
    for i in range(true_pos.shape[0]):
        dx = true_pos[i, 0] - ref_pos[i, 0]
        dy = true_pos[i, 1] - ref_pos[i, 1]
        if not (dx * dx + dy * dy <= half_skin2):
            return True
    return False


@numba.njit(cache=True)
def candidate_list(true_pos, radius_m, ref_pos, built, offsets, index):
    """The CSR candidate list, rebuilt if needed (returns (offsets, index, rebuilt))."""
    if built[0] and not _moved(true_pos, ref_pos, (0.5 * SKIN_M) ** 2):
        return offsets, index, False
    offsets, index = csr_within(true_pos, radius_m + SKIN_M)
    for i in range(true_pos.shape[0]):
        ref_pos[i, 0] = true_pos[i, 0]
        ref_pos[i, 1] = true_pos[i, 1]
    built[0] = True
    return offsets, index, True


@numba.njit(cache=True, inline="always")
def perceive_stage(t, seed, true_pos, meas, vel, active, flags, sensing, swarm_params, ws,
                   offsets, index, p_pos, p_vel, p_age, p_ok, p_act, s_out):
    """Broadcast, perceive every candidate, and (if perceiving) S_i into ``s_out``."""
    ring = ws[2]
    count = ws[3]
    nxt = ws[4]
    if not flags[F_PERCEIVE]:
        return  # ideal sensing: neighbours are read directly (``direct`` constraints)
    if flags[F_COMM]:
        broadcast(t, meas, vel, active, sensing[SN_PERIOD], ring, count, nxt)
    perceive(t, seed, true_pos, meas, vel, active, offsets, index, sensing, ring, count,
             p_pos, p_vel, p_age, p_ok, p_act)
    aggregate_perceived(meas, active, offsets, index, p_pos, p_ok, p_act, swarm_params, s_out)


@numba.njit(cache=True, inline="always")
def barrier_stage(meas, vel, active, ugx, ugy, cur, comp, offsets, index, p_pos, p_vel, p_age,
                  p_ok, p_act, direct, sensing, barrier, swarm_params, cn, corr, speed_ref,
                  heading_ref, acted):
    """Filter each active vehicle's velocity reference; rewrite its speed and heading.

    The reference is rebuilt as a ground velocity (speed_ref along heading_ref, plus the
    current when guidance compensates it), projected by :func:`project`, and turned back
    into references (only for a vehicle whose reference breaks a half-plane,
    :func:`~usvswarm.sensing.barrier.violated`: the others are left as they are, as
    :func:`project` would); a filtered reference may be slower than the paper's lower bound
    (stopping is how a USV gives way), never faster than its upper bound.
    """
    dr = sensing[SN_DEAD_RECKONING] != 0.0
    iters = int(barrier[BR_ITER])
    vmax = swarm_params[SW_SPEED_MAX]
    stride = 0 if cur.shape[0] == 1 else 1
    for i in numba.prange(meas.shape[0]):
        acted[i] = False
        if not active[i]:
            continue
        cx = cur[i * stride, 0] if comp else 0.0
        cy = cur[i * stride, 1] if comp else 0.0
        vx = speed_ref[i] * math.cos(heading_ref[i]) + cx
        vy = speed_ref[i] * math.sin(heading_ref[i]) + cy
        # the usual case, checked without writing the half-planes: none is broken
        if not violated(i, vx, vy, meas, vel, active, ugx, ugy, offsets, index, p_pos, p_vel,
                        p_age, p_ok, p_act, direct, dr, barrier):
            continue
        m = constraints(i, meas, vel, active, ugx, ugy, offsets, index, p_pos, p_vel, p_age,
                        p_ok, p_act, direct, dr, barrier, cn)
        if m == 0:
            continue
        fx, fy, changed = project(i, vx, vy, offsets, cn, corr, iters)
        if not changed:
            continue
        acted[i] = True
        wx = fx - cx
        wy = fy - cy
        sp = math.sqrt(wx * wx + wy * wy)
        if sp > 1e-9:
            heading_ref[i] = math.atan2(wy, wx)
        speed_ref[i] = min(sp, vmax)
