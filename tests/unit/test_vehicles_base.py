"""Vehicle protocol: dispatch, initial states, conformance, determinism, vectorisation."""

from __future__ import annotations

import math
import time

import numba
import numpy as np
import pytest

from usvswarm.errors import ScenarioError, UsvSwarmError
from usvswarm.vehicles import (
    KIN_NX,
    OTTER_NX,
    KinematicParams,
    OtterParams,
    VehicleConformanceError,
    VehicleModel,
    check_vehicle_model,
    default_params,
    ground_velocity,
    ground_velocity_into,
    initial_state,
    params_array,
    state_width,
    step_vehicles,
    vehicle_step,
    vehicle_step_currents,
)
from usvswarm.vehicles.dynamic import P_LEN_ARRAY

MODELS = list(VehicleModel)


def test_enum_values_and_widths():
    assert VehicleModel.KINEMATIC == 0 and VehicleModel.OTTER == 1
    assert state_width(VehicleModel.KINEMATIC) == KIN_NX == 6
    assert state_width("otter") == OTTER_NX == 10
    assert isinstance(default_params(0), KinematicParams)
    assert isinstance(default_params(VehicleModel.OTTER), OtterParams)
    assert params_array(1).shape == (P_LEN_ARRAY,)
    assert KinematicParams().as_array().tolist() == [1.0, 1.0, 0.5, 3.0]


def test_unknown_model_and_wrong_params_rejected():
    with pytest.raises(ScenarioError, match="'boat'"):
        state_width("boat")
    with pytest.raises(ScenarioError, match="7"):
        state_width(7)
    with pytest.raises(ScenarioError, match="KinematicParams"):
        params_array(VehicleModel.KINEMATIC, OtterParams())


def test_params_validation_names_field():
    with pytest.raises(ScenarioError, match=r"tau_speed_s.*-1"):
        KinematicParams(tau_speed_s=-1.0)
    with pytest.raises(ScenarioError, match="propeller_time_constant_s"):
        OtterParams(propeller_time_constant_s=0.0)
    with pytest.raises(ScenarioError, match="crossflow_strips"):
        OtterParams(crossflow_strips=-1)
    with pytest.raises(ScenarioError, match="crossflow_strips"):
        OtterParams(crossflow_strips=10**6)
    with pytest.raises(UsvSwarmError):
        OtterParams(speed_kp_1ps=float("nan"))


@pytest.mark.parametrize("model", MODELS)
def test_conformance(model):
    out = check_vehicle_model(model)
    assert out["at_rest_displacement_m"] < 1e-9
    assert out["drift_velocity_error_mps"] < 1e-9
    assert abs(out["wrap_final_turn_deg"] - 2.0) < 0.5


def test_conformance_catches_a_bad_model():
    # a heading loop too slow to finish the 2-degree turn: the wrap check must fail
    slow = KinematicParams(tau_heading_s=1e4)
    with pytest.raises(VehicleConformanceError, match="wrap"):
        check_vehicle_model(VehicleModel.KINEMATIC, slow)
    with pytest.raises(VehicleConformanceError, match="speed"):
        check_vehicle_model(VehicleModel.KINEMATIC, KinematicParams(tau_speed_s=100.0))


@pytest.mark.parametrize("model", MODELS)
def test_initial_state_layout(model):
    st = initial_state(model, [[1.0, 2.0], [3.0, 4.0]], [0.5, 4.0], [0.0, 1.0])
    assert st.shape == (2, state_width(model)) and st.dtype == np.float64
    assert st[:, 0].tolist() == [1.0, 3.0] and st[:, 1].tolist() == [2.0, 4.0]
    assert st[0, 2] == 0.5 and math.isclose(st[1, 2], 4.0 - 2 * math.pi)  # wrapped
    assert st[:, 3].tolist() == [0.0, 1.0]
    assert np.all(st[:, 4:6] == 0.0)


def test_initial_state_otter_holds_speed():
    st = initial_state(VehicleModel.OTTER, [[0.0, 0.0]], [0.0], [1.2])
    for _ in range(100):
        step_vehicles(VehicleModel.OTTER, st, [1.2], [0.0])
    assert abs(st[0, 3] - 1.2) < 1e-3


