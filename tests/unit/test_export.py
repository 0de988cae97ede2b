"""Exports of a run folder, each read back with an independent reader."""

from __future__ import annotations

import datetime as dt
import json
import math
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from usvswarm.errors import ExportError
from usvswarm.export import (
    ALL,
    ExportFormat,
    ExportOptions,
    MoosFrame,
    export_run,
    formation_offsets,
    moos_local_xy,
    offset_route,
    parse_formats,
    utm_zone,
)
from usvswarm.maps.grid import GeoReference

LAT0, LON0, X0, Y0 = 50.7920, -1.1060, 1440.0, 1440.0
GEOREF = GeoReference(LAT0, LON0, X0, Y0)
PSI = math.radians(30.0)  # straight path heading, rad
P0 = np.array([900.0, 1000.0])  # path start, map m
LENGTH_M = 600.0
DT_S = 0.5
# steady formation (equilateral, side 12 m, centroid 0), path frame [along, cross]
TRIANGLE = np.array([[12 / math.sqrt(3), 0.0], [-6 / math.sqrt(3), 6.0], [-6 / math.sqrt(3), -6.0]])
ABREAST = np.array([[0.0, 10.0], [0.0, 0.0], [0.0, -10.0]])  # transient, first half


def _rot(psi):
    return np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]])


def _path_point(s):
    return P0 + np.outer(s, [math.cos(PSI), math.sin(PSI)])


def _write_run(d: Path, georef=GEOREF, scenario: str | None = None, waypoints=True) -> dict:
    """A fake run folder: straight 600 m path, 3 vehicles, barycentre on the path at 1 m/s."""
    d.mkdir(parents=True, exist_ok=True)
    s = np.arange(0.0, LENGTH_M + 1e-9, 0.5)
    pxy = _path_point(s)
    pd.DataFrame({"s_m": s, "x_m": pxy[:, 0], "y_m": pxy[:, 1], "psi_rad": PSI,
                  "kappa_1pm": 0.0}).to_csv(d / "path.csv", index=False)
    t = np.arange(0.0, 500.0 + 1e-9, DT_S)
    bary = _path_point(t * 1.0)
    rows = []
    half = t >= t[-1] / 2 - 1e-9
    for i in range(3):
        off = np.where(half[:, None], TRIANGLE[i], ABREAST[i]) @ _rot(PSI).T
        xy = bary + off
        rows.append(pd.DataFrame({
            "t": t, "vehicle": i, "x_m": xy[:, 0], "y_m": xy[:, 1], "heading_rad": PSI,
            "speed_mps": 1.0, "speed_ref_mps": 1.0, "heading_ref_rad": PSI,
            "vx_ground_mps": math.cos(PSI), "vy_ground_mps": math.sin(PSI),
            "active": True, "shore_active": False,
        }))
    traj = pd.concat(rows).sort_values(["t", "vehicle"], kind="stable")
    traj.to_csv(d / "trajectories.csv", index=False)
    wps = _path_point(np.array([0.0, 250.0, LENGTH_M]))
    plan = {
        "cells": [[0, 0], [1, 1]], "cost": 600.0, "cost_unit": "m", "expanded": 10,
        "waypoints_m": wps.tolist() if waypoints else [],
        "waypoints_px": [[0, 0], [1, 1], [2, 2]], "safety_m": 72.0,
        "path_length_m": LENGTH_M, "path_min_clearance_m": 80.0,
        "map": {"resolution_m": 3.6, "shape": [800, 800], "name": "Portsmouth <test> & co",
                "georef": None if georef is None else {
                    "lat0_deg": georef.lat0_deg, "lon0_deg": georef.lon0_deg,
                    "x0_m": georef.x0_m, "y0_m": georef.y0_m}},
    }
    (d / "plan.json").write_text(json.dumps(plan))
    if scenario is not None:
        (d / "scenario.toml").write_text(scenario)
    return {"traj": traj, "wps": wps, "t": t}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    info = _write_run(d, scenario="[guidance]\nspeed_mps = 0.8\n[swarm]\neta_m = 3.0\n")
    files = export_run(d)
    return d, info, files


def _expected_routes(wps):
    return [wps + TRIANGLE[i] @ _rot(PSI).T for i in range(3)]


def _xy(lon, lat):
    x, y = GEOREF.lonlat_to_xy(np.asarray(lon, float), np.asarray(lat, float))
    return np.column_stack([np.atleast_1d(x), np.atleast_1d(y)])


