"""Real coastlines as :class:`GridMap`: the built-in Portsmouth Harbour map and any bbox.

Source data: OpenStreetMap land polygons (© OpenStreetMap contributors, ODbL), as carried by
the ``roaring-landmask`` package (``LandmaskProvider.Osm``). The built-in map reads only a
small extract shipped in ``usvswarm/data`` (written by ``scripts/build_coastline_extract.py``);
:func:`map_from_bbox` loads the full polygon set (about 10-20 s and 1 GB) only when asked, and
keeps the clipped polygons of each bbox in the user's cache (:mod:`usvswarm.maps.landcache`).

Rasterisation rule: a cell is land iff its centre lies strictly inside a land polygon
(``shapely.contains_xy`` in the map's local transverse Mercator frame).
"""

from __future__ import annotations

import functools
import json
import math
from importlib import resources

import numpy as np

from usvswarm.errors import MapError
from usvswarm.maps.grid import GeoReference, GridMap
from usvswarm.maps.polygons import polygon_parts
from usvswarm.validate import positive

OSM_ATTRIBUTION = "© OpenStreetMap contributors (ODbL)"
PORTSMOUTH_WKB = "portsmouth_osm.wkb"
PORTSMOUTH_META = "portsmouth_osm.json"

MAX_EXTENT_M = 100_000.0
"""Largest bbox side (m) accepted by :func:`map_from_bbox` and the vector loaders."""
MAX_CELLS = 25_000_000
"""Largest number of grid cells accepted (about 25 MB of mask, 400 MB of EDT)."""

_MAX_POINTS_PER_CALL = 2_000_000  # memory bound of one contains_xy call (cell centres)


# -- grid definition -----------------------------------------------------------------------
def _check_resolution(resolution_m) -> float:
    return positive("resolution_m", resolution_m, unit="metres", error=MapError)


def check_bbox(lon_min, lat_min, lon_max, lat_max) -> tuple[float, float, float, float]:
    """Validate a WGS84 bbox (degrees): finite, ordered, within lon/lat ranges."""
    try:
        vals = tuple(float(v) for v in (lon_min, lat_min, lon_max, lat_max))
    except (TypeError, ValueError):
        raise MapError(
            f"bbox must be 4 numbers (lon_min, lat_min, lon_max, lat_max), got "
            f"{(lon_min, lat_min, lon_max, lat_max)!r}"
        ) from None
    w, s, e, n = vals
    if not all(math.isfinite(v) for v in vals):
        raise MapError(f"bbox has a non-finite value: {vals!r}")
    if not (-180.0 <= w <= 180.0 and -180.0 <= e <= 180.0):
        raise MapError(f"bbox longitudes must be within [-180, 180] deg, got {w!r}, {e!r}")
    if not (-90.0 < s < 90.0 and -90.0 < n < 90.0):
        raise MapError(f"bbox latitudes must be within (-90, 90) deg, got {s!r}, {n!r}")
    if not (w < e and s < n):
        raise MapError(
            f"bbox must be ordered lon_min < lon_max and lat_min < lat_max, got {vals!r}"
        )
    return vals


_WGS84_A_M = 6_378_137.0
_WGS84_E2 = 6.694379990141316e-3


def parallel_arc_m(lat_deg: float, dlon_deg: float) -> float:
    """Length (m) of an arc of ``dlon_deg`` along the parallel ``lat_deg`` on the WGS84 ellipsoid.

    ``N(phi) cos(phi) dlambda`` with the prime-vertical radius ``N = a / sqrt(1 - e^2 sin^2 phi)``.
    """
    phi = math.radians(lat_deg)
    prime_vertical = _WGS84_A_M / math.sqrt(1.0 - _WGS84_E2 * math.sin(phi) ** 2)
    return prime_vertical * math.cos(phi) * math.radians(abs(dlon_deg))


