"""Static figures of a plan and of a simulated run (paper Figs. 10, 12-17 and checks).

Every function takes plain objects (a :class:`~usvswarm.maps.grid.GridMap`, a path with
``length`` / ``position(s)`` / ``sample(n)``, a :class:`~usvswarm.sim.result.SimResult`) and
returns a :class:`matplotlib.figure.Figure` drawn on the Agg canvas: no screen is needed and
the pyplot state machine is not touched, so nothing has to be closed to keep memory flat.
matplotlib is imported inside the functions (``import usvswarm`` stays fast).

Map figures use the map frame: x east, y north, metres, origin at the grid's SW corner.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from usvswarm.errors import MapError, UsvSwarmError
from usvswarm.fileio import atomic_target
from usvswarm.geometry import wrap_angle

#: Muted sand for land, light blue for water, pale orange for the safety zone (RGB 0-255).
LAND_RGB = (216, 200, 160)
WATER_RGB = (214, 234, 248)
SAFETY_RGB = (245, 196, 150)

#: Above this many vehicles, figures switch to thin/transparent tracks and scatter formations.
LARGE_N = 20

#: Published reference-speed bounds, m/s (paper Sec. 4, Fig. 13).
SPEED_MIN_MPS = 0.2
SPEED_MAX_MPS = 1.5


# -- figure plumbing ---------------------------------------------------------------------
def new_figure(figsize=(7.0, 6.0), dpi: float = 100.0):
    """A Figure on the Agg canvas, independent of pyplot (no screen, nothing to close)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def close_figure(fig) -> None:
    """Release a figure (also if it was created through pyplot)."""
    import sys

    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close(fig)
    fig.clear()


def save_figure(fig, path, dpi: float | None = None) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (temp file in the same folder + os.replace)."""
    path = Path(path)
    with atomic_target(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi if dpi is not None else "figure",
                    bbox_inches="tight", pad_inches=0.05)
    return path


# -- shared drawing helpers ---------------------------------------------------------------
def map_rgb(grid, safety_mask=None) -> np.ndarray:
    """(H, W, 3) uint8 image of the map: land sand, water light blue, safety zone orange."""
    land = np.asarray(grid.land, bool)
    img = np.empty(land.shape + (3,), np.uint8)
    img[...] = WATER_RGB
    img[land] = LAND_RGB
    if safety_mask is not None:
        img[np.asarray(safety_mask, bool) & ~land] = SAFETY_RGB
    return img


def draw_map(ax, grid, safety_mask=None, legend: bool = True, max_pixels: int | None = None):
    """Draw ``grid`` on ``ax`` in map metres (row 0 north) and label the axes.

    ``max_pixels``: decimate the image to at most this many pixels per side (animations:
    the map is redrawn every frame); the extent is unchanged.
    """
    from matplotlib.patches import Patch

    img = map_rgb(grid, safety_mask)
    if max_pixels is not None and max(img.shape[:2]) > max_pixels:
        stride = int(np.ceil(max(img.shape[:2]) / max_pixels))
        img = img[::stride, ::stride]
    ax.imshow(
        img,
        extent=grid.extent_m,
        origin="upper",
        interpolation="nearest",
        zorder=0,
    )
    label_map_axes(ax)
    add_attribution(ax, grid)
    handles = []
    if legend:
        handles = [
            Patch(facecolor=np.array(WATER_RGB) / 255, edgecolor="0.5", label="water"),
            Patch(facecolor=np.array(LAND_RGB) / 255, edgecolor="0.5", label="land"),
        ]
        if safety_mask is not None:
            handles.append(
                Patch(facecolor=np.array(SAFETY_RGB) / 255, edgecolor="0.5",
                      label="safety zone (not traversable)")
            )
    return handles


def label_map_axes(ax) -> None:
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="box")


def add_attribution(ax, grid) -> None:
    """Put the map's data attribution (e.g. OSM/ODbL) in the lower-right corner."""
    text = getattr(grid, "attribution", "") if grid is not None else ""
    if text:
        ax.text(
            0.995, 0.005, text, transform=ax.transAxes, ha="right", va="bottom", fontsize=6,
            color="0.2", zorder=10,
            bbox={"boxstyle": "square,pad=0.15", "facecolor": "white", "alpha": 0.7,
                  "edgecolor": "none"},
        )


