"""Sweeps: file validation, run plan, journal, resume and summary (fast fakes, threaded Dask)."""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scenario_text import open_water_toml

from usvswarm.errors import ScenarioError
from usvswarm.sweep import (
    RunStatus,
    apply_axes,
    current_en,
    execute_run,
    load_runs,
    load_sweep,
    mean_ci,
    metric_columns,
    parse_sweep,
    plan_runs,
    read_journal,
    run_sweep,
    run_sweep_cli,
    seed_for,
    wilson_interval,
)

TINY = open_water_toml((60, 60), (20.0, 20.0), (100.0, 40.0), """
[vehicle]
model = "kinematic"
[sim]
t_max_s = 30.0
""", name="tiny")

SWEEP = """
name = "unit"
base = "tiny.toml"
seeds = 2
root_seed = 7
[axes]
n_vehicles = [2, 3]
current_speed_mps = [0.0, 0.1]
current_direction_deg = [90.0]
[run]
t_max_s = 20.0
"""


@pytest.fixture()
def sweep_file(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY)
    p = tmp_path / "sweep.toml"
    p.write_text(SWEEP)
    return p


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                           dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def fake_metrics(sc) -> dict:
    """A deterministic stand-in for the pipeline's metrics."""
    n = sc.initial.n_vehicles
    s = sc.sim.seed
    return {
        "arrived": s % 3 != 0,
        "duration_s": 10.0 + n,
        "n_vehicles": n,
        "min_separation_m": 3.0 + (s % 100) / 50.0,
        "collisions": 0,
        "groundings": 0,
        "min_shore_distance_m": None,
        "centroid_xte_rms_m": 0.1 * n + sc.current.east_mps,
        "seed": s,
        "nested": {"a": 1.5},
        "per_vehicle": [{"vehicle": i, "distance_m": 10.0 * (i + 1),
                         "energy_proxy_m3ps2": 1.0, "active_at_end": i != 0} for i in range(n)],
    }


@dataclasses.dataclass(frozen=True)
class CountingRun:
    """Fake run function recording every call in a file; raises for the listed vehicle counts."""

    log: str
    fail_n: tuple[int, ...] = ()

    def __call__(self, sc) -> dict:
        with open(self.log, "a") as fh:
            fh.write(f"{sc.initial.n_vehicles},{sc.sim.seed},{sc.current.east_mps}\n")
        if sc.initial.n_vehicles in self.fail_n:
            raise RuntimeError(f"boom n={sc.initial.n_vehicles}")
        return fake_metrics(sc)


def calls(log: Path) -> int:
    return len(log.read_text().splitlines()) if log.exists() else 0


# -- sweep file ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "text,needle",
    [
        ("bogus = 1", "bogus: unknown key"),
        ("[axes]\nwind = [1.0]", "axes.wind: unknown key"),
        ("[axes]\nn_vehicles = [2, 'x']", "axes.n_vehicles[1]: expected an integer"),
        ("[axes]\nn_vehicles = [0]", "n_vehicles must be >= 1, got 0"),
        ("[axes]\nspacing_m = []", "spacing_m: empty list"),
        ("[axes]\nvehicle_model = ['boat']", "'boat'"),
        ("[axes]\noffset_m = [[1.0]]", "axes.offset_m[0]"),
        ("seeds = 0", "seeds must be >= 1, got 0"),
        ("root_seed = -1", "root_seed must be >= 0"),
        ("[run]\nt_max_s = -5", "t_max_s must be > 0"),
        ("[run]\nfigures = 'yes'", "run.figures: expected true or false"),
        ("base_dir = '/'", "base_dir: unknown key"),
        ("name = ", "not valid TOML"),
    ],
)
def test_bad_sweep_files_name_the_key(text, needle):
    with pytest.raises(ScenarioError, match=None) as exc:
        parse_sweep(text, "s.toml")
    assert needle in str(exc.value)
    assert str(exc.value).startswith("s.toml")


def test_missing_sweep_file(tmp_path):
    with pytest.raises(ScenarioError, match="no such sweep file"):
        load_sweep(tmp_path / "nope.toml")


