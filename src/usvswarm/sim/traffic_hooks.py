"""What the engine needs from traffic, between its chunks (no numba here).

With ships in a run and ``colregs`` on, the engine runs in chunks of the decision interval:
before each chunk :meth:`TrafficHook.vt_array` takes the SB-MPC decision for the swarm as
one vessel (barycentre, its ground velocity, formation radius) and returns the virtual
target's parameter array with the speed factor applied to u* and, for a course offset, the
held course in ``VT_COURSE`` (Eq. (12): ``u^g = P u*
[cos, sin](psi_f - chi)`` instead of ``u* [cos, sin](psi*)``); :meth:`ships_chunk` gives the
ships' states at every step of the chunk for the per-vehicle domain repulsion. With
``colregs`` off the ships are only recorded (the paper's law).
"""

from __future__ import annotations

import numpy as np

from usvswarm.params.guidance import VT_COURSE, VT_PSI_A, VT_SPEED


class TrafficHook:
    """Ships and COLREGs decisions for one simulation (see module docstring)."""

    def __init__(self, traffic, section, table, grid, vt_array, dt_s, vehicle_radius_m=1.0):
        from usvswarm.traffic.domain import domain_table

        self.traffic = traffic
        self.section = section
        self.dt = float(dt_s)
        self.enabled = bool(section.colregs) and len(traffic) > 0
        self.domain = domain_table(traffic.lengths_m, traffic.beams_m,
                                   section.domain_length_factor, section.domain_beam_factor)
        self.gain = float(section.repulsion_gain)
        self.vehicle_radius_m = float(vehicle_radius_m)
        self.chunk_steps = max(1, int(round(section.decision_interval_s / self.dt)))
        self.decisions = []
        self.mpc = None
        if self.enabled:
            from usvswarm.traffic.sbmpc import SbMpc

            clearance = None
            need = None
            if grid is not None and np.any(grid.land):
                clearance = grid.clearance_m
                path_clear = float(np.min(grid.clearance_at_xy(table.x, table.y)))
                need = max(0.8 * path_clear, grid.resolution_m)
            res = grid.resolution_m if grid is not None else 1.0
            self.mpc = SbMpc(section, traffic.lengths_m, traffic.beams_m, table.s, table.x,
                             table.y, table.psi, clearance, res, float(vt_array[VT_SPEED]),
                             float(vt_array[VT_PSI_A]), ground_clear_m=need)

    def ships_chunk(self, k0: int, m: int) -> np.ndarray:
        """(m, S, 4) ship states at steps k0..k0+m-1 for the kernel (S = 0 when ignored)."""
        if not self.enabled:
            return np.zeros((1, 0, 4))
        t = (k0 + np.arange(m)) * self.dt
        return np.ascontiguousarray(self.traffic.states(t))

    def kernel_ships(self, k0: int, m: int) -> tuple:
        """The engine kernel's ``traf`` tuple for steps k0..k0+m-1: (ship states (m, S, 4),
        domains (S, 4), repulsion gain (1,)); S = 0 when the ships are ignored."""
        return (self.ships_chunk(k0, m), self.domain, np.array([self.gain]))

    def vt_array(self, base: np.ndarray, k: int, state: np.ndarray, s_vt: float,
                 loss_t: np.ndarray, current_en: np.ndarray) -> np.ndarray:
        """The VT parameter array for the next chunk (the SB-MPC decision at step ``k``)."""
        if not self.enabled:
            return base
        t = k * self.dt
        act = t < loss_t
        if not act.any():
            return base
        pos = state[act, 0:2]
        psi, u, v = state[act, 2], state[act, 3], state[act, 4]
        vel = np.column_stack([u * np.cos(psi) - v * np.sin(psi) + current_en[0],
                               u * np.sin(psi) + v * np.cos(psi) + current_en[1]])
        p0 = pos.mean(axis=0)
        v0 = vel.mean(axis=0)
        radius = float(np.max(np.hypot(*(pos - p0).T))) + self.vehicle_radius_m
        ships = self.traffic.states(np.array([t]))[0]
        future = self.traffic.states(t + self.mpc.t_h).transpose(1, 0, 2)  # (S, H, 4)
        planned = np.array([getattr(s, "planned", True) for s in self.traffic.ships], bool)
        future[~planned] = np.nan  # AIS ships: straight-line predictions
        d = self.mpc.decide(t, p0, v0, s_vt, radius, ships, future)
        self.decisions.append(d)
        out = base.copy()
        out[VT_SPEED] = base[VT_SPEED] * d.speed_factor
        out[VT_COURSE] = d.course_rad
        return out

    def record(self, t_rec: np.ndarray):
        """The run's traffic record (``SimResult.extras["traffic"]``)."""
        from usvswarm.traffic.record import TrafficRecord

        dec = self.decisions
        n_s = len(self.traffic)
        return TrafficRecord(
            names=self.traffic.names,
            lengths_m=self.traffic.lengths_m,
            beams_m=self.traffic.beams_m,
            domain_ab_m=self.domain.copy(),
            states=self.traffic.states(t_rec),
            colregs=self.enabled,
            decision_t=np.array([x.t_s for x in dec], float),
            decision_offset_deg=np.array([x.offset_deg for x in dec], float),
            decision_speed_factor=np.array([x.speed_factor for x in dec], float),
            decision_encounters=(np.array([x.encounters for x in dec], int).reshape(len(dec), n_s)
                                 if dec else np.zeros((0, n_s), int)),
            section=self.section,
        )

