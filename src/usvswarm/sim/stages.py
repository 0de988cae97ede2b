"""The stages of one simulation step, each its own compiled kernel, serial and threaded.

The engine's step loop (:func:`usvswarm.sim.engine._advance_body`) calls, in order:
:func:`measure`, :func:`perceive` (imperfect sensing), :func:`predict`, :data:`guidance`
(:func:`usvswarm.guidance.step.guidance_step_neighbours`), :data:`ship_repulsion`
(traffic), :func:`barrier` (the safety filter), :func:`shape` (reference shaping),
:data:`vehicles` (:func:`usvswarm.vehicles.base.vehicle_step`) and
:func:`first_nonfinite`.

Each stage is compiled twice (:func:`usvswarm.numerics.compiled_variant`): the names of
this module are the serial kernels (``prange`` runs as ``range``) and :data:`THREADED`
maps the same names to ``parallel=True`` kernels, whose per-vehicle ``prange`` loops,
those of the kernels inlined into them included, run on all numba threads. Separate
kernels, instead of one body with every stage inlined, compile in a fraction of the time
and show up one by one in a profiler. Nothing that changes a result is summed across
threads, so both variants give the same numbers bit for bit.
"""

from __future__ import annotations

import math

import numba

from usvswarm.guidance.step import guidance_step_neighbours, held_course
from usvswarm.guidance.verlet import I_BUILDS, I_NF, verlet_in_use
from usvswarm.numerics import compiled_variant
from usvswarm.params.guidance import SW_VISIBILITY, VT_COMPENSATE, VT_SPEED
from usvswarm.params.reference import RF_ON
from usvswarm.sensing.stage import (
    F_PERCEIVE,
    barrier_stage,
    barrier_stage_slots,
    fill_direct,
    perceive_stage,
    slots_cover,
    slots_reach,
    staged_lists,
)
from usvswarm.traffic.domain import ship_repulsion_kernel
from usvswarm.vehicles.base import ground_velocity_one, vehicle_step
from usvswarm.vehicles.reference import shape_references

__all__ = ["SERIAL", "THREADED", "measure", "perceive", "predict", "guidance", "ship_repulsion",
           "barrier", "shape", "vehicles", "first_nonfinite"]


def _measure(state, t, loss_t, noise, j, use_noise, cur2, vel, active, meas):
    """Ground velocities (Eq. 2), activity at ``t`` and measured positions (true + the
    GNSS error ``noise[j]`` when ``use_noise``)."""
    for i in numba.prange(state.shape[0]):
        vel[i, 0], vel[i, 1] = ground_velocity_one(state, i, cur2[0], cur2[1])
        active[i] = t < loss_t[i]
        meas[i, 0] = state[i, 0]
        meas[i, 1] = state[i, 1]
        if use_noise:
            meas[i, 0] += noise[j, i, 0]
            meas[i, 1] += noise[j, i, 1]


def _perceive(t, seed, state, meas, vel, active, flags, sn_p, sw_p, ws, radius_m, lists,
              s_given):
    """Imperfect sensing: the candidate lists (rebuilt when needed, returned), broadcasts,
    what each vehicle perceives of each candidate and the aggregation sums ``s_given``
    (:func:`usvswarm.sensing.stage.perceive_stage`)."""
    lists = staged_lists(state[:, 0:2], radius_m, ws, lists)
    offsets, index, p_pos, p_vel, p_age, p_ok, p_act, cn, corr = lists
    perceive_stage(t, seed, state[:, 0:2], meas, vel, active, flags, sn_p, sw_p, ws, offsets,
                   index, p_pos, p_vel, p_age, p_ok, p_act, s_given)
    return lists


def _predict(meas, vel, predict_s, gpos):
    """The positions guidance sees: measured, or predicted ``predict_s`` ahead."""
    if predict_s > 0.0:
        for i in numba.prange(meas.shape[0]):
            gpos[i, 0] = meas[i, 0] + predict_s * vel[i, 0]
            gpos[i, 1] = meas[i, 1] + predict_s * vel[i, 1]
    else:
        gpos[:, :] = meas