def test_missing_base(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('base = "missing.toml"\n')
    with pytest.raises(ScenarioError, match="missing.toml"):
        plan_runs(load_sweep(p))


# -- run plan --------------------------------------------------------------------------------
def test_plan_order_ids_and_common_random_numbers(sweep_file):
    spec = load_sweep(sweep_file)
    runs = plan_runs(spec)
    assert spec.n_runs == len(runs) == 2 * 2 * 1 * 2
    assert [r.run_id for r in runs] == [f"r{i:04d}" for i in range(8)]
    assert [r.run_id for r in plan_runs(spec)] == [r.run_id for r in runs]  # stable
    # seeds vary fastest, then the last axis, then the first
    assert [r.seed_index for r in runs] == [0, 1] * 4
    assert [r.scenario.initial.n_vehicles for r in runs] == [2, 2, 2, 2, 3, 3, 3, 3]
    assert [r.scenario.current.east_mps for r in runs] == [0.0, 0.0, 0.1, 0.1] * 2
    # common random numbers: the seed depends on the seed index only
    s0 = int(np.random.SeedSequence([7, 0]).generate_state(1)[0])
    s1 = int(np.random.SeedSequence([7, 1]).generate_state(1)[0])
    assert {r.seed for r in runs if r.seed_index == 0} == {s0}
    assert {r.seed for r in runs if r.seed_index == 1} == {s1}
    assert all(r.scenario.sim.seed == r.seed for r in runs)
    sc = runs[0].scenario
    assert sc.sim.t_max_s == 20.0
    assert not (sc.outputs.figures or sc.outputs.report or sc.outputs.export)


def test_apply_axes_sections(sweep_file):
    from usvswarm.scenario import VehicleKind, VehicleLoss

    base = plan_runs(load_sweep(sweep_file))[0].scenario
    sc = apply_axes(base, {"spacing_m": 7.0, "offset_m": (-5.0, 2.0), "visibility_m": 40.0,
                           "alpha": 0.3, "beta": 1.5, "eta_m": 2.5, "k_sat": 0.7,
                           "gps_noise_m": 0.5, "loss_time_s": 12.0, "vehicle_model": "otter",
                           "current_speed_mps": 0.2, "current_direction_deg": 180.0}, seed=5)
    assert sc.initial.spacing_m == 7.0 and sc.initial.offset_m == (-5.0, 2.0)
    sw = sc.swarm
    assert (sw.visibility_m, sw.alpha, sw.beta, sw.eta_m, sw.k_sat) == (40.0, 0.3, 1.5, 2.5, 0.7)
    assert sc.sim.gps_noise_m == 0.5 and sc.sim.seed == 5
    assert sc.sim.losses == (VehicleLoss(0, 12.0),)
    assert sc.vehicle.model is VehicleKind.OTTER
    assert sc.current.east_mps == 0.0 and sc.current.north_mps == pytest.approx(-0.2)
    assert apply_axes(sc, {"loss_time_s": -1.0}, seed=5).sim.losses == ()
    # untouched sections stay the base's
    assert sc.map == base.map and sc.planner == base.planner


def test_invalid_axis_value_names_it(sweep_file):
    base = plan_runs(load_sweep(sweep_file))[0].scenario
    with pytest.raises(ScenarioError, match="needs axes.current_direction_deg"):
        apply_axes(base, {"current_speed_mps": 0.1}, seed=0)
    with pytest.raises(ScenarioError, match="gps_noise_m"):
        apply_axes(base, {"gps_noise_m": -1.0}, seed=0)


@settings(max_examples=40, deadline=None)
@given(st.floats(0, 2), st.floats(-720, 720))
def test_current_direction_convention(speed, direction):
    e, n = current_en(speed, direction)
    assert math.hypot(e, n) == pytest.approx(speed, abs=1e-12)
    if speed > 1e-6:
        # clockwise from north: bearing of (e, n) is atan2(e, n)
        bearing = math.degrees(math.atan2(e, n)) % 360
        assert min(abs(bearing - direction % 360), 360 - abs(bearing - direction % 360)) < 1e-6


def test_cardinal_currents():
    assert current_en(0.2, 90.0) == (0.2, 0.0)
    assert current_en(0.2, 0.0) == (0.0, 0.2)


def test_seed_for_formula():
    assert seed_for(42, 3) == int(np.random.SeedSequence([42, 3]).generate_state(1)[0])
    assert len({seed_for(42, k) for k in range(50)}) == 50


# -- rows ----------------------------------------------------------------------------------
def test_metric_columns_aggregates_per_vehicle():
    from usvswarm.scenario import Scenario

    flat = metric_columns(fake_metrics(Scenario().with_vehicles(3)))
    assert flat["total_distance_m"] == 60.0
    assert flat["total_energy_proxy_m3ps2"] == 3.0
    assert flat["n_active_at_end"] == 2
    assert flat["nested.a"] == 1.5
    assert "per_vehicle" not in flat and "min_shore_distance_m" in flat


def test_execute_run_records_errors(sweep_file, tmp_path):
    run = plan_runs(load_sweep(sweep_file))[4]  # n = 3
    row = execute_run(run, CountingRun(str(tmp_path / "log"), fail_n=(3,)))
    assert row["status"] is RunStatus.ERROR and row["success"] is False
    assert row["error"] == "RuntimeError: boom n=3"
    ok = execute_run(run, CountingRun(str(tmp_path / "log")))
    assert ok["status"] is RunStatus.OK and ok["error"] == "" and ok["run_id"] == run.run_id
    assert ok["seed"] == run.seed and ok["n_vehicles"] == 3 and ok["wall_time_s"] >= 0


# -- statistics ------------------------------------------------------------------------------
def test_wilson_interval_known_values():
    lo, hi = wilson_interval(5, 10)
    assert (float(lo), float(hi)) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    lo, hi = wilson_interval(0, 10)
    assert float(lo) == pytest.approx(0.0, abs=1e-12) and float(hi) == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(10, 10)
    assert float(hi) == pytest.approx(1.0) and float(lo) == pytest.approx(0.7225, abs=1e-4)


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 500).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_contains_estimate(kn):
    k, n = kn
    lo, hi = wilson_interval(k, n)
    assert -1e-12 <= lo <= k / n + 1e-12 <= hi + 2e-12 <= 1 + 3e-12