def test_initial_state_validation():
    with pytest.raises(ScenarioError, match=r"\(N, 2\)"):
        initial_state(0, [1.0, 2.0], [0.0], [0.0])
    with pytest.raises(ScenarioError, match="headings"):
        initial_state(0, [[1.0, 2.0]], [0.0, 1.0], [0.0])
    with pytest.raises(ScenarioError, match="speeds"):
        initial_state(0, [[1.0, 2.0]], [0.0], [float("nan")])
    with pytest.raises(ScenarioError, match="thrust range"):
        initial_state(1, [[1.0, 2.0]], [0.0], [5.0])


def test_step_vehicles_validation():
    st = initial_state(1, [[0.0, 0.0]], [0.0], [0.0])
    with pytest.raises(ScenarioError, match="float64"):
        step_vehicles(0, st, [0.0], [0.0])  # Otter state passed as kinematic
    with pytest.raises(ScenarioError, match="dt_s"):
        step_vehicles(1, st, [0.0], [0.0], dt_s=0.0)
    with pytest.raises(ScenarioError, match="current_en"):
        step_vehicles(1, st, [0.0], [0.0], current_en=[1.0, 2.0, 3.0])
    with pytest.raises(ScenarioError, match="active"):
        step_vehicles(1, st, [0.0], [0.0], active=[True, False])


def test_ground_velocity_eq2():
    st = initial_state(1, [[0.0, 0.0], [0.0, 0.0]], [0.0, math.pi / 2], [1.0, 2.0])
    st[1, 4] = 0.5  # sway to port while heading north -> westward component
    vg = ground_velocity(st, [0.1, -0.2])
    np.testing.assert_allclose(vg, [[1.1, -0.2], [0.1 - 0.5, 1.8]], atol=1e-12)
    out = np.empty((2, 2))
    ground_velocity_into(st, np.array([[0.1, -0.2]]), out)
    np.testing.assert_allclose(out, vg, atol=1e-12)
    per = ground_velocity(st, [[0.0, 0.0], [1.0, 1.0]])
    np.testing.assert_allclose(per[1], [0.5, 3.0], atol=1e-12)


def _random_run(model, n, steps, seed):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 500, (n, 2))
    st = initial_state(model, pos, rng.uniform(-np.pi, np.pi, n), np.full(n, 0.5))
    p = params_array(model)
    act = np.ones(n, dtype=np.bool_)
    cur = np.array([0.2, -0.1])
    for k in range(steps):
        if k % 50 == 0:
            sref = rng.uniform(0.2, 1.5, n)
            href = rng.uniform(-np.pi, np.pi, n)
        vehicle_step(int(model), st, sref, href, cur, 0.1, p, act)
    return st


@pytest.mark.parametrize("model", MODELS)
def test_determinism(model):
    a = _random_run(model, 5, 400, seed=3)
    b = _random_run(model, 5, 400, seed=3)
    assert np.array_equal(a, b)