def _track(info, i):
    g = info["traj"][info["traj"].vehicle == i]
    return g[["x_m", "y_m"]].to_numpy()


# ---------------------------------------------------------------------------------------
# formats and pure helpers


def test_parse_formats():
    assert parse_formats("all") == ALL
    assert parse_formats(" GeoJSON , gpx,gpx ,QGC-WPL") == (
        ExportFormat.GEOJSON, ExportFormat.GPX, ExportFormat.QGC_WPL)
    assert parse_formats(ExportFormat.MOOS) == (ExportFormat.MOOS,)
    assert parse_formats([ExportFormat.KML, "csv"]) == (ExportFormat.KML, ExportFormat.CSV)
    with pytest.raises(ExportError, match="'shp'"):
        parse_formats("geojson,shp")
    with pytest.raises(ExportError):
        parse_formats("")
    with pytest.raises(ExportError):
        parse_formats(42)


def test_offset_route_rotation():
    w = np.array([[0.0, 0.0], [10.0, 5.0]])
    out = offset_route(w, np.pi / 2, [1.0, 2.0])  # path heading north: left = west
    np.testing.assert_allclose(out, w + [-2.0, 1.0], atol=1e-12)


def test_formation_offsets_recovers_triangle(tmp_path):
    _write_run(tmp_path)
    df = pd.read_csv(tmp_path / "trajectories.csv")
    t = np.unique(df.t)
    pos = np.stack([df[df.vehicle == i][["x_m", "y_m"]].to_numpy() for i in range(3)], axis=1)
    p = pd.read_csv(tmp_path / "path.csv")
    off = formation_offsets(pos, np.ones((t.size, 3), bool), p[["x_m", "y_m"]].to_numpy(),
                            p.psi_rad.to_numpy(), tail_fraction=0.5)
    np.testing.assert_allclose(off, TRIANGLE, atol=1e-9)
    # whole run: half abreast, half triangle
    off_all = formation_offsets(pos, np.ones((t.size, 3), bool), p[["x_m", "y_m"]].to_numpy(),
                                p.psi_rad.to_numpy(), tail_fraction=1.0)
    assert not np.allclose(off_all, TRIANGLE, atol=0.5)
    # a vehicle never active gets NaN
    act = np.ones((t.size, 3), bool)
    act[:, 2] = False
    off2 = formation_offsets(pos, act, p[["x_m", "y_m"]].to_numpy(), p.psi_rad.to_numpy())
    assert np.isnan(off2[2]).all() and np.isfinite(off2[:2]).all()


def test_utm_zone():
    assert utm_zone(LAT0, LON0) == 30  # Portsmouth: zone 30U (central meridian 3 W)
    assert utm_zone(60.0, 5.0) == 32  # Norway exception
    assert utm_zone(78.0, 15.0) == 33  # Svalbard
    assert utm_zone(-33.9, 151.2) == 56


def test_moos_local_xy_origin_and_convergence():
    x, y = moos_local_xy(LON0, LAT0, LAT0, LON0)
    assert abs(x) < 1e-9 and abs(y) < 1e-9
    # a point 1 km east on the map: UTM grid is rotated by the convergence (~1.47 deg)
    lon, lat = GEOREF.xy_to_lonlat(X0 + 1000.0, Y0)
    x, y = moos_local_xy(lon, lat, LAT0, LON0)
    conv = math.degrees(math.atan2(y, x))  # true east points up-grid east of the CM
    assert 1.3 < conv < 1.6, conv
    assert abs(math.hypot(x, y) - 1000.0 * 0.9996) < 0.5


# ---------------------------------------------------------------------------------------
# the exports, read back


def test_written_files(run):
    d, _, files = run
    assert set(files) == set(ExportFormat)
    exp = d / "export"
    assert files[ExportFormat.GEOJSON] == [exp / "tracks.geojson"]
    assert sorted(p.name for p in files[ExportFormat.QGC_WPL]) == [
        f"vehicle_{i}.waypoints" for i in range(3)]
    assert {p.name for p in files[ExportFormat.MOOS]} == {
        "usv_0.bhv", "usv_1.bhv", "usv_2.bhv", "origin.moos"}
    for paths in files.values():
        for p in paths:
            assert p.is_file() and p.stat().st_size > 0
            assert p.stat().st_mode & 0o044 == 0o044  # readable by others, not 0600
    leftovers = [p for p in exp.rglob("*") if p.name.endswith(".tmp")]
    assert leftovers == []


