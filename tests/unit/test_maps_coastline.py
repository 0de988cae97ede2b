"""Tests of the built-in Portsmouth map, map_from_bbox and lon/lat polygon rasterisation."""

from __future__ import annotations

import hashlib
import sys
import time

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from usvswarm.errors import MapError
from usvswarm.maps import coastline
from usvswarm.maps.coastline import (
    map_from_bbox,
    portsmouth,
    portsmouth_info,
    portsmouth_polygons,
    rasterize_lonlat_polygons,
)
from usvswarm.maps.grid import GeoReference

SAFETY_M = 72.0


@pytest.fixture(autouse=True)
def _private_land_cache(monkeypatch, tmp_path):
    """Each test its own land-polygon cache: no hit from earlier runs, nothing left in ~/.cache."""
    monkeypatch.setenv("USVSWARM_CACHE_DIR", str(tmp_path / "usvswarm-cache"))


@pytest.fixture(scope="module")
def pmh():
    return portsmouth()


def _px_clearance_ok(grid, safety_m):
    clear = grid.clearance_m
    lab, _ = ndimage.label(clear >= safety_m, structure=np.ones((3, 3), bool))
    return clear, lab


# -- built-in map ----------------------------------------------------------------------------
def test_portsmouth_definition(pmh):
    assert pmh.shape == (800, 800)
    assert pmh.resolution_m == 3.6
    assert pmh.name == "portsmouth"
    assert pmh.attribution == "© OpenStreetMap contributors (ODbL)"
    assert pmh.extent_m == (0.0, 2880.0, 0.0, 2880.0)
    ref = pmh.georef
    assert (ref.x0_m, ref.y0_m) == (1440.0, 1440.0)
    info = portsmouth_info()
    assert (ref.lat0_deg, ref.lon0_deg) == (info["centre_lat_deg"], info["centre_lon_deg"])
    # the map centre is the projection centre
    lon, lat = pmh.xy_to_lonlat(1440.0, 1440.0)
    assert abs(lon - ref.lon0_deg) < 1e-9 and abs(lat - ref.lat0_deg) < 1e-9
    assert 0.4 < pmh.land.mean() < 0.7  # harbour mouth: roughly half land
    assert abs(pmh.land.mean() - info["land_fraction"]) < 1e-6  # same as when extracted


def test_portsmouth_is_fast_cached_and_read_only():
    portsmouth.cache_clear()
    coastline.portsmouth_info.cache_clear()
    t0 = time.perf_counter()
    g = portsmouth()
    elapsed = time.perf_counter() - t0
    assert elapsed < 2.0, f"portsmouth() took {elapsed:.2f} s"
    assert portsmouth() is g
    with pytest.raises(ValueError):
        g.land[0, 0] = not g.land[0, 0]


def test_portsmouth_provenance_and_shipped_file():
    info = portsmouth_info()
    assert info["licence"].startswith("ODbL")
    assert info["roaring_landmask_version"]
    assert info["extracted_utc"].endswith("Z")
    from importlib import resources

    wkb = resources.files("usvswarm.data").joinpath(coastline.PORTSMOUTH_WKB).read_bytes()
    assert 1_000 < len(wkb) < 100_000
    assert hashlib.sha256(wkb).hexdigest() == info["wkb_sha256"]
    polys = portsmouth_polygons()
    assert len(polys) == info["polygons"]
    w, s, e, n = info["clip_bbox_lonlat"]
    mw, ms, me, mn = info["map_bbox_lonlat"]
    assert w < mw and s < ms and e > me and n > mn  # clip box has a margin beyond the map
    b = shapely.total_bounds(polys)
    assert b[0] >= w - 1e-9 and b[1] >= s - 1e-9 and b[2] <= e + 1e-9 and b[3] <= n + 1e-9


