"""Bad input: exit code 2 and one line naming what and where; never a traceback."""

import os
import subprocess
import sys

import numpy as np
import pytest


def run_cli(*args, cwd=None, env=None):
    return subprocess.run([sys.executable, "-m", "usvswarm.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300,
                          env=None if env is None else {**os.environ, **env})


def assert_one_line_error(res, *needles):
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert "Traceback" not in res.stderr
    for n in needles:
        assert n in lines[0], lines[0]


def run_scenario_text(tmp_path, text):
    """``usvswarm run`` of a scenario file holding ``text``."""
    f = tmp_path / "s.toml"
    f.write_text(text)
    return run_cli("run", str(f), "--out", str(tmp_path / "o"))


def test_unknown_scenario(tmp_path):
    assert_one_line_error(run_cli("run", "nowhere.toml", "--out", str(tmp_path / "o")), "nowhere.toml")


def test_bad_scenario_key(tmp_path):
    assert_one_line_error(run_scenario_text(tmp_path, '[swarm]\nalpha = "x"\n'), "swarm.alpha")


def test_plan_map_not_an_image(tmp_path):
    f = tmp_path / "map.png"
    f.write_text("not an image")
    res = run_cli("plan", "--map", str(f), "--resolution-m", "3", "--start", "1,1", "--goal", "5,5",
                  "--out", str(tmp_path / "o"))
    assert_one_line_error(res, "map.png")


def test_plan_negative_resolution(tmp_path):
    f = tmp_path / "m.npy"
    np.save(f, np.zeros((10, 10), bool))
    res = run_cli("plan", "--map", str(f), "--resolution-m", "-3", "--start", "1,1", "--goal", "5,5",
                  "--out", str(tmp_path / "o"))
    assert_one_line_error(res, "-3")


def test_plan_start_on_land(tmp_path):
    land = np.zeros((40, 40), bool)
    land[:, :10] = True
    f = tmp_path / "m.npy"
    np.save(f, land)
    res = run_cli("plan", "--map", str(f), "--resolution-m", "1", "--start", "5,20",
                  "--goal", "35,20", "--safety-m", "3", "--out", str(tmp_path / "o"))
    assert_one_line_error(res, "start", "land")


def test_plan_start_in_safety_zone_reports_nearest(tmp_path):
    land = np.zeros((40, 40), bool)
    land[:, :10] = True
    f = tmp_path / "m.npy"
    np.save(f, land)
    res = run_cli("plan", "--map", str(f), "--resolution-m", "1", "--start", "11.5,20",
                  "--goal", "35,20", "--safety-m", "5", "--out", str(tmp_path / "o"))
    assert_one_line_error(res, "start", "from land")


def test_plan_no_path(tmp_path):
    land = np.zeros((40, 40), bool)
    land[:, 18:22] = True
    f = tmp_path / "m.npy"
    np.save(f, land)
    res = run_cli("plan", "--map", str(f), "--resolution-m", "1", "--start", "5,20",
                  "--goal", "35,20", "--safety-m", "1", "--out", str(tmp_path / "o"))
    assert_one_line_error(res, "path")


@pytest.mark.parametrize("flag,value", [("--start", "abc"), ("--start-px", "1,2,3")])
def test_plan_bad_point(tmp_path, flag, value):
    res = run_cli("plan", flag, value, "--goal", "5,5", "--out", str(tmp_path / "o"))
    assert_one_line_error(res, flag)


def test_argparse_errors_are_one_line():
    assert_one_line_error(run_cli("run"), "scenario")


def test_existing_out_not_overwritten(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    res = run_cli("run", "paper-eq1", "--out", str(out))
    assert_one_line_error(res, "not empty")
    assert (out / "keep.txt").read_text() == "x"


def _gpkg_land(path, layer="land"):
    import pyogrio.raw
    import shapely

    poly = shapely.box(-1.11, 50.78, -1.10, 50.79)
    pyogrio.raw.write(path, np.array([shapely.to_wkb(poly)], dtype=object), [], [],
                      layer=layer, crs="EPSG:4326", geometry_type="Polygon", driver="GPKG")


def test_plan_bbox_outside_chart(tmp_path):
    f = tmp_path / "land.gpkg"
    _gpkg_land(f)
    res = run_cli("plan", "--map", str(f), "--resolution-m", "5", "--bbox", "10,10,10.1,10.1",
                  "--start", "1,1", "--goal", "5,5", "--out", str(tmp_path / "o"))
    assert_one_line_error(res, "land.gpkg")


def test_plan_geotiff_without_georeference(tmp_path):
    import warnings

    import rasterio

    f = tmp_path / "plain.tif"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with rasterio.open(f, "w", driver="GTiff", width=20, height=20, count=1, dtype="uint8") as ds:
            ds.write(np.zeros((1, 20, 20), np.uint8))
    res = run_cli("plan", "--map", str(f), "--start", "1,1", "--goal", "5,5",
                  "--out", str(tmp_path / "o"))
    assert_one_line_error(res, "plain.tif", "georeference")


def test_scenario_path_over_land(tmp_path):
    text = '[map]\nsource = "portsmouth"\n[path]\nwaypoints_px = [[520, 730], [700, 400]]\n'
    assert_one_line_error(run_scenario_text(tmp_path, text), "crosses land")


def test_negative_seed(tmp_path):
    assert_one_line_error(run_scenario_text(tmp_path, "[sim]\nseed = -3\n"), "sim", "seed")


def test_vehicle_parameter_check_names_the_key(tmp_path):
    """A value the dataclass itself rejects still names file and key path."""
    res = run_scenario_text(tmp_path, '[vehicle]\nmodel = "otter"\n\n[vehicle.otter]\n'
                                      "crossflow_strips = -1\n")
    assert_one_line_error(res, "s.toml", "vehicle.otter", "crossflow_strips", "-1")


@pytest.mark.parametrize("value", ["0", "two"])
def test_bad_numba_thread_count(tmp_path, value):
    res = run_cli("run", "portsmouth", "--out", str(tmp_path / "o"),
                  env={"NUMBA_NUM_THREADS": value})
    assert_one_line_error(res, "NUMBA_NUM_THREADS", value)