def test_geojson(run):
    from shapely.geometry import shape

    d, info, _ = run
    doc = json.loads((d / "export" / "tracks.geojson").read_text())
    assert doc["type"] == "FeatureCollection"
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("track") == 3 and kinds.count("reference_path") == 1
    assert kinds.count("waypoint") == 3
    for f in doc["features"]:
        p = f["properties"]
        geom = shape(f["geometry"])
        lon, lat = np.asarray(geom.coords).T
        assert np.all((-1.2 < lon) & (lon < -1.0)) and np.all((50.7 < lat) & (lat < 50.9))
        if p["kind"] == "track":
            assert geom.geom_type == "LineString"
            err = np.hypot(*(_xy(lon, lat) - _track(info, p["vehicle"])).T)
            assert err.max() < 0.1, err.max()
            assert p["start_time_s"] == 0.0 and p["end_time_s"] == 500.0
            assert p["start_time_utc"] == "2020-01-01T00:00:00.000Z"
        elif p["kind"] == "reference_path":
            xy = _xy(lon, lat)
            # vertices lie on the straight path, spaced >= 5 m, ends kept
            rel = (xy - P0) @ _rot(PSI)
            assert np.abs(rel[:, 1]).max() < 0.1
            assert abs(rel[0, 0]) < 0.1 and abs(rel[-1, 0] - LENGTH_M) < 0.1
            assert np.diff(rel[:, 0]).min() > 4.9
        else:
            xy = _xy(lon, lat)
            assert np.hypot(*(xy[0] - info["wps"][p["index"]])) < 0.1
    # precision: at least 8 decimals in the written coordinates
    txt = (d / "export" / "tracks.geojson").read_text()
    decs = [len(m) for m in re.findall(r"-?\d+\.(\d+)", txt[txt.find("coordinates"):][:400])]
    assert max(decs) >= 8


def test_gpx(run):
    import gpxpy

    d, info, _ = run
    gpx = gpxpy.parse((d / "export" / "tracks.gpx").read_text())
    assert gpx.version == "1.1"
    assert len(gpx.tracks) == 3
    start = dt.datetime(2020, 1, 1, tzinfo=dt.UTC)
    for i, trk in enumerate(gpx.tracks):
        assert trk.name == f"vehicle {i}"
        pts = trk.segments[0].points
        assert len(pts) == len(info["t"])
        xy = _xy([p.longitude for p in pts], [p.latitude for p in pts])
        assert np.hypot(*(xy - _track(info, i)).T).max() < 0.1
        secs = np.array([(p.time - start).total_seconds() for p in pts])
        np.testing.assert_allclose(secs, info["t"], atol=1e-3)
        assert pts[0].time.utcoffset() == dt.timedelta(0)
    assert len(gpx.routes) == 1 and len(gpx.routes[0].points) >= 2
    assert len(gpx.waypoints) == 3
    wxy = _xy([w.longitude for w in gpx.waypoints], [w.latitude for w in gpx.waypoints])
    assert np.hypot(*(wxy - info["wps"]).T).max() < 0.1
    # the map name with < & is escaped, not concatenated
    assert gpx.name == "Portsmouth <test> & co"


def test_gpx_start_time_option_and_scenario(tmp_path):
    import gpxpy

    _write_run(tmp_path / "a")
    export_run(tmp_path / "a", "gpx",
               options=ExportOptions(start_time="2024-06-01T12:00:00Z"))
    gpx = gpxpy.parse((tmp_path / "a" / "export" / "tracks.gpx").read_text())
    p = gpx.tracks[0].segments[0].points
    assert p[0].time == dt.datetime(2024, 6, 1, 12, tzinfo=dt.UTC)
    assert p[3].time == dt.datetime(2024, 6, 1, 12, 0, 1, 500000, tzinfo=dt.UTC)
    _write_run(tmp_path / "b", scenario="start_time_utc = 2021-03-04T05:06:07Z\n")
    export_run(tmp_path / "b", "gpx")
    gpx = gpxpy.parse((tmp_path / "b" / "export" / "tracks.gpx").read_text())
    assert gpx.tracks[0].segments[0].points[0].time == dt.datetime(
        2021, 3, 4, 5, 6, 7, tzinfo=dt.UTC)