@pytest.mark.parametrize("model", MODELS)
def test_n1_and_n300_and_rows_independent(model):
    big = _random_run(model, 300, 200, seed=11)
    assert big.shape == (300, state_width(model)) and np.isfinite(big).all()
    # a vehicle's trajectory does not depend on the others (no hidden coupling)
    rng = np.random.default_rng(5)
    pos = rng.uniform(0, 500, (300, 2))
    psi0 = rng.uniform(-np.pi, np.pi, 300)
    sref = rng.uniform(0.2, 1.5, 300)
    href = rng.uniform(-np.pi, np.pi, 300)
    all_ = initial_state(model, pos, psi0, np.zeros(300))
    one = initial_state(model, pos[7:8], psi0[7:8], np.zeros(1))
    p = params_array(model)
    cur = np.zeros(2)
    for _ in range(100):
        vehicle_step(int(model), all_, sref, href, cur, 0.1, p, np.ones(300, np.bool_))
        vehicle_step(int(model), one, sref[7:8], href[7:8], cur, 0.1, p, np.ones(1, np.bool_))
    np.testing.assert_allclose(all_[7], one[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("model", MODELS)
def test_per_vehicle_current_matches_uniform(model):
    st1 = initial_state(model, [[0.0, 0.0], [5.0, 5.0]], [0.0, 1.0], [1.0, 1.0])
    st2 = st1.copy()
    p = params_array(model)
    act = np.ones(2, np.bool_)
    sref, href = np.array([1.0, 0.5]), np.array([0.5, -1.0])
    for _ in range(50):
        vehicle_step(int(model), st1, sref, href, np.array([0.3, 0.1]), 0.1, p, act)
        vehicle_step_currents(int(model), st2, sref, href, np.array([[0.3, 0.1], [0.3, 0.1]]),
                              0.1, p, act)
    np.testing.assert_allclose(st1, st2, atol=1e-12)


@pytest.mark.parametrize("model", MODELS)
def test_inactive_vehicles_drift_and_decay(model):
    st = initial_state(model, [[0.0, 0.0], [0.0, 0.0]], [0.0, 0.0], [1.0, 1.0])
    p = params_array(model)
    act = np.array([True, False])
    cur = np.array([0.0, 0.25])
    for _ in range(600):
        vehicle_step(int(model), st, np.array([1.0, 1.0]), np.array([1.0, 1.0]), cur, 0.1, p,
                     act)
    assert abs(st[0, 3] - 1.0) < 0.05 and abs(st[0, 2] - 1.0) < 0.02  # active one tracks
    assert abs(st[1, 3]) < 0.05 and abs(st[1, 2]) < 1e-6  # inactive: decayed, no turn
    vg = ground_velocity(st, cur)
    np.testing.assert_allclose(vg[1], cur, atol=0.05)


def test_vehicle_step_callable_from_njit_loop():
    @numba.njit
    def loop(model_id, state, p, n_steps):
        n = state.shape[0]
        sref = np.full(n, 1.0)
        href = np.full(n, 0.5)
        act = np.ones(n, dtype=np.bool_)
        cur = np.array([0.1, 0.0])
        for _ in range(n_steps):
            vehicle_step(model_id, state, sref, href, cur, 0.1, p, act)
        return state

    for model in MODELS:
        st = initial_state(model, np.zeros((3, 2)), np.zeros(3), np.zeros(3))
        loop(int(model), st, params_array(model), 300)
        assert np.allclose(st[:, 3], 1.0, atol=0.02) and np.allclose(st[:, 2], 0.5, atol=0.02)


def test_unknown_model_id_in_kernel_raises():
    st = initial_state(0, [[0.0, 0.0]], [0.0], [0.0])
    with pytest.raises(ValueError, match="unknown vehicle model"):
        vehicle_step(5, st, np.zeros(1), np.zeros(1), np.zeros(2), 0.1, params_array(0),
                     np.ones(1, np.bool_))


@pytest.mark.parametrize("model", MODELS)
def test_step_is_vectorised_and_fast(model):
    """One compiled call per step for the whole swarm: N = 300 costs far less than 300
    Python-level calls would (Otter: 5 sub-steps, ~100 flops each)."""
    n = 300
    st = initial_state(model, np.zeros((n, 2)), np.zeros(n), np.zeros(n))
    p = params_array(model)
    args = (np.full(n, 1.0), np.full(n, 0.3), np.zeros(2), 0.1, p, np.ones(n, np.bool_))
    vehicle_step(int(model), st, *args)  # warm-up / compile
    t0 = time.perf_counter()
    for _ in range(200):
        vehicle_step(int(model), st, *args)
    per_step = (time.perf_counter() - t0) / 200
    assert per_step < 2e-3, f"{per_step * 1e3:.3f} ms per step for N = 300"


def test_otter_substeps_per_step_are_bounded():
    """dt / max_substep above MAX_SUBSTEPS is refused (a run that would never end), and the
    simulation refuses it too, before its first step."""
    from usvswarm.params.vehicles import MAX_SUBSTEPS

    p = OtterParams(max_substep_s=1e-3)
    p.check_step(MAX_SUBSTEPS * 1e-3)
    with pytest.raises(ScenarioError, match=r"sub-steps per step"):
        p.check_step(MAX_SUBSTEPS * 1e-3 * 1.001)
    from usvswarm.planning.paths import SplinePath
    from usvswarm.sim.engine import SimConfig, simulate

    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [100.0, 0.0]]))
    with pytest.raises(ScenarioError, match="max_substep_s"):
        simulate(path, None, np.zeros((1, 2)), np.zeros(1), vehicle="otter",
                 vehicle_params=OtterParams(max_substep_s=1e-9),
                 config=SimConfig(t_max_s=1.0))
