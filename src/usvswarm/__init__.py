"""usvswarm: guidance and navigation of a swarm of unmanned surface vehicles in a real harbour.

Implements the double-layered hybrid framework of Singh et al. (2020), J. Mar. Sci. Eng.
8(9), 624: an offline layer (constrained A* on a land/water map with safety distance and
sea currents, waypoints, smooth reference path) and an online layer (virtual-target path
following of the swarm barycentre, Gazi-Passino swarm aggregation with collision and shore
avoidance, dynamic vehicle models with speed/heading controllers).

Heavy modules are imported lazily: ``import usvswarm`` stays fast.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_LAZY = {
    "GridMap": "usvswarm.maps.grid",
    "GeoReference": "usvswarm.maps.grid",
    "portsmouth": "usvswarm.maps.coastline",
    "map_from_bbox": "usvswarm.maps.coastline",
    "load_map": "usvswarm.maps.io",
    "save_map": "usvswarm.maps.io",
    "plan_route": "usvswarm.planning.astar",
    "astar": "usvswarm.planning.astar",
    "traversable_mask": "usvswarm.planning.cost",
    "prune_waypoints": "usvswarm.planning.waypoints",
    "PolynomialPath": "usvswarm.planning.paths",
    "SplinePath": "usvswarm.planning.paths",
    "smooth_path": "usvswarm.planning.paths",
    "make_plan": "usvswarm.pipeline",
    "plan_scenario": "usvswarm.pipeline",
    "run_scenario": "usvswarm.pipeline",
    "simulate_scenario": "usvswarm.pipeline",
    "Scenario": "usvswarm.scenario",
    "load_scenario": "usvswarm.scenario",
    "simulate": "usvswarm.sim.engine",
    "SimResult": "usvswarm.sim.result",
    "compute_metrics": "usvswarm.metrics",
    "export_run": "usvswarm.export",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'usvswarm' has no attribute {name!r}")
