"""Kernels of usvswarm.sensing and vehicles.reference: analytic and property checks."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usvswarm.errors import ScenarioError
from usvswarm.params.reference import (
    RF_ACCEL,
    RF_LEAD,
    RF_OMEGA,
    RF_RATE,
    RF_SPEED_ACCEL,
    RF_ZETA,
    ReferenceParams,
)
from usvswarm.params.sensing import (
    BarrierParams,
    SensingParams,
    pair_floor_m,
    pair_sigma_m,
    typical_age_s,
)
from usvswarm.sensing import barrier, comm, neighbours, rng, stage
from usvswarm.vehicles.reference import reference_state, shape_references


def test_counter_rng_is_deterministic_and_uniform():
    u = np.array([rng.uniform(7, 1, i, 3) for i in range(20000)])
    assert np.array_equal(u, [rng.uniform(7, 1, i, 3) for i in range(20000)])
    assert 0.0 <= u.min() and u.max() < 1.0
    assert abs(u.mean() - 0.5) < 0.01 and abs(u.var() - 1 / 12) < 0.005
    assert rng.uniform(8, 1, 0, 3) != rng.uniform(7, 1, 0, 3)
    z = np.array([rng.normal2(3, 2, i, 0) for i in range(20000)])
    assert abs(z.mean()) < 0.03 and abs(z.std() - 1.0) < 0.03
    assert abs(np.corrcoef(z[:, 0], z[:, 1])[0, 1]) < 0.03


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 60), st.floats(1.0, 40.0), st.integers(0, 2**31))
def test_csr_within_equals_brute_force(n, radius, seed):
    g = np.random.default_rng(seed)
    pos = g.uniform(0, 100, (n, 2))
    if n > 3:
        pos[1] = pos[0]  # coincident pair
    off, idx = neighbours.csr_within(pos, radius)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    for i in range(n):
        want = [j for j in range(n) if j != i and d[i, j] <= radius]
        assert list(idx[off[i]:off[i + 1]]) == want


def _swarm(n=3):
    pos = np.array([[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]])[:n]
    vel = np.zeros((n, 2))
    return pos, vel, np.ones(n, bool)


def test_comm_latency_and_ages():
    pos, vel, act = _swarm()
    period = 1.0
    ring, count, nxt = comm.comm_state(3, period, 5, pos, vel, act)
    off, idx = neighbours.csr_within(pos, 50.0)
    sp = SensingParams(broadcast_hz=1.0, latency_s=0.3).as_array()
    out = [np.zeros((idx.size, 2)), np.zeros((idx.size, 2)), np.zeros(idx.size),
           np.zeros(idx.size, bool), np.zeros(idx.size, bool)]
    dt = 0.1
    ages = []
    for k in range(60):
        t = k * dt
        comm.broadcast(t, pos, vel, act, period, ring, count, nxt)
        comm.perceive(t, 5, pos, pos, vel, act, off, idx, sp, ring, count, *out)
        assert out[3].all()  # message 0 predates t = 0
        ages.append(out[2].copy())
    ages = np.array(ages)
    assert ages.max() <= period + 0.3 + dt + 1e-9
    assert ages.min() >= 0.3 - 1e-9 or ages.min() >= 0.0
    assert (ages >= 0.3 - 1e-9).all()  # nothing newer than the latency


def test_comm_loss_rate_matches_probability():
    n = 2
    pos = np.array([[0.0, 0.0], [5.0, 0.0]])
    vel = np.zeros((n, 2))
    act = np.ones(n, bool)
    ring, count, nxt = comm.comm_state(n, 0.1, 11, pos, vel, act)
    lost = 0
    total = 0
    for k in range(1, 4000):
        t = k * 0.1
        comm.broadcast(t, pos, vel, act, 0.1, ring, count, nxt)
        slot = comm.heard(0, 1, t, 11, ring, count, 0.0, 0.3)
        total += 1
        lost += ring[1, slot, comm.R_T] < t - 1e-9
    assert abs(lost / total - 0.3) < 0.03


def test_dead_reckoning_extrapolates_by_age():
    pos = np.array([[0.0, 0.0], [10.0, 0.0]])
    vel = np.array([[0.0, 0.0], [1.0, 0.0]])
    act = np.ones(2, bool)
    ring, count, nxt = comm.comm_state(2, 10.0, 1, pos, vel, act)
    off, idx = neighbours.csr_within(pos, 50.0)
    out = [np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2), np.zeros(2, bool), np.zeros(2, bool)]
    for dr in (True, False):
        sp = SensingParams(broadcast_hz=0.1, dead_reckoning=dr).as_array()
        t = 0.0  # no broadcast yet this period for sender 1 unless its phase is 0
        comm.perceive(t, 1, pos, pos, vel, act, off, idx, sp, ring, count, *out)
        e = 0  # i = 0 sees j = 1
        age = out[2][e]
        assert age > 0
        assert out[0][e, 0] == pytest.approx(10.0 + (age if dr else 0.0))


def test_relative_sensor_cancels_gnss_error_of_the_pair():
    true = np.array([[0.0, 0.0], [8.0, 0.0]])
    err = np.array([[1.5, -0.5], [-2.0, 1.0]])
    meas = true + err
    vel = np.zeros((2, 2))
    act = np.ones(2, bool)
    off, idx = neighbours.csr_within(true, 50.0)
    sp = SensingParams(gnss_noise_m=1.0, relative=True, relative_range_noise_m=1e-9,
                       relative_bearing_noise_deg=0.0).as_array()
    out = [np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2), np.zeros(2, bool), np.zeros(2, bool)]
    ring = np.zeros((2, comm.RING, 6))
    comm.perceive(0.0, 1, true, meas, vel, act, off, idx, sp, ring, np.ones(2, np.int64), *out)
    # perceived spacing = true spacing despite 1.5-2 m GNSS errors
    assert out[0][0] - meas[0] == pytest.approx(true[1] - true[0], abs=1e-6)


def _filter(pos, vel, vref, bp, ug=(0.0, 0.0), act=None, age=None):
    n = pos.shape[0]
    act = np.ones(n, bool) if act is None else act
    off, idx = neighbours.csr_within(pos, 100.0)
    p_pos = pos[idx]
    p_vel = vel[idx]
    p_age = np.zeros(idx.size) if age is None else np.full(idx.size, age)
    p_ok = np.ones(idx.size, bool)
    p_act = act[idx]
    cn = np.zeros((idx.size, 4))
    corr = np.zeros((idx.size, 2))
    out = vref.copy()
    for i in range(n):
        barrier.constraints(i, off[i], off[i + 1], pos, vel, idx, p_pos, p_vel, p_age, p_ok,
                            p_act, ug[0], ug[1], True, bp, cn)
        out[i] = barrier.project(vref[i, 0], vref[i, 1], off[i], off[i + 1], cn, corr,
                                 int(bp[barrier.BR_ITER]))[:2]
    return out, cn


def test_barrier_leaves_a_safe_reference_alone():
    pos = np.array([[0.0, 0.0], [12.0, 0.0]])
    vel = np.zeros((2, 2))
    vref = np.array([[1.0, 0.2], [1.0, -0.1]])
    out, _ = _filter(pos, vel, vref, BarrierParams().as_array(0.0))
    assert np.array_equal(out, vref)


def test_barrier_projects_a_closing_pair_minimally():
    pos = np.array([[0.0, 0.0], [3.0, 0.0]])
    vel = np.array([[0.5, 0.0], [-0.5, 0.0]])
    vref = vel.copy()
    bp = BarrierParams(lag_s=0.0).as_array(0.0)
    out, cn = _filter(pos, vel, vref, bp)
    # one constraint per vehicle, active: result on its boundary, moved along n only
    for i in range(2):
        e = i
        nx, ny, b = cn[e, :3]
        assert out[i] @ [nx, ny] == pytest.approx(b, abs=1e-9)
        dv = out[i] - vref[i]
        assert abs(dv[0] * ny - dv[1] * nx) < 1e-9  # moved along the normal
    # symmetric pair: both open the gap
    assert out[0, 0] < vref[0, 0] and out[1, 0] > vref[1, 0]


def test_barrier_dykstra_is_the_projection_on_two_half_planes():
    # vehicle 0 between two neighbours closing in: the QP solution by brute force
    pos = np.array([[0.0, 0.0], [2.5, 0.0], [0.0, 2.5]])
    vel = np.zeros((3, 2))
    vref = np.array([[1.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    bp = BarrierParams(lag_s=0.0, iterations=50).as_array(0.0)
    out, cn = _filter(pos, vel, vref, bp)
    rows = cn[:2]
    g = np.stack(np.meshgrid(np.linspace(-2, 2, 801), np.linspace(-2, 2, 801)), -1).reshape(-1, 2)
    feas = (g @ rows[:, :2].T >= rows[:, 2] - 1e-12).all(axis=1)
    best = g[feas][np.argmin(np.linalg.norm(g[feas] - vref[0], axis=1))]
    assert np.linalg.norm(out[0] - best) < 0.01


def _dykstra_all_passes(v, rows, iterations, on=None):
    """Dykstra's cyclic projection over the rows that are ``on``, every pass run and every
    row visited (plain Python floats: IEEE doubles)."""
    on = [True] * len(rows) if on is None else on
    vx, vy = float(v[0]), float(v[1])
    if all(nx * vx + ny * vy >= b for (nx, ny, b), o in zip(rows, on) if o):
        return vx, vy
    corr = [[0.0, 0.0] for _ in rows]
    for _ in range(iterations):
        for e, (nx, ny, b) in enumerate(rows):
            if not on[e]:
                continue
            yx, yy = vx + corr[e][0], vy + corr[e][1]
            s = nx * yx + ny * yy - b
            px, py = (yx - s * nx, yy - s * ny) if s < 0.0 else (yx, yy)
            corr[e] = [yx - px, yy - py]
            vx, vy = px, py
    return _least_violation_fallback(v, (vx, vy), rows, on)


def _violation2(v, rows, on):
    s = 0.0
    for (nx, ny, b), o in zip(rows, on):
        g = b - (nx * v[0] + ny * v[1])
        if o and g > 0.0:
            s += g * g
    return s


def _least_violation_fallback(v0, v, rows, on):
    """project()'s last step: past barrier.INFEASIBLE_TOL2, the averaged projections from
    the reference, if they break the half-planes less."""
    if _violation2(v, rows, on) <= barrier.INFEASIBLE_TOL2:
        return v
    lx, ly = float(v0[0]), float(v0[1])
    for _ in range(barrier.LS_ITER):
        gx = gy = 0.0
        m = 0
        for (nx, ny, b), o in zip(rows, on):
            g = b - (nx * lx + ny * ly)
            if o and g > 0.0:
                gx += g * nx
                gy += g * ny
                m += 1
        if m == 0:
            break
        lx += gx / m
        ly += gy / m
    return (lx, ly) if _violation2((lx, ly), rows, on) < _violation2(v, rows, on) else v


def test_projection_of_half_planes_with_no_common_point_breaks_them_least():
    # hemmed in on four sides, each asking 0.5 m/s away: no v meets all four; the cyclic
    # projection ends on the last one it visited, the fallback keeps to the middle
    rows = [(1.0, 0.0, 0.5), (-1.0, 0.0, 0.5), (0.0, 1.0, 0.5), (0.0, -1.0, 0.5)]
    cn = np.array([[nx, ny, b, 1.0] for nx, ny, b in rows])
    vx, vy, changed = barrier.project(0.3, 0.1, 0, 4, cn, np.zeros((4, 2)), 8)
    assert changed and abs(vx) < 1e-6 and abs(vy) < 1e-6
    # a feasible set is still projected on exactly (the fallback never acts)
    rows = [(1.0, 0.0, 0.5), (0.0, 1.0, 0.5)]
    cn = np.array([[nx, ny, b, 1.0] for nx, ny, b in rows])
    assert barrier.project(0.0, 0.0, 0, 2, cn, np.zeros((2, 2)), 8)[:2] == (0.5, 0.5)


@settings(max_examples=120, deadline=None)
@given(angles=st.lists(st.floats(-math.pi, math.pi), min_size=1, max_size=20),
       offsets=st.lists(st.floats(-1.0, 3.0), min_size=20, max_size=20),
       on=st.lists(st.booleans(), min_size=20, max_size=20),
       v=st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0)),
       iterations=st.integers(1, 30))
def test_dykstra_stops_early_only_at_a_fixed_point(angles, offsets, on, v, iterations):
    """project() leaves out passes only once a pass changed nothing, and within a pass the
    half-planes that hold with no correction (nothing to do): its result is that of every
    pass run over every half-plane, bit for bit (one to twenty half-planes, most of them
    slack, some off, as a filter's candidates are)."""
    on = on[:len(angles)]
    on[0] = True
    rows = [(math.cos(a), math.sin(a), b) for a, b in zip(angles, offsets)]
    cn = np.array([[nx, ny, b, float(o)] for (nx, ny, b), o in zip(rows, on)])
    corr = np.zeros((len(rows), 2))
    got = barrier.project(v[0], v[1], 0, len(rows), cn, corr, iterations)[:2]
    assert got == _dykstra_all_passes(v, rows, iterations, on)


def test_barrier_takes_all_the_responsibility_against_a_lost_vehicle():
    # a lost neighbour drifting at 0.4 m/s towards vehicle 0 does not do its half: 0 must
    # keep the whole pair's closing rate at gain h (here 0.5 m/s), so it backs off
    pos = np.array([[0.0, 0.0], [3.0, 0.0]])
    vel = np.array([[0.0, 0.0], [-0.4, 0.0]])
    vref = np.array([[1.0, 0.0], [0.0, 0.0]])
    bp = BarrierParams(lag_s=0.0).as_array(0.0)
    shared, _ = _filter(pos, vel, vref, bp)
    alone, _ = _filter(pos, vel, vref, bp, act=np.array([True, False]))
    assert shared[0, 0] == pytest.approx(0.25)  # n . v >= n . u^g - gain h / 2
    assert alone[0, 0] == pytest.approx(0.1)  # n . (v - v_j) >= -gain h
    assert alone[0, 0] - vel[1, 0] == pytest.approx(0.5)


def test_margin_grows_with_uncertainty_and_age():
    pos = np.array([[0.0, 0.0], [8.0, 0.0]])
    vel = np.zeros((2, 2))
    vref = np.array([[1.0, 0.0], [0.0, 0.0]])
    free, _ = _filter(pos, vel, vref, BarrierParams(lag_s=0.0).as_array(0.0))
    noisy, _ = _filter(pos, vel, vref, BarrierParams(lag_s=0.0).as_array(2.0))
    old, _ = _filter(pos, vel, vref, BarrierParams(lag_s=0.0).as_array(0.0), age=20.0)
    assert free[0, 0] == 1.0
    assert noisy[0, 0] < 1.0 and old[0, 0] < 1.0


def test_recovery_caps_the_separation_demanded_inside_the_margin():
    # 4 m apart with a 2 + 5 x 2 = 12 m margin (h = -8): uncapped, each vehicle would have
    # to open the gap at gain |h| / 2 = 2 m/s; capped, at recovery_mps relative to u^g
    pos = np.array([[0.0, 0.0], [4.0, 0.0]])
    vel = np.zeros((2, 2))
    vref = np.array([[1.0, 0.0], [1.0, 0.0]])
    ug = (1.0, 0.0)
    for rec in (0.3, 0.5, 1.5):
        out, cn = _filter(pos, vel, vref, BarrierParams(lag_s=0.0, recovery_mps=rec).as_array(2.0),
                          ug=ug)
        assert cn[0, 2] == pytest.approx(-1.0 + rec)  # n = (-1, 0): n . u^g + recovery
        assert out[0, 0] == pytest.approx(1.0 - rec) and out[1, 0] == pytest.approx(1.0 + rec)
    # a larger cap than gain |h| / 2 changes nothing: the uncapped constraint
    big, cn = _filter(pos, vel, vref, BarrierParams(lag_s=0.0, recovery_mps=50.0).as_array(2.0),
                      ug=ug)
    assert big[0, 0] == pytest.approx(1.0 - 0.25 * 8.0)
    # outside the margin (h >= 0) the cap never binds
    far = np.array([[0.0, 0.0], [3.0, 0.0]])
    a, _ = _filter(far, np.array([[0.5, 0.0], [-0.5, 0.0]]), vref * 0.5,
                   BarrierParams(lag_s=0.0, recovery_mps=1e-3).as_array(0.0))
    b, _ = _filter(far, np.array([[0.5, 0.0], [-0.5, 0.0]]), vref * 0.5,
                   BarrierParams(lag_s=0.0, recovery_mps=100.0).as_array(0.0))
    assert np.array_equal(a, b)


def test_held_states_count_the_neighbours_speed_and_its_uncertainty():
    # held (not dead-reckoned) for 4 s, a neighbour moving at 1 m/s may be 4 (1 + dv) m
    # from where it was heard: the margin of a pair 7.5 m apart (2 + 4 x 1.5 = 8 m) binds
    pos = np.array([[0.0, 0.0], [7.5, 0.0]])
    vel = np.array([[0.0, 0.0], [1.0, 0.0]])
    bp = BarrierParams(lag_s=0.0, velocity_uncertainty_mps=0.5).as_array(0.0)
    n = 2
    off, idx = neighbours.csr_within(pos, 100.0)
    cn = np.zeros((idx.size, 4))
    args = (pos, vel, idx, pos[idx], vel[idx], np.full(idx.size, 4.0), np.ones(idx.size, bool),
            np.ones(idx.size, bool), 1.0, 0.0)
    for dr, margin in ((True, 2.0 + 4.0 * 0.5), (False, 2.0 + 4.0 * 1.5)):
        for i in range(n):
            barrier.constraints(i, off[i], off[i + 1], *args[:8], args[8], args[9], dr, bp, cn)
        # vehicle 0's half-plane: n = (-1, 0), b = n . u^g - gain (d - margin) / 2
        assert cn[0, 2] == pytest.approx(-1.0 + min(-0.25 * (7.5 - margin), 0.5))


def test_pair_floor_is_two_eta_with_ideal_sensing_and_the_margin_otherwise():
    bp = BarrierParams()
    ideal = SensingParams()
    assert typical_age_s(ideal) == 0.0
    assert pair_floor_m(ideal, bp, 6.0, 1.0, 60.0) == 6.0
    gnss = SensingParams(gnss_noise_m=1.0)
    assert pair_floor_m(gnss, bp, 6.0, 1.0, 60.0) == pytest.approx(2.0 + 5.0 * math.sqrt(2))
    radio = SensingParams(broadcast_hz=2.0, latency_s=0.5, packet_loss=0.2)
    age = 0.5 + 0.5 / 0.8
    assert typical_age_s(radio) == pytest.approx(age)
    assert pair_floor_m(radio, bp, 1.0, 1.0, 60.0) == pytest.approx(2.0 + age * 0.5)
    held = SensingParams(broadcast_hz=2.0, latency_s=0.5, packet_loss=0.2, dead_reckoning=False)
    assert pair_floor_m(held, bp, 1.0, 1.2, 60.0) == pytest.approx(2.0 + age * 1.7)
    # the relative sensor measures the current geometry: no age, its own range error
    rel = SensingParams(broadcast_hz=0.5, relative=True, relative_range_noise_m=0.1)
    assert pair_floor_m(rel, bp, 1.0, 1.0, 60.0) == pytest.approx(2.5)
    # never past the visibility range (nor below 2 eta)
    assert pair_floor_m(SensingParams(gnss_noise_m=50.0), bp, 6.0, 1.0, 60.0) == 60.0
    assert pair_floor_m(SensingParams(gnss_noise_m=50.0), bp, 6.0, 1.0, 3.0) == 6.0


def test_pair_sigma():
    assert pair_sigma_m(SensingParams(gnss_noise_m=1.0)) == pytest.approx(math.sqrt(2))
    assert pair_sigma_m(SensingParams(gnss_noise_m=1.0, relative=True,
                                      relative_range_noise_m=0.1)) == pytest.approx(0.1)


@pytest.mark.parametrize("kw", [dict(packet_loss=1.0), dict(latency_s=0.5),
                                dict(broadcast_hz=-1.0), dict(relative_rate_hz=0.0),
                                dict(relative="yes")])
def test_sensing_params_reject_bad_values(kw):
    with pytest.raises(ScenarioError):
        SensingParams(**kw)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-math.pi, math.pi), min_size=50, max_size=300), st.integers(0, 99))
