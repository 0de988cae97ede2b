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

# The public names are listed once, in each module's __all__.
from usvswarm.vehicles import base as _base
from usvswarm.vehicles import dynamic as _dynamic
from usvswarm.vehicles import kinematic as _kinematic
from usvswarm.vehicles.base import *  # noqa: F403
from usvswarm.vehicles.dynamic import *  # noqa: F403
from usvswarm.vehicles.kinematic import *  # noqa: F403

__all__ = [*_base.__all__, *_kinematic.__all__, *_dynamic.__all__]
