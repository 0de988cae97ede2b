"""The map layer of every map figure: one shared image per map, axes in map metres.

The image of a grid (land, water, optional safety zone) is computed once and reused by every
figure of a run (plan, tracks, the formation panels, the animation); it is RGBA so that
matplotlib draws it without converting it again at each draw.
"""

from __future__ import annotations

import weakref

import numpy as np

#: Muted sand for land, light blue for water, pale orange for the safety zone (RGB 0-255).
LAND_RGB = (216, 200, 160)
WATER_RGB = (214, 234, 248)
SAFETY_RGB = (245, 196, 150)

#: id(grid) -> (weak reference to the grid, {mask key: RGBA image}); entries die with the grid.
_IMAGES: dict[int, tuple] = {}


def map_rgb(grid, safety_mask=None) -> np.ndarray:
    """(H, W, 3) uint8 image of the map: land sand, water light blue, safety zone orange."""
    land = np.asarray(grid.land, bool)
    img = np.empty(land.shape + (3,), np.uint8)
    img[...] = WATER_RGB
    img[land] = LAND_RGB
    if safety_mask is not None:
        img[np.asarray(safety_mask, bool) & ~land] = SAFETY_RGB
    return img


def map_image(grid, safety_mask=None) -> np.ndarray:
    """(H, W, 4) uint8 RGBA map image, computed once per grid (and safety mask) and shared.

    Treat it as read-only. The cache holds no reference to the grid: it is dropped when
    the grid is garbage collected.
    """
    land = np.asarray(grid.land, bool)
    key = (land.shape, np.packbits(land).tobytes())  # a land array changed in place is seen
    if safety_mask is not None:
        key += (np.packbits(np.asarray(safety_mask, bool)).tobytes(),)
    gid = id(grid)
    entry = _IMAGES.get(gid)
    if entry is None or entry[0]() is not grid:
        try:
            ref = weakref.ref(grid, lambda _r, k=gid: _IMAGES.pop(k, None))
        except TypeError:  # not weak-referenceable: no caching
            return _rgba(map_rgb(grid, safety_mask))
        entry = (ref, {})
        _IMAGES[id(grid)] = entry
    images = entry[1]
    if key not in images:
        images[key] = _rgba(map_rgb(grid, safety_mask))
        images[key].setflags(write=False)
    return images[key]


def _rgba(rgb: np.ndarray) -> np.ndarray:
    out = np.empty(rgb.shape[:2] + (4,), np.uint8)
    out[..., :3] = rgb
    out[..., 3] = 255
    return out


def draw_map(ax, grid, safety_mask=None, legend: bool = True, max_pixels: int | None = None):
    """Draw ``grid`` on ``ax`` in map metres (row 0 north) and label the axes.

    ``max_pixels``: decimate the image to at most this many pixels per side (animations);
    the extent is unchanged. Returns legend handles for water / land (/ safety zone).
    """
    from matplotlib.patches import Patch

    img = map_image(grid, safety_mask)
    if max_pixels is not None and max(img.shape[:2]) > max_pixels:
        stride = int(np.ceil(max(img.shape[:2]) / max_pixels))
        img = img[::stride, ::stride]
    ax.imshow(img, extent=grid.extent_m, origin="upper", interpolation="nearest", zorder=0)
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
