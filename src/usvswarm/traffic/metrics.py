"""Ship metrics of a run: distances, collisions, near misses, encounters and compliance.

Pure functions of a :class:`usvswarm.sim.result.SimResult` carrying
``extras["traffic"]`` (:class:`usvswarm.traffic.record.TrafficRecord`), vectorised over
instants, ships and vehicles (chunks of instants bound the memory).

* ``min_ship_distance_m``: least distance from a ship's hull ellipse (L/2 x B/2) to a USV
  centre (0 inside);
* ``ship_collisions``: entries of a USV into a hull ellipse grown by the USV's radius
  (``collision_m / 2``, as for USV pairs), counted per (ship, vehicle);
* ``ship_near_misses``: entries of a USV into a ship domain (Fujii & Tanaka 1971 ellipse),
  per (ship, vehicle);
* ``ships``: per ship ``name``, ``min_distance_m``, ``encounters`` and ``compliant``.

Encounters (the swarm as one vessel: barycentre, its velocity, formation radius): one
starts when the predicted CPA of the barycentre falls inside ``encounter_margin`` domains
(grown by the formation radius) within the horizon, or the barycentre is inside
``risk_margin`` of it; it ends when the ship is opening and outside ``risk_margin``. Its
type is the one the swarm's COLREGs judged at its start (the decision log), else the sector
classification of the recorded barycentre at its start; ``cpa_m`` is the least hull-to-USV
distance during it (the swarm's own judgement, from its decision log, also makes an
encounter); ``first_action_s`` the first non-nominal COLREGs decision from two
decision intervals before its start to its end (None: no action). Compliant when no USV
touched the hull and: head-on passed port to port without a port turn (Rule 14); crossing
give-way not passing ahead of the ship (Rule 15); give-way types acted, unless no USV
entered the domain (Rules 8, 16); crossing stand-on without a port turn (Rule 17(c)).
"""

from __future__ import annotations

import numpy as np

from usvswarm.traffic.domain import axes_for, ellipse_distance, elliptic_distance, to_ship_frame
from usvswarm.traffic.encounter import Encounter, classify_states, cpa

_CHUNK = 2_000_000


def _hull_and_domain(pos, states, lengths, beams, dom_ab):
    """(T, S, N) hull distance (m) and domain elliptic distance, by chunks of instants."""
    T, N, _ = pos.shape
    S = states.shape[1]
    d_hull = np.empty((T, S, N))
    e_dom = np.empty((T, S, N))
    step = max(1, _CHUNK // max(1, S * N))
    for k0 in range(0, T, step):
        k1 = min(T, k0 + step)
        local = to_ship_frame(pos[k0:k1, None, :, :], states[k0:k1, :, None, 0:2],
                              states[k0:k1, :, None, 2])
        d_hull[k0:k1] = ellipse_distance(local, (lengths / 2)[None, :, None],
                                         (beams / 2)[None, :, None])
        a, b = axes_for(dom_ab, states[k0:k1, :, 3])
        e_dom[k0:k1] = elliptic_distance(local, a[..., None], b[..., None])
    absent = ~np.isfinite(states[:, :, 0])
    d_hull[absent] = np.inf
    e_dom[absent] = np.inf
    return d_hull, e_dom


def ship_distance_series(result):
    """Per instant and ship, (T, S) each, m: the least distance from the ship's hull ellipse
    to a USV centre (NaN while the ship is absent), and the extent of its domain beyond the
    hull abeam (``b - B/2``) and ahead (``a - L/2``), the scale the distance is read against.
    """
    rec = result.extras["traffic"]
    states = np.asarray(rec.states, float)
    d_hull, _ = _hull_and_domain(np.asarray(result.positions, float), states, rec.lengths_m,
                                 rec.beams_m, rec.domain_ab_m)
    d = d_hull.min(axis=2)
    d[~np.isfinite(states[:, :, 0])] = np.nan
    a, b = axes_for(rec.domain_ab_m, states[:, :, 3])
    return d, b - np.asarray(rec.beams_m) / 2, a - np.asarray(rec.lengths_m) / 2


def _entries(flags, axis=0) -> np.ndarray:
    """False -> True transitions along ``axis`` (a start in True counts)."""
    f = np.asarray(flags, bool)
    prev = np.concatenate([np.zeros_like(f[:1]), f[:-1]], axis=axis)
    return f & ~prev


def _segments(active):
    """(start, end) index pairs of the True runs of a 1-D bool array (end inclusive)."""
    a = np.concatenate([[False], active, [False]]).astype(np.int8)
    d = np.diff(a)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1))


