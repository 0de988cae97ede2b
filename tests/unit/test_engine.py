"""Engine pieces: GPS noise processes, initial formations."""

import numpy as np
import pytest

from usvswarm.planning.paths import SplinePath
from usvswarm.scenario import Formation
from usvswarm.sim.engine import gps_noise, initial_formation


def test_white_and_gauss_markov_noise_statistics():
    rng = np.random.default_rng(0)
    w = gps_noise(rng, 20000, 3, 2.0, 0.0, 0.1)
    assert w.std() == pytest.approx(2.0, rel=0.02)
    lag1 = np.mean(w[1:] * w[:-1]) / w.var()
    assert abs(lag1) < 0.03
    rng = np.random.default_rng(1)
    tau, dt = 5.0, 0.1
    e1 = gps_noise(rng, 100000, 2, 2.0, tau, dt)
    e2 = gps_noise(rng, 100000, 2, 2.0, tau, dt, previous=e1[-1])
    e = np.concatenate([e1, e2])
    assert e.std() == pytest.approx(2.0, rel=0.1)
    lag = int(tau / dt)  # autocorrelation exp(-1) at one correlation time
    rho = np.mean(e[lag:] * e[:-lag]) / e.var()
    assert rho == pytest.approx(np.exp(-1.0), abs=0.08)
    # continuity across chunks: the step at the seam is as small as any other step
    seam = np.abs(e2[0] - e1[-1]).max()
    assert seam < 6 * np.abs(np.diff(e1, axis=0)).std()


@pytest.mark.parametrize("tau_s", [0.1, 1.0])
def test_gauss_markov_is_stationary_from_its_first_sample(tau_s):
    """Across many vehicles (an ensemble) the first samples already have std sigma: the
    process starts in its stationary law (a first sample of std sigma sqrt(2 - a^2) would
    read 1.29 sigma at tau = dt)."""
    e = gps_noise(np.random.default_rng(3), 3, 200_000, 1.0, tau_s, 0.1)
    for k in range(3):
        assert e[k].std() == pytest.approx(1.0, rel=0.01)


@pytest.mark.parametrize("tau_s", [1e-9, 1e-300])
def test_gauss_markov_far_below_the_step_is_white_noise(tau_s):
    """A correlation time far below dt (exp(-dt/tau) = 0) is white noise, not NaN (fuzzing
    found a non-finite state)."""
    e = gps_noise(np.random.default_rng(4), 2000, 50, 1.0, tau_s, 0.1)
    assert np.isfinite(e).all()
    assert e.std() == pytest.approx(1.0, rel=0.02)
    assert abs(np.mean(e[1:] * e[:-1])) < 0.02


@pytest.mark.parametrize("formation", list(Formation))
@pytest.mark.parametrize("n", [1, 2, 3, 7, 16])
def test_formations_are_centred_on_the_start_and_spaced(formation, n):
    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [100.0, 100.0]]))
    pos, psi = initial_formation(path, n, formation, spacing_m=10.0)
    full_block = formation is not Formation.GRID or int(np.sqrt(n)) ** 2 == n
    if full_block:  # a partly filled grid block is centred on its bounding box, not its mean
        np.testing.assert_allclose(pos.mean(0), [0.0, 0.0], atol=1e-9)
    else:
        np.testing.assert_allclose((pos.min(0) + pos.max(0)) / 2, [0.0, 0.0], atol=10.0)
    np.testing.assert_allclose(psi, np.pi / 4)
    if n > 1:
        d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
        np.fill_diagonal(d, np.inf)
        assert d.min() == pytest.approx(10.0)


