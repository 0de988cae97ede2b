"""The Otter kernel against its own saved output: a 600 s run of 10 Otters (varying speed and
heading references across the +-pi seam, reverse speed, a per-vehicle current, one vehicle
switched off and on again) must reproduce ``data/otter_kernel_600s.npz`` to rounding.

The fixture was written once by the scalar kernel of commit 602d328 (before the kernel was
restructured for SIMD) with ``python tests/unit/test_otter_kernel_fixture.py --write``; it
holds only inputs' seeds and the recorded states, no code. A kernel change that is meant to
change the model must rewrite it (and say so in its commit).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from usvswarm.vehicles import VehicleModel, initial_state, params_array
from usvswarm.vehicles.base import vehicle_step_currents

FIXTURE = Path(__file__).parent / "data" / "otter_kernel_600s.npz"
N, DT, T_S, RECORD_EVERY = 10, 0.1, 600.0, 100  # record every 10 s


def _references(rng):
    """Per-vehicle reference schedules: speed steps + sinusoid (some reverse), headings that
    jump every 30-60 s across the whole circle plus a slow sinusoid, wrapped to [-pi, pi]."""
    n_steps = int(round(T_S / DT))
    t = np.arange(n_steps) * DT
    sref = np.empty((n_steps, N))
    href = np.empty((n_steps, N))
    for i in range(N):
        edges = np.cumsum(rng.uniform(30.0, 60.0, 20))
        k = np.searchsorted(edges, t)
        levels = rng.uniform(0.2, 3.2, 21)
        if i == 7:
            levels[3] = -0.8  # reverse thrust for a while
        sref[:, i] = levels[k] + 0.3 * np.sin(0.07 * t + i)
        heads = rng.uniform(-np.pi, np.pi, 21)
        raw = heads[k] + 0.4 * np.sin(0.03 * t + 2 * i)
        href[:, i] = np.arctan2(np.sin(raw), np.cos(raw))
    return t, sref, href


def run_scenario():
    """(recorded states (n_rec, N, 10), recorded times) of the fixed 600 s scenario."""
    rng = np.random.default_rng(20261216)
    m = VehicleModel.OTTER
    pos = rng.uniform(-50.0, 50.0, (N, 2))
    psi = rng.uniform(-np.pi, np.pi, N)
    state = initial_state(m, pos, psi, rng.uniform(0.0, 2.0, N), None)
    state[:, 4] = rng.uniform(-0.2, 0.2, N)  # some sway and yaw rate to start with
    state[:, 5] = rng.uniform(-0.3, 0.3, N)
    currents = np.ascontiguousarray(rng.uniform(-0.4, 0.4, (N, 2)))
    t, sref, href = _references(rng)
    p = params_array(m, None)
    rec, times = [], []
    for k in range(t.size):
        active = np.ones(N, np.bool_)
        if 200.0 <= t[k] < 260.0:
            active[4] = False
        vehicle_step_currents(int(m), state, sref[k].copy(), href[k].copy(), currents, DT, p,
                              active)
        if (k + 1) % RECORD_EVERY == 0:
            rec.append(state.copy())
            times.append((k + 1) * DT)
    return np.array(rec), np.array(times)


def test_kernel_reproduces_saved_run():
    """Positions within 1e-6 m, headings within 1e-9 rad of the saved run every 10 s."""
    ref = np.load(FIXTURE)
    got, times = run_scenario()
    assert np.array_equal(times, ref["times"])
    want = ref["states"]
    assert np.all(np.isfinite(got))
    dpos = np.abs(got[:, :, :2] - want[:, :, :2]).max()
    dpsi = np.abs((got[:, :, 2] - want[:, :, 2] + np.pi) % (2 * np.pi) - np.pi).max()
    assert dpos <= 1e-6, dpos
    assert dpsi <= 1e-9, dpsi
    # the rest of the state to rounding as well (velocities, shaft speeds, integrators)
    np.testing.assert_allclose(got[:, :, 3:], want[:, :, 3:], rtol=1e-7, atol=1e-8)
    # the scenario exercises what it claims: reverse speed, a coasting vehicle, big turns
    assert want[:, 7, 3].min() < -0.3
    assert np.abs(want[:, :, 5]).max() > 0.2


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        pytest.exit("usage: python tests/unit/test_otter_kernel_fixture.py --write")
    states, times = run_scenario()
    FIXTURE.parent.mkdir(exist_ok=True)
    np.savez_compressed(FIXTURE, states=states, times=times)
    print(f"wrote {FIXTURE} {states.shape}")
