"""Online-layer (guidance) parameters, numba-free: virtual target, swarm, neighbour search.

Imports only the standard library, numpy and :mod:`usvswarm.errors`, so a scenario can be
loaded without compiling a kernel. The kernels of :mod:`usvswarm.guidance` read the packed
float64 arrays of ``as_array()`` at the indices ``VT_*`` and ``SW_*`` defined here.

Sources of the defaults: "paper" is Singh et al. (2020), J. Mar. Sci. Eng. 8(9), 624,
Sect. 4 (Results): K_rho = 1.0, K_nu = 0.8, psi_a = pi/3, alpha = 0.2, beta = 1.2, eta = 3,
K_sat = 0.5, reference speeds bounded to [0.2, 1.5] m/s. Every other default is ours and
says why (see also /work/shared/paper/NOTES.md, "Pitfalls").
"""

from __future__ import annotations

import enum
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from usvswarm.errors import GuidanceError
from usvswarm.params.limits import USV_SPEED_MAX_MPS
from usvswarm.params.sensing import BarrierParams, SafetyLaw

# indices of VirtualTargetParams.as_array()
VT_K_RHO = 0
VT_K_NU = 1
VT_PSI_A = 2
VT_SPEED = 3
VT_SDOT_MAX_FACTOR = 4
VT_COMPENSATE = 5
VT_CAPTURE = 6
#: the course of u^g held for COLREGs (rad; NaN: psi* of Eq. (10)), set per chunk by
#: :mod:`usvswarm.sim.traffic_hooks`
VT_COURSE = 7
VT_NPARAMS = 8

# indices of SwarmParams.as_array()
SW_ALPHA = 0
SW_BETA = 1
SW_ETA = 2
SW_KSAT = 3
SW_VISIBILITY = 4
SW_EPS = 5
SW_SHORE_GAIN = 6
SW_SPEED_MIN = 7
SW_SPEED_MAX = 8
SW_METHOD = 9
SW_CELL_LIST_ABOVE_N = 10
SW_SKIN = 11
#: the distance at which a pair's repulsion is singular, 2 eta (Eq. 17); the barrier law
#: raises it to the spacing its margin needs (:func:`usvswarm.params.sensing.pair_floor_m`)
SW_PAIR_FLOOR = 12
SW_NPARAMS = 13

# kernel codes of NeighbourMethod (as_array()[SW_METHOD])
NB_AUTO = -1
NB_ALL_PAIRS = 0
NB_CELL_LIST = 1
NB_VERLET = 2


def _positive(owner: str, name: str, v) -> None:
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
        raise GuidanceError(f"{owner}.{name} must be a positive number, got {v!r}")


def _non_negative(owner: str, name: str, v) -> None:
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0):
        raise GuidanceError(f"{owner}.{name} must be a number >= 0, got {v!r}")


@dataclass(frozen=True)
class VirtualTargetParams:
    """Path-following gains of Eqs. (9)-(12) (virtual target on the path).

    k_rho: K_rho of Eq. (9), 1/s. Default 1.0 (paper, Sect. 4).
    k_nu: K_nu of Eq. (10), 1/m. Default 0.8 (paper, Sect. 4).
    psi_a_rad: maximum approach angle psi_a of Eq. (10), rad, in (0, pi/2]. Default pi/3
        (paper, Sect. 4).
    speed_mps: desired formation speed u* of Eq. (12), m/s. Default 1.0 (ours: the paper
        gives no value; inside its [0.2, 1.5] m/s reference bounds, and the speed of the
        NOTES.md reference simulation).
    sdot_max_factor: VT speed clamp, s_dot in [0, sdot_max_factor * u*] (ours: Eq. 9 is
        unbounded, NOTES.md pitfall). Default 2.0.
    compensate_current: turn the ground-velocity reference into a through-water one with
        the known current (ours; the paper has a steady cross-track offset). Default False
        (the paper's law).
    capture_radius_m: arrival radius around the path end, m (ours: Eq. 12 never stops the
        swarm). Default 5.0 m, under half the 12 m pair spacing.

    ``as_array()`` layout: indices ``VT_*`` of this module.
    """

    k_rho: float = 1.0
    k_nu: float = 0.8
    psi_a_rad: float = math.pi / 3.0
    speed_mps: float = 1.0
    sdot_max_factor: float = 2.0
    compensate_current: bool = False
    capture_radius_m: float = 5.0

    def __post_init__(self):
        for name in ("k_rho", "k_nu", "speed_mps", "sdot_max_factor", "capture_radius_m"):
            _positive("VirtualTargetParams", name, getattr(self, name))
        if not self.speed_mps <= USV_SPEED_MAX_MPS:
            raise GuidanceError(f"VirtualTargetParams.speed_mps must be <= {USV_SPEED_MAX_MPS:g} "
                                f"m/s, got {self.speed_mps!r}")
        p = self.psi_a_rad
        if not (isinstance(p, (int, float)) and 0 < p <= math.pi / 2):
            raise GuidanceError(f"VirtualTargetParams.psi_a_rad must be in (0, pi/2], got {p!r}")

    def as_array(self) -> np.ndarray:
        """float64 (VT_NPARAMS,) array for the numba kernels (indices ``VT_*``); the held
        course ``VT_COURSE`` is NaN (none: Eq. (10))."""
        a = np.empty(VT_NPARAMS)
        a[VT_K_RHO] = self.k_rho
        a[VT_K_NU] = self.k_nu
        a[VT_PSI_A] = self.psi_a_rad
        a[VT_SPEED] = self.speed_mps
        a[VT_SDOT_MAX_FACTOR] = self.sdot_max_factor
        a[VT_COMPENSATE] = 1.0 if self.compensate_current else 0.0
        a[VT_CAPTURE] = self.capture_radius_m
        a[VT_COURSE] = math.nan
        return a

    def to_dict(self) -> dict:
        return asdict(self)


