"""usvswarm.viz: figures (paper Figs. 10, 12-17), the HTML run report and animations.

matplotlib is imported only inside the functions, on the Agg canvas (no screen needed), so
importing this package is cheap. viz draws and never imports :mod:`usvswarm.metrics`: the
separation and shore figures take the series that metrics derives.
"""

from usvswarm.viz.animate import animate
from usvswarm.viz.canvas import save_figure
from usvswarm.viz.plan_figure import plot_plan
from usvswarm.viz.report import write_report
from usvswarm.viz.run_figures import make_run_figures
from usvswarm.viz.safety import plot_separation, plot_shore_clearance
from usvswarm.viz.timeseries import plot_cross_track, plot_speed_refs, plot_tracking
from usvswarm.viz.tracks import plot_formations, plot_tracks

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
