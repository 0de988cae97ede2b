"""Online-layer run settings (numba-free): integration, noise, losses, initial formation.

Imports only the standard library. :mod:`usvswarm.sim.engine` reads :class:`SimConfig`;
:mod:`usvswarm.scenario` maps its ``[sim]`` and ``[initial]`` sections onto these.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

__all__ = ["Formation", "grid_side", "SimConfig", "MAX_VEHICLES", "MAX_STEPS", "MIN_DT_S", "MAX_EXTENT_M"]

#: Largest swarm a scenario may ask for. A bound on the input, not on the engine: 10^6 Otters
#: are ~0.1 GB of state and records per chunk, and the CLI says "too many" in one line instead
#: of numpy's "array is too big" (project choice, issue 10 item 4).
MAX_VEHICLES = 1_000_000
#: Largest number of fixed steps of one run (t_max_s / dt_s): 10^12 keeps the step index
#: times dt exact in float64 and far inside int64 (project choice, issue 10 item 4).
MAX_STEPS = 10**12
#: Finest fixed step, s: 0.1 ms, a thousandth of the default and a hundredth of a fast
#: (100 Hz) USV autopilot loop. A finer step changes no result a user can see and only
#: multiplies the run time: 1e-9 s would take 10^11 steps to cross a harbour in 100 s, which
#: no t_max_s bound catches, as the run goes on to arrival (project choice).
MIN_DT_S = 1.0e-4
#: Largest distance of the initial formation from the path start, m: 10 000 km, a quarter
#: of Earth's meridian; no local east-north map frame is larger (project choice).
MAX_EXTENT_M = 1.0e7


class Formation(enum.Enum):
    """Initial placement of the swarm (TOML ``initial.formation``)."""

    LINE_ABREAST = "line-abreast"  #: side by side across the path ("parallel" in the paper)
    COLUMN = "column"  #: one behind the other along the path
    GRID = "grid"  #: a square block (large swarms)


def grid_side(n: int) -> int:
    """Vehicles along each row of a ``GRID`` formation of ``n``: ceil(sqrt(n)), exactly
    (integer square root), so its longer side is this many (the last row may be short)."""
    return math.isqrt(n - 1) + 1


@dataclass(frozen=True)
class SimConfig:
    """Integration settings (defaults: the scenario's ``[sim]`` defaults, project choices).

    dt_s: fixed step, s (0.1 s: 10 steps per Otter time constant of 1 s).
    t_max_s: time limit, s (3600 s: one hour, longer than any built-in route). The recorder
        grows with the simulated time, not with this limit.
    record_dt_s: sampling of the result, s (0.5 s: the figures' resolution).
    gps_noise_m: standard deviation of the position noise the guidance sees, m (per axis;
        0 = the paper's exact positions).
    gps_noise_tau_s: correlation time of that noise, s: 0 = white (independent every step),
        > 0 = first-order Gauss-Markov (how GNSS errors behave: slow wander, not jitter).
    losses: ((vehicle, t_s), ...): vehicle stops responding at t_s (vehicle loss; none).
    threads: numba threads for swarms of ``THREADED_MIN_N`` vehicles or more (0 = numba's
        current setting, all cores by default; 1 = serial); smaller swarms always run on one
        thread. The numbers do not depend on it (no cross-thread sums).
    """

    dt_s: float = 0.1
    t_max_s: float = 3600.0
    record_dt_s: float = 0.5
    gps_noise_m: float = 0.0
    gps_noise_tau_s: float = 0.0
    losses: tuple = ()
    threads: int = 0
