"""Broadcast communication and the relative sensor: what vehicle i knows of neighbour j.

Each vehicle j broadcasts its measured position, measured ground velocity and whether it
is under control every ``1 / broadcast_hz`` s, from a phase drawn per vehicle; the last
``RING`` messages of each sender are kept (``ring``: (N, RING, 6) = t_sent, x, y, vx, vy,
active). Receiver i hears message k of j after ``latency_s`` unless it is lost
(probability ``packet_loss``, independent per receiver and message: a counter-based draw
of (seed, i, j, k)) or j is farther than ``radio_range_m`` (the range is tested on the
current true distance). Guidance uses the newest message i has heard, dead-reckoned by its
velocity over its age when ``dead_reckoning``; the age is known and sets the safety margin.
The swarm is taken to have been communicating before t = 0: each sender's ring starts
with one message, sent one period before its first broadcast, of its initial state.
A vehicle that lost control keeps broadcasting (its radio is not its propulsion) and
says so (the ``active`` field): neighbours treat it as an obstacle.

Relative sensor (UWB or radar): within ``relative_range_m`` vehicle i measures the range
and bearing to j; the errors (range std, bearing std) are redrawn every sample
(``1 / relative_rate_hz``) and held between samples, applied to the current geometry.
j is then placed at i's own GNSS position + the measured vector, so GNSS errors of the pair
do not enter the spacing (i's own error moves i's whole picture, not its gaps).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usvswarm.params.sensing import (
    SN_COMM_ON,
    SN_DEAD_RECKONING,
    SN_LATENCY,
    SN_LOSS,
    SN_RADIO_RANGE,
    SN_REL_BEARING_SIGMA,
    SN_REL_ON,
    SN_REL_PERIOD,
    SN_REL_RANGE,
    SN_REL_RANGE_SIGMA,
)
from usvswarm.sensing.rng import normal2, uniform

#: messages kept per sender (the newest heard one is searched among these)
RING = 32
R_T, R_X, R_Y, R_VX, R_VY, R_ACT = 0, 1, 2, 3, 4, 5
#: salts separating the independent random streams of one seed
SALT_LOSS = 1
SALT_RELATIVE = 2
SALT_PHASE = 3


def comm_state(n: int, period_s: float, seed: int, positions, velocities, active):
    """Fresh (ring (N, RING, 6), count (N,), next_send (N,)) for ``n`` vehicles.

    Phases are uniform in [0, period) from ``seed``; message 0 of every sender, sent one
    period before its first broadcast, carries the initial measured state.
    """
    ring = np.zeros((n, RING, 6))
    count = np.ones(n, np.int64)
    phase = _phases(n, period_s, seed)
    ring[:, 0, R_T] = phase - period_s
    ring[:, 0, R_X] = positions[:, 0]
    ring[:, 0, R_Y] = positions[:, 1]
    ring[:, 0, R_VX] = velocities[:, 0]
    ring[:, 0, R_VY] = velocities[:, 1]
    ring[:, 0, R_ACT] = np.asarray(active, float)
    return ring, count, phase.copy()


@numba.njit(cache=True)
def _phases(n, period_s, seed):
    out = np.empty(n)
    for j in range(n):
        out[j] = period_s * uniform(seed, SALT_PHASE, j, 0)
    return out


@numba.njit(cache=True, inline="always")
def broadcast(t, meas, vel, active, period_s, ring, count, next_send):
    """Senders whose time has come write their measured state into their ring."""
    for j in numba.prange(meas.shape[0]):
        if t + 1e-9 >= next_send[j]:
            slot = count[j] % RING
            ring[j, slot, R_T] = t
            ring[j, slot, R_X] = meas[j, 0]
            ring[j, slot, R_Y] = meas[j, 1]
            ring[j, slot, R_VX] = vel[j, 0]
            ring[j, slot, R_VY] = vel[j, 1]
            ring[j, slot, R_ACT] = 1.0 if active[j] else 0.0
            count[j] += 1
            late = math.floor((t + 1e-9 - next_send[j]) / period_s) + 1.0
            next_send[j] += late * period_s


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def heard(i, j, t, seed, ring, count, latency_s, loss):
    """Slot of the newest message of j that i has heard at t, or -1."""
    k = count[j] - 1
    stop = max(count[j] - RING, 0)
    while k >= stop:
        slot = k % RING
        if ring[j, slot, R_T] + latency_s <= t + 1e-9:
            if loss <= 0.0 or uniform(seed, SALT_LOSS, i * 2147483647 + j, k) >= loss:
                return slot
        k -= 1
    return -1


@numba.njit(cache=True, inline="always")
def perceive(t, seed, true_pos, meas, vel, active, offsets, index, sensing, ring, count,
             out_pos, out_vel, out_age, out_ok, out_act):
    """Perceived state of every candidate neighbour (CSR ``offsets``/``index`` over i).

    Writes, per CSR entry e = (i, j): position and velocity of j as i knows it, the age of
    that knowledge (s), whether i knows j at all, and j's known control state.
    """
    comm = sensing[SN_COMM_ON] != 0.0
    rel = sensing[SN_REL_ON] != 0.0
    latency = sensing[SN_LATENCY]
    loss = sensing[SN_LOSS]
    radio2 = sensing[SN_RADIO_RANGE] ** 2
    rel2 = sensing[SN_REL_RANGE] ** 2
    sr = sensing[SN_REL_RANGE_SIGMA]
    sb = sensing[SN_REL_BEARING_SIGMA]
    rel_period = sensing[SN_REL_PERIOD]
    dr = sensing[SN_DEAD_RECKONING] != 0.0
    sample = int(math.floor(t / rel_period + 1e-9)) if rel else 0
    for i in numba.prange(offsets.shape[0] - 1):
        for e in range(offsets[i], offsets[i + 1]):
            j = index[e]
            dx = true_pos[j, 0] - true_pos[i, 0]
            dy = true_pos[j, 1] - true_pos[i, 1]
            d2 = dx * dx + dy * dy
            ok = True
            age = 0.0
            vx = vel[j, 0]
            vy = vel[j, 1]
            act = active[j]
            px = meas[j, 0]
            py = meas[j, 1]
            if comm:
                slot = -1
                if d2 <= radio2:
                    slot = heard(i, j, t, seed, ring, count, latency, loss)
                if slot < 0:
                    ok = False
                else:
                    age = t - ring[j, slot, R_T]
                    vx = ring[j, slot, R_VX]
                    vy = ring[j, slot, R_VY]
                    act = ring[j, slot, R_ACT] != 0.0
                    px = ring[j, slot, R_X]
                    py = ring[j, slot, R_Y]
                    if dr:
                        px += vx * age
                        py += vy * age
            if rel and d2 <= rel2:
                d = math.sqrt(d2)
                n1, n2 = normal2(seed, SALT_RELATIVE, i * 2147483647 + j, sample)
                if d > 0.0:
                    ux = dx / d
                    uy = dy / d
                else:
                    ux = 1.0
                    uy = 0.0
                er = sr * n1
                eb = d * sb * n2
                px = meas[i, 0] + dx + er * ux - eb * uy
                py = meas[i, 1] + dy + er * uy + eb * ux
                ok = True  # seen by the sensor; the velocity may be an old message's
            out_pos[e, 0] = px
            out_pos[e, 1] = py
            out_vel[e, 0] = vx
            out_vel[e, 1] = vy
            out_age[e] = age if not (rel and d2 <= rel2) else 0.0
            out_ok[e] = ok
            out_act[e] = act