def test_kml(run):
    d, info, _ = run
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    root = ET.parse(d / "export" / "tracks.kml").getroot()
    assert root.tag == "{http://www.opengis.net/kml/2.2}kml"
    styles = {s.get("id"): s for s in root.iterfind(".//k:Style", ns)}
    assert {"vehicle_0", "vehicle_1", "vehicle_2", "reference_path"} <= set(styles)
    colours = {styles[f"vehicle_{i}"].findtext("k:LineStyle/k:color", namespaces=ns)
               for i in range(3)}
    assert len(colours) == 3 and all(re.fullmatch(r"[0-9a-f]{8}", c) for c in colours)
    marks = {pm.findtext("k:name", namespaces=ns): pm for pm in root.iterfind(".//k:Placemark", ns)}
    for i in range(3):
        pm = marks[f"vehicle {i}"]
        assert pm.findtext("k:styleUrl", namespaces=ns) == f"#vehicle_{i}"
        txt = pm.findtext("k:LineString/k:coordinates", namespaces=ns)
        arr = np.array([[float(v) for v in c.split(",")] for c in txt.split()])
        assert arr.shape == (len(info["t"]), 3) and np.all(arr[:, 2] == 0)
        xy = _xy(arr[:, 0], arr[:, 1])
        assert np.hypot(*(xy - _track(info, i)).T).max() < 0.1
    assert "reference path" in marks and "WP0" in marks


def _wpl_rows(path: Path):
    lines = path.read_text().splitlines()
    assert lines[0] == "QGC WPL 110"
    return [ln.split("\t") for ln in lines[1:]]


def test_qgc_missions(run):
    from pymavlink import mavwp

    d, info, _ = run
    routes = _expected_routes(info["wps"])
    for i in range(3):
        f = d / "export" / "missions" / f"vehicle_{i}.waypoints"
        loader = mavwp.MAVWPLoader()
        n = loader.load(str(f))
        assert n == 1 + 3 and loader.count() == 4
        home = loader.wp(0)
        assert (home.seq, home.current, home.frame, home.command) == (0, 1, 0, 16)
        # MISSION_ITEM stores lat/lon as float32 (~0.4 m at 50 deg): loose check here
        hxy = _xy(home.y, home.x)[0]
        assert np.hypot(*(hxy - _track(info, i)[0])) < 1.0
        for k in range(1, 4):
            w = loader.wp(k)
            assert (w.seq, w.current, w.frame, w.command, w.autocontinue) == (k, 0, 3, 16, 1)
            assert w.param1 == 0 and w.param2 == pytest.approx(6.0) and w.z == 0
        # the text itself (12 tab-separated columns, >= 8 decimals) round trips < 0.1 m
        rows = _wpl_rows(f)
        assert all(len(r) == 12 for r in rows)
        assert all(len(r[8].split(".")[1]) >= 8 and len(r[9].split(".")[1]) >= 8 for r in rows)
        lat = np.array([float(r[8]) for r in rows])
        lon = np.array([float(r[9]) for r in rows])
        xy = _xy(lon, lat)
        assert np.hypot(*(xy[0] - _track(info, i)[0])) < 0.1
        err = np.hypot(*(xy[1:] - routes[i]).T)
        assert err.max() < 0.1, err


def test_qgc_plain_waypoints_and_radius(tmp_path):
    info = _write_run(tmp_path)
    export_run(tmp_path, [ExportFormat.QGC_WPL],
               options=ExportOptions(offset_routes=False, acceptance_radius_m=7.5))
    rows = _wpl_rows(tmp_path / "export" / "missions" / "vehicle_2.waypoints")
    xy = _xy([float(r[9]) for r in rows[1:]], [float(r[8]) for r in rows[1:]])
    assert np.hypot(*(xy - info["wps"]).T).max() < 0.1
    assert all(float(r[5]) == 7.5 for r in rows[1:])
    # no scenario -> default acceptance radius 5 m
    export_run(tmp_path, "qgc", out_dir=tmp_path / "o")
    rows = _wpl_rows(tmp_path / "o" / "missions" / "vehicle_0.waypoints")
    assert float(rows[1][5]) == 5.0


