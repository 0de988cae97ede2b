"""replay.html without a browser: its series, decimation, packed data, budgets, CLI and report."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usvswarm.errors import ExportError
from usvswarm.maps.grid import GridMap
from usvswarm.metrics.series import min_separation_per_instant as min_separation_series
from usvswarm.metrics.series import min_shore_distance_per_instant as shore_distance_series
from usvswarm.outputs import write_replay
from usvswarm.viz.replay import MAX_VEHICLE_SAMPLES
from usvswarm.viz.replay_run import load_run
from usvswarm.viz.replay_series import envelope_min, frame_indices


def page_data(path) -> dict:
    text = path.read_text(encoding="utf-8")
    m = re.search(r'<script id="replay-data" type="application/json">(.*?)</script>', text, re.S)
    assert m, "no data block"
    return json.loads(m.group(1))


def unpack(b64, dtype):
    return np.frombuffer(base64.b64decode(b64), dtype)


# -- series --------------------------------------------------------------------------------
@settings(max_examples=60)
@given(st.lists(st.one_of(st.floats(0, 1e4), st.just(float("nan"))), min_size=1, max_size=300),
       st.integers(1, 50))
def test_envelope_min_keeps_every_bin_minimum(values, n_bins):
    v = np.asarray(values, float)
    t = np.arange(len(v)) * 0.5
    tb, vb = envelope_min(t, v, n_bins)
    assert len(tb) == len(vb) <= max(n_bins, len(v) if len(v) <= n_bins else n_bins)
    assert np.all(np.diff(tb) > 0)
    if np.isfinite(v).any():
        assert np.nanmin(vb) == np.nanmin(v)  # the global minimum is never lost
        k = int(np.nanargmin(v))
        assert t[k] in tb or np.nanmin(v) in vb
    # each reported point is a real sample at its time
    idx = np.round(tb / 0.5).astype(int)
    same = np.isnan(vb) | (v[idx] == vb)
    assert same.all()


def test_frame_indices_caps_and_keeps_ends():
    assert frame_indices(10, 3, max_frames=100, max_vehicle_samples=10**6).tolist() == list(range(10))
    idx = frame_indices(5001, 1000, max_frames=4000, max_vehicle_samples=1_000_000)
    assert idx[0] == 0 and idx[-1] == 5000 and len(idx) <= 1001 + 1
    assert np.all(np.diff(idx) > 0)
    idx = frame_indices(9000, 2, max_frames=4000, max_vehicle_samples=10**9)
    assert len(idx) <= 4001 and idx[-1] == 8999
    assert frame_indices(0, 5, max_frames=10, max_vehicle_samples=10).size == 0


def test_min_separation_series_matches_brute_force():
    from scipy.spatial.distance import pdist

    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 100, (20, 7, 2))
    got = min_separation_series(pos)
    want = np.array([pdist(p).min() for p in pos])
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert np.isnan(min_separation_series(pos[:, :1])).all()  # one vehicle: no pair


def test_shore_distance_series_analytic_and_as_metrics():
    land = np.zeros((50, 50), bool)
    land[:, :5] = True  # west strip: land cell centres up to x = 4.5 m (1 m cells)
    g = GridMap(land, 1.0)
    pos = np.zeros((3, 2, 2))
    pos[:, 0] = [[20.5, 25.5], [10.5, 25.5], [30.5, 25.5]]
    pos[:, 1] = [[40.5, 10.5], [40.5, 10.5], [7.5, 10.5]]
    got = shore_distance_series(pos, g)
    np.testing.assert_allclose(got, [16.0, 6.0, 3.0], atol=1e-9)
    # the series' minimum is the metric of metrics.json (same clearance lookup)
    flat = pos.reshape(-1, 2)
    assert got.min() == np.min(g.clearance_at_xy(flat[:, 0], flat[:, 1]))
    assert np.isinf(shore_distance_series(pos, GridMap(np.zeros((5, 5), bool), 1.0))).all()


# -- packed data ---------------------------------------------------------------------------
def test_packed_arrays_decode_to_the_run(tmp_path, run_folder):
    info = run_folder(tmp_path, n=4, samples=300, lost=(2, 100.0))
    vt_s = np.linspace(0, 300, 300)
    page = write_replay(tmp_path, vt_s=vt_s)
    d = page_data(page)
    n, F = d["n"], d["frames"]
    assert (n, F) == (4, 300)
    xy = unpack(d["xy"], "<f4").reshape(F, n, 2)
    np.testing.assert_allclose(xy[:, 0, 0], 100.0 + info["t"], atol=1e-3)
    np.testing.assert_allclose(xy[5, :, 1], info["ys"], atol=1e-4)
    act = np.unpackbits(unpack(d["active"], np.uint8), bitorder="little")[: F * n].reshape(F, n)
    assert act[:100, 2].all() and not act[100:, 2].any() and act[:, [0, 1, 3]].all()
    head = unpack(d["heading"], "<u2").reshape(F, n)
    assert (head == 0).all()
    sp = unpack(d["speed"], np.uint8).reshape(F, n) * d["speed_scale"]
    np.testing.assert_allclose(sp[:, 0], 1.0, atol=d["speed_scale"])
    assert sp[150, 2] == 0.0
    vt = unpack(d["vt"], "<f4").reshape(F, 2)
    np.testing.assert_allclose(vt[:, 0], 100.0 + vt_s, atol=1e-3)  # on the path at s
    cen = unpack(d["centroid"], "<f4").reshape(F, 2)
    np.testing.assert_allclose(cen[200, 1], info["ys"][[0, 1, 3]].mean(), atol=1e-4)
    assert d["visibility_m"] == 60.0 and d["near_miss_m"] == 6.0 and d["collision_m"] == 2.0
    assert d["map"]["png"].startswith("data:image/png;base64,")
    assert "OpenStreetMap contributors" in d["attribution"]
    assert d["ships"][0]["name"] == "ferry" and d["ships"][0]["domain_m"] == [90.0, 24.0]
    sxy = unpack(d["ship_xy"], "<f4").reshape(F, 1, 2)
    np.testing.assert_allclose(sxy[100, 0], [400.0, 120.0], atol=1e-3)  # resampled at t
    # strip: vehicles 0 and 1 stay line abreast at 12 m; nothing comes closer
    sep = unpack(d["strip"]["min_sep"], "<f4")
    assert len(unpack(d["strip"]["t"], "<f4")) == len(sep) == 300
    np.testing.assert_allclose(sep, 12.0, atol=1e-4)
    # the northernmost vehicle is nearest the land (cell centres up to y = 341 m)
    shore = unpack(d["strip"]["shore"], "<f4")
    np.testing.assert_allclose(shore, 341.0 - info["ys"].max(), atol=0.01)  # cells 2 m wide


def test_rewrite_keeps_the_virtual_target(tmp_path, run_folder):
    run_folder(tmp_path, n=3, samples=50, ships=False)
    write_replay(tmp_path, vt_s=np.arange(50.0))
    write_replay(tmp_path)  # as `usvswarm replay` does: no SimResult at hand
    d = page_data(tmp_path / "replay.html")
    vt = unpack(d["vt"], "<f4").reshape(-1, 2)
    np.testing.assert_allclose(vt[:, 0], 100.0 + np.arange(50.0), atol=1e-3)
    (tmp_path / "replay.html").unlink()
    write_replay(tmp_path)
    assert page_data(tmp_path / "replay.html")["vt"] is None


def test_page_text_is_escaped(tmp_path, run_folder):
    run_folder(tmp_path, n=2, samples=20, ships=False)
    scen = (tmp_path / "scenario.toml").read_text()
    (tmp_path / "scenario.toml").write_text(
        scen.replace('name = "synthetic"', 'name = "</script><script>alert(1)</script>"'))
    text = write_replay(tmp_path).read_text()
    assert text.count("</script>") == 2  # the template's own two: data cannot close them
    assert "<title>usvswarm replay: &lt;/script&gt;" in text
    assert page_data(tmp_path / "replay.html")["title"].endswith("<script>alert(1)</script>")


def test_no_network_reference_in_the_page(tmp_path, run_folder):
    run_folder(tmp_path, n=2, samples=20)
    text = write_replay(tmp_path).read_text()
    assert not re.search(r"(src|href)\s*=\s*[\"'](https?:)?//", text)
    assert "http://" not in text and "https://" not in text


def test_budgets_demo_scale_and_1000_vehicles(tmp_path, run_folder):
    from usvswarm.maps.coastline import portsmouth

    # the demo's size: the Portsmouth map, 3 USVs, 2570 s at 0.5 s
    demo = tmp_path / "demo"
    run_folder(demo, n=3, samples=5141, dt_s=0.5, ships=False, land_mask=portsmouth().land,
               resolution_m=3.6)
    size = write_replay(demo, vt_s=np.zeros(5141)).stat().st_size
    assert size < 3e6, size
    # 1000 USVs for 1800 instants: decimated to the sample budget, under 30 MB
    big = tmp_path / "big"
    run_folder(big, n=1000, samples=1800, ships=False)
    page = write_replay(big)
    d = page_data(page)
    assert d["frames"] * d["n"] <= MAX_VEHICLE_SAMPLES and d["recorded"] == 1800
    assert d["frames"] < 1800
    assert page.stat().st_size < 30e6


def test_foreign_or_broken_folders_are_export_errors(tmp_path, run_folder):
    with pytest.raises(ExportError, match="run folder not found"):
        load_run(tmp_path / "missing")
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(ExportError, match="not a usvswarm run folder"):
        load_run(tmp_path)
    with pytest.raises(ExportError, match="notes.txt: not a folder"):
        load_run(tmp_path / "notes.txt")
    run = tmp_path / "r"
    run_folder(run, n=2, samples=10, ships=False)
    (run / "trajectories.csv").write_text("t,vehicle,x_m\n0,0,1\n")
    with pytest.raises(ExportError, match=r"trajectories\.csv: missing column\(s\) y_m"):
        load_run(run)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "usvswarm.cli", *args], capture_output=True,
                          text=True, timeout=300)


def _one_line_error(res, *needles):
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    for n in needles:
        assert n in lines[0], lines[0]


def test_cli_replay(tmp_path, run_folder):
    _one_line_error(_cli("replay", str(tmp_path / "nowhere")), "nowhere", "not found")
    (tmp_path / "x.txt").write_text("x")
    _one_line_error(_cli("replay", str(tmp_path)), "not a usvswarm run folder")
    run = tmp_path / "run"
    run_folder(run, n=3, samples=30)
    res = _cli("replay", str(run))
    assert res.returncode == 0, res.stderr
    assert "replay.html" in res.stdout
    assert page_data(run / "replay.html")["n"] == 3
    (run / "plan.json").write_text("{not json")
    _one_line_error(_cli("replay", str(run)), "plan.json", "invalid JSON")
    # found by fuzzing run folders: an empty map.npy ended as "internal error" (exit 1)
    (run / "plan.json").unlink()
    (run / "map.npy").write_bytes(b"")
    _one_line_error(_cli("replay", str(run)), "map.npy", "not a readable .npy array")
    np.save(run / "map.npy", np.zeros((2, 3, 4), bool))
    _one_line_error(_cli("replay", str(run)), "map.npy", "2-D")


def test_report_links_the_replay_and_tables_per_vehicle(tmp_path):
    from usvswarm.viz.report import write_report

    metrics = {"min_separation_m": 5.0,
               "per_vehicle": [{"vehicle": i, "distance_m": 100.0 + i,
                                "energy_proxy_m3ps2": 3.5, "active_at_end": i != 1}
                               for i in range(3)]}
    page = write_report(tmp_path, {}, metrics, "", "t").read_text()
    assert "replay.html" not in page  # no page, no link
    assert "{'vehicle'" not in page and "{&#x27;vehicle" not in page
    table = re.search(r'<table id="table-per_vehicle".*?</table>', page, re.S).group(0)
    assert "<th>distance_m (m)</th>" in table and "<th>vehicle</th>" in table
    assert table.count("<tr>") == 4  # header + 3 vehicles
    assert '<td class="num">102</td>' in table and "<td>no</td>" in table
    (tmp_path / "replay.html").write_text("<html></html>")
    page = write_report(tmp_path, {}, metrics, "", "t").read_text()
    assert '<a href="replay.html">' in page
