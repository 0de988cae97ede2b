"""Tracks over the map and zoomed formation panels of a run (paper Figs. 12 / 15).

Both draw only what a result carries (positions, barycentre, activity): a lost vehicle's
track ends where it stopped responding.
"""

from __future__ import annotations

import numpy as np

from usvswarm.viz.canvas import (
    LARGE_N,
    check_result,
    formation_colors,
    masked_positions,
    new_figure,
    order_around_centroid,
    outside_legend,
    time_stride,
    vehicle_colors,
)
from usvswarm.viz.maplayer import draw_map, label_map_axes, zoom_to


# -- online layer: tracks (paper Figs. 12 / 15) ---------------------------------------------
def plot_tracks(result, grid=None, path=None, ax=None, n_formations: int = 3,
                *, figsize=(8.5, 6.0), dpi: float = 100.0):
    """Vehicle tracks, reference path, formations and barycentre track (paper Figs. 12/15).

    Up to ``LARGE_N`` vehicles: one colour and legend entry per vehicle, formations as markers
    joined by a polygon. Above: thin transparent tracks coloured by a single colour map,
    formations as scatter, no per-vehicle legend.
    """
    import matplotlib
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Polygon

    T, N = check_result(result)
    n_formations = max(int(n_formations), 1)
    if ax is None:
        fig = new_figure(figsize, dpi)
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    if grid is not None:
        draw_map(ax, grid, legend=False)
    else:
        label_map_axes(ax)
    pos = masked_positions(result)
    t = np.asarray(result.t, float)
    large = N > LARGE_N
    idx = time_stride(T, 400 if large else 5000)
    if path is not None:
        ps = np.asarray(path.sample(800), float)
        ax.plot(ps[:, 0], ps[:, 1], "--", color="k", lw=1.2, label="reference path", zorder=3)
    if large:
        cmap = matplotlib.colormaps["viridis"]
        segs = pos[idx].transpose(1, 0, 2)
        lc = LineCollection(segs, linewidths=0.3, alpha=0.25, cmap=cmap, zorder=2)
        lc.set_array(np.arange(N, dtype=float))
        ax.add_collection(lc)
    else:
        colors = vehicle_colors(N)
        for i in range(N):
            ax.plot(pos[idx, i, 0], pos[idx, i, 1], "-", color=colors[i], lw=1.0,
                    label=f"USV {i + 1}", zorder=2)
    cen = np.asarray(result.centroid, float)
    ax.plot(cen[idx, 0], cen[idx, 1], "-", color="magenta", lw=1.6, label="barycentre",
            zorder=5)
    f_idx = np.unique(np.linspace(0, T - 1, n_formations).round().astype(int))
    fcols = formation_colors(len(f_idx))
    all_colors = None if large else np.array(vehicle_colors(N), dtype=object)
    for k, fi in enumerate(f_idx):
        ok = np.isfinite(pos[fi]).all(axis=1)
        pts = pos[fi][ok]
        label = f"formation t = {t[fi]:.0f} s"
        if len(pts) == 0:
            continue
        if large:
            ax.scatter(pts[:, 0], pts[:, 1], s=2, color=fcols[k], label=label, zorder=6,
                       linewidths=0)
        else:
            if len(pts) >= 3:
                ax.add_patch(Polygon(order_around_centroid(pts), closed=True, fill=False,
                                     edgecolor=fcols[k], lw=1.0, zorder=6))
            elif len(pts) == 2:
                ax.plot(pts[:, 0], pts[:, 1], "-", color=fcols[k], lw=1.0, zorder=6)
            ax.scatter(pts[:, 0], pts[:, 1], s=28, c=list(all_colors[ok]),
                       edgecolors=[fcols[k]], linewidths=1.2, label=label, zorder=7)
    zoom_to(ax, np.concatenate([pos[idx].reshape(-1, 2), cen[idx]]), grid)
    from usvswarm.viz.traffic_figures import draw_ships  # ships (usvswarm.traffic)

    draw_ships(ax, result, f_idx)
    outside_legend(ax, markerscale=1.0 if not large else 4.0)
    which = "Fig. 12 (3 USVs) / Fig. 15 (4 USVs)"
    style = " (thin tracks, colour = vehicle index)" if large else ""
    ax.set_title(f"Swarm tracks, N = {N}{style}\n(cf. paper {which})", fontsize=10)
    return fig


