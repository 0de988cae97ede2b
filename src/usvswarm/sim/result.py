"""SimResult: the recorded time series of one simulation (arrays, no I/O).

Shapes: T recorded samples, N vehicles.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class SimResult:
    """Recorded swarm trajectories and guidance signals.

    Attributes (SI units, map frame: x east, y north, metres):
        t: (T,) time, s.
        positions: (T, N, 2) vehicle positions, m.
        headings: (T, N) heading psi, rad (east = 0, counter-clockwise positive).
        speeds: (T, N) surge speed through the water, m/s (what the speed loop tracks).
        ground_velocity: (T, N, 2) velocity over ground, m/s.
        speed_ref: (T, N) reference speed, m/s.
        heading_ref: (T, N) reference heading, rad.
        centroid: (T, 2) swarm barycentre of active vehicles, m.
        vt_s: (T,) virtual-target arc length on the path, m.
        along_track_m: (T,) rho, barycentre along-track error in the VT's Serret-Frenet frame, m.
        cross_track_m: (T,) nu, barycentre cross-track error (left of path positive), m.
        active: (T, N) True while a vehicle responds (vehicle loss sets False).
        shore_active: (T, N) True where the shoreline term acts on a vehicle.
        arrived: the barycentre reached the path's end within the capture radius.
        path_length_m: length of the reference path, m.
        dt_s: integration step, s.
        extras: further named (T, ...) arrays (e.g. thrust).
        barrier_active: (T, N) True where the safety filter (``safety = "barrier"``) changed
            a vehicle's reference at some step since the previous record; None without it.
    """

    t: np.ndarray
    positions: np.ndarray
    headings: np.ndarray
    speeds: np.ndarray
    ground_velocity: np.ndarray
    speed_ref: np.ndarray
    heading_ref: np.ndarray
    centroid: np.ndarray
    vt_s: np.ndarray
    along_track_m: np.ndarray
    cross_track_m: np.ndarray
    active: np.ndarray
    shore_active: np.ndarray
    arrived: bool
    path_length_m: float
    dt_s: float
    extras: dict = field(default_factory=dict)
    barrier_active: np.ndarray | None = None

    @property
    def n_vehicles(self) -> int:
        return self.positions.shape[1]

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    def while_active(self, values) -> np.ndarray:
        """Float copy of a (T, N, ...) array with NaN where the vehicle no longer responds.

        The rule for control quantities (references, tracking errors): they exist only
        while a vehicle responds. Physical ones (positions) count lost vehicles too; see
        :mod:`usvswarm.metrics.series`.
        """
        out = np.array(values, float)
        out[~np.asarray(self.active, bool)] = np.nan
        return out

    def to_frame(self):
        """Long-format pandas DataFrame, one row per (t, vehicle): the trajectories.csv columns."""
        import pandas as pd

        T, N = self.headings.shape
        return pd.DataFrame(
            {
                "t": np.repeat(self.t, N),
                "vehicle": np.tile(np.arange(N), T),
                "x_m": self.positions[:, :, 0].ravel(),
                "y_m": self.positions[:, :, 1].ravel(),
                "heading_rad": self.headings.ravel(),
                "speed_mps": self.speeds.ravel(),
                "speed_ref_mps": self.speed_ref.ravel(),
                "heading_ref_rad": self.heading_ref.ravel(),
                "vx_ground_mps": self.ground_velocity[:, :, 0].ravel(),
                "vy_ground_mps": self.ground_velocity[:, :, 1].ravel(),
                "active": self.active.ravel(),
                "shore_active": self.shore_active.ravel(),
            }
        )

    def plot(self, grid=None, path=None, ax=None):
        """Tracks over the map with formations (delegates to :mod:`usvswarm.viz`).

        Draws only what the result carries (positions, barycentre); :mod:`usvswarm.viz`
        never imports :mod:`usvswarm.metrics`, which reads results: no import cycle.
        """
        from usvswarm.viz.tracks import plot_tracks

        return plot_tracks(self, grid=grid, path=path, ax=ax)
