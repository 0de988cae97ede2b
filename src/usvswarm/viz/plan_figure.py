"""The offline plan figure: map, safety zone, A* cells, waypoints, smooth path (paper Fig. 10)."""

from __future__ import annotations

import numpy as np

from usvswarm.errors import MapError
from usvswarm.viz.canvas import new_figure, outside_legend
from usvswarm.viz.maplayer import draw_map, zoom_to


# -- offline plan (paper Fig. 10) -----------------------------------------------------------
def plot_plan(grid, traversable, cells_xy, waypoints_xy, path, safety_m, start_xy, goal_xy,
              *, figsize=(9.0, 6.5), dpi: float = 100.0):
    """Map, safety zone, A* cell path, numbered waypoints and smooth path (cf. paper Fig. 10)."""
    trav = np.asarray(traversable, bool)
    if trav.shape != grid.shape:
        raise MapError(f"traversable mask shape {trav.shape} does not match map shape {grid.shape}")
    cells_xy = np.asarray(cells_xy, float).reshape(-1, 2)
    wps = np.asarray(waypoints_xy, float).reshape(-1, 2)
    start = np.asarray(start_xy, float).reshape(2)
    goal = np.asarray(goal_xy, float).reshape(2)

    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot()
    safety = ~trav & ~np.asarray(grid.land, bool)
    handles = draw_map(ax, grid, safety_mask=safety)
    pts = [cells_xy, wps, start[None], goal[None]]
    if len(cells_xy):
        ax.plot(cells_xy[:, 0], cells_xy[:, 1], "-", color="0.35", lw=0.8, marker=".", ms=2,
                label=f"A* cell path ({len(cells_xy)} cells)", zorder=3)
    if path is not None:
        ps = np.asarray(path.sample(600), float)
        pts.append(ps)
        ax.plot(ps[:, 0], ps[:, 1], "-", color="tab:blue", lw=1.8,
                label=f"smooth path (L = {float(path.length):.0f} m)", zorder=4)
    if len(wps):
        ax.plot(wps[:, 0], wps[:, 1], "D", color="tab:purple", ms=5, ls="none",
                label=f"waypoints ({len(wps)})", zorder=5)
        for i, (x, y) in enumerate(wps):
            ax.annotate(str(i), (x, y), xytext=(4, 4), textcoords="offset points", fontsize=8,
                        color="tab:purple", zorder=6)
    ax.plot(*start, "^", color="tab:green", ms=9, mec="k", ls="none", label="start", zorder=6)
    ax.plot(*goal, "*", color="tab:red", ms=12, mec="k", ls="none", label="goal", zorder=6)
    zoom_to(ax, np.concatenate(pts), grid, margin_frac=0.15,
            min_margin_m=max(2.0 * float(safety_m), 5 * grid.resolution_m))
    h, _ = ax.get_legend_handles_labels()
    outside_legend(ax, handles=h + handles)
    ax.set_title(f"Offline plan: constrained A* (safety {float(safety_m):g} m) and smoothed path\n"
                 f"(cf. paper Fig. 10) on {grid.name!r}", fontsize=10)
    return fig
