"""Vector map files: GeoJSON, Shapefile, GeoPackage, FlatGeobuf and S-57 charts.

Polygons are land; the grid covers ``bbox`` (lon/lat) or the features' bounds. S-57
``LNDARE`` is land; with ``draught_m``, ``DEPARE``/``DRGARE`` areas whose ``DRVAL1``
(minimum depth, m) is below the draught, or unknown, are not navigable either.
See :mod:`usvswarm.maps.io`.

Invalid polygons (decision): self-intersecting rings (a bowtie, a figure-eight coast, a hole
crossing its shell), nested or duplicate shells and holes that cut a polygon apart are
repaired with GEOS ``make_valid(method="structure")``: the land is the union of the shells
minus the union of the holes, split at the crossings; that is the area the rings enclose,
nothing is invented. Other defects (a ring that is not closed or has fewer than 4 positions,
a hole outside its shell, nested holes, bad coordinates) have no single sound reading: the
file is refused with one line naming the layer, the feature (FID) and the defect.
A layer whose longitudes span -180..180 (global data, or features crossing the antimeridian)
is refused by the grid's width check unless a ``bbox`` selects a local area.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from usvswarm.errors import MapError
from usvswarm.maps import coastline
from usvswarm.maps.grid import GridMap

VECTOR_SUFFIXES = (".geojson", ".json", ".shp", ".gpkg", ".fgb")
S57_SUFFIXES = (".000",)
DEPTH_LAYERS = ("DEPARE", "DRGARE")  # S-57 depth area, dredged area (attribute DRVAL1)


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
        with warnings.catch_warnings():  # GDAL's notes on stderr would break the one-line rule
            warnings.simplefilter("ignore")
            meta, fids, wkb, fields = read(path, layer=layer, columns=list(columns), bbox=filt,
                                           return_fids=True)
    except Exception as exc:
        raise MapError(f"{path}: cannot read layer {layer!r} ({exc})") from None
    if wkb is None:
        raise MapError(f"{path}: layer {layer!r} has no geometry")
    geoms = _checked_geometries(path, layer, wkb, fids)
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


# GEOS validity reasons a repair reads one way only (the rings' enclosed area); see module doc
_REPAIRABLE = ("Self-intersection", "Ring Self-intersection", "Nested shells", "Duplicate Rings",
               "Interior is disconnected")


def _checked_geometries(path: Path, layer: str, wkb, fids):
    """Shapely geometries of a layer: unreadable ones refused, repairable polygons repaired."""
    import shapely

    geoms = shapely.from_wkb(wkb, on_invalid="ignore")
    given = np.array([b is not None for b in wkb], dtype=bool)
    broken = np.flatnonzero(given & shapely.is_missing(geoms))
    if broken.size:
        i = int(broken[0])
        try:
            shapely.from_wkb(wkb[i], on_invalid="raise")
            reason = "unreadable geometry"
        except Exception as exc:  # GEOSException: the reason, e.g. ring not closed
            reason = str(exc).split(": ", 1)[-1].strip().rstrip(".")
        _refuse(path, layer, fids, i, reason, broken.size)
    polygonal = np.isin(shapely.get_type_id(geoms), (3, 6)) & ~shapely.is_empty(geoms)
    bad = np.flatnonzero(polygonal & ~shapely.is_valid(geoms))
    if bad.size == 0:
        return geoms
    reasons = shapely.is_valid_reason(geoms[bad])
    for i, reason in zip(bad.tolist(), reasons.tolist()):
        if not str(reason).startswith(_REPAIRABLE):
            _refuse(path, layer, fids, i, reason, bad.size)
    fixed = shapely.make_valid(geoms[bad], method="structure", keep_collapsed=False)
    for i, g, reason in zip(bad.tolist(), fixed.tolist(), reasons.tolist()):
        if shapely.area(g) <= 0.0:
            _refuse(path, layer, fids, i, f"{reason}; no area is left after repair", bad.size)
    geoms = geoms.copy()
    geoms[bad] = fixed
    return geoms


def _refuse(path, layer, fids, i, reason, count):
    import re

    fid = fids[i] if fids is not None and len(fids) > i else i
    reason = re.sub(r"\[(\S+) (\S+)\]$", r" near (\1, \2)", str(reason))
    more = f" ({count} invalid features in all)" if count > 1 else ""
    raise MapError(f"{path}: layer {layer!r}, feature {fid}: invalid polygon ({reason}); "
                   f"fix or remove it{more}")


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


def load_vector(path, res, bbox, draught_m, layer, is_s57) -> GridMap:
    layers = _list_layers(path)
    upper = {name.upper(): name for name in layers}
    chart = is_s57 or ("LNDARE" in upper and layer is None)
    bounds = []
    if chart:
        if "LNDARE" not in upper:
            raise MapError(f"{path}: chart has no LNDARE (land area) layer; layers: {layers}")
        land, _, b = _read_layer(path, upper["LNDARE"], bbox=bbox)
        bounds.append(b)
        depth_layers = [upper[n] for n in DEPTH_LAYERS if n in upper]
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
            raise MapError(f"{path}: features span no area (bounds {coastline.fmt_bbox(bbox)}); pass a bbox")
    elif not coastline.bboxes_intersect(bbox, data_bounds):
        raise MapError(f"{path}: bbox {coastline.fmt_bbox(bbox)} does not intersect the data "
                       f"(lon/lat bounds {coastline.fmt_bbox(data_bounds)})")
    georef, shape = coastline.grid_for_file(path, bbox, res)
    near = coastline.grid_lonlat_bounds(georef, shape, res)
    mask = coastline.rasterize_lonlat_polygons(_clip_far(land, near), georef, shape, res)
    return GridMap(mask, res, georef, name=path.stem, attribution="")


FAR_DEG = 30.0  # polygons reaching this far (lon) beyond the grid are cut in lon/lat first


def _clip_far(polys, bbox):
    """Cut polygons reaching ``FAR_DEG`` beyond the grid's lon/lat ``bbox`` to that bbox + 10 %.

    The local tmerc folds points near the antipodal meridian (a ring along -180..180 would
    project to nonsense), so such polygons are clipped before projection; the cut edges lie
    just outside the grid, where chords and parallels differ by far less than a cell.
    Polygons that stay near the map are left exactly as they are.
    """
    import shapely

    if polys.size == 0:
        return polys
    b = shapely.bounds(polys)
    far = (b[:, 0] < bbox[0] - FAR_DEG) | (b[:, 2] > bbox[2] + FAR_DEG)
    if not far.any():
        return polys
    w, s, e, n = bbox
    mx, my = 0.1 * (e - w) + 1e-6, 0.1 * (n - s) + 1e-6
    cut = shapely.clip_by_rect(polys[far], max(-180.0, w - mx), max(-90.0, s - my),
                               min(180.0, e + mx), min(90.0, n + my))
    return np.concatenate([polys[~far], coastline.polygon_parts(cut)])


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
