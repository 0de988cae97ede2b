"""CPA/TCPA and COLREGs encounter classification (vectorised, numpy).

CPA of two straight-line tracks: with r = p_ship - p_own and v = v_ship - v_own,
``t_cpa = -(r . v) / |v|^2`` and ``d_cpa = |r + t_cpa v|`` (t_cpa = 0 when |v| = 0).

Encounter sectors (angles in degrees, clockwise; own heading and the ship's course in the
map frame are converted here):

* beta  = relative bearing of the ship from own heading, in [0, 360);
* alpha = contact angle: bearing of own vessel from the ship's course, in (-180, 180].

Thresholds of Tengesdal et al. (NTNU rlmpc ``colregs_handler.py``), close to MOOS-IvP
``BHV_AvdColregsV22`` (head-on 12 deg, overtaking 112.5-247.5 deg):

* HEAD_ON (Rule 14): |beta| < 13 and |alpha| < 13;
* OVERTAKING (Rule 13, own keeps clear): 112.5 < alpha' < 247.5 (own abaft the ship's
  beam, alpha' = alpha in [0, 360)) and |beta| < 45 and own faster;
* OVERTAKEN (Rule 13, own stands on): 112.5 < beta < 247.5 and |alpha| < 45 and ship faster;
* CROSSING_GIVE_WAY (Rule 15): 0 <= beta <= 112.5 and -112.5 <= alpha <= -13 (the ship on
  own starboard side, own on its port side);
* CROSSING_STAND_ON (Rules 15/17): the mirror, -112.5 <= beta < 0 and 13 <= alpha <= 112.5;
* STATIC: the ship is (nearly) at rest (anchored, moored): no rule, keep clear;
* NONE: anything else (no COLREGs situation, e.g. diverging).

Precedence (for overlapping sectors): STATIC, HEAD_ON, OVERTAKING, OVERTAKEN, crossing.
"""

from __future__ import annotations

import enum

import numpy as np

HEAD_ON_DEG = 13.0
CROSSING_DEG = 112.5  # 22.5 deg abaft the beam (Rule 13(b))
OVERTAKE_AHEAD_DEG = 45.0
STATIC_SPEED_MPS = 0.2


class Encounter(enum.IntEnum):
    """COLREGs situation of the swarm with one ship (strings only at the file boundary)."""

    NONE = 0
    HEAD_ON = 1
    CROSSING_GIVE_WAY = 2
    CROSSING_STAND_ON = 3
    OVERTAKING = 4
    OVERTAKEN = 5
    STATIC = 6

    @property
    def label(self) -> str:
        return self.name.lower().replace("_", "-")

    @property
    def gives_way(self) -> bool:
        """Own vessel (the swarm) must keep out of the way (Rules 13, 14, 15)."""
        return self in (Encounter.HEAD_ON, Encounter.CROSSING_GIVE_WAY, Encounter.OVERTAKING)

    @property
    def stands_on(self) -> bool:
        """Own vessel keeps course and speed (Rule 17)."""
        return self in (Encounter.CROSSING_STAND_ON, Encounter.OVERTAKEN)


