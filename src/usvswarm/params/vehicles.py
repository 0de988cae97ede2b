"""Vehicle-model parameters (numba-free): the model enum and the two parameter dataclasses.

``VehicleModel`` is the one word for "which vehicle model" everywhere: the scenario's
``[vehicle] model`` (TOML strings ``"kinematic"`` / ``"otter"``, converted by
:mod:`usvswarm.config`), the sweep axis and the integer id the numba kernels dispatch on.
``KinematicParams`` and ``OtterParams`` give every field's unit and the source of its
default; the kernels of :mod:`usvswarm.vehicles` read the packed float64 arrays of
``as_array()`` at the ``KP_*`` / ``P_*`` indices defined here.

Imports only the standard library, numpy and :mod:`usvswarm.errors`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, fields

import numpy as np

from usvswarm.errors import ScenarioError

__all__ = [
    "VehicleModel",
    "KinematicParams",
    "OtterParams",
    "G_MPS2",
    "KNOT_MPS",
    "MAX_SUBSTEPS",
    "MAX_STRIPS",
]


class VehicleModel(enum.IntEnum):
    """Vehicle model; the integer value is the id the numba kernels dispatch on.

    TOML/CLI/file columns spell it by lower-case name (``"kinematic"``, ``"otter"``);
    ``VehicleModel("otter")`` is accepted too (case-insensitive name lookup).
    """

    KINEMATIC = 0  #: paper Eq. (2)-(3) with first-order speed/heading lags
    OTTER = 1  #: 3-DOF Maritime Robotics Otter (Fossen 2021) with PI autopilots (default)

    @classmethod
    def _missing_(cls, value):
        if isinstance(value, str):
            key = value.strip().upper().replace("-", "_")
            if key in cls.__members__:
                return cls.__members__[key]
        return None


# ------------------------------------------------------------------ kinematic model
# params_array indices
KP_TAU_SPEED = 0
KP_TAU_HEADING = 1
KP_MAX_YAW_RATE = 2
KP_MAX_SPEED = 3
KP_LEN = 4


def _check_positive(obj, names):
    for name in names:
        val = getattr(obj, name)
        try:
            fval = float(val)
        except (TypeError, ValueError):
            raise ScenarioError(
                f"{type(obj).__name__}.{name} must be a number, got {val!r}"
            ) from None
        if not (math.isfinite(fval) and fval > 0.0):
            raise ScenarioError(f"{type(obj).__name__}.{name} must be finite and > 0, got {val!r}")
        object.__setattr__(obj, name, fval)


@dataclass(frozen=True)
class KinematicParams:
    """Parameters of the kinematic model (paper Eq. 2-3 plus first-order lags).

    All defaults are project choices (issue #3); the paper gives no lag values.
    ``max_speed_mps`` = 3.0 m/s matches the Otter's top speed (~6 kn, Fossen 2021).
    """

    tau_speed_s: float = 1.0  #: surge-speed lag time constant (s)
    tau_heading_s: float = 1.0  #: heading lag time constant (s)
    max_yaw_rate_radps: float = 0.5  #: yaw-rate limit (rad/s)
    max_speed_mps: float = 3.0  #: |speed_ref| is clipped to this (m/s)

    def __post_init__(self):
        _check_positive(self, [f.name for f in fields(self)])

    def as_array(self) -> np.ndarray:
        """float64 array: [0] tau_speed_s, [1] tau_heading_s, [2] max_yaw_rate_radps,
        [3] max_speed_mps."""
        return np.array(
            [self.tau_speed_s, self.tau_heading_s, self.max_yaw_rate_radps, self.max_speed_mps],
            dtype=np.float64,
        )


# ------------------------------------------------------------------ Otter (3-DOF)
#: most sub-steps one simulation step may take (dt_s / max_substep_s): 10^4 is 10 us sub-steps
#: at dt = 0.1 s, far finer than the Otter's fastest time constant (T_n = 0.1 s); more only
#: makes a run that never ends
MAX_SUBSTEPS = 10_000
#: most cross-flow strips (the exact integral is the default; PVS sums 21 points)
MAX_STRIPS = 1000
G_MPS2 = 9.81  # acceleration of gravity (m/s^2), PVS
KNOT_MPS = 0.5144  # 1 knot in m/s as used by PVS (Umax = 6 * 0.5144)

# params_array indices (derived model + controller); see OtterParams.as_array
(
    P_M11, P_M22, P_M23, P_M33,
    P_D11, P_D22, P_D33, P_NRR,
    P_CF, P_LEN, P_LEVER,
    P_KPOS, P_KNEG, P_T_FWD, P_T_REV, P_TN,
    P_KP_U, P_KI_U, P_ZU_MAX, P_ZU_BAND,
    P_KP_PSI, P_KI_PSI, P_ZPSI_MAX, P_KR, P_RMAX,
    P_HMAX, P_NSTRIPS,
    P_LEN_ARRAY,
) = range(28)


@dataclass(frozen=True)
class OtterParams:
    """Otter USV physical parameters and autopilot gains (3-DOF horizontal plane).

    Physical defaults are Fossen's published Otter values (F21 / PVS ``otter.py``); the
    controller gains are tuned here (see ``tests/unit/test_vehicles_otter.py``).
    """

    # --- hull and mass (PVS otter.py; F21 Ch. 3, 6) ---
    length_m: float = 2.0  #: length L (m), PVS
    beam_m: float = 1.08  #: beam B (m), PVS (documentation only in 3-DOF)
    hull_mass_kg: float = 55.0  #: hull mass m (kg), PVS
    payload_mass_kg: float = 25.0  #: payload mp (kg), PVS
    hull_cg_x_m: float = 0.2  #: hull CG ahead of CO (m), PVS rg = [0.2, 0, -0.2]
    payload_x_m: float = 0.05  #: payload x ahead of CO (m), PVS rp = [0.05, 0, -0.35]
    yaw_gyration_ratio: float = 0.25  #: R66 / L, radius of gyration in yaw (-), PVS
    added_mass_surge_ratio: float = 0.1  #: -X_udot / m (-), PVS "best practice"
    added_mass_sway_ratio: float = 1.5  #: -Y_vdot / m (-), PVS
    added_mass_yaw_ratio: float = 1.7  #: -N_rdot / Iz (-), PVS
    # --- damping (PVS) ---
    design_speed_mps: float = 6 * KNOT_MPS  #: Umax, max forward speed 6 kn (m/s), PVS
    sway_time_constant_s: float = 1.0  #: T_sway, Y_v = -m22 / T_sway (s), PVS
    yaw_time_constant_s: float = 1.0  #: T_yaw, N_r = -m33 / T_yaw (s), PVS
    yaw_quadratic_factor: float = 10.0  #: N_rr = factor * N_r (s/rad), PVS
    # --- cross-flow drag (F21 Ch. 6 strip theory; PVS crossFlowDrag) ---
    water_density_kgpm3: float = 1025.0  #: rho (kg/m^3), PVS
    pontoon_beam_m: float = 0.25  #: beam of one pontoon (m), PVS
    pontoon_block_coefficient: float = 0.4  #: Cb of one pontoon (-), PVS
    #: 2-D cross-flow Cd at B_pont/(2T) = 0.64 (-), Hoerner's curve as tabulated in PVS gnc.py
    crossflow_cd_2d: float = 1.0
    #: strips of the cross-flow integral: 0 = exact integral (default), >= 1 = midpoint
    #: rule over that many strips (-); PVS sums 21 points of L/20 instead (see dynamic.py)
    crossflow_strips: int = 0
    # --- propellers (PVS otter.py, bollard-pull tests) ---
    propeller_y_m: float = 0.395  #: lateral offset of each propeller (m), PVS
    k_pos_Ns2: float = 0.02216 / 2  #: forward thrust coefficient, one propeller (N s^2), PVS
    k_neg_Ns2: float = 0.01289 / 2  #: reverse thrust coefficient, one propeller (N s^2), PVS
    bollard_forward_N: float = 0.5 * 24.4 * G_MPS2  #: max forward thrust per prop (N), PVS
    bollard_reverse_N: float = 0.5 * 13.6 * G_MPS2  #: max reverse thrust per prop (N), PVS
    propeller_time_constant_s: float = 0.1  #: T_n, shaft-speed lag (s), PVS
    # --- autopilots (tuned here) ---
    speed_kp_1ps: float = 0.6  #: speed PI proportional gain, acceleration per m/s (1/s)
    speed_ki_1ps2: float = 0.08  #: speed PI integral gain (1/s^2)
    speed_integrator_limit_m: float = 5.0  #: |z_u| limit (m)
    speed_integration_band_mps: float = 0.2  #: integrate e_u only while |e_u| < band (m/s)
    heading_kp_1ps: float = 1.0  #: heading PI proportional gain, r_d per rad (1/s)
    heading_ki_1ps2: float = 0.05  #: heading PI integral gain (1/s^2)
    heading_integrator_limit_rads: float = 2.0  #: |z_psi| limit (rad s)
    yaw_rate_kp_1ps: float = 3.0  #: yaw-rate loop gain k_r (1/s)
    max_yaw_rate_radps: float = 0.25  #: r_max of the heading loop (rad/s), ~14 deg/s
    max_substep_s: float = 0.02  #: largest internal integration step (s)

    def __post_init__(self):
        names = [f.name for f in fields(self) if f.name != "crossflow_strips"]
        _check_positive(self, names)
        strips = self.crossflow_strips
        if (isinstance(strips, bool) or not isinstance(strips, (int, np.integer))
                or not 0 <= strips <= MAX_STRIPS):
            raise ScenarioError(f"OtterParams.crossflow_strips must be an int in [0, {MAX_STRIPS}], "
                                f"got {strips!r}")

    def check_step(self, dt_s: float, key: str = "OtterParams.max_substep_s",
                   dt_key: str = "dt_s") -> None:
        """Raise :class:`ScenarioError` (naming ``key`` and ``dt_key``) if a step of
        ``dt_s`` would take more than ``MAX_SUBSTEPS`` sub-steps of at most
        ``max_substep_s`` (the integration of :func:`usvswarm.vehicles.dynamic.otter_step`)."""
        n = dt_s / self.max_substep_s
        if not n <= MAX_SUBSTEPS:
            raise ScenarioError(
                f"{dt_key} / {key} = {dt_s:g} / {self.max_substep_s:g} s is {n:.3g} sub-steps "
                f"per step, more than the {MAX_SUBSTEPS:,} a step may take: raise {key} to at "
                f"least {dt_s / MAX_SUBSTEPS:g} s or lower {dt_key}")

    # ---- derived quantities (F21 Ch. 3-6; values follow PVS otter.py) ----
    @property
    def mass_kg(self) -> float:
        """Total rigid-body mass m + mp (kg)."""
        return self.hull_mass_kg + self.payload_mass_kg

    @property
    def cg_x_m(self) -> float:
        """x of the CG corrected for the payload (m), PVS: (m rg + mp rp) / (m + mp)."""
        return (self.hull_mass_kg * self.hull_cg_x_m
                + self.payload_mass_kg * self.payload_x_m) / self.mass_kg

    @property
    def draft_m(self) -> float:
        """Draft T = nabla / (2 Cb B_pont L) (m), PVS (two pontoons)."""
        nabla = self.mass_kg / self.water_density_kgpm3
        return nabla / (2.0 * self.pontoon_block_coefficient * self.pontoon_beam_m
                        * self.length_m)

    @property
    def yaw_inertia_kgm2(self) -> float:
        """Ig_zz = m R66^2 + m xg^2 + mp xp^2 (kg m^2), as PVS builds Ig (yg = yp = 0)."""
        r66 = self.yaw_gyration_ratio * self.length_m
        m = self.hull_mass_kg
        return m * r66**2 + m * self.cg_x_m**2 + self.payload_mass_kg * self.payload_x_m**2

    @property
    def mass_matrix(self) -> np.ndarray:
        """3x3 M = M_RB + M_A at CO (kg, kg m, kg m^2); M_RB = H^T M_RB,CG H (F21 Ch. 3)."""
        m = self.mass_kg
        xg = self.cg_x_m
        iz = self.yaw_inertia_kgm2
        m11 = m + self.added_mass_surge_ratio * self.hull_mass_kg
        m22 = m + self.added_mass_sway_ratio * self.hull_mass_kg
        m23 = m * xg
        m33 = iz + m * xg**2 + self.added_mass_yaw_ratio * iz
        return np.array([[m11, 0.0, 0.0], [0.0, m22, m23], [0.0, m23, m33]])

    @property
    def linear_damping(self) -> np.ndarray:
        """(d11, d22, d33): X_u = -2 bollard / Umax, Y_v = -m22/T_sway, N_r = -m33/T_yaw."""
        mm = self.mass_matrix
        return np.array([
            2.0 * self.bollard_forward_N / self.design_speed_mps,
            mm[1, 1] / self.sway_time_constant_s,
            mm[2, 2] / self.yaw_time_constant_s,
        ])

    @property
    def max_speed_mps(self) -> float:
        """Steady surge speed at full forward thrust, 2 T_fwd / d11 (m/s) (= Umax)."""
        return 2.0 * self.bollard_forward_N / self.linear_damping[0]

    @property
    def n_max_radps(self) -> float:
        """Max forward shaft speed sqrt(T_fwd / k_pos) (rad/s), PVS n_max ~ 104 rad/s."""
        return math.sqrt(self.bollard_forward_N / self.k_pos_Ns2)

    @property
    def n_min_radps(self) -> float:
        """Max reverse shaft speed -sqrt(T_rev / k_neg) (rad/s), PVS n_min ~ -102 rad/s."""
        return -math.sqrt(self.bollard_reverse_N / self.k_neg_Ns2)

    def as_array(self) -> np.ndarray:
        """float64 array for the numba kernel; indices are the ``P_*`` constants of this
        module: [0-3] m11, m22, m23, m33; [4-7] d11, d22, d33, n_rr (= factor * d33);
        [8] cross-flow coefficient 0.5 rho T Cd (kg/m^2); [9] L; [10] propeller lever l;
        [11-15] k_pos, k_neg, T_fwd, T_rev, T_n; [16-19] kp_u, ki_u, z_u limit, e_u band;
        [20-24] kp_psi, ki_psi, z_psi limit, k_r, r_max; [25] max sub-step; [26] strips."""
        mm = self.mass_matrix
        d = self.linear_damping
        cf = 0.5 * self.water_density_kgpm3 * self.draft_m * self.crossflow_cd_2d
        arr = np.array([
            mm[0, 0], mm[1, 1], mm[1, 2], mm[2, 2],
            d[0], d[1], d[2], self.yaw_quadratic_factor * d[2],
            cf, self.length_m, self.propeller_y_m,
            self.k_pos_Ns2, self.k_neg_Ns2, self.bollard_forward_N, self.bollard_reverse_N,
            self.propeller_time_constant_s,
            self.speed_kp_1ps, self.speed_ki_1ps2, self.speed_integrator_limit_m,
            self.speed_integration_band_mps,
            self.heading_kp_1ps, self.heading_ki_1ps2, self.heading_integrator_limit_rads,
            self.yaw_rate_kp_1ps, self.max_yaw_rate_radps,
            self.max_substep_s, float(self.crossflow_strips),
        ], dtype=np.float64)
        return arr
