"""What a simulation needs before its first step, beside the kernel (no numba here).

Initial formations, the GNSS error draws, the record arrays (they grow with the simulated
time, not with ``t_max_s``), the sensing / safety / reference-shaping tuple of the kernel
(:func:`sensing_tuple`) and the traffic hook: :mod:`usvswarm.sim.engine` composes them.
"""

from __future__ import annotations

import math

import numpy as np

from usvswarm.errors import SimulationError
from usvswarm.memory import check_fits
from usvswarm.params.reference import RF_NPARAMS
from usvswarm.params.sensing import BR_RANGE, BarrierParams, pair_sigma_m
from usvswarm.params.sim import Formation, grid_side
from usvswarm.sensing.stage import F_BARRIER, F_COMM, F_NFLAGS, F_PERCEIVE, workspace
from usvswarm.vehicles.reference import reference_state

__all__ = ["gps_noise", "initial_formation", "record_bytes", "new_records", "grow_records",
           "sensing_tuple", "copy_sens", "traffic_hook"]


def gps_noise(rng: np.random.Generator, n_steps: int, n: int, sigma_m: float, tau_s: float,
              dt_s: float, previous: np.ndarray | None = None) -> np.ndarray:
    """(n_steps, n, 2) position errors, m: white, or Gauss-Markov continuing ``previous``.

    Gauss-Markov: e[k] = a e[k-1] + sqrt(1 - a^2) sigma w[k], a = exp(-dt/tau), stationary with
    standard deviation sigma: without ``previous``, e[-1] is drawn from the stationary law,
    so every e[k] has it (a tau far below dt makes a = 0: white noise).
    """
    w = rng.normal(0.0, sigma_m, (n_steps, n, 2))
    if tau_s <= 0:
        return w
    from scipy.signal import lfilter

    a = math.exp(-dt_s / tau_s)
    if previous is None:
        previous = rng.normal(0.0, sigma_m, (n, 2))  # e[-1], stationary
    zi = (a * previous)[None]
    e, _ = lfilter([math.sqrt(1.0 - a * a)], [1.0, -a], w, axis=0, zi=zi)
    return e


