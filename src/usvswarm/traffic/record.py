"""The traffic part of a run's record (``SimResult.extras["traffic"]``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class TrafficRecord:
    """Ships at the recorded instants and the swarm's COLREGs decisions.

    names (S,); lengths_m, beams_m (S,); domain_ab_m (S, 4) domain semi-axes under way and at rest, m
    (:func:`usvswarm.traffic.domain.domain_table`);
    states (T, S, 4): x_m, y_m, course_rad (map frame), speed_mps at ``SimResult.t``, NaN
    where a ship is absent; colregs: the swarm applied the rules; decision_* (D,): time,
    course offset (deg, + starboard), speed factor of every decision, and the encounter
    types (D, S) (:class:`usvswarm.traffic.encounter.Encounter` values); section: the
    :class:`usvswarm.params.traffic.TrafficSection` of the run.
    """

    names: list
    lengths_m: np.ndarray
    beams_m: np.ndarray
    domain_ab_m: np.ndarray
    states: np.ndarray
    colregs: bool
    decision_t: np.ndarray
    decision_offset_deg: np.ndarray
    decision_speed_factor: np.ndarray
    decision_encounters: np.ndarray
    section: object = None

    @property
    def n_ships(self) -> int:
        return len(self.names)

    def to_frame(self, t: np.ndarray):
        """Long-format DataFrame of ``ships.csv``: t, ship, x_m, y_m, course_rad, speed_mps."""
        import pandas as pd

        T, S, _ = self.states.shape
        st = self.states.reshape(T * S, 4)
        keep = np.isfinite(st[:, 0])
        return pd.DataFrame({
            "t": np.repeat(np.asarray(t, float), S)[keep],
            "ship": np.tile(np.asarray(self.names, object), T)[keep],
            "x_m": st[keep, 0],
            "y_m": st[keep, 1],
            "course_rad": st[keep, 2],
            "speed_mps": st[keep, 3],
        })