def test_mean_ci_t_interval():
    m, lo, hi = mean_ci([1.0, 2.0, 3.0, np.nan])
    assert m == 2.0
    assert hi - m == pytest.approx(4.302652729911275 / math.sqrt(3), rel=1e-9)
    assert math.isnan(mean_ci([1.0])[1])


# -- the engine with a fake run function ------------------------------------------------------
def test_sweep_records_every_run_and_errors(sweep_file, tmp_path, client):
    log = tmp_path / "calls.log"
    out = tmp_path / "out"
    res = run_sweep(load_sweep(sweep_file), out, client=client,
                    run_fn=CountingRun(str(log), fail_n=(3,)), parquet_every=3)
    assert (res.n_runs, res.n_submitted, res.n_ok, res.n_error) == (8, 8, 4, 4)
    assert calls(log) == 8
    df = load_runs(out / "runs.csv")
    assert sorted(df.run_id) == [f"r{i:04d}" for i in range(8)]
    bad = df[df.status == "error"]
    assert set(bad.n_vehicles) == {3} and (bad.error == "RuntimeError: boom n=3").all()
    assert not bad.success.any()
    good = df[df.status == "ok"].set_index("run_id")
    assert (good.total_distance_m == 30.0).all()  # 10 + 20 for two vehicles
    assert list(good.success) == [bool(s % 3) for s in good.seed]
    import pandas as pd

    pq = pd.read_parquet(out / "runs.parquet")
    assert len(pq) == 8 and set(pq.columns) == set(df.columns)
    assert (out / "sweep.toml").read_text() == SWEEP
    html = (out / "summary.html").read_text()
    assert html.count("data:image/png;base64,") >= 4 and "boom n=3" in html
    for name in ("success_n_vehicles", "success_current_speed_mps", "distributions", "xte_vs_n"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 1000


def test_resume_runs_only_missing(sweep_file, tmp_path, client):
    spec = load_sweep(sweep_file)
    out = tmp_path / "out"
    log = tmp_path / "calls.log"
    run_sweep(spec, out, client=client, run_fn=CountingRun(str(log)), summary=False)
    assert calls(log) == 8
    # simulate a sweep killed mid-way: 3 rows kept, a half-written 4th line
    lines = (out / "runs.csv").read_text().splitlines(keepends=True)
    (out / "runs.csv").write_text("".join(lines[:4]) + lines[4][:15])
    assert len(read_journal(out / "runs.csv")) == 3
    with pytest.raises(ScenarioError, match="--resume"):
        run_sweep(spec, out, client=client, run_fn=CountingRun(str(log)))
    res = run_sweep(spec, out, client=client, run_fn=CountingRun(str(log)), resume=True)
    assert res.n_submitted == 5 and calls(log) == 8 + 5
    df = load_runs(out / "runs.csv")
    assert sorted(df.run_id) == [f"r{i:04d}" for i in range(8)]
    # nothing left: resume submits nothing
    res = run_sweep(spec, out, client=client, run_fn=CountingRun(str(log)), resume=True)
    assert res.n_submitted == 0 and calls(log) == 13


def test_refuses_foreign_or_different_folder(sweep_file, tmp_path, client):
    spec = load_sweep(sweep_file)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "x.txt").write_text("x")
    with pytest.raises(ScenarioError, match="not empty"):
        run_sweep(spec, foreign, client=client, run_fn=CountingRun(str(tmp_path / "l")),
                  resume=True)
    out = tmp_path / "out"
    run_sweep(spec, out, client=client, run_fn=CountingRun(str(tmp_path / "l")), summary=False)
    other = dataclasses.replace(spec, root_seed=8)
    with pytest.raises(ScenarioError, match="not empty"):
        run_sweep(other, out, client=client, run_fn=CountingRun(str(tmp_path / "l")),
                  resume=True)


