"""Fixed-step simulation of the online layer (no plotting, no file I/O).

Each step, for the whole swarm at once (arrays, numba):

1. measured positions (true + optional GPS noise) and ground velocities;
2. :func:`usvswarm.guidance.guidance_step`: barycentre virtual-target guidance (Eqs. 8-12),
   saturated aggregation and collision avoidance (Eqs. 13-17), shoreline repulsion, giving a
   speed and heading reference per vehicle;
3. the VT arc length is integrated, ``s += s_dot dt`` (clamped to [0, L]);
4. :func:`usvswarm.vehicles.vehicle_step`: each vehicle's controllers and dynamics track the
   references under the sea current (Eq. 2).

The run stops when the barycentre reaches the path's end (capture radius) or at ``t_max``.
Any non-finite state raises :class:`~usvswarm.errors.SimulationError` naming the time and
the vehicle. Randomness (initial jitter, GPS noise) comes only from the ``rng`` passed in.

One body, two compiled entry points: :func:`_advance` (one thread, small swarms) and
:func:`_advance_threaded` (``parallel=True``: the per-vehicle ``prange`` loops of the
inlined guidance and vehicle kernels run on all numba threads, from ``THREADED_MIN_N``
vehicles). Nothing is summed across threads, so both give the same numbers bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numba
import numpy as np

from usvswarm.errors import SimulationError
from usvswarm.guidance.swarm import (
    SW_SPEED_MAX,
    SW_SPEED_MIN,
    SwarmParams,
    guidance_step,
    land_lookup,
)
from usvswarm.guidance.virtual_target import VirtualTargetParams
from usvswarm.sim.result import SimResult
from usvswarm.traffic.domain import ship_repulsion_kernel
from usvswarm.vehicles import VehicleModel, initial_state, params_array
from usvswarm.vehicles.base import ground_velocity_one, vehicle_step

STATUS_RUNNING = 0
STATUS_ARRIVED = 1
STATUS_NONFINITE = 2
#: swarms of this many vehicles or more use the threaded step; below it, starting the
#: threads costs more than they save (crossover measured at 128-256 Otters on 2 cores)
THREADED_MIN_N = 256


@dataclass(frozen=True)
class SimConfig:
    """Integration settings.

    dt_s: fixed step, s. t_max_s: time limit, s. record_dt_s: sampling of the result, s.
    gps_noise_m: standard deviation of the position noise the guidance sees, m (per axis).
    gps_noise_tau_s: correlation time of that noise, s: 0 = white (independent every step),
        > 0 = first-order Gauss-Markov (how GNSS errors behave: slow wander, not jitter).
    losses: ((vehicle, t_s), ...): vehicle stops responding at t_s (vehicle loss).
    threads: numba threads for swarms of ``THREADED_MIN_N`` vehicles or more (0 = numba's
        current setting, all cores by default; 1 = serial); smaller swarms always run on one
        thread. The numbers do not depend on it (no cross-thread sums).
    """

    dt_s: float = 0.1
    t_max_s: float = 3600.0
    record_dt_s: float = 0.5
    gps_noise_m: float = 0.0
    gps_noise_tau_s: float = 0.0
    losses: tuple = ()
    threads: int = 0


def gps_noise(rng: np.random.Generator, n_steps: int, n: int, sigma_m: float, tau_s: float,
              dt_s: float, previous: np.ndarray | None = None) -> np.ndarray:
    """(n_steps, n, 2) position errors, m: white, or Gauss-Markov continuing ``previous``.

    Gauss-Markov: e[k] = a e[k-1] + sqrt(1 - a^2) sigma w[k], a = exp(-dt/tau), stationary with
    standard deviation sigma (the first sample is drawn from the stationary law).
    """
    w = rng.normal(0.0, sigma_m, (n_steps, n, 2))
    if tau_s <= 0:
        return w
    from scipy.signal import lfilter

    a = math.exp(-dt_s / tau_s)
    if previous is None:
        previous = rng.normal(0.0, sigma_m, (n, 2)) / a  # so that e[0] is stationary
    zi = (a * previous)[None]
    e, _ = lfilter([math.sqrt(1.0 - a * a)], [1.0, -a], w, axis=0, zi=zi)
    return e


def initial_formation(path, n: int, formation, *, spacing_m: float = 10.0, offset_m=(0.0, 0.0),
                      jitter_m: float = 0.0, rng: np.random.Generator | None = None):
    """Initial positions (N, 2) and headings (N,) around the path start.

    ``formation``: a :class:`usvswarm.scenario.Formation` or its value ("line-abreast",
    "column", "grid"); line-abreast is the paper's "parallel" start: side by side across the
    initial tangent, centred on the start (+ ``offset_m`` = (along, across) in m).
    """
    kind = getattr(formation, "value", formation)
    p0 = np.asarray(path.position(0.0), float).reshape(2)
    psi0 = float(path.tangent_angle(0.0))
    t = np.array([math.cos(psi0), math.sin(psi0)])
    nrm = np.array([-t[1], t[0]])
    centre = p0 + offset_m[0] * t + offset_m[1] * nrm
    k = np.arange(n) - (n - 1) / 2.0
    if kind == "line-abreast":
        along, across = np.zeros(n), -k * spacing_m
    elif kind == "column":
        along, across = -k * spacing_m, np.zeros(n)
    elif kind == "grid":
        side = int(math.ceil(math.sqrt(n)))
        i = np.arange(n)
        along = -(i // side - (math.ceil(n / side) - 1) / 2.0) * spacing_m
        across = -(i % side - (side - 1) / 2.0) * spacing_m
    else:
        raise SimulationError(f"unknown formation {formation!r}")
    pos = centre + along[:, None] * t + across[:, None] * nrm
    if jitter_m > 0:
        if rng is None:
            raise SimulationError("jitter_m > 0 needs an rng")
        pos = pos + rng.normal(0.0, jitter_m, pos.shape)
    return pos, np.full(n, psi0)


@numba.njit(cache=True, inline="always")
def _advance_body(n_steps, k0, dt, state, s_vt, loss_t, noise, use_noise, path_ds, px, py, ppsi,
                  land_index, res, cur2, cur12, vt_p, sw_p, model_id, veh_p, record_every,
                  rec, status, ships, ship_dom, ship_gain):
    """Advance ``n_steps`` fixed steps from step index ``k0``; records every ``record_every``.

    Per-vehicle loops are ``prange`` (here and in the inlined guidance and vehicle kernels);
    sums over vehicles (barycentre) stay serial, so both entry points give identical numbers.
    ``rec`` holds the record arrays (see :func:`simulate`), ``status`` [code, t, vehicle].
    ``ships`` (n_steps, S, 4) ship states per step and ``ship_dom`` (S, 4) their domains for
    the last-resort repulsion (S = 0: no ships, nothing changes).
    """
    r_t, r_pos, r_psi, r_u, r_vel, r_sref, r_href, r_cen, r_s, r_rho, r_nu, r_act, r_shore, r_k = rec
    n = state.shape[0]
    vel = np.empty((n, 2))
    meas = np.empty((n, 2))
    active = np.empty(n, np.bool_)
    bad = np.empty(n, np.bool_)
    in_domain = np.empty(n, np.bool_)
    length = path_ds * (px.shape[0] - 1)
    for j in range(n_steps):
        k = k0 + j
        t = k * dt
        for i in numba.prange(n):
            vel[i, 0], vel[i, 1] = ground_velocity_one(state, i, cur2[0], cur2[1])
            active[i] = t < loss_t[i]
            meas[i, 0] = state[i, 0]
            meas[i, 1] = state[i, 1]
            if use_noise:
                meas[i, 0] += noise[j, i, 0]
                meas[i, 1] += noise[j, i, 1]
        s_dot, rho, nu, psi_star, sref, href, shore, arrived = guidance_step(
            meas, vel, state[:, 2], active, s_vt[0], path_ds, px, py, ppsi, land_index, res,
            cur12, vt_p, sw_p)
        if ships.shape[1] > 0:  # traffic: ship domains, outside the saturation
            ship_repulsion_kernel(meas, active, ships[j], ship_dom, ship_gain, sw_p[SW_SPEED_MIN],
                                  sw_p[SW_SPEED_MAX], sref, href, in_domain)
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
        vehicle_step(model_id, state, sref, href, cur2, dt, veh_p, active)
        for i in numba.prange(n):
            ok = True
            for c in range(state.shape[1]):
                ok = ok & math.isfinite(state[i, c])
            bad[i] = not ok
        for i in range(n):
            if bad[i]:
                status[0] = STATUS_NONFINITE
                status[1] = t + dt
                status[2] = i
                return j + 1
    return n_steps


@numba.njit(cache=True)
def _advance(n_steps, k0, dt, state, s_vt, loss_t, noise, use_noise, path_ds, px, py, ppsi,
             land_index, res, cur2, cur12, vt_p, sw_p, model_id, veh_p, record_every, rec, status,
             ships, ship_dom, ship_gain):
    """:func:`_advance_body` on one thread (the fastest for small swarms)."""
    return _advance_body(n_steps, k0, dt, state, s_vt, loss_t, noise, use_noise, path_ds, px, py,
                         ppsi, land_index, res, cur2, cur12, vt_p, sw_p, model_id, veh_p,
                         record_every, rec, status, ships, ship_dom, ship_gain)


@numba.njit(cache=True, parallel=True)
def _advance_threaded(n_steps, k0, dt, state, s_vt, loss_t, noise, use_noise, path_ds, px, py,
                      ppsi, land_index, res, cur2, cur12, vt_p, sw_p, model_id, veh_p,
                      record_every, rec, status, ships, ship_dom, ship_gain):
    """:func:`_advance_body` with its per-vehicle loops on all numba threads (large swarms)."""
    return _advance_body(n_steps, k0, dt, state, s_vt, loss_t, noise, use_noise, path_ds, px, py,
                         ppsi, land_index, res, cur2, cur12, vt_p, sw_p, model_id, veh_p,
                         record_every, rec, status, ships, ship_dom, ship_gain)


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
    vehicle="otter",
    vehicle_params=None,
    vt: VirtualTargetParams | None = None,
    swarm: SwarmParams | None = None,
    current_en=(0.0, 0.0),
    config: SimConfig | None = None,
    rng: np.random.Generator | None = None,
    initial_speed_mps: float = 0.0,
    progress: Callable[[float], None] | None = None,
    path_table_ds_m: float = 0.5,
    traffic=None,
    traffic_params=None,
) -> SimResult:
    """Simulate the swarm along ``path`` on ``grid`` (None = open water); see module docstring.

    ``traffic``: a :class:`usvswarm.traffic.ships.Traffic` and ``traffic_params`` its
    :class:`usvswarm.params.traffic.TrafficSection` (COLREGs decisions between chunks, see
    :mod:`usvswarm.sim.traffic_hooks`); the ships are recorded in ``extras["traffic"]``.
    """
    vt = vt or VirtualTargetParams()
    swarm = swarm or SwarmParams()
    config = config or SimConfig()
    model = VehicleModel[str(getattr(vehicle, "value", vehicle)).upper()]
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
    n_total = int(math.ceil(config.t_max_s / dt - 1e-9))
    record_every = max(1, int(round(config.record_dt_s / dt)))
    n_rec = n_total // record_every + 3
    r_t = np.zeros(n_rec)
    r_pos = np.zeros((n_rec, n, 2))
    r_psi = np.zeros((n_rec, n))
    r_u = np.zeros((n_rec, n))
    r_vel = np.zeros((n_rec, n, 2))
    r_sref = np.zeros((n_rec, n))
    r_href = np.zeros((n_rec, n))
    r_cen = np.zeros((n_rec, 2))
    r_s = np.zeros(n_rec)
    r_rho = np.zeros(n_rec)
    r_nu = np.zeros(n_rec)
    r_act = np.zeros((n_rec, n), np.bool_)
    r_shore = np.zeros((n_rec, n), np.bool_)
    r_k = np.zeros(1, np.int64)
    rec = (r_t, r_pos, r_psi, r_u, r_vel, r_sref, r_href, r_cen, r_s, r_rho, r_nu, r_act, r_shore,
           r_k)
    status = np.zeros(3)
    s_vt = np.zeros(1)
    use_noise = config.gps_noise_m > 0
    if use_noise and rng is None:
        raise SimulationError("gps_noise_m > 0 needs an rng")
    # chunks: progress between them; noise drawn per chunk (bounded memory)
    chunk = max(1, min(2000, int(2_000_000 // max(n, 1))))
    hook = _traffic_hook(traffic, traffic_params, table, grid, vt, dt)
    vt_arr = vt.as_array()
    no_ships = np.zeros((1, 0, 4))
    ships, ship_dom, ship_gain = no_ships, np.zeros((0, 4)), 0.0
    if hook is not None:
        chunk = hook.chunk_steps if hook.enabled else chunk
        ship_dom, ship_gain = hook.domain, hook.gain
    k = 0
    model_id = int(model)
    last_noise = None
    advance, n_threads = _kernel_for(n, int(config.threads))
    saved_threads = numba.get_num_threads()
    try:
        numba.set_num_threads(n_threads)
        while k < n_total:
            m = min(chunk, n_total - k)
            if hook is not None:
                vt_arr = hook.vt_array(vt.as_array(), k, state, s_vt[0], loss_t, cur2)
                ships = hook.ships_chunk(k, m)
            if use_noise:
                noise = gps_noise(rng, m, n, config.gps_noise_m, config.gps_noise_tau_s, dt,
                                  last_noise)
                last_noise = noise[-1]
            else:
                noise = np.zeros((1, 1, 2))
            done = advance(m, k, dt, state, s_vt, loss_t, noise, use_noise, table.ds_m, px, py,
                           ppsi, land_index, res, cur2, cur12, vt_arr, swarm.as_array(),
                           model_id, veh_p, record_every, rec, status, ships, ship_dom, ship_gain)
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
                    swarm.as_array(), model_id, veh_p, 1, rec, np.zeros(3),
                    hook.ships_chunk(k, 1) if hook is not None else no_ships, ship_dom, ship_gain)
    finally:
        numba.set_num_threads(saved_threads)
    m = int(r_k[0])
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
    )


def _traffic_hook(traffic, params, table, grid, vt, dt):
    """The run's :class:`usvswarm.sim.traffic_hooks.TrafficHook` (None without ships)."""
    if traffic is None or len(traffic) == 0:
        return None
    from usvswarm.params.traffic import TrafficSection
    from usvswarm.sim.traffic_hooks import TrafficHook

    return TrafficHook(traffic, params or TrafficSection(), table, grid, vt.as_array(), dt)
