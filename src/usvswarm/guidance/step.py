"""The whole-swarm guidance step (Eqs. 8-18) and the choice of neighbour search.

For every vehicle at once::

    v_i = u^g + u_i^s + f_i     (Eq. 11: common VT term, saturated aggregation (16), shore term)

Decisions (beyond the paper, see NOTES.md):

* **Barycentre** of the active vehicles and their mean measured ground velocity follow
  the path (:mod:`usvswarm.guidance.virtual_target`); inactive (lost) vehicles are not
  steered (``speed_ref = 0``, heading kept) and only repel (``interaction``).
* **Shore**: the term is added outside the saturation and the shoreward component of
  ``u^g`` is removed for that vehicle (:mod:`usvswarm.guidance.shore`).
* **Current compensation**: with ``compensate_current`` the desired ground velocity is
  turned into a through-water one, ``w_i = v_i - c_i``, before speed and heading references
  are formed (the vehicle crabs). Without it (paper) the reference is ``v_i`` itself.
* **References**: ``speed_ref = clip(|w_i|, speed_min, speed_max)`` (paper bounds
  [0.2, 1.5] m/s), ``heading_ref = atan2(w_y, w_x)`` in (-pi, pi]; if ``|w_i| < 1e-9`` m/s
  the current heading is kept.
* **Neighbour search** (``SwarmParams.neighbours``, :func:`resolve_method`): all pairs,
  cell list, or the Verlet list, whose state the caller keeps across steps
  (:func:`guidance_step_neighbours`; the engine does). ``auto``: all pairs up to
  ``cell_list_above_n`` vehicles, above it the Verlet list with a persistent state and the
  cell list without one. A Verlet request without a persistent state builds a list for
  that call only.
* **Threads**: every per-vehicle loop is a ``numba.prange`` in a kernel marked
  ``inline="always"``: a plain loop from Python or a serial kernel, threads when inlined
  into a ``parallel=True`` entry point (the engine's threaded step). Only such top-level
  entry points are ``parallel=True``, which keeps numba's on-disk cache safe (a cached
  kernel calling a separately compiled ``parallel=True`` kernel can crash). Nothing is
  summed across threads, so thread count never changes a number.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usvswarm.guidance.cell_list import interaction_sum_cell_list
from usvswarm.guidance.interaction import _saturate, interaction_sum_all_pairs
from usvswarm.guidance.shore import _shore_one
from usvswarm.guidance.verlet import (
    I_NF,
    _empty_state,
    _fresh_state,
    interaction_sum_verlet,
    neighbour_state,
    verlet_build,
)
from usvswarm.guidance.virtual_target import vt_guidance
from usvswarm.params.guidance import (
    NB_ALL_PAIRS,
    NB_AUTO,
    NB_CELL_LIST,
    NB_VERLET,
    SW_CELL_LIST_ABOVE_N,
    SW_ETA,
    SW_KSAT,
    SW_METHOD,
    SW_SHORE_GAIN,
    SW_SPEED_MAX,
    SW_SPEED_MIN,
    VT_COMPENSATE,
    VT_COURSE,
    VT_SPEED,
)


@numba.njit(cache=True)
def resolve_method(n, swarm_params, persistent):
    """The neighbour search (``NB_*`` code) for ``n`` vehicles; ``persistent``: the caller
    keeps a Verlet state across steps (``auto`` then picks the Verlet list above
    ``cell_list_above_n`` vehicles, else the cell list)."""
    method = int(swarm_params[SW_METHOD])
    if method == NB_AUTO:
        if n <= swarm_params[SW_CELL_LIST_ABOVE_N]:
            return NB_ALL_PAIRS
        return NB_VERLET if persistent else NB_CELL_LIST
    return method


@numba.njit(cache=True, inline="always")
def interaction_sum_neighbours(positions, active, swarm_params, out, nb):
    """S_i into ``out`` with the method of ``swarm_params``, keeping the Verlet state ``nb``
    (from :func:`usvswarm.guidance.verlet.neighbour_state`; ``neighbour_state(0)`` = none);
    returns the state (a new tuple when the list grew)."""
    n = positions.shape[0]
    persistent = nb[0].shape[0] == n and n > 0
    method = resolve_method(n, swarm_params, persistent)
    if method == NB_ALL_PAIRS:
        interaction_sum_all_pairs(positions, active, swarm_params, out)
    elif method == NB_CELL_LIST:
        interaction_sum_cell_list(positions, active, swarm_params, out)
    else:
        if not persistent:
            nb = _fresh_state(n)
        nb = interaction_sum_verlet(positions, active, swarm_params, out, nb)
    return nb


@numba.njit(cache=True, inline="always")
def interaction_sum_kernel(positions, active, swarm_params, out):
    """S_i into ``out`` with the method of ``swarm_params`` (no state kept: ``auto`` is the
    cell list above ``cell_list_above_n`` vehicles)."""
    interaction_sum_neighbours(positions, active, swarm_params, out, _empty_state())


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def held_course(vt_params, psi_star):
    """The course of u^g (Eq. 12): the one held for COLREGs (``VT_COURSE``, set by
    :mod:`usvswarm.sim.traffic_hooks`) if finite, else psi* of Eq. (10)."""
    c = vt_params[VT_COURSE]
    return c if math.isfinite(c) else psi_star


@numba.njit(cache=True, inline="always")
def guidance_step_neighbours(positions, velocities, headings, active, s_m, path_ds_m, path_x,
                             path_y, path_psi, land_index, resolution_m, current_en, vt_params,
                             swarm_params, nb, s_given, ref_vel):
    """:func:`guidance_step` keeping the Verlet state ``nb`` across steps; returns its eight
    results and the state (pass it to the next step).

    ``s_given`` (N, 2): the aggregation sums S_i when they were computed elsewhere (over
    perceived neighbours, :mod:`usvswarm.sensing`); a (0, 2) array: computed here.
    ``ref_vel`` (2, N): also the references as ground velocities, rows x and y (speed_ref
    along heading_ref, plus the current when it is compensated; the barrier filter's
    screen reads them, :mod:`usvswarm.sensing.stage`), from the vector the references are
    made of, to rounding; a (2, 0) array: not wanted.
    """
    n = positions.shape[0]
    speed_ref = np.zeros(n)
    heading_ref = np.empty(n)
    shore_active = np.zeros(n, np.bool_)
    # barycentre of the active vehicles and its measured ground velocity
    na = 0
    bx = 0.0
    by = 0.0
    bvx = 0.0
    bvy = 0.0
    for i in range(n):
        heading_ref[i] = headings[i]
        if active[i]:
            na += 1
            bx += positions[i, 0]
            by += positions[i, 1]
            bvx += velocities[i, 0]
            bvy += velocities[i, 1]
    if na == 0:
        return 0.0, 0.0, 0.0, 0.0, speed_ref, heading_ref, shore_active, False, nb
    bx /= na
    by /= na
    bvx /= na
    bvy /= na
    s_dot, rho, nu, psi_star, arrived = vt_guidance(
        bx, by, bvx, bvy, s_m, path_ds_m, path_x, path_y, path_psi, vt_params
    )
    u_star = vt_params[VT_SPEED]
    if arrived:
        ugx = 0.0
        ugy = 0.0
    else:
        psi_g = held_course(vt_params, psi_star)
        ugx = u_star * math.cos(psi_g)  # Eq. (12)
        ugy = u_star * math.sin(psi_g)
    # aggregation, Eqs. (13)-(17), saturated by Eq. (16)
    if s_given.shape[0] == n:
        s = s_given
    else:
        s = np.empty((n, 2))
        nb = interaction_sum_neighbours(positions, active, swarm_params, s, nb)
    k_sat = swarm_params[SW_KSAT]
    eta = swarm_params[SW_ETA]
    shore_gain = swarm_params[SW_SHORE_GAIN]
    comp = vt_params[VT_COMPENSATE] != 0.0
    stride = 0 if current_en.shape[0] == 1 else 1  # current row: 0 (shared) or i
    vmin = swarm_params[SW_SPEED_MIN]
    vmax = swarm_params[SW_SPEED_MAX]
    want_rv = ref_vel.shape[1] == n
    for i in numba.prange(n):
        if not active[i]:
            if want_rv:
                ref_vel[0, i] = current_en[i * stride, 0] if comp else 0.0
                ref_vel[1, i] = current_en[i * stride, 1] if comp else 0.0
            continue
        # saturated aggregation (16); shore term outside the saturation
        usx, usy = _saturate(s[i, 0], s[i, 1], k_sat)
        fx, fy, nx, ny, on = _shore_one(positions[i, 0], positions[i, 1], True, land_index,
                                        resolution_m, eta, shore_gain)
        shore_active[i] = on
        gx = ugx
        gy = ugy
        if on:
            toward = gx * nx + gy * ny
            if toward < 0.0:  # remove the shoreward component of u^g
                gx -= toward * nx
                gy -= toward * ny
        vx = gx + usx + fx
        vy = gy + usy + fy
        if comp:
            r = i * stride
            vx -= current_en[r, 0]
            vy -= current_en[r, 1]
        sp = math.sqrt(vx * vx + vy * vy)
        if sp > 1e-9:
            heading_ref[i] = math.atan2(vy, vx)
        speed_ref[i] = min(max(sp, vmin), vmax)
        if want_rv:
            if sp > 1e-9:
                f = speed_ref[i] / sp
                wx = f * vx
                wy = f * vy
            else:
                wx = speed_ref[i] * math.cos(heading_ref[i])
                wy = speed_ref[i] * math.sin(heading_ref[i])
            if comp:
                wx += current_en[i * stride, 0]
                wy += current_en[i * stride, 1]
            ref_vel[0, i] = wx
            ref_vel[1, i] = wy
    return s_dot, rho, nu, psi_star, speed_ref, heading_ref, shore_active, arrived, nb


@numba.njit(cache=True)
def guidance_step(positions, velocities, headings, active, s_m, path_ds_m, path_x, path_y,
                  path_psi, land_index, resolution_m, current_en, vt_params, swarm_params):
    """One guidance step for the whole swarm (Eqs. 8-18); see ``usvswarm.guidance`` for I/O.

    No neighbour state is kept (``auto`` uses all pairs or the cell list); the engine calls
    :func:`guidance_step_neighbours` with its Verlet state instead. Not inlined: an njit
    caller links to this one cached kernel (serial) instead of compiling the whole guidance
    into itself; a ``parallel=True`` caller that wants threaded loops inlines
    :func:`guidance_step_neighbours`.
    """
    r = guidance_step_neighbours(positions, velocities, headings, active, s_m, path_ds_m, path_x,
                                 path_y, path_psi, land_index, resolution_m, current_en, vt_params,
                                 swarm_params, _empty_state(), np.empty((0, 2)),
                                 np.empty((2, 0)))
    return r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7]


def neighbour_state_for(positions, swarm_params) -> tuple:
    """The neighbour state a caller that keeps one across steps (the engine) passes to
    :func:`guidance_step_neighbours`: an empty one unless the search resolves to the Verlet
    list for these vehicles, else a fresh one with room for 1.5 times the candidates of a list
    built at ``positions`` (it grows on demand). ``swarm_params``: a :class:`SwarmParams`."""
    p = np.ascontiguousarray(positions, dtype=np.float64).reshape(-1, 2)
    prm = swarm_params.as_array()
    n = p.shape[0]
    if n == 0 or resolve_method(n, prm, True) != NB_VERLET:
        return neighbour_state(0)
    built = verlet_build(p, np.ones(n, np.bool_), prm, neighbour_state(n))
    need = int(built[3][int(built[9][I_NF])])
    return neighbour_state(n, need + need // 2 + 16)