def test_line_abreast_is_across_the_path():
    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [100.0, 0.0]]))
    pos, _ = initial_formation(path, 3, Formation.LINE_ABREAST, spacing_m=10.0, offset_m=(0.0, 15.0))
    np.testing.assert_allclose(pos[:, 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(sorted(pos[:, 1]), [5.0, 15.0, 25.0])


# ------------------------------------------------------------------ threaded step
def _threaded_pair(monkeypatch, model, **cfg):
    """Run the same swarm on the serial and on the threaded kernel (threshold lowered)."""
    import numba

    import usvswarm.sim.engine as eng
    from usvswarm.guidance.swarm import SwarmParams
    from usvswarm.sim.engine import SimConfig, simulate

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one CPU: the threaded kernel cannot differ from the serial one")
    monkeypatch.setattr(eng, "THREADED_MIN_N", 4)
    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [300.0, 80.0], [600.0, 0.0]]))
    pos, psi = initial_formation(path, 20, "grid", spacing_m=7.0)
    runs = []
    for threads in (1, 2):
        rng = np.random.default_rng(3)
        config = SimConfig(t_max_s=30.0, record_dt_s=0.5, threads=threads, **cfg)
        runs.append(simulate(path, None, pos, psi, vehicle=model, current_en=(0.05, -0.1),
                             swarm=SwarmParams(visibility_m=25.0, use_cell_list=True),
                             config=config, rng=rng))
    assert eng._kernel_for(20, 2)[0] is eng._advance_threaded
    return runs


@pytest.mark.parametrize("model", ["otter", "kinematic"])
def test_threaded_step_equals_serial_bit_for_bit(monkeypatch, model):
    """No sums cross threads, so thread count never changes a number (noise and a loss too)."""
    a, b = _threaded_pair(monkeypatch, model, gps_noise_m=0.5, gps_noise_tau_s=10.0,
                          losses=((3, 12.0),))
    for field in ("positions", "headings", "speeds", "speed_ref", "heading_ref", "centroid",
                  "vt_s", "cross_track_m", "active"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert not a.active[-1, 3] and a.active[-1, 2]


@pytest.mark.parametrize("neighbours", ["auto", "cell-list"])
def test_threaded_barrier_equals_serial(neighbours):
    """The safety filter on the guidance's Verlet list ("auto") and on its own CSR list (the
    cell list): thread count changes no number (the kernel test shows both lists filter
    alike). A packed swarm (6 m spacing) and raw references, so that the filter acts."""
    import numba

    from usvswarm.guidance.swarm import SwarmParams
    from usvswarm.params.sensing import BarrierParams
    from usvswarm.sim.engine import THREADED_MIN_N, SimConfig, simulate

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one CPU: the threaded kernel cannot differ from the serial one")
    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [1500.0, 300.0], [3000.0, 0.0]]))
    pos, psi = initial_formation(path, THREADED_MIN_N + 44, "grid", spacing_m=6.0)
    runs = [simulate(path, None, pos, psi, vehicle="otter",
                     swarm=SwarmParams(visibility_m=18.0, neighbours=nb),
                     config=SimConfig(t_max_s=40.0, threads=th), barrier=BarrierParams())
            for nb, th in ((neighbours, 1), (neighbours, 2), (neighbours, 2))]
    assert runs[0].barrier_active.any()
    for r in runs[1:]:
        assert np.array_equal(r.positions, runs[0].positions)
        assert np.array_equal(r.barrier_active, runs[0].barrier_active)


def test_kernel_choice():
    import usvswarm.sim.engine as eng
    from usvswarm.errors import SimulationError

    assert eng._kernel_for(3, 0)[0] is eng._advance
    assert eng._kernel_for(eng.THREADED_MIN_N * 4, 1)[0] is eng._advance
    with pytest.raises(SimulationError, match="threads"):
        eng._kernel_for(10, -1)