def cpa(p_own, v_own, p_ship, v_ship):
    """(t_cpa s, d_cpa m) of straight-line tracks; arrays broadcast over leading axes (..., 2).

    t_cpa may be negative (the CPA is past); 0 when the relative velocity is zero.
    """
    r = np.asarray(p_ship, float) - np.asarray(p_own, float)
    v = np.asarray(v_ship, float) - np.asarray(v_own, float)
    vv = np.sum(v * v, axis=-1)
    rv = np.sum(r * v, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(vv > 1e-12, -rv / np.where(vv > 1e-12, vv, 1.0), 0.0)
    d = np.hypot(*np.moveaxis(r + t[..., None] * v, -1, 0))
    return t, d


def _wrap360(a):
    return np.mod(a, 360.0)


def _wrap180(a):
    return 180.0 - np.mod(180.0 - a, 360.0)  # (-180, 180]


def bearings_deg(p_own, heading_own, p_ship, course_ship):
    """(beta in [0, 360), alpha in (-180, 180]) in degrees; headings in map radians."""
    d = np.asarray(p_ship, float) - np.asarray(p_own, float)
    los = np.arctan2(d[..., 1], d[..., 0])  # map angle own -> ship
    # clockwise relative bearing = own map heading - map angle of the line of sight
    beta = _wrap360(np.degrees(np.asarray(heading_own, float) - los))
    alpha = _wrap180(np.degrees(np.asarray(course_ship, float) - (los + np.pi)))
    return beta, alpha


def classify(beta_deg, alpha_deg, own_speed_mps, ship_speed_mps):
    """Encounter (int array of :class:`Encounter` values) from the sector angles and speeds."""
    beta = _wrap360(np.asarray(beta_deg, float))
    alpha = _wrap180(np.asarray(alpha_deg, float))
    u_own = np.asarray(own_speed_mps, float)
    u_ship = np.asarray(ship_speed_mps, float)
    b180 = _wrap180(beta)
    a360 = _wrap360(alpha)
    shape = np.broadcast_shapes(beta.shape, alpha.shape, u_own.shape, u_ship.shape)
    out = np.full(shape, int(Encounter.NONE))
    static = u_ship < STATIC_SPEED_MPS
    head_on = (np.abs(b180) < HEAD_ON_DEG) & (np.abs(alpha) < HEAD_ON_DEG)
    overtaking = ((a360 > CROSSING_DEG) & (a360 < 360.0 - CROSSING_DEG)
                  & (np.abs(b180) < OVERTAKE_AHEAD_DEG) & (u_own > u_ship))
    overtaken = ((beta > CROSSING_DEG) & (beta < 360.0 - CROSSING_DEG)
                 & (np.abs(alpha) < OVERTAKE_AHEAD_DEG) & (u_ship > u_own))
    give_way = (beta >= 0.0) & (beta <= CROSSING_DEG) & (alpha >= -CROSSING_DEG) & (alpha <= -HEAD_ON_DEG)
    stand_on = (b180 < 0.0) & (b180 >= -CROSSING_DEG) & (alpha >= HEAD_ON_DEG) & (alpha <= CROSSING_DEG)
    # lowest precedence first, so later assignments win
    out = np.where(np.broadcast_to(stand_on, shape), int(Encounter.CROSSING_STAND_ON), out)
    out = np.where(np.broadcast_to(give_way, shape), int(Encounter.CROSSING_GIVE_WAY), out)
    out = np.where(np.broadcast_to(overtaken, shape), int(Encounter.OVERTAKEN), out)
    out = np.where(np.broadcast_to(overtaking, shape), int(Encounter.OVERTAKING), out)
    out = np.where(np.broadcast_to(head_on, shape), int(Encounter.HEAD_ON), out)
    out = np.where(np.broadcast_to(static, shape), int(Encounter.STATIC), out)
    return out


def classify_states(p_own, v_own, heading_own, ship_states):
    """Encounter, beta, alpha, t_cpa, d_cpa, range of own vs ships (..., S, 4) states."""
    s = np.asarray(ship_states, float)
    p_ship = s[..., 0:2]
    v_ship = s[..., 3:4] * np.stack([np.cos(s[..., 2]), np.sin(s[..., 2])], axis=-1)
    p_own = np.asarray(p_own, float)[..., None, :]
    v_own = np.asarray(v_own, float)[..., None, :]
    beta, alpha = bearings_deg(p_own, np.asarray(heading_own, float)[..., None], p_ship, s[..., 2])
    t, d = cpa(p_own, v_own, p_ship, v_ship)
    u_own = np.hypot(v_own[..., 0], v_own[..., 1])
    enc = classify(beta, alpha, u_own, s[..., 3])
    rng = np.hypot(*np.moveaxis(p_ship - p_own, -1, 0))
    return enc, beta, alpha, t, d, rng