def _parse_bhv(text: str) -> dict:
    m = re.search(r"Behavior\s*=\s*BHV_Waypoint\s*\{(.*?)\}", text, re.S)
    assert m, text
    out = {}
    for line in m.group(1).splitlines():
        line = line.split("//")[0].strip()
        if "=" in line:
            k, v = line.split("=", 1)
            out[k.strip()] = v.strip()
    return out


def _parse_origin(text: str):
    lat = float(re.search(r"^LatOrigin\s*=\s*(\S+)", text, re.M).group(1))
    lon = float(re.search(r"^LongOrigin\s*=\s*(\S+)", text, re.M).group(1))
    return lat, lon


def test_moos_utm_frame(run):
    from pyproj import Transformer

    d, info, _ = run
    lat0, lon0 = _parse_origin((d / "export" / "moos" / "origin.moos").read_text())
    assert (lat0, lon0) == (LAT0, LON0)
    # independent inverse: UTM zone 30N about the origin, as CMOOSGeodesy::LatLong2LocalUTM
    fwd = Transformer.from_crs("EPSG:4326", "EPSG:32630", always_xy=True)
    inv = Transformer.from_crs("EPSG:32630", "EPSG:4326", always_xy=True)
    e0, n0 = fwd.transform(lon0, lat0)
    routes = _expected_routes(info["wps"])
    for i in range(3):
        b = _parse_bhv((d / "export" / "moos" / f"usv_{i}.bhv").read_text())
        assert float(b["speed"]) == 0.8  # scenario [guidance] speed_mps
        assert float(b["capture_radius"]) == 6.0  # 2 * eta_m
        pts = np.array([[float(v) for v in p.split(",")] for p in b["points"].split(":")])
        lon, lat = inv.transform(pts[:, 0] + e0, pts[:, 1] + n0)
        err = np.hypot(*(_xy(lon, lat) - routes[i]).T)
        assert err.max() < 0.1, err
        # ... and the flat "map - centre" reading would be metres off (grid convergence)
        flat = routes[i] - [X0, Y0]
        assert np.hypot(*(pts - flat).T).max() > 2.0


def test_moos_map_frame(tmp_path):
    info = _write_run(tmp_path)
    export_run(tmp_path, "moos", options=ExportOptions(moos_frame=MoosFrame.MAP, speed_mps=1.2))
    routes = _expected_routes(info["wps"])
    for i in range(3):
        b = _parse_bhv((tmp_path / "export" / "moos" / f"usv_{i}.bhv").read_text())
        assert float(b["speed"]) == 1.2 and float(b["capture_radius"]) == 5.0
        pts = np.array([[float(v) for v in p.split(",")] for p in b["points"].split(":")])
        np.testing.assert_allclose(pts, routes[i] - [X0, Y0], atol=1e-3)


def test_parquet(run):
    import pyarrow.parquet as pq

    d, info, _ = run
    table = pq.read_table(d / "export" / "trajectories.parquet")
    csv_cols = list(pd.read_csv(d / "trajectories.csv", nrows=1).columns)
    assert table.column_names == csv_cols + ["lat_deg", "lon_deg"]
    df = table.to_pandas()
    assert len(df) == len(info["traj"])
    xy = _xy(df.lon_deg.to_numpy(), df.lat_deg.to_numpy())
    assert np.hypot(*(xy - df[["x_m", "y_m"]].to_numpy()).T).max() < 0.1
    assert df.active.dtype == bool
    meta = table.schema.metadata
    assert json.loads(meta[b"usvswarm.georef"])["lat0_deg"] == LAT0


def test_csv(run):
    d, info, _ = run
    df = pd.read_csv(d / "export" / "trajectories_wgs84.csv")
    xy = _xy(df.lon_deg.to_numpy(), df.lat_deg.to_numpy())
    assert np.hypot(*(xy - df[["x_m", "y_m"]].to_numpy()).T).max() < 0.1
    p = pd.read_csv(d / "export" / "path_wgs84.csv")
    assert {"s_m", "psi_rad", "lat_deg", "lon_deg"} <= set(p.columns)


# ---------------------------------------------------------------------------------------
# bad inputs and atomicity


def test_missing_run_folder(tmp_path):
    with pytest.raises(ExportError, match="run folder not found"):
        export_run(tmp_path / "nope")


