"""Vehicle-model protocol: enum, numba dispatch, initial states and conformance check.

A vehicle model is a pair (``VehicleModel`` id, params dataclass with ``.as_array()``) and a
whole-swarm numba kernel that advances a float64 state array (N, nx) in place. Columns 0-5
are common to all models (x_m, y_m, psi_rad, u_mps, v_mps, r_radps; u, v through the water;
see ``usvswarm.vehicles.kinematic``); further columns are model specific
(``usvswarm.vehicles.dynamic`` for the Otter).

From an njit simulation loop call :func:`vehicle_step` (one current for all vehicles) or
:func:`vehicle_step_currents` (one current per vehicle); from Python, :func:`step_vehicles`
validates its inputs and then calls the same kernel.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usvswarm.errors import ScenarioError, UsvSwarmError
from usvswarm.geometry import wrap_angle
from usvswarm.params.vehicles import VehicleModel
from usvswarm.vehicles.dynamic import (
    COL_N_PORT,
    COL_N_STBD,
    OTTER_NX,
    OtterParams,
    otter_step,
)
from usvswarm.vehicles.kinematic import (
    COL_PSI,
    COL_U,
    COL_V,
    COL_X,
    COL_Y,
    KIN_NX,
    KinematicParams,
    current_stride,
    kinematic_step,
)

__all__ = [
    "VehicleModel",
    "as_vehicle_model",
    "VehicleConformanceError",
    "default_params",
    "params_array",
    "state_width",
    "initial_state",
    "vehicle_step",
    "vehicle_step_currents",
    "step_vehicles",
    "ground_velocity",
    "ground_velocity_into",
    "check_vehicle_model",
]


class VehicleConformanceError(UsvSwarmError, AssertionError):
    """A vehicle model failed :func:`check_vehicle_model`; the message names the check."""


_PARAMS_TYPES = {VehicleModel.KINEMATIC: KinematicParams, VehicleModel.OTTER: OtterParams}
_NX = {VehicleModel.KINEMATIC: KIN_NX, VehicleModel.OTTER: OTTER_NX}


def as_vehicle_model(model) -> VehicleModel:
    """A :class:`VehicleModel` from a member, its integer id or its name (any case)."""
    try:
        if isinstance(model, str):
            return VehicleModel(model)
        return VehicleModel(int(model))
    except (KeyError, ValueError, TypeError):
        names = ", ".join(m.name.lower() for m in VehicleModel)
        raise ScenarioError(f"unknown vehicle model {model!r}; expected one of {names}") from None


_model = as_vehicle_model


def default_params(model) -> KinematicParams | OtterParams:
    """Default parameter dataclass of a model."""
    return _PARAMS_TYPES[_model(model)]()


def params_array(model, params=None) -> np.ndarray:
    """The float64 params array of ``params`` (default params if None), type-checked."""
    m = _model(model)
    params = default_params(m) if params is None else params
    if not isinstance(params, _PARAMS_TYPES[m]):
        raise ScenarioError(
            f"vehicle model {m.name} needs {_PARAMS_TYPES[m].__name__}, "
            f"got {type(params).__name__}"
        )
    return params.as_array()


def state_width(model) -> int:
    """Number of state columns nx of a model (6 kinematic, 10 Otter)."""
    return _NX[_model(model)]


def _vector(name, values, n) -> np.ndarray:
    a = np.asarray(values, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ScenarioError(f"{name} must have shape ({n},), got {a.shape}")
    if not np.isfinite(a).all():
        raise ScenarioError(f"{name} must be finite, got {a[~np.isfinite(a)][:3]}")
    return a


def initial_state(model, positions, headings, speeds=0.0, params=None) -> np.ndarray:
    """Initial (N, nx) state: positions (N, 2) m, headings (N,) rad, surge speeds (N,) m/s.

    Sway and yaw rate start at 0; for the Otter the propellers start at the shaft speed that
    holds ``speeds`` in steady state (T = d11 u / 2 each) and the integrators at 0.

    >>> initial_state(VehicleModel.KINEMATIC, [[0.0, 0.0]], [0.0], [1.0]).tolist()
    [[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]]
    """
    m = _model(model)
    pos = np.asarray(positions, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2:
        raise ScenarioError(f"positions must have shape (N, 2), got {pos.shape}")
    if not np.isfinite(pos).all():
        raise ScenarioError("positions must be finite")
    n = pos.shape[0]
    psi = _vector("headings", headings, n)
    u = _vector("speeds", speeds, n)
    state = np.zeros((n, state_width(m)), dtype=np.float64)
    state[:, COL_X] = pos[:, 0]
    state[:, COL_Y] = pos[:, 1]
    state[:, COL_PSI] = wrap_angle(psi)
    state[:, COL_U] = u
    if m == VehicleModel.KINEMATIC:
        p = KinematicParams() if params is None else params
        if np.any(np.abs(u) > p.max_speed_mps):
            raise ScenarioError(f"speeds exceed max_speed_mps={p.max_speed_mps}: {u.max()}")
    else:
        p = OtterParams() if params is None else params
        thrust = 0.5 * p.linear_damping[0] * u
        if np.any(thrust > p.bollard_forward_N) or np.any(-thrust > p.bollard_reverse_N):
            raise ScenarioError(
                f"speeds {u.min()}..{u.max()} m/s are outside the Otter's thrust range "
                f"(max {p.max_speed_mps:.3f} m/s)"
            )
        nprop = np.where(thrust >= 0.0, np.sqrt(np.abs(thrust) / p.k_pos_Ns2),
                         -np.sqrt(np.abs(thrust) / p.k_neg_Ns2))
        state[:, COL_N_PORT] = nprop
        state[:, COL_N_STBD] = nprop
    return state


@numba.njit(cache=True, inline="always")
def vehicle_step_currents(model_id, state, speed_ref, heading_ref, currents_en, dt_s,
                          params_array, active):
    """Advance all N vehicles in place; ``currents_en`` is (N, 2) or (1, 2) east/north m/s.

    ``active`` (N,) bool: inactive vehicles get zero thrust/speed command and drift.
    """
    if model_id == 0:
        kinematic_step(state, speed_ref, heading_ref, currents_en, active, dt_s, params_array)
    elif model_id == 1:
        otter_step(state, speed_ref, heading_ref, currents_en, active, dt_s, params_array)
    else:
        raise ValueError("vehicle_step: unknown vehicle model id")


@numba.njit(cache=True, inline="always")
def vehicle_step(model_id, state, speed_ref, heading_ref, current_en, dt_s, params_array,
                 active):
    """Advance all N vehicles in place under one current ``current_en`` (2,) east/north m/s.

    Contract of INTERFACES.md plus the ``active`` (N,) bool mask as last argument.
    """
    cur = np.empty((1, 2))
    cur[0, 0] = current_en[0]
    cur[0, 1] = current_en[1]
    vehicle_step_currents(model_id, state, speed_ref, heading_ref, cur, dt_s, params_array,
                          active)


@numba.njit(cache=True, inline="always")
def ground_velocity_into(state, currents_en, out):
    """Ground velocity (Eq. 2): out[i] = R(psi_i) [u_i, v_i] + c_i; currents (N, 2) or (1, 2)."""
    n = state.shape[0]
    stride = current_stride(currents_en, n)
    for i in numba.prange(n):
        k = i * stride
        out[i, 0], out[i, 1] = ground_velocity_one(state, i, currents_en[k, 0],
                                                   currents_en[k, 1])


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def ground_velocity_one(state, i, ce, cn):
    """Ground velocity (east, north) m/s of vehicle ``i`` under the current (ce, cn), Eq. (2)."""
    c = math.cos(state[i, COL_PSI])
    s = math.sin(state[i, COL_PSI])
    u = state[i, COL_U]
    v = state[i, COL_V]
    return u * c - v * s + ce, u * s + v * c + cn


def ground_velocity(state, current_en=(0.0, 0.0)) -> np.ndarray:
    """Ground velocities (N, 2) east/north m/s of Eq. (2); current (2,) or (N, 2)."""
    st = np.asarray(state, dtype=np.float64)
    if st.ndim != 2 or st.shape[1] < 6:
        raise ScenarioError(f"state must have shape (N, >=6), got {st.shape}")
    cur = np.asarray(current_en, dtype=np.float64)
    cur = cur.reshape(1, 2) if cur.shape == (2,) else cur
    if cur.ndim != 2 or cur.shape[1] != 2 or cur.shape[0] not in (1, st.shape[0]):
        raise ScenarioError(f"current_en must have shape (2,) or (N, 2), got {cur.shape}")
    c, s = np.cos(st[:, COL_PSI]), np.sin(st[:, COL_PSI])
    u, v = st[:, COL_U], st[:, COL_V]
    return np.column_stack([u * c - v * s, u * s + v * c]) + cur


def step_vehicles(model, state, speed_ref, heading_ref, current_en=(0.0, 0.0), dt_s=0.1,
                  params=None, active=None) -> np.ndarray:
    """Validated Python front of :func:`vehicle_step_currents`; updates and returns ``state``.

    ``current_en`` is (2,) or (N, 2) east/north m/s; ``active`` defaults to all True.
    """
    m = _model(model)
    if not (isinstance(state, np.ndarray) and state.dtype == np.float64 and state.ndim == 2
            and state.shape[1] == state_width(m) and state.flags.c_contiguous):
        raise ScenarioError(
            f"state must be a C-contiguous float64 (N, {state_width(m)}) array for {m.name}, "
            f"got {getattr(state, 'dtype', type(state))} {np.shape(state)}"
        )
    n = state.shape[0]
    sref = _vector("speed_ref", speed_ref, n)
    href = _vector("heading_ref", heading_ref, n)
    cur = np.asarray(current_en, dtype=np.float64)
    cur = cur.reshape(1, 2) if cur.shape == (2,) else cur
    if cur.ndim != 2 or cur.shape[1] != 2 or cur.shape[0] not in (1, n):
        raise ScenarioError(f"current_en must have shape (2,) or ({n}, 2), got {cur.shape}")
    if not np.isfinite(cur).all():
        raise ScenarioError("current_en must be finite")
    dt = float(dt_s)
    if not (math.isfinite(dt) and dt > 0.0):
        raise ScenarioError(f"dt_s must be finite and > 0, got {dt_s!r}")
    act = np.ones(n, dtype=np.bool_) if active is None else np.asarray(active, dtype=np.bool_)
    if act.shape != (n,):
        raise ScenarioError(f"active must have shape ({n},), got {act.shape}")
    vehicle_step_currents(int(m), state, sref, href, np.ascontiguousarray(cur), dt,
                          params_array(m, params), act)
    return state


# ------------------------------------------------------------------ conformance check
@numba.njit(cache=True)
def _run_const(model_id, state, speed_ref, heading_ref, current, dt_s, p, active, n_steps,
               hist_psi, hist_u, hist_vg):
    """Run ``n_steps`` with constant refs, recording heading, surge and ground velocity."""
    vg = np.empty((state.shape[0], 2))
    cur = current.reshape((1, 2))
    for k in range(n_steps):
        vehicle_step(model_id, state, speed_ref, heading_ref, current, dt_s, p, active)
        ground_velocity_into(state, cur, vg)
        hist_psi[k] = state[0, COL_PSI]
        hist_u[k] = state[0, COL_U]
        hist_vg[k, 0] = vg[0, 0]
        hist_vg[k, 1] = vg[0, 1]


def _simulate_one(m, p_arr, x0, uref, psiref, current, dt_s, t_s, active=True, params=None):
    n_steps = int(round(t_s / dt_s))
    state = np.ascontiguousarray(x0, dtype=np.float64).copy()
    hp = np.empty(n_steps)
    hu = np.empty(n_steps)
    hv = np.empty((n_steps, 2))
    _run_const(int(m), state, np.array([uref], float), np.array([psiref], float),
               np.ascontiguousarray(current, dtype=np.float64), dt_s, p_arr,
               np.array([active]), n_steps, hp, hu, hv)
    return state, hp, hu, hv


def check_vehicle_model(model, params=None, dt_s: float = 0.1) -> dict:
    """Conformance check every vehicle model must pass (STYLE rule 10).

    Checks (each raises :class:`VehicleConformanceError` naming the check and value):

    1. ``at_rest``: zero refs, no current, at rest -> stays put, states finite;
    2. ``drift``: inactive, at rest in the water, current (0.3, -0.2) m/s -> ground velocity
       equals the current (exactly, 1e-9 m/s) and position = c t;
    3. ``drift_from_ground_rest`` (models with sway, i.e. not kinematic): at rest over
       ground, inactive -> ground velocity approaches the current (within 5 % after 60 s);
    4. ``speed``: u_ref = 1 m/s from rest -> |u - 1| < 0.03 m/s after 40 s;
    5. ``wrap``: psi 179 deg, ref -179 deg -> turns +2 deg through 180, not -358 deg.

    Returns the measured numbers.
    """
    m = _model(model)
    p_arr = params_array(m, params)
    p = default_params(m) if params is None else params
    out: dict[str, float] = {}

    def fail(name, msg):
        raise VehicleConformanceError(f"{m.name} failed check '{name}': {msg}")

    zero_c = np.zeros(2)
    # 1. at rest
    x0 = initial_state(m, [[100.0, 200.0]], [0.3], [0.0], params=p)
    st, hp, hu, hv = _simulate_one(m, p_arr, x0, 0.0, 0.3, zero_c, dt_s, 60.0)
    if not np.isfinite(st).all():
        fail("at_rest", f"non-finite state {st}")
    moved = float(np.hypot(st[0, 0] - 100.0, st[0, 1] - 200.0))
    out["at_rest_displacement_m"] = moved
    if moved > 1e-9 or abs(st[0, COL_PSI] - 0.3) > 1e-9:
        fail("at_rest", f"moved {moved} m, heading {st[0, COL_PSI]} rad (expected 0.3)")
    # 2. pure drift from rest in the water
    cur = np.array([0.3, -0.2])
    t = 60.0
    st, hp, hu, hv = _simulate_one(m, p_arr, x0, 0.0, 0.3, cur, dt_s, t, active=False)
    drift_err = float(np.abs(hv - cur).max())
    pos_err = float(np.hypot(st[0, 0] - (100.0 + cur[0] * t), st[0, 1] - (200.0 + cur[1] * t)))
    out["drift_velocity_error_mps"] = drift_err
    out["drift_position_error_m"] = pos_err
    if drift_err > 1e-9 or pos_err > 1e-6:
        fail("drift", f"ground velocity error {drift_err} m/s, position error {pos_err} m")
    # 3. drift from rest over ground (needs a sway DOF)
    if m != VehicleModel.KINEMATIC:
        x1 = x0.copy()
        c, s = math.cos(0.3), math.sin(0.3)
        x1[0, COL_U] = -(c * cur[0] + s * cur[1])  # body-frame water velocity = -current
        x1[0, COL_V] = -(-s * cur[0] + c * cur[1])
        x1[0, COL_N_PORT] = x1[0, COL_N_STBD] = 0.0
        vg0 = ground_velocity(x1, cur)[0]
        if float(np.hypot(*vg0)) > 1e-9:
            fail("drift_from_ground_rest", f"initial ground speed {vg0} is not 0")
        st, hp, hu, hv = _simulate_one(m, p_arr, x1, 0.0, 0.3, cur, dt_s, 60.0, active=False)
        rel = float(np.hypot(*(hv[-1] - cur)) / np.hypot(*cur))
        out["drift_from_ground_rest_rel_error"] = rel
        if not rel < 0.05:
            fail("drift_from_ground_rest", f"relative error {rel} after 60 s >= 0.05")
    # 4. speed tracking
    st, hp, hu, hv = _simulate_one(m, p_arr, x0, 1.0, 0.3, zero_c, dt_s, 40.0)
    out["speed_error_mps"] = float(abs(st[0, COL_U] - 1.0))
    if not np.isfinite(st).all() or out["speed_error_mps"] > 0.03:
        fail("speed", f"|u - 1| = {out['speed_error_mps']} m/s after 40 s")
    # 5. heading wrap-around: 179 deg -> -179 deg is a +2 deg turn
    x2 = initial_state(m, [[0.0, 0.0]], [math.radians(179.0)], [1.0], params=p)
    st, hp, hu, hv = _simulate_one(m, p_arr, x2, 1.0, math.radians(-179.0), zero_c, dt_s, 30.0)
    unwrapped = np.unwrap(np.concatenate([[math.radians(179.0)], hp]))
    turn = np.degrees(unwrapped - math.radians(179.0))
    out["wrap_final_turn_deg"] = float(turn[-1])
    out["wrap_max_excursion_deg"] = float(np.abs(turn).max())
    if abs(turn[-1] - 2.0) > 0.5 or np.abs(turn).max() > 10.0:
        fail("wrap", f"final turn {turn[-1]:.3f} deg (expected +2), max |turn| "
             f"{np.abs(turn).max():.3f} deg")
    if not (-math.pi <= st[0, COL_PSI] < math.pi):
        fail("wrap", f"heading {st[0, COL_PSI]} not wrapped to [-pi, pi)")
    return out