def test_shaped_heading_rate_and_speed_accel_are_bounded(raw, seed):
    rp = ReferenceParams().as_array(0.25)
    dt = 0.1
    state = reference_state([0.0], [0.5])
    g = np.random.default_rng(seed)
    prev_h, prev_u = 0.0, 0.5
    for h in raw:
        sref = np.array([g.uniform(0.2, 1.5)])
        href = np.array([h])
        shape_references(sref, href, np.ones(1, bool), state, dt, rp, np.empty(0))
        dh = (href[0] - prev_h + math.pi) % (2 * math.pi) - math.pi
        assert abs(dh) <= 0.8 * 0.25 * dt + 1e-12
        assert abs(sref[0] - prev_u) <= 0.2 * dt + 1e-12
        prev_h, prev_u = href[0], sref[0]


def test_shaped_heading_converges_to_a_constant_reference():
    rp = ReferenceParams().as_array(0.25)
    state = reference_state([0.0], [1.0])
    for _ in range(600):
        sref = np.array([1.0])
        href = np.array([2.0])
        shape_references(sref, href, np.ones(1, bool), state, 0.1, rp, np.empty(0))
    assert href[0] == pytest.approx(2.0, abs=1e-3)


def _shape_reference(sref, href, active, state, dt, rp, cmd):
    """The shaping step written plainly (Python's float %): what the vectorised kernel must
    give to the bit."""
    omega, zeta, rate, acc = rp[RF_OMEGA], rp[RF_ZETA], rp[RF_RATE], rp[RF_ACCEL]
    lim = rp[RF_SPEED_ACCEL] * dt

    def wrap(a):
        return a if -math.pi <= a < math.pi else (a + math.pi) % (2 * math.pi) - math.pi

    for i in range(sref.size):
        if active[i]:
            a = omega * omega * wrap(href[i] - state[0, i]) - 2.0 * zeta * omega * state[1, i]
            a = min(max(a, -acc), acc)
            r = min(max(state[1, i] + a * dt, -rate), rate)
            p = wrap(state[0, i] + r * dt)
            u = state[2, i] + min(max(sref[i] - state[2, i], -lim), lim)
            state[:, i] = p, r, u
            href[i], sref[i] = p, u
        else:
            state[:, i] = href[i], 0.0, sref[i]
        cmd[i] = href[i] + rp[RF_LEAD] * state[1, i]


