"""End to end through the command line, as a user runs it."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

REQUIRED_METRICS = [
    "arrived", "duration_s", "min_separation_m", "min_shore_distance_m", "near_misses",
    "collisions", "groundings", "centroid_xte_rms_m", "centroid_xte_final_m",
    "speed_ref_min_mps", "speed_ref_max_mps", "path_length_m", "per_vehicle",
]
TRAJ_COLUMNS = ["t", "vehicle", "x_m", "y_m", "heading_rad", "speed_mps", "speed_ref_mps",
                "heading_ref_rad"]


def cli(*args, cwd=None):
    res = subprocess.run([sys.executable, "-m", "usvswarm.cli", *args], capture_output=True,
                         text=True, cwd=cwd, timeout=600)
    return res


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory):
    cwd = tmp_path_factory.mktemp("demo")
    res = cli("demo", cwd=cwd)
    assert res.returncode == 0, res.stderr
    assert "arrived yes" in res.stdout
    return cwd / "usvswarm-out"


def test_demo_writes_the_run_folder(demo_dir):
    for name in ["scenario.toml", "plan.json", "map.npy", "metrics.json", "trajectories.csv",
                 "report.html", "plan.png", "path.csv"]:
        assert (demo_dir / name).is_file(), name
    for fig in ["tracks", "formations", "speed_refs", "tracking", "separation", "shore_clearance",
                "cross_track"]:
        assert (demo_dir / "figures" / f"{fig}.png").is_file(), fig
    m = json.loads((demo_dir / "metrics.json").read_text())
    for k in REQUIRED_METRICS:
        assert k in m, k
    assert m["arrived"] and m["groundings"] == 0 and m["collisions"] == 0
    assert len(m["per_vehicle"]) == 3
    df = pd.read_csv(demo_dir / "trajectories.csv")
    assert list(df.columns[: len(TRAJ_COLUMNS)]) == TRAJ_COLUMNS
    assert df.vehicle.nunique() == 3
    land = np.load(demo_dir / "map.npy")
    plan = json.loads((demo_dir / "plan.json").read_text())
    assert land.dtype == bool and list(land.shape) == plan["map"]["shape"] == [800, 800]
    assert plan["map"]["resolution_m"] == 3.6
    # no vehicle ever on a land cell, checked independently from the saved mask
    res = plan["map"]["resolution_m"]
    col = np.floor(df.x_m / res).astype(int)
    row = (land.shape[0] - 1 - np.floor(df.y_m / res)).astype(int)
    assert not land[row, col].any()
    html = (demo_dir / "report.html").read_text()
    assert "data:image/png;base64" in html and "OpenStreetMap" in html


def test_scenario_toml_of_a_run_reproduces_it(demo_dir, tmp_path):
    res = cli("run", str(demo_dir / "scenario.toml"), "--out", str(tmp_path / "again"))
    assert res.returncode == 0, res.stderr
    a = pd.read_csv(demo_dir / "trajectories.csv")
    b = pd.read_csv(tmp_path / "again" / "trajectories.csv")
    pd.testing.assert_frame_equal(a, b)


def test_demo_twice_never_overwrites(demo_dir):
    res = cli("demo", "--vehicles", "2", cwd=demo_dir.parent)
    assert res.returncode == 0, res.stderr
    assert (demo_dir.parent / "usvswarm-out-2" / "metrics.json").is_file()
    assert json.loads((demo_dir / "metrics.json").read_text())["n_vehicles"] == 3


def test_run_exports_by_default(demo_dir):
    ex = demo_dir / "export"
    assert (ex / "tracks.geojson").is_file() and (ex / "tracks.gpx").is_file()
    assert len(list((ex / "missions").glob("*.waypoints"))) == 3


def test_plan_command_table1_pixels(tmp_path):
    res = cli("plan", "--start-px", "238,212", "--goal-px", "299,312", "--out", str(tmp_path))
    # Table 1's start lies inside Portsmouth's 72 m safety zone on the OSM map or not; either
    # way the answer is a plan or one clear line
    if res.returncode == 0:
        plan = json.loads((tmp_path / "plan.json").read_text())
        for k in ["cells", "cost", "cost_unit", "waypoints_m", "expanded"]:
            assert k in plan
        assert (tmp_path / "plan.png").is_file()
    else:
        assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1


def test_plan_command_with_current(tmp_path):
    res = cli("plan", "--start-px", "520,730", "--goal-px", "130,160", "--current", "0.2,0.0",
              "--speed-mps", "1.0", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["cost_unit"] == "s"
    assert plan["cells"][0] == [730, 520] and plan["cells"][-1] == [160, 130]


def test_plan_command_lonlat(tmp_path):
    res = cli("plan", "--start-lonlat", "-1.1000,50.7810", "--goal-lonlat", "-1.1140,50.7960",
              "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["waypoints_lonlat"][0] == pytest.approx([-1.1000, 50.7810], abs=1e-6)


@pytest.mark.parametrize("lonlat", ["200,50", "-1.1,95", "-181,50.8"])
def test_plan_command_bad_lonlat_is_one_line(tmp_path, lonlat):
    """A longitude or latitude out of range is named as such (it used to be reported as a
    point millions of metres off the map)."""
    res = cli("plan", "--start-lonlat", lonlat, "--goal-lonlat", "-1.1140,50.7960",
              "--out", str(tmp_path))
    assert res.returncode == 2
    assert res.stderr.count("\n") == 1 and "planner.start_lonlat" in res.stderr
    assert "not a longitude in -180..180 and a latitude in -90..90" in res.stderr


def test_scenario_show_is_a_starting_file(tmp_path):
    res = cli("scenario", "show", "portsmouth")
    assert res.returncode == 0
    f = tmp_path / "mine.toml"
    f.write_text(res.stdout)
    res = cli("scenario", "show", str(f), "--resolved")
    assert res.returncode == 0 and "[swarm]" in res.stdout


def test_map_command_bad_bbox():
    res = cli("map", "--bbox", "1,2,3", "--resolution-m", "5", "--out", "x.tif")
    assert res.returncode == 2 and "--bbox" in res.stderr


def test_map_command_builds_a_georeferenced_map(tmp_path):
    """`usvswarm map` from the full OSM data: Portsmouth entrance area, then plan on it."""
    out = tmp_path / "entrance.tif"
    res = cli("map", "--bbox", "-1.1200,50.7850,-1.1000,50.7950", "--resolution-m", "10",
              "--out", str(out))
    assert res.returncode == 0, res.stderr
    from usvswarm.maps.io import load_map

    g = load_map(out)
    assert g.georef is not None and g.resolution_m == 10.0
    assert 0.2 < g.land.mean() < 0.8  # land and water both present
    x, y = g.lonlat_to_xy(-1.1105, 50.7900)  # the harbour entrance is water
    assert not g.is_land_xy(float(x), float(y))