@pytest.mark.parametrize("breakage, pattern", [
    (lambda d: (d / "plan.json").unlink(), r"plan\.json: file not found"),
    (lambda d: (d / "plan.json").write_text("{not json"), r"plan\.json: invalid JSON"),
    (lambda d: (d / "trajectories.csv").unlink(), r"trajectories\.csv: file not found"),
    (lambda d: (d / "path.csv").write_text("s_m,x_m\n0,1\n"), r"path\.csv: missing column"),
    (lambda d: (d / "trajectories.csv").write_text("t,vehicle,x_m,y_m\n"), "no rows"),
    (lambda d: (d / "scenario.toml").write_text("x = = 1"), r"scenario\.toml: invalid TOML"),
    # a file cut short (pandas pads the last row with NaN): found by fuzzing run folders
    (lambda d: _cut((d / "trajectories.csv"), 0.6), r"trajectories\.csv: the last row has"),
    (lambda d: _cut((d / "path.csv"), 0.5), r"path\.csv: the last row has"),
])
def test_broken_run_folder(tmp_path, breakage, pattern):
    _write_run(tmp_path)
    breakage(tmp_path)
    with pytest.raises(ExportError, match=pattern) as exc:
        export_run(tmp_path)
    assert "\n" not in str(exc.value)
    assert not (tmp_path / "export").exists()


def _cut(path: Path, fraction: float):
    """Cut ``path`` at ``fraction`` of its size, inside a row (after its first field)."""
    b = path.read_bytes()
    k = int(len(b) * fraction)
    k = b.index(b",", b.rindex(b"\n", 0, k)) + 1  # keep one field of the row
    path.write_bytes(b[:k])


def _edit_plan(d: Path, fn):
    plan = json.loads((d / "plan.json").read_text())
    fn(plan)
    (d / "plan.json").write_text(json.dumps(plan))


@pytest.mark.parametrize("edit, pattern", [
    (lambda p: p["map"].pop("georef"), r"missing key 'map\.georef'"),
    (lambda p: p.pop("map"), r"missing key 'map'"),
    (lambda p: p["map"]["georef"].pop("lon0_deg"), r"'map\.georef\.lon0_deg'"),
    (lambda p: p["map"]["georef"].update(lat0_deg="north"), r"lat0_deg.*'north'"),
    (lambda p: p["map"]["georef"].update(lat0_deg=95.0), r"lat0_deg.*95\.0"),
    (lambda p: p.update(waypoints_m=[[1, 2], [3]]), "waypoints_m"),
])
def test_bad_plan(tmp_path, edit, pattern):
    _write_run(tmp_path)
    _edit_plan(tmp_path, edit)
    with pytest.raises(ExportError, match=pattern):
        export_run(tmp_path)


def test_no_georef(tmp_path):
    _write_run(tmp_path, georef=None)
    with pytest.raises(ExportError, match=r"plan\.json: key 'map\.georef' is null.*gpx"):
        export_run(tmp_path, "parquet,gpx")
    assert not (tmp_path / "export").exists()
    files = export_run(tmp_path, "parquet,csv")
    import pyarrow.parquet as pq

    cols = pq.read_table(files[ExportFormat.PARQUET][0]).column_names
    assert "lat_deg" not in cols and "x_m" in cols


def test_bad_options():
    with pytest.raises(ExportError, match="acceptance_radius_m.*-1"):
        ExportOptions(acceptance_radius_m=-1.0)
    with pytest.raises(ExportError, match="start_time.*'yesterday'"):
        ExportOptions(start_time="yesterday")
    with pytest.raises(ExportError, match="offset_tail_fraction"):
        ExportOptions(offset_tail_fraction=0.0)
    with pytest.raises(ExportError, match="moos_frame"):
        ExportOptions(moos_frame="utm")


def test_bad_scenario_value(tmp_path):
    _write_run(tmp_path, scenario="[swarm]\neta_m = -3.0\n")
    with pytest.raises(ExportError, match=r"scenario\.toml: key eta_m.*-3\.0"):
        export_run(tmp_path, "qgc")


def test_atomic_write_keeps_old_file_on_failure(tmp_path, monkeypatch):
    _write_run(tmp_path)
    export_run(tmp_path, "geojson")
    target = tmp_path / "export" / "tracks.geojson"
    before = target.read_bytes()

    def boom(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(OSError, match="disk full"):
        export_run(tmp_path, "geojson", options=ExportOptions(path_spacing_m=0.0))
    assert target.read_bytes() == before
    assert [p.name for p in (tmp_path / "export").iterdir()] == ["tracks.geojson"]