def initial_formation(path, n: int, formation, *, spacing_m: float = 10.0, offset_m=(0.0, 0.0),
                      jitter_m: float = 0.0, rng: np.random.Generator | None = None):
    """Initial positions (N, 2) and headings (N,) around the path start.

    ``formation``: a :class:`usvswarm.params.sim.Formation` (its TOML value, e.g.
    ``"line-abreast"``, is converted once here); line-abreast is the paper's "parallel"
    start: side by side across the initial tangent, centred on the start (+ ``offset_m`` =
    (along, across) in m).
    """
    try:
        kind = Formation(formation)
    except ValueError:
        names = ", ".join(f.value for f in Formation)
        raise SimulationError(f"unknown formation {formation!r} (choose from {names})") from None
    p0 = np.asarray(path.position(0.0), float).reshape(2)
    psi0 = float(path.tangent_angle(0.0))
    t = np.array([math.cos(psi0), math.sin(psi0)])
    nrm = np.array([-t[1], t[0]])
    centre = p0 + offset_m[0] * t + offset_m[1] * nrm
    k = np.arange(n) - (n - 1) / 2.0
    if kind is Formation.LINE_ABREAST:
        along, across = np.zeros(n), -k * spacing_m
    elif kind is Formation.COLUMN:
        along, across = -k * spacing_m, np.zeros(n)
    else:  # Formation.GRID
        side = grid_side(n)
        i = np.arange(n)
        along = -(i // side - (math.ceil(n / side) - 1) / 2.0) * spacing_m
        across = -(i % side - (side - 1) / 2.0) * spacing_m
    pos = centre + along[:, None] * t + across[:, None] * nrm
    if jitter_m > 0:
        if rng is None:
            raise SimulationError("jitter_m > 0 needs an rng")
        pos = pos + rng.normal(0.0, jitter_m, pos.shape)
    return pos, np.full(n, psi0)


def record_bytes(n: int) -> int:
    """Bytes of one record instant for ``n`` vehicles (see :func:`_new_records`)."""
    return n * (8 * 8 + 3) + 6 * 8


def new_records(n_rec: int, n: int) -> tuple:
    """The record arrays of :func:`_advance_body` for ``n_rec`` instants of ``n`` vehicles:
    t, positions, headings, speeds, ground velocities, speed/heading refs, barycentre, VT arc
    length, along/cross-track, active, shore and barrier masks, and the count ``r_k`` of filled
    rows."""
    return (np.zeros(n_rec), np.zeros((n_rec, n, 2)), np.zeros((n_rec, n)),
            np.zeros((n_rec, n)), np.zeros((n_rec, n, 2)), np.zeros((n_rec, n)),
            np.zeros((n_rec, n)), np.zeros((n_rec, 2)), np.zeros(n_rec), np.zeros(n_rec),
            np.zeros(n_rec), np.zeros((n_rec, n), np.bool_), np.zeros((n_rec, n), np.bool_),
            np.zeros((n_rec, n), np.bool_), np.zeros(1, np.int64))


def grow_records(rec: tuple, n_rec: int, t_s: float) -> tuple:
    """``rec`` copied into arrays of ``n_rec`` instants (the filled rows kept)."""
    n = rec[1].shape[1]
    need = n_rec * record_bytes(n)
    check_fits(need, f"recording {n} vehicles beyond t = {t_s:.0f} s ({n_rec} instants)",
               SimulationError,
               "lower sim.t_max_s or raise sim.record_dt_s")
    new = new_records(n_rec, n)
    filled = int(rec[-1][0])
    for old, arr in zip(rec[:-1], new[:-1], strict=True):
        arr[:filled] = old[:filled]
    new[-1][0] = filled
    return new


def sensing_tuple(sensing, barrier, reference, swarm, model, vehicle_params, pos, state, seed):
    """The ``sens`` tuple of the kernel: (flags, sensing, barrier and reference arrays, seed,
    candidate radius, work space, reference-shaping state)."""
    from usvswarm.sensing.comm import comm_state
    from usvswarm.vehicles import default_params

    n = pos.shape[0]
    flags = np.zeros(F_NFLAGS, np.bool_)
    flags[F_PERCEIVE] = not sensing.ideal_comm or sensing.relative
    flags[F_BARRIER] = barrier is not None
    flags[F_COMM] = not sensing.ideal_comm
    sigma = pair_sigma_m(sensing)
    br = (barrier or BarrierParams()).as_array(sigma)
    radius = 0.0
    if flags[F_PERCEIVE]:
        radius = swarm.visibility_m
    if flags[F_BARRIER]:
        radius = max(radius, barrier.range_m)
        br[BR_RANGE] = barrier.range_m + barrier.confidence_z * sigma
    radius += 3.0 * sigma  # perceived neighbours may be this much nearer than true ones
    comm = None
    if flags[F_COMM]:
        comm = comm_state(n, 1.0 / sensing.broadcast_hz, seed, pos, np.zeros((n, 2)),
                          np.ones(n, np.bool_))
    ws = workspace(n, comm)
    params = vehicle_params if vehicle_params is not None else default_params(model)
    if reference is not None:
        # the heading autopilot's feedforward lead: 1 / k_p (Otter PI) or the lag (kinematic)
        kp = getattr(params, "heading_kp_1ps", None)
        lead = 1.0 / kp if kp else float(getattr(params, "tau_heading_s", 0.0))
        rf = reference.as_array(float(params.max_yaw_rate_radps), lead)
    else:
        rf = np.zeros(RF_NPARAMS)
    # the shaped speed starts inside the reference bounds, so it stays there while the
    # guidance's references do (it moves towards them monotonically)
    ref_state = reference_state(state[:, 2], np.clip(state[:, 3], swarm.speed_min_mps,
                                                      swarm.speed_max_mps))
    return (flags, sensing.as_array(), br, rf, np.array([seed], np.int64),
            np.array([radius]), ws, ref_state)


def copy_sens(sens):
    flags, sn, br, rf, seed, radius, ws, ref_state = sens
    return (flags, sn, br, rf, seed, radius, tuple(a.copy() for a in ws), ref_state.copy())


def traffic_hook(traffic, params, table, grid, vt, dt):
    """The run's :class:`usvswarm.sim.traffic_hooks.TrafficHook` (None without ships)."""
    if traffic is None or len(traffic) == 0:
        return None
    from usvswarm.params.traffic import TrafficSection
    from usvswarm.sim.traffic_hooks import TrafficHook

    return TrafficHook(traffic, params or TrafficSection(), table, grid, vt.as_array(), dt)
