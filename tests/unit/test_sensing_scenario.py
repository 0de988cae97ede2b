"""Issue 10 at scenario level: the [sensing] / [swarm] safety / [swarm.barrier] /
[vehicle.reference] sections through files and the CLI, the two safety laws on a noisy
small swarm, determinism under packet loss, the sweep axes and the random design."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scenario_text import open_water_toml

from usvswarm.errors import ScenarioError
from usvswarm.params.reference import ReferenceParams
from usvswarm.params.sensing import BarrierParams, SafetyLaw, SensingParams
from usvswarm.scenario import dump_scenario, load_scenario, scenario_from_dict
from usvswarm.sweep import apply_axes, parse_sweep, plan_runs
from usvswarm.sweep.axes import AXES, AXIS_BY_NAME
from usvswarm.sweep.spec import sample_points
from usvswarm.sweep.stats import distribution_groups, law_table, success_by

SMALL = open_water_toml((120, 300), (30.0, 120.0), (530.0, 120.0), """
[initial]
n_vehicles = 10
formation = "grid"
spacing_m = 8.0
[vehicle]
model = "kinematic"
[sensing]
gnss_noise_m = 1.0
gnss_tau_s = 30.0
broadcast_hz = 2.0
latency_s = 0.5
packet_loss = 0.3
[sim]
t_max_s = 700.0
seed = 4
[outputs]
figures = false
report = false
export = false
""", name="small")

NON_DEFAULT = """
[sensing]
gnss_noise_m = 0.7
gnss_tau_s = 12.0
relative = true
relative_range_noise_m = 0.2
relative_bearing_noise_deg = 2.5
relative_rate_hz = 5.0
relative_range_m = 80.0
broadcast_hz = 4.0
latency_s = 0.3
packet_loss = 0.25
radio_range_m = 300.0
dead_reckoning = false
[swarm]
safety = "paper"
[swarm.barrier]
collision_m = 2.5
gain_1ps = 0.8
confidence_z = 4.0
lag_s = 1.5
range_m = 20.0
iterations = 12
velocity_uncertainty_mps = 0.4
recovery_mps = 0.3
[vehicle.reference]
enabled = false
omega_radps = 0.6
zeta = 0.9
rate_fraction = 0.7
heading_accel_radps2 = 0.3
speed_accel_mps2 = 0.25
predict_s = 2.0
"""


def _file(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _metrics(sc):
    from usvswarm import pipeline

    return pipeline.run_scenario(sc, ".", write=False).metrics


# -- files ------------------------------------------------------------------------------------
def test_sections_round_trip_through_load_and_dump(tmp_path):
    sc = load_scenario(_file(tmp_path, NON_DEFAULT))
    assert sc.sensing == SensingParams(0.7, 12.0, True, 0.2, 2.5, 5.0, 80.0, 4.0, 0.3, 0.25,
                                       300.0, False)
    assert sc.swarm.safety is SafetyLaw.PAPER
    assert sc.swarm.barrier == BarrierParams(2.5, 0.8, 4.0, 1.5, 20.0, 12, 0.4, 0.3)
    assert sc.vehicle.reference == ReferenceParams(False, 0.6, 0.9, 0.7, 0.3, 0.25, 2.0)
    again = load_scenario(_file(tmp_path, dump_scenario(sc), "again.toml"))
    assert again.sensing == sc.sensing and again.swarm == sc.swarm
    assert again.vehicle == sc.vehicle


def test_defaults_are_ideal_sensing_with_the_barrier_and_shaping():
    sc = scenario_from_dict({}, "t")
    assert sc.sensing.ideal and sc.sensing.radio_range_m is None  # unlimited
    assert sc.swarm.safety is SafetyLaw.BARRIER and sc.vehicle.reference.enabled


@pytest.mark.parametrize("text,needles", [
    ("[sensing]\npacket_loss = 1.5", ["sensing", "packet_loss", "1.5"]),
    ("[sensing]\nbroadcast_hz = 2.0\npacket_loss = 1.0", ["packet_loss", "< 1"]),
    ("[sensing]\nlatency_s = 0.5", ["sensing", "latency_s", "broadcast_hz"]),
    ("[sensing]\nrelative = 1", ["sensing.relative", "true or false"]),
    ("[sensing]\ngnss_noise_m = -1.0", ["sensing", "gnss_noise_m", "-1.0"]),
    ("[sensing]\nwhatever = 1", ["sensing.whatever", "unknown key"]),
    ("[swarm]\nsafety = 'magic'", ["swarm.safety", "magic", "barrier"]),
    ("[swarm.barrier]\ngain_1ps = -1.0", ["swarm.barrier", "gain_1ps", "-1.0"]),
    ("[swarm.barrier]\niterations = 0", ["swarm.barrier", "iterations", "0"]),
    ("[vehicle.reference]\nzeta = 0.0", ["vehicle.reference", "zeta"]),
    ("[vehicle.reference]\nrate_fraction = 2.0", ["vehicle.reference", "rate_fraction"]),
    ("[sim]\ngps_noise_m = 1.0\n[sensing]\ngnss_noise_m = 1.0", ["gnss_noise_m", "gps_noise_m"]),
    # found by fuzzing: accepted, and then the filter could not do what it was asked
    ("[swarm.barrier]\ngain_1ps = 20.0", ["swarm.barrier.gain_1ps x sim.dt_s", "= 2"]),
    ("[swarm.barrier]\ngain_1ps = 5.0\n[sim]\ndt_s = 0.5",
     ["swarm.barrier.gain_1ps x sim.dt_s", "5 /s x 0.5 s = 2.5"]),
    ("[vehicle.reference]\nomega_radps = 1e300", ["vehicle.reference.omega_radps x sim.dt_s"]),
    ("[swarm.barrier]\ncollision_m = 20.0", ["swarm.barrier", "collision_m", "range_m = 15.0"]),
    ("[swarm.barrier]\nlag_s = 1e300", ["swarm.barrier", "lag_s", "below 60 s"]),
    ("[swarm.barrier]\nconfidence_z = 1e300", ["swarm.barrier", "confidence_z", "<= 10.0"]),
])
def test_bad_values_are_one_line_cli_errors_naming_the_key(tmp_path, capsys, text, needles):
    from usvswarm import cli

    f = _file(tmp_path, text)
    rc = cli.main(["run", str(f), "--out", str(tmp_path / "o"), "--no-progress"])
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1, err
    for n in needles:
        assert n in err[0], err[0]
    assert not (tmp_path / "o").exists()


def test_step_limits_apply_only_where_they_bind(tmp_path):
    """gain x dt and omega x dt are checked against the law and the shaping in use: the
    paper's law ignores [swarm.barrier], disabled shaping its omega; at exactly 1 both run."""
    for text in ("[swarm]\nsafety = 'paper'\n[swarm.barrier]\ngain_1ps = 20.0",
                 "[vehicle.reference]\nenabled = false\nomega_radps = 20.0",
                 "[swarm.barrier]\ngain_1ps = 10.0\n[vehicle.reference]\nomega_radps = 10.0"):
        load_scenario(_file(tmp_path, text))