angles = st.one_of(st.floats(-4 * math.pi, 4 * math.pi), st.sampled_from(
    [-math.pi, math.pi, -3 * math.pi, 3 * math.pi, np.nextafter(math.pi, 0), 2 * math.pi,
     -2 * math.pi, 1e6, -1e6, math.inf, -math.inf, math.nan]))


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(angles, angles, st.floats(-0.5, 0.5), st.booleans()), min_size=1,
                max_size=40), st.integers(0, 99))
def test_shaping_kernel_matches_the_plain_step_to_the_bit(rows, seed):
    """The branch-free shaping loop (one-period wrap, a second pass for angles beyond one
    period, lost vehicles) gives the plain step's numbers to the bit."""
    g = np.random.default_rng(seed)
    n = len(rows)
    href = np.array([r[0] for r in rows])
    state = np.array([[r[1] for r in rows], [r[2] for r in rows], g.uniform(0.2, 1.5, n)])
    act = np.array([r[3] for r in rows])
    sref = g.uniform(0.2, 1.5, n)
    rp = ReferenceParams().as_array(0.25, 0.7)
    want = [a.copy() for a in (sref, href, state)] + [np.empty(n)]
    with np.errstate(invalid="ignore"):  # inf - inf, inf % 2 pi: NaN in both
        _shape_reference(want[0], want[1], act, want[2], 0.1, rp, want[3])
    got = [a.copy() for a in (sref, href, state)] + [np.empty(n)]
    shape_references(got[0], got[1], act, got[2], 0.1, rp, got[3])
    for w, h in zip(want, got):
        np.testing.assert_array_equal(h, w)


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 30), st.integers(0, 2**31), st.booleans(), st.floats(0.0, 3.0))
def test_barrier_screen_never_clears_a_broken_half_plane(n, seed, ideal, lag):
    """violated() (the vectorised screen) is True whenever some half-plane of constraints()
    is broken (what project() tests first), and False unless one is within rounding of
    broken, with ideal sensing and with perceived (aged, lost) neighbours. The screen tests
    the half-planes without the recovery cap (the largest recovery_mps), which imply the
    capped ones: it is exact for those, conservative for pairs inside their margin."""
    g = np.random.default_rng(seed)
    pos = g.uniform(0, 25, (n, 2))
    vel = g.normal(0, 0.7, (n, 2))
    act = g.uniform(size=n) > 0.2
    bp = BarrierParams(lag_s=lag).as_array(0.3)
    uncapped = BarrierParams(lag_s=lag, recovery_mps=100.0).as_array(0.3)
    off, idx = neighbours.csr_within(pos, 30.0)
    p_pos = pos[idx] + g.normal(0, 0.3, (idx.size, 2))
    p_vel = vel[idx]
    p_age = g.uniform(0, 2, idx.size)
    p_ok = g.uniform(size=idx.size) > 0.1
    p_act = act[idx]
    if ideal:  # each candidate where it measures itself, heard now
        stage.fill_direct(pos, vel, act, idx, p_pos, p_vel, p_age, p_ok, p_act)
        assert p_ok.all() and not p_age.any() and np.array_equal(p_pos, pos[idx])
    cn = np.zeros((idx.size, 4))
    ug = g.normal(0, 1, 2)
    for i in range(n):
        v = g.normal(0, 1, 2)
        lo, hi = off[i], off[i + 1]
        barrier.constraints(i, lo, hi, pos, vel, idx, p_pos, p_vel, p_age, p_ok, p_act, ug[0],
                            ug[1], True, bp, cn)
        rows = cn[lo:hi][cn[lo:hi, 3] != 0]
        slack = rows[:, :2] @ v - rows[:, 2]  # < 0: broken
        barrier.constraints(i, lo, hi, pos, vel, idx, p_pos, p_vel, p_age, p_ok, p_act, ug[0],
                            ug[1], True, uncapped, cn)
        rows = cn[lo:hi][cn[lo:hi, 3] != 0]
        slack_u = rows[:, :2] @ v - rows[:, 2]
        assert np.all(slack_u <= slack + 1e-12)  # the uncapped half-planes imply the capped
        got = barrier.violated(i, v[0], v[1], lo, hi, pos, vel, p_pos, p_vel, p_age, p_ok, p_act,
                               ug[0], ug[1], True, bp)
        assert got == barrier.violated(i, v[0], v[1], lo, hi, pos, vel, p_pos, p_vel, p_age,
                                       p_ok, p_act, ug[0], ug[1], True, uncapped)
        if np.any(slack < 0):
            assert got
        elif not got:
            continue
        else:
            assert slack_u.min() < 1e-6