# -- CLI ---------------------------------------------------------------------------------------
def _args(**kw):
    d = dict(sweep=None, example=False, out=None, workers=None, scheduler=None, resume=False,
             no_progress=True)
    d.update(kw)
    return argparse.Namespace(**d)


@pytest.mark.parametrize(
    "kw,needle",
    [
        ({}, "give SWEEP.toml or --example"),
        ({"sweep": "a.toml", "example": True}, "not both"),
        ({"sweep": "missing.toml"}, "no such sweep file"),
        ({"example": True, "workers": 2, "scheduler": "tcp://127.0.0.1:1"}, "--workers"),
        ({"example": True, "workers": 0}, "--workers 0"),
    ],
)
def test_cli_user_errors(kw, needle, tmp_path):
    kw.setdefault("out", str(tmp_path / "o"))
    with pytest.raises(ScenarioError, match=None) as exc:
        run_sweep_cli(_args(**kw))
    assert needle in str(exc.value)


def test_example_sweep_is_valid_and_copied():
    from usvswarm.sweep import example_sweep_text, load_example_sweep

    root = Path(__file__).resolve().parents[2]
    assert (root / "examples" / "sweep_example.toml").read_text() == example_sweep_text()
    spec = load_example_sweep()
    assert spec.base == "portsmouth"
    assert 10 <= spec.n_runs <= 60
    names = dict(spec.axes.items())
    assert min(names["n_vehicles"]) == 2 and max(names["n_vehicles"]) == 10
    assert names["current_speed_mps"] == (0.0, 0.1, 0.2)


# -- summary figures -----------------------------------------------------------------------------
def test_summary_tables_and_categorical_axes(tmp_path):
    import pandas as pd

    from usvswarm.sweep import success_table, write_sweep_summary, xte_table

    df = pd.DataFrame({
        "run_id": [f"r{i}" for i in range(6)],
        "status": ["ok"] * 5 + ["error"],
        "error": [""] * 5 + ["NoPathError: blocked"],
        "success": [True, True, False, True, True, False],
        "vehicle_model": ["otter", "kinematic"] * 3,
        "offset_along_m": [0.0, 0.0, -5.0, -5.0, 0.0, 0.0],
        "offset_across_m": [0.0] * 6,
        "n_vehicles": [2, 2, 4, 4, 6, np.nan],
        "centroid_xte_rms_m": [1.0, 2.0, 3.0, 5.0, 4.0, np.nan],
        "min_separation_m": [3.0, 4.0, 5.0, 6.0, 7.0, np.nan],
        "min_shore_distance_m": [50.0] * 5 + [np.nan],
        "wall_time_s": [1.0] * 6,
    })
    rows = success_table(df, "vehicle_model")
    assert [(r["value"], r["runs"], r["successes"]) for r in rows] == [
        ("kinematic", 3, 2), ("otter", 3, 2)]
    assert [r["value"] for r in success_table(df, "offset_m")] == ["(-5, 0)", "(0, 0)"]
    xte = {r["n_vehicles"]: r for r in xte_table(df)}
    assert xte[2.0]["mean"] == 1.5 and xte[2.0]["runs"] == 2
    assert math.isnan(xte[6.0]["lo"])  # one value: no interval
    page = write_sweep_summary(tmp_path, df, ["vehicle_model", "offset_m"], "name = 'x'")
    text = page.read_text()
    assert "NoPathError: blocked" in text and text.count("data:image/png;base64,") == 4
    assert 'src="http' not in text and "<link" not in text  # self-contained


