"""Animation of a run over the map: GIF (Pillow) or MP4 (ffmpeg, when installed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from usvswarm.errors import ExportError
from usvswarm.fileio import atomic_target
from usvswarm.viz.canvas import LARGE_N, masked_positions, new_figure, time_stride, vehicle_colors
from usvswarm.viz.maplayer import draw_map, label_map_axes, zoom_to


def _writer(suffix: str, fps: float):
    from matplotlib import animation

    if suffix == ".gif":
        return animation.PillowWriter(fps=fps)
    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise ExportError(
                "cannot write an .mp4 animation: ffmpeg is not installed (use a .gif path)"
            )
        return animation.FFMpegWriter(fps=fps, codec="libx264",
                                      extra_args=["-pix_fmt", "yuv420p"])
    raise ExportError(f"unsupported animation format {suffix!r}: use .gif or .mp4")


def _fit_figure_to_window(fig, ax, width_in: float) -> None:
    """Give the figure the map window's aspect (fixed margins in inches, no layout engine)."""
    left, right, bottom, top = 0.75, 0.15, 0.5, 0.35  # margins, inches
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    aspect = (y1 - y0) / (x1 - x0) if x1 > x0 else 1.0
    ax_w = max(width_in - left - right, 1.0)
    ax_h = float(np.clip(ax_w * aspect, 0.4 * ax_w, 1.6 * ax_w))
    height = ax_h + bottom + top
    fig.set_size_inches(width_in, height)
    ax.set_position((left / width_in, bottom / height, ax_w / width_in, ax_h / height))


def animate(result, grid, path, out_path, fps: float = 10, max_frames: int = 300, *,
            dpi: float = 80.0, figsize=(6.0, 6.0), trail_s: float = 60.0) -> Path:
    """Animate the swarm over the map and write a GIF (or MP4 if ffmpeg exists); atomic.

    At most ``max_frames`` frames, evenly decimated in time (last sample included). Each
    frame shows the vehicles, the barycentre, the virtual target on the path (``vt_s``) and,
    for up to ``LARGE_N`` vehicles, a ``trail_s`` seconds trail per vehicle; larger swarms are
    drawn as small dots. ``figsize[0]`` is the width (inches); the height follows the aspect of
    the map window. Returns the written path.
    """
    from matplotlib.animation import FuncAnimation

    out_path = Path(out_path)
    suffix = out_path.suffix.lower()
    if not (np.isfinite(fps) and fps > 0):
        raise ExportError(f"fps must be a positive number, got {fps!r}")
    if int(max_frames) < 1:
        raise ExportError(f"max_frames must be >= 1, got {max_frames!r}")
    writer = _writer(suffix, fps)

    pos = masked_positions(result)
    T, N = pos.shape[:2]
    if T < 1 or N < 1:
        raise ExportError(f"nothing to animate: positions shape {pos.shape}")
    t = np.asarray(result.t, float)
    cen = np.asarray(result.centroid, float)
    frames = time_stride(T, int(max_frames))
    large = N > LARGE_N

    fig = new_figure(figsize, dpi)
    fig.set_layout_engine("none")
    ax = fig.add_axes((0.1, 0.1, 0.8, 0.8))
    if grid is not None:
        draw_map(ax, grid, legend=False, max_pixels=int(2 * figsize[0] * dpi))
    else:
        label_map_axes(ax)
    if path is not None:
        ps = np.asarray(path.sample(600), float)
        ax.plot(ps[:, 0], ps[:, 1], "--", color="k", lw=1.0, label="reference path")
    ax.plot(cen[:, 0], cen[:, 1], "-", color="magenta", lw=0.6, alpha=0.4)
    zoom_to(ax, np.concatenate([pos.reshape(-1, 2), cen]), grid)
    _fit_figure_to_window(fig, ax, float(figsize[0]))

    if large:
        dots = ax.scatter(pos[0, :, 0], pos[0, :, 1], s=3, color="tab:blue", linewidths=0,
                          label=f"{N} vehicles")
    else:
        dots = ax.scatter(pos[0, :, 0], pos[0, :, 1], s=30, c=vehicle_colors(N),
                          edgecolors="k", linewidths=0.5, zorder=5, label="vehicles")
    trails = []
    if not large:
        trails = [ax.plot([], [], "-", color=c, lw=1.0)[0] for c in vehicle_colors(N)]
    from usvswarm.viz.traffic_figures import ShipLayer  # ships (usvswarm.traffic)

    ships = ShipLayer(ax, result)
    (bary,) = ax.plot([], [], "o", color="magenta", mec="k", ms=6, label="barycentre", zorder=6)
    (vt,) = ax.plot([], [], "x", color="k", ms=8, mew=2, label="virtual target", zorder=6)
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9,
                    bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"})
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(f"Swarm of {N} USVs following the reference path", fontsize=10)
    vt_s = np.asarray(result.vt_s, float)
    dt_rec = float(np.median(np.diff(t))) if T > 1 else 1.0
    n_trail = max(int(round(trail_s / dt_rec)), 1) if dt_rec > 0 else 1

    def update(k):
        ti = frames[k]
        dots.set_offsets(pos[ti])
        for i, ln in enumerate(trails):
            lo = max(ti - n_trail, 0)
            ln.set_data(pos[lo : ti + 1, i, 0], pos[lo : ti + 1, i, 1])
        bary.set_data([cen[ti, 0]], [cen[ti, 1]])
        if path is not None and np.isfinite(vt_s[ti]):
            p = np.asarray(path.position(vt_s[ti]), float).reshape(2)
            vt.set_data([p[0]], [p[1]])
        clock.set_text(f"t = {t[ti]:.1f} s")
        return [dots, bary, vt, clock, *trails, *ships.update(ti)]

    try:
        if suffix == ".gif":
            _save_gif_blitted(fig, update, len(frames), out_path, fps, dpi)
        else:
            anim = FuncAnimation(fig, update, frames=len(frames), blit=False, repeat=False)
            with atomic_target(out_path) as tmp:
                anim.save(tmp, writer=writer, dpi=dpi)
    finally:
        fig.clear()
    return out_path


def _save_gif_blitted(fig, update, n_frames: int, out_path: Path, fps: float, dpi: float) -> None:
    """Draw the static background once, then only the moving artists per frame (blitting);
    frames go to Pillow as one animated GIF. ~10x faster than redrawing the map each frame."""
    from PIL import Image

    fig.set_dpi(dpi)
    moving = update(0)
    for a in moving:
        a.set_animated(True)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in range(n_frames):
        moving = update(k)
        canvas.restore_region(background)
        for a in moving:
            (a.axes or fig).draw_artist(a)
        rgb = np.asarray(canvas.buffer_rgba())[..., :3]
        images.append(Image.fromarray(rgb).convert("P", palette=Image.Palette.ADAPTIVE))
    with atomic_target(out_path) as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=int(round(1000.0 / fps)), loop=0)