def _slack_bound_steps(n, seed, accel, jitter, lost, spacing_m, lattice=False, predict_s=0.0,
                       flip=0.0, sprint=0.0):
    """Screens of the filter over 40 steps on the guidance's Verlet list (rebuilt as the
    engine does, on the positions predicted ``predict_s`` ahead, and once more at step 25,
    where a fraction ``flip`` of the vehicles is lost or found again), with the slack bounds
    kept and without: asserts that both give the same references, to the bit, and that a
    skipped step index makes it screen every active slot again. ``sprint`` (m/s^2): vehicle
    0 accelerates at that rate towards the vehicle nearest to it, the others as ``accel``.
    Returns (screens kept, screens without, near-only screens, screens at step 25, which
    vehicles the filter changed at some step)."""
    from usvswarm.guidance.verlet import (
        I_BUILDS,
        I_NF,
        neighbour_state,
        verlet_build,
        verlet_is_valid,
    )
    from usvswarm.params.guidance import SwarmParams

    g = np.random.default_rng(seed)
    dt = 0.1
    side = spacing_m * math.sqrt(n)
    if lattice:  # rows of spacing_m, each position within 1 m of its node
        cols = math.ceil(math.sqrt(n))
        meas = spacing_m * np.stack([np.arange(n) % cols, np.arange(n) // cols], 1).astype(float)
        meas += g.uniform(-1.0, 1.0, (n, 2))
    else:
        meas = g.uniform(0, side, (n, 2))
    vel = g.normal(0, 0.1, (n, 2)) + [0.8, 0.1]
    act = g.uniform(size=n) >= lost
    sw = SwarmParams(visibility_m=20.0).as_array()
    bp = BarrierParams().as_array(0.0)
    nb = neighbour_state(n, 16)
    ug = np.array([0.8, 0.1])
    cur = np.array([[0.0, 0.0]])
    kept_ws = stage.workspace(n)
    screened = [0, 0]
    near = 0  # slots screened on their near candidates only (kept bounds)
    at_build = 0
    ever = np.zeros(n, bool)
    target = np.argsort(np.hypot(*(meas - meas[0]).T))[1]
    for step in range(40):
        gpos = meas + predict_s * vel
        if step == 25:
            act = act ^ (g.uniform(size=n) < flip)
        if step == 25 or not verlet_is_valid(gpos, act, sw, nb):
            nb = verlet_build(gpos, act, sw, nb)
        cover = stage.slots_reach(meas, vel, 20.0, predict_s)
        assert stage.slots_cover(cover, bp)
        k = step + 3 if step >= 30 else step  # a gap in the steps: nothing kept may be used
        v = ug + g.normal(0, jitter, (n, 2))
        sref = np.hypot(v[:, 0], v[:, 1])
        href = np.arctan2(v[:, 1], v[:, 0])
        out = []
        for j, ws in enumerate((kept_ws, stage.workspace(n))):
            s, h, acted = sref.copy(), href.copy(), np.zeros(n, bool)
            c, c_near = stage.barrier_stage_slots(meas, vel, act, ug[0], ug[1], cur, False, nb[2],
                                                  nb[3], nb[4], nb[5], nb[6], nb[9][I_NF],
                                                  nb[9][I_BUILDS], k, cover, bp, sw, s, h,
                                                  np.empty((2, 0)), acted, ws)
            screened[j] += c + c_near
            if j == 0:
                near += c_near
                at_build += (c + c_near) * (step == 25)
            out.append((s, h, acted))
            if step in (0, 30) or j == 1:
                assert c == int(act.sum()) and c_near == 0  # nothing kept: all screened in full
        assert np.array_equal(out[0][2], out[1][2])
        assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
        ever |= out[0][2]
        meas = meas + dt * vel
        vel = vel + g.normal(0, accel * dt, (n, 2))
        towards = meas[target] - meas[0]
        vel[0] += sprint * dt * towards / max(np.hypot(*towards), 1e-9)
    assert screened[0] <= screened[1]
    return screened[0], screened[1], near, at_build, ever


@settings(max_examples=20, deadline=None)
@given(st.integers(2, 150), st.integers(0, 2**31), st.floats(0.05, 0.5), st.floats(0.0, 0.3),
       st.sampled_from([0.0, 0.05]), st.floats(3.0, 12.0), st.sampled_from([0.0, 1.5]),
       st.sampled_from([0.0, 0.1]))
def test_slack_bounds_change_nothing(n, seed, accel, jitter, lost, spacing, predict, flip):
    """The filter with slack bounds kept across steps and carried over new Verlet lists
    changes the references exactly as one that screens every vehicle every step (close
    pairs, lost vehicles and vehicles lost or found at a new list, accelerations, lists on
    predicted positions)."""
    _slack_bound_steps(n, seed, accel, jitter, lost, spacing, predict_s=predict, flip=flip)


def test_slack_bounds_change_nothing_in_many_blocks():
    """The same over many blocks of slots, with a new list mid-way (the bounds carried)."""
    _slack_bound_steps(stage.SLOT_BLOCK * 3 + 5, 2, 0.2, 0.2, 0.05, 6.0, predict_s=1.5,
                       flip=0.1)


@pytest.mark.parametrize("seed", [8, 15, 24])
def test_a_vehicle_lost_at_a_new_list_is_screened_again(seed):
    """A neighbour lost at a new list takes its half-plane whole, which no carried bound
    (of shared half-planes) covers: the slots next to it are screened afresh (these seeds
    changed a reference when the bounds were carried there)."""
    _slack_bound_steps(100, seed, 0.2, 0.2, 0.05, 4.0, flip=0.1)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_slack_bounds_fall_with_a_sprinting_neighbour(seed):
    """One vehicle of a calm lattice accelerating hard at a neighbour (whose own spread
    stays small, as the swarm's mean does): the neighbour's bounds fall with the sprinter's
    spread too, so the neighbour is screened and filtered in time, as when every slot is
    screened every step."""
    _, _, _, _, ever = _slack_bound_steps(64, seed, 0.02, 0.02, 0.0, 6.0, lattice=True,
                                          sprint=2.0)
    assert ever.sum() >= 2  # the sprinter and the one it heads for


def test_slack_bounds_save_screens():
    """A swarm at about the paper's spacing, moving smoothly along its references, is
    screened far less often with the bounds kept: 2 of the 40 steps screen every slot (no
    bounds yet, a gap), and few slots are screened in the others, a new list's step too."""
    kept, every, _, at_build, _ = _slack_bound_steps(200, 1, 0.05, 0.05, 0.0, 9.0, lattice=True)
    assert kept < 0.08 * every
    assert at_build < 0.1 * 200


def test_near_screens_change_nothing():
    """A closer lattice with more jitter, where bounds run out: most slots past their bound
    are screened on their near candidates only, with the same references to the bit
    (asserted step by step), and fewer are screened in full (2 steps screen every slot)."""
    kept, every, near, _, _ = _slack_bound_steps(200, 1, 0.2, 0.2, 0.0, 6.0, lattice=True)
    full_later = kept - near - 2 * 200
    assert near > full_later > 0


@settings(max_examples=200, deadline=None)
@given(st.floats(0.0, 40.0), st.floats(0.0, 3.0), st.floats(0.0, 4.0), st.floats(0.05, 3.0),
       st.floats(0.01, 6.0), st.floats(1.0, 3.0), st.floats(-math.pi, math.pi),
       st.floats(0.0, 1.0), st.floats(-math.pi, math.pi))
def test_new_pair_bound_is_below_every_kappa(reach, w, lag, gain, base, stretch, a, frac, b):
    """K_new (the slack bound a pair new to a Verlet list gets) is below the kappa of every
    pair at least reach apart with a relative velocity of at most 2 W."""
    k_new = stage.new_pair_bound(reach, w, lag, gain, base)
    d = reach * stretch
    rx, ry = d * math.cos(a), d * math.sin(a)
    wx, wy = 2 * w * frac * math.cos(b), 2 * w * frac * math.sin(b)
    key = barrier._bound_key(rx, ry, wx, wy, lag, 0.5 * gain, base, 1.0 / base)
    if k_new * barrier.KEY_SCALE < barrier.KEY_CLAMP - 2:
        assert key + 1 >= math.floor(k_new * barrier.KEY_SCALE)


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 12), st.integers(0, 2**31), st.floats(0.0, 3.0), st.floats(0.05, 3.0),
       st.floats(0.01, 6.0), st.floats(0.0, 1.2), st.floats(-math.pi, math.pi))
