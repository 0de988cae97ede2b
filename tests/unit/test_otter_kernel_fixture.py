"""The Otter kernel against a saved run of the scalar kernel it replaced, serial against
threaded, and its branch-free helpers (wrap, sin/cos) against the scalar ones.

``data/otter_kernel_600s.npz`` holds the output (no code) of the scalar kernel of commit
602d328, written once with ``python tests/unit/test_otter_kernel_fixture.py --write`` run
on that commit's ``src``: a 600 s run of 40 Otters (one full block of 32 and a partial one;
speed and heading references that vary and cross the +-pi seam, reverse speed, a current per
vehicle, one vehicle switched off and on again) and a 120 s run of 5 Otters with the
10-strip cross-flow sum under one shared current. The kernel must reproduce both to
rounding: positions within 1e-6 m, headings within 1e-9 rad. A change meant to change the
model must rewrite the fixture (and say so in its commit).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usvswarm.vehicles import OtterParams, VehicleModel, initial_state
from usvswarm.vehicles.base import vehicle_step_currents
from usvswarm.vehicles.dynamic import _sincos, _wrap_near
from usvswarm.vehicles.kinematic import _wrap

FIXTURE = Path(__file__).parent / "data" / "otter_kernel_600s.npz"
DT, RECORD_DT = 0.1, 10.0
# name: (vehicles, seconds, crossflow strips, one shared current)
SCENARIOS = {"blocks": (40, 600.0, 0, False), "strips": (5, 120.0, 10, True)}


def _references(rng, n, t):
    """Per-vehicle schedules: speed steps + sinusoid (vehicle 3 in reverse for a while),
    headings jumping every 30-60 s across the circle plus a slow sinusoid, in [-pi, pi]."""
    sref = np.empty((t.size, n))
    href = np.empty((t.size, n))
    for i in range(n):
        edges = np.cumsum(rng.uniform(30.0, 60.0, 20))
        k = np.searchsorted(edges, t)
        levels = rng.uniform(0.2, 3.2, 21)
        if i == 3:
            levels[1] = -0.8
        sref[:, i] = levels[k] + 0.3 * np.sin(0.07 * t + i)
        raw = rng.uniform(-np.pi, np.pi, 21)[k] + 0.4 * np.sin(0.03 * t + 2 * i)
        href[:, i] = np.arctan2(np.sin(raw), np.cos(raw))
    return sref, href


def _setup(name):
    n, t_s, strips, shared = SCENARIOS[name]
    rng = np.random.default_rng(20261216)
    state = initial_state(VehicleModel.OTTER, rng.uniform(-50.0, 50.0, (n, 2)),
                          rng.uniform(-np.pi, np.pi, n), rng.uniform(0.0, 2.0, n), None)
    state[:, 4] = rng.uniform(-0.2, 0.2, n)  # some sway and yaw rate to start with
    state[:, 5] = rng.uniform(-0.3, 0.3, n)
    currents = np.ascontiguousarray(rng.uniform(-0.4, 0.4, (1 if shared else n, 2)))
    t = np.arange(int(round(t_s / DT))) * DT
    sref, href = _references(rng, n, t)
    active = np.ones((t.size, n), np.bool_)
    active[(t >= 40.0) & (t < 70.0), 1] = False
    return state, currents, t, sref, href, active, OtterParams(crossflow_strips=strips).as_array()


def run_scenario(name):
    """(x, y, psi every RECORD_DT s (n_rec, N, 3), final state (N, 10))."""
    state, currents, t, sref, href, active, p = _setup(name)
    every = int(round(RECORD_DT / DT))
    rec = []
    for k in range(t.size):
        vehicle_step_currents(int(VehicleModel.OTTER), state, sref[k].copy(), href[k].copy(),
                              currents, DT, p, active[k].copy())
        if (k + 1) % every == 0:
            rec.append(state[:, :3].copy())
    return np.array(rec), state


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_kernel_reproduces_saved_run(name):
    """Positions within 1e-6 m, headings within 1e-9 rad of the saved run every 10 s; the
    rest of the final state to rounding too."""
    ref = np.load(FIXTURE)
    got, final = run_scenario(name)
    want, want_final = ref[f"{name}_pose"], ref[f"{name}_final"]
    assert got.shape == want.shape and np.all(np.isfinite(got))
    dpos = np.abs(got[..., :2] - want[..., :2]).max()
    dpsi = np.abs((got[..., 2] - want[..., 2] + np.pi) % (2 * np.pi) - np.pi).max()
    assert dpos <= 1e-6, dpos
    assert dpsi <= 1e-9, dpsi
    np.testing.assert_allclose(final[:, 3:], want_final[:, 3:], rtol=1e-7, atol=1e-8)
    # the run goes somewhere: kilometres of track, headings all round the circle
    assert np.abs(want[-1, :, :2] - want[0, :, :2]).max() > (500.0 if name == "blocks" else 50.0)
    assert want[..., 2].min() < -3.0 and want[..., 2].max() > 3.0


@settings(max_examples=500, deadline=None)
@given(st.floats(-3.0 * math.pi, 3.0 * math.pi, exclude_max=True, exclude_min=True))
def test_branch_free_wrap_is_wrap_bit_for_bit(a):
    assert _wrap_near(a) == _wrap(a)


def test_branch_free_wrap_at_the_seams():
    for a in (math.pi, -math.pi, 2 * math.pi, -2 * math.pi, np.nextafter(math.pi, 0.0),
              np.nextafter(-math.pi, -4.0), 3 * math.pi - 1e-9, -3 * math.pi + 1e-9, 0.0):
        assert _wrap_near(a) == _wrap(a), a


def _ulps(got, want):
    return abs(got - want) / np.spacing(abs(want))


@settings(max_examples=500, deadline=None)
@given(st.floats(-7.0, 7.0))
def test_sincos_within_one_ulp_of_libm(x):
    s, c = _sincos(x)
    assert _ulps(s, math.sin(x)) <= 1.0 or abs(s - math.sin(x)) < 1e-300
    assert _ulps(c, math.cos(x)) <= 1.0


def test_sincos_next_to_multiples_of_half_pi():
    """The 3-part reduction keeps relative accuracy where sin or cos is nearly 0."""
    for k in range(-4, 5):
        for x in (k * math.pi / 2, np.nextafter(k * math.pi / 2, 10.0)):
            s, c = _sincos(x)
            assert _ulps(s, math.sin(x)) <= 1.0 and _ulps(c, math.cos(x)) <= 1.0, x
    rng = np.random.default_rng(0)
    x = rng.uniform(-math.pi - 0.1, math.pi + 0.1, 20000)
    got = np.array([_sincos(v) for v in x])
    assert np.max(_ulps(got[:, 0], np.sin(x))) <= 1.0
    assert np.max(_ulps(got[:, 1], np.cos(x))) <= 1.0


@numba.njit(parallel=True)
def _threaded_steps(state, sref, href, currents, dt, p, active):
    for k in range(sref.shape[0]):
        vehicle_step_currents(1, state, sref[k], href[k], currents, dt, p, active[k])


@numba.njit
def _serial_steps(state, sref, href, currents, dt, p, active):
    for k in range(sref.shape[0]):
        vehicle_step_currents(1, state, sref[k], href[k], currents, dt, p, active[k])


def test_threaded_kernel_equals_serial_bit_for_bit():
    """100 vehicles (3 full blocks and a partial one) for 60 s, exact and strip cross-flow:
    the threaded kernel (blocks on 2 threads) gives the serial kernel's numbers exactly."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one CPU: the threaded kernel cannot differ from the serial one")
    rng = np.random.default_rng(5)
    n, steps = 100, 600
    x0 = initial_state(VehicleModel.OTTER, rng.uniform(-50.0, 50.0, (n, 2)),
                       rng.uniform(-np.pi, np.pi, n), rng.uniform(0.0, 2.0, n), None)
    sref = np.ascontiguousarray(np.repeat(rng.uniform(-0.5, 3.0, (6, n)), 100, axis=0))
    href = np.ascontiguousarray(np.repeat(rng.uniform(-np.pi, np.pi, (6, n)), 100, axis=0))
    active = np.ones((steps, n), np.bool_)
    active[200:300, ::7] = False
    currents = np.ascontiguousarray(rng.uniform(-0.4, 0.4, (n, 2)))
    saved = numba.get_num_threads()
    try:
        for strips in (0, 10):
            p = OtterParams(crossflow_strips=strips).as_array()
            a, b = x0.copy(), x0.copy()
            _serial_steps(a, sref, href, currents, DT, p, active)
            numba.set_num_threads(2)
            _threaded_steps(b, sref, href, currents, DT, p, active)
            numba.set_num_threads(saved)
            assert np.array_equal(a, b), strips
            assert np.isfinite(a).all() and not np.array_equal(a, x0)
    finally:
        numba.set_num_threads(saved)


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        pytest.exit("usage: python tests/unit/test_otter_kernel_fixture.py --write")
    out = {}
    for scenario in SCENARIOS:
        out[f"{scenario}_pose"], out[f"{scenario}_final"] = run_scenario(scenario)
    FIXTURE.parent.mkdir(exist_ok=True)
    np.savez_compressed(FIXTURE, **out)
    print(f"wrote {FIXTURE}: " + ", ".join(f"{k} {v.shape}" for k, v in out.items()))
