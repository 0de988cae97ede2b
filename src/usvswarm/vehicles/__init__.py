"""usvswarm.vehicles: whole-swarm vehicle models as numba kernels.

Models (``VehicleModel``, defined with the parameter dataclasses in the numba-free
:mod:`usvswarm.params.vehicles` and re-exported here): ``KINEMATIC`` (paper Eq. 2-3 with first-order lags) and
``OTTER`` (3-DOF Maritime Robotics Otter, Fossen 2021, with PI speed/heading autopilots,
the default). State is a float64 array (N, nx): columns 0 x_m, 1 y_m, 2 psi_rad, 3 u_mps,
4 v_mps (through the water), 5 r_radps, then model-specific columns (see
``usvswarm.vehicles.dynamic``).

Kernels (callable from njit code): ``vehicle_step(model_id, state, speed_ref, heading_ref,
current_en (2,), dt_s, params_array, active)``, ``vehicle_step_currents(...)`` with a
per-vehicle current (N, 2), ``ground_velocity_into(state, currents (N|1, 2), out)``.
"""

from usvswarm.vehicles.base import (
    VehicleConformanceError,
    VehicleModel,
    as_vehicle_model,
    check_vehicle_model,
    default_params,
    ground_velocity,
    ground_velocity_into,
    initial_state,
    params_array,
    state_width,
    step_vehicles,
    vehicle_step,
    vehicle_step_currents,
)
from usvswarm.vehicles.dynamic import OTTER_NX, OtterParams, otter_thrust
from usvswarm.vehicles.kinematic import (
    COL_PSI,
    COL_R,
    COL_U,
    COL_V,
    COL_X,
    COL_Y,
    KIN_NX,
    KinematicParams,
)

__all__ = [
    "VehicleModel",
    "as_vehicle_model",
    "VehicleConformanceError",
    "KinematicParams",
    "OtterParams",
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
    "otter_thrust",
    "KIN_NX",
    "OTTER_NX",
    "COL_X",
    "COL_Y",
    "COL_PSI",
    "COL_U",
    "COL_V",
    "COL_R",
]
