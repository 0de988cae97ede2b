"""Fixed-step simulation of the online layer (no plotting, no file I/O).

Each step, for the whole swarm at once (arrays, numba):

1. measured positions (true + optional GNSS error) and ground velocities;
2. with imperfect sensing (:mod:`usvswarm.sensing`): broadcasts, the state each vehicle
   last heard from each neighbour (dead-reckoned, its age known) or its relative sensor,
   and the aggregation sums over those perceived neighbours;
3. :func:`usvswarm.guidance.step.guidance_step_neighbours`: barycentre virtual-target
   guidance (Eqs. 8-12; with ships, the COLREGs course and speed of the swarm), saturated
   aggregation and collision avoidance (Eqs. 13-17), shoreline repulsion, giving a speed
   and heading reference per vehicle; with reference shaping on, on positions predicted
   one vehicle lag ahead;
4. the last-resort ship-domain repulsion (:mod:`usvswarm.traffic.domain`), the barrier
   filter (``safety = "barrier"``, :mod:`usvswarm.sensing.barrier`) and reference shaping
   (:mod:`usvswarm.vehicles.reference`);
5. the VT arc length is integrated, ``s += s_dot dt`` (clamped to [0, L]);
6. :func:`usvswarm.vehicles.vehicle_step`: each vehicle's controllers and dynamics track the
   references under the sea current (Eq. 2).

COLREGs decisions are taken between chunks of steps (:mod:`usvswarm.sim.traffic_hooks`);
what is set up before the first step lives in :mod:`usvswarm.sim.setup`, the stages of a
step in :mod:`usvswarm.sim.stages`.
The run stops when the barycentre reaches the path's end (capture radius) or at ``t_max``.
Records are kept every ``record_dt_s`` in arrays that start at one chunk of steps and double
when full, so memory follows the simulated time, not ``t_max_s``; the working set is checked
against the available memory before the first step (:mod:`usvswarm.memory`).
Any non-finite state raises :class:`~usvswarm.errors.SimulationError` naming the time and
the vehicle. Randomness (initial jitter, GPS noise) comes only from the ``rng`` passed in.

One step loop, compiled twice: :data:`_advance` (one thread, small swarms) calls the
serial stages, :data:`_advance_threaded` the ``parallel=True`` ones (their per-vehicle
``prange`` loops run on all numba threads, from ``THREADED_MIN_N`` vehicles). Nothing that
changes a result is summed across threads, so both give the same numbers bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np

from usvswarm.errors import SimulationError
from usvswarm.guidance.step import neighbour_state_for
from usvswarm.guidance.swarm import SwarmParams, land_lookup
from usvswarm.guidance.virtual_target import VirtualTargetParams
from usvswarm.memory import check_fits
from usvswarm.numerics import compiled_variant
from usvswarm.params.guidance import SW_PAIR_FLOOR, SW_SPEED_MAX, SW_SPEED_MIN
from usvswarm.params.reference import RF_ON, RF_PREDICT, ReferenceParams
from usvswarm.params.sensing import BarrierParams, SensingParams, pair_floor_m
from usvswarm.params.sim import MAX_STEPS, MIN_DT_S, Formation, SimConfig
from usvswarm.params.vehicles import OtterParams, VehicleModel
from usvswarm.sensing.stage import F_BARRIER, F_PERCEIVE, no_lists
from usvswarm.sim.result import SimResult
from usvswarm.sim.setup import copy_sens as _copy_sens
from usvswarm.sim.setup import gps_noise, initial_formation
from usvswarm.sim.setup import grow_records as _grow_records
from usvswarm.sim.setup import new_records as _new_records
from usvswarm.sim.setup import record_bytes as _record_bytes
from usvswarm.sim.setup import sensing_tuple as _sensing_tuple
from usvswarm.sim.setup import traffic_hook as _traffic_hook
from usvswarm.sim.stages import (
    SERIAL,
    THREADED,
    barrier,
    first_nonfinite,
    guidance,
    measure,
    perceive,
    predict,
    shape,
    ship_repulsion,
    vehicles,
)
from usvswarm.vehicles import initial_state, params_array
from usvswarm.vehicles.base import as_vehicle_model

__all__ = ["SimConfig", "Formation", "simulate", "initial_formation", "gps_noise",
           "THREADED_MIN_N"]

STATUS_RUNNING = 0
STATUS_ARRIVED = 1
STATUS_NONFINITE = 2
#: swarms of this many vehicles or more use the threaded step; below it, starting the
#: threads costs more than they save (crossover measured at 128-256 Otters on 2 cores)
THREADED_MIN_N = 256


def _advance_body(n_steps, k0, dt, state, s_vt, loss_t, noise, use_noise, path_ds, px, py, ppsi,
                  land_index, res, cur2, cur12, vt_p, sw_p, model_id, veh_p, record_every,
                  rec, status, nb, sens, traf):
    """Advance ``n_steps`` fixed steps from step index ``k0``; records every ``record_every``.

    The step loop, compiled twice (:data:`_advance`, :data:`_advance_threaded`): its stages
    are the kernels of :mod:`usvswarm.sim.stages`, serial or threaded. ``rec`` holds the
    record arrays (see :func:`simulate`), ``status`` [code, t, vehicle], ``nb`` the
    guidance's neighbour (Verlet-list) state, kept across steps; ``sens`` the sensing,
    safety-filter and reference-shaping arrays (:func:`usvswarm.sim.setup.sensing_tuple`);
    ``traf`` = (ships (n_steps, S, 4) ship states per step, ship_dom (S, 4) their domains,
    gain (1,)) for the last-resort domain repulsion (S = 0: no ships, nothing changes).

    Each step: measured positions and velocities; with imperfect sensing, the perceived
    neighbours (:mod:`usvswarm.sensing`) and their aggregation sums; guidance on the
    positions predicted ``predict_s`` ahead (reference shaping on: a lead that damps the
    aggregation loop against the vehicles' lag); the barrier filter; reference shaping;
    the vehicles, whose heading autopilot gets the shaped reference plus the feedforward
    lead ``r_d / k_p``.
    """
    (r_t, r_pos, r_psi, r_u, r_vel, r_sref, r_href, r_cen, r_s, r_rho, r_nu, r_act, r_shore, r_bar,
     r_k) = rec
    flags, sn_p, br_p, rf_p, seed, radius, ws, ref_state = sens
    ships, ship_dom, ship_gain = traf
    n = state.shape[0]
    in_domain = np.empty(n, np.bool_)
    vel = np.empty((n, 2))
    meas = np.empty((n, 2))
    active = np.empty(n, np.bool_)
    bad = np.empty(n, np.bool_)
    length = path_ds * (px.shape[0] - 1)
    predict_s = rf_p[RF_PREDICT] if rf_p[RF_ON] != 0.0 else 0.0
    gpos = np.empty((n, 2))
    cmd_h = np.empty(n)
    s_given = np.empty((n if flags[F_PERCEIVE] else 0, 2))
    acted = np.zeros(n, np.bool_)  # the barrier changed the reference, this step
    ref_vel = np.empty((2, n if flags[F_BARRIER] else 0))  # the guidance's, for the barrier
    no_ref_vel = np.empty((2, 0))
    acted_since = ws[5]  # ... at some step since the last record (kept across chunks)
    lists = no_lists(n)  # the CSR candidate list, when sensing or the filter needs one
    ws[1][0] = False  # rebuild the candidate list at the start of every chunk
    for j in range(n_steps):
        k = k0 + j
        t = k * dt
        measure(state, t, loss_t, noise, j, use_noise, cur2, vel, active, meas)
        if flags[F_PERCEIVE]:
            lists = perceive(t, seed[0], state, meas, vel, active, flags, sn_p, sw_p, ws,
                             radius[0], lists, s_given)
        predict(meas, vel, predict_s, gpos)
        s_dot, rho, nu, psi_star, sref, href, shore, arrived, nb = guidance(
            gpos, vel, state[:, 2], active, s_vt[0], path_ds, px, py, ppsi, land_index, res,
            cur12, vt_p, sw_p, nb, s_given, ref_vel)
        if ships.shape[1] > 0:  # traffic: ship domains, outside the saturation
            ship_repulsion(meas, active, ships[j], ship_dom, ship_gain[0], sw_p[SW_SPEED_MIN],
                           sw_p[SW_SPEED_MAX], sref, href, in_domain)
        if flags[F_BARRIER] and not arrived:
            lists = barrier(k, state, meas, vel, active, vt_p, psi_star, cur12, sw_p, sn_p, br_p,
                            predict_s, flags, nb, ws, radius[0], lists, sref, href,
                            ref_vel if ships.shape[1] == 0 else no_ref_vel, acted, acted_since)
        shape(sref, href, active, ref_state, dt, rf_p, cmd_h)
        if k % record_every == 0 or arrived:
            m = r_k[0]
            if m < r_t.shape[0]:
                r_t[m] = t
                cx = 0.0
                cy = 0.0
                na = 0
                for i in range(n):
                    r_pos[m, i, 0] = state[i, 0]
                    r_pos[m, i, 1] = state[i, 1]
                    r_psi[m, i] = state[i, 2]
                    r_u[m, i] = state[i, 3]
                    r_vel[m, i, 0] = vel[i, 0]
                    r_vel[m, i, 1] = vel[i, 1]
                    r_sref[m, i] = sref[i]
                    r_href[m, i] = href[i]
                    r_act[m, i] = active[i]
                    r_shore[m, i] = shore[i]
                    r_bar[m, i] = acted_since[i]
                    acted_since[i] = False
                    if active[i]:
                        cx += state[i, 0]
                        cy += state[i, 1]
                        na += 1
                if na > 0:
                    r_cen[m, 0] = cx / na
                    r_cen[m, 1] = cy / na
                else:
                    r_cen[m, 0] = np.nan
                    r_cen[m, 1] = np.nan
                r_s[m] = s_vt[0]
                r_rho[m] = rho
                r_nu[m] = nu
                r_k[0] = m + 1
        if arrived:
            status[0] = STATUS_ARRIVED
            status[1] = t
            return j
        s_new = s_vt[0] + s_dot * dt
        s_vt[0] = min(max(s_new, 0.0), length)
        vehicles(model_id, state, sref, cmd_h, cur2, dt, veh_p, active)
        i = first_nonfinite(state, bad)
        if i >= 0:
            status[0] = STATUS_NONFINITE
            status[1] = t + dt
            status[2] = i
            return j + 1
    return n_steps


#: the step loop on one thread (the fastest for small swarms)
_advance = compiled_variant(_advance_body, "_serial")
#: the step loop whose stages run their per-vehicle loops on all numba threads (large swarms);
#: not cached (about 8 s to compile, once per process): a cached kernel that calls
#: ``parallel=True`` kernels can crash numba when another process loads its cache (numba
#: issue 8578; seen here with numba 0.68), while cached parallel kernels called from an
#: uncached one load like any other
_advance_threaded = compiled_variant(_advance_body, "_threaded", bind=THREADED, cache=False)
#: the cached kernels a simulation may compile, and the one it compiles in every process
#: (the CLI says when a run included compiling)
KERNELS = (_advance, *SERIAL.values(), *THREADED.values())
KERNELS_UNCACHED = (_advance_threaded,)


def _kernel_for(n: int, threads: int):
    """The step kernel for ``n`` vehicles and its thread count: serial, or threaded from
    ``THREADED_MIN_N`` vehicles on with ``threads`` threads (0 = numba's current setting,
    ``numba.get_num_threads()``: all cores unless NUMBA_NUM_THREADS or a caller lowered it)."""
    if threads < 0:
        raise SimulationError(f"threads must be >= 0, got {threads}")
    current = numba.get_num_threads()
    use = current if threads == 0 else min(threads, numba.config.NUMBA_NUM_THREADS)
    if use <= 1 or n < THREADED_MIN_N:
        return _advance, current
    return _advance_threaded, use


def simulate(
    path,
    grid,
    positions,
    headings,
    *,
    vehicle: VehicleModel | str = VehicleModel.OTTER,
    vehicle_params=None,
    vt: VirtualTargetParams | None = None,
    swarm: SwarmParams | None = None,
    current_en=(0.0, 0.0),
    config: SimConfig | None = None,
    rng: np.random.Generator | None = None,
    initial_speed_mps: float = 0.0,
    progress: Callable[[float], None] | None = None,
    path_table_ds_m: float = 0.5,
    sensing: SensingParams | None = None,
    barrier: BarrierParams | None = None,
    reference: ReferenceParams | None = None,
    seed: int = 0,
    traffic=None,
    traffic_params=None,
) -> SimResult:
    """Simulate the swarm along ``path`` on ``grid`` (None = open water); see module docstring.

    ``sensing``: what the vehicles know of each other (None: ideal, the paper's; the GNSS
    error itself is ``config.gps_noise_m``). ``barrier``: the safety filter's parameters
    (None: the paper's law alone). ``reference``: reference shaping (None: the raw
    references of Eqs. 11-16). ``seed``: seeds the counter-based draws of the sensing
    models (packet loss, relative-sensor noise, broadcast phases).
    ``traffic``: a :class:`usvswarm.traffic.ships.Traffic` and ``traffic_params`` its
    :class:`usvswarm.params.traffic.TrafficSection` (COLREGs decisions between chunks, see
    :mod:`usvswarm.sim.traffic_hooks`); the ships are recorded in ``extras["traffic"]``.
    """
    vt = vt or VirtualTargetParams()
    swarm = swarm or SwarmParams()
    config = config or SimConfig()
    sensing = sensing or SensingParams(gnss_noise_m=config.gps_noise_m,
                                       gnss_tau_s=config.gps_noise_tau_s)
    model = as_vehicle_model(vehicle)
    pos = np.ascontiguousarray(positions, float).reshape(-1, 2)
    n = pos.shape[0]
    state = initial_state(model, pos, np.asarray(headings, float), initial_speed_mps, vehicle_params)
    veh_p = params_array(model, vehicle_params)
    table = path.table(path_table_ds_m)
    px, py, ppsi = (np.ascontiguousarray(a, float) for a in (table.x, table.y, table.psi))
    land_index, res = land_lookup(grid)
    cur2 = np.asarray(current_en, float).reshape(2).copy()
    cur12 = cur2.reshape(1, 2).copy()
    loss_t = np.full(n, np.inf)
    for v, t_s in config.losses:
        if not 0 <= int(v) < n:
            raise SimulationError(f"vehicle loss: vehicle {v} does not exist (N = {n})")
        loss_t[int(v)] = float(t_s)
    dt = float(config.dt_s)
    if not dt >= MIN_DT_S:
        raise SimulationError(f"dt_s must be >= {MIN_DT_S:g} s, got {config.dt_s!r}")
    if barrier is not None:
        barrier.check_step(dt)
    if reference is not None:
        reference.check_step(dt)
    if model is VehicleModel.OTTER:
        (vehicle_params or OtterParams()).check_step(dt)
    n_total = int(math.ceil(config.t_max_s / dt - 1e-9))
    if n_total > MAX_STEPS:
        raise SimulationError(
            f"t_max_s / dt_s = {config.t_max_s:g} / {dt:g} s is {n_total:.3g} steps, more than "
            f"the {MAX_STEPS:.0e} one run may take")
    # at most every n_total steps (a record interval past the run: the first and last states)
    record_every = max(1, int(round(min(config.record_dt_s / dt, max(n_total, 1)))))
    n_rec_max = n_total // record_every + 3
    # chunks: progress between them; noise drawn per chunk (bounded memory); with ships, the
    # COLREGs decision interval (decisions are taken between chunks)
    chunk = max(1, min(2000, int(2_000_000 // max(n, 1))))
    hook = _traffic_hook(traffic, traffic_params, table, grid, vt, dt)
    vt_arr = vt.as_array()
    no_ships = (np.zeros((1, 0, 4)), np.zeros((0, 4)), np.zeros(1))
    traf = no_ships
    if hook is not None and hook.enabled:
        chunk = hook.chunk_steps
    per_chunk = min(n_rec_max, chunk // record_every + 3)
    use_noise = config.gps_noise_m > 0
    # the working set: state, per-vehicle arrays of the step (~64 doubles each), one chunk of
    # noise and the first chunk of records; the records then grow with the simulated time
    need = (state.nbytes + n * 64 * 8 + (chunk * n * 16 if use_noise else 0)
            + per_chunk * _record_bytes(n))
    check_fits(need, f"simulating {n} vehicles", SimulationError,
               "lower initial.n_vehicles")
    rec = _new_records(per_chunk, n)
    r_k = rec[-1]
    status = np.zeros(3)
    s_vt = np.zeros(1)
    nb = neighbour_state_for(pos, swarm)  # Verlet list kept across steps (empty if unused)
    sens = _sensing_tuple(sensing, barrier, reference, swarm, model, vehicle_params, pos, state,
                          int(seed))
    sw_arr = swarm.as_array()
    if barrier is not None:  # the spacing the filter's margins need (2 eta when ideal)
        sw_arr[SW_PAIR_FLOOR] = pair_floor_m(sensing, barrier, 2.0 * swarm.eta_m, vt.speed_mps,
                                             swarm.visibility_m)
    if use_noise and rng is None:
        raise SimulationError("gps_noise_m > 0 needs an rng")
    k = 0
    model_id = int(model)
    last_noise = None
    advance, n_threads = _kernel_for(n, int(config.threads))
    saved_threads = numba.get_num_threads()
    try:
        numba.set_num_threads(n_threads)
        while k < n_total:
            m = min(chunk, n_total - k)
            # room for this chunk's records (+ arrival and final sample): grow by doubling
            want = int(r_k[0]) + m // record_every + 3
            if want > rec[0].shape[0]:
                rec = _grow_records(rec, min(n_rec_max, max(want, 2 * rec[0].shape[0])), k * dt)
                r_k = rec[-1]
            if hook is not None:
                vt_arr = hook.vt_array(vt.as_array(), k, state, s_vt[0], loss_t, cur2)
                traf = hook.kernel_ships(k, m)
            if use_noise:
                noise = gps_noise(rng, m, n, config.gps_noise_m, config.gps_noise_tau_s, dt,
                                  last_noise)
                last_noise = noise[-1]
            else:
                noise = np.zeros((1, 1, 2))
            done = advance(m, k, dt, state, s_vt, loss_t, noise, use_noise, table.ds_m, px, py,
                           ppsi, land_index, res, cur2, cur12, vt_arr, sw_arr,
                           model_id, veh_p, record_every, rec, status, nb, sens, traf)
            k += done
            if progress is not None:
                progress(k * dt)
            if status[0] != STATUS_RUNNING:
                break
        if status[0] == STATUS_NONFINITE:
            raise SimulationError(
                f"state of vehicle {int(status[2])} became non-finite at t = {status[1]:.2f} s "
                f"(dt = {dt} s, model {model.name.lower()})"
            )
        arrived = status[0] == STATUS_ARRIVED
        if not arrived:
            # final sample at t_max (state after the last step)
            advance(1, k, dt, state.copy(), s_vt.copy(), loss_t, np.zeros((1, 1, 2)), False,
                    table.ds_m, px, py, ppsi, land_index, res, cur2, cur12, vt_arr,
                    sw_arr, model_id, veh_p, 1, rec, np.zeros(3), nb,
                    _copy_sens(sens), hook.kernel_ships(k, 1) if hook is not None else no_ships)
    finally:
        numba.set_num_threads(saved_threads)
    m = int(r_k[0])
    (r_t, r_pos, r_psi, r_u, r_vel, r_sref, r_href, r_cen, r_s, r_rho, r_nu, r_act, r_shore, r_bar,
     _) = rec
    extras = {} if hook is None else {"traffic": hook.record(r_t[:m].copy())}
    return SimResult(
        t=r_t[:m].copy(),
        positions=r_pos[:m].copy(),
        headings=r_psi[:m].copy(),
        speeds=r_u[:m].copy(),
        ground_velocity=r_vel[:m].copy(),
        speed_ref=r_sref[:m].copy(),
        heading_ref=r_href[:m].copy(),
        centroid=r_cen[:m].copy(),
        vt_s=r_s[:m].copy(),
        along_track_m=r_rho[:m].copy(),
        cross_track_m=r_nu[:m].copy(),
        active=r_act[:m].copy(),
        shore_active=r_shore[:m].copy(),
        arrived=bool(arrived),
        path_length_m=float(table.ds_m * (len(px) - 1)),
        dt_s=dt,
        extras=extras,
        barrier_active=r_bar[:m].copy() if barrier is not None else None,
    )