def grid_for_bbox(
    lon_min, lat_min, lon_max, lat_max, resolution_m
) -> tuple[GeoReference, tuple[int, int]]:
    """GeoReference (tmerc centred on the bbox centre) and (H, W) covering a lon/lat bbox.

    Width is the east-west extent through the centre latitude, height the north-south
    extent along the centre meridian, both in the local projection. Rejects bboxes wider
    than ``MAX_EXTENT_M`` or grids above ``MAX_CELLS`` cells (MapError with the value).
    """
    w, s, e, n = check_bbox(lon_min, lat_min, lon_max, lat_max)
    res = _check_resolution(resolution_m)
    lat0, lon0 = 0.5 * (s + n), 0.5 * (w + e)
    arc_m = parallel_arc_m(lat0, e - w)
    if arc_m > MAX_EXTENT_M:  # before projecting: tmerc folds wide spans (-180..180 -> 0 km)
        hint = (" (its longitudes span more than half the globe: a global extent, or data "
                "crossing the antimeridian, cannot be one local map)" if e - w > 180.0 else "")
        raise MapError(
            f"bbox {(w, s, e, n)!r} is {arc_m / 1e3:,.1f} km wide along latitude {lat0:.4f}"
            f"{hint}; the limit is {MAX_EXTENT_M / 1e3:.0f} km a side: pass a smaller bbox"
        )
    probe = GeoReference(lat0, lon0, 0.0, 0.0)
    xs, ys = probe.lonlat_to_xy([w, e, lon0, lon0], [lat0, lat0, s, n])
    width_m, height_m = float(xs[1] - xs[0]), float(ys[3] - ys[2])
    if not (math.isfinite(width_m) and math.isfinite(height_m)):
        raise MapError(f"bbox {(w, s, e, n)!r} cannot be projected to a local map frame")
    if max(width_m, height_m) > MAX_EXTENT_M:
        raise MapError(
            f"bbox {(w, s, e, n)!r} is {width_m / 1e3:.1f} km x {height_m / 1e3:.1f} km; "
            f"the limit is {MAX_EXTENT_M / 1e3:.0f} km a side"
        )
    # rounded in floats (as round(), half to even): at 1e-300 m the counts are inf
    fw = max(1.0, float(np.rint(width_m / res)))
    fh = max(1.0, float(np.rint(height_m / res)))
    check_cells((fh, fw), res)
    width, height = int(fw), int(fh)
    if min(width, height) < 2:
        raise MapError(
            f"bbox {(w, s, e, n)!r} is {width_m / 1e3:.3g} km x {height_m / 1e3:.3g} km, "
            f"only {width} x {height} cells at {res!r} m: use a finer resolution_m (at least 2 "
            "cells a side)")
    georef = GeoReference(lat0, lon0, width * res / 2.0, height * res / 2.0)
    return georef, (height, width)


def grid_for_file(path, bbox, resolution_m) -> tuple[GeoReference, tuple[int, int]]:
    """:func:`grid_for_bbox` with the map file named in its MapError."""
    try:
        return grid_for_bbox(*bbox, resolution_m)
    except MapError as exc:
        raise MapError(f"{path}: {exc}") from None


def bboxes_intersect(a, b) -> bool:
    """Whether two (lon_min, lat_min, lon_max, lat_max) boxes overlap (touching counts)."""
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


def fmt_bbox(b) -> str:
    return "(" + ", ".join(f"{v:.6f}" for v in b) + ")"


def _count(x: float) -> str:
    """A cell count for a message: 34,874,734, or 2.22e+304 past 1e15 (and inf)."""
    return f"{x:,.0f}" if x < 1e15 else f"{x:.3g}"


def check_cells(shape, resolution_m) -> None:
    """MapError if a grid of ``shape`` cells exceeds ``MAX_CELLS``. The sides may be floats
    (a grid asked for at 1e-300 m: 1e304 or inf a side, which no integer format prints)."""
    h, w = float(shape[0]), float(shape[1])
    if h * w > MAX_CELLS:
        raise MapError(
            f"a {_count(h)} x {_count(w)} grid at {resolution_m!r} m has {_count(h * w)} "
            f"cells; the limit is {MAX_CELLS:,}: use a coarser resolution_m or a smaller bbox"
        )


def grid_lonlat_bounds(georef: GeoReference, shape, resolution_m) -> tuple[float, ...]:
    """(lon_min, lat_min, lon_max, lat_max) of a grid's rectangle (densified edges)."""
    h, w = shape
    t = np.linspace(0.0, 1.0, 21)
    wm, hm = w * resolution_m, h * resolution_m
    x = np.concatenate([t * wm, np.full_like(t, wm), t * wm, np.zeros_like(t)])
    y = np.concatenate([np.zeros_like(t), t * hm, np.full_like(t, hm), t * hm])
    lon, lat = georef.xy_to_lonlat(x, y)
    return float(lon.min()), float(lat.min()), float(lon.max()), float(lat.max())


