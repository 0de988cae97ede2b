"""Safety figures: inter-vehicle separation and shore clearance over a run.

They draw the series :mod:`usvswarm.metrics` derives (``separation_series``,
``shore_distance_series``: every vehicle counts, lost ones included) and compute nothing
themselves; :mod:`usvswarm.viz` never imports :mod:`usvswarm.metrics`.
"""

from __future__ import annotations

import numpy as np

from usvswarm.errors import UsvSwarmError
from usvswarm.viz.canvas import LARGE_N, draw_lines, new_figure, vehicle_colors


def _require(series, attr: str, what: str, maker: str):
    if not hasattr(series, attr):
        raise UsvSwarmError(f"{what} draws a usvswarm.metrics series, got "
                            f"{type(series).__name__}; compute it with usvswarm.metrics.{maker}")


def plot_separation(separation, eta_m: float, collision_m: float, *, figsize=None,
                    dpi: float = 100.0):
    """Minimum pairwise separation vs time with 2 eta and the collision distance drawn.

    ``separation``: a :class:`usvswarm.metrics.SeparationSeries`. For more than ``LARGE_N``
    vehicles a second panel shows the distribution of each vehicle's smallest
    nearest-neighbour distance over the run.
    """
    _require(separation, "min_m", "plot_separation", "separation_series(result)")
    N = separation.n_vehicles
    t = np.asarray(separation.t_s, float)
    min_sep = np.asarray(separation.min_m, float)
    large = N > LARGE_N
    fig = new_figure(figsize or ((11.0, 4.0) if large else (7.5, 4.0)), dpi)
    axes = fig.subplots(1, 2 if large else 1, squeeze=False)[0]
    ax = axes[0]
    if N < 2 or not np.isfinite(min_sep).any():
        ax.text(0.5, 0.5, "fewer than two active vehicles: no separation", ha="center",
                va="center", transform=ax.transAxes)
    else:
        top = float(np.nanmax(min_sep))
        if N > 2:  # drawn first and wider: where every vehicle's nearest neighbour is as
            # far (a small symmetric swarm) the min line runs on it and both stay visible
            med = np.asarray(separation.median_nn_m, float)
            top = max(top, float(np.nanmax(med)))
            ax.plot(t, med, color="tab:green", lw=3.0, alpha=0.45,
                    label="median nearest-neighbour distance")
        ax.plot(t, min_sep, color="tab:blue", lw=1.0, label="min pairwise separation")
        ax.set_ylim(0.0, max(top * 1.1, 2.2 * eta_m))
    ax.axhline(2.0 * eta_m, color="tab:orange", ls="--", lw=1.0,
               label=f"2 eta = {2 * eta_m:g} m (repulsion limit)")
    ax.axhline(collision_m, color="tab:red", ls="-", lw=1.0,
               label=f"collision distance {collision_m:g} m")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance (m)")
    ax.legend(loc="best", fontsize=7)
    ax.set_title(f"Inter-vehicle separation, N = {N} (collision-free claim, Sec. 4)",
                 fontsize=10)
    if large:
        ax2 = axes[1]
        worst = np.asarray(separation.per_vehicle_min_nn_m, float)
        worst = worst[np.isfinite(worst)]
        if len(worst):
            ax2.hist(worst, bins=min(60, max(10, len(worst) // 15)), color="tab:blue",
                     alpha=0.8, label="per-vehicle minimum over the run")
        ax2.axvline(2.0 * eta_m, color="tab:orange", ls="--", lw=1.0, label="2 eta")
        ax2.axvline(collision_m, color="tab:red", lw=1.0, label="collision distance")
        ax2.set_xlabel("nearest-neighbour distance (m)")
        ax2.set_ylabel("vehicles (count)")
        ax2.legend(loc="upper right", fontsize=7)
        ax2.set_title("Per-vehicle nearest-neighbour distance", fontsize=10)
    return fig


def plot_shore_clearance(shore, eta_m: float = 3.0, *, figsize=(7.5, 4.0), dpi: float = 100.0):
    """Each vehicle's distance to land over time, with the shore-term range 5 eta drawn.

    ``shore``: a :class:`usvswarm.metrics.ShoreSeries`.
    """
    import matplotlib

    _require(shore, "distance_m", "plot_shore_clearance",
             "shore_distance_series(result, grid)")
    N = shore.n_vehicles
    t = np.asarray(shore.t_s, float)
    d = np.asarray(shore.distance_m, float)
    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot()
    if not np.isfinite(d).any():
        ax.text(0.5, 0.5, "no land on the map (clearance infinite)", ha="center", va="center",
                transform=ax.transAxes)
    elif N > LARGE_N:
        draw_lines(ax, t, d, cmap=matplotlib.colormaps["viridis"], lw=0.3, alpha=0.15)
        ax.plot(t, shore.min_m, color="tab:red", lw=1.0, label="minimum over vehicles")
        ax.plot(t, shore.median_m, color="k", lw=1.0, label="median")
    else:
        for i, c in enumerate(vehicle_colors(N)):
            ax.plot(t, d[:, i], color=c, lw=0.9, label=f"USV {i + 1}")
    ax.axhline(5.0 * eta_m, color="tab:orange", ls="--", lw=1.0,
               label=f"shore-term range 5 eta = {5 * eta_m:g} m")
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("distance to nearest land cell (m)")
    ax.legend(loc="best" if N <= LARGE_N else "upper right", fontsize=7,
              ncol=2 if 6 < N <= LARGE_N else 1)
    ax.set_title(f"Shore clearance, N = {N} (no shore collision claim, Sec. 4)", fontsize=10)
    return fig
