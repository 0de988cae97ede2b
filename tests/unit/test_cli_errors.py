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


@pytest.mark.parametrize(
    "land_cols,start,safety_m,needles",
    [
        (slice(0, 10), "5,20", "3", ("start", "land")),
        (slice(0, 10), "11.5,20", "5", ("start", "from land")),  # reports the nearest point
        (slice(18, 22), "5,20", "1", ("path",)),
    ],
    ids=["start-on-land", "start-in-safety-zone", "no-path"],
)
def test_plan_blocked(tmp_path, land_cols, start, safety_m, needles):
    """A 40 x 40 m map with a land strip: start on land, in the safety zone, or cut off."""
    land = np.zeros((40, 40), bool)
    land[:, land_cols] = True
    f = tmp_path / "m.npy"
    np.save(f, land)
    res = run_cli("plan", "--map", str(f), "--resolution-m", "1", "--start", start,
                  "--goal", "35,20", "--safety-m", safety_m, "--out", str(tmp_path / "o"))
    assert_one_line_error(res, *needles)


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


def test_path_check_finds_land_in_a_later_chunk(monkeypatch):
    """The path is sampled every half cell a chunk at a time: land past the first chunk is
    found, at the same place as with one chunk."""
    import usvswarm.pipeline as pl
    from usvswarm.errors import PlanningError
    from usvswarm.maps.grid import GridMap
    from usvswarm.planning.paths import SplinePath

    land = np.zeros((50, 200), bool)
    land[:, 170:] = True  # land from x = 170 m (1 m cells)
    grid = GridMap(land, 1.0)
    path = SplinePath.from_waypoints(np.array([[5.0, 25.0], [100.0, 25.0], [190.0, 25.0]]))
    msgs = []
    for chunk in (pl.PATH_CHECK_CHUNK, 7):
        monkeypatch.setattr(pl, "PATH_CHECK_CHUNK", chunk)
        with pytest.raises(PlanningError, match="crosses land") as exc:
            pl._check_path_on_water(path, grid)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1] and "x 170" in msgs[0]
    monkeypatch.setattr(pl, "PATH_CHECK_CHUNK", 7)
    pl._check_path_on_water(SplinePath.from_waypoints(np.array([[5.0, 25.0], [160.0, 25.0]])),
                            grid)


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


# ------------------------------------------------------------------ absurd sizes (issue 10.4)
_SMALL = ('[map]\nsource = "open-water"\nsize_px = [100, 100]\nresolution_m = 2.0\n'
          "[path]\nwaypoints_m = [[20.0, 100.0], [180.0, 100.0]]\n"
          "[outputs]\nfigures = false\nreport = false\nexport = false\n")


@pytest.mark.parametrize("section,needles", [
    ("[initial]\nn_vehicles = 1e30\n", ("initial.n_vehicles", "expected an integer", "1e+30")),
    ("[initial]\nn_vehicles = 9000000000000000000\n", ("initial", "n_vehicles", "1000000")),
    ("[initial]\nspacing_m = 1e300\n", ("initial", "formation spans")),
    ("[sim]\nt_max_s = 1e300\n", ("sim", "t_max_s / dt_s", "steps")),
    # found by fuzzing: 6e11 steps of 1e-9 s under the step bound, a run of hours
    ("[sim]\ndt_s = 1e-9\nt_max_s = 600\nrecord_dt_s = 1e-9\n", ("sim", "dt_s must be >= 0.0001 s", "1e-09")),
    ("[sim]\nseed = 1.5\n", ("sim.seed", "expected an integer")),
    # found by fuzzing: an OverflowError ("internal error", exit 1) in the compiled kernels
    ("[sim]\nseed = 99999999999999999999999\n", ("sim", "seed", "2**63 - 1")),
    # found by fuzzing: numpy's "Maximum allowed size exceeded" ("internal error", exit 1)
    ("", ("map", "resolution_m must be >= 0.01 m", "1e-300")),
    # found by fuzzing: the swarm flung to 1e302 m, then the metrics' nearest-point search
    # looped for ever
    ("[current]\neast_mps = -1e300\n", ("current", "1e+300 m/s is more than 12 m/s")),
    ("[current]\nnorth_mps = nan\n", ("current.north_mps", "expected a finite number")),
    ("[guidance]\nspeed_mps = 1e300\n", ("guidance", "speed_mps must be <= 100 m/s")),
    # found by fuzzing: 10^8 Otter sub-steps per step, a run that never ends
    ("[vehicle.otter]\nmax_substep_s = 1e-9\n",
     ("sim.dt_s / vehicle.otter.max_substep_s", "1e+08 sub-steps", "10,000", "1e-05 s")),
    ("[sim]\ndt_s = 1e4\nt_max_s = 1e5\nrecord_dt_s = 1e4\n[swarm]\nsafety = \"paper\"\n"
     "[vehicle.reference]\nenabled = false\n", ("sim.dt_s", "5e+05 sub-steps")),
    ("[vehicle.otter]\ncrossflow_strips = 100000000\n",
     ("vehicle.otter", "crossflow_strips", "[0, 1000]", "100000000")),
])
def test_absurd_numbers_are_one_line(tmp_path, section, needles):
    text = _SMALL + section if section else _SMALL.replace("resolution_m = 2.0",
                                                           "resolution_m = 1e-300")
    res = run_scenario_text(tmp_path, text)
    assert_one_line_error(res, "s.toml", *needles)


