"""All figures of a run folder, written as PNGs (``figures/<name>.png``)."""

from __future__ import annotations

from pathlib import Path

from usvswarm.errors import UsvSwarmError
from usvswarm.viz.canvas import LARGE_N, SPEED_MAX_MPS, SPEED_MIN_MPS, close_figure, save_figure
from usvswarm.viz.safety import plot_separation, plot_shore_clearance
from usvswarm.viz.timeseries import plot_cross_track, plot_speed_refs, plot_tracking
from usvswarm.viz.tracks import plot_formations, plot_tracks

#: The run figures in the order they are written (shore_clearance only with a map).
RUN_FIGURES = ("tracks", "formations", "speed_refs", "tracking", "separation",
               "shore_clearance", "cross_track")


def figure_samples(n_vehicles: int) -> dict[str, int]:
    """How many instants the separation and shore figures can show for a swarm of that size
    (the ``max_samples`` to give the metrics series they draw)."""
    return {"separation": 1000, "shore_clearance": 1000 if n_vehicles > LARGE_N else 5000}


def make_run_figures(result, grid, path, metrics, out_dir, eta_m: float = 3.0,
                     collision_m: float = 2.0, *, separation=None, shore=None,
                     dpi: float = 110.0, only=None) -> dict[str, Path]:
    """Write tracks, formations, speed_refs, tracking, separation, shore_clearance, cross_track.

    ``separation`` and ``shore`` are the series of :mod:`usvswarm.metrics`
    (``separation_series``, ``shore_distance_series`` with the ``max_samples`` of
    :func:`figure_samples`), computed by the caller: viz draws, metrics derives. Files go to
    ``out_dir/figures/<name>.png``; each figure is released after saving. Speed bounds are
    taken from ``metrics["speed_min_mps"]`` / ``["speed_max_mps"]`` when present. Returns
    ``{name: path}`` in that order; ``only`` (names of :data:`RUN_FIGURES`) writes those.
    """
    wanted = RUN_FIGURES if only is None else tuple(only)
    unknown = sorted(set(wanted) - set(RUN_FIGURES))
    if unknown:
        raise UsvSwarmError(f"unknown run figure(s) {unknown}; known: {', '.join(RUN_FIGURES)}")
    needs_sep = "separation" in wanted
    needs_shore = "shore_clearance" in wanted and grid is not None
    if (needs_sep and separation is None) or (needs_shore and shore is None):
        raise UsvSwarmError(
            "make_run_figures needs separation= (usvswarm.metrics.separation_series) and, "
            "with a map, shore= (usvswarm.metrics.shore_distance_series)")
    metrics = metrics or {}
    vmin = float(metrics.get("speed_min_mps", SPEED_MIN_MPS))
    vmax = float(metrics.get("speed_max_mps", SPEED_MAX_MPS))
    fig_dir = Path(out_dir) / "figures"
    makers = {
        "tracks": lambda: plot_tracks(result, grid=grid, path=path, dpi=dpi),
        "formations": lambda: plot_formations(result, grid=grid, path=path, dpi=dpi),
        "speed_refs": lambda: plot_speed_refs(result, vmin, vmax, dpi=dpi),
        "tracking": lambda: plot_tracking(result, dpi=dpi),
        "separation": lambda: plot_separation(separation, eta_m, collision_m, dpi=dpi),
        "shore_clearance": lambda: plot_shore_clearance(shore, eta_m, dpi=dpi),
        "cross_track": lambda: plot_cross_track(result, dpi=dpi),
    }
    out: dict[str, Path] = {}
    for name in RUN_FIGURES:
        if name not in wanted or (name == "shore_clearance" and grid is None):
            continue
        fig = makers[name]()
        try:
            out[name] = save_figure(fig, fig_dir / f"{name}.png")
        finally:
            close_figure(fig)
    if "tracks" in wanted:  # ships (usvswarm.traffic): distance to each ship, encounters
        from usvswarm.viz.traffic_figures import make_traffic_figures

        out.update(make_traffic_figures(result, metrics, fig_dir, dpi=dpi))
    return out