def test_slot_screens_that_skip_by_key_count_as_the_half_planes_do(m, seed, lag, gain, base,
                                                                    frac, a):
    """The slot screens test the half-planes only when the reference is past the least
    kappa key of the candidates: the count they return is the brute-force count of
    _maybe_broken over the same candidates, for references drawn at and around that
    least kappa (where skipping would first go wrong), and none is broken when skipped."""
    g = np.random.default_rng(seed)
    slots = np.empty((m + 1, 4))
    slots[0] = [0.0, 0.0, *g.normal(0, 0.7, 2)]
    ang = g.uniform(-math.pi, math.pi, m)
    dist = g.uniform(0.5, 25.0, m)
    slots[1:, 0] = dist * np.cos(ang)
    slots[1:, 1] = dist * np.sin(ang)
    slots[1:, 2:] = g.normal(0, 0.7, (m, 2))
    ugx, ugy = g.normal(0, 0.7, 2)
    rng2 = g.uniform(4.0, 30.0) ** 2
    half, inv = 0.5 * gain, 1.0 / base
    keys = [barrier._slot_key(0.0, 0.0, slots[0, 2], slots[0, 3], q, slots, lag, half, base, inv)
            for q in range(1, m + 1)]
    kappa = max(min(keys) / barrier.KEY_SCALE, 0.0)
    vx = ugx + frac * kappa * math.cos(a)
    vy = ugy + frac * kappa * math.sin(a)
    brute = sum(barrier._slot_broken(0.0, 0.0, slots[0, 2], slots[0, 3], q, slots, vx, vy, ugx,
                                     ugy, rng2, lag, gain, base) for q in range(1, m + 1))
    if barrier._clear_by_key(vx, vy, ugx, ugy, min(keys)):
        assert brute == 0
    near = np.arange(1, m + 1, dtype=np.int32)[None, :]
    near = np.vstack([near, near])
    c, key = barrier.screen_slots_near(0, vx, vy, near, m, slots, ugx, ugy, rng2, lag, gain,
                                       base)
    assert (c, key) == (brute, min(keys))
    nbr = np.arange(1, m + 1, dtype=np.int64)
    c, key, _, _ = barrier.screen_slots_bound(0, vx, vy, 0, m, nbr, slots, ugx, ugy, rng2, lag,
                                              gain, base, np.int32(0))
    assert (c, key) == (brute, min(keys))