def test_simulate_checks_the_step_limits_too():
    """The library checks the same limits (a typed ScenarioError, before any step)."""
    from usvswarm.planning.paths import SplinePath
    from usvswarm.sim.engine import SimConfig, simulate

    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [200.0, 0.0], [400.0, 50.0]]))
    pos = np.array([[0.0, -5.0], [0.0, 5.0]])
    run = dict(vehicle="kinematic", config=SimConfig(t_max_s=1.0, dt_s=0.1))
    with pytest.raises(ScenarioError, match=r"gain_1ps x dt_s must be <= 1.*= 2"):
        simulate(path, None, pos, np.zeros(2), barrier=BarrierParams(gain_1ps=20.0), **run)
    with pytest.raises(ScenarioError, match=r"omega_radps x dt_s must be <= 1"):
        simulate(path, None, pos, np.zeros(2), reference=ReferenceParams(omega_radps=20.0),
                 **run)
    simulate(path, None, pos, np.zeros(2), barrier=BarrierParams(gain_1ps=10.0),
             reference=ReferenceParams(omega_radps=10.0), **run)


@pytest.mark.parametrize("kw,needle", [
    (dict(collision_m=15.0), "collision_m must be below range_m"),
    (dict(collision_m=3.0, range_m=2.5), "collision_m must be below range_m"),
    (dict(lag_s=60.0), "lag_s must be below 60 s"),
    (dict(lag_s=math.inf), "lag_s"),
    # found by fuzzing: accepted, and then every pair's margin was infinite
    (dict(confidence_z=1e300), r"confidence_z must be a number >= 0.0 and <= 10.0, got 1e\+300"),
    (dict(velocity_uncertainty_mps=1e300), r"velocity_uncertainty_mps .* <= 100.0"),
    (dict(range_m=1e300), r"range_m must be a number > 0.0 and <= 1000.0"),
    (dict(recovery_mps=0.0), r"recovery_mps must be a number > 0.0 and <= 100.0, got 0.0"),
    (dict(recovery_mps=math.nan), r"recovery_mps"),
])
def test_barrier_params_reject_what_the_filter_cannot_do(kw, needle):
    from usvswarm.errors import ScenarioError

    with pytest.raises(ScenarioError, match=needle):
        BarrierParams(**kw)


