"""A real sweep: the CLI on a tiny open-water scenario (kinematic USVs), 2 x 2 runs on Dask.

Determinism: each row equals the metrics of running its resolved scenario directly through
``usvswarm.pipeline.run_scenario`` (so the per-worker plan cache changes nothing).
"""

from __future__ import annotations

import math

import pytest
from scenario_text import open_water_toml

pytest.importorskip("usvswarm.sim.engine")

TINY = open_water_toml((80, 80), (20.0, 40.0), (120.0, 90.0), """
[vehicle]
model = "kinematic"
[initial]
spacing_m = 8.0
[sim]
t_max_s = 40.0
gps_noise_m = 0.3
""", name="tiny-open-water")

SWEEP = """
name = "tiny"
base = "tiny.toml"
seeds = 2
root_seed = 3
[axes]
n_vehicles = [2, 3]
"""

WALL = {"wall_time_s", "plan_wall_time_s", "sim_wall_time_s"}


def test_real_sweep_matches_direct_runs(tmp_path):
    from usvswarm.cli import main
    from usvswarm.pipeline import run_scenario
    from usvswarm.sweep import load_runs, load_sweep, metric_columns, plan_runs

    (tmp_path / "tiny.toml").write_text(TINY)
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(SWEEP)
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    df = load_runs(out / "runs.csv").set_index("run_id")
    assert len(df) == 4 and (df.status == "ok").all(), df.get("error")
    assert (out / "runs.parquet").exists() and (out / "summary.html").exists()
    # each run's whole wall time and its simulation's, side by side
    assert {"wall_time_s", "sim_wall_time_s", "plan_wall_time_s"} <= set(df.columns)
    assert ((df.sim_wall_time_s > 0) & (df.sim_wall_time_s <= df.wall_time_s)).all()

    runs = plan_runs(load_sweep(sweep))
    seeds = {r.seed for r in runs}
    assert len(seeds) == 2
    for run in (runs[0], runs[3]):
        direct = metric_columns(run_scenario(run.scenario, tmp_path / "direct",
                                              write=False).metrics)
        row = df.loc[run.run_id]
        assert row.seed == run.seed == direct["seed"]
        for key, value in direct.items():
            if key in WALL or key == "seed":
                continue
            got = row[key]
            if value is None or (isinstance(value, float) and math.isnan(value)):
                assert got is None or got != got, key
            elif isinstance(value, float):
                assert float(got) == pytest.approx(value, rel=1e-12, abs=1e-12), key
            else:
                assert got == value, key
    # the noise draws differ between the two seeds of one axis point
    a, b = df.loc[runs[0].run_id], df.loc[runs[1].run_id]
    assert a.centroid_xte_rms_m != b.centroid_xte_rms_m
    # and through the command line: `usvswarm run DIR/scenarios/<run_id>.toml` gives the row
    rid = runs[3].run_id
    scen = out / "scenarios" / f"{rid}.toml"
    assert scen.is_file()
    assert main(["run", str(scen), "--out", str(tmp_path / "cli"), "--no-progress"]) == 0
    import json

    m = json.loads((tmp_path / "cli" / "metrics.json").read_text())
    for key in ("min_separation_m", "centroid_xte_rms_m", "duration_s", "speed_ref_max_mps"):
        assert float(df.loc[rid][key]) == pytest.approx(m[key], rel=1e-12, abs=1e-12), key


def test_cold_kernel_cache_is_announced_before_a_sweep(tmp_path, monkeypatch, capsys):
    """``usvswarm sweep`` says it will compile (cold cache) once the sweep file is read and
    before any run; a sweep file with an error gets only its one line on stderr."""
    from usvswarm import cli

    monkeypatch.setattr(cli, "_kernels_not_cached", lambda: True)
    (tmp_path / "tiny.toml").write_text(TINY)
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(SWEEP.replace("seeds = 2", "seeds = 1").replace("[2, 3]", "[2]"))
    assert cli.main(["sweep", str(sweep), "--out", str(tmp_path / "o"), "--workers", "1",
                     "--no-progress"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("usvswarm: compiling the simulation kernels"), out
    assert out[1].startswith("sweep tiny: 1 runs"), out
    sweep.write_text(SWEEP.replace('base = "tiny.toml"', 'base = "missing.toml"'))
    assert cli.main(["sweep", str(sweep), "--out", str(tmp_path / "o2"), "--workers", "1",
                     "--no-progress"]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and len(cap.err.strip().splitlines()) == 1, cap
