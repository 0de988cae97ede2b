"""Static figures of a plan and of a simulated run (paper Figs. 10, 12-17 and checks).

This module gathers the public names of the figure modules (``usvswarm.viz.figures`` is what
the pipeline, the CLI and the README use):

* :mod:`~usvswarm.viz.canvas`: Agg figures, one-pass PNG writing, colours, shared helpers;
* :mod:`~usvswarm.viz.maplayer`: the shared map image and map axes;
* :mod:`~usvswarm.viz.plan_figure`: the offline plan (Fig. 10);
* :mod:`~usvswarm.viz.tracks`: tracks and formations (Figs. 12 / 15);
* :mod:`~usvswarm.viz.timeseries`: reference speeds, tracking, path-following errors
  (Figs. 13 / 16, 14 / 17, Eq. 8);
* :mod:`~usvswarm.viz.safety`: separation and shore clearance, drawn from the series of
  :mod:`usvswarm.metrics` (viz never imports metrics);
* :mod:`~usvswarm.viz.run_figures`: every figure of a run folder.

Every function takes plain objects (a :class:`~usvswarm.maps.grid.GridMap`, a path with
``length`` / ``position(s)`` / ``sample(n)``, a :class:`~usvswarm.sim.result.SimResult`, a
metrics series) and returns a :class:`matplotlib.figure.Figure` on the Agg canvas. Map
figures use the map frame: x east, y north, metres, origin at the grid's SW corner.
"""

from __future__ import annotations

from usvswarm.viz.canvas import (
    LARGE_N,
    SPEED_MAX_MPS,
    SPEED_MIN_MPS,
    check_result,
    close_figure,
    formation_colors,
    masked_positions,
    new_figure,
    outside_legend,
    pick_vehicles,
    save_figure,
    time_stride,
    vehicle_colors,
)
from usvswarm.viz.maplayer import (
    LAND_RGB,
    SAFETY_RGB,
    WATER_RGB,
    add_attribution,
    draw_map,
    label_map_axes,
    map_image,
    map_rgb,
    zoom_to,
)
from usvswarm.viz.plan_figure import plot_plan
from usvswarm.viz.run_figures import RUN_FIGURES, figure_samples, make_run_figures
from usvswarm.viz.safety import plot_separation, plot_shore_clearance
from usvswarm.viz.timeseries import (
    plot_cross_track,
    plot_speed_refs,
    plot_tracking,
    unwrap_pair,
    wrap_pi,
)
from usvswarm.viz.tracks import plot_formations, plot_tracks

__all__ = [
    "LAND_RGB",
    "LARGE_N",
    "RUN_FIGURES",
    "SAFETY_RGB",
    "SPEED_MAX_MPS",
    "SPEED_MIN_MPS",
    "WATER_RGB",
    "add_attribution",
    "check_result",
    "close_figure",
    "draw_map",
    "figure_samples",
    "formation_colors",
    "label_map_axes",
    "make_run_figures",
    "map_image",
    "map_rgb",
    "masked_positions",
    "new_figure",
    "outside_legend",
    "pick_vehicles",
    "plot_cross_track",
    "plot_formations",
    "plot_plan",
    "plot_separation",
    "plot_shore_clearance",
    "plot_speed_refs",
    "plot_tracking",
    "plot_tracks",
    "save_figure",
    "time_stride",
    "unwrap_pair",
    "vehicle_colors",
    "wrap_pi",
    "zoom_to",
]