# -- rasterisation ---------------------------------------------------------------------------
def rasterize_lonlat_polygons(geoms, georef: GeoReference, shape, resolution_m) -> np.ndarray:
    """Land mask (H, W) bool: True where a cell centre lies inside a lon/lat polygon.

    ``geoms``: shapely geometries in WGS84 lon/lat (non-polygonal parts are ignored). The
    polygons are projected to the map frame of ``georef`` and each is tested only on the cell
    centres inside its bounding box (``shapely.contains_xy``, vectorised).

    >>> import shapely
    >>> ref = GeoReference(50.0, -1.0, 50.0, 50.0)
    >>> lon, lat = ref.xy_to_lonlat([0.0, 50.0], [0.0, 100.0])
    >>> box = shapely.box(lon[0], lat[0], lon[1], lat[1])  # west half of a 100 m square
    >>> m = rasterize_lonlat_polygons([box], ref, (10, 10), 10.0)
    >>> int(m.sum()), bool(m[:, :5].all())
    (50, True)
    """
    import shapely

    res = _check_resolution(resolution_m)
    try:
        h, w = (int(v) for v in shape)
    except (TypeError, ValueError):
        raise MapError(f"shape must be (rows, cols), got {shape!r}") from None
    if h < 1 or w < 1:
        raise MapError(f"shape must be positive (rows, cols), got {shape!r}")
    check_cells((h, w), res)
    land = np.zeros((h, w), dtype=bool)
    polys = polygon_parts(geoms)
    if polys.size == 0:
        return land

    def _project(coords):
        x, y = georef.lonlat_to_xy(coords[:, 0], coords[:, 1])
        return np.column_stack([x, y])

    wm, hm = w * res, h * res
    xy = shapely.transform(polys, _project)
    xy = shapely.clip_by_rect(xy, -res, -res, wm + res, hm + res)
    xy = shapely.get_parts(shapely.get_parts(xy))
    xy = xy[(shapely.get_type_id(xy) == 3) & ~shapely.is_empty(xy)]
    if xy.size == 0:
        return land
    shapely.prepare(xy)
    bounds = shapely.bounds(xy)  # (K, 4) xmin ymin xmax ymax in metres
    # columns c with centre (c + 0.5) res in [xmin, xmax]; rows r with centre (h - r - 0.5) res
    c0 = np.clip(np.ceil(bounds[:, 0] / res - 0.5), 0, w).astype(int)
    c1 = np.clip(np.floor(bounds[:, 2] / res - 0.5) + 1, 0, w).astype(int)
    r0 = np.clip(np.ceil(h - 0.5 - bounds[:, 3] / res), 0, h).astype(int)
    r1 = np.clip(np.floor(h - 0.5 - bounds[:, 1] / res) + 1, 0, h).astype(int)
    xc = (np.arange(w) + 0.5) * res
    yc = (h - np.arange(h) - 0.5) * res
    # One vectorised call per polygon (and per row band of a large one): no loop over cells.
    for k in np.flatnonzero((c1 > c0) & (r1 > r0)):
        ncols = c1[k] - c0[k]
        step = max(1, _MAX_POINTS_PER_CALL // ncols)
        for ra in range(r0[k], r1[k], step):
            rb = min(r1[k], ra + step)
            xx, yy = np.meshgrid(xc[c0[k] : c1[k]], yc[ra:rb])
            land[ra:rb, c0[k] : c1[k]] |= shapely.contains_xy(xy[k], xx, yy)
    return land


# -- OSM land polygons (roaring-landmask; loaded only by map_from_bbox) -------------------
@functools.lru_cache(maxsize=1)
def _osm_land_index():
    """All OSM land polygons (lon/lat) and their STRtree; ~10 s and ~1 GB, cached once."""
    try:
        from roaring_landmask import LandmaskProvider
    except ImportError:
        raise MapError(
            "map_from_bbox needs the OpenStreetMap land polygons of roaring-landmask: "
            "pip install roaring-landmask"
        ) from None
    import shapely

    try:
        from roaring_landmask import Shapes

        wkb = Shapes.new(LandmaskProvider.Osm).wkb(LandmaskProvider.Osm)
    except (ImportError, AttributeError, TypeError):  # older API: via the landmask object
        from roaring_landmask import RoaringLandmask

        mask = RoaringLandmask.new_with_provider(LandmaskProvider.Osm)
        wkb = mask.shapes.wkb(LandmaskProvider.Osm)
    parts = shapely.get_parts(shapely.from_wkb(wkb))
    return parts, shapely.STRtree(parts)


def osm_land_polygons(lon_min, lat_min, lon_max, lat_max, *, cache: bool = True,
                      info: dict | None = None):
    """OSM land polygons (lon/lat) clipped to a bbox, from roaring-landmask (slow, lazy).

    With ``cache`` (default) the clipped polygons are kept in the user's cache folder
    (:mod:`usvswarm.maps.landcache`): a later call for the same bbox, or one inside a cached
    bbox, reads them back instead of loading every OSM polygon. ``info`` (a dict), if given,
    receives ``cached`` (bool), ``seconds`` (wall time of this call) and ``cache_path``.
    """
    import time

    import shapely

    t0 = time.perf_counter()
    w, s, e, n = check_bbox(lon_min, lat_min, lon_max, lat_max)
    store = None
    if cache:
        from usvswarm.maps.landcache import LandCache

        store = LandCache(f"roaring-landmask {roaring_landmask_version()} osm")
        hit = store.get((w, s, e, n))
        if hit is not None:
            if info is not None:
                info.update(cached=True, seconds=time.perf_counter() - t0,
                            cache_path=str(store.root))
            return hit
    parts, tree = _osm_land_index()
    box = shapely.box(w, s, e, n)
    sel = parts[tree.query(box)]
    clipped = polygon_parts(shapely.clip_by_rect(sel, w, s, e, n))
    stored = store.put((w, s, e, n), clipped) if store is not None else None
    if info is not None:
        info.update(cached=False, seconds=time.perf_counter() - t0,
                    cache_path=str(stored.parent) if stored is not None else None)
    return clipped


def roaring_landmask_version() -> str | None:
    """Installed roaring-landmask version, or None."""
    from importlib import metadata

    try:
        return metadata.version("roaring-landmask")
    except metadata.PackageNotFoundError:
        return None


def map_from_bbox(
    lon_min: float,
    lat_min: float,
    lon_max: float,
    lat_max: float,
    resolution_m: float,
    polygons=None,
    *,
    name: str | None = None,
    load_info: dict | None = None,
) -> GridMap:
    """GridMap of any coastal place from OSM land polygons, in a tmerc centred on the bbox.

    ``polygons``: shapely lon/lat land geometries to use instead of loading roaring-landmask
    (e.g. :func:`portsmouth_polygons`, or a test fixture). Raises MapError for a bad bbox or
    resolution, a bbox above 100 km a side or grids above 25e6 cells. ``load_info``: a dict
    filled by :func:`osm_land_polygons` (cache hit or not, seconds) when OSM is loaded.

    >>> import shapely
    >>> g = map_from_bbox(-1.01, 50.0, -1.0, 50.01, 20.0, polygons=[shapely.box(-2, 49, -1.005, 51)])
    >>> g.shape, round(float(g.land.mean()), 1)
    ((56, 36), 0.5)
    """
    georef, shape = grid_for_bbox(lon_min, lat_min, lon_max, lat_max, resolution_m)
    res = float(resolution_m)
    w, s, e, n = grid_lonlat_bounds(georef, shape, res)
    if polygons is None:
        margin = 0.01
        polygons = osm_land_polygons(
            max(-180.0, w - margin), max(-89.9, s - margin),
            min(180.0, e + margin), min(89.9, n + margin), info=load_info,
        )
        attribution = OSM_ATTRIBUTION
    else:
        attribution = ""
    land = rasterize_lonlat_polygons(polygons, georef, shape, res)
    label = name or f"bbox({lon_min:.5f},{lat_min:.5f},{lon_max:.5f},{lat_max:.5f})"
    return GridMap(land, res, georef, name=label, attribution=attribution)


# -- built-in Portsmouth Harbour ------------------------------------------------------------
def _data_bytes(filename: str) -> bytes:
    try:
        return resources.files("usvswarm.data").joinpath(filename).read_bytes()
    except (FileNotFoundError, OSError) as exc:
        raise MapError(f"built-in map data {filename!r} is missing from usvswarm/data: {exc}") from None


@functools.lru_cache(maxsize=1)
def portsmouth_info() -> dict:
    """Definition and provenance of the built-in map (centre, shape, source, licence...)."""
    return json.loads(_data_bytes(PORTSMOUTH_META).decode("utf-8"))


def portsmouth_polygons():
    """The shipped OSM land polygons around Portsmouth Harbour (lon/lat, shapely array)."""
    import shapely

    return polygon_parts(shapely.from_wkb(_data_bytes(PORTSMOUTH_WKB)))


@functools.lru_cache(maxsize=1)
def portsmouth() -> GridMap:
    """Built-in Portsmouth Harbour map: 800 x 800 cells at 3.6 m (the paper's map, 2880 m).

    Real OSM coastline rasterised into a tmerc centred on the harbour; the harbour entrance
    (about 220 m between Fort Blockhouse and the Round Tower), the approach channel to the
    south and the inner channel to the north are inside the square. Read from package data
    only (no network); cached, and its mask is read-only (use ``with_land`` for changes).
    """
    info = portsmouth_info()
    h, w = (int(v) for v in info["shape"])
    res = float(info["resolution_m"])
    georef = GeoReference(
        float(info["centre_lat_deg"]), float(info["centre_lon_deg"]), w * res / 2.0, h * res / 2.0
    )
    land = rasterize_lonlat_polygons(portsmouth_polygons(), georef, (h, w), res)
    grid = GridMap(land, res, georef, name="portsmouth", attribution=OSM_ATTRIBUTION)
    grid.land.setflags(write=False)
    return grid