@settings(max_examples=25, deadline=None)
@given(st.integers(2, 120), st.integers(0, 2**31), st.floats(0.0, 2.0))
def test_barrier_on_the_verlet_list_equals_the_csr_list(n, seed, predict):
    """The filter over the guidance's Verlet list (ideal sensing, when slots_cover holds)
    changes exactly the references the filter over its own CSR list changes, to the bit,
    whether it makes the references' ground velocities itself or is given them (as the
    guidance gives them: from the vector, to rounding)."""
    _verlet_equals_csr(n, seed, predict)


@pytest.mark.parametrize("n", [stage.SLOT_BLOCK * 3 + 17, stage.SLOT_BLOCK * 8])
def test_barrier_on_the_verlet_list_in_many_blocks(n):
    """The same with many blocks of slots (the screen runs over blocks in a strided
    order): every block is screened, and vehicles in each are filtered."""
    acted, _ = _verlet_equals_csr(n, 3, 0.5)
    blocks = np.arange(n) // stage.SLOT_BLOCK
    assert np.unique(blocks[acted]).size == blocks.max() + 1


def test_barrier_on_the_verlet_list_past_the_work_space():
    """A swarm so dense that slots have more candidates than the work space's filter
    scratch holds (``FILTER_CAP``) is filtered as the CSR list filters it (with scratch of
    its own), and the same work space then serves a sparse swarm again."""
    n = stage.SLOT_BLOCK + 40
    ws = stage.workspace(n)
    acted, most = _verlet_equals_csr(n, 5, 0.0, spacing_m=2.0, ws=ws)
    assert most > stage.FILTER_CAP and acted.any()
    acted, most = _verlet_equals_csr(n, 6, 0.0, ws=ws)
    assert most <= stage.FILTER_CAP and acted.any()


