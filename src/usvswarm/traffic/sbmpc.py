"""Scenario-based MPC for the swarm as ONE vessel (Johansen, Perez & Cristofaro 2016).

The swarm is its barycentre ``p0`` with velocity ``v0`` and formation radius ``r_f``. Every
``decision_interval_s`` the controller scores a finite set of behaviours, course offsets
``chi`` (from the path direction, positive = starboard) times speed factors ``P`` of the
cruise speed u*, against every ship known (within ``sensor_range_m``), all at once in numpy
(behaviours x ships x horizon):

* own prediction: ``chi = 0``: along the reference path at ``P u*`` (what the path
  following does), the present offset from the path closing at ``P u* sin(psi_a)``;
  ``chi != 0``: a straight line from ``p0`` on course ``psi_f - chi`` at ``P u*`` (the
  course the engine then holds); ship predictions are straight lines;
* cost (Johansen et al. 2016, Eq. (12) in spirit)::

    H = max_{ship, t} [C R + kappa mu] + K_P (1 - P) + K_chi chi^2 + K_dP |P - P_last|
        + K_dchi (chi - chi_last)^2 + K_g G + K_a A

  with chi in units of 90 deg; ``R = (dt/t)^p (lambda/e)^Q`` for ``e < lambda``, ``e`` the
  normalised elliptic distance of the barycentre to the ship's domain grown by ``r_f``
  (:mod:`usvswarm.traffic.domain`), ``lambda = risk_margin``;
  ``C = K_coll (1 + |v_own - v_ship|^2 / u*^2)`` (the ship value ``K_coll |dv|^2`` made
  dimensionless for 1 m/s vehicles);
  ``mu = 1`` for a rule violation: a head-on ship passed starboard to starboard or a turn to
  port in a head-on (Rule 14), crossing ahead of a ship we give way to (Rule 15), a turn
  to port for a crossing ship we stand on for (Rule 17(c)), a port side offset in a narrow
  channel with a ship in it (Rule 9(a));
  ``G = max_t exp(-t/ground_tau_s)`` over predicted positions with less water than
  ``r_f + ground_margin_m`` (the map's safety mask, off the map counting as land) on a
  held course (following the planned path is safe by construction: its clearance is the
  planner's safety distance, and the shore term acts);
  ``A = 1`` for a course change under 30 deg while giving way (Rule 8(b): readily apparent).

Rule 17 (stand-on): for a ship we stand on for (crossing stand-on, being overtaken) risk
only counts when predicted within ``max(stand_on_min_s, lambda (b + r_f) / u*)`` s (the
time the swarm needs to get out of the way): course and speed are kept until the give-way
vessel's failure makes action necessary. Rule 9(b): in a channel narrower than
``narrow_channel_m`` the swarm (each USV under 20 m) does not impede a ship of 20 m or
more: it keeps clear as if giving way. Encounters are classified when they start
(:mod:`usvswarm.traffic.encounter`: 0 <= TCPA <= encounter_tcpa_s, CPA inside ``encounter_margin``
domains, or the planned path predicted inside the risk margin of the ship) and keep
their type until the ship is past and opening.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usvswarm.traffic.domain import axes_for, domain_table, elliptic_distance, to_ship_frame
from usvswarm.traffic.encounter import Encounter, classify_states

RULE9_SHIP_LENGTH_M = 20.0  # Rule 9(b): a vessel of less than 20 m shall not impede


@dataclass(frozen=True)
class Decision:
    """One SB-MPC decision: ``offset_deg`` (+ starboard), ``speed_factor``, the course the
    swarm holds (map rad; NaN = follow the path), encounter types and cost."""

    t_s: float
    offset_deg: float
    speed_factor: float
    course_rad: float
    encounters: np.ndarray
    cost: float

    @property
    def nominal(self) -> bool:
        return self.offset_deg == 0.0 and self.speed_factor == 1.0


class SbMpc:
    """Stateful SB-MPC of the swarm (the state: last behaviour and the encounter types).

    ``lengths_m``, ``beams_m`` (S,): ship sizes. ``path_s, path_x, path_y, path_psi``: the
    reference path table. ``clearance`` (H, W) m and ``resolution_m``: the map's water
    clearance (None = open water). ``cruise_mps``: u*. ``psi_a_rad``: the path-following
    approach angle. ``ground_clear_m``: the water a predicted barycentre needs (the caller
    caps it below the path's own clearance).
    """

    def __init__(self, params, lengths_m, beams_m, path_s, path_x, path_y, path_psi, clearance,
                 resolution_m, cruise_mps, psi_a_rad=math.pi / 3, ground_clear_m=None):
        self.p = params
        self.lengths = np.asarray(lengths_m, float)
        self.dom = domain_table(self.lengths, beams_m, params.domain_length_factor,
                                params.domain_beam_factor)
        self.path = (np.asarray(path_s, float), np.asarray(path_x, float),
                     np.asarray(path_y, float), np.asarray(path_psi, float))
        self.clearance = clearance
        self.res = float(resolution_m)
        self.u = float(cruise_mps)
        self.psi_a = float(psi_a_rad)
        self.ground_clear_m = ground_clear_m
        self.t_h = np.arange(1, int(round(params.horizon_s / params.horizon_step_s)) + 1) * params.horizon_step_s
        chi, fac = np.meshgrid(np.asarray(params.course_offsets_deg, float),
                               np.asarray(params.speed_factors, float), indexing="ij")
        keep = (fac.ravel() > 0) | (chi.ravel() == 0)  # stopped: one behaviour, not one per course
        self.chi = chi.ravel()[keep]
        self.fac = fac.ravel()[keep]
        self.last = (0.0, 1.0)
        n = len(self.lengths)
        self.types = np.full(n, int(Encounter.NONE))
        self.engaged = np.zeros(n, bool)

    # -- geometry ---------------------------------------------------------------------
    def _path_at(self, s):
        ps, px, py, ppsi = self.path
        return np.interp(s, ps, px), np.interp(s, ps, py), np.interp(s, ps, ppsi)

    def _unsafe(self, xy, need_m):
        """True where points (..., 2) have less water than ``need_m`` (off the map: True)."""
        if self.clearance is None:
            return np.zeros(xy.shape[:-1], bool)
        h, w = self.clearance.shape
        col = np.floor(xy[..., 0] / self.res).astype(np.int64)
        row = h - 1 - np.floor(xy[..., 1] / self.res).astype(np.int64)
        inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
        c = self.clearance[np.clip(row, 0, h - 1), np.clip(col, 0, w - 1)]
        return ~inside | (c < need_m)

    def channel_width_m(self, p0, psi_f):
        """Water across the path direction through ``p0`` (m, capped at narrow_channel_m)."""
        cap = self.p.narrow_channel_m
        if self.clearance is None or cap <= 0:
            return np.inf
        d = np.arange(0.0, cap / 2 + self.res, self.res)
        nrm = np.array([-math.sin(psi_f), math.cos(psi_f)])
        side = []
        for sgn in (1.0, -1.0):
            pts = p0[None, :] + sgn * d[:, None] * nrm[None, :]
            land = self._unsafe(pts, 0.5 * self.res)
            side.append(d[np.argmax(land)] if land.any() else np.inf)
        return float(side[0] + side[1])

    # -- prediction -------------------------------------------------------------------
    def predict_own(self, p0, s0):
        """(K, H, 2) barycentre predictions of every behaviour and the path course psi_f."""
        t = self.t_h
        fx, fy, psi_f = self._path_at(s0)
        out = np.empty((self.chi.size, t.size, 2))
        straight = self.chi != 0
        course = psi_f - np.radians(self.chi)  # starboard = clockwise
        run = (self.fac * self.u)[:, None] * t[None, :]
        out[straight, :, 0] = p0[0] + run[straight] * np.cos(course[straight])[:, None]
        out[straight, :, 1] = p0[1] + run[straight] * np.sin(course[straight])[:, None]
        nom = ~straight
        if nom.any():
            e0 = np.array([p0[0] - fx, p0[1] - fy])
            e_len = float(np.hypot(*e0))
            s_pred = s0 + run[nom]
            px, py, _ = self._path_at(s_pred)
            close = self.fac[nom, None] * self.u * math.sin(self.psi_a) * t[None, :]
            keep = np.clip(1.0 - close / e_len, 0.0, 1.0) if e_len > 0 else np.zeros_like(close)
            out[nom, :, 0] = px + keep * e0[0]
            out[nom, :, 1] = py + keep * e0[1]
        return out, float(psi_f)

    # -- the decision -----------------------------------------------------------------
    def update_encounters(self, p0, v0, heading, ships, radius_m, known):
        """Start/end encounters (sticky types); returns the present classification."""
        enc, beta, alpha, tcpa, dcpa, rng = classify_states(p0, v0, heading, ships)
        s = ships
        vs = s[:, 3:4] * np.column_stack([np.cos(s[:, 2]), np.sin(s[:, 2])])
        rel = p0[None, :] - s[:, 0:2]
        at_cpa = rel + np.clip(tcpa, 0, None)[:, None] * (np.asarray(v0)[None, :] - vs)
        a, b = axes_for(self.dom, s[:, 3])
        e_cpa = elliptic_distance(to_ship_frame(at_cpa, 0.0, s[:, 2]), a + radius_m, b + radius_m)
        e_now = elliptic_distance(to_ship_frame(rel, 0.0, s[:, 2]), a + radius_m, b + radius_m)
        opening = np.sum(rel * (np.asarray(v0)[None, :] - vs), axis=1) > 0
        start = known & ~self.engaged & (
            ((tcpa >= 0) & (tcpa <= self.p.encounter_tcpa_s) & (e_cpa < self.p.encounter_margin))
            | (e_now < self.p.risk_margin))
        self.types = np.where(start, enc, self.types)
        self.engaged |= start
        done = ~known | (self.engaged & opening & (e_now > self.p.risk_margin))
        self.engaged &= ~done
        self.types = np.where(self.engaged, self.types, int(Encounter.NONE))
        return enc

    def decide(self, t_s, p0, v0, s0, radius_m, ships, ship_future=None):
        """Best behaviour at time ``t_s`` for barycentre ``p0``/``v0`` (m, m/s), path arc
        length ``s0``, formation radius ``radius_m`` and ship states ``ships`` (S, 4).

        ``ship_future`` (S, H, 4): the ships' states at ``t_s + t_h`` where their passage
        plan is known (scripted ships); NaN rows (or None) = straight-line prediction."""
        p0 = np.asarray(p0, float)
        v0 = np.asarray(v0, float)
        ships = np.asarray(ships, float).reshape(-1, 4)
        prm = self.p
        _, _, psi_f = self._path_at(s0)
        sp0 = float(np.hypot(*v0))
        heading = math.atan2(v0[1], v0[0]) if sp0 > 0.1 else psi_f
        v_cls = v0 if sp0 > 0.1 else self.u * np.array([math.cos(psi_f), math.sin(psi_f)])
        present = np.isfinite(ships[:, 0])
        safe = np.where(present[:, None], ships, 0.0)
        rng_now = np.hypot(safe[:, 0] - p0[0], safe[:, 1] - p0[1])
        known = present & (rng_now <= prm.sensor_range_m)
        self.update_encounters(p0, v_cls, heading, safe, radius_m, known)
        if not known.any():
            self.last = (0.0, 1.0)
            return Decision(t_s, 0.0, 1.0, math.nan, self.types.copy(), 0.0)
        idx = np.flatnonzero(known)
        sh = safe[idx]
        own, psi_f = self.predict_own(p0, s0)  # (K, H, 2)
        t = self.t_h
        vs = sh[:, 3:4] * np.column_stack([np.cos(sh[:, 2]), np.sin(sh[:, 2])])  # (S, 2)
        ship_pred = sh[:, None, 0:2] + vs[:, None, :] * t[None, :, None]  # (S, H, 2)
        ship_course = np.repeat(sh[:, 2:3], t.size, axis=1)  # (S, H)
        ship_speed = np.repeat(sh[:, 3:4], t.size, axis=1)
        vs_h = np.repeat(vs[:, None, :], t.size, axis=1)  # (S, H, 2)
        if ship_future is not None:
            fut = np.asarray(ship_future, float)[idx]
            plan = np.all(np.isfinite(fut), axis=(1, 2))
            ship_pred[plan] = fut[plan, :, 0:2]
            ship_course[plan] = fut[plan, :, 2]
            ship_speed[plan] = fut[plan, :, 3]
            vs_h[plan] = fut[plan, :, 3:4] * np.stack([np.cos(fut[plan, :, 2]),
                                                       np.sin(fut[plan, :, 2])], axis=-1)
        rel = own[:, None, :, :] - ship_pred[None, :, :, :]  # (K, S, H, 2)
        course = ship_course[None, :, :]
        c, s = np.cos(course), np.sin(course)
        lx = c * rel[..., 0] + s * rel[..., 1]
        ly = -s * rel[..., 0] + c * rel[..., 1]
        a_s, b_s = axes_for(self.dom[idx], sh[:, 3])
        a_h, b_h = axes_for(self.dom[idx], ship_speed.T)  # (H, S)
        a = (a_h.T + radius_m)[None, :, :]
        b = (b_h.T + radius_m)[None, :, :]
        e = np.maximum(np.hypot(lx / a, ly / b), 0.05)
        lam = prm.risk_margin
        own_v = np.diff(np.concatenate([p0[None, None, :].repeat(own.shape[0], 0), own], axis=1),
                        axis=1) / prm.horizon_step_s  # (K, H, 2)
        # a ship the planned path (nominal behaviour) would meet inside the risk margin
        # starts an encounter too (its type: the present sector classification)
        nominal = int(np.flatnonzero((self.chi == 0) & (self.fac == 1.0))[0])
        meets = np.min(e[nominal], axis=1) < lam  # (S,)
        new = meets & ~self.engaged[idx]
        for j in np.flatnonzero(new):
            # judged where the predicted tracks enter the encounter zone, not now
            h = int(np.argmax(e[nominal, j] < prm.encounter_margin))
            st = np.array([[ship_pred[j, h, 0], ship_pred[j, h, 1], ship_course[j, h],
                            ship_speed[j, h]]])
            v = own_v[nominal, h]
            enc_h = classify_states(own[nominal, h], v, math.atan2(v[1], v[0]), st)[0][0]
            self.types[idx[j]] = int(enc_h)
        self.engaged[idx[new]] = True
        types = self.types[idx]
        # Rule 9(b) in a narrow channel: keep out of the way of ships confined to it
        width = self.channel_width_m(p0, psi_f)
        narrow = width < prm.narrow_channel_m
        big = self.lengths[idx] >= RULE9_SHIP_LENGTH_M
        stand_on = np.isin(types, [int(Encounter.CROSSING_STAND_ON), int(Encounter.OVERTAKEN)])
        stand_on &= ~(narrow & big)
        t17 = np.maximum(prm.stand_on_min_s, lam * (b_s + radius_m) / max(self.u, 1e-6))
        tw = (prm.horizon_step_s / t) ** prm.risk_p  # (H,)
        counted = np.where(stand_on[:, None], t[None, :] <= t17[:, None], True)  # (S, H)
        risk = np.where(e < lam, (lam / e) ** prm.risk_q, 0.0) * tw[None, None, :] * counted[None]
        dv2 = np.sum((own_v[:, None, :, :] - vs_h[None, :, :, :]) ** 2, axis=-1)
        coll = prm.k_coll * (1.0 + dv2 / max(self.u, 1e-6) ** 2)
        cr = np.max(coll * risk, axis=2)  # (K, S)
        mu = self._violations(types, lx, ly, e, narrow, big)
        hazard = np.max(cr + prm.kappa * mu, axis=1)  # (K,)
        hazard = np.where(np.isfinite(hazard), hazard, 1e12)
        chi_n = self.chi / 90.0
        last_chi, last_p = self.last
        dchi = chi_n - last_chi / 90.0
        k_dchi = np.where(self.chi >= last_chi, prm.k_dchi_starboard, prm.k_dchi_port)
        need = radius_m + prm.ground_margin_m
        if self.ground_clear_m is not None:
            need = min(need, self.ground_clear_m)
        unsafe = self._unsafe(own, need) & (self.chi != 0)[:, None]  # the path itself is safe
        ground = np.max(np.where(unsafe, np.exp(-t / prm.ground_tau_s)[None, :], 0.0), axis=1)
        give_way = np.isin(types, [int(Encounter.HEAD_ON), int(Encounter.CROSSING_GIVE_WAY),
                                   int(Encounter.OVERTAKING)]).any()
        apparent = give_way & (np.abs(self.chi) > 0) & (np.abs(self.chi) < 30.0)
        cost = (hazard + prm.k_p * (1.0 - self.fac) + prm.k_chi * chi_n ** 2
                + prm.k_dp * np.abs(self.fac - last_p) + k_dchi * dchi ** 2
                + prm.k_ground * ground + prm.k_apparent * apparent)
        k = int(np.argmin(cost))
        chi_k, fac_k = float(self.chi[k]), float(self.fac[k])
        self.last = (chi_k, fac_k)
        hold = math.nan if chi_k == 0.0 else psi_f - math.radians(chi_k)
        return Decision(t_s, chi_k, fac_k, hold, self.types.copy(), float(cost[k]))

    def _violations(self, types, lx, ly, e, narrow, big):
        """mu (K, S): Rules 14, 15 and 9(a) broken by a behaviour (see module docstring)."""
        K, S, _ = e.shape
        h = np.argmin(e, axis=2)  # predicted CPA sample
        kk, ss = np.meshgrid(np.arange(K), np.arange(S), indexing="ij")
        x_c = lx[kk, ss, h]  # own ahead (> 0) of the ship's bow at the CPA
        y_c = ly[kk, ss, h]  # own on the ship's port (> 0) side
        close = e[kk, ss, h] < self.p.encounter_margin
        port_turn = (self.chi < 0)[:, None]
        head_on = types[None, :] == int(Encounter.HEAD_ON)
        # port to port: own passes on the ship's port side (y_c > 0)
        mu = head_on & ((close & (y_c < 0)) | port_turn)
        crossing = types[None, :] == int(Encounter.CROSSING_GIVE_WAY)
        mu |= crossing & close & (x_c > 0)
        # Rule 17(c): a stand-on vessel does not turn to port for a vessel on her port side
        mu |= (types[None, :] == int(Encounter.CROSSING_STAND_ON)) & port_turn
        if narrow:
            mu |= (big & (types != int(Encounter.NONE)))[None, :] & port_turn
        return mu.astype(float)