def test_portsmouth_entrance_is_water_about_220_m_wide(pmh):
    x, y = pmh.lonlat_to_xy(-1.1105, 50.7900)
    assert pmh.contains_xy(x, y)
    assert not pmh.is_land_xy(x, y)
    # bottleneck between the approach and the harbour: largest clearance t keeping the
    # suggested start and goal connected; the passage width is about 2 t + one cell.
    route = portsmouth_info()["suggested_route"]
    (sc, sr), (gc, gr) = route["start_px"], route["goal_px"]
    clear = pmh.clearance_m
    lo, hi = 0.0, 300.0
    while hi - lo > 0.5:
        mid = 0.5 * (lo + hi)
        lab, _ = ndimage.label(clear >= mid, structure=np.ones((3, 3), bool))
        if lab[sr, sc] and lab[sr, sc] == lab[gr, gc]:
            lo = mid
        else:
            hi = mid
    width_m = 2 * lo + pmh.resolution_m
    assert 200.0 <= width_m <= 250.0, width_m
    # the bottleneck is at the entrance: within 150 m of 50.7900 N 1.1105 W
    lab, _ = ndimage.label(clear >= lo + 1.0, structure=np.ones((3, 3), bool))
    assert lab[sr, sc] != lab[gr, gc]
    assert pmh.clearance_at_xy(x, y)[0] > 80.0  # the point is mid-channel


def test_portsmouth_suggested_route_has_72_m_clearance_and_water_connection(pmh):
    route = portsmouth_info()["suggested_route"]
    (sc, sr), (gc, gr) = route["start_px"], route["goal_px"]
    clear, lab = _px_clearance_ok(pmh, SAFETY_M)
    assert clear[sr, sc] >= SAFETY_M and clear[gr, gc] >= SAFETY_M
    assert lab[sr, sc] != 0 and lab[sr, sc] == lab[gr, gc]
    assert sr > 600 and gr < 200  # start in the southern approach, goal north in the harbour
    # start south of the entrance, goal north of it, in lat/lon
    _, lat_s = pmh.xy_to_lonlat(*pmh.px_to_xy(sc, sr))
    _, lat_g = pmh.xy_to_lonlat(*pmh.px_to_xy(gc, gr))
    assert lat_s < 50.785 < 50.795 < lat_g


@pytest.mark.parametrize(
    ("lon", "lat", "is_land", "place"),
    [
        (-1.1040, 50.7930, True, "Old Portsmouth"),
        (-1.1220, 50.7945, True, "Gosport / Haslar"),
        (-1.1000, 50.7800, False, "approach south of Southsea"),
        (-1.1120, 50.8000, False, "inner harbour channel"),
    ],
)
def test_portsmouth_known_places(pmh, lon, lat, is_land, place):
    x, y = pmh.lonlat_to_xy(lon, lat)
    assert pmh.contains_xy(x, y), place
    assert pmh.is_land_xy(x, y) == is_land, place


def test_portsmouth_georef_round_trip(pmh):
    rng = np.random.default_rng(3)
    x = rng.uniform(0, 2880, 200)
    y = rng.uniform(0, 2880, 200)
    lon, lat = pmh.xy_to_lonlat(x, y)
    x2, y2 = pmh.lonlat_to_xy(lon, lat)
    assert np.max(np.hypot(x2 - x, y2 - y)) < 0.1
    lon2, lat2 = pmh.xy_to_lonlat(x2, y2)
    assert np.max(np.abs(lon2 - lon)) < 1e-6 and np.max(np.abs(lat2 - lat)) < 1e-6
    # metric scale: 2880 m of map is ~2880 m on the ground (tmerc, k = 1 at the centre)
    from pyproj import Geod

    lon_e, lat_e = pmh.xy_to_lonlat([0.0, 2880.0], [1440.0, 1440.0])
    d = Geod(ellps="WGS84").inv(lon_e[0], lat_e[0], lon_e[1], lat_e[1])[2]
    assert abs(d - 2880.0) < 0.5


# -- rasterisation -----------------------------------------------------------------------------
REF = GeoReference(50.0, -1.0, 500.0, 500.0)  # 100 x 100 cells of 10 m


def _xy_box_lonlat(ref, x0, y0, x1, y1, n=40):
    """A polygon that is the map-frame rectangle [x0, x1] x [y0, y1], in lon/lat."""
    rect = shapely.segmentize(shapely.box(x0, y0, x1, y1), (x1 - x0) / n)
    coords = shapely.get_coordinates(rect)
    lon, lat = ref.xy_to_lonlat(coords[:, 0], coords[:, 1])
    return shapely.Polygon(np.column_stack([lon, lat]))


def _expected_box(shape, res, x0, y0, x1, y1):
    h, w = shape
    xc = (np.arange(w) + 0.5) * res
    yc = (h - np.arange(h) - 0.5) * res
    return ((yc > y0) & (yc < y1))[:, None] & ((xc > x0) & (xc < x1))[None, :]