def zoom_to(ax, points, grid=None, margin_frac: float = 0.08, min_margin_m: float = 10.0,
            min_aspect: float = 0.45):
    """Set limits to the bounding box of the finite ``points`` (..., 2) plus a margin (m).

    The shorter side is widened to at least ``min_aspect`` times the longer one (a long thin
    strip of track is unreadable); the window is clipped to the map's rectangle when ``grid``
    is given.
    """
    pts = np.asarray(points, float).reshape(-1, 2)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) == 0:
        return
    lo = pts.min(axis=0)
    hi = pts.max(axis=0)
    span = float(np.max(hi - lo))
    margin = max(margin_frac * span, min_margin_m)
    lo = lo - margin
    hi = hi + margin
    size = hi - lo
    want = np.maximum(size, min_aspect * size.max())
    lo = lo - (want - size) / 2
    hi = hi + (want - size) / 2
    if grid is not None:
        x0, x1, y0, y1 = grid.extent_m
        lo = np.maximum(lo, [x0, y0])
        hi = np.minimum(hi, [x1, y1])
        if np.any(hi <= lo):
            lo, hi = np.array([x0, y0]), np.array([x1, y1])
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])


def vehicle_colors(n: int):
    """Distinct colours for a few vehicles (blue, green, red, black first, as in the paper)."""
    import matplotlib

    base = ["tab:blue", "tab:green", "tab:red", "black", "tab:orange", "tab:purple",
            "tab:brown", "tab:pink", "tab:olive", "tab:cyan"]
    if n <= len(base):
        return base[:n]
    cmap = matplotlib.colormaps["tab20"]
    return [cmap(i % 20) for i in range(n)]


def _check_result(result) -> tuple[int, int]:
    pos = np.asarray(result.positions)
    if pos.ndim != 3 or pos.shape[2] != 2:
        raise UsvSwarmError(f"result.positions must have shape (T, N, 2), got {pos.shape}")
    if pos.shape[0] < 1 or pos.shape[1] < 1:
        raise UsvSwarmError(f"result has no samples or no vehicles: positions {pos.shape}")
    return pos.shape[0], pos.shape[1]


def masked_positions(result) -> np.ndarray:
    """(T, N, 2) positions with NaN where a vehicle is inactive (lost)."""
    pos = np.array(result.positions, float)
    act = np.asarray(result.active, bool)
    pos[~act] = np.nan
    return pos


def _masked(result, arr) -> np.ndarray:
    out = np.array(arr, float)
    out[~np.asarray(result.active, bool)] = np.nan
    return out


def time_stride(n_samples: int, max_samples: int) -> np.ndarray:
    """Indices of at most ``max_samples`` samples, evenly spread, always with the last one."""
    if n_samples <= max_samples:
        return np.arange(n_samples)
    return np.unique(np.linspace(0, n_samples - 1, max_samples).round().astype(int))


def pick_vehicles(n: int, k: int) -> np.ndarray:
    """``k`` vehicle indices spread over 0..n-1 (all of them if n <= k)."""
    if n <= k:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, k).round().astype(int))


def formation_colors(n: int):
    """Colours of the formation snapshots (start black, then red, orange...)."""
    import matplotlib

    base = ["black", "tab:red", "darkorange", "tab:brown", "tab:pink", "tab:gray"]
    if n <= len(base):
        return base[:n]
    return [matplotlib.colormaps["plasma"](x) for x in np.linspace(0.0, 0.85, n)]


def outside_legend(ax, **kw):
    """Legend to the right of the axes (never hides data)."""
    kw.setdefault("fontsize", 7)
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                     framealpha=0.9, **kw)


def _lines(ax, t, y, color="tab:blue", lw=0.4, alpha=0.25, cmap=None, label=None):
    """Draw the columns of ``y`` (T, N) against ``t`` as one LineCollection."""
    from matplotlib.collections import LineCollection

    segs = np.stack([np.broadcast_to(t[:, None], y.shape), y], axis=-1).transpose(1, 0, 2)
    if cmap is not None:
        lc = LineCollection(segs, linewidths=lw, alpha=alpha, cmap=cmap, label=label)
        lc.set_array(np.arange(y.shape[1], dtype=float))
    else:
        lc = LineCollection(segs, linewidths=lw, alpha=alpha, colors=color, label=label)
    ax.add_collection(lc)
    ax.autoscale_view()
    return lc