class NeighbourMethod(enum.Enum):
    """Neighbour search of the interaction sum; TOML strings are the values.

    ``AUTO`` ("auto"): all pairs up to ``SwarmParams.cell_list_above_n`` vehicles; above it
    the Verlet list where the caller keeps one across steps (the simulation engine) and the
    cell list otherwise (one-off calls). ``ALL_PAIRS`` ("all-pairs"): exact O(N^2)
    reference. ``CELL_LIST`` ("cell-list"): uniform bins of the visibility range, rebuilt
    every step. ``VERLET`` ("verlet"): a cell-list-built list of candidates within
    ``visibility_m + verlet_skin_m``, reused while no vehicle has moved more than half the
    skin, with an automatic fall-back to the cell list when rebuilds come on most steps
    (white position noise); see :mod:`usvswarm.guidance.verlet`.

    ``code`` is the number the kernels read (``NB_*``); ``NeighbourMethod(code)`` and
    ``NeighbourMethod("cell_list")`` are accepted too.
    """

    AUTO = "auto"
    ALL_PAIRS = "all-pairs"
    CELL_LIST = "cell-list"
    VERLET = "verlet"

    @property
    def code(self) -> int:
        return _NB_CODES[self]

    @classmethod
    def _missing_(cls, value):
        if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
            for m, c in _NB_CODES.items():
                if c == int(value):
                    return m
        if isinstance(value, str):
            key = value.strip().lower().replace("_", "-")
            for m in cls:
                if m.value == key:
                    return m
        return None


_NB_CODES = {NeighbourMethod.AUTO: NB_AUTO, NeighbourMethod.ALL_PAIRS: NB_ALL_PAIRS,
             NeighbourMethod.CELL_LIST: NB_CELL_LIST, NeighbourMethod.VERLET: NB_VERLET}


