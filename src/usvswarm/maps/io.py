"""Load and save :class:`GridMap` files: images, NumPy masks, GeoTIFF, vector land, S-57.

Land rules, by source:

* image (``.png .jpg .jpeg .bmp .gif``): greyscale value < 128 is land; row 0 is north.
  Images above ``coastline.MAX_CELLS`` pixels (or Pillow's decompression-bomb limit) are
  refused before they are decoded.
* ``.npy``: 2-D bool or 0/1 array, True/1 = land, row 0 north.
  Both need ``resolution_m`` unless the sidecar ``<file>.json`` (written by :func:`save_map`)
  gives resolution and georeference.
* GeoTIFF (``.tif .tiff``): band 1, value != 0 is land (so a water-0/land-1 mask works);
  nodata pixels and cells outside the raster are land (unknown = not navigable). Resampled
  (nearest) onto a local tmerc grid at ``resolution_m`` (default: the raster's pixel size).
* vector (``.geojson``, ``.json``, ``.shp``, ``.gpkg``, ``.fgb``): polygons are land; the grid
  covers ``bbox`` (lon/lat) or the features' bounds; ``resolution_m`` required.
* S-57 chart (``.000``; also any vector file with an ``LNDARE`` layer): ``LNDARE`` is land;
  with ``draught_m``, ``DEPARE``/``DRGARE`` areas whose ``DRVAL1`` (minimum depth, m) is below
  the draught, or unknown, are not navigable either.

The readers live in :mod:`usvswarm.maps.raster` and :mod:`usvswarm.maps.vector`; this module
is the front end (dispatch on the extension, option checks, saving).
Every bad input raises :class:`~usvswarm.errors.MapError` naming the file and the value.
"""

from __future__ import annotations

import json
from pathlib import Path

from usvswarm.errors import MapError
from usvswarm.fileio import atomic_target
from usvswarm.maps import coastline
from usvswarm.maps.grid import GridMap
from usvswarm.maps.raster import (
    GEOTIFF_SUFFIXES,
    IMAGE_SUFFIXES,
    LAND_THRESHOLD,
    SIDECAR_FORMAT,
    georef_dict,
    json_sidecar_target,
    load_geotiff,
    raster_grid,
    read_image,
    read_npy,
    resolution,
    sidecar_path,
    write_geotiff,
    write_npy,
    write_png,
)
from usvswarm.maps.vector import S57_SUFFIXES, VECTOR_SUFFIXES, load_vector
from usvswarm.validate import non_negative

SUPPORTED_SUFFIXES = IMAGE_SUFFIXES + (".npy",) + GEOTIFF_SUFFIXES + VECTOR_SUFFIXES + S57_SUFFIXES

__all__ = ["LAND_THRESHOLD", "SIDECAR_FORMAT", "SUPPORTED_SUFFIXES", "load_map", "save_map",
           "save_mask_npy"]


def _check_bbox(bbox, path):
    if bbox is None:
        return None
    try:
        vals = tuple(bbox)
    except TypeError:
        raise MapError(f"{path}: bbox must be (lon_min, lat_min, lon_max, lat_max), got {bbox!r}") from None
    if len(vals) != 4:
        raise MapError(f"{path}: bbox must be (lon_min, lat_min, lon_max, lat_max), got {bbox!r}")
    try:
        return coastline.check_bbox(*vals)
    except MapError as exc:
        raise MapError(f"{path}: {exc}") from None


