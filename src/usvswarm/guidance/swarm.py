"""Swarm aggregation, collision and shore terms and the guidance step: the old import path.

The code lives in modules named after what they hold (issue 9):

* :mod:`usvswarm.params.guidance` -- ``SwarmParams``, ``NeighbourMethod`` (numba-free);
* :mod:`usvswarm.guidance.interaction` -- pair terms g of Eqs. (14), (17), (18), the exact
  all-pairs sum and the saturation (16), with the decisions on the paper's pitfalls;
* :mod:`usvswarm.guidance.cell_list` -- the cell-list neighbour search;
* :mod:`usvswarm.guidance.verlet` -- the Verlet list reused across steps (rebuild and
  fall-back rules);
* :mod:`usvswarm.guidance.shore` -- the shore term;
* :mod:`usvswarm.guidance.step` -- the whole guidance step and the choice of search;
* :mod:`usvswarm.guidance.fronts` -- the validated Python fronts.

This module re-exports their public names so ``usvswarm.guidance.swarm.X`` keeps working.
"""

from __future__ import annotations

from usvswarm.guidance.cell_list import (
    interaction_sum_cell_list,
    interaction_sum_cell_list_parallel,
)
from usvswarm.guidance.fronts import (
    GuidanceOutput,
    VerletList,
    guidance,
    interaction_sum,
    land_lookup,
    saturate,
    shore_repulsion,
    swarm_velocity,
)
from usvswarm.guidance.interaction import (
    GOLDEN_ANGLE_RAD,
    interaction_sum_all_pairs,
    saturate_kernel,
)
from usvswarm.guidance.shore import nearest_land_point, shore_kernel
from usvswarm.guidance.step import (
    guidance_step,
    guidance_step_neighbours,
    interaction_sum_kernel,
    interaction_sum_neighbours,
    resolve_method,
)
from usvswarm.guidance.verlet import neighbour_state
from usvswarm.params.guidance import (
    SW_ALPHA,
    SW_BETA,
    SW_CELL_LIST_ABOVE_N,
    SW_EPS,
    SW_ETA,
    SW_KSAT,
    SW_METHOD,
    SW_NPARAMS,
    SW_PAIR_FLOOR,
    SW_SHORE_GAIN,
    SW_SKIN,
    SW_SPEED_MAX,
    SW_SPEED_MIN,
    SW_VISIBILITY,
    GuidanceError,
    NeighbourMethod,
    SwarmParams,
    VirtualTargetParams,
)

__all__ = [
    "GOLDEN_ANGLE_RAD",
    "SW_ALPHA",
    "SW_BETA",
    "SW_CELL_LIST_ABOVE_N",
    "SW_EPS",
    "SW_ETA",
    "SW_KSAT",
    "SW_METHOD",
    "SW_NPARAMS",
    "SW_PAIR_FLOOR",
    "SW_SHORE_GAIN",
    "SW_SKIN",
    "SW_SPEED_MAX",
    "SW_SPEED_MIN",
    "SW_VISIBILITY",
    "GuidanceError",
    "GuidanceOutput",
    "NeighbourMethod",
    "SwarmParams",
    "VerletList",
    "VirtualTargetParams",
    "guidance",
    "guidance_step",
    "guidance_step_neighbours",
    "interaction_sum",
    "interaction_sum_all_pairs",
    "interaction_sum_cell_list",
    "interaction_sum_cell_list_parallel",
    "interaction_sum_kernel",
    "interaction_sum_neighbours",
    "land_lookup",
    "nearest_land_point",
    "neighbour_state",
    "resolve_method",
    "saturate",
    "saturate_kernel",
    "shore_kernel",
    "shore_repulsion",
    "swarm_velocity",
]