def encounter_flags(t, centroid, radius, states, dom_ab, horizon_s, encounter_margin, risk_margin):
    """(T, S) encounter-active flags and (T, S) sector classification of the barycentre."""
    vel = np.gradient(centroid, t, axis=0) if len(t) > 1 else np.zeros_like(centroid)
    sp = np.hypot(vel[:, 0], vel[:, 1])
    heading = np.arctan2(vel[:, 1], vel[:, 0])
    safe = np.where(np.isfinite(states), states, 0.0)
    enc, _, _, tcpa, _, _ = classify_states(centroid, vel, heading, safe)
    vs = safe[..., 3:4] * np.stack([np.cos(safe[..., 2]), np.sin(safe[..., 2])], axis=-1)
    rel = centroid[:, None, :] - safe[..., 0:2]
    a, b = axes_for(dom_ab, safe[..., 3])
    a = a + radius[:, None]
    b = b + radius[:, None]
    at_cpa = rel + np.clip(tcpa, 0, None)[..., None] * (vel[:, None, :] - vs)
    e_cpa = elliptic_distance(to_ship_frame(at_cpa, 0.0, safe[..., 2]), a, b)
    e_now = elliptic_distance(to_ship_frame(rel, 0.0, safe[..., 2]), a, b)
    opening = np.sum(rel * (vel[:, None, :] - vs), axis=-1) > 0
    present = np.isfinite(states[..., 0])
    risk = present & (((tcpa >= 0) & (tcpa <= horizon_s) & (e_cpa < encounter_margin))
                      | (e_now < risk_margin))
    clear = ~present | (opening & (e_now > risk_margin))
    idx = np.arange(len(t))[:, None]
    last_risk = np.maximum.accumulate(np.where(risk, idx, -1), axis=0)
    last_clear = np.maximum.accumulate(np.where(clear & ~risk, idx, -1), axis=0)
    active = (last_risk >= 0) & (last_risk > last_clear)
    enc = np.where(sp[:, None] > 0.05, enc, int(Encounter.NONE))
    return active, enc, e_now