# ------------------------------------------------------------------ recorder memory
def test_recorder_grows_with_simulated_time_not_t_max(monkeypatch):
    """Same samples whatever t_max_s (1e9 s included), and the record arrays start at one
    chunk and double: their size follows the simulated duration."""
    import usvswarm.sim.engine as eng
    from usvswarm.sim.engine import SimConfig, simulate

    sizes = []
    real = eng._grow_records

    def spy(rec, n_rec, t_s):
        sizes.append(n_rec)
        return real(rec, n_rec, t_s)

    monkeypatch.setattr(eng, "_grow_records", spy)
    monkeypatch.setattr(eng, "check_fits", lambda *a, **k: None)
    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [400.0, 0.0]]))
    pos, psi = initial_formation(path, 3, Formation.LINE_ABREAST, spacing_m=10.0)
    runs, grown = [], []
    for t in (2000.0, 1e9):
        sizes.clear()
        runs.append(simulate(path, None, pos, psi, vehicle="kinematic",
                             config=SimConfig(t_max_s=t, dt_s=0.1, record_dt_s=0.1)))
        grown.append(list(sizes))
    assert runs[0].arrived and runs[1].arrived
    for f in ("t", "positions", "headings", "speed_ref", "centroid", "active"):
        assert np.array_equal(getattr(runs[0], f), getattr(runs[1], f)), f
    n = len(runs[0].t)
    assert n > 2003  # ~400 s at 10 samples/s: more than the first chunk of records
    assert grown[0] == grown[1]  # t_max_s does not change what is allocated
    sizes = grown[1]
    assert sizes and all(b >= 2 * a for a, b in zip(sizes, sizes[1:]))
    assert max(sizes) < 4 * n + 10


def test_a_record_interval_past_the_run_keeps_its_first_and_last_states():
    """record_dt_s = 1e300 made the step interval an integer numba could not type ("internal
    error", found by fuzzing): an interval past the run records t = 0 and the end only."""
    from usvswarm.sim.engine import SimConfig, simulate

    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [400.0, 0.0]]))
    pos, psi = initial_formation(path, 3, Formation.LINE_ABREAST, spacing_m=10.0)
    runs = [simulate(path, None, pos, psi, vehicle="kinematic",
                     config=SimConfig(t_max_s=30.0, dt_s=0.1, record_dt_s=r))
            for r in (0.1, 1e300)]
    assert runs[1].t[0] == 0.0 and runs[1].t[-1] == runs[0].t[-1] == 30.0
    assert len(runs[1].t) <= 3
    for k in (0, -1):
        assert np.array_equal(runs[1].positions[k], runs[0].positions[k])


def test_recorder_growth_that_cannot_fit_names_the_fix(monkeypatch):
    import usvswarm.memory as mem
    import usvswarm.sim.engine as eng
    from usvswarm.errors import SimulationError
    from usvswarm.sim.engine import SimConfig, simulate

    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [400.0, 0.0]]))
    pos, psi = initial_formation(path, 3, Formation.LINE_ABREAST, spacing_m=10.0)
    first = 3 * 10 * 8 + 3 * 64 * 8 + (2000 + 3) * eng._record_bytes(3)
    monkeypatch.setattr(mem, "available_bytes", lambda: first + 1000)
    with pytest.raises(SimulationError, match="recording 3 vehicles beyond t = .*needs.*sim.record_dt_s"):
        simulate(path, None, pos, psi, vehicle="kinematic",
                 config=SimConfig(t_max_s=1e9, dt_s=0.1, record_dt_s=0.1))


@pytest.mark.parametrize("config,needle", [
    ({"dt_s": 1e-9, "record_dt_s": 1e-9}, "dt_s must be >= 0.0001 s"),
    ({"dt_s": float("nan")}, "dt_s must be >= 0.0001 s"),
    ({"t_max_s": 1e300}, "more than the 1e\\+12 one run may take"),
])
def test_steps_out_of_bounds_fail_before_the_run(config, needle):
    from usvswarm.errors import SimulationError
    from usvswarm.sim.engine import SimConfig, simulate

    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [400.0, 0.0]]))
    pos, psi = initial_formation(path, 3, Formation.LINE_ABREAST, spacing_m=10.0)
    with pytest.raises(SimulationError, match=needle):
        simulate(path, None, pos, psi, vehicle="kinematic", config=SimConfig(**config))


def test_formation_is_an_enum_and_strings_convert_once():
    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [100.0, 0.0]]))
    a = initial_formation(path, 4, Formation.COLUMN)[0]
    b = initial_formation(path, 4, "column")[0]
    assert np.array_equal(a, b)
    from usvswarm.errors import SimulationError

    with pytest.raises(SimulationError, match="line-abreast, column, grid"):
        initial_formation(path, 4, "wedge")
