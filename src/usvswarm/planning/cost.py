"""Cost model of the constrained A* (issue #2): safety mask, 8-connected moves, travel time.

* Traversable cells are water cells whose centre is at least ``safety_m`` from the nearest
  land cell centre (``GridMap.clearance_m``, an exact EDT); cells off the map are not
  traversable.
* Moves are 8-connected; a diagonal move only needs its two end cells traversable. A move
  is ``res`` or ``res * sqrt(2)`` metres long.
* Without current the cost is the length (m). With a current ``c = (east, north)`` m/s and a
  speed through water ``V`` the cost is the travel time ``length / Vg`` (s) with the ground
  speed of the current triangle along the move's unit direction ``d`` (map frame: row - 1 is
  north, col + 1 is east)::

      Vg = c.d + sqrt(V**2 - |c|**2 + (c.d)**2)

  and the move is impossible where the root is imaginary or ``Vg <= 0``.
"""

from __future__ import annotations

import math

import numpy as np

from usvswarm.errors import PlanningError
from usvswarm.params.guidance import USV_SPEED_MAX_MPS
from usvswarm.params.planning import SAFETY_M_DEFAULT

__all__ = [
    "MOVES_RC",
    "move_directions_en",
    "move_lengths_m",
    "traversable_mask",
    "ground_speed",
    "move_costs",
]

#: The 8 moves as (d_row, d_col): E, NE, N, NW, W, SW, S, SE (counter-clockwise from east).
MOVES_RC = np.array(
    [[0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1], [1, 0], [1, 1]], dtype=np.int64
)


def move_directions_en() -> np.ndarray:
    """(8, 2) unit directions (east, north) of :data:`MOVES_RC` in the map frame."""
    d = np.column_stack([MOVES_RC[:, 1], -MOVES_RC[:, 0]]).astype(float)
    return d / np.hypot(d[:, 0], d[:, 1])[:, None]


def move_lengths_m(resolution_m: float) -> np.ndarray:
    """(8,) lengths (m) of the moves of :data:`MOVES_RC`: ``res`` or ``res * sqrt(2)``."""
    diag = (MOVES_RC[:, 0] != 0) & (MOVES_RC[:, 1] != 0)
    return np.where(diag, resolution_m * math.sqrt(2.0), resolution_m * 1.0)


def traversable_mask(grid, safety_m: float = SAFETY_M_DEFAULT) -> np.ndarray:
    """(H, W) bool: water cells with ``clearance_m >= safety_m`` (the A* safety circle).

    >>> import numpy as np
    >>> from usvswarm.maps.grid import GridMap
    >>> land = np.zeros((1, 6), bool); land[0, 0] = True
    >>> traversable_mask(GridMap(land, 1.0), safety_m=2.0).astype(int).tolist()
    [[0, 0, 1, 1, 1, 1]]
    """
    safety = float(safety_m)
    if not math.isfinite(safety) or safety < 0:
        raise PlanningError(f"safety distance must be a finite number >= 0 m, got {safety_m!r}")
    return (~grid.land) & (grid.clearance_m >= safety)


def check_speed(speed_mps) -> float:
    """Validate the USV speed through water (m/s) and return it as a float."""
    if speed_mps is None:
        raise PlanningError("a current was given but no USV speed through water (speed_mps=None)")
    v = float(speed_mps)
    if not (math.isfinite(v) and 0 < v <= USV_SPEED_MAX_MPS):
        raise PlanningError(f"USV speed through water must be > 0 and <= {USV_SPEED_MAX_MPS:g} m/s, "
                            f"got {speed_mps!r}")
    return v


def check_current(current_en) -> np.ndarray:
    """Validate a uniform current (east, north) m/s and return it as a (2,) float array."""
    c = np.asarray(current_en, dtype=float)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise PlanningError(
            f"current must be two finite numbers (east, north) in m/s, got {current_en!r}"
        )
    return c


def ground_speed(dir_unit, current_en, speed_mps) -> np.ndarray:
    """Ground speed (m/s) along unit direction(s) ``dir_unit`` (..., 2) (current triangle).

    ``Vg = c.d + sqrt(V^2 - |c|^2 + (c.d)^2)``; ``nan`` where the root is imaginary or
    ``Vg <= 0`` (the move cannot be made). ``current_en`` is (2,) or broadcastable to
    ``dir_unit``.

    >>> float(ground_speed([1.0, 0.0], [0.5, 0.0], 1.0))
    1.5
    >>> float(ground_speed([0.0, 1.0], [0.6, 0.0], 1.0))
    0.8
    """
    d = np.asarray(dir_unit, dtype=float)
    c = np.asarray(current_en, dtype=float)
    v = float(speed_mps)
    cd = np.sum(c * d, axis=-1)
    disc = v * v - np.sum(c * c, axis=-1) + cd * cd
    with np.errstate(invalid="ignore"):
        vg = cd + np.sqrt(np.where(disc >= 0, disc, np.nan))
    return np.where(vg > 0, vg, np.nan)


def move_costs(resolution_m: float, current_en=None, speed_mps=None) -> np.ndarray:
    """(8,) cost of each move of :data:`MOVES_RC` for a uniform current.

    Length (m) without current; ``length / Vg`` (s) with one; ``inf`` for impossible moves.
    """
    lengths = move_lengths_m(resolution_m)
    if current_en is None:
        return lengths
    vg = ground_speed(move_directions_en(), check_current(current_en), check_speed(speed_mps))
    with np.errstate(invalid="ignore"):
        return np.where(np.isfinite(vg), lengths / vg, np.inf)
