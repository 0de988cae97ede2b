"""Scenario TOML: strict validation with key paths, round trip, built-ins."""

import dataclasses

import pytest

from usvswarm.errors import ScenarioError
from usvswarm.scenario import (
    BUILTIN_SCENARIOS,
    Formation,
    Scenario,
    builtin_scenario_text,
    dump_scenario,
    load_scenario,
    scenario_from_dict,
)


@pytest.mark.parametrize("name", BUILTIN_SCENARIOS)
def test_builtins_load_and_round_trip(name, tmp_path):
    sc = load_scenario(name)
    assert sc.name == name
    text = dump_scenario(sc)
    f = tmp_path / "s.toml"
    f.write_text(text)
    again = load_scenario(f)
    assert dataclasses.replace(again, base_dir=".") == sc
    assert builtin_scenario_text(name).strip()


def test_defaults_are_the_paper_values():
    sc = Scenario()
    assert sc.guidance.k_rho == 1.0 and sc.guidance.k_nu == 0.8
    assert sc.swarm.alpha == 0.2 and sc.swarm.beta == 1.2 and sc.swarm.eta_m == 3.0
    assert sc.swarm.k_sat == 0.5
    assert sc.planner.safety_m == 72.0
    assert sc.initial.formation is Formation.LINE_ABREAST


@pytest.mark.parametrize(
    "data,needle",
    [
        ({"swarm": {"alpah": 0.1}}, "swarm.alpah: unknown key"),
        ({"swarm": {"alpha": "high"}}, "swarm.alpha: expected a number"),
        ({"initial": {"n_vehicles": 2.5}}, "initial.n_vehicles: expected an integer"),
        ({"initial": {"n_vehicles": 0}}, "initial"),
        ({"sim": {"dt_s": -1.0}}, "sim"),
        ({"vehicle": {"model": "submarine"}}, "vehicle.model: expected one of"),
        ({"planner": {"start_m": [1.0]}}, "planner.start_m: expected a list of 2"),
        ({"bogus": 1}, "bogus: unknown key"),
        ({"sim": {"losses": [{"vehicle": 0, "time": 3}]}}, "sim.losses[0].time: unknown key"),
    ],
)
def test_bad_values_name_the_key(data, needle):
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict(data, "x.toml")
    assert needle in str(e.value)
    assert str(e.value).startswith("x.toml: ")


def test_not_toml(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("this is = = not toml")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(f)


def test_unknown_builtin():
    with pytest.raises(ScenarioError, match="no such scenario"):
        load_scenario("atlantis")


def test_one_vehicle_model_enum():
    """scenario.VehicleKind is the kernels' VehicleModel; TOML spells it by name."""
    from usvswarm.params.vehicles import VehicleModel
    from usvswarm.scenario import VehicleKind
    from usvswarm.vehicles import VehicleModel as FromVehicles

    assert VehicleKind is VehicleModel is FromVehicles
    sc = scenario_from_dict({"vehicle": {"model": "kinematic"}})
    assert sc.vehicle.model is VehicleModel.KINEMATIC and int(sc.vehicle.model) == 0
    assert 'model = "kinematic"' in dump_scenario(sc)
    assert VehicleModel("otter") is VehicleModel.OTTER  # by name, for the sweep's axis values
    with pytest.raises(ScenarioError, match=r"expected one of \['kinematic', 'otter'\]"):
        scenario_from_dict({"vehicle": {"model": "submarine"}})


def test_unknown_key_does_not_list_internal_fields():
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict({"bogus": 1}, "x.toml")
    assert "base_dir" not in str(e.value) and "vehicle" in str(e.value)


def test_scenario_module_defaults_come_from_params():
    from usvswarm.params.planning import SAFETY_M_DEFAULT
    from usvswarm.params.sim import SimConfig

    sc = Scenario()
    assert sc.planner.safety_m == SAFETY_M_DEFAULT
    assert (sc.sim.dt_s, sc.sim.t_max_s, sc.sim.record_dt_s) == (
        SimConfig.dt_s, SimConfig.t_max_s, SimConfig.record_dt_s)


@pytest.mark.parametrize("data,needle", [
    ({"initial": {"n_vehicles": 10**7}}, "n_vehicles must be in 1..1000000"),
    ({"initial": {"n_vehicles": 1e30}}, "initial.n_vehicles: expected an integer"),
    ({"map": {"size_px": [10**6, 10**6]}}, "more than 1e+09 cells"),
    ({"sim": {"dt_s": 1e-9, "record_dt_s": 1e-9}}, "dt_s must be >= 0.0001 s"),
    ({"sim": {"t_max_s": 1e17}}, "steps one run may take"),
    ({"initial": {"offset_m": [1e12, 0.0]}}, "formation spans"),
])
def test_absurd_sizes_are_rejected_with_the_key(data, needle):
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict(data, "x.toml")
    assert needle in str(e.value)


def test_formation_span_counts_a_grid_by_its_side():
    # 10**6 vehicles 20 m apart: a line is 20,000 km long, a grid 1000 x 1000 is 20 km wide
    with pytest.raises(ScenarioError, match=r"spacing_m x n_vehicles"):
        scenario_from_dict({"initial": {"n_vehicles": 10**6, "spacing_m": 20.0}}, "x.toml")
    sc = scenario_from_dict({"initial": {"n_vehicles": 10**6, "spacing_m": 20.0,
                                         "formation": "grid"}}, "x.toml")
    assert sc.initial.n_vehicles == 10**6
    with pytest.raises(ScenarioError, match=r"the grid's side, ceil\(sqrt\(n_vehicles\)\)"):
        scenario_from_dict({"initial": {"n_vehicles": 10**6, "spacing_m": 2e4,
                                        "formation": "grid"}}, "x.toml")
