"""usvswarm.guidance: online layer, virtual-target path following + swarm aggregation.

Singh et al. (2020) Eqs. (8)-(18) as whole-swarm numba kernels; the decisions on the
paper's pitfalls are documented in the modules: ``virtual_target`` (Eqs. 8-12),
``interaction`` (pair terms, Eqs. 13-18), ``shore``, ``step`` (the whole step, references,
threads), ``cell_list`` and ``verlet`` (neighbour searches); ``fronts`` holds the validated
Python fronts and ``swarm`` re-exports the old import path. Parameters (numba-free):
:mod:`usvswarm.params.guidance`.

The numba kernel called by the simulation loop every step (callable from ``njit`` code)::

    (s_dot, rho, nu, psi_star, speed_ref, heading_ref, shore_active, arrived) = guidance_step(
        positions,     # float64 (N, 2)  x, y (m), map frame
        velocities,    # float64 (N, 2)  measured ground velocities (m/s)
        headings,      # float64 (N,)    current headings (rad), kept where |v_i| ~ 0
        active,        # bool    (N,)    False = lost vehicle (not steered, still an obstacle)
        s_m,           # float           VT arc length s (m); the caller integrates s += s_dot dt
        path_ds_m,     # float           PathTable.ds_m (actual spacing: L = (K - 1) ds)
        path_x, path_y, path_psi,   # float64 (K,) PathTable.x, .y, .psi (unwrapped rad)
        land_index,    # int64 (2, H, W) GridMap.nearest_land_index; (2,1,1) of -1 = no shore
        resolution_m,  # float           GridMap.resolution_m
        current_en,    # float64 (M, 2)  current (m/s), M = 1 (uniform) or N (per vehicle)
        vt_params,     # float64 (7,)    VirtualTargetParams.as_array()
        swarm_params,  # float64 (12,)   SwarmParams.as_array()
    )
    # s_dot (m/s), rho, nu (m, barycentre errors, Eq. 8), psi_star (rad, Eq. 10): floats
    # speed_ref (N,) m/s in [speed_min, speed_max] (0 for inactive vehicles)
    # heading_ref (N,) rad in (-pi, pi] (inactive: the current heading)
    # shore_active (N,) bool; arrived: bool (path end reached, u^g = 0: stop the run)

``land_lookup(grid)`` builds ``(land_index, resolution_m)``; ``guidance(...)`` is the
validated Python front returning a :class:`GuidanceOutput`. ``guidance_step_neighbours``
takes one more argument, the Verlet-list state from ``neighbour_state(n)``, and returns it
as a ninth result (the caller passes it to the next step; the engine does).
"""

# The public names are listed once, in usvswarm.guidance.swarm (the old import path).
from usvswarm.guidance import swarm as _swarm
from usvswarm.guidance.swarm import *  # noqa: F403
from usvswarm.guidance.virtual_target import path_point, virtual_target, vt_guidance

__all__ = [*_swarm.__all__, "path_point", "virtual_target", "vt_guidance"]