def _barrier(k, state, meas, vel, active, vt_p, psi_star, cur12, sw_p, sn_p, br_p, predict_s,
             flags, nb, ws, radius_m, lists, sref, href, ref_vel, acted, acted_since):
    """The barrier filter on every vehicle's references (in place; ``acted``: where it
    changed them, OR-ed into ``acted_since``); returns the candidate lists. ``ref_vel``:
    the references as ground velocities from the guidance, or (2, 0) if something changed
    the references since (ship domains).

    With ideal sensing over the guidance's Verlet list when it covers the filter's range
    (:func:`~usvswarm.sensing.stage.barrier_stage_slots`), else over the CSR candidate
    list (:func:`~usvswarm.sensing.stage.barrier_stage`)."""
    n = meas.shape[0]
    u_star = vt_p[VT_SPEED]
    psi_g = held_course(vt_p, psi_star)
    ugx = u_star * math.cos(psi_g)
    ugy = u_star * math.sin(psi_g)
    comp = vt_p[VT_COMPENSATE] != 0.0
    slots = not flags[F_PERCEIVE] and verlet_in_use(nb, n)
    cover = (slots_reach(meas, vel, sw_p[SW_VISIBILITY], predict_s) if slots
             else (0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    if slots and slots_cover(cover, br_p):
        # ideal sensing: the guidance's Verlet list holds every pair the filter sees
        barrier_stage_slots(meas, vel, active, ugx, ugy, cur12, comp, nb[2], nb[3], nb[4],
                            nb[5], nb[6], nb[9][I_NF], nb[9][I_BUILDS], k, cover, br_p, sw_p,
                            sref, href, ref_vel, acted, ws)
    else:
        if not flags[F_PERCEIVE]:  # ideal sensing: each candidate as it measures itself
            lists = staged_lists(state[:, 0:2], radius_m, ws, lists)
            offsets, index, p_pos, p_vel, p_age, p_ok, p_act, cn, corr = lists
            fill_direct(meas, vel, active, index, p_pos, p_vel, p_age, p_ok, p_act)
        offsets, index, p_pos, p_vel, p_age, p_ok, p_act, cn, corr = lists
        barrier_stage(meas, vel, active, ugx, ugy, cur12, comp, offsets, index, p_pos, p_vel,
                      p_age, p_ok, p_act, sn_p, br_p, sw_p, cn, corr, sref, href, acted)
    for i in numba.prange(n):
        acted_since[i] |= acted[i]
    return lists


def _shape(sref, href, active, ref_state, dt, rf_p, cmd_h):
    """Reference shaping (in place, :func:`usvswarm.vehicles.reference.shape_references`)
    and the heading the autopilot gets, the shaped reference plus the lead r_d / k_p
    (``cmd_h``); without shaping ``cmd_h`` is the raw reference."""
    if rf_p[RF_ON] != 0.0:
        shape_references(sref, href, active, ref_state, dt, rf_p, cmd_h)
    else:
        cmd_h[:] = href


def _first_nonfinite(state, bad):
    """The first vehicle with a non-finite state, or -1."""
    for i in numba.prange(state.shape[0]):
        ok = True
        for c in range(state.shape[1]):
            ok = ok & math.isfinite(state[i, c])
        bad[i] = not ok
    for i in range(state.shape[0]):
        if bad[i]:
            return i
    return -1


_STAGES = {"measure": _measure, "perceive": _perceive, "predict": _predict,
           "guidance": guidance_step_neighbours.py_func,
           "ship_repulsion": ship_repulsion_kernel.py_func, "barrier": _barrier,
           "shape": _shape, "vehicles": vehicle_step.py_func,
           "first_nonfinite": _first_nonfinite}
#: the stages compiled serial (also this module's names)
SERIAL = {name: compiled_variant(fn, "_serial") for name, fn in _STAGES.items()}
#: the same stages compiled ``parallel=True`` (the threaded step loop's globals)
THREADED = {name: compiled_variant(fn, "_threaded", parallel=True)
            for name, fn in _STAGES.items()}

measure = SERIAL["measure"]
perceive = SERIAL["perceive"]
predict = SERIAL["predict"]
guidance = SERIAL["guidance"]
ship_repulsion = SERIAL["ship_repulsion"]
barrier = SERIAL["barrier"]
shape = SERIAL["shape"]
vehicles = SERIAL["vehicles"]
first_nonfinite = SERIAL["first_nonfinite"]