def test_rasterize_box_analytic():
    poly = _xy_box_lonlat(REF, 101.0, 203.0, 449.0, 707.0)
    got = rasterize_lonlat_polygons([poly], REF, (100, 100), 10.0)
    want = _expected_box((100, 100), 10.0, 101.0, 203.0, 449.0, 707.0)
    assert got.dtype == bool and got.shape == (100, 100)
    assert np.array_equal(got, want)
    assert got.sum() == 35 * 51  # cols: centres 105..445; rows: centres 205..705


def test_rasterize_hole_multipolygon_collection_and_non_polygons():
    outer = _xy_box_lonlat(REF, 0.0, 0.0, 1000.0, 1000.0)
    hole = _xy_box_lonlat(REF, 400.0, 400.0, 600.0, 600.0)
    ring = shapely.Polygon(outer.exterior, [hole.exterior])
    island = _xy_box_lonlat(REF, 480.0, 480.0, 520.0, 520.0)
    lon, lat = REF.xy_to_lonlat(500.0, 500.0)
    coll = shapely.GeometryCollection([shapely.MultiPolygon([ring]), shapely.Point(lon, lat),
                                       shapely.LineString([(lon, lat), (lon + 1e-3, lat)])])
    got = rasterize_lonlat_polygons([coll, island], REF, (100, 100), 10.0)
    want = _expected_box((100, 100), 10.0, 0, 0, 1000, 1000) & ~_expected_box(
        (100, 100), 10.0, 400, 400, 600, 600) | _expected_box((100, 100), 10.0, 480, 480, 520, 520)
    assert np.array_equal(got, want)
    assert got[50, 50] and not got[45, 45]  # island in the lake, lake in the land


def test_rasterize_empty_and_outside_and_single_geometry():
    assert not rasterize_lonlat_polygons([], REF, (10, 20), 10.0).any()
    assert not rasterize_lonlat_polygons(None, REF, (10, 20), 10.0).any()
    far = shapely.box(10.0, 10.0, 11.0, 11.0)  # lon/lat far away from the map
    assert not rasterize_lonlat_polygons(far, REF, (10, 20), 10.0).any()
    everything = shapely.box(-2.0, 49.0, 0.0, 51.0)
    assert rasterize_lonlat_polygons(everything, REF, (10, 20), 10.0).all()


def test_rasterize_invalid_polygon_is_repaired():
    # a bow-tie (self-intersecting) polygon: make_valid turns it into two triangles
    x0, x1, y0, y1 = 100.0, 900.0, 100.0, 900.0
    lon, lat = REF.xy_to_lonlat([x0, x1, x1, x0], [y0, y1, y0, y1])
    bowtie = shapely.Polygon(np.column_stack([lon, lat]))
    assert not bowtie.is_valid
    got = rasterize_lonlat_polygons([bowtie], REF, (100, 100), 10.0)
    assert got[50, 20] and got[50, 80] and not got[10, 50] and not got[90, 50]


@pytest.mark.parametrize(
    "bad", [dict(shape=(0, 5)), dict(shape="ab"), dict(resolution_m=-1.0),
            dict(resolution_m=float("nan")), dict(shape=(10_000, 10_000))]
)
def test_rasterize_rejects_bad_grids(bad):
    kw = dict(shape=(10, 10), resolution_m=10.0) | bad
    with pytest.raises(MapError):
        rasterize_lonlat_polygons([], REF, **kw)


def test_rasterize_rejects_non_geometries():
    with pytest.raises(MapError, match="shapely"):
        rasterize_lonlat_polygons([(0, 0), (1, 1)], REF, (10, 10), 10.0)


