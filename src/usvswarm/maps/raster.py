"""Raster map files: images, NumPy masks (with their JSON sidecar) and GeoTIFF.

Land rules: image greyscale < 128 is land (row 0 north); ``.npy`` True/1 is land; GeoTIFF
band 1 != 0 is land, nodata and cells outside the raster are land (unknown = not
navigable), resampled (nearest) onto a local tmerc grid. See :mod:`usvswarm.maps.io`.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np

from usvswarm.errors import MapError
from usvswarm.maps import coastline
from usvswarm.maps.grid import GeoReference, GridMap
from usvswarm.validate import positive

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".gif")
GEOTIFF_SUFFIXES = (".tif", ".tiff")
SIDECAR_FORMAT = "usvswarm-map"
LAND_THRESHOLD = 128  # greyscale value below which an image pixel is land
TAG_NAME = "USVSWARM_NAME"
TAG_ATTRIBUTION = "USVSWARM_ATTRIBUTION"


def resolution(value, path, required: bool) -> float | None:
    """``resolution_m`` of a map file: a positive number of metres (MapError naming the file)."""
    if value is None:
        if required:
            raise MapError(f"{path}: resolution_m is required for this file type")
        return None
    return positive("resolution_m", value, where=path, unit="metres", error=MapError)


# -- sidecar ---------------------------------------------------------------------------------
def sidecar_path(path: Path) -> Path:
    return path.with_name(path.name + ".json")


def is_sidecar(data) -> bool:
    return isinstance(data, dict) and data.get("format") == SIDECAR_FORMAT


def _read_sidecar(path: Path) -> dict | None:
    side = sidecar_path(path)
    if not side.exists():
        return None
    try:
        data = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MapError(f"{side}: unreadable map sidecar ({exc})") from None
    if not is_sidecar(data):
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


def georef_dict(ref: GeoReference | None):
    if ref is None:
        return None
    return {"lat0_deg": ref.lat0_deg, "lon0_deg": ref.lon0_deg, "x0_m": ref.x0_m, "y0_m": ref.y0_m}


def raster_grid(land: np.ndarray, path: Path, resolution_m) -> GridMap:
    """GridMap for an image/npy mask: resolution and georef from the sidecar if present."""
    side = _read_sidecar(path)
    res = resolution(resolution_m, path, required=side is None)
    name, attribution, georef = path.stem, "", None
    if side is not None:
        where = sidecar_path(path)
        side_res = resolution(side.get("resolution_m"), where, required=True)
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


def json_sidecar_target(path: Path) -> Path | None:
    """If ``path`` is a usvswarm sidecar, the map file it describes; else None (GeoJSON)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MapError(f"{path}: not valid JSON/GeoJSON ({exc})") from None
    if not is_sidecar(data):
        return None
    target = path.with_name(path.name[: -len(".json")])
    if not target.exists():
        raise MapError(f"{path}: is a map sidecar, but the map file {target.name} is missing")
    return target


# -- readers ---------------------------------------------------------------------------------
def read_image(path: Path) -> np.ndarray:
    """Land mask of an image; refused before decoding above ``coastline.MAX_CELLS`` pixels."""
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():  # the size is checked here, before any decoding
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as img:
                w, h = img.size
                if w * h > coastline.MAX_CELLS:
                    raise MapError(_too_large(path, w, h))
                grey = np.asarray(img.convert("L"))
    except MapError:
        raise
    except Image.DecompressionBombError as exc:  # over Pillow's own limit: header says so
        raise MapError(f"{path}: image too large to decode safely ({exc}); the limit is "
                       f"{coastline.MAX_CELLS:,} cells") from None
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise MapError(f"{path}: not a readable image ({exc})") from None
    if grey.ndim != 2 or grey.size == 0:
        raise MapError(f"{path}: image has no pixels (shape {grey.shape})")
    return grey < LAND_THRESHOLD


def _too_large(path, w: int, h: int) -> str:
    return (f"{path}: image is {w} x {h} = {w * h:,} pixels; the limit is "
            f"{coastline.MAX_CELLS:,} cells: downsample it (each pixel is one map cell)")


def read_npy(path: Path) -> np.ndarray:
    try:
        arr = np.load(path, allow_pickle=False, mmap_mode="r")  # header first: size check
    except (OSError, ValueError, EOFError) as exc:
        raise MapError(f"{path}: not a readable .npy array ({exc})") from None
    if not isinstance(arr, np.ndarray) or arr.ndim != 2 or arr.size == 0:
        raise MapError(f"{path}: mask must be a non-empty 2-D array, got shape {getattr(arr, 'shape', None)}")
    if arr.size > coastline.MAX_CELLS:
        raise MapError(f"{path}: mask is {arr.shape[0]} x {arr.shape[1]} = {arr.size:,} cells; "
                       f"the limit is {coastline.MAX_CELLS:,}: downsample it")
    try:
        arr = np.array(arr)  # into memory (the file may change or go away later)
    except (OSError, ValueError) as exc:
        raise MapError(f"{path}: not a readable .npy array ({exc})") from None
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


def load_geotiff(path: Path, resolution_m, bbox) -> GridMap:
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
            if not coastline.bboxes_intersect(bbox, lonlat):
                raise MapError(f"{path}: bbox {coastline.fmt_bbox(bbox)} does not intersect the raster "
                               f"(lon/lat bounds {coastline.fmt_bbox(lonlat)})")
            georef, shape = coastline.grid_for_file(path, bbox, res)
        else:
            arc_m = coastline.parallel_arc_m(lat0, lonlat[2] - lonlat[0])
            if arc_m > coastline.MAX_EXTENT_M:  # tmerc folds global/antimeridian extents
                raise MapError(f"{path}: raster spans longitudes {lonlat[0]:.4f}..{lonlat[2]:.4f}"
                               f" ({arc_m / 1e3:,.1f} km at latitude {lat0:.4f}); the limit is "
                               f"{coastline.MAX_EXTENT_M / 1e3:.0f} km: pass a bbox")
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
    name = tags.get(TAG_NAME, path.stem)
    return GridMap(land, res, georef, name=name, attribution=tags.get(TAG_ATTRIBUTION, ""))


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


# -- writers ---------------------------------------------------------------------------------
def write_npy(grid: GridMap, tmp: str) -> None:
    with open(tmp, "wb") as fh:
        np.save(fh, np.asarray(grid.land, dtype=bool), allow_pickle=False)


def write_png(grid: GridMap, tmp: str) -> None:
    from PIL import Image

    img = np.where(grid.land, 0, 255).astype(np.uint8)
    Image.fromarray(img, mode="L").save(tmp, format="PNG")


def write_geotiff(grid: GridMap, tmp: str) -> None:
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
        dst.update_tags(**{TAG_NAME: grid.name, TAG_ATTRIBUTION: grid.attribution})


