"""The export package's fast paths against the libraries they replace, and ship tracks."""

from __future__ import annotations

import datetime as dt
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_export import _write_run, _xy  # the shared fake run folder

from usvswarm.errors import ExportError
from usvswarm.export import ExportFormat, export_run
from usvswarm.export import xmltext as X
from usvswarm.export.geodesy import iso, iso_times
from usvswarm.export.routes import nearest_sample, subsample_idx
from usvswarm.export.tables import FLOAT_FORMAT, csv_text

# -- XML writer == ElementTree.indent + write ------------------------------------------------
_text = st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00\r"
                                       "\x01\x02\x03\x04\x05\x06\x07\x08\x0b\x0c\x0e\x0f"),
                max_size=8)
_tag = st.sampled_from(["a", "trk", "name", "gpx", "x:y"])
_attrs = st.dictionaries(st.sampled_from(["lat", "lon", "id", "xmlns"]), _text, max_size=3)


def _tree(depth=0):
    leafs = st.tuples(_tag, _attrs, st.one_of(st.none(), _text), st.just([]))
    if depth >= 3:
        return leafs
    return st.one_of(leafs, st.tuples(_tag, _attrs, st.none(),
                                      st.lists(st.deferred(lambda: _tree(depth + 1)), max_size=3)))


def _both(spec):
    tag, attrs, text, kids = spec
    et, el = ET.Element(tag, attrs), X.El(tag, dict(attrs), text)
    et.text = text
    for k in kids:
        a, b = _both(k)
        et.append(a)
        el.children.append(b)
    return et, el


def _et_bytes(root):
    import io

    ET.indent(root, space=" ")
    buf = io.BytesIO()
    ET.ElementTree(root).write(buf, encoding="UTF-8", xml_declaration=True)
    return buf.getvalue()


@settings(max_examples=300, deadline=None)
@given(_tree())
def test_xml_writer_matches_elementtree(spec):
    et, el = _both(spec)
    assert X.to_bytes(el) == _et_bytes(et)


def test_xml_many_matches_elementtree():
    et = ET.Element("trkseg")
    for i in range(3):
        p = ET.SubElement(et, "trkpt", {"lat": f"{i}.5", "lon": "-1"})
        ET.SubElement(p, "time").text = f"t{i}"
    el = X.El("trkseg")
    el.children.append(X.Many(lambda lv: [
        f'<trkpt lat="{i}.5" lon="-1">\n{" " * (lv + 1)}<time>t{i}</time>\n{" " * lv}</trkpt>'
        for i in range(3)]))
    assert X.to_bytes(el) == _et_bytes(et)
    assert X.to_bytes(X.El("a", children=[X.Many(lambda lv: [])])) == _et_bytes(ET.Element("a"))


# -- CSV writer == pandas --------------------------------------------------------------------
_floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(1, 6).flatmap(lambda n: st.tuples(
    st.lists(_floats, min_size=n, max_size=n), st.lists(st.integers(-10**12, 10**12),
                                                        min_size=n, max_size=n),
    st.lists(st.booleans(), min_size=n, max_size=n))))
def test_csv_text_matches_pandas(cols):
    f, i, b = cols
    df = pd.DataFrame({"x_m": f, "vehicle": i, "active": b, "t": np.asarray(f)[::-1]})
    assert csv_text(df) == df.to_csv(index=False, float_format=FLOAT_FORMAT)


def test_csv_text_falls_back_for_other_columns():
    df = pd.DataFrame({"a": [1.5, np.nan], "name": ['x,"y"', None], "b": [1, 2]})
    assert csv_text(df) == df.to_csv(index=False, float_format=FLOAT_FORMAT)
    one = pd.DataFrame({"a": [np.nan, 1.0]})
    assert csv_text(one) == one.to_csv(index=False, float_format=FLOAT_FORMAT)


# -- time stamps, nearest samples, subsampling ------------------------------------------------
@settings(max_examples=300, deadline=None)
@given(st.lists(st.one_of(
    st.floats(-1e7, 1e9), st.integers(-10**6, 10**7).map(lambda k: k * 0.0005),
    st.integers(0, 10**6).map(lambda k: k / 1e6 + 0.5e-6)), min_size=1, max_size=20),
    st.datetimes(min_value=dt.datetime(1990, 1, 1), max_value=dt.datetime(2100, 1, 1)))
def test_iso_times_match_datetime(ts, start):
    start = start.replace(tzinfo=dt.UTC)
    assert iso_times(start, ts) == [iso(start, t) for t in ts]


def test_nearest_sample_is_the_brute_force_argmin():
    rng = np.random.default_rng(3)
    p, s = rng.normal(size=(700, 2)) * 100, rng.normal(size=(300, 2)) * 100
    d = np.hypot(p[:, None, 0] - s[None, :, 0], p[:, None, 1] - s[None, :, 1])
    np.testing.assert_array_equal(nearest_sample(p, s), d.argmin(axis=1))


