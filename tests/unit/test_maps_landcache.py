"""The land-polygon cache of ``usvswarm map``: hits, contained bboxes, corruption, LRU bound."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely

from usvswarm.maps import coastline
from usvswarm.maps.landcache import LandCache, cache_dir

BBOX = (-1.02, 49.99, -0.99, 50.02)


@pytest.fixture
def fake_osm(monkeypatch, tmp_path):
    """OSM replaced by a few polygons; counts how often the full set is 'loaded'."""
    monkeypatch.setenv("USVSWARM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("USVSWARM_CACHE_MAX_MB", raising=False)
    parts = np.array([
        shapely.box(-2.0, 49.0, -1.005, 51.0),
        shapely.Polygon([(-1.0, 50.0), (-0.995, 50.012), (-0.99, 50.0), (-0.9951, 50.004)]),
        shapely.Point(-1.0, 50.0).buffer(0.002),
        shapely.box(10.0, 10.0, 11.0, 11.0),
    ], dtype=object)
    calls = []

    def index():
        calls.append(1)
        return parts, shapely.STRtree(parts)

    monkeypatch.setattr(coastline, "_osm_land_index", index)
    return calls, tmp_path / "cache" / "land"


def _fresh(bbox):
    """What the loader returns without any cache (the reference)."""
    return coastline.osm_land_polygons(*bbox, cache=False)


def _mask(polys, bbox=BBOX, res=20.0):
    georef, shape = coastline.grid_for_bbox(*bbox, res)
    return coastline.rasterize_lonlat_polygons(polys, georef, shape, res)


def test_second_call_is_served_from_disk(fake_osm):
    calls, root = fake_osm
    info1, info2 = {}, {}
    first = coastline.osm_land_polygons(*BBOX, info=info1)
    assert len(calls) == 1 and info1["cached"] is False and info1["cache_path"] == str(root)
    assert len(list(root.iterdir())) == 1
    second = coastline.osm_land_polygons(*BBOX, info=info2)
    assert len(calls) == 1 and info2["cached"] is True
    assert len(second) == len(first)
    assert all(a.equals_exact(b, 0.0) for a, b in zip(first, second))  # exact coordinates
    g1 = coastline.map_from_bbox(*BBOX, 20.0)
    g2 = coastline.map_from_bbox(*BBOX, 20.0)
    assert np.array_equal(g1.land, g2.land) and len(calls) == 2  # grid bbox + margin: one load


def test_contained_bbox_is_clipped_from_a_cached_one(fake_osm):
    calls, _ = fake_osm
    coastline.osm_land_polygons(*BBOX)
    inner = (-1.01, 49.995, -0.995, 50.01)
    got = coastline.osm_land_polygons(*inner)
    assert len(calls) == 1
    want = _fresh(inner)  # (loads the source: call 2)
    assert shapely.union_all(got).symmetric_difference(shapely.union_all(want)).area < 1e-14
    assert np.array_equal(_mask(got, inner), _mask(want, inner))
    # a bbox reaching outside every entry is a miss
    coastline.osm_land_polygons(-1.03, 49.99, -0.99, 50.02)
    assert len(calls) == 3


@pytest.mark.parametrize("damage", ["truncate", "flip", "header", "empty"])
def test_corrupted_entry_is_ignored_and_rebuilt(fake_osm, damage):
    calls, root = fake_osm
    want = coastline.osm_land_polygons(*BBOX)
    (entry,) = root.iterdir()
    data = entry.read_bytes()
    if damage == "truncate":
        entry.write_bytes(data[:-7])
    elif damage == "flip":
        entry.write_bytes(data[:-20] + bytes([data[-20] ^ 0xFF]) + data[-19:])
    elif damage == "header":
        entry.write_bytes(b"{not json\n" + data.split(b"\n", 1)[1])
    else:
        entry.write_bytes(b"")
    got = coastline.osm_land_polygons(*BBOX)
    assert len(calls) == 2  # rebuilt from the source
    assert all(a.equals_exact(b, 0.0) for a, b in zip(got, want))
    assert coastline.osm_land_polygons(*BBOX) is not None and len(calls) == 2  # stored again


def test_lru_eviction_keeps_the_folder_within_its_bound(tmp_path):
    polys = np.array([shapely.box(0, 0, 1, 1).buffer(0.1, quad_segs=64)], dtype=object)
    probe = LandCache("src", root=tmp_path, max_bytes=10**9)
    size = probe.put((0, 0, 1, 1), polys).stat().st_size
    probe.evict()
    cache = LandCache("src", root=tmp_path, max_bytes=int(2.5 * size))
    a, b = (0.0, 0.0, 1.0, 1.0), (0.0, 0.0, 1.0, 2.0)
    pa, pb = cache.put(a, polys), cache.put(b, polys)
    os.utime(pa, (1000, 1000))
    os.utime(pb, (2000, 2000))
    assert cache.get(a) is not None  # a hit refreshes a: b is now the least recently used
    pc = cache.put((0.0, 0.0, 1.0, 3.0), polys)
    names = {p.name for p in (tmp_path / "land").iterdir()}
    assert names == {pa.name, pc.name}
    total = sum(p.stat().st_size for p in (tmp_path / "land").iterdir())
    assert total <= cache.max_bytes
    assert not pb.exists() and cache.get((0.0, 0.0, 2.0, 2.0)) is None
    # an entry larger than the whole bound is not stored; other sources never match
    assert LandCache("src", root=tmp_path, max_bytes=10).put((5, 5, 6, 6), polys) is None
    assert LandCache("other", root=tmp_path).get(a) is None


def test_size_bound_from_env(monkeypatch, tmp_path):
    monkeypatch.setenv("USVSWARM_CACHE_MAX_MB", "0.5")
    assert LandCache("s", root=tmp_path).max_bytes == 512 * 1024
    monkeypatch.setenv("USVSWARM_CACHE_MAX_MB", "lots")
    assert LandCache("s", root=tmp_path).max_bytes == 512 * 1024 * 1024


def test_cache_folder_rules(monkeypatch, tmp_path):
    monkeypatch.setenv("USVSWARM_CACHE_DIR", str(tmp_path / "c"))
    assert cache_dir() == tmp_path / "c"
    monkeypatch.delenv("USVSWARM_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert cache_dir() == tmp_path / "x" / "usvswarm"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert cache_dir() == Path.home() / ".cache" / "usvswarm"


def test_unwritable_cache_only_means_no_caching(fake_osm, tmp_path, monkeypatch):
    calls, _ = fake_osm
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("USVSWARM_CACHE_DIR", str(blocker))  # a file, not a folder
    info = {}
    assert len(coastline.osm_land_polygons(*BBOX, info=info)) > 0
    assert info["cached"] is False and info["cache_path"] is None


def test_cli_map_says_the_first_load_cost(tmp_path):
    """Real roaring-landmask, tiny bbox: the note on a miss only (skipped without the data)."""
    pytest.importorskip("roaring_landmask")
    if os.environ.get("USVSWARM_SLOW_TESTS") != "1":
        pytest.skip("loads every OSM polygon (~20 s, 1 GB); set USVSWARM_SLOW_TESTS=1")
    env = {**os.environ, "USVSWARM_CACHE_DIR": str(tmp_path / "c")}
    cmd = [sys.executable, "-m", "usvswarm.cli", "map", "--bbox=-1.11,50.785,-1.10,50.79",
           "--resolution-m", "10", "--out", str(tmp_path / "m.npy")]
    first = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    assert "loading the OpenStreetMap land polygons took" in first.stderr
    second = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    assert second.stderr == ""


def test_cli_map_note_on_first_load_only(fake_osm, tmp_path, capsys):
    from usvswarm.cli import main

    calls, root = fake_osm
    argv = ["map", "--bbox=-1.01,50.0,-1.0,50.01", "--resolution-m", "20",
            "--out", str(tmp_path / "m.npy")]
    assert main(argv) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "loading the OpenStreetMap land polygons took" in err[0]
    assert str(root) in err[0]
    assert main(argv) == 0
    assert capsys.readouterr().err == "" and len(calls) == 1
