"""Traffic and COLREGs parameters: the ``[traffic]`` table of a scenario (numba-free).

``[[traffic.ships]]`` are scripted ships (:class:`ShipSpec`); ``traffic.ais`` replays an NMEA
log. The COLREGs tuning of :class:`TrafficSection` follows the scenario-based MPC of
Johansen, Perez & Cristofaro (2016, IEEE T-ITS 17(12)) as in the NTNU colav-simulator
(course offsets -90..90 deg in 15 deg steps, speed factors {0, 0.5, 1}, horizon 300 s at
5 s, Q = 4, p = 1, kappa = 3, K_P = 2.5, K_chi = 1.3, K_dP = 2, K_dchi 0.9 starboard / 1.2
port), with distances scaled from ships to the swarm by the ship domain (Fujii & Tanaka
1971, see :mod:`usvswarm.traffic.domain`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from usvswarm.params.limits import USV_SPEED_MAX_MPS

Point = tuple[float, float]


#: largest hull a ship may have, length or beam (m): the largest ships afloat are ~460 m long
MAX_SHIP_SIZE_M = 1000.0
#: fastest a ship may go (m/s): the swarm's own bound (faster than any surface craft)
MAX_SHIP_SPEED_MPS = USV_SPEED_MAX_MPS
#: most samples of the SB-MPC prediction horizon (horizon_s / horizon_step_s; 60 by default)
MAX_HORIZON_SAMPLES = 10_000
#: most SB-MPC candidate manoeuvres (course offsets x speed factors; 39 by default)
MAX_CANDIDATES = 10_000


def _pos(name: str, key: str, v, *, strict: bool = True, top: float | None = None) -> None:
    ok = v is not None and math.isfinite(v) and (v > 0 if strict else v >= 0)
    if not ok:
        rel = "> 0" if strict else ">= 0"
        raise ValueError(f"ship {name!r}: {key} must be {rel}, got {v!r}")
    if top is not None and v > top:
        raise ValueError(f"ship {name!r}: {key} must be <= {top:g}, got {v!r}")


@dataclass(frozen=True)
class ShipSpec:
    """One scripted ship (it does not react to the swarm).

    Motion, either
    * waypoints (``waypoints_m`` map metres, ``waypoints_px`` image (col, row) or
      ``waypoints_lonlat``), optionally preceded by ``start_*``: from ``depart_s`` the ship
      follows them at ``speed_mps``; with ``repeat_s`` it is a shuttle: there and back along
      the same waypoints, leaving the first one again every ``repeat_s`` (it waits there in
      between); without it the ship stops (moored) at the last waypoint;
    * or ``start_*`` and ``course_deg`` (clockwise from north): constant course and speed
      from ``depart_s``.
    Before ``depart_s`` the ship lies at its first point at rest. ``speed_mps = 0`` is a
    ship at anchor. length_m, beam_m: hull size (hull ellipse and ship domain), m.
    """

    name: str
    length_m: float
    beam_m: float
    speed_mps: float = 0.0
    waypoints_m: tuple[Point, ...] | None = None
    waypoints_px: tuple[Point, ...] | None = None
    waypoints_lonlat: tuple[Point, ...] | None = None
    start_m: Point | None = None
    start_px: Point | None = None
    start_lonlat: Point | None = None
    course_deg: float | None = None
    depart_s: float = 0.0
    repeat_s: float | None = None

    def __post_init__(self):
        n = self.name
        if not n.strip():
            raise ValueError("ship name must not be empty")
        _pos(n, "length_m", self.length_m, top=MAX_SHIP_SIZE_M)
        _pos(n, "beam_m", self.beam_m, top=MAX_SHIP_SIZE_M)
        _pos(n, "speed_mps", self.speed_mps, strict=False, top=MAX_SHIP_SPEED_MPS)
        _pos(n, "depart_s", self.depart_s, strict=False)
        if self.repeat_s is not None:
            _pos(n, "repeat_s", self.repeat_s)
        for what in ("waypoints", "start"):
            given = [k for k in ("m", "px", "lonlat") if getattr(self, f"{what}_{k}") is not None]
            if len(given) > 1:
                raise ValueError(f"ship {n!r}: give {what} only once, got "
                                 + ", ".join(f"{what}_{g}" for g in given))
        wp = self.waypoints
        if wp is not None and len(wp) == 0:
            raise ValueError(f"ship {n!r}: waypoints must not be empty")
        if wp is None and self.start is None:
            raise ValueError(f"ship {n!r}: give waypoints_m/_px/_lonlat or start_m/_px/_lonlat")
        if wp is not None and self.course_deg is not None:
            raise ValueError(f"ship {n!r}: course_deg is for a ship without waypoints")
        if wp is None and self.course_deg is None and self.speed_mps > 0:
            raise ValueError(f"ship {n!r}: course_deg is needed for a moving ship without waypoints")
        if self.course_deg is not None and not math.isfinite(self.course_deg):
            raise ValueError(f"ship {n!r}: course_deg must be finite, got {self.course_deg!r}")
        if self.repeat_s is not None and wp is None:
            raise ValueError(f"ship {n!r}: repeat_s needs waypoints (a shuttle)")

    @property
    def waypoints(self):
        return next((w for w in (self.waypoints_m, self.waypoints_px, self.waypoints_lonlat)
                     if w is not None), None)

    @property
    def start(self):
        return next((s for s in (self.start_m, self.start_px, self.start_lonlat) if s is not None),
                    None)


@dataclass(frozen=True)
class TrafficSection:
    """Ships and the swarm's COLREGs behaviour.

    colregs: True = the swarm keeps clear by the rules (SB-MPC on the virtual target plus
        the last-resort domain repulsion); False = the paper's law, ships ignored.
    sensor_range_m: ships farther than this from the barycentre are not known, m.
    ais: NMEA AIVDM/AIVDO log replayed as traffic (relative to the scenario file).
    ships: scripted ships.
    decision_interval_s: SB-MPC decision period, s (the engine runs in chunks of it).
    horizon_s, horizon_step_s: prediction horizon and its sampling, s (Johansen 300 s, 5 s).
    course_offsets_deg: course offsets from the path direction, deg, positive = starboard.
    speed_factors: factors of the cruise speed u* (0 = stop, Rule 8(e)).
    domain_length_factor, domain_beam_factor: ship-domain semi-axes per ship length
        (Fujii & Tanaka 1971, open water: 8 L x 3.2 L, i.e. semi-axes 4 L and 1.6 L; their
        harbour / narrow-water domain is 6 L x 1.6 L, semi-axes 3 L and 0.8 L).
    risk_margin: collision risk counts inside this multiple of the domain (grown by the
        formation radius); encounter_margin: an encounter starts when the predicted CPA is
        inside this multiple and 0 <= TCPA <= encounter_tcpa_s (1.5 horizons: the type is
        judged before the horizon's risk makes the swarm manoeuvre).
    risk_q, risk_p, k_coll, kappa, k_p, k_chi, k_dp, k_dchi_starboard, k_dchi_port:
        Johansen et al. (2016) cost weights (see module docstring), chi in units of 90 deg;
        kappa 5 (not 3) so that breaking a rule costs more than stopping (K_P + K_dP).
    k_ground: cost of predicted grounding (discounted by exp(-t/ground_tau_s)).
    ground_margin_m: water needed around the formation radius, m.
    k_apparent: penalty of a course change under 30 deg while giving way (Rule 8(b)).
    stand_on_min_s: a stand-on swarm acts (Rule 17(a)(ii)/(b)) only on risk predicted
        within max(stand_on_min_s, time to clear the domain at cruise speed), s.
    narrow_channel_m: channel width below which Rule 9 applies (the swarm, under 20 m,
        does not impede ships of 20 m or more: it gives way even as stand-on), m.
    repulsion_gain: gain of the last-resort per-vehicle domain repulsion, 1/s.
    """

    colregs: bool = True
    sensor_range_m: float = 1000.0
    ais: str | None = None
    ships: tuple[ShipSpec, ...] = ()
    decision_interval_s: float = 5.0
    horizon_s: float = 300.0
    horizon_step_s: float = 5.0
    course_offsets_deg: tuple[float, ...] = (-90.0, -75.0, -60.0, -45.0, -30.0, -15.0, 0.0, 15.0,
                                             30.0, 45.0, 60.0, 75.0, 90.0)
    speed_factors: tuple[float, ...] = (0.0, 0.5, 1.0)
    domain_length_factor: float = 4.0
    domain_beam_factor: float = 1.6
    risk_margin: float = 1.5
    encounter_margin: float = 2.0
    encounter_tcpa_s: float = 450.0
    risk_q: float = 4.0
    risk_p: float = 1.0
    k_coll: float = 1.0
    kappa: float = 5.0
    k_p: float = 2.5
    k_chi: float = 1.3
    k_dp: float = 2.0
    k_dchi_starboard: float = 0.9
    k_dchi_port: float = 1.2
    k_ground: float = 20.0
    ground_tau_s: float = 60.0
    ground_margin_m: float = 10.0
    k_apparent: float = 1.0
    stand_on_min_s: float = 30.0
    narrow_channel_m: float = 500.0
    repulsion_gain: float = 1.0

    def __post_init__(self):
        for key in ("sensor_range_m", "decision_interval_s", "horizon_s", "horizon_step_s",
                    "domain_length_factor", "domain_beam_factor", "risk_margin",
                    "encounter_margin", "encounter_tcpa_s", "ground_tau_s"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{key} must be > 0, got {v!r}")
        for key in ("risk_q", "risk_p", "k_coll", "kappa", "k_p", "k_chi", "k_dp",
                    "k_dchi_starboard", "k_dchi_port", "k_ground", "ground_margin_m",
                    "k_apparent", "stand_on_min_s", "narrow_channel_m", "repulsion_gain"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{key} must be >= 0, got {v!r}")
        if self.horizon_step_s > self.horizon_s:
            raise ValueError(f"horizon_step_s must be <= horizon_s, got {self.horizon_step_s!r}")
        samples = self.horizon_s / self.horizon_step_s
        if samples > MAX_HORIZON_SAMPLES:
            raise ValueError(f"horizon_s / horizon_step_s = {self.horizon_s:g} / "
                             f"{self.horizon_step_s:g} s is {samples:.3g} prediction samples, more "
                             f"than {MAX_HORIZON_SAMPLES:,}: shorten the horizon or coarsen its step")
        if not self.course_offsets_deg or any(abs(c) > 180 for c in self.course_offsets_deg):
            raise ValueError(f"course_offsets_deg must be a non-empty list within +/-180, got "
                             f"{list(self.course_offsets_deg)!r}")
        if 0.0 not in self.course_offsets_deg:
            raise ValueError("course_offsets_deg must contain 0 (follow the path)")
        if not self.speed_factors or any(not 0 <= f <= 1.5 for f in self.speed_factors):
            raise ValueError(f"speed_factors must be a non-empty list within [0, 1.5], got "
                             f"{list(self.speed_factors)!r}")
        if 1.0 not in self.speed_factors:
            raise ValueError("speed_factors must contain 1 (cruise speed)")
        cands = len(self.course_offsets_deg) * len(self.speed_factors)
        if cands > MAX_CANDIDATES:
            raise ValueError(f"course_offsets_deg x speed_factors = {len(self.course_offsets_deg)} "
                             f"x {len(self.speed_factors)} = {cands:,} candidate manoeuvres, more "
                             f"than {MAX_CANDIDATES:,}")
        names = [s.name for s in self.ships]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"ship names must be unique, {dup[0]!r} is used twice")

    @property
    def has_traffic(self) -> bool:
        return bool(self.ships) or self.ais is not None