def test_barrier_params_take_their_limits():
    """At their limits the parameters are accepted; the velocity limit is the USV speed's."""
    from usvswarm.params import sensing
    from usvswarm.params.guidance import USV_SPEED_MAX_MPS

    BarrierParams(confidence_z=sensing.Z_MAX, range_m=sensing.RANGE_MAX_M,
                  velocity_uncertainty_mps=USV_SPEED_MAX_MPS)
    with pytest.raises(ScenarioError, match="velocity_uncertainty_mps"):
        BarrierParams(velocity_uncertainty_mps=np.nextafter(USV_SPEED_MAX_MPS, np.inf))


# -- the two laws -----------------------------------------------------------------------------
def test_paper_law_comes_closer_than_the_barrier_under_noisy_sensing(tmp_path):
    """10 vehicles, 1 m GNSS error correlated over 30 s, a 2 Hz radio with 0.5 s latency and
    30 % loss: the barrier keeps more true separation than the paper's law (same seed), and
    its swarm spaces itself for the filter's margins (pair_floor_m, 9.7 m here), where the
    paper's packs to its 6-7 m."""
    from usvswarm.params.sensing import pair_floor_m

    sc = load_scenario(_file(tmp_path, SMALL))
    paper = _metrics(dataclasses.replace(sc, swarm=dataclasses.replace(
        sc.swarm, safety=SafetyLaw.PAPER)))
    barrier = _metrics(sc)
    assert paper["arrived"] and barrier["arrived"]
    assert paper["min_separation_m"] < barrier["min_separation_m"]
    assert barrier["collisions"] == 0 and barrier["min_separation_m"] > 2.0
    floor = pair_floor_m(sc.sensing, sc.swarm.barrier, 2.0 * sc.swarm.eta_m,
                         sc.guidance.speed_mps, sc.swarm.visibility_m)
    assert floor > sc.swarm.equilibrium_spacing_m * 0.75
    assert barrier["final_mean_nn_spacing_m"] >= 0.95 * floor
    assert paper["final_mean_nn_spacing_m"] < 0.8 * floor


def test_same_scenario_and_seed_give_the_same_numbers_with_packet_loss(tmp_path):
    sc = load_scenario(_file(tmp_path, SMALL.replace("t_max_s = 700.0", "t_max_s = 120.0")))
    a, b = _metrics(sc), _metrics(sc)
    keys = ("min_separation_m", "near_misses", "collisions", "speed_tracking_rms_mps",
            "heading_tracking_rms_deg", "centroid_xte_rms_m", "vt_along_track_final_m")
    assert {k: a[k] for k in keys} == {k: b[k] for k in keys}
    other = _metrics(dataclasses.replace(sc, sim=dataclasses.replace(sc.sim, seed=5)))
    assert other["min_separation_m"] != a["min_separation_m"]


# -- sweep axes -------------------------------------------------------------------------------
def test_every_sensing_knob_is_a_sweep_axis():
    targets = {a.target for a in AXES if a.target}
    for f in dataclasses.fields(SensingParams):
        assert f"sensing.{f.name}" in targets, f.name
    assert AXIS_BY_NAME["safety"].target == "swarm.safety"
    assert AXIS_BY_NAME["gps_noise_m"].target == "sim.gps_noise_m"
    assert AXIS_BY_NAME["gnss_noise_m"].target == "sensing.gnss_noise_m"