def test_subsample_idx_rule():
    s = np.array([0.0, 1.0, 2.0, 5.0, 5.5, 9.9, 10.0, 10.5])
    assert subsample_idx(s, 5.0).tolist() == [0, 3, 6, 7]
    assert subsample_idx(s, 0.0).tolist() == list(range(8))


# -- ship tracks -----------------------------------------------------------------------------
def _ships(d: Path) -> pd.DataFrame:
    t = np.arange(0.0, 100.0, 10.0)
    rows = [pd.DataFrame({"t": t, "ship": "Gosport ferry", "x_m": 500 + 3.0 * t,
                          "y_m": 800.0, "course_rad": 0.0, "speed_mps": 3.0}),
            pd.DataFrame({"t": t[::-1], "ship": "Tanker, inbound", "x_m": 1200.0,
                          "y_m": 1500 - 2.0 * t[::-1], "course_rad": -np.pi / 2,
                          "speed_mps": 2.0})]
    df = pd.concat(rows).sort_values("t", kind="stable")
    df.to_csv(d / "ships.csv", index=False)
    return df


@pytest.fixture(scope="module")
def ship_runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("ships")
    plain, shipped = base / "plain", base / "shipped"
    _write_run(plain)
    _write_run(shipped)
    ships = _ships(shipped)
    export_run(plain)
    export_run(shipped)
    return plain, shipped, ships


def test_ship_tracks_geojson(ship_runs):
    plain, shipped, ships = ship_runs
    a = json.loads((plain / "export" / "tracks.geojson").read_text())["features"]
    b = json.loads((shipped / "export" / "tracks.geojson").read_text())["features"]
    got = [f for f in b if f["properties"]["kind"] == "ship"]
    assert [f["properties"]["ship"] for f in got] == ["Gosport ferry", "Tanker, inbound"]
    assert [f for f in b if f["properties"]["kind"] != "ship"] == a
    for f in got:
        sel = ships[ships.ship == f["properties"]["ship"]].sort_values("t")
        xy = _xy(*np.asarray(f["geometry"]["coordinates"]).T)
        np.testing.assert_allclose(xy, sel[["x_m", "y_m"]].to_numpy(), atol=0.01)
        assert f["properties"]["start_time_s"] == 0.0 and f["properties"]["end_time_s"] == 90.0


def test_ship_tracks_gpx_and_kml(ship_runs):
    import gpxpy

    plain, shipped, _ = ship_runs
    gpx = gpxpy.parse((shipped / "export" / "tracks.gpx").read_text())
    assert [t.name for t in gpx.tracks] == ["vehicle 0", "vehicle 1", "vehicle 2",
                                            "Gosport ferry", "Tanker, inbound"]
    assert gpx.tracks[3].type == "ship" and len(gpx.tracks[3].segments[0].points) == 10
    ferry = gpx.tracks[3].segments[0].points
    xy = _xy([p.longitude for p in ferry], [p.latitude for p in ferry])
    np.testing.assert_allclose(xy[:, 0], 500 + 3.0 * np.arange(0, 100, 10), atol=0.01)
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    root = ET.parse(shipped / "export" / "tracks.kml").getroot()
    folders = {f.find("k:name", ns).text: f for f in root.iter(f"{{{ns['k']}}}Folder")}
    assert [p.find("k:name", ns).text for p in folders["ships"].findall("k:Placemark", ns)] == [
        "Gosport ferry", "Tanker, inbound"]
    # files without ships.csv are the same bytes as before (and the others are unchanged)
    for name in ("trajectories_wgs84.csv", "trajectories.parquet", "missions/vehicle_0.waypoints",
                 "moos/usv_1.bhv"):
        assert (plain / "export" / name).read_bytes() == (shipped / "export" / name).read_bytes()


def test_ship_integer_ids_and_bad_file(tmp_path):
    d = tmp_path / "r"
    _write_run(d)
    pd.DataFrame({"t": [0.0, 1.0], "ship": [7, 7], "x_m": [0.0, 1.0], "y_m": [0.0, 0.0],
                  "course_rad": 0.0, "speed_mps": 1.0}).to_csv(d / "ships.csv", index=False)
    export_run(d, "geojson")
    feats = json.loads((d / "export" / "tracks.geojson").read_text())["features"]
    assert [f["properties"]["ship"] for f in feats if f["properties"]["kind"] == "ship"] == [
        "ship 7"]
    (d / "ships.csv").write_text("t,x_m,y_m\n0,1,2\n")
    with pytest.raises(ExportError, match=r"ships\.csv: missing column\(s\) ship"):
        export_run(d, ExportFormat.GPX)

