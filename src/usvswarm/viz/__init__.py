"""usvswarm.viz: figures (paper Figs. 10, 12-17), the HTML run report and animations.

matplotlib is imported only inside the functions, on the Agg canvas (no screen needed), so
importing this package is cheap.
"""

from usvswarm.viz.animate import animate
from usvswarm.viz.figures import (
    make_run_figures,
    plot_cross_track,
    plot_formations,
    plot_plan,
    plot_separation,
    plot_shore_clearance,
    plot_speed_refs,
    plot_tracking,
    plot_tracks,
    save_figure,
)
from usvswarm.viz.report import write_report

__all__ = [
    "animate",
    "make_run_figures",
    "plot_cross_track",
    "plot_plan",
    "plot_separation",
    "plot_shore_clearance",
    "plot_speed_refs",
    "plot_tracking",
    "plot_formations",
    "plot_tracks",
    "save_figure",
    "write_report",
]