def test_axes_set_the_scenario_fields():
    base = scenario_from_dict({}, "t")
    values = {"safety": "paper", "reference": False, "gnss_noise_m": 0.5, "gnss_tau_s": 20.0,
              "relative": True, "relative_range_noise_m": 0.3,
              "relative_bearing_noise_deg": 3.0, "relative_rate_hz": 4.0,
              "relative_range_m": 50.0, "broadcast_hz": 2.0, "latency_s": 0.7,
              "packet_loss": 0.2, "radio_range_m": 150.0, "dead_reckoning": False}
    sc = apply_axes(base, values, seed=3)
    assert sc.swarm.safety is SafetyLaw.PAPER and not sc.vehicle.reference.enabled
    assert sc.vehicle.reference.omega_radps == base.vehicle.reference.omega_radps
    for k, v in values.items():
        if k not in ("safety", "reference"):
            assert getattr(sc.sensing, k) == v, k
    old = apply_axes(base, {"gps_noise_m": 0.4, "gps_noise_tau_s": 10.0}, seed=3)
    assert (old.sim.gps_noise_m, old.sim.gps_noise_tau_s) == (0.4, 10.0)
    assert old.gnss == (0.4, 10.0)


def test_sweep_file_safety_and_reference_axes():
    spec = parse_sweep('base = "portsmouth"\nseeds = 2\n[axes]\nsafety = ["paper", "barrier"]\n'
                       "reference = [true, false]\n")
    assert spec.n_runs == 8
    runs = plan_runs(spec)
    laws = [r.scenario.swarm.safety for r in runs]
    # registry order: reference, then safety, then the seeds (fastest)
    assert laws == ([SafetyLaw.PAPER] * 2 + [SafetyLaw.BARRIER] * 2) * 2
    assert [r.axis_columns()["reference"] for r in runs] == [True] * 4 + [False] * 4
    assert [r.scenario.vehicle.reference.enabled for r in runs] == [True] * 4 + [False] * 4
    assert len({r.seed for r in runs}) == 2  # common random numbers across the points


@pytest.mark.parametrize("text,needle", [
    ("[axes]\nsafety = ['fast']", "axes.safety[0]: expected one of ['paper', 'barrier']"),
    ("[axes]\nreference = [1]", "axes.reference[0]: expected true or false"),
    ("[axes]\npacket_loss = [1.0]", "packet_loss must be >= 0 and < 1"),
    ("[axes]\nlatency_s = [0.5]", "sweep axes (latency_s = 0.5)"),
    ("[sample]\nruns = 3", "sample: needs a [ranges] table"),
    ("[ranges]\nlatency_s = [0.0, 1.0]", "ranges: needs [sample] runs"),
    ("[sample]\nruns = 0\n[ranges]\nlatency_s = [0.0, 1.0]", "runs must be >= 1"),
    ("[sample]\nruns = 2\n[ranges]\nwind = [0.0, 1.0]", "ranges.wind: unknown axis"),
    ("[sample]\nruns = 2\n[ranges]\nn_vehicles = [2.5, 5]", "ranges.n_vehicles: expected an integer"),
    ("[sample]\nruns = 2\n[ranges]\nn_vehicles = [9, 2]", "ranges.n_vehicles: lo must be <= hi"),
    ("[sample]\nruns = 2\n[ranges]\nn_vehicles = [0, 2]", "n_vehicles must be >= 1"),
    ("[sample]\nruns = 2\n[ranges]\nlatency_s = 1.0", "ranges.latency_s: expected [lo, hi]"),
    ("[sample]\nruns = 2\n[ranges]\nsafety = ['paper', 'barrier']", "ranges.safety: a SafetyLaw axis takes {choices"),
    ("[sample]\nruns = 2\n[ranges]\nlatency_s = {values = [1]}", "ranges.latency_s: a table must be"),
    ("[sample]\nruns = 2\n[ranges]\nsafety = {choices = ['x']}", "ranges.safety.choices"),
    ("[sample]\nruns = 2\n[ranges]\nsafety = {choices = ['paper']}\n[axes]\nsafety = ['paper']",
     "ranges.safety: also in [axes]"),
    # found by fuzzing: numpy's MemoryError ("internal error", exit 1) when drawing the points
    ("[sample]\nruns = 10000000000\n[ranges]\nlatency_s = [0.0, 1.0]",
     "the sweep has 1e+10 runs (10000000000 points x the [axes] product x 1 seeds), more "
     "than the 1e+06 one sweep may plan"),
    ("seeds = 600000\n[axes]\nn_vehicles = [3, 4]", "the sweep has 1.2e+06 runs"),
])
def test_bad_sweep_designs_are_one_line_cli_errors(tmp_path, capsys, text, needle):
    from usvswarm import cli

    f = _file(tmp_path, 'base = "portsmouth"\n' + text, "sweep.toml")
    rc = cli.main(["sweep", str(f), "--out", str(tmp_path / "o"), "--no-progress"])
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1, err
    assert needle in err[0], err[0]
    assert str(f) in err[0] or needle.startswith("sweep axes")


