"""Fuzz findings on map files (issue 10 item 4): each is one line on stderr and exit 2."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest
import shapely
from test_cli_errors import assert_one_line_error, run_cli

from usvswarm.errors import MapError
from usvswarm.maps import coastline
from usvswarm.maps.io import load_map


def _png_header_only(path, w, h):
    """A tiny PNG that claims w x h pixels (1-bit grey): what a decompression bomb looks like."""
    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(
            ">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    row = b"\x00" * (1 + (w + 7) // 8)
    idat = zlib.compress(row * 4, 9)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 1, 0, 0, 0, 0))
                     + chunk(b"IDAT", idat) + chunk(b"IEND", b""))
    return path


def _plan(path, *extra):
    return run_cli("plan", "--map", str(path), "--resolution-m", "20", "--start", "1,1",
                   "--goal", "5,5", "--out", str(path.parent / "o"), *extra)


def _geojson(path, *rings_per_feature):
    feats = [{"type": "Feature", "properties": {},
              "geometry": {"type": "Polygon", "coordinates": rings}} for rings in rings_per_feature]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return path


SQUARE = [[-1.0, 50.0], [-0.99, 50.0], [-0.99, 50.01], [-1.0, 50.01], [-1.0, 50.0]]


def test_image_over_pillows_bomb_limit(tmp_path):
    f = _png_header_only(tmp_path / "bomb.png", 20000, 20000)  # 4e8 px > 2 x Pillow's limit
    assert f.stat().st_size < 1000
    assert_one_line_error(_plan(f), "bomb.png", "too large", "25,000,000")


def test_image_over_the_cell_limit_is_refused_before_decoding(tmp_path):
    f = _png_header_only(tmp_path / "big.png", 10000, 10000)  # Pillow would only warn
    assert_one_line_error(_plan(f), "big.png", "10000 x 10000", "limit")
    with pytest.raises(MapError, match="6000 x 6000 = 36,000,000 pixels"):
        load_map(_png_header_only(tmp_path / "b2.png", 6000, 6000), 1.0)


def test_npy_over_the_cell_limit(tmp_path):
    f = tmp_path / "m.npy"
    np.lib.format.open_memmap(f, mode="w+", dtype=bool, shape=(6000, 6000)).flush()
    with pytest.raises(MapError, match="6000 x 6000 = 36,000,000 cells"):
        load_map(f, 1.0)


def test_unclosed_ring_is_refused_naming_the_feature(tmp_path):
    f = _geojson(tmp_path / "u.geojson", [SQUARE], [SQUARE[:-1]])
    res = _plan(f)
    assert_one_line_error(res, "u.geojson", "feature 1", "invalid polygon", "closed")
    assert "contains no features" not in res.stderr


def test_degenerate_ring_and_hole_outside_shell_are_refused(tmp_path):
    f = _geojson(tmp_path / "d.geojson", [[[-1.0, 50.0], [-0.99, 50.0], [-1.0, 50.0]]])
    with pytest.raises(MapError, match=r"feature 0: invalid polygon \(Too few points"):
        load_map(f, 20.0)
    hole = [[-2.0, 40.0], [-2.1, 40.0], [-2.1, 40.1], [-2.0, 40.0]]
    f = _geojson(tmp_path / "h.geojson", [SQUARE, hole])
    with pytest.raises(MapError, match=r"Hole lies outside shell near \(-2, 40\)"):
        load_map(f, 20.0)


def test_self_intersecting_polygon_is_repaired_to_the_area_its_rings_enclose(tmp_path):
    bowtie = [[-1.0, 50.0], [-0.99, 50.01], [-0.99, 50.0], [-1.0, 50.01], [-1.0, 50.0]]
    g = load_map(_geojson(tmp_path / "b.geojson", [bowtie]), 20.0)
    two = shapely.MultiPolygon([
        shapely.Polygon([(-1.0, 50.0), (-0.995, 50.005), (-1.0, 50.01)]),
        shapely.Polygon([(-0.99, 50.0), (-0.995, 50.005), (-0.99, 50.01)])])
    want = coastline.rasterize_lonlat_polygons([two], g.georef, g.shape, 20.0)
    assert np.array_equal(g.land, want) and 0.3 < g.land.mean() < 0.7
    # a hole crossing its shell: shell minus hole (structure), not the symmetric difference
    shell = [[-1.0, 50.0], [-0.99, 50.0], [-0.99, 50.01], [-1.0, 50.01], [-1.0, 50.0]]
    hole = [[-0.995, 50.005], [-0.98, 50.005], [-0.98, 50.02], [-0.995, 50.02], [-0.995, 50.005]]
    g = load_map(_geojson(tmp_path / "c.geojson", [shell, hole]), 20.0,
                 bbox=(-1.0, 50.0, -0.99, 50.01))
    ring = shapely.Polygon(shell, [hole])
    want = coastline.rasterize_lonlat_polygons(
        [shapely.make_valid(ring, method="structure", keep_collapsed=False)], g.georef, g.shape,
        20.0)
    assert np.array_equal(g.land, want)
    assert not g.land[0, -1] and g.land[-1, 0]  # NE corner cut away, SW corner land


def test_global_extent_is_refused_with_its_true_width(tmp_path):
    ring = [[-180.0, 50.0], [180.0, 50.0], [180.0, 50.01], [-180.0, 50.01], [-180.0, 50.0]]
    f = _geojson(tmp_path / "g.geojson", [ring])
    res = _plan(f)
    assert_one_line_error(res, "g.geojson", "25,807.8 km", "antimeridian")
    assert "0.0 km" not in res.stderr
    # with a bbox the same file is one local map
    g = load_map(f, 20.0, bbox=(-1.0, 50.0, -0.99, 50.01))
    assert g.land.all() and g.width == 36


@pytest.mark.parametrize("lon", [(-180.0, 180.0), (-179.9, 179.9), (0.0, 170.0)])
def test_wide_bboxes_are_measured_along_the_parallel(lon):
    with pytest.raises(MapError, match="km wide along latitude"):
        coastline.grid_for_bbox(lon[0], 10.0, lon[1], 10.1, 100.0)
    assert coastline.parallel_arc_m(0.0, 360.0) == pytest.approx(40_075_016.7, abs=1.0)
    assert coastline.parallel_arc_m(90.0, 1.0) < 1e-9


@pytest.mark.parametrize("res,needles", [
    # found by fuzzing `usvswarm map`: a 600-digit cell count in the message, an overflow
    # from the integer, and a 1 x 1 "map"
    (1e-300, ("2.22e+304 x 1.41e+304 grid", "inf cells", "25,000,000")),
    (5e-324, ("inf x inf grid",)),
    (3.0, ("7,416 x 4,700 grid", "34,855,200 cells")),  # the grid it would build
    (1e300, ("only 1 x 1 cells", "at least 2 cells a side")),
])
def test_resolutions_a_bbox_cannot_take_are_refused_readably(res, needles):
    with pytest.raises(MapError) as exc:
        coastline.grid_for_bbox(-1.2, 50.7, -1.0, 50.9, res)
    msg = str(exc.value)
    assert len(msg) < 200, msg
    for n in needles:
        assert n in msg, msg
    georef, shape = coastline.grid_for_bbox(-1.2, 50.7, -1.0, 50.9, 7000.0)
    assert shape == (3, 2)