# -- public API --------------------------------------------------------------------------------
def load_map(
    path,
    resolution_m: float | None = None,
    *,
    bbox=None,
    draught_m: float | None = None,
    layer: str | None = None,
) -> GridMap:
    """Read a land/water map from a file, dispatching on its extension (see module doc).

    ``bbox`` (lon_min, lat_min, lon_max, lat_max) selects the area of georeferenced sources
    (GeoTIFF, vector, S-57); ``draught_m`` (m) makes chart depth areas shallower than the
    draught non-navigable; ``layer`` picks one layer of a multi-layer vector file.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        raise MapError(
            f"{path}: unsupported map file type {path.suffix or '(none)'!r}; supported: "
            + " ".join(SUPPORTED_SUFFIXES)
        )
    if not path.exists():
        raise MapError(f"{path}: map file does not exist")
    if not path.is_file():
        raise MapError(f"{path}: map path is not a file")
    if draught_m is not None:
        draught_m = non_negative("draught_m", draught_m, where=path, unit="metres", error=MapError)
    if suffix == ".json":
        sidecar = json_sidecar_target(path)
        if sidecar is not None:
            return load_map(sidecar, resolution_m, bbox=bbox, draught_m=draught_m, layer=layer)
    raster = suffix in IMAGE_SUFFIXES or suffix == ".npy"
    if raster and (bbox is not None or draught_m is not None or layer is not None):
        opt = "bbox" if bbox is not None else ("draught_m" if draught_m is not None else "layer")
        raise MapError(f"{path}: option {opt} applies only to georeferenced/vector maps")
    if suffix in IMAGE_SUFFIXES:
        return raster_grid(read_image(path), path, resolution_m)
    if suffix == ".npy":
        return raster_grid(read_npy(path), path, resolution_m)
    if suffix in GEOTIFF_SUFFIXES:
        if draught_m is not None or layer is not None:
            raise MapError(f"{path}: draught_m and layer apply only to vector charts")
        return load_geotiff(path, resolution(resolution_m, path, False), _check_bbox(bbox, path))
    res = resolution(resolution_m, path, required=True)
    return load_vector(path, res, _check_bbox(bbox, path), draught_m, layer, suffix in S57_SUFFIXES)


def save_map(grid: GridMap, path) -> Path:
    """Write a map: ``.npy`` or ``.png`` (+ sidecar ``<file>.json``), or GeoTIFF ``.tif``.

    PNG: land black (0), water white (255). GeoTIFF: uint8 1 = land, 0 = water, in the map's
    tmerc CRS and geotransform (needs a georeference). Each file is written to a temporary
    file in the same folder and moved into place (never half-written). Returns the path.
    """
    if not isinstance(grid, GridMap):
        raise MapError(f"save_map needs a GridMap, got {type(grid).__name__}")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".npy", ".png") + GEOTIFF_SUFFIXES:
        raise MapError(f"{path}: cannot save a map as {path.suffix or '(none)'!r}; use .npy .png .tif")
    if not path.parent.is_dir():
        raise MapError(f"{path}: folder {path.parent} does not exist")
    if suffix == ".npy":
        _atomic(path, lambda tmp: write_npy(grid, tmp))
    elif suffix == ".png":
        _atomic(path, lambda tmp: write_png(grid, tmp))
    else:
        if grid.georef is None:
            raise MapError(f"{path}: map {grid.name!r} has no georeference; save it as .npy or .png")
        _atomic(path, lambda tmp: write_geotiff(grid, tmp))
        return path
    side = {
        "format": SIDECAR_FORMAT,
        "version": 1,
        "file": path.name,
        "shape": list(grid.shape),
        "resolution_m": grid.resolution_m,
        "land_rule": "True/1 = land" if suffix == ".npy" else "grey < 128 = land (black)",
        "row0": "north",
        "name": grid.name,
        "attribution": grid.attribution,
        "georef": georef_dict(grid.georef),
    }
    payload = (json.dumps(side, indent=2, ensure_ascii=False) + "\n").encode("utf-8")
    _atomic(sidecar_path(path), lambda tmp: Path(tmp).write_bytes(payload))
    return path


def save_mask_npy(grid: GridMap, path) -> Path:
    """``save_map`` to ``.npy`` (True = land, row 0 north) with its sidecar json."""
    if Path(path).suffix.lower() != ".npy":
        raise MapError(f"{path}: save_mask_npy writes .npy files")
    return save_map(grid, path)


def _atomic(path: Path, write) -> None:
    try:
        with atomic_target(path) as tmp:
            write(str(tmp))
    except OSError as exc:
        raise MapError(f"{path}: cannot write map file ({exc})") from None