# -- random design ----------------------------------------------------------------------------
DESIGN = """
base = "portsmouth"
root_seed = 11
seeds = 2
[sample]
runs = 200
[ranges]
n_vehicles = [2, 5]
gnss_noise_m = [0.0, 1.0]
current_direction_deg = { choices = [0.0, 90.0, 270.0] }
relative = { choices = [true, false] }
[axes]
safety = ["paper", "barrier"]
"""


def test_random_design_draws_within_ranges_and_crosses_the_axes():
    spec = parse_sweep(DESIGN)
    assert spec.n_runs == 200 * 2 * 2 and spec.n_points == 200
    assert spec.axis_names == ["n_vehicles", "current_direction_deg", "safety", "gnss_noise_m",
                               "relative"]
    runs = plan_runs(spec)
    assert len(runs) == 800 and [r.run_id for r in runs[:2]] == ["r0000", "r0001"]
    cols = [r.axis_columns() for r in runs]
    n = np.array([c["n_vehicles"] for c in cols])
    g = np.array([c["gnss_noise_m"] for c in cols])
    assert set(n) == {2, 3, 4, 5}  # integers, both ends included
    assert g.min() >= 0.0 and g.max() <= 1.0 and np.unique(g).size == 200
    assert {c["current_direction_deg"] for c in cols} == {0.0, 90.0, 270.0}
    assert {c["relative"] for c in cols} == {True, False}
    for j in range(200):  # point j: laws x seeds, the same drawn values and seeds per law
        block = runs[4 * j: 4 * j + 4]
        assert [r.axis_columns()["safety"] for r in block] == ["paper"] * 2 + ["barrier"] * 2
        assert len({tuple((k, v) for k, v in r.axis_columns().items() if k != "safety")
                    for r in block}) == 1
        assert [r.seed_index for r in block] == [2 * j, 2 * j + 1] * 2
        assert block[0].seed == block[2].seed and block[1].seed == block[3].seed
        assert block[0].scenario.sensing.gnss_noise_m == block[0].axis_columns()["gnss_noise_m"]
    assert len({r.seed for r in runs}) == 400  # every point has its own seeds


def test_random_design_is_reproducible_and_each_axis_has_its_own_stream():
    spec = parse_sweep(DESIGN)
    assert sample_points(spec) == sample_points(parse_sweep(DESIGN))
    fewer = parse_sweep(DESIGN.replace("relative = { choices = [true, false] }\n", ""))
    a, b = sample_points(spec), sample_points(fewer)
    assert [p["gnss_noise_m"] for p in a] == [p["gnss_noise_m"] for p in b]
    other = sample_points(parse_sweep(DESIGN.replace("root_seed = 11", "root_seed = 12")))
    assert [p["gnss_noise_m"] for p in a] != [p["gnss_noise_m"] for p in other]
    # without [sample] nothing changes: seed index k is the same at every point
    plain = parse_sweep('base = "portsmouth"\nseeds = 2\n[axes]\nn_vehicles = [2, 3]\n')
    assert [r.seed_index for r in plan_runs(plain)] == [0, 1, 0, 1]


def test_uniform_draws_are_uniform():
    spec = parse_sweep(DESIGN.replace("runs = 200", "runs = 4000"))
    g = np.array([p["gnss_noise_m"] for p in sample_points(spec)])
    hist = np.histogram(g, bins=4, range=(0.0, 1.0))[0]
    assert np.all(np.abs(hist - 1000) < 4 * math.sqrt(1000 * 0.75))


