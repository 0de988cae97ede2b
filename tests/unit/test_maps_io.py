"""Tests of map file loading/saving (images, .npy, GeoTIFF, vector land, S-57 charts)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from usvswarm.errors import MapError
from usvswarm.maps import io as mio
from usvswarm.maps.coastline import portsmouth
from usvswarm.maps.grid import GeoReference, GridMap
from usvswarm.maps.io import load_map, save_map, save_mask_npy

# A small real-world-like area near Portsmouth (lon/lat), land = west half + an island.
BBOX = (-1.12, 50.78, -1.10, 50.79)
WEST_LAND = shapely.box(-1.13, 50.77, -1.11, 50.80)
ISLAND = shapely.box(-1.1045, 50.7840, -1.1025, 50.7860)


def _small_grid(georef=True):
    land = np.zeros((30, 40), bool)
    land[:, :12] = True
    land[5:9, 30:35] = True
    ref = GeoReference(50.79, -1.11, 40 * 5.0 / 2, 30 * 5.0 / 2) if georef else None
    return GridMap(land, 5.0, ref, name="small", attribution="test data")


def _no_temp_files(folder):
    return [p.name for p in folder.iterdir() if p.name.startswith(".")] == []


# -- images ------------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".png", ".bmp", ".gif", ".jpg"])
def test_image_land_is_dark_and_row0_is_north(tmp_path, suffix):
    from PIL import Image

    img = np.full((20, 30), 255, np.uint8)
    img[:5, :] = 0  # north strip black = land
    img[10:15, 20:] = 40  # dark grey block = land
    path = tmp_path / f"m{suffix}"
    Image.fromarray(img, mode="L").save(path)
    g = load_map(path, resolution_m=2.0)
    assert g.shape == (20, 30) and g.resolution_m == 2.0 and g.georef is None
    assert g.name == "m"
    want = img < 128
    if suffix == ".jpg":  # lossy: compare away from edges
        assert (g.land == want).mean() > 0.97
    else:
        assert np.array_equal(g.land, want)
    assert g.is_land_xy(1.0, 39.0)  # north-west corner (y = H * res - 1) is land
    assert not g.is_land_xy(1.0, 1.0)


def test_image_threshold_and_colour(tmp_path):
    from PIL import Image

    rgb = np.zeros((2, 3, 3), np.uint8)
    rgb[0, 0] = (127, 127, 127)  # land
    rgb[0, 1] = (128, 128, 128)  # water
    rgb[0, 2] = (0, 0, 255)  # pure blue: luma 29 -> land
    rgb[1, :] = 255
    path = tmp_path / "c.png"
    Image.fromarray(rgb, mode="RGB").save(path)
    g = load_map(path, 1.0)
    assert g.land.tolist() == [[True, False, True], [False, False, False]]


def test_image_needs_resolution_or_sidecar(tmp_path):
    from PIL import Image

    path = tmp_path / "a.png"
    Image.fromarray(np.zeros((4, 4), np.uint8)).save(path)
    with pytest.raises(MapError, match="resolution_m is required"):
        load_map(path)
    for bad in (-1.0, 0.0, float("inf"), "x"):
        with pytest.raises(MapError, match=str(bad)[:3]) as exc:
            load_map(path, resolution_m=bad)
        assert str(path) in str(exc.value)


def test_not_an_image_missing_and_unsupported(tmp_path):
    fake = tmp_path / "fake.png"
    fake.write_text("this is not a png")
    with pytest.raises(MapError, match="fake.png: not a readable image"):
        load_map(fake, 1.0)
    with pytest.raises(MapError, match="does not exist"):
        load_map(tmp_path / "nothere.png", 1.0)
    (tmp_path / "m.xyz").write_text("1")
    with pytest.raises(MapError, match="unsupported map file type '.xyz'"):
        load_map(tmp_path / "m.xyz", 1.0)
    with pytest.raises(MapError, match="not a file"):
        (tmp_path / "dir.png").mkdir()
        load_map(tmp_path / "dir.png", 1.0)


def test_raster_rejects_geo_options(tmp_path):
    path = tmp_path / "m.npy"
    np.save(path, np.zeros((3, 3), bool))
    with pytest.raises(MapError, match="bbox"):
        load_map(path, 1.0, bbox=BBOX)
    with pytest.raises(MapError, match="draught_m"):
        load_map(path, 1.0, draught_m=2.0)


# -- npy + sidecar -----------------------------------------------------------------------------
def test_npy_bool_and_01(tmp_path):
    m = np.zeros((5, 6), bool)
    m[1, 2] = True
    np.save(tmp_path / "b.npy", m)
    np.save(tmp_path / "i.npy", m.astype(np.uint8))
    np.save(tmp_path / "f.npy", m.astype(float))
    for name in ("b", "i", "f"):
        g = load_map(tmp_path / f"{name}.npy", 3.0)
        assert np.array_equal(g.land, m) and g.resolution_m == 3.0


@pytest.mark.parametrize(
    ("arr", "match"),
    [
        (np.array([[0, 2], [1, 0]]), r"only 0/1 .*\[2\]"),
        (np.zeros((2, 2, 2)), "2-D"),
        (np.array([[0.0, np.nan]]), "0/1"),
        (np.array([["a", "b"]]), "dtype"),
    ],
)
def test_npy_bad_values(tmp_path, arr, match):
    np.save(tmp_path / "x.npy", arr)
    with pytest.raises(MapError, match=match):
        load_map(tmp_path / "x.npy", 1.0)


def test_npy_pickled_or_corrupt(tmp_path):
    np.save(tmp_path / "o.npy", np.array([[{}, None]], dtype=object), allow_pickle=True)
    with pytest.raises(MapError, match="o.npy: not a readable .npy"):
        load_map(tmp_path / "o.npy", 1.0)
    (tmp_path / "c.npy").write_bytes(b"\x93NUMPY garbage")
    with pytest.raises(MapError, match="c.npy"):
        load_map(tmp_path / "c.npy", 1.0)


@pytest.mark.parametrize("suffix", [".npy", ".png"])
def test_save_load_round_trip_with_sidecar(tmp_path, suffix):
    g = _small_grid()
    path = save_map(g, tmp_path / f"map{suffix}")
    side = json.loads((tmp_path / f"map{suffix}.json").read_text())
    assert side["format"] == "usvswarm-map" and side["shape"] == [30, 40]
    back = load_map(path)  # resolution and georef from the sidecar
    assert np.array_equal(back.land, g.land)
    assert back.resolution_m == 5.0 and back.georef == g.georef
    assert back.name == "small" and back.attribution == "test data"
    # same resolution given explicitly is fine; a contradicting one is an error
    assert load_map(path, 5.0).resolution_m == 5.0
    with pytest.raises(MapError, match="contradicts"):
        load_map(path, 4.0)
    # loading the sidecar itself loads the map it describes
    assert np.array_equal(load_map(tmp_path / f"map{suffix}.json").land, g.land)
    assert _no_temp_files(tmp_path)


def test_save_without_georef_and_mask_npy(tmp_path):
    g = _small_grid(georef=False)
    save_mask_npy(g, tmp_path / "run_map.npy")
    back = load_map(tmp_path / "run_map.npy")
    assert back.georef is None and np.array_equal(back.land, g.land)
    assert np.load(tmp_path / "run_map.npy").dtype == bool
    with pytest.raises(MapError, match="no georeference"):
        save_map(g, tmp_path / "x.tif")
    with pytest.raises(MapError, match=".npy"):
        save_mask_npy(g, tmp_path / "x.png")


def test_save_rejects_bad_targets(tmp_path):
    g = _small_grid()
    with pytest.raises(MapError, match="'.jpg'"):
        save_map(g, tmp_path / "m.jpg")
    with pytest.raises(MapError, match="does not exist"):
        save_map(g, tmp_path / "nofolder" / "m.npy")
    with pytest.raises(MapError, match="GridMap"):
        save_map(np.zeros((3, 3)), tmp_path / "m.npy")


def test_sidecar_shape_mismatch_and_bad_sidecar(tmp_path):
    g = _small_grid()
    save_map(g, tmp_path / "m.npy")
    np.save(tmp_path / "m.npy", np.zeros((3, 3), bool))  # replaced without its sidecar
    with pytest.raises(MapError, match="differs from the sidecar"):
        load_map(tmp_path / "m.npy")
    np.save(tmp_path / "n.npy", np.zeros((3, 3), bool))
    (tmp_path / "n.npy.json").write_text("{not json")
    with pytest.raises(MapError, match="n.npy.json: unreadable"):
        load_map(tmp_path / "n.npy")


def test_failed_save_keeps_old_file_and_leaves_no_temp(tmp_path, monkeypatch):
    g = _small_grid()
    path = save_map(g, tmp_path / "m.npy")
    before = path.read_bytes()

    def broken(grid, tmp):
        with open(tmp, "wb") as fh:
            fh.write(b"half")
        raise OSError("disk full")

    monkeypatch.setattr(mio, "write_npy", broken)
    with pytest.raises(MapError, match="disk full"):
        save_map(g.with_land(~g.land), path)
    assert path.read_bytes() == before
    assert _no_temp_files(tmp_path)


@settings(max_examples=20, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 12), st.integers(1, 12))),
       st.floats(0.1, 50.0), st.sampled_from([".npy", ".png"]))
def test_round_trip_property(tmp_path_factory, land, res, suffix):
    folder = tmp_path_factory.mktemp("rt")
    g = GridMap(land, res)
    back = load_map(save_map(g, folder / f"x{suffix}"))
    assert np.array_equal(back.land, land) and back.resolution_m == res


# -- GeoTIFF -----------------------------------------------------------------------------------
def _write_tif(path, data, crs, transform, nodata=None):
    import rasterio

    with rasterio.open(path, "w", driver="GTiff", height=data.shape[0], width=data.shape[1],
                       count=1, dtype=data.dtype, crs=crs, transform=transform,
                       nodata=nodata) as dst:
        dst.write(data, 1)


def test_geotiff_round_trip_portsmouth(tmp_path):
    g = portsmouth()
    path = save_map(g, tmp_path / "pmh.tif")
    assert not (tmp_path / "pmh.tif.json").exists()
    back = load_map(path)
    assert back.shape == (800, 800) and back.resolution_m == pytest.approx(3.6)
    assert np.array_equal(back.land, g.land)
    assert back.name == "portsmouth" and back.attribution == g.attribution
    assert abs(back.georef.lat0_deg - g.georef.lat0_deg) < 1e-6
    assert abs(back.georef.lon0_deg - g.georef.lon0_deg) < 1e-6
    # the same lon/lat lands on the same map metres (within 0.1 m) in both maps
    lon, lat = np.array([-1.1105, -1.12, -1.09]), np.array([50.79, 50.80, 50.78])
    x1, y1 = g.lonlat_to_xy(lon, lat)
    x2, y2 = back.lonlat_to_xy(lon, lat)
    assert np.max(np.hypot(x2 - x1, y2 - y1)) < 0.1
    lon2, lat2 = back.xy_to_lonlat(x2, y2)
    assert np.max(np.abs(lon2 - lon)) < 1e-6 and np.max(np.abs(lat2 - lat)) < 1e-6
    import rasterio

    with rasterio.open(path) as ds:
        assert ds.crs.to_dict()["proj"] == "tmerc" and ds.transform.a == pytest.approx(3.6)
        assert ds.read(1).max() == 1


def test_geotiff_lonlat_raster_with_nodata(tmp_path):
    from rasterio.transform import from_bounds

    w, s, e, n = BBOX
    data = np.zeros((100, 200), np.uint8)  # 1e-4 deg pixels: ~7 m x 11 m
    data[:, :50] = 1  # west quarter land (lon < -1.115)
    data[40:60, 150:170] = 7  # any non-zero value is land (lon -1.105..-1.103)
    data[0:10, 100:110] = 255  # nodata -> land (unknown)
    _write_tif(tmp_path / "ll.tif", data, "EPSG:4326", from_bounds(w, s, e, n, 200, 100),
               nodata=255)
    g = load_map(tmp_path / "ll.tif", resolution_m=5.0)
    assert g.resolution_m == 5.0 and g.georef is not None
    probe = {(-1.118, 50.785): True, (-1.112, 50.785): False, (-1.104, 50.785): True,
             (-1.1095, 50.7895): True, (-1.1095, 50.7850): False}
    for (lon, lat), want in probe.items():
        assert g.is_land_xy(*g.lonlat_to_xy(lon, lat)) == want, (lon, lat)
    assert 0.25 < g.land.mean() < 0.33
    default = load_map(tmp_path / "ll.tif")  # default: pixel size in metres (min of dx, dy)
    assert default.resolution_m == pytest.approx(7.04, abs=0.05)
    cropped = load_map(tmp_path / "ll.tif", 5.0, bbox=(-1.115, 50.781, -1.106, 50.789))
    assert not cropped.land[3:-3, 3:-3].any()  # all water inside that box
    with pytest.raises(MapError, match="does not intersect the raster"):
        load_map(tmp_path / "ll.tif", 5.0, bbox=(2.0, 50.0, 2.1, 50.1))


def test_geotiff_projected_utm(tmp_path):
    from pyproj import Transformer
    from rasterio.transform import from_origin

    tr = Transformer.from_crs("EPSG:4326", "EPSG:32630", always_xy=True)
    x0, y0 = tr.transform(-1.11, 50.79)
    data = np.zeros((60, 80), np.uint8)
    data[:, 40:] = 1  # east half land
    _write_tif(tmp_path / "utm.tif", data, "EPSG:32630",
               from_origin(round(x0) - 400, round(y0) + 300, 10.0, 10.0))
    g = load_map(tmp_path / "utm.tif")
    assert g.resolution_m == pytest.approx(10.0)
    assert abs(g.width - 80) <= 2 and abs(g.height - 60) <= 2
    frac_east = g.land[5:-5, g.width // 2 + 3 : -3].mean()
    frac_west = g.land[5:-5, 3 : g.width // 2 - 3].mean()
    assert frac_east == 1.0 and frac_west == 0.0


def test_geotiff_without_georeference_or_bad_crs(tmp_path):
    import rasterio
    from rasterio.transform import from_origin

    data = np.zeros((5, 5), np.uint8)
    with rasterio.open(tmp_path / "plain.tif", "w", driver="GTiff", height=5, width=5, count=1,
                       dtype="uint8") as dst:
        dst.write(data, 1)
    with pytest.raises(MapError, match="plain.tif: raster has no georeference"):
        load_map(tmp_path / "plain.tif", 1.0)
    _write_tif(tmp_path / "mars.tif", data, "IAU_2015:49910", from_origin(1000, 1000, 10, 10))
    with pytest.raises(MapError, match="mars.tif: CRS .* cannot be converted"):
        load_map(tmp_path / "mars.tif", 10.0)
    (tmp_path / "junk.tif").write_bytes(b"II*\x00garbage")
    with pytest.raises(MapError, match="junk.tif: not a readable GeoTIFF"):
        load_map(tmp_path / "junk.tif", 1.0)
    with pytest.raises(MapError, match="-2"):
        load_map(tmp_path / "mars.tif", -2.0)


# -- vector ------------------------------------------------------------------------------------
def _write_vector(path, geoms, crs="EPSG:4326", layer=None, fields=None, driver=None):
    from pyogrio.raw import write

    wkb = np.array([shapely.to_wkb(g) for g in geoms], dtype=object)
    names = list(fields or {})
    data = [np.asarray(v) for v in (fields or {}).values()]
    gtype = "Unknown" if any(g.geom_type != "Polygon" for g in geoms) else "Polygon"
    write(path, wkb, data, names, layer=layer, crs=crs, geometry_type=gtype, driver=driver,
          append=os.path.exists(path) and driver == "GPKG")


def _check_west_and_island(g):
    for (lon, lat), want in {(-1.115, 50.785): True, (-1.108, 50.785): False,
                             (-1.1035, 50.785): True, (-1.101, 50.789): False}.items():
        assert g.is_land_xy(*g.lonlat_to_xy(lon, lat)) == want, (lon, lat)


@pytest.mark.parametrize("suffix", [".geojson", ".json", ".gpkg", ".shp"])
def test_vector_land_polygons(tmp_path, suffix):
    path = tmp_path / f"land{suffix}"
    driver = {".json": "GeoJSON"}.get(suffix)
    _write_vector(path, [WEST_LAND, ISLAND], driver=driver)
    g = load_map(path, 5.0, bbox=BBOX)
    assert g.resolution_m == 5.0 and g.name == "land"
    assert abs(g.georef.lon0_deg + 1.11) < 1e-12 and abs(g.georef.lat0_deg - 50.785) < 1e-12
    _check_west_and_island(g)
    # fraction: west half of the bbox is land (lon < -1.11), plus the island
    assert 0.5 < g.land.mean() < 0.53


def test_vector_default_bbox_is_feature_bounds(tmp_path):
    path = tmp_path / "island.geojson"
    _write_vector(path, [ISLAND, shapely.box(-1.1005, 50.7890, -1.1000, 50.7895)])
    g = load_map(path, 2.0)
    lon, lat = g.xy_to_lonlat(*np.array(g.extent_m).reshape(2, 2))  # SW and NE corners
    assert abs(lon[0] + 1.1045) < 2e-5 and abs(lat[0] - 50.784) < 2e-5
    assert abs(lon[1] + 1.1000) < 2e-5 and abs(lat[1] - 50.7895) < 2e-5
    assert g.land[-5:, :5].all()  # island fills the SW corner


def test_vector_reprojected_from_british_national_grid(tmp_path):
    from pyproj import Transformer

    tr = Transformer.from_crs("EPSG:4326", "EPSG:27700", always_xy=True)
    bng = [shapely.transform(p, lambda c: np.column_stack(tr.transform(c[:, 0], c[:, 1])))
           for p in (shapely.segmentize(WEST_LAND, 1e-3), ISLAND)]
    _write_vector(tmp_path / "bng.gpkg", bng, crs="EPSG:27700", driver="GPKG")
    _write_vector(tmp_path / "ll.gpkg", [WEST_LAND, ISLAND], driver="GPKG")
    g = load_map(tmp_path / "bng.gpkg", 5.0, bbox=BBOX)
    ref = load_map(tmp_path / "ll.gpkg", 5.0, bbox=BBOX)
    _check_west_and_island(g)
    assert g.shape == ref.shape and (g.land != ref.land).mean() < 0.01


def test_vector_errors(tmp_path):
    _write_vector(tmp_path / "land.geojson", [WEST_LAND])
    with pytest.raises(MapError, match="resolution_m is required"):
        load_map(tmp_path / "land.geojson")
    with pytest.raises(MapError, match=r"bbox \(2.000000.* does not intersect the data"):
        load_map(tmp_path / "land.geojson", 5.0, bbox=(2.0, 50.0, 2.1, 50.1))
    with pytest.raises(MapError, match="ordered"):
        load_map(tmp_path / "land.geojson", 5.0, bbox=(-1.0, 50.0, -1.1, 50.1))
    with pytest.raises(MapError, match="km"):  # a 140 km x 111 km bbox is over the limit
        load_map(tmp_path / "land.geojson", 5.0, bbox=(-3.0, 50.0, -1.0, 51.0))
    with pytest.raises(MapError, match="draught_m"):
        load_map(tmp_path / "land.geojson", 5.0, draught_m=2.0)
    with pytest.raises(MapError, match="no layer 'coast'"):
        load_map(tmp_path / "land.geojson", 5.0, layer="coast")
    line = shapely.LineString([(-1.12, 50.78), (-1.10, 50.79)])
    _write_vector(tmp_path / "line.geojson", [line])
    with pytest.raises(MapError, match="no polygon"):
        load_map(tmp_path / "line.geojson", 5.0)
    (tmp_path / "bad.geojson").write_text("{ nope")
    with pytest.raises(MapError, match="bad.geojson"):
        load_map(tmp_path / "bad.geojson", 5.0)
    (tmp_path / "bad.json").write_text("{ nope")
    with pytest.raises(MapError, match="bad.json: not valid JSON"):
        load_map(tmp_path / "bad.json", 5.0)


def test_vector_unconvertible_crs_and_missing_prj(tmp_path):
    _write_vector(tmp_path / "mars.gpkg", [shapely.box(0, 0, 100, 100)], crs="IAU_2015:49910",
                  driver="GPKG")
    with pytest.raises(MapError, match="mars.gpkg: CRS .* cannot be converted"):
        load_map(tmp_path / "mars.gpkg", 5.0)
    _write_vector(tmp_path / "noprj.shp", [WEST_LAND], crs=None)
    with pytest.raises(MapError, match="no CRS"):
        load_map(tmp_path / "noprj.shp", 5.0)


# -- charts (S-57 logic, tested through a GPKG with S-57 layer names) --------------------------
@pytest.fixture
def chart(tmp_path):
    """LNDARE: west land; DEPARE: three depth bands (DRVAL1 0.5 m, 2.0 m, 10 m) + unknown."""
    path = tmp_path / "chart.gpkg"
    _write_vector(path, [WEST_LAND, ISLAND], layer="LNDARE", driver="GPKG")
    bands = [shapely.box(-1.11, 50.78, -1.108, 50.79), shapely.box(-1.108, 50.78, -1.106, 50.79),
             shapely.box(-1.106, 50.78, -1.100, 50.79), shapely.box(-1.100, 50.78, -1.09, 50.79)]
    _write_vector(path, bands, layer="DEPARE", driver="GPKG",
                  fields={"DRVAL1": np.array([0.5, 2.0, 10.0, np.nan])})
    return path


def test_chart_land_only_without_draught(chart):
    g = load_map(chart, 5.0, bbox=BBOX)
    _check_west_and_island(g)
    assert not g.is_land_xy(*g.lonlat_to_xy(-1.109, 50.785))


def test_chart_depth_areas_shallower_than_draught(chart):
    at = {-1.109: 0.5, -1.107: 2.0, -1.102: 10.0}
    for draught, shallow in ((0.4, ()), (1.0, (-1.109,)), (3.0, (-1.109, -1.107)),
                             (12.0, (-1.109, -1.107, -1.102))):
        g = load_map(chart, 5.0, bbox=BBOX, draught_m=draught)
        for lon, depth in at.items():
            blocked = g.is_land_xy(*g.lonlat_to_xy(lon, 50.7855))
            assert blocked == (lon in shallow), (draught, lon, depth)
    with pytest.raises(MapError, match="-1"):
        load_map(chart, 5.0, draught_m=-1.0)


def test_chart_depth_unknown_area_blocked(chart):
    g = load_map(chart, 5.0, bbox=(-1.12, 50.78, -1.095, 50.79), draught_m=0.1)
    assert g.is_land_xy(*g.lonlat_to_xy(-1.097, 50.785))  # DRVAL1 NULL
    assert not g.is_land_xy(*g.lonlat_to_xy(-1.1055, 50.785))  # 10 m deep
    assert g.is_land_xy(*g.lonlat_to_xy(-1.1035, 50.785))  # the island


def test_chart_needs_depare_for_draught(tmp_path):
    path = tmp_path / "landonly.gpkg"
    _write_vector(path, [WEST_LAND], layer="LNDARE", driver="GPKG")
    assert load_map(path, 5.0, bbox=BBOX).land.any()
    with pytest.raises(MapError, match="no DEPARE"):
        load_map(path, 5.0, bbox=BBOX, draught_m=2.0)


def test_s57_chart_without_lndare(tmp_path):
    """A real (empty) S-57 .000 written by GDAL's S57 driver has no LNDARE layer."""
    from pyogrio.raw import write

    path = tmp_path / "US5EMPTY.000"
    try:  # GDAL creates the dataset (DSID only), then refuses CreateLayer()
        write(path, np.array([shapely.to_wkb(WEST_LAND)], dtype=object), [], [],
              driver="S57", layer="LNDARE", crs="EPSG:4326", geometry_type="Polygon")
    except Exception:
        pass
    if not path.exists() or path.stat().st_size == 0:
        pytest.skip("GDAL S57 driver cannot create a file here")
    with pytest.raises(MapError, match="US5EMPTY.000: chart has no LNDARE"):
        load_map(path, 5.0)


def test_s57_not_a_chart(tmp_path):
    (tmp_path / "x.000").write_text("not iso 8211")
    with pytest.raises(MapError, match=r"x\.000"):
        load_map(tmp_path / "x.000", 5.0)


def test_vector_open_water_bbox_inside_the_data(tmp_path):
    """A bbox with no land inside a file's extent is open water, not an error."""
    path = tmp_path / "two.gpkg"
    far_east = shapely.box(-1.05, 50.70, -1.04, 50.71)
    _write_vector(path, [WEST_LAND, far_east], driver="GPKG")
    g = load_map(path, 10.0, bbox=(-1.09, 50.75, -1.07, 50.76))
    assert g.land.shape == (111, 141) and not g.land.any()
    # the same bbox against a file holding only lines is an error
    line = shapely.LineString([(-1.09, 50.75), (-1.07, 50.76)])
    _write_vector(tmp_path / "lines.gpkg", [line], driver="GPKG")
    with pytest.raises(MapError, match="only lines or points"):
        load_map(tmp_path / "lines.gpkg", 10.0, bbox=(-1.09, 50.75, -1.07, 50.76))