def test_success_plot_all_or_nothing():
    import pandas as pd

    from usvswarm.sweep import success_table
    from usvswarm.viz.figures import close_figure
    from usvswarm.viz.sweep_figures import plot_success_vs_axis

    for n in (1, 3, 7, 20, 60):
        for value in (True, False):
            df = pd.DataFrame({"n_vehicles": [2] * n + [4] * n, "success": [value] * (2 * n)})
            close_figure(plot_success_vs_axis(success_table(df, "n_vehicles"), "n_vehicles"))


def test_one_sweep_per_folder(sweep_file, tmp_path, client):
    import fcntl

    out = tmp_path / "out"
    out.mkdir()
    with open(out / ".usvswarm-sweep.lock", "a+") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ScenarioError, match="another sweep"):
            run_sweep(load_sweep(sweep_file), out, client=client,
                      run_fn=CountingRun(str(tmp_path / "l")))
    # a refused run into a fresh folder leaves no folder behind
    with pytest.raises(ScenarioError, match="--workers 0"):
        run_sweep(load_sweep(sweep_file), tmp_path / "fresh", workers=0)
    assert not (tmp_path / "fresh").exists()


@pytest.mark.parametrize("n_points", [5, 19, 40])
@pytest.mark.parametrize("laws", [1, 2])
def test_success_figure_counts_do_not_overlap(n_points, laws):
    """The k/n counts of a two-law success figure stay legible however many points it has:
    no two count labels overlap (in a row per law under the axis), nor those of one law
    beside its points."""
    from usvswarm.viz.canvas import close_figure
    from usvswarm.viz.sweep_figures import plot_success_vs_axis

    def table(k):
        return [{"value": str(x), "x": float(x), "runs": 57, "successes": k, "rate": k / 57,
                 "lo": k / 57 - 0.1, "hi": min(1.0, k / 57 + 0.05)}
                for x in range(2, 2 + n_points)]

    series = {"paper": table(55), "barrier": table(57)} if laws == 2 else table(55)
    fig = plot_success_vs_axis(series, "n_vehicles")
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        ax = fig.axes[0]
        boxes = [t.get_window_extent(renderer) for t in ax.texts if "/" in t.get_text()
                 and not t.get_text().endswith("k/n")]
        assert len(boxes) == laws * n_points
        for a in range(len(boxes)):
            for b in range(a + 1, len(boxes)):
                assert not boxes[a].overlaps(boxes[b]), (ax.texts[a].get_text(), a, b)
    finally:
        close_figure(fig)


def test_law_table_page_keeps_a_wilson_bound_below_100_percent():
    """1000 of 1000 runs: the page says [99.6%, 100.0%] as the CLI does, not [100 %, 100 %]."""
    from usvswarm.sweep.stats import wilson_interval
    from usvswarm.viz.sweep_figures import law_table_html

    lo, hi = wilson_interval(1000, 1000)
    row = {"law": "barrier", "runs": 1000, "successes": 1000, "rate": 1.0, "lo": lo, "hi": hi,
           "near_misses": 0, "runs_near_miss": 0, "collisions": 0, "runs_collision": 0,
           "runs_grounding": 0, "min_sep_m": 3.8, "min_sep_p05_m": 4.2, "arrived": 1000,
           "arrive_s": 1081.0, "arrive_lo_s": 1072.0, "arrive_hi_s": 1090.0}
    assert "100.0% [99.6%, 100.0%]" in law_table_html([row])