# -- both laws side by side -------------------------------------------------------------------
def _fake_rows():
    import pandas as pd

    rows = []
    for j in range(40):
        for law in ("paper", "barrier"):
            bad = law == "paper" and j % 4 == 0
            rows.append({"run_id": f"r{2 * j + (law == 'barrier'):04d}", "safety": law,
                         "n_vehicles": 2 + j % 19, "gnss_noise_m": j / 40.0,
                         "status": "ok", "success": not bad, "arrived": True,
                         "collisions": 3 if bad else 0, "groundings": 0,
                         "near_misses": 5 if bad else 1, "min_separation_m": 1.5 if bad else 3.0,
                         "duration_s": 1000.0 + j})
    return pd.DataFrame(rows)


def test_law_table_and_success_by():
    df = _fake_rows()
    laws = law_table(df)
    assert [r["law"] for r in laws] == ["paper", "barrier"]
    paper, barrier = laws
    assert (paper["runs"], paper["successes"], paper["runs_collision"]) == (40, 30, 10)
    assert (barrier["successes"], barrier["collisions"], barrier["near_misses"]) == (40, 0, 40)
    assert paper["min_sep_m"] == 1.5 and barrier["min_sep_m"] == 3.0
    assert barrier["lo"] == pytest.approx(0.9124, abs=1e-3) and barrier["hi"] == 1.0
    assert barrier["arrive_s"] == pytest.approx(1019.5)
    tables = success_by(df, "gnss_noise_m")  # 40 distinct values: binned
    assert list(tables) == ["paper", "barrier"] and len(tables["paper"]) == 5
    assert sum(r["runs"] for r in tables["paper"]) == 40
    assert [r["value"] for r in tables["paper"]] == [r["value"] for r in tables["barrier"]]
    by_n = success_by(df, "n_vehicles")  # 19 integer values: integer bins
    assert all("-" in r["value"] for r in by_n["paper"][:-1])
    group, groups = distribution_groups(df, ["n_vehicles", "safety"], by_law=True)
    assert group == "n_vehicles" and len(groups) == 2 * len(by_n["paper"])
    assert groups[0][0].endswith("\npaper") and groups[1][0].endswith("\nbarrier")
    assert sum(len(g["min_separation_m"]) for _, g in groups) == 80


def test_distribution_figure_colours_the_laws_and_marks_the_collision_distance():
    from matplotlib.colors import to_rgba

    from usvswarm.sweep.stats import collision_distance
    from usvswarm.viz.sweep_figures import SERIES_COLOURS, plot_distributions

    df = _fake_rows()
    group, groups = distribution_groups(df, ["n_vehicles", "safety"], by_law=True)
    assert collision_distance(df) is None  # the rows do not say
    assert collision_distance(df.assign(collision_threshold_m=2.0)) == 2.0
    assert collision_distance(df.assign(collision_threshold_m=np.arange(len(df)))) is None
    fig = plot_distributions(groups, group, collision_m=2.0)
    sep = fig.axes[0]
    points = [ln for ln in sep.lines if ln.get_marker() == "."]
    assert [to_rgba(ln.get_color()) for ln in points[:2]] == [to_rgba(c) for c in SERIES_COLOURS[:2]]
    (line,) = [ln for ln in sep.lines if ln.get_linestyle() == "--"]
    assert list(line.get_ydata()) == [2.0, 2.0]
    assert sep.get_legend().get_texts()[0].get_text() == "collision distance (2 m)"
    assert not [ln for ln in fig.axes[1].lines if ln.get_linestyle() == "--"]


def test_paired_outcomes_match_the_laws_on_the_same_runs():
    """McNemar on common random numbers: the pairs are matched by seed index and the other
    axes, and only discordant pairs count."""
    from usvswarm.sweep.stats import paired_outcomes
    from usvswarm.viz.sweep_figures import paired_text

    df = _fake_rows()
    assert paired_outcomes(df, ["safety"]) == []  # no seed index: nothing to pair on
    df["seed_index"] = np.repeat(np.arange(40), 2)
    (row,) = paired_outcomes(df, ["n_vehicles", "gnss_noise_m", "safety"])
    assert (row["law"], row["against"], row["pairs"]) == ("barrier", "paper", 40)
    assert (row["better"], row["worse"]) == (10, 0)
    assert row["p"] == pytest.approx(2 * 0.5**10)
    # one barrier run fails where the paper's law succeeded: one discordant pair more
    df.loc[(df["safety"] == "barrier") & (df["seed_index"] == 1), "success"] = False
    (row,) = paired_outcomes(df, ["safety"])
    assert (row["better"], row["worse"]) == (10, 1)
    assert row["p"] == pytest.approx(24 / 2**11)  # P(X <= 1 or X >= 10), X ~ B(11, 1/2)
    (line,) = paired_text([row])
    assert "barrier succeeded where paper failed in 10 runs, the reverse in 1" in line
    assert paired_outcomes(df[df["safety"] == "paper"], ["safety"]) == []


