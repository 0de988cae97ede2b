"""Load and save :class:`GridMap` files: images, NumPy masks, GeoTIFF, vector land, S-57.

Land rules, by source:

* image (``.png .jpg .jpeg .bmp .gif``): greyscale value < 128 is land; row 0 is north.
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

Every bad input raises :class:`~usvswarm.errors.MapError` naming the file and the value.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np

from usvswarm.errors import MapError
from usvswarm.fileio import atomic_target
from usvswarm.maps import coastline
from usvswarm.maps.grid import GeoReference, GridMap

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".gif")
GEOTIFF_SUFFIXES = (".tif", ".tiff")
VECTOR_SUFFIXES = (".geojson", ".json", ".shp", ".gpkg", ".fgb")
S57_SUFFIXES = (".000",)
SUPPORTED_SUFFIXES = IMAGE_SUFFIXES + (".npy",) + GEOTIFF_SUFFIXES + VECTOR_SUFFIXES + S57_SUFFIXES

SIDECAR_FORMAT = "usvswarm-map"
LAND_THRESHOLD = 128  # greyscale value below which an image pixel is land
_TAG_NAME = "USVSWARM_NAME"
_TAG_ATTRIBUTION = "USVSWARM_ATTRIBUTION"
_DEPTH_LAYERS = ("DEPARE", "DRGARE")  # S-57 depth area, dredged area (attribute DRVAL1)


# -- helpers ---------------------------------------------------------------------------------
def _resolution(value, path, required: bool) -> float | None:
    if value is None:
        if required:
            raise MapError(f"{path}: resolution_m is required for this file type")
        return None
    try:
        res = float(value)
    except (TypeError, ValueError):
        raise MapError(f"{path}: resolution_m must be a number of metres, got {value!r}") from None
    if not math.isfinite(res) or res <= 0:
        raise MapError(f"{path}: resolution_m must be a positive number of metres, got {value!r}")
    return res


def _sidecar_path(path: Path) -> Path:
    return path.with_name(path.name + ".json")


def _is_sidecar(data) -> bool:
    return isinstance(data, dict) and data.get("format") == SIDECAR_FORMAT


def _read_sidecar(path: Path) -> dict | None:
    side = _sidecar_path(path)
    if not side.exists():
        return None
    try:
        data = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MapError(f"{side}: unreadable map sidecar ({exc})") from None
    if not _is_sidecar(data):
        raise MapError(f"{side}: not a usvswarm map sidecar (no \"format\": {SIDECAR_FORMAT!r})")
    return data


def _georef_from_dict(d, where) -> GeoReference | None:
    if d is None:
        return None
    try:
        ref = GeoReference(
            float(d["lat0_deg"]), float(d["lon0_deg"]), float(d["x0_m"]), float(d["y0_m"])
        )
    except (KeyError, TypeError, ValueError):
        raise MapError(f"{where}: bad georef {d!r}") from None
    if not (abs(ref.lat0_deg) < 90 and abs(ref.lon0_deg) <= 180):
        raise MapError(f"{where}: georef centre out of range: {d!r}")
    return ref


def _georef_dict(ref: GeoReference | None):
    if ref is None:
        return None
    return {"lat0_deg": ref.lat0_deg, "lon0_deg": ref.lon0_deg, "x0_m": ref.x0_m, "y0_m": ref.y0_m}


def _raster_grid(land: np.ndarray, path: Path, resolution_m) -> GridMap:
    """GridMap for an image/npy mask: resolution and georef from the sidecar if present."""
    side = _read_sidecar(path)
    res = _resolution(resolution_m, path, required=side is None)
    name, attribution, georef = path.stem, "", None
    if side is not None:
        where = _sidecar_path(path)
        side_res = _resolution(side.get("resolution_m"), where, required=True)
        if res is not None and not math.isclose(res, side_res, rel_tol=1e-9):
            raise MapError(
                f"{path}: resolution_m={res!r} contradicts the sidecar's {side_res!r} m"
            )
        res = side_res
        shape = side.get("shape")
        if shape is not None and tuple(shape) != land.shape:
            raise MapError(f"{path}: mask shape {land.shape} differs from the sidecar's {shape}")
        georef = _georef_from_dict(side.get("georef"), where)
        name = str(side.get("name", name))
        attribution = str(side.get("attribution", ""))
    return GridMap(land, res, georef, name=name, attribution=attribution)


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


def _intersects(a, b) -> bool:
    return a[0] <= b[2] and b[0] <= a[2] and a[1] <= b[3] and b[1] <= a[3]


def _fmt_bbox(b) -> str:
    return "(" + ", ".join(f"{v:.6f}" for v in b) + ")"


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
        try:
            draught_m = float(draught_m)
        except (TypeError, ValueError):
            raise MapError(f"{path}: draught_m must be a number of metres, got {draught_m!r}") from None
        if not math.isfinite(draught_m) or draught_m < 0:
            raise MapError(f"{path}: draught_m must be a non-negative number of metres, got {draught_m!r}")
    if suffix == ".json":
        sidecar = _json_sidecar_target(path)
        if sidecar is not None:
            return load_map(sidecar, resolution_m, bbox=bbox, draught_m=draught_m, layer=layer)
    raster = suffix in IMAGE_SUFFIXES or suffix == ".npy"
    if raster and (bbox is not None or draught_m is not None or layer is not None):
        opt = "bbox" if bbox is not None else ("draught_m" if draught_m is not None else "layer")
        raise MapError(f"{path}: option {opt} applies only to georeferenced/vector maps")
    if suffix in IMAGE_SUFFIXES:
        return _raster_grid(_read_image(path), path, resolution_m)
    if suffix == ".npy":
        return _raster_grid(_read_npy(path), path, resolution_m)
    if suffix in GEOTIFF_SUFFIXES:
        if draught_m is not None or layer is not None:
            raise MapError(f"{path}: draught_m and layer apply only to vector charts")
        return _load_geotiff(path, _resolution(resolution_m, path, False), _check_bbox(bbox, path))
    res = _resolution(resolution_m, path, required=True)
    return _load_vector(path, res, _check_bbox(bbox, path), draught_m, layer, suffix in S57_SUFFIXES)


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
        _atomic(path, lambda tmp: _write_npy(grid, tmp))
    elif suffix == ".png":
        _atomic(path, lambda tmp: _write_png(grid, tmp))
    else:
        if grid.georef is None:
            raise MapError(f"{path}: map {grid.name!r} has no georeference; save it as .npy or .png")
        _atomic(path, lambda tmp: _write_geotiff(grid, tmp))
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
        "georef": _georef_dict(grid.georef),
    }
    payload = (json.dumps(side, indent=2, ensure_ascii=False) + "\n").encode("utf-8")
    _atomic(_sidecar_path(path), lambda tmp: Path(tmp).write_bytes(payload))
    return path


def save_mask_npy(grid: GridMap, path) -> Path:
    """``save_map`` to ``.npy`` (True = land, row 0 north) with its sidecar json."""
    if Path(path).suffix.lower() != ".npy":
        raise MapError(f"{path}: save_mask_npy writes .npy files")
    return save_map(grid, path)


# -- writers ---------------------------------------------------------------------------------
def _atomic(path: Path, write) -> None:
    try:
        with atomic_target(path) as tmp:
            write(str(tmp))
    except OSError as exc:
        raise MapError(f"{path}: cannot write map file ({exc})") from None


def _write_npy(grid: GridMap, tmp: str) -> None:
    with open(tmp, "wb") as fh:
        np.save(fh, np.asarray(grid.land, dtype=bool), allow_pickle=False)


def _write_png(grid: GridMap, tmp: str) -> None:
    from PIL import Image

    img = np.where(grid.land, 0, 255).astype(np.uint8)
    Image.fromarray(img, mode="L").save(tmp, format="PNG")


def _write_geotiff(grid: GridMap, tmp: str) -> None:
    import rasterio
    from rasterio.crs import CRS
    from rasterio.transform import Affine

    res = grid.resolution_m
    transform = Affine(res, 0.0, 0.0, 0.0, -res, grid.height * res)
    profile = {
        "driver": "GTiff", "height": grid.height, "width": grid.width, "count": 1,
        "dtype": "uint8", "crs": CRS.from_proj4(grid.georef.proj4), "transform": transform,
        "compress": "deflate",
    }
    with rasterio.open(tmp, "w", **profile) as dst:
        dst.write(grid.land.astype(np.uint8), 1)
        dst.update_tags(**{_TAG_NAME: grid.name, _TAG_ATTRIBUTION: grid.attribution})


# -- raster readers ----------------------------------------------------------------------------
def _json_sidecar_target(path: Path) -> Path | None:
    """If ``path`` is a usvswarm sidecar, the map file it describes; else None (GeoJSON)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MapError(f"{path}: not valid JSON/GeoJSON ({exc})") from None
    if not _is_sidecar(data):
        return None
    target = path.with_name(path.name[: -len(".json")])
    if not target.exists():
        raise MapError(f"{path}: is a map sidecar, but the map file {target.name} is missing")
    return target