def _nanstat(fn, a, axis: int = 1):
    """``fn`` (nanmin, nanmedian...) along ``axis`` without All-NaN warnings (NaN there)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return fn(a, axis=axis)


def _order_around_centroid(pts: np.ndarray) -> np.ndarray:
    """Vehicles sorted by angle about their centroid: a simple polygon through all of them."""
    c = pts.mean(axis=0)
    ang = np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0])
    return pts[np.argsort(ang)]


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

    T, N = _check_result(result)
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
                ax.add_patch(Polygon(_order_around_centroid(pts), closed=True, fill=False,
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

    T, N = _check_result(result)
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
            ax.add_patch(Polygon(_order_around_centroid(pts), closed=True, fill=False,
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


# -- reference speeds (paper Figs. 13 / 16) -------------------------------------------------
def plot_speed_refs(result, speed_min_mps: float = SPEED_MIN_MPS,
                    speed_max_mps: float = SPEED_MAX_MPS, *, figsize=(7.5, 4.0),
                    dpi: float = 100.0):
    """Reference speed ||x_i'|| of each vehicle vs time with the [0.2, 1.5] m/s bounds."""
    import matplotlib

    T, N = _check_result(result)
    t = np.asarray(result.t, float)
    v = _masked(result, result.speed_ref)
    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot()
    if N > LARGE_N:
        idx = time_stride(T, 1000)
        _lines(ax, t[idx], v[idx], cmap=matplotlib.colormaps["viridis"], lw=0.3, alpha=0.15)
        med = _nanstat(np.nanmedian, v[idx])
        ax.plot(t[idx], med, color="k", lw=1.2, label=f"median over {N} vehicles")
    else:
        for i, c in enumerate(vehicle_colors(N)):
            ax.plot(t, v[:, i], color=c, lw=0.9, label=f"USV {i + 1}")
    ax.axhline(speed_min_mps, color="tab:red", ls="--", lw=1.0,
               label=f"bounds [{speed_min_mps:g}, {speed_max_mps:g}] m/s")
    ax.axhline(speed_max_mps, color="tab:red", ls="--", lw=1.0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("reference speed (m/s)")
    ax.set_ylim(0.0, max(speed_max_mps * 1.15, float(np.nanmax(v)) * 1.05
                         if np.isfinite(v).any() else speed_max_mps * 1.15))
    ax.set_xlim(t[0], t[-1] if t[-1] > t[0] else t[0] + 1.0)
    ax.legend(loc="upper right", fontsize=7, ncol=2 if N > 6 else 1)
    ax.set_title(f"Reference speed per vehicle, N = {N} (cf. paper Fig. 13 / Fig. 16)",
                 fontsize=10)
    return fig


# -- speed and heading tracking (paper Figs. 14 / 17) ---------------------------------------
wrap_pi = wrap_angle  #: angle(s) wrapped to [-pi, pi) (usvswarm.geometry)


def unwrap_pair(actual, reference):
    """Unwrap ``actual`` along axis 0; put ``reference`` on the same branch (rad).

    The reference is drawn as ``actual + wrap(reference - actual)``, so the plotted gap is
    the true tracking error and neither curve jumps by 360 deg.
    """
    act = np.asarray(actual, float)
    ref = np.asarray(reference, float)
    good = np.isfinite(act)
    act_u = np.full(act.shape, np.nan)
    if good.any():
        act_u[good] = np.unwrap(act[good])
    return act_u, act_u + wrap_pi(ref - act_u)


def plot_tracking(result, max_vehicles: int = 4, *, figsize=None, dpi: float = 100.0):
    """Actual vs reference surge speed and heading per vehicle (paper Figs. 14/17).

    All vehicles up to ``max_vehicles``; otherwise ``max_vehicles`` spread over the swarm,
    as the title says. Actual in blue, reference in red, as in the paper.
    """
    T, N = _check_result(result)
    vis = pick_vehicles(N, max(int(max_vehicles), 1))
    t = np.asarray(result.t, float)
    u = _masked(result, result.speeds)
    u_ref = _masked(result, result.speed_ref)
    psi = _masked(result, result.headings)
    psi_ref = _masked(result, result.heading_ref)
    rows = len(vis)
    fig = new_figure(figsize or (9.0, 1.0 + 1.7 * rows), dpi)
    axes = fig.subplots(rows, 2, sharex=True, squeeze=False)
    for r, i in enumerate(vis):
        a_u, a_psi = axes[r]
        a_u.plot(t, u[:, i], color="tab:blue", lw=0.9, label="actual")
        a_u.plot(t, u_ref[:, i], color="tab:red", lw=0.8, alpha=0.8, label="reference")
        a_u.set_ylabel(f"u_{i + 1} (m/s)")
        act, ref = unwrap_pair(psi[:, i], psi_ref[:, i])
        a_psi.plot(t, np.degrees(act), color="tab:blue", lw=0.9, label="actual")
        a_psi.plot(t, np.degrees(ref), color="tab:red", lw=0.8, alpha=0.8, label="reference")
        a_psi.set_ylabel(f"psi_{i + 1} (deg)")
        if r == 0:
            a_u.legend(loc="upper right", fontsize=7)
            a_u.set_title("surge speed", fontsize=9)
            a_psi.set_title("heading (unwrapped)", fontsize=9)
    for a in axes[-1]:
        a.set_xlabel("time (s)")
    if N > len(vis):
        shown = ", ".join(str(i + 1) for i in vis)
        sub = f"showing {len(vis)} of N = {N} vehicles (USV {shown})"
    else:
        sub = f"N = {N}"
    fig.suptitle(f"Speed and heading tracking, {sub} (cf. paper Fig. 14 / Fig. 17)",
                 fontsize=10)
    return fig


# -- separation (collision-free claim) ------------------------------------------------------
def separation_series(result, max_samples: int = 1000):
    """Per-sample minimum pairwise separation and per-vehicle nearest-neighbour distances.

    Returns ``(idx, min_sep_m (S,), nn_m (S, N))`` for the sampled indices ``idx``, computed
    by :func:`usvswarm.metrics.pair_distance_stats` (the numbers of ``metrics.json``: lost
    vehicles still count as obstacles); NaN where fewer than two vehicles.
    """
    from usvswarm.metrics import pair_distance_stats

    T, N = _check_result(result)
    idx = time_stride(T, max_samples)
    min_sep, nn = pair_distance_stats(np.asarray(result.positions, float)[idx])
    min_sep = np.where(np.isfinite(min_sep), min_sep, np.nan)
    nn = np.where(np.isfinite(nn), nn, np.nan)
    return idx, min_sep, nn


def plot_separation(result, eta_m: float, collision_m: float, *, figsize=None,
                    dpi: float = 100.0):
    """Minimum pairwise separation vs time with 2 eta and the collision distance drawn.

    For more than ``LARGE_N`` vehicles a second panel shows the distribution of each
    vehicle's smallest nearest-neighbour distance over the run.
    """
    T, N = _check_result(result)
    t = np.asarray(result.t, float)
    large = N > LARGE_N
    fig = new_figure(figsize or ((11.0, 4.0) if large else (7.5, 4.0)), dpi)
    axes = fig.subplots(1, 2 if large else 1, squeeze=False)[0]
    ax = axes[0]
    idx, min_sep, nn = separation_series(result)
    if N < 2 or not np.isfinite(min_sep).any():
        ax.text(0.5, 0.5, "fewer than two active vehicles: no separation", ha="center",
                va="center", transform=ax.transAxes)
    else:
        ax.plot(t[idx], min_sep, color="tab:blue", lw=1.0, label="min pairwise separation")
        top = float(np.nanmax(min_sep))
        if N > 2:
            med = _nanstat(np.nanmedian, nn)
            top = max(top, float(np.nanmax(med)))
            ax.plot(t[idx], med, color="tab:green", lw=0.9,
                    label="median nearest-neighbour distance")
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
        worst = np.where(np.isfinite(nn), nn, np.inf).min(axis=0)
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


# -- shore clearance ------------------------------------------------------------------------
def shore_clearance(result, grid, idx=None) -> np.ndarray:
    """(T, N) distance (m) of every vehicle to the nearest land cell centre (NaN if inactive).

    With ``idx`` (sample indices) only those rows, shape (len(idx), N). One vectorised
    ``grid.clearance_at_xy`` call over all samples.
    """
    T, N = _check_result(result)
    idx = np.arange(T) if idx is None else np.asarray(idx, int)
    pos = np.asarray(result.positions, float)[idx]
    d = np.asarray(grid.clearance_at_xy(pos[..., 0].ravel(), pos[..., 1].ravel()), float)
    d = d.reshape(len(idx), N)
    d[~np.asarray(result.active, bool)[idx]] = np.nan
    return d


def plot_shore_clearance(result, grid, eta_m: float = 3.0, *, figsize=(7.5, 4.0),
                         dpi: float = 100.0):
    """Each vehicle's distance to land over time, with the shore-term range 5 eta drawn."""
    import matplotlib

    T, N = _check_result(result)
    idx = time_stride(T, 1000 if N > LARGE_N else 5000)
    t = np.asarray(result.t, float)[idx]
    d = shore_clearance(result, grid, idx)
    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot()
    finite = np.isfinite(d)
    if not finite.any():
        ax.text(0.5, 0.5, "no land on the map (clearance infinite)", ha="center", va="center",
                transform=ax.transAxes)
    elif N > LARGE_N:
        _lines(ax, t, d, cmap=matplotlib.colormaps["viridis"], lw=0.3, alpha=0.15)
        ax.plot(t, _nanstat(np.nanmin, d), color="tab:red", lw=1.0,
                label="minimum over vehicles")
        ax.plot(t, _nanstat(np.nanmedian, d), color="k", lw=1.0, label="median")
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


# -- path-following errors (Eq. 8) -----------------------------------------------------------
def plot_cross_track(result, *, figsize=(7.5, 4.5), dpi: float = 100.0):
    """Barycentre cross-track error nu and along-track error rho vs time (Eq. 8 errors)."""
    t = np.asarray(result.t, float)
    nu = np.asarray(result.cross_track_m, float)
    rho = np.asarray(result.along_track_m, float)
    fig = new_figure(figsize, dpi)
    a_nu, a_rho = fig.subplots(2, 1, sharex=True)
    a_nu.plot(t, nu, color="tab:blue", lw=1.0, label="nu (left of path positive)")
    a_nu.axhline(0.0, color="0.5", lw=0.6)
    a_nu.set_ylabel("cross-track nu (m)")
    a_nu.legend(loc="upper right", fontsize=7)
    a_rho.plot(t, rho, color="tab:green", lw=1.0, label="rho (along the path tangent)")
    a_rho.axhline(0.0, color="0.5", lw=0.6)
    a_rho.set_ylabel("along-track rho (m)")
    a_rho.set_xlabel("time (s)")
    a_rho.legend(loc="upper right", fontsize=7)
    final = f"final |nu| = {abs(nu[-1]):.2f} m" if len(nu) and np.isfinite(nu[-1]) else ""
    a_nu.set_title(f"Barycentre path-following errors in the VT frame (Eq. 8) {final}",
                   fontsize=10)
    return fig


# -- everything for a run folder --------------------------------------------------------------
def make_run_figures(result, grid, path, metrics, out_dir, eta_m: float = 3.0,
                     collision_m: float = 2.0, *, dpi: float = 110.0) -> dict[str, Path]:
    """Write tracks, formations, speed_refs, tracking, separation, shore_clearance, cross_track.

    Files go to ``out_dir/figures/<name>.png``; each figure is closed after saving. Speed
    bounds are taken from ``metrics["speed_min_mps"]`` / ``["speed_max_mps"]`` when present.
    Returns ``{name: path}`` in that order.
    """
    metrics = metrics or {}
    vmin = float(metrics.get("speed_min_mps", SPEED_MIN_MPS))
    vmax = float(metrics.get("speed_max_mps", SPEED_MAX_MPS))
    fig_dir = Path(out_dir) / "figures"
    makers = {
        "tracks": lambda: plot_tracks(result, grid=grid, path=path, dpi=dpi),
        "formations": lambda: plot_formations(result, grid=grid, path=path, dpi=dpi),
        "speed_refs": lambda: plot_speed_refs(result, vmin, vmax, dpi=dpi),
        "tracking": lambda: plot_tracking(result, dpi=dpi),
        "separation": lambda: plot_separation(result, eta_m, collision_m, dpi=dpi),
        "shore_clearance": lambda: plot_shore_clearance(result, grid, eta_m, dpi=dpi),
        "cross_track": lambda: plot_cross_track(result, dpi=dpi),
    }
    out: dict[str, Path] = {}
    for name, make in makers.items():
        if name == "shore_clearance" and grid is None:
            continue
        fig = make()
        try:
            out[name] = save_figure(fig, fig_dir / f"{name}.png")
        finally:
            close_figure(fig)
    from usvswarm.viz.traffic_figures import make_traffic_figures  # ships (usvswarm.traffic)

    out.update(make_traffic_figures(result, metrics, fig_dir, dpi=dpi))
    return out