def test_cross_track_error_per_law_figure_and_table():
    from usvswarm.sweep.stats import xte_by_law
    from usvswarm.viz.sweep_figures import SERIES_COLOURS, plot_xte_vs_n, render_sweep_summary

    df = _fake_rows()
    df["centroid_xte_rms_m"] = np.where(df["safety"] == "paper", 0.2, 0.3) + 0.01 * df["n_vehicles"]
    tables = xte_by_law(df)
    assert list(tables) == ["paper", "barrier"]
    assert tables["barrier"][0]["mean"] == pytest.approx(0.32)  # n = 2: 0.3 + 0.01 x 2
    assert sum(r["runs"] for r in tables["paper"]) == 40
    ax = plot_xte_vs_n(tables).axes[0]
    means = [ln for ln in ax.lines if ln.get_marker() == "o"]
    assert [ln.get_color() for ln in means] == list(SERIES_COLOURS[:2])
    assert [t.get_text() for t in ax.get_legend().get_texts()][:2] == ["paper: mean",
                                                                        "barrier: mean"]
    overview = {"runs": 80, "ok": 80, "successes": 70, "rate": 0.875, "lo": 0.8, "hi": 0.9,
                "median_wall_time_s": 1.0}
    page = render_sweep_summary(overview, {}, tables, [], {}, "x", "t")
    assert "cross-track error by number of vehicles, per safety law" in page
    assert "barrier: mean (m)" in page and "0.32" in page
    assert "per safety law" not in render_sweep_summary(overview, {}, tables["paper"], [], {},
                                                        "x", "t")


def test_sweep_with_a_safety_axis_reports_both_laws(tmp_path, capsys):
    """The real pipeline on a tiny random design: summary.html and the printed summary
    carry the outcome per law, and the rows pair the laws on the same seeds."""
    from usvswarm import cli
    from usvswarm.sweep import load_runs

    _file(tmp_path, SMALL.replace("n_vehicles = 10", "n_vehicles = 3")
          .replace("t_max_s = 700.0", "t_max_s = 30.0"), "small.toml")
    f = _file(tmp_path, 'name = "laws"\nbase = "small.toml"\n[sample]\nruns = 2\n[ranges]\n'
              "latency_s = [0.0, 1.0]\n[axes]\nsafety = [\"paper\", \"barrier\"]\n", "sw.toml")
    rc = cli.main(["sweep", str(f), "--out", str(tmp_path / "o"), "--workers", "1",
                   "--no-progress"])
    out = capsys.readouterr().out.splitlines()
    assert rc == 0
    assert out[0].startswith("sweep laws: 4 runs")
    assert out[1].split()[:3] == ["law", "runs", "success"]
    assert out[2].split()[:2] == ["paper", "2"] and out[3].split()[:2] == ["barrier", "2"]
    assert out[4].startswith("  paired on the same 2 points and seeds: barrier succeeded")
    df = load_runs(tmp_path / "o" / "runs.csv").sort_values("run_id").reset_index(drop=True)
    assert list(df.safety) == ["paper", "barrier"] * 2
    assert df.seed[0] == df.seed[1] and df.seed[2] == df.seed[3] and df.seed[0] != df.seed[2]
    html = (tmp_path / "o" / "summary.html").read_text()
    assert "Outcome by safety law" in html and "per safety law" in html
    assert "Paired on the same 2 points and seeds" in html
    # the sweep's scenarios re-run (the default radio_range_m = inf is left out of them)
    again = load_scenario(tmp_path / "o" / "scenarios" / "r0001.toml")
    assert again.sensing.radio_range_m is None and again.swarm.safety is SafetyLaw.BARRIER

