"""Figure plumbing and shared style: Agg figures, one-pass PNG writing, colours, helpers.

Figures are drawn on the Agg canvas, independent of pyplot: no screen is needed and nothing
has to be closed to keep memory flat. matplotlib is imported inside the functions
(``import usvswarm.viz`` stays cheap).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from usvswarm.errors import UsvSwarmError
from usvswarm.fileio import atomic_target

#: Above this many vehicles, figures switch to thin/transparent tracks and scatter formations.
LARGE_N = 20

#: Published reference-speed bounds, m/s (paper Sec. 4, Fig. 13).
SPEED_MIN_MPS = 0.2
SPEED_MAX_MPS = 1.5

#: Margin kept around the drawn content when a PNG is trimmed, inches.
PAD_INCHES = 0.05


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


def _trim_box(rgba: np.ndarray, background, pad_px: int) -> tuple[int, int, int, int]:
    """(top, bottom, left, right) of the pixels that differ from ``background``, padded."""
    diff = np.any(rgba != np.asarray(background, np.uint8), axis=2)
    rows = np.flatnonzero(diff.any(axis=1))
    cols = np.flatnonzero(diff.any(axis=0))
    h, w = diff.shape
    if len(rows) == 0:
        return 0, h, 0, w
    return (max(rows[0] - pad_px, 0), min(rows[-1] + 1 + pad_px, h),
            max(cols[0] - pad_px, 0), min(cols[-1] + 1 + pad_px, w))


def save_figure(fig, path, dpi: float | None = None) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically, trimmed to its content plus a margin.

    One render on the Agg canvas, then the blank border (figure background colour) is cut
    off with numpy and Pillow writes the PNG: the picture ``bbox_inches="tight"`` gives,
    without its second layout-and-draw pass.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    path = Path(path)
    canvas = fig.canvas
    if not isinstance(canvas, FigureCanvasAgg):  # e.g. a pyplot figure on another backend
        with atomic_target(path) as tmp:
            fig.savefig(tmp, format="png", dpi=dpi if dpi is not None else "figure",
                        bbox_inches="tight", pad_inches=PAD_INCHES)
        return path
    old_dpi = fig.dpi
    if dpi is not None and dpi != old_dpi:
        fig.set_dpi(dpi)
    try:
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        bg = (np.array(fig.get_facecolor()) * 255).round().astype(np.uint8)
        top, bottom, left, right = _trim_box(rgba, bg, int(round(PAD_INCHES * fig.dpi)))
        box = rgba[top:bottom, left:right]
        if bg[3] == 255:  # opaque background: every pixel is opaque, RGB is the same picture
            img = Image.fromarray(np.ascontiguousarray(box[..., :3]), "RGB")
        else:
            img = Image.fromarray(np.ascontiguousarray(box), "RGBA")
        with atomic_target(path) as tmp:
            img.save(tmp, format="PNG", dpi=(fig.dpi, fig.dpi))
    finally:
        if fig.dpi != old_dpi:
            fig.set_dpi(old_dpi)
    return path


# -- colours ---------------------------------------------------------------------------
def vehicle_colors(n: int):
    """Distinct colours for a few vehicles (blue, green, red, black first, as in the paper)."""
    import matplotlib

    base = ["tab:blue", "tab:green", "tab:red", "black", "tab:orange", "tab:purple",
            "tab:brown", "tab:pink", "tab:olive", "tab:cyan"]
    if n <= len(base):
        return base[:n]
    cmap = matplotlib.colormaps["tab20"]
    return [cmap(i % 20) for i in range(n)]


def formation_colors(n: int):
    """Colours of the formation snapshots (start black, then red, orange...)."""
    import matplotlib

    base = ["black", "tab:red", "darkorange", "tab:brown", "tab:pink", "tab:gray"]
    if n <= len(base):
        return base[:n]
    return [matplotlib.colormaps["plasma"](x) for x in np.linspace(0.0, 0.85, n)]


# -- what is drawn of a result ----------------------------------------------------------
def check_result(result) -> tuple[int, int]:
    """(T, N) of a result, or a typed error if its positions are not (T >= 1, N >= 1, 2)."""
    pos = np.asarray(result.positions)
    if pos.ndim != 3 or pos.shape[2] != 2:
        raise UsvSwarmError(f"result.positions must have shape (T, N, 2), got {pos.shape}")
    if pos.shape[0] < 1 or pos.shape[1] < 1:
        raise UsvSwarmError(f"result has no samples or no vehicles: positions {pos.shape}")
    return pos.shape[0], pos.shape[1]


def masked_positions(result) -> np.ndarray:
    """(T, N, 2) positions with NaN where a vehicle is inactive (its track ends at the loss)."""
    return result.while_active(result.positions)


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


def outside_legend(ax, **kw):
    """Legend to the right of the axes (never hides data)."""
    kw.setdefault("fontsize", 7)
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                     framealpha=0.9, **kw)


def draw_lines(ax, t, y, color="tab:blue", lw=0.4, alpha=0.25, cmap=None, label=None):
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


def order_around_centroid(pts: np.ndarray) -> np.ndarray:
    """Vehicles sorted by angle about their centroid: a simple polygon through all of them."""
    c = pts.mean(axis=0)
    ang = np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0])
    return pts[np.argsort(ang)]