def test_absurd_open_water_map_is_one_line(tmp_path):
    text = _SMALL.replace("size_px = [100, 100]", "size_px = [100000000, 100000000]")
    assert_one_line_error(run_scenario_text(tmp_path, text), "s.toml", "map", "size_px")


def test_vehicles_flag_beyond_the_bound(tmp_path):
    res = run_cli("run", "paper-eq1", "--vehicles", str(10**30), "--out", str(tmp_path / "o"))
    assert_one_line_error(res, "--vehicles", "1000000")


def test_seed_flag_beyond_int64(tmp_path):
    res = run_cli("run", "paper-eq1", "--seed", str(2**63), "--out", str(tmp_path / "o"))
    assert_one_line_error(res, "--seed", str(2**63), "2**63 - 1")


def test_huge_t_max_runs_with_memory_of_the_simulated_time(tmp_path):
    """t_max_s = 1e9 used to preallocate the recorder for 1e9 s (numpy asked for 14.9 GiB):
    the records now grow with the simulated time, so the short run simply arrives."""
    import json

    res = run_scenario_text(tmp_path, _SMALL + "[sim]\nt_max_s = 1e9\n")
    assert res.returncode == 0, res.stderr
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["arrived"] and m["duration_s"] < 600


def test_request_that_cannot_fit_fails_before_it_starts(tmp_path, monkeypatch, capsys):
    """With little memory left, the run stops before its first step: one line, exit 2,
    saying how much it would need."""
    import usvswarm.memory as mem
    from usvswarm import cli

    monkeypatch.setattr(mem, "available_bytes", lambda: 2**20)  # the map fits, the swarm not
    f = tmp_path / "s.toml"
    f.write_text(_SMALL + "[initial]\nn_vehicles = 200\n")
    rc = cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert "simulating 200 vehicles needs" in err[0] and "available" in err[0], err[0]
    assert not (tmp_path / "o" / "metrics.json").exists()


def test_open_water_map_that_cannot_fit(tmp_path, monkeypatch, capsys):
    import usvswarm.memory as mem
    from usvswarm import cli

    monkeypatch.setattr(mem, "available_bytes", lambda: 1000)
    f = tmp_path / "s.toml"
    f.write_text(_SMALL)
    rc = cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "map.size_px" in err[0] and "needs" in err[0], err


def test_plan_bad_safety_is_one_line(tmp_path):
    res = run_cli("plan", "--start", "1,1", "--goal", "5,5", "--safety-m", "wide",
                  "--out", str(tmp_path / "o"))
    assert_one_line_error(res, "--safety-m", "wide")


def test_summary_names_report_only_when_written(tmp_path):
    """The run summary points at report.html only if the run wrote one (report = false)."""
    res = run_scenario_text(tmp_path, _SMALL)
    assert res.returncode == 0, res.stderr
    assert "outputs in" in res.stdout and "report.html" not in res.stdout


# ------------------------------------------------------------------ the first run's note
def test_cold_kernel_cache_is_announced_before_the_run(tmp_path, monkeypatch, capsys):
    """A run that will compile the step loop says so before the silent wait (the first run
    after an install takes minutes), on stdout: a bad input still ends with one line on
    stderr; a fresh interpreter with an empty numba cache folder sees a cold cache."""
    code = "from usvswarm.cli import _kernels_not_cached as f; print(f())"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "nc")})
    assert res.stdout.strip() == "True", res.stderr
    from usvswarm import cli

    monkeypatch.setattr(cli, "_kernels_not_cached", lambda: True)
    f = tmp_path / "s.toml"
    f.write_text(_SMALL + "[sim]\nt_max_s = 5.0\n[initial]\nn_vehicles = 2\n")
    assert cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "compiling the simulation kernels" in out and "later runs load them" in out
    # an error found after the note (in planning): still one line on stderr
    f.write_text(_SMALL.replace("[180.0, 100.0]", "[1e6, 100.0]"))
    assert cli.main(["run", str(f), "--out", str(tmp_path / "o2"), "--no-progress"]) == 2
    cap = capsys.readouterr()
    err = [ln for ln in cap.err.splitlines() if ln.strip()]
    assert len(err) == 1 and "compiling" in cap.out, (err, cap.out)


def test_summary_names_the_safety_law_and_the_sensing():
    """Which law a run's summary is about, and what its vehicles knew of each other."""
    import dataclasses

    from usvswarm.cli import _safety_line
    from usvswarm.params.sensing import SafetyLaw, SensingParams
    from usvswarm.scenario import load_scenario

    sc = load_scenario("portsmouth")
    line = _safety_line(sc, {"barrier_active_fraction": 0.25})
    assert line == "  safety law: barrier filter (acted in 25.0 % of vehicle records); sensing: ideal"
    noisy = sc.replace(
        swarm=dataclasses.replace(sc.swarm, safety=SafetyLaw.PAPER),
        sensing=SensingParams(gnss_noise_m=0.5, gnss_tau_s=30.0, broadcast_hz=2.0,
                              latency_s=0.4, packet_loss=0.1))
    line = _safety_line(noisy, {})
    assert line.startswith("  safety law: paper (no filter); sensing: GNSS 0.5 m (tau 30 s)")
    assert "radio 2 Hz, latency 0.4 s, loss 10 %" in line
