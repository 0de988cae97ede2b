"""Reference shaping parameters (numba-free), issue #10 item 3."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usvswarm.errors import ScenarioError

# indices of ReferenceParams.as_array()
RF_ON, RF_OMEGA, RF_ZETA, RF_RATE, RF_ACCEL, RF_SPEED_ACCEL, RF_LEAD, RF_PREDICT, RF_NPARAMS = range(9)


@dataclass(frozen=True)
class ReferenceParams:
    """``[vehicle.reference]``: shape the guidance's speed and heading references to what
    the vehicle can follow (Fossen 2021, *Handbook of Marine Craft Hydrodynamics and Motion
    Control*, 2nd ed., Sect. 12.1: saturated second-order reference model).

    The heading reference psi_d follows the guidance's psi_r through
    psi_d'' = sat(omega^2 wrap(psi_r - psi_d) - 2 zeta omega psi_d', accel), with
    |psi_d'| <= rate_fraction x the vehicle's largest yaw rate, and the speed reference
    follows with |u_d'| <= speed_accel_mps2. The aggregation law (Eqs. 13-17) against a
    lagging vehicle otherwise produces references the autopilot cannot track (a limit
    cycle at N = 10 with the Otter).

    enabled: shape the references (false: the raw references of Eqs. 11-16).
    omega_radps: natural frequency of the heading model (rad/s); omega x sim.dt_s <= 1
        (:meth:`check_step`).
    zeta: its relative damping (-), 1 = critically damped.
    rate_fraction: the reference yaw rate limit as a fraction of the vehicle's
        ``max_yaw_rate_radps`` (-).
    heading_accel_radps2: reference yaw acceleration limit (rad/s^2).
    speed_accel_mps2: reference surge acceleration limit (m/s^2).
    """

    enabled: bool = True
    omega_radps: float = 0.8
    zeta: float = 1.0
    rate_fraction: float = 0.8
    heading_accel_radps2: float = 0.2
    speed_accel_mps2: float = 0.2
    predict_s: float = 1.5

    def __post_init__(self):
        if not isinstance(self.enabled, bool):
            raise ScenarioError(f"ReferenceParams.enabled must be true or false, got {self.enabled!r}")
        if not (isinstance(self.predict_s, (int, float)) and 0 <= self.predict_s < 60):
            raise ScenarioError(f"ReferenceParams.predict_s must be in [0, 60), got {self.predict_s!r}")
        for name in ("omega_radps", "zeta", "rate_fraction", "heading_accel_radps2",
                     "speed_accel_mps2"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool)
                    and math.isfinite(v) and v > 0):
                raise ScenarioError(f"ReferenceParams.{name} must be a positive number, got {v!r}")
        if self.rate_fraction > 1.0:
            raise ScenarioError(
                f"ReferenceParams.rate_fraction must be <= 1, got {self.rate_fraction!r}")

    def check_step(self, dt_s: float, key: str = "ReferenceParams.omega_radps",
                   dt_key: str = "dt_s") -> None:
        """Raise :class:`ScenarioError` (naming ``key`` and ``dt_key``) unless omega x dt
        <= 1 (shaping on): the heading model is integrated with the simulation step, which
        must resolve its natural period (a larger omega x dt only chatters between the
        limits, and past ~1e150 rad/s omega^2 overflows to a non-finite state)."""
        if self.enabled and not self.omega_radps * dt_s <= 1.0:
            raise ScenarioError(
                f"{key} x {dt_key} must be <= 1 (the reference model is integrated with "
                f"the simulation step), got {self.omega_radps:g} rad/s x "
                f"{dt_s:g} s = {self.omega_radps * dt_s:g}")

    def as_array(self, max_yaw_rate_radps: float, lead_s: float = 0.0) -> np.ndarray:
        """float64 (RF_NPARAMS,) for the kernel (indices ``RF_*``)."""
        a = np.zeros(RF_NPARAMS)
        a[RF_ON] = float(self.enabled)
        a[RF_OMEGA] = self.omega_radps
        a[RF_ZETA] = self.zeta
        a[RF_RATE] = self.rate_fraction * max_yaw_rate_radps
        a[RF_ACCEL] = self.heading_accel_radps2
        a[RF_SPEED_ACCEL] = self.speed_accel_mps2
        a[RF_LEAD] = lead_s
        a[RF_PREDICT] = self.predict_s
        return a
