"""The online layer on the built-in scenarios: what issue #3 says the demo must show."""

import dataclasses
import math

import numpy as np
import pytest

from usvswarm.metrics import compute_metrics
from usvswarm.pipeline import plan_scenario, simulate_scenario
from usvswarm.scenario import CurrentSection, VehicleKind, load_scenario


@pytest.fixture(scope="module")
def portsmouth():
    sc = load_scenario("portsmouth")
    return sc, plan_scenario(sc)


def _run(sc, plan):
    r = simulate_scenario(sc, plan)
    return r, compute_metrics(r, plan.grid, plan.path, eta_m=sc.swarm.eta_m)


def _assert_safe_arrival(m, eta_m=3.0):
    assert m["arrived"]
    assert m["min_separation_m"] > 2 * eta_m
    assert m["near_misses"] == 0 and m["collisions"] == 0
    assert m["groundings"] == 0
    assert m["min_shore_distance_m"] > 0
    assert 0.2 - 1e-9 <= m["speed_ref_min_mps"] <= m["speed_ref_max_mps"] <= 1.5 + 1e-9


@pytest.mark.parametrize("n", [3, 4])
def test_demo_swarm_arrives_safely_and_converges(portsmouth, n):
    sc, plan = portsmouth
    r, m = _run(sc.with_vehicles(n), plan)
    _assert_safe_arrival(m)
    # the barycentre starts 15 m off the path and converges to it
    assert abs(r.cross_track_m[0]) > 10
    assert m["centroid_xte_final_m"] < 0.5
    assert m["centroid_xte_rms_second_half_m"] < 0.1
    # references are tracked by the Otter's controllers
    assert m["speed_tracking_rms_mps"] < 0.1
    assert m["heading_tracking_rms_deg"] < 5.0
    assert np.isfinite(r.positions).all()


@pytest.mark.parametrize("n", [2, 6, 10])
def test_other_swarm_sizes(portsmouth, n):
    sc, plan = portsmouth
    _, m = _run(sc.with_vehicles(n), plan)
    _assert_safe_arrival(m)
    assert m["centroid_xte_final_m"] < 0.5
    # NOTES.md: nearest-neighbour spacing shrinks with N but stays in (2 eta, 12] m
    assert 6.0 < m["final_mean_nn_spacing_m"] <= 12.0 + 1e-6


def _cross_current(sc, plan, c=0.2):
    """A current of speed c perpendicular (to the left) of the path's main direction."""
    d = plan.path.position(plan.path.length) - plan.path.position(0.0)
    d = d / np.linalg.norm(d)
    left = np.array([-d[1], d[0]])
    return sc.replace(current=CurrentSection(east_mps=c * left[0], north_mps=c * left[1]))


def test_cross_current_offset_matches_theory_and_compensation_removes_it(portsmouth):
    sc, plan = portsmouth
    c = 0.2
    sc_c = _cross_current(sc, plan, c)
    plan_c = plan_scenario(sc_c)
    _, m = _run(sc_c, plan_c)
    _assert_safe_arrival(m)
    g = sc.guidance
    expected = math.atanh(c / (g.psi_a_rad * g.speed_mps)) / g.k_nu  # 0.24 m at u* = 1
    assert m["centroid_xte_rms_second_half_m"] == pytest.approx(expected, rel=0.15)
    comp = sc_c.replace(guidance=dataclasses.replace(g, compensate_current=True))
    _, mc = _run(comp, plan_c)
    _assert_safe_arrival(mc)
    assert mc["centroid_xte_rms_second_half_m"] < 0.05


def test_narrow_passage_shore_term_acts_without_grounding():
    sc = load_scenario("narrow-passage")
    plan = plan_scenario(sc)
    assert plan.safety_m == pytest.approx(20.0)
    assert plan.path_min_clearance_m >= 20.0 - plan.grid.resolution_m
    r, m = _run(sc, plan)
    _assert_safe_arrival(m)
    assert r.shore_active.any(), "the shoreline term never switched on"
    assert m["min_shore_distance_m"] < 5 * sc.swarm.eta_m


def test_kinematic_model_also_arrives(portsmouth):
    sc, plan = portsmouth
    kin = sc.replace(vehicle=dataclasses.replace(sc.vehicle, model=VehicleKind.KINEMATIC))
    _, m = _run(kin, plan)
    _assert_safe_arrival(m)


def test_paper_eq1_path_in_open_water():
    sc = load_scenario("paper-eq1")
    plan = plan_scenario(sc)
    assert type(plan.path).__name__ == "PolynomialPath"
    assert plan.path.length == pytest.approx(421.9, abs=0.5)
    r, m = _run(sc, plan)
    assert m["arrived"] and m["collisions"] == 0 and m["near_misses"] == 0
    assert m["final_mean_nn_spacing_m"] == pytest.approx(12.0, abs=0.1)  # N = 3: equilateral


def test_same_seed_same_numbers_different_seed_differs(portsmouth):
    sc, plan = portsmouth
    noisy = sc.replace(
        sim=dataclasses.replace(sc.sim, gps_noise_m=0.5, t_max_s=300.0),
        initial=dataclasses.replace(sc.initial, jitter_m=1.0),
    )
    a = simulate_scenario(noisy, plan)
    b = simulate_scenario(noisy, plan)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.speed_ref, b.speed_ref)
    c = simulate_scenario(noisy.replace(sim=dataclasses.replace(noisy.sim, seed=2)), plan)
    assert not np.array_equal(a.positions, c.positions)


def test_vehicle_loss_swarm_goes_on(portsmouth):
    from usvswarm.scenario import VehicleLoss

    sc, plan = portsmouth
    lossy = sc.with_vehicles(4).replace(
        sim=dataclasses.replace(sc.sim, losses=(VehicleLoss(vehicle=0, t_s=200.0),))
    )
    r, m = _run(lossy, plan)
    assert m["arrived"]
    k = np.searchsorted(r.t, 200.0)
    assert r.active[:k, 0].all() and not r.active[k + 1 :, 0].any()
    assert r.active[:, 1:].all()