@dataclass(frozen=True)
class SwarmParams:
    """Aggregation, collision, shore and reference-bound parameters, Eqs. (13)-(18).

    alpha: attraction g_a = alpha of Eq. (17), 1/s. Default 0.2 (paper, Sect. 4).
    beta: repulsion g_r = beta/(d - 2 eta) of Eq. (17), m/s. Default 1.2 (paper, Sect. 4).
    eta_m: vehicle radius eta, m. Default 3 (paper, Sect. 4, unit not stated; metres
        chosen, NOTES.md: 2 eta = 6 m minimum separation, pair equilibrium
        2 eta + beta/alpha = 12 m, shore range 5 eta = 15 m).
    k_sat: saturation gain of Eq. (16), m/s: ||u^s|| < k_sat. Default 0.5 (paper, Sect. 4).
    visibility_m: proximity-graph range R, m (edges d <= R). Default 60 m (ours: not in
        the paper; 5 equilibrium spacings).
    eps_m: floor of d - 2 eta and of d, m (ours: keeps Eqs. 17-18 finite). Default 0.05 m.
    shore_gain: scale of the shore term, 1/s. Default 1.0 (gives the paper's 5 eta - d).
    speed_min_mps, speed_max_mps: reference speed bounds, m/s. Defaults 0.2 and 1.5
        (paper, Sect. 4).
    neighbours: the neighbour search, a :class:`NeighbourMethod` (TOML "auto",
        "all-pairs", "cell-list", "verlet"). Default "auto".
    cell_list_above_n: ``auto`` uses all pairs up to this many vehicles. Default 64 (ours,
        measured crossover of the all-pairs and cell-list kernels).
    verlet_skin_m: skin of the Verlet list, m: candidates within ``visibility_m + skin``,
        rebuilt when a vehicle has moved more than skin/2 since the last build. Default
        2.0 m (ours: about 7 steps of 0.1 s at the 1.5 m/s speed bound plus current
        between rebuilds, for 1.1-1.4 candidates per in-range pair at R = 60-18 m).
        At least ``1e-6 * visibility_m`` (rounding margin of the rebuild rule).
    safety: how inter-vehicle safety is kept, a
        :class:`~usvswarm.params.sensing.SafetyLaw` (TOML "barrier", "paper"). Default
        "barrier" (ours, issue #10: the paper's law plus the uncertainty- and lag-aware
        barrier filter, which is inactive at the paper's spacings with ideal sensing).
    barrier: the filter's parameters (``[swarm.barrier]``), see
        :class:`~usvswarm.params.sensing.BarrierParams`.
    use_cell_list: deprecated spelling of ``neighbours`` kept so old scenario files load:
        true = "cell-list", false = "all-pairs", absent = ``neighbours``. It is folded into
        ``neighbours`` on construction (then reads None and is never written back).

    ``as_array()`` layout: indices ``SW_*`` of this module.
    """

    alpha: float = 0.2
    beta: float = 1.2
    eta_m: float = 3.0
    k_sat: float = 0.5
    visibility_m: float = 60.0
    eps_m: float = 0.05
    shore_gain: float = 1.0
    speed_min_mps: float = 0.2
    speed_max_mps: float = 1.5
    neighbours: NeighbourMethod = NeighbourMethod.AUTO
    cell_list_above_n: int = 64
    verlet_skin_m: float = 2.0
    safety: SafetyLaw = SafetyLaw.BARRIER
    barrier: BarrierParams = field(default_factory=BarrierParams)
    use_cell_list: bool | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        for name in ("alpha", "beta", "eta_m", "k_sat", "visibility_m", "eps_m", "speed_max_mps",
                     "verlet_skin_m"):
            _positive("SwarmParams", name, getattr(self, name))
        for name in ("shore_gain", "speed_min_mps"):
            _non_negative("SwarmParams", name, getattr(self, name))
        if self.speed_min_mps > self.speed_max_mps:
            raise GuidanceError(
                f"SwarmParams.speed_min_mps={self.speed_min_mps!r} exceeds speed_max_mps={self.speed_max_mps!r}"
            )
        if not (isinstance(self.cell_list_above_n, int) and not isinstance(self.cell_list_above_n, bool)
                and self.cell_list_above_n >= 0):
            raise GuidanceError(
                f"SwarmParams.cell_list_above_n must be an int >= 0, got {self.cell_list_above_n!r}"
            )
        if self.verlet_skin_m < 1e-6 * self.visibility_m:
            raise GuidanceError(
                f"SwarmParams.verlet_skin_m must be at least 1e-6 * visibility_m, got {self.verlet_skin_m!r}"
            )
        try:
            method = NeighbourMethod(self.neighbours)
        except ValueError:
            names = [m.value for m in NeighbourMethod]
            raise GuidanceError(f"SwarmParams.neighbours must be one of {names}, got {self.neighbours!r}") from None
        legacy = self.use_cell_list
        if legacy is not None:
            if legacy not in (True, False):
                raise GuidanceError(f"SwarmParams.use_cell_list must be true or false, got {legacy!r}")
            wanted = NeighbourMethod.CELL_LIST if legacy else NeighbourMethod.ALL_PAIRS
            if method not in (NeighbourMethod.AUTO, wanted):
                raise GuidanceError(
                    f"SwarmParams.use_cell_list={legacy!r} (deprecated) contradicts neighbours={method.value!r}"
                )
            method = wanted
            object.__setattr__(self, "use_cell_list", None)
        object.__setattr__(self, "neighbours", method)

    @property
    def equilibrium_spacing_m(self) -> float:
        """Pair equilibrium distance 2 eta + beta/alpha (m), 12 m with the paper's values."""
        return 2.0 * self.eta_m + self.beta / self.alpha

    @property
    def shore_range_m(self) -> float:
        """Range 5 eta (m) of the shore term."""
        return 5.0 * self.eta_m

    def as_array(self) -> np.ndarray:
        """float64 (13,) array for the numba kernels (indices ``SW_*``)."""
        a = np.empty(SW_NPARAMS)
        a[SW_ALPHA] = self.alpha
        a[SW_BETA] = self.beta
        a[SW_ETA] = self.eta_m
        a[SW_KSAT] = self.k_sat
        a[SW_VISIBILITY] = self.visibility_m
        a[SW_EPS] = self.eps_m
        a[SW_SHORE_GAIN] = self.shore_gain
        a[SW_SPEED_MIN] = self.speed_min_mps
        a[SW_SPEED_MAX] = self.speed_max_mps
        a[SW_METHOD] = float(self.neighbours.code)
        a[SW_CELL_LIST_ABOVE_N] = float(self.cell_list_above_n)
        a[SW_SKIN] = self.verlet_skin_m
        a[SW_PAIR_FLOOR] = 2.0 * self.eta_m
        return a

    def to_dict(self) -> dict:
        d = asdict(self)
        d["neighbours"] = self.neighbours.value
        d.pop("use_cell_list")
        return d