def traffic_metrics(result, collision_m: float = 2.0) -> dict:
    """The ship keys of ``metrics.json`` (see module docstring)."""
    rec = result.extras["traffic"]
    sec = rec.section
    horizon = getattr(sec, "encounter_tcpa_s", 450.0)
    enc_margin = getattr(sec, "encounter_margin", 2.0)
    risk_margin = getattr(sec, "risk_margin", 1.5)
    interval = getattr(sec, "decision_interval_s", 5.0)
    t = np.asarray(result.t, float)
    pos = np.asarray(result.positions, float)
    states = np.asarray(rec.states, float)
    S = states.shape[1]
    out = {"min_ship_distance_m": None, "ship_collisions": 0, "ship_near_misses": 0, "ships": []}
    if S == 0 or len(t) == 0:
        return out
    r_usv = 0.5 * float(collision_m)
    d_hull, e_dom = _hull_and_domain(pos, states, rec.lengths_m, rec.beams_m, rec.domain_ab_m)
    hit = d_hull < r_usv
    out["ship_collisions"] = int(np.count_nonzero(_entries(hit)))
    out["ship_near_misses"] = int(np.count_nonzero(_entries(e_dom < 1.0)))
    dmin_t = d_hull.min(axis=2)  # (T, S)
    finite = np.isfinite(dmin_t)
    out["min_ship_distance_m"] = float(dmin_t[finite].min()) if finite.any() else None
    cen = np.asarray(result.centroid, float)
    ok = np.all(np.isfinite(cen), axis=1)
    cen = np.where(ok[:, None], cen, np.nan_to_num(cen))
    radius = np.nanmax(np.hypot(pos[..., 0] - cen[:, None, 0], pos[..., 1] - cen[:, None, 1]),
                       axis=1) + r_usv
    active, enc, e_now = encounter_flags(t, cen, radius, states, rec.domain_ab_m, horizon,
                                         enc_margin, risk_margin)
    dec_t = np.asarray(rec.decision_t, float)
    dec_enc = np.asarray(rec.decision_encounters)
    if dec_t.size:  # encounters the swarm judged are encounters too
        k = np.clip(np.searchsorted(dec_t, t, side="right") - 1, 0, dec_t.size - 1)
        judged = (dec_enc[k] != int(Encounter.NONE)) & (t >= dec_t[0])[:, None]
        active |= judged
    acted = (np.asarray(rec.decision_offset_deg) != 0) | (np.asarray(rec.decision_speed_factor) != 1)
    for s in range(S):
        encounters = []
        for i0, i1 in _segments(active[:, s]):
            encounters.append(_encounter(s, i0, i1, t, cen, states, enc, d_hull, e_dom, hit, dec_t,
                                         acted, np.asarray(rec.decision_offset_deg), interval,
                                         enc_margin, rec.domain_ab_m, radius,
                                         np.asarray(rec.decision_encounters)))
        col = bool(hit[:, s].any())
        fin = np.isfinite(dmin_t[:, s])
        out["ships"].append({
            "name": rec.names[s],
            "length_m": float(rec.lengths_m[s]),
            "beam_m": float(rec.beams_m[s]),
            "min_distance_m": float(dmin_t[fin, s].min()) if fin.any() else None,
            "collisions": int(np.count_nonzero(_entries(hit[:, s]))),
            "near_misses": int(np.count_nonzero(_entries(e_dom[:, s] < 1.0))),
            "encounters": encounters,
            "compliant": bool(not col and all(e["compliant"] for e in encounters)),
        })
    return out


def _encounter(s, i0, i1, t, cen, states, enc, d_hull, e_dom, hit, dec_t, acted, offsets, interval,
               enc_margin, dom_ab, radius, dec_enc):
    kind = Encounter(int(enc[i0, s]))
    seg = slice(i0, i1 + 1)
    cpa_m = float(np.min(d_hull[seg, s]))
    cpa_m = cpa_m if np.isfinite(cpa_m) else None
    win = (dec_t >= t[i0] - 2 * interval) & (dec_t <= t[i1])
    judged = dec_enc[win, s] if dec_enc.size else np.zeros(0, int)
    judged = judged[judged != int(Encounter.NONE)]
    if judged.size:  # the type the swarm judged when it started (before it manoeuvred)
        kind = Encounter(int(judged[0]))
    first = dec_t[win & acted]
    first_action = float(first[0]) if first.size else None
    port_turn = bool(np.any(offsets[win] < 0))
    # barycentre at its closest approach, in the ship's frame (x ahead, y to port)
    st = states[seg, s]
    rel = cen[seg] - st[:, 0:2]
    dist = np.hypot(rel[:, 0], rel[:, 1])
    k = int(np.argmin(np.where(np.isfinite(dist), dist, np.inf)))
    local = to_ship_frame(rel[k], 0.0, st[k, 2])
    a, b = axes_for(dom_ab[s:s + 1], st[k:k + 1, 3])
    e_c = float(elliptic_distance(local, a[0] + radius[i0 + k], b[0] + radius[i0 + k]))
    close = bool(np.isfinite(e_c) and e_c < enc_margin)
    ok = not bool(hit[seg, s].any())
    entered = bool(np.any(e_dom[seg, s] < 1.0))
    if kind is Encounter.HEAD_ON:
        ok &= not (close and local[1] < 0) and not port_turn
    if kind is Encounter.CROSSING_GIVE_WAY:
        ok &= not (close and local[0] > 0)
    if kind.gives_way:
        ok &= first_action is not None or not entered
    if kind is Encounter.CROSSING_STAND_ON:
        ok &= not port_turn
    return {
        "type": kind.label,
        "start_s": float(t[i0]),
        "end_s": float(t[i1]),
        "cpa_m": cpa_m,
        "first_action_s": first_action,
        "compliant": bool(ok),
    }


__all__ = ["cpa", "encounter_flags", "ship_distance_series", "traffic_metrics"]
