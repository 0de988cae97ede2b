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