@pytest.mark.parametrize("nblk", [*range(1, 40), 64, 257, 1000, 4097])
def test_block_stride_visits_every_block_once(nblk):
    """Block (j stride) mod nblk over j < nblk is each block exactly once."""
    s = stage.block_stride(nblk)
    assert sorted((j * s) % nblk for j in range(nblk)) == list(range(nblk))


def _verlet_equals_csr(n, seed, predict, spacing_m=6.0, ws=None):
    """Asserts :func:`test_barrier_on_the_verlet_list_equals_the_csr_list` for one swarm
    (about ``spacing_m`` apart; ``ws``: the slot filter's work space, a fresh one if None);
    returns which vehicles the filter changed (all False if slots_cover fails) and the most
    candidates a slot has."""
    from usvswarm.guidance.verlet import I_BUILDS, I_NF, neighbour_state, verlet_build
    from usvswarm.params.guidance import SwarmParams

    g = np.random.default_rng(seed)
    side = spacing_m * math.sqrt(n)
    meas = g.uniform(0, side, (n, 2))
    vel = g.normal(0, 0.15, (n, 2)) + [0.8, 0.1]
    act = g.uniform(size=n) > 0.1
    sw = SwarmParams(visibility_m=20.0).as_array()
    bp = BarrierParams(range_m=12.0).as_array(0.0)
    gpos = meas + predict * vel
    nb = verlet_build(gpos, act, sw, neighbour_state(n, 16))
    most = int(np.max(nb[5][: nb[9][I_NF]] - nb[3][: nb[9][I_NF]]))
    if not stage.slots_cover(stage.slots_reach(meas, vel, 20.0, predict), bp):
        return np.zeros(n, bool), most
    sref = g.uniform(0.2, 1.5, n)
    href = g.uniform(-math.pi, math.pi, n)
    cur = np.array([[0.1, -0.05]])
    given = np.vstack([sref * np.cos(href), sref * np.sin(href)]) + cur.T
    out = []
    for slots in (True, "given", False):
        s, h, acted = sref.copy(), href.copy(), np.zeros(n, bool)
        if slots:
            rv = given if slots == "given" else np.empty((2, 0))
            stage.barrier_stage_slots(meas, vel, act, 0.8, 0.1, cur, True, nb[2], nb[3], nb[4],
                                      nb[5], nb[6], nb[9][I_NF], nb[9][I_BUILDS], 0,
                                      stage.slots_reach(meas, vel, 20.0, predict), bp, sw, s, h, rv,
                                      acted, stage.workspace(n) if ws is None else ws)
        else:
            off, idx = neighbours.csr_within(meas, 15.0)
            k = idx.size
            p = (np.empty((k, 2)), np.empty((k, 2)), np.empty(k), np.empty(k, bool),
                 np.empty(k, bool))
            stage.fill_direct(meas, vel, act, idx, *p)
            stage.barrier_stage(meas, vel, act, 0.8, 0.1, cur, True, off, idx, *p,
                                SensingParams().as_array(), bp, sw, np.empty((k, 4)),
                                np.empty((k, 2)), s, h, acted)
        out.append((s, h, acted))
    for o in out[1:]:
        assert np.array_equal(out[0][2], o[2])
        assert np.array_equal(out[0][0], o[0]) and np.array_equal(out[0][1], o[1])
    return out[0][2], most
