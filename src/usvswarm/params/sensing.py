"""Sensing, communication and safety-law parameters (numba-free), issue #10.

Defaults are the ideal sensing of the paper (Singh et al. 2020 assume every vehicle knows
every neighbour's exact position at every instant): no GNSS error, no relative sensor, no
radio (every neighbour's measured state every step, no latency, no loss).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from usvswarm.errors import ScenarioError
from usvswarm.params.limits import USV_SPEED_MAX_MPS


class SafetyLaw(enum.Enum):
    """How inter-vehicle safety is kept (``[swarm] safety``)."""

    PAPER = "paper"  #: Eqs. (13)-(18) alone, as published
    BARRIER = "barrier"  #: the paper's law + the uncertainty- and lag-aware barrier filter


def _check(cls: str, name: str, v, *, lo: float = 0.0, strict: bool = False, hi=None):
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and not math.isnan(v)
    ok = ok and (v > lo if strict else v >= lo) and (hi is None or v <= hi)
    if not ok:
        rel = ">" if strict else ">="
        rng = f" and <= {hi}" if hi is not None else ""
        raise ScenarioError(f"{cls}.{name} must be a number {rel} {lo}{rng}, got {v!r}")


# indices of SensingParams.as_array()
(SN_GNSS_SIGMA, SN_GNSS_TAU, SN_REL_ON, SN_REL_RANGE_SIGMA, SN_REL_BEARING_SIGMA, SN_REL_PERIOD,
 SN_REL_RANGE, SN_COMM_ON, SN_PERIOD, SN_LATENCY, SN_LOSS, SN_RADIO_RANGE, SN_DEAD_RECKONING,
 SN_NPARAMS) = range(14)


@dataclass(frozen=True)
class SensingParams:
    """``[sensing]``: what each vehicle knows of itself and of its neighbours.

    gnss_noise_m: absolute position error, standard deviation per axis (m); 0 = exact.
        Typical: ~1-2 m for a standalone L1 receiver, ~0.02 m RTK.
    gnss_tau_s: correlation time of that error (s): 0 = white (independent every step),
        > 0 = first-order Gauss-Markov (how GNSS errors behave: slow wander).
    relative: an onboard relative sensor (UWB ranging + bearing, or radar) measures range
        and bearing to every neighbour within ``relative_range_m``; guidance then places a
        neighbour at own GNSS position + measured relative vector, so the neighbours'
        absolute errors cancel out of the spacing.
    relative_range_noise_m: range error std (m); 0.1 m is UWB class (Decawave DW1000
        datasheet: +/- 10 cm).
    relative_bearing_noise_deg: bearing error std (deg).
    relative_rate_hz: measurement rate (Hz); between samples the last one is held and
        dead-reckoned by the neighbour's last heard velocity.
    relative_range_m: sensor range (m).
    broadcast_hz: rate at which each vehicle broadcasts its measured position and velocity
        (Hz); 0 = ideal link (every neighbour's state every step, no latency, no loss).
    latency_s: delivery delay of each message (s).
    packet_loss: probability that a given receiver misses a given message (0-1),
        independent per receiver and message.
    radio_range_m: messages are heard only within this range (m); absent = unlimited.
    dead_reckoning: extrapolate a neighbour's last heard position by its last heard
        velocity times the message's age (else hold it).
    """

    gnss_noise_m: float = 0.0
    gnss_tau_s: float = 0.0
    relative: bool = False
    relative_range_noise_m: float = 0.1
    relative_bearing_noise_deg: float = 1.0
    relative_rate_hz: float = 10.0
    relative_range_m: float = 100.0
    broadcast_hz: float = 0.0
    latency_s: float = 0.0
    packet_loss: float = 0.0
    radio_range_m: float | None = None
    dead_reckoning: bool = True

    def __post_init__(self):
        c = "SensingParams"
        for name in ("gnss_noise_m", "gnss_tau_s", "relative_range_noise_m",
                     "relative_bearing_noise_deg", "broadcast_hz", "latency_s"):
            _check(c, name, getattr(self, name))
        for name in ("relative_rate_hz", "relative_range_m"):
            _check(c, name, getattr(self, name), strict=True)
        if self.radio_range_m is not None:
            _check(c, "radio_range_m", self.radio_range_m, strict=True)
        _check(c, "packet_loss", self.packet_loss, hi=1.0)
        if self.packet_loss >= 1.0:
            raise ScenarioError(f"{c}.packet_loss must be < 1 (1 = no message ever heard), "
                                f"got {self.packet_loss!r}")
        for name in ("relative", "dead_reckoning"):
            if not isinstance(getattr(self, name), bool):
                raise ScenarioError(f"{c}.{name} must be true or false, got {getattr(self, name)!r}")
        if self.broadcast_hz == 0 and (self.latency_s > 0 or self.packet_loss > 0
                                       or self.radio_range_m is not None):
            raise ScenarioError(f"{c}: latency_s, packet_loss and radio_range_m need a radio: "
                                "set broadcast_hz > 0")

    @property
    def ideal_comm(self) -> bool:
        """True when every neighbour's measured state is known every step."""
        return self.broadcast_hz == 0

    @property
    def ideal(self) -> bool:
        """True for the paper's perfect knowledge (no error, no radio, no relative sensor)."""
        return self.ideal_comm and not self.relative and self.gnss_noise_m == 0

    def as_array(self) -> np.ndarray:
        """float64 (SN_NPARAMS,) for the numba kernels (indices ``SN_*``)."""
        a = np.zeros(SN_NPARAMS)
        a[SN_GNSS_SIGMA] = self.gnss_noise_m
        a[SN_GNSS_TAU] = self.gnss_tau_s
        a[SN_REL_ON] = float(self.relative)
        a[SN_REL_RANGE_SIGMA] = self.relative_range_noise_m
        a[SN_REL_BEARING_SIGMA] = math.radians(self.relative_bearing_noise_deg)
        a[SN_REL_PERIOD] = 1.0 / self.relative_rate_hz
        a[SN_REL_RANGE] = self.relative_range_m
        a[SN_COMM_ON] = float(not self.ideal_comm)
        a[SN_PERIOD] = 1.0 / self.broadcast_hz if self.broadcast_hz > 0 else 0.0
        a[SN_LATENCY] = self.latency_s
        a[SN_LOSS] = self.packet_loss
        a[SN_RADIO_RANGE] = math.inf if self.radio_range_m is None else self.radio_range_m
        a[SN_DEAD_RECKONING] = float(self.dead_reckoning)
        return a


# indices of BarrierParams.as_array()
(BR_COLLISION, BR_GAIN, BR_Z, BR_LAG, BR_RANGE, BR_ITER, BR_DV, BR_SIGMA, BR_RECOVERY,
 BR_NPARAMS) = range(10)


#: the longest vehicle response time the filter takes (s; as ReferenceParams.predict_s)
LAG_MAX_S = 60.0
#: largest ``confidence_z``: the one-sided normal tail at 10 sigma is 7.6e-24, and a larger
#: z only inflates the margin past any range (1e300 made every pair's margin infinite)
Z_MAX = 10.0
#: largest ``range_m`` (m): the filter's candidates are all vehicles within it, so a larger
#: range only adds pairs (with ideal sensing, the CSR list's memory grows with its square)
RANGE_MAX_M = 1000.0


@dataclass(frozen=True)
class BarrierParams:
    """``[swarm.barrier]``: the safety filter of ``safety = "barrier"``.

    A control barrier function h_ij = d_ij - D_ij >= 0 per neighbour pair (Wang, Ames &
    Egerstedt 2017, "Safety barrier certificates for collision-free multirobot systems",
    IEEE T-RO 33(3)): each vehicle's velocity reference is changed as little as possible
    (Euclidean projection) so that n_ij . (v_i - v_j) >= -gain h_ij, responsibility shared
    half-half with a neighbour that also runs the filter, taken whole against a lost one.

    collision_m: the true separation to keep, m (the metrics' collision distance, 2 m).
    gain_1ps: barrier gain gamma (1/s): how fast the pair may close on the margin; gain x
        sim.dt_s <= 1 (:meth:`check_step`).
    confidence_z: the margin holds the pair's position uncertainty at this many standard
        deviations along the line of sight (at most ``Z_MAX`` = 10). 5 (one-sided tail
        2.9e-7), not 3: the margin must hold for the whole run and every close pair, not
        at one instant. A correlated GNSS error (Gauss-Markov, tau_s) gives ~T / tau
        independent draws per pair, so a 20-vehicle swarm (~40 close pairs) over 1000 s
        with tau = 30 s makes ~1300 draws per run and 10^5-10^6 over a 1000-run sweep: the
        largest is ~4-5 sigma. With z = 3 the robustness sweep (examples/robustness.toml)
        had 5 of 500 barrier runs collide, each at N >= 15 and GNSS error >= 0.7 m
        correlated >= 27 s, the pair's line-of-sight error at 3.5-4.5 sigma while the
        filter saw the pair at 6-7 m (outside its margin).
        Ideal sensing (sigma = 0) is unaffected; with the relative sensor sigma is its
        range error (0.1 m: +0.2 m of margin).
    lag_s: the vehicle's velocity response time (s, below ``LAG_MAX_S``): positions are
        predicted lag_s ahead and the margin grows by closing speed x lag_s (the reference
        is reached late).
    range_m: neighbours farther than this (perceived, plus z sigma) are ignored by the
        filter, m (more than collision_m, at most ``RANGE_MAX_M`` = 1000 m): beyond
        collision_m + lag x 2 v_max + 2 v_max / gain a constraint cannot bind at the
        paper's speeds (2 + 6 + 6 m).
    iterations: passes of the cyclic projection (Dykstra) over the active constraints.
    velocity_uncertainty_mps: how much a neighbour's velocity may have changed since its
        state was heard (m/s): the margin grows by this times the state's age when it is
        dead-reckoned (by the neighbour's speed plus this when it is held; at most 100 m/s,
        the fastest USV speed usvswarm accepts). 0.5 m/s: the aggregation term is saturated
        at k_sat = 0.5 m/s and the common term u^g is the same for every vehicle.
    recovery_mps: the fastest separation (m/s) the filter demands of a vehicle whose pair
        is already inside its margin (h < 0, where gain |h| / 2 would grow without bound;
        at most 100 m/s): a swarm started, or pushed by stale or noisy knowledge, inside
        its margins then spreads at this speed instead of demanding from each vehicle
        separations from all sides that no velocity meets. Outside the margin (h >= 0)
        the constraint, and so the guarantee, is unchanged. 0.5 m/s, the aggregation
        term's saturation k_sat. In a wider sweep than examples/robustness.toml (start
        spacing down to 4 m, GNSS error to 1.5 m, 0.5 Hz radio with states held; its
        header) 16 of 500 barrier runs collided with neither this cap nor
        :func:`pair_floor_m`; 13 of those 16 still did with the floor alone, 6 with both;
        9 of the 500 with both, 3 with both and the least-violation reference of
        :func:`usvswarm.sensing.barrier.project` (the robustness sweep: none, each time).

    With the barrier law the swarm's aggregation also spaces the vehicles for these
    margins: a pair's repulsion is singular at :func:`pair_floor_m` instead of 2 eta.
    """

    collision_m: float = 2.0
    gain_1ps: float = 0.5
    confidence_z: float = 5.0
    lag_s: float = 2.0
    range_m: float = 15.0
    iterations: int = 8
    velocity_uncertainty_mps: float = 0.5
    recovery_mps: float = 0.5

    def __post_init__(self):
        c = "BarrierParams"
        for name in ("collision_m", "gain_1ps"):
            _check(c, name, getattr(self, name), strict=True)
        _check(c, "range_m", self.range_m, strict=True, hi=RANGE_MAX_M)
        _check(c, "confidence_z", self.confidence_z, hi=Z_MAX)
        _check(c, "lag_s", self.lag_s)
        _check(c, "velocity_uncertainty_mps", self.velocity_uncertainty_mps,
               hi=USV_SPEED_MAX_MPS)
        _check(c, "recovery_mps", self.recovery_mps, strict=True, hi=USV_SPEED_MAX_MPS)
        it = self.iterations
        if isinstance(it, bool) or not isinstance(it, int) or not 1 <= it <= 100:
            raise ScenarioError(f"{c}.iterations must be an int in [1, 100], got {it!r}")
        if not self.lag_s < LAG_MAX_S:
            raise ScenarioError(f"{c}.lag_s must be below {LAG_MAX_S:g} s (a vehicle's "
                                f"velocity response time), got {self.lag_s!r}")
        if not self.collision_m < self.range_m:
            raise ScenarioError(
                f"{c}.collision_m must be below range_m (the filter ignores neighbours "
                f"farther than range_m, so it cannot keep them collision_m apart), got "
                f"collision_m = {self.collision_m!r}, range_m = {self.range_m!r}")

    def check_step(self, dt_s: float, key: str = "BarrierParams.gain_1ps",
                   dt_key: str = "dt_s") -> None:
        """Raise :class:`ScenarioError` (naming ``key`` and ``dt_key``) unless gain x dt <= 1:
        only then does the constraint dh/dt >= -gain h hold from one step of dt to the
        next (in discrete time h_{k+1} >= (1 - gain dt) h_k; a larger gain lets a pair
        overshoot its margin within a step). Seen: 12 Otters 4 m apart under 1 m GNSS
        error, gain 20 /s at dt 0.1 s let a pair close to 0.84 m; 0.5 and 5 /s kept 3.8 m."""
        if not self.gain_1ps * dt_s <= 1.0:
            raise ScenarioError(
                f"{key} x {dt_key} must be <= 1 (the barrier holds between steps only "
                f"then), got {self.gain_1ps:g} /s x {dt_s:g} s = "
                f"{self.gain_1ps * dt_s:g}")

    def as_array(self, sigma_rel_m: float = 0.0) -> np.ndarray:
        """float64 (BR_NPARAMS,): indices ``BR_*``; ``sigma_rel_m`` is the std of a pair's
        relative position error along the line of sight (:func:`pair_sigma_m`)."""
        a = np.zeros(BR_NPARAMS)
        a[BR_COLLISION] = self.collision_m
        a[BR_GAIN] = self.gain_1ps
        a[BR_Z] = self.confidence_z
        a[BR_LAG] = self.lag_s
        a[BR_RANGE] = self.range_m
        a[BR_ITER] = float(self.iterations)
        a[BR_DV] = self.velocity_uncertainty_mps
        a[BR_SIGMA] = sigma_rel_m
        a[BR_RECOVERY] = self.recovery_mps
        return a


def pair_sigma_m(sensing: SensingParams) -> float:
    """Std (m) of a pair's relative position error along the line of sight.

    GNSS alone: two independent per-axis errors of std s give s sqrt(2) along any line;
    with the relative sensor, its range error.
    """
    if sensing.relative:
        return float(sensing.relative_range_noise_m)
    return math.sqrt(2.0) * sensing.gnss_noise_m


def typical_age_s(sensing: SensingParams) -> float:
    """The age (s) a neighbour's last heard state typically reaches before the next one
    arrives: latency + (1 / broadcast_hz) / (1 - packet_loss), a period stretched by the
    messages lost; 0 with the ideal link or the relative sensor (it measures the current
    geometry)."""
    if sensing.ideal_comm or sensing.relative:
        return 0.0
    return sensing.latency_s + 1.0 / (sensing.broadcast_hz * (1.0 - sensing.packet_loss))


def pair_floor_m(sensing: SensingParams, barrier: BarrierParams, two_eta_m: float,
                 cruise_mps: float, visibility_m: float) -> float:
    """The distance (m) at which the barrier law makes a pair's aggregation repulsion
    singular (2 eta in Eq. 17): 2 eta, or the barrier's margin at the typical age of what
    is known if that is larger, collision_m + z sigma + age (dv, + the cruise speed when
    states are held), at most ``visibility_m``. So the swarm spreads to the spacing its
    filter needs instead of packing inside the margins, where the filter's half-planes
    leave no feasible reference; with ideal sensing it is 2 eta (the paper's law)."""
    drift = barrier.velocity_uncertainty_mps + (0.0 if sensing.dead_reckoning else cruise_mps)
    margin = (barrier.collision_m + barrier.confidence_z * pair_sigma_m(sensing)
              + typical_age_s(sensing) * drift)
    return float(min(max(two_eta_m, margin), max(two_eta_m, visibility_m)))