@settings(max_examples=25, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-200, 1100), st.floats(-200, 1100), st.floats(5, 600),
                  st.floats(5, 600)),
        min_size=1, max_size=4,
    ),
    st.sampled_from([7.0, 10.0, 23.5]),
)
def test_rasterize_matches_brute_force(boxes, res):
    """Per-polygon windows give exactly the brute-force centre-in-polygon mask."""
    shape = (int(1000 // res), int(1300 // res))
    ref = GeoReference(50.5, -1.2, shape[1] * res / 2, shape[0] * res / 2)
    polys = [_xy_box_lonlat(ref, x, y, x + dx, y + dy, n=8) for x, y, dx, dy in boxes]
    got = rasterize_lonlat_polygons(polys, ref, shape, res)
    h, w = shape
    xc, yc = np.meshgrid((np.arange(w) + 0.5) * res, (h - np.arange(h) - 0.5) * res)
    lon, lat = ref.xy_to_lonlat(xc.ravel(), yc.ravel())
    brute = shapely.contains_xy(shapely.union_all(polys), lon, lat).reshape(shape)
    # centres within ~1 mm of an edge may differ between lon/lat and projected tests
    differ = got != brute
    if differ.any():
        edges = shapely.boundary(shapely.union_all(polys))
        d_deg = shapely.distance(edges, shapely.points(lon.reshape(shape)[differ],
                                                       lat.reshape(shape)[differ]))
        assert np.all(d_deg < 1e-7)


# -- map_from_bbox ---------------------------------------------------------------------------
def test_map_from_bbox_shape_georef_and_land():
    # land everywhere west of lon -1.005
    g = map_from_bbox(-1.01, 50.0, -1.0, 50.01, 5.0, polygons=[shapely.box(-2, 49, -1.005, 51)])
    from pyproj import Geod

    geod = Geod(ellps="WGS84")
    w_m = geod.inv(-1.01, 50.005, -1.0, 50.005)[2]
    h_m = geod.inv(-1.005, 50.0, -1.005, 50.01)[2]
    assert abs(g.width - w_m / 5.0) <= 1 and abs(g.height - h_m / 5.0) <= 1
    assert g.georef.lat0_deg == pytest.approx(50.005) and g.georef.lon0_deg == pytest.approx(-1.005)
    assert (g.georef.x0_m, g.georef.y0_m) == (g.width * 2.5, g.height * 2.5)
    assert g.land[:, : g.width // 2 - 1].all() and not g.land[:, g.width // 2 + 1 :].any()
    lon, lat = g.xy_to_lonlat(0.0, 0.0)  # SW corner ~ bbox corner
    assert abs(lon + 1.01) < 1e-4 and abs(lat - 50.0) < 1e-4


def test_map_from_bbox_matches_builtin_map():
    info = portsmouth_info()
    g = map_from_bbox(*info["map_bbox_lonlat"], 3.6, polygons=portsmouth_polygons())
    assert abs(g.width - 800) <= 2 and abs(g.height - 800) <= 2
    assert abs(g.land.mean() - portsmouth().land.mean()) < 0.01


@pytest.mark.parametrize(
    ("bbox", "res", "match"),
    [
        ((-1.0, 50.0, -1.1, 50.1), 5.0, "ordered"),
        ((-1.0, 50.1, -0.9, 50.0), 5.0, "ordered"),
        ((-181.0, 50.0, -0.9, 50.1), 5.0, "-181"),
        ((-1.0, 50.0, -0.9, 95.0), 5.0, "95"),
        ((-1.0, float("nan"), -0.9, 50.1), 5.0, "nan"),
        ((-1.0, 50.0, 1.0, 50.1), 50.0, "km"),  # ~143 km wide
        ((-1.0, 50.0, -0.5, 50.4), 1.0, "cells"),  # 36 km x 44 km at 1 m
        ((-1.0, 50.0, -0.9, 50.1), -3.0, "-3.0"),
        ((-1.0, 50.0, -0.9, 50.1), "fine", "fine"),
    ],
)
def test_map_from_bbox_rejects(bbox, res, match):
    with pytest.raises(MapError, match=match):
        map_from_bbox(*bbox, res, polygons=[])


def test_map_from_bbox_without_roaring_landmask(monkeypatch):
    coastline._osm_land_index.cache_clear()
    monkeypatch.setitem(sys.modules, "roaring_landmask", None)  # import fails
    with pytest.raises(MapError, match=r"pip install roaring-landmask"):
        map_from_bbox(-1.12, 50.78, -1.10, 50.80, 10.0)
    coastline._osm_land_index.cache_clear()


def test_map_from_bbox_real_osm_matches_shipped_extract():
    """The full OSM data (~10 s, ~1 GB) rasterises to exactly the shipped Portsmouth extract."""
    info = portsmouth_info()
    g = map_from_bbox(*info["map_bbox_lonlat"], 3.6)
    ref = map_from_bbox(*info["map_bbox_lonlat"], 3.6, polygons=portsmouth_polygons())
    assert g.attribution == coastline.OSM_ATTRIBUTION
    assert np.array_equal(g.land, ref.land)
