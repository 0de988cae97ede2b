"""The sweep package's seams: the axis registry, typed rows, scipy's Wilson interval, and
the one-way dependency sweep -> viz."""

from __future__ import annotations

import ast
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scenario_text import open_water_toml

from usvswarm.sweep import (
    AXES,
    RunStatus,
    SweepAxes,
    apply_axes,
    parse_sweep,
    wilson_interval,
)
from usvswarm.sweep.journal import Journal, read_journal, row_status, row_success

SRC = Path(__file__).resolve().parents[2] / "src" / "usvswarm"


def _closed_form_wilson(k, n, z=1.959963984540054):
    """Wilson (1927) written out: (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)."""
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def test_wilson_is_the_closed_form():
    for n in (1, 2, 5, 17, 100, 999):
        for k in sorted({0, 1, n // 3, n // 2, n - 1, n}):
            lo, hi = wilson_interval(k, n)
            elo, ehi = _closed_form_wilson(k, n)
            assert lo == pytest.approx(elo, abs=1e-12) and hi == pytest.approx(ehi, abs=1e-12)


def test_wilson_arrays_and_empty_groups():
    lo, hi = wilson_interval(np.array([0, 3, 0]), np.array([4, 6, 0]))
    assert lo.shape == hi.shape == (3,)
    assert math.isnan(lo[2]) and math.isnan(hi[2])
    assert lo[1] == pytest.approx(_closed_form_wilson(3, 6)[0], abs=1e-12)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_every_axis_is_one_registry_entry():
    fields = [f.name for f in dataclasses.fields(SweepAxes)]
    assert fields == [a.name for a in AXES]
    assert len(set(fields)) == len(fields)


def test_registry_targets_are_scenario_fields():
    from usvswarm.scenario import Scenario

    base = Scenario()
    for axis in AXES:
        if axis.target is None:
            assert axis.apply is not None, axis.name
            continue
        section, fld = axis.target.split(".")
        assert hasattr(getattr(base, section), fld), axis.target


@pytest.mark.parametrize("name,value", [
    ("n_vehicles", 7), ("spacing_m", 13.0), ("offset_m", (-3.0, 4.0)), ("visibility_m", 33.0),
    ("alpha", 0.25), ("beta", 2.5), ("eta_m", 1.5), ("k_sat", 0.4), ("gps_noise_m", 0.7),
    ("gps_noise_tau_s", 12.0),
])
def test_target_axes_set_their_field(name, value):
    from usvswarm.scenario import Scenario

    axis = next(a for a in AXES if a.name == name)
    section, fld = axis.target.split(".")
    sc = apply_axes(Scenario(), {name: value}, seed=3)
    assert getattr(getattr(sc, section), fld) == value
    assert sc.sim.seed == 3


def test_vehicle_model_axis_is_the_vehicle_enum():
    from usvswarm.scenario import Scenario
    from usvswarm.sweep import SweepRun
    from usvswarm.vehicles import VehicleModel

    spec = parse_sweep('[axes]\nvehicle_model = ["kinematic", "Otter"]', "s.toml")
    assert spec.axes.vehicle_model == (VehicleModel.KINEMATIC, VehicleModel.OTTER)
    sc = apply_axes(Scenario(), {"vehicle_model": VehicleModel.KINEMATIC}, seed=0)
    assert sc.vehicle.model.name == "KINEMATIC"
    run = SweepRun("r0000", 0, (("vehicle_model", VehicleModel.OTTER),), 0, 1, sc)
    assert run.axis_columns() == {"vehicle_model": "otter"}  # the file keeps the name
    with pytest.raises(Exception, match="expected one of"):
        parse_sweep('[axes]\nvehicle_model = ["boat"]', "s.toml")


def test_journal_writes_strings_reads_types(tmp_path):
    path = tmp_path / "runs.csv"
    j = Journal(path, [], ["run_id", "status", "success"])
    j.append({"run_id": "r0", "status": RunStatus.OK, "success": True})
    j.append({"run_id": "r1", "status": RunStatus.ERROR, "success": False})
    text = path.read_text()
    assert text.splitlines() == ["run_id,status,success", "r0,ok,True", "r1,error,False"]
    rows = read_journal(path)
    assert [row_status(r) for r in rows] == [RunStatus.OK, RunStatus.ERROR]
    assert [row_success(r) for r in rows] == [True, False]
    assert j.counts() == {RunStatus.OK: 1, RunStatus.ERROR: 1} and j.n_success() == 1


def _all_imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def test_viz_never_imports_the_sweep():
    for f in (SRC / "viz").rglob("*.py"):
        bad = [m for m in _all_imports(f) if m == "usvswarm.sweep" or m.startswith("usvswarm.sweep.")]
        assert not bad, f"{f.name} imports {bad}"


def test_sweep_modules_stay_small():
    for f in (SRC / "sweep").glob("*.py"):
        assert len(f.read_text().splitlines()) <= 400, f.name


def test_plan_cache_shares_plans_and_maps():
    import tomllib

    from usvswarm.scenario import Scenario, scenario_from_dict
    from usvswarm.sweep import worker

    text = open_water_toml((40, 40), (10.0, 10.0), (60.0, 30.0), "current_aware = true\n")
    base = scenario_from_dict(tomllib.loads(text), "t.toml")
    assert isinstance(base, Scenario)
    worker._cached_plan.cache_clear()
    worker._cached_grid.cache_clear()
    a = worker.cached_plan(apply_axes(base, {"n_vehicles": 2}, seed=1))
    b = worker.cached_plan(apply_axes(base, {"n_vehicles": 5}, seed=2))
    assert a is b
    c = worker.cached_plan(apply_axes(base, {"current_speed_mps": 0.1,
                                             "current_direction_deg": 90.0}, seed=1))
    assert c is not a and c.grid is a.grid  # another route search, the same map
    assert worker._cached_grid.cache_info().misses == 1


def test_a_plan_that_fails_is_each_runs_error():
    import tomllib

    from usvswarm.scenario import scenario_from_dict
    from usvswarm.sweep import SweepRun, execute_run
    from usvswarm.sweep.worker import plan_task

    base = scenario_from_dict(
        tomllib.loads(open_water_toml((40, 40), (10.0, 10.0), (10.5, 10.5))), "t.toml")
    plan = plan_task(base)
    assert isinstance(plan, Exception) and "same cell" in str(plan)
    run = SweepRun("r0000", 0, (("n_vehicles", 2),), 0, 1, apply_axes(base, {"n_vehicles": 2}, 1))
    row = execute_run(run, None, None, plan)
    assert row["status"] is RunStatus.ERROR and row["success"] is False
    assert row["error"] == f"{type(plan).__name__}: {plan}"


def test_warm_up_loads_the_run_path():
    import sys

    from usvswarm.sweep.worker import warm_up

    assert warm_up(("kinematic",)) >= 0.0
    assert "usvswarm.metrics" in sys.modules and "usvswarm.sim.engine" in sys.modules