def plot_formations(result, grid=None, path=None, n_formations: int = 3, window_s: float = 60.0,
                    *, figsize=None, dpi: float = 100.0):
    """Zoomed panels on the initial, intermediate and final formation (paper Figs. 12/15).

    On a route kilometres long the formation is a few pixels in :func:`plot_tracks`; each
    panel here is centred on the barycentre at one instant, shows every vehicle's track over
    ``window_s`` seconds around it, the reference path, the formation polygon and a 2 eta
    scale, on the same metric scale in every panel.
    """
    from matplotlib.patches import Polygon

    T, N = check_result(result)
    pos = masked_positions(result)
    t = np.asarray(result.t, float)
    cen = np.asarray(result.centroid, float)
    f_idx = np.unique(np.linspace(0, T - 1, max(int(n_formations), 1)).round().astype(int))
    k = len(f_idx)
    fig = new_figure(figsize or (4.2 * k, 4.4), dpi)
    axes = fig.subplots(1, k, squeeze=False)[0]
    # one half-width for all panels: the largest formation radius, with a margin
    radii = [np.nanmax(np.linalg.norm(pos[fi] - cen[fi], axis=1)) for fi in f_idx]
    half = max(1.6 * max(radii) if np.isfinite(max(radii)) else 10.0, 15.0)
    colors = vehicle_colors(N) if N <= LARGE_N else None
    fcols = formation_colors(k)
    dt = float(np.median(np.diff(t))) if T > 1 else 1.0
    w = max(int(round(0.5 * window_s / dt)), 1) if dt > 0 else 1
    ps = np.asarray(path.sample(4000), float) if path is not None else None
    for j, (ax, fi) in enumerate(zip(axes, f_idx)):
        if grid is not None:
            draw_map(ax, grid, legend=False)
        else:
            label_map_axes(ax)
        if ps is not None:
            ax.plot(ps[:, 0], ps[:, 1], "--", color="k", lw=1.0, label="reference path")
        lo, hi = max(fi - w, 0), min(fi + w, T - 1) + 1
        for i in range(N):
            ax.plot(pos[lo:hi, i, 0], pos[lo:hi, i, 1], "-", lw=0.8 if colors else 0.3,
                    color=colors[i] if colors else "tab:blue", alpha=1.0 if colors else 0.4)
        ax.plot(cen[lo:hi, 0], cen[lo:hi, 1], "-", color="magenta", lw=1.4, label="barycentre")
        pts = pos[fi][np.isfinite(pos[fi]).all(axis=1)]
        if colors and len(pts) >= 3:
            ax.add_patch(Polygon(order_around_centroid(pts), closed=True, fill=False,
                                 edgecolor=fcols[j], lw=1.2))
        ax.scatter(pts[:, 0], pts[:, 1], s=36 if colors else 4,
                   c=colors if colors and len(pts) == N else "tab:blue",
                   edgecolors="k" if colors else "none", linewidths=0.6, zorder=6)
        from usvswarm.viz.traffic_figures import draw_ships  # ships (usvswarm.traffic)

        draw_ships(ax, result, [fi], tracks=True, label=False)
        ax.set_xlim(cen[fi, 0] - half, cen[fi, 0] + half)
        ax.set_ylim(cen[fi, 1] - half, cen[fi, 1] + half)
        ax.set_title(f"t = {t[fi]:.0f} s (tracks +/- {0.5 * window_s:.0f} s)", fontsize=9)
        if j > 0:
            ax.set_ylabel("")
    axes[0].legend(loc="upper left", fontsize=7)
    fig.suptitle(f"Formations, N = {N}: initial, intermediate, final (cf. paper Figs. 12/15)",
                 fontsize=10)
    return fig