def _read_image(path: Path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:
            grey = np.asarray(img.convert("L"))
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise MapError(f"{path}: not a readable image ({exc})") from None
    if grey.ndim != 2 or grey.size == 0:
        raise MapError(f"{path}: image has no pixels (shape {grey.shape})")
    return grey < LAND_THRESHOLD


def _read_npy(path: Path) -> np.ndarray:
    try:
        arr = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise MapError(f"{path}: not a readable .npy array ({exc})") from None
    if not isinstance(arr, np.ndarray) or arr.ndim != 2 or arr.size == 0:
        raise MapError(f"{path}: mask must be a non-empty 2-D array, got shape {getattr(arr, 'shape', None)}")
    if arr.dtype == bool:
        return arr
    if not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise MapError(f"{path}: mask dtype {arr.dtype} is not bool or 0/1 numbers")
    values = np.unique(arr)
    if not np.isin(values, (0, 1)).all():
        bad = values[~np.isin(values, (0, 1))][:5]
        raise MapError(f"{path}: mask must hold only 0/1 (1 = land), found {bad.tolist()}")
    return arr == 1


def _pixel_size_m(ds) -> float:
    """Pixel size of a rasterio dataset in metres (geodesic at the centre if geographic)."""
    rx, ry = abs(ds.transform.a), abs(ds.transform.e)
    if ds.crs.is_geographic:
        from pyproj import Geod

        geod = Geod(ellps="WGS84")
        lon, lat = _lonlat_centre(ds)
        dx = geod.inv(lon, lat, lon + rx, lat)[2]
        dy = geod.inv(lon, lat, lon, lat + ry)[2]
        return float(min(dx, dy))
    factor = ds.crs.linear_units_factor[1]
    return float(min(rx, ry) * factor)


def _lonlat_centre(ds):
    from rasterio.warp import transform as warp_transform

    b = ds.bounds
    xs, ys = warp_transform(ds.crs, "EPSG:4326", [0.5 * (b.left + b.right)], [0.5 * (b.bottom + b.top)])
    return float(xs[0]), float(ys[0])


def _load_geotiff(path: Path, resolution_m, bbox) -> GridMap:
    import rasterio
    from rasterio.crs import CRS
    from rasterio.errors import RasterioError
    from rasterio.transform import Affine
    from rasterio.warp import Resampling, reproject, transform_bounds

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            ds = rasterio.open(path)
    except (RasterioError, OSError) as exc:
        raise MapError(f"{path}: not a readable GeoTIFF ({exc})") from None
    with ds:
        if ds.crs is None or ds.transform == Affine.identity():
            raise MapError(f"{path}: raster has no georeference (CRS/geotransform); "
                           "load a plain mask as .png/.npy with resolution_m")
        try:
            lonlat = transform_bounds(ds.crs, "EPSG:4326", *ds.bounds, densify_pts=21)
            if not all(math.isfinite(v) for v in lonlat):
                raise ValueError(f"bounds {lonlat}")
            lon0, lat0 = _lonlat_centre(ds)
        except Exception as exc:  # PROJ/GDAL raise several types for impossible transforms
            raise MapError(f"{path}: CRS {ds.crs.to_string()!r} cannot be converted to WGS84 "
                           f"lon/lat ({exc})") from None
        res = resolution_m if resolution_m is not None else _pixel_size_m(ds)
        if bbox is not None:
            if not _intersects(bbox, lonlat):
                raise MapError(f"{path}: bbox {_fmt_bbox(bbox)} does not intersect the raster "
                               f"(lon/lat bounds {_fmt_bbox(lonlat)})")
            georef, shape = _grid_or_error(path, bbox, res)
        else:
            georef, shape = _footprint_grid(path, ds, lon0, lat0, res)
        band = ds.read(1, masked=True)
        src = np.ma.filled(band.astype(np.float32), np.nan)
        dst = np.full(shape, np.nan, dtype=np.float32)
        h, _ = shape
        try:
            reproject(
                source=src, destination=dst, src_transform=ds.transform, src_crs=ds.crs,
                src_nodata=np.nan, dst_transform=Affine(res, 0.0, 0.0, 0.0, -res, h * res),
                dst_crs=CRS.from_proj4(georef.proj4), dst_nodata=np.nan,
                resampling=Resampling.nearest,
            )
        except Exception as exc:
            raise MapError(f"{path}: cannot resample the raster onto the map grid ({exc})") from None
        tags = ds.tags()
    land = ~(np.isfinite(dst) & (dst == 0))  # nodata / outside the raster -> land (unknown)
    name = tags.get(_TAG_NAME, path.stem)
    return GridMap(land, res, georef, name=name, attribution=tags.get(_TAG_ATTRIBUTION, ""))


def _grid_or_error(path, bbox, res):
    try:
        return coastline.grid_for_bbox(*bbox, res)
    except MapError as exc:
        raise MapError(f"{path}: {exc}") from None


def _footprint_grid(path, ds, lon0, lat0, res):
    """Local tmerc grid centred on the raster centre, enclosing its (densified) footprint."""
    from rasterio.warp import transform as warp_transform

    b = ds.bounds
    t = np.linspace(0.0, 1.0, 33)
    xs = np.concatenate([b.left + t * (b.right - b.left), np.full_like(t, b.right),
                         b.left + t * (b.right - b.left), np.full_like(t, b.left)])
    ys = np.concatenate([np.full_like(t, b.bottom), b.bottom + t * (b.top - b.bottom),
                         np.full_like(t, b.top), b.bottom + t * (b.top - b.bottom)])
    lon, lat = warp_transform(ds.crs, "EPSG:4326", xs.tolist(), ys.tolist())
    probe = GeoReference(lat0, lon0, 0.0, 0.0)
    x, y = probe.lonlat_to_xy(lon, lat)
    half_w = float(np.max(np.abs(x)))
    half_h = float(np.max(np.abs(y)))
    if max(half_w, half_h) * 2 > coastline.MAX_EXTENT_M:
        raise MapError(f"{path}: raster spans {2 * half_w / 1e3:.1f} km x {2 * half_h / 1e3:.1f} km; "
                       f"the limit is {coastline.MAX_EXTENT_M / 1e3:.0f} km: pass a bbox")
    # 1e-6 guards against 799.9999999 -> 799 from float noise in the footprint
    w = max(1, int(round(2 * half_w / res - 1e-6)))
    h = max(1, int(round(2 * half_h / res - 1e-6)))
    try:
        coastline.check_cells((h, w), res)
    except MapError as exc:
        raise MapError(f"{path}: {exc}") from None
    return GeoReference(lat0, lon0, w * res / 2.0, h * res / 2.0), (h, w)


# -- vector readers ----------------------------------------------------------------------------
def _list_layers(path: Path) -> list[str]:
    import pyogrio

    try:
        return [str(name) for name, _ in pyogrio.list_layers(path)]
    except Exception as exc:  # pyogrio raises DataSourceError and friends
        raise MapError(f"{path}: not a readable vector file ({exc})") from None


def _layer_crs(path: Path, crs, layer, has_features: bool):
    if crs is None and has_features:
        if path.suffix.lower() in (".geojson", ".json", ".000"):
            return "EPSG:4326"  # RFC 7946 / S-57: WGS84 lon/lat
        raise MapError(f"{path}: layer {layer!r} has no CRS (missing .prj?)")
    return crs


def _read_layer(path: Path, layer: str, columns=(), bbox=None):
    """(lon/lat geometries, field dict, lon/lat bounds of the layer) of one vector layer.

    With a lon/lat ``bbox`` only the features touching it are read (bbox filter in the
    layer's CRS), and the bounds are the layer's extent, so that an all-water bbox inside a
    coastline file is told apart from a bbox outside the data.
    """
    import pyogrio
    import shapely
    from pyogrio.raw import read

    layer_bounds = None
    filt = None
    if bbox is not None:
        try:
            info = pyogrio.read_info(path, layer=layer, force_total_bounds=True)
        except Exception as exc:
            raise MapError(f"{path}: cannot read layer {layer!r} ({exc})") from None
        crs = _layer_crs(path, info.get("crs"), layer, bool(info.get("features")))
        tb = info.get("total_bounds")
        if crs is not None and tb is not None and np.isfinite(tb).all():
            layer_bounds = _bounds_to_lonlat(tb, crs, path)
            filt = _bounds_from_lonlat(bbox, crs, path)
    try:
        meta, _, wkb, fields = read(path, layer=layer, columns=list(columns), bbox=filt)
    except Exception as exc:
        raise MapError(f"{path}: cannot read layer {layer!r} ({exc})") from None
    if wkb is None:
        raise MapError(f"{path}: layer {layer!r} has no geometry")
    geoms = shapely.from_wkb(wkb, on_invalid="ignore")
    values = {name: np.asarray(col) for name, col in zip(meta["fields"], fields)}
    keep = ~(shapely.is_missing(geoms) | shapely.is_empty(geoms))
    geoms = geoms[keep]
    values = {k: v[keep] for k, v in values.items()}
    crs = _layer_crs(path, meta.get("crs"), layer, bool(geoms.size))
    if crs is not None and geoms.size:
        geoms = _to_lonlat(geoms, crs, path)
    if layer_bounds is None and geoms.size:
        layer_bounds = tuple(float(v) for v in shapely.total_bounds(geoms))
    return geoms, values, layer_bounds


def _transformer(src, dst, path):
    from pyproj import CRS, Transformer

    try:
        return Transformer.from_crs(CRS.from_user_input(src), CRS.from_user_input(dst),
                                    always_xy=True)
    except Exception as exc:
        crs = src if str(dst) == "EPSG:4326" else dst
        raise MapError(f"{path}: CRS {str(crs)[:80]!r} cannot be converted to WGS84 lon/lat "
                       f"({exc})") from None


def _bounds_to_lonlat(bounds, crs, path):
    try:
        out = _transformer(crs, "EPSG:4326", path).transform_bounds(*bounds, densify_pts=21)
    except MapError:
        raise
    except Exception as exc:
        raise MapError(f"{path}: CRS {str(crs)[:80]!r} cannot be converted to WGS84 lon/lat "
                       f"({exc})") from None
    if not np.isfinite(out).all():
        raise MapError(f"{path}: CRS {str(crs)[:80]!r} gives non-finite lon/lat bounds")
    return tuple(float(v) for v in out)


def _bounds_from_lonlat(bbox, crs, path):
    try:
        out = _transformer("EPSG:4326", crs, path).transform_bounds(*bbox, densify_pts=21)
    except MapError:
        raise
    except Exception:
        return None  # no filter: read everything, clip later
    return tuple(float(v) for v in out) if np.isfinite(out).all() else None


def _to_lonlat(geoms, crs, path):
    import shapely
    from pyproj import CRS, Transformer

    try:
        src = CRS.from_user_input(crs)
        if src.equals(CRS.from_epsg(4326), ignore_axis_order=True):
            out = geoms
        else:
            tr = Transformer.from_crs(src, "EPSG:4326", always_xy=True)

            def _fn(c):
                lon, lat = tr.transform(c[:, 0], c[:, 1], errcheck=True)
                return np.column_stack([lon, lat])

            out = shapely.transform(geoms, _fn)
    except Exception as exc:
        raise MapError(f"{path}: CRS {str(crs)[:80]!r} cannot be converted to WGS84 lon/lat "
                       f"({exc})") from None
    coords = shapely.get_coordinates(out)
    if coords.size and not (np.isfinite(coords).all() and (np.abs(coords[:, 1]) <= 90).all()):
        raise MapError(f"{path}: CRS {str(crs)[:80]!r} gives non-finite or out-of-range lon/lat")
    return out


def _load_vector(path, res, bbox, draught_m, layer, is_s57) -> GridMap:
    layers = _list_layers(path)
    upper = {name.upper(): name for name in layers}
    chart = is_s57 or ("LNDARE" in upper and layer is None)
    bounds = []
    if chart:
        if "LNDARE" not in upper:
            raise MapError(f"{path}: chart has no LNDARE (land area) layer; layers: {layers}")
        land, _, b = _read_layer(path, upper["LNDARE"], bbox=bbox)
        bounds.append(b)
        depth_layers = [upper[n] for n in _DEPTH_LAYERS if n in upper]
        if draught_m is not None and not depth_layers:
            raise MapError(f"{path}: draught_m={draught_m!r} given but the chart has no "
                           f"DEPARE/DRGARE depth areas; layers: {layers}")
        shallow = []
        for name in depth_layers:
            cols = ("DRVAL1",) if draught_m is not None else ()
            geoms, fields, b = _read_layer(path, name, columns=cols, bbox=bbox)
            bounds.append(b)
            if draught_m is None:
                continue
            if "DRVAL1" not in fields:
                raise MapError(f"{path}: layer {name} has no DRVAL1 attribute")
            depth = _as_float(fields["DRVAL1"])
            shallow.append(geoms[~(depth >= draught_m)])  # NaN (unknown) -> not navigable
        land = np.concatenate([land, *shallow])
    else:
        if draught_m is not None:
            raise MapError(f"{path}: draught_m={draught_m!r} applies only to charts "
                           f"(S-57 .000 or a file with LNDARE/DEPARE layers)")
        if layer is not None and layer not in layers:
            raise MapError(f"{path}: no layer {layer!r}; layers: {layers}")
        if not layers:
            raise MapError(f"{path}: contains no layers")
        land, _, b = _read_layer(path, layer if layer is not None else layers[0], bbox=bbox)
        bounds.append(b)
    n_features = land.size
    land = coastline.polygon_parts(land)
    bounds = [b for b in bounds if b is not None]
    if not chart and land.size == 0 and n_features:
        raise MapError(f"{path}: contains no polygon (land) features, only lines or points")
    if not bounds:
        raise MapError(f"{path}: contains no features")
    data_bounds = (min(b[0] for b in bounds), min(b[1] for b in bounds),
                   max(b[2] for b in bounds), max(b[3] for b in bounds))
    if bbox is None:
        bbox = data_bounds
        if not (bbox[0] < bbox[2] and bbox[1] < bbox[3]):
            raise MapError(f"{path}: features span no area (bounds {_fmt_bbox(bbox)}); pass a bbox")
    elif not _intersects(bbox, data_bounds):
        raise MapError(f"{path}: bbox {_fmt_bbox(bbox)} does not intersect the data "
                       f"(lon/lat bounds {_fmt_bbox(data_bounds)})")
    georef, shape = _grid_or_error(path, bbox, res)
    mask = coastline.rasterize_lonlat_polygons(land, georef, shape, res)
    return GridMap(mask, res, georef, name=path.stem, attribution="")


def _as_float(values) -> np.ndarray:
    """Attribute column -> float array; None / non-numeric -> NaN (unknown)."""
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        pass
    out = np.full(len(values), np.nan)
    for i, v in enumerate(values):  # object columns may hold None (per feature, not cell)
        try:
            out[i] = float(v)
        except (TypeError, ValueError):
            pass
    return out
