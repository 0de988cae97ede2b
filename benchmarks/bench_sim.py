"""Simulated seconds per wall-clock second of the whole online layer, N = 3, 30, 300.

Compares the compiled engine (``usvswarm.sim.engine.simulate``: one numba loop over time)
with a plain-numpy step loop of the same equations (VT guidance, all-pairs saturated
aggregation, kinematic vehicles) measured in the same run. Then the wall time of one whole
simulation step at large N, on one thread and on all numba threads (the engine threads its
per-vehicle loops from ``THREADED_MIN_N`` vehicles), with the neighbour search the engine
picks by default (``auto``: the Verlet list kept across steps) and with the cell list
rebuilt every step, measured in the same run; ``vehicles`` is the vehicle kernel alone
(``vehicle_step``, same swarm), the floor under the whole step. One-thread times are the
process CPU time (``time.process_time``: a machine shared with other jobs inflates the
wall clock, much less the CPU time of this process); threaded times are wall-clock. Last,
the cost of the safety mechanism (issue 10 item 6): the whole step with the barrier filter
against the paper's law on the same references (raw, and shaped), and the scenario default
(barrier + shaping) against the paper's law with raw references, measured in the same run,
in interleaved repeats whose median ratio is the figure (target: at most +25 % at
N = 16384), with its quartiles beside it.

    python benchmarks/bench_sim.py [--sizes 3,30,300] [--t-max 600] [--model otter]
    NUMBA_NUM_THREADS=2 python benchmarks/bench_sim.py --sizes 3 --step-sizes 16384
"""

from __future__ import annotations

import os

# one BLAS thread: OpenBLAS's pool spins on the other cores after each call (a simulation's
# set-up makes one), which the one-thread CPU times would count; set before numpy loads
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import math
import time

import numba
import numpy as np

from usvswarm.guidance.swarm import SwarmParams
from usvswarm.guidance.virtual_target import VirtualTargetParams
from usvswarm.maps.grid import GridMap
from usvswarm.params.reference import ReferenceParams
from usvswarm.params.sensing import BarrierParams
from usvswarm.planning.paths import SplinePath
from usvswarm.sim.engine import SimConfig, initial_formation, simulate
from usvswarm.vehicles import VehicleModel, initial_state, params_array
from usvswarm.vehicles.base import vehicle_step


def numpy_reference(path, pos, psi, t_max_s, dt=0.1, vt=None, sw=None):
    """Straightforward numpy implementation (Python loop over steps, numpy over vehicles)."""
    vt = vt or VirtualTargetParams()
    sw = sw or SwarmParams()
    tab = path.table(0.5)
    L = tab.s[-1]
    pos = pos.copy()
    u = np.zeros(len(pos))
    psi = psi.copy()
    s = 0.0
    two_eta = 2 * sw.eta_m
    for _ in range(int(t_max_s / dt)):
        b = pos.mean(0)
        vel = np.column_stack([u * np.cos(psi), u * np.sin(psi)])
        fx, fy, pf = (np.interp(s, tab.s, a) for a in (tab.x, tab.y, tab.psi))
        c, sn = math.cos(pf), math.sin(pf)
        rho = c * (b[0] - fx) + sn * (b[1] - fy)
        nu = -sn * (b[0] - fx) + c * (b[1] - fy)
        bv = vel.mean(0)
        s_dot = min(max(vt.k_rho * rho + bv[0] * c + bv[1] * sn, 0.0), vt.sdot_max_factor * vt.speed_mps)
        psi_star = pf - vt.psi_a_rad * math.tanh(vt.k_nu * nu)
        ug = vt.speed_mps * np.array([math.cos(psi_star), math.sin(psi_star)])
        y = pos[:, None, :] - pos[None, :, :]
        d = np.sqrt((y**2).sum(-1))
        w = sw.alpha - sw.beta / np.maximum(d - two_eta, sw.eps_m)
        w[(d > sw.visibility_m) | (d == 0)] = 0.0
        S = -(y * w[..., None]).sum(1)
        us = sw.k_sat * S / (1 + np.linalg.norm(S, axis=1))[:, None]
        v = ug + us
        sref = np.clip(np.linalg.norm(v, axis=1), sw.speed_min_mps, sw.speed_max_mps)
        href = np.arctan2(v[:, 1], v[:, 0])
        u += (sref - u) * (1 - math.exp(-dt))
        err = (href - psi + np.pi) % (2 * np.pi) - np.pi
        psi += np.clip(err, -0.5 * dt, 0.5 * dt)
        pos += dt * np.column_stack([u * np.cos(psi), u * np.sin(psi)])
        s = min(s + s_dot * dt, L)
    return pos


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", default="3,30,300")
    ap.add_argument("--t-max", type=float, default=600.0, help="simulated seconds per run")
    ap.add_argument("--model", default="otter", choices=["otter", "kinematic"])
    ap.add_argument("--numpy-max-n", type=int, default=300)
    ap.add_argument("--step-sizes", default="1024,16384",
                    help="also print the wall time of one whole step (guidance + vehicles)")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    grid = GridMap(np.zeros((2000, 2000), bool), 3.6)
    path = SplinePath.from_waypoints(np.array([[500.0, 500.0], [2500.0, 1500.0], [4500.0, 1800.0], [6500.0, 3500.0]]))
    cfg = SimConfig(dt_s=0.1, t_max_s=args.t_max, record_dt_s=1.0)
    print(f"{'N':>6} {'model':>10} {'engine sim-s/s':>15} {'numpy sim-s/s':>14} {'ratio':>8}")
    for n in sizes:
        pos, psi = initial_formation(path, n, "grid", spacing_m=10.0)
        sw = SwarmParams(visibility_m=60.0 if n <= 30 else 15.0)
        simulate(path, grid, pos, psi, vehicle=args.model, swarm=sw,
                 config=SimConfig(t_max_s=1.0))  # compile / load cache
        t0 = time.perf_counter()
        r = simulate(path, grid, pos, psi, vehicle=args.model, swarm=sw, config=cfg)
        wall = time.perf_counter() - t0
        rate = r.duration_s / wall
        if n <= args.numpy_max_n:
            t_np = min(args.t_max, 60.0)
            t0 = time.perf_counter()
            numpy_reference(path, pos, psi, t_np, sw=sw)
            np_rate = t_np / (time.perf_counter() - t0)
            print(f"{n:>6} {args.model:>10} {rate:>15.0f} {np_rate:>14.0f} {rate / np_rate:>7.1f}x")
        else:
            print(f"{n:>6} {args.model:>10} {rate:>15.0f} {'-':>14} {'-':>8}")
    print()
    default_threads = numba.get_num_threads()
    print(f"whole step (measured guidance + vehicles + bookkeeping, ms; setup excluded by "
          f"differencing {STEPS_A} and {STEPS_B} steps; best of {REPEATS}); target at N = 16384: "
          "< 5 ms on one thread")
    print(f"{'N':>6} {'model':>10} {'search':>10} {'1 thr cpu':>10} {'1 thr wall':>10} "
          f"{f'{default_threads} thr wall':>10} {'vehicles':>9}")
    for n in [int(s) for s in args.step_sizes.split(",") if s]:
        pos, psi = initial_formation(path, n, "grid", spacing_m=6.0)
        for model in ("kinematic", "otter"):
            veh = vehicles_ms(pos, psi, model)
            for search in ("auto", "cell-list"):
                sw = SwarmParams(visibility_m=18.0, neighbours=search)  # ~30 neighbours (6 m lattice)
                cpu = step_ms(path, pos, psi, model, sw, 1, time.process_time)
                wall = step_ms(path, pos, psi, model, sw, 1, time.perf_counter)
                par = step_ms(path, pos, psi, model, sw, 0, time.perf_counter)
                name = "verlet" if search == "auto" else search
                print(f"{n:>6} {model:>10} {name:>10} {cpu:>10.2f} {wall:>10.2f} {par:>10.2f} "
                      f"{veh:>9.2f}", flush=True)
    print()
    print("safety mechanism: whole step in ms (1 thread: CPU; threaded: wall) of the paper's "
          "law and of the barrier filter (item 2), each with raw references and with reference "
          "shaping (item 3; barrier + shaping is the scenario default); ideal sensing; "
          f"{MECH_REPEATS} paired repeats, medians. Ratios: filter = barrier / paper on the "
          "same references (raw; shaped), default = barrier + shaping / the paper's law with "
          "raw references (today's law before the issue); each the median of the per-repeat "
          "ratios, its quartiles beside it (how steady the machine was); target: <= 1.25")
    print(f"{'N':>6} {'model':>10} {'threads':>8} {'paper':>7} {'barrier':>8} {'p+shape':>8} "
          f"{'b+shape':>8} " + " ".join(f"{h:>17}" for h, _, _ in RATIOS))
    worst = {h: 0.0 for h, _, _ in RATIOS}  # the largest median ratio at N = 16384
    for n in [int(s) for s in args.step_sizes.split(",") if s]:
        pos, psi = initial_formation(path, n, "grid", spacing_m=6.0)
        sw = SwarmParams(visibility_m=18.0)
        for model in ("kinematic", "otter"):
            for th in (1, 0):
                clock = time.process_time if th == 1 else time.perf_counter
                ms, ratios = mechanism_ms(path, pos, psi, model, sw, th, clock)
                label = "1" if th == 1 else str(default_threads)
                cols = " ".join(f"{r:>5.2f}x {q1:>4.2f}-{q3:<4.2f} " for r, q1, q3 in ratios)
                print(f"{n:>6} {model:>10} {label:>8} {ms[0]:>7.2f} {ms[1]:>8.2f} {ms[2]:>8.2f} "
                      f"{ms[3]:>8.2f} {cols}", flush=True)
                if n == 16384:
                    for (h, _, _), (r, _, _) in zip(RATIOS, ratios):
                        worst[h] = max(worst[h], r)
    if any(worst.values()):
        print("largest median ratio at N = 16384 (target <= 1.25): " + ", ".join(
            f"{k} {v:.2f}x ({'met' if v <= 1.25 else 'not met'})" for k, v in worst.items()))


def vehicles_ms(pos, psi, model, steps=20) -> float:
    """CPU time (ms) of one ``vehicle_step`` of the swarm on one thread, best of ``steps``."""
    m = VehicleModel[model.upper()]
    state = initial_state(m, pos, psi, 0.5, None)
    vp = params_array(m, None)
    n = pos.shape[0]
    sref, href, cur, act = np.full(n, 1.0), psi + 0.1, np.zeros(2), np.ones(n, np.bool_)
    saved = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        vehicle_step(int(m), state, sref, href, cur, 0.1, vp, act)
        best = math.inf
        for _ in range(steps):
            t0 = time.process_time()
            vehicle_step(int(m), state, sref, href, cur, 0.1, vp, act)
            best = min(best, time.process_time() - t0)
    finally:
        numba.set_num_threads(saved)
    return best * 1e3


STEPS_A, STEPS_B = 20, 120
REPEATS = 5
#: paired repeats of :func:`mechanism_ms` (odd: the median is one of them)
MECH_REPEATS = 9


#: the laws :func:`mechanism_ms` compares: (barrier filter, reference shaping)
LAWS = ((False, False), (True, False), (False, True), (True, True))
#: the ratios it reports: (heading, numerator law, denominator law), indices into LAWS
RATIOS = (("filter, raw refs", 1, 0), ("filter, shaped", 3, 2), ("default vs paper", 3, 0))


def _runner(path, pos, psi, model, sw, threads, clock, barrier: bool = False,
            shaping: bool = False):
    """run(steps) -> ``clock`` seconds of a simulation of that many steps; ``barrier``: with
    the barrier filter (else the paper's law), ``shaping``: with reference shaping (else the
    raw references)."""
    extra = {}
    if barrier:
        extra["barrier"] = BarrierParams()
    if shaping:
        extra["reference"] = ReferenceParams()

    def run(steps):
        t0 = clock()
        simulate(path, None, pos, psi, vehicle=model, swarm=sw,
                 config=SimConfig(t_max_s=steps * 0.1, record_dt_s=0.5, threads=threads),
                 **extra)
        return clock() - t0

    run(2)  # compile / load the cache
    return run


def mechanism_ms(path, pos, psi, model, sw, threads, clock, repeats=MECH_REPEATS):
    """Whole-step ms of the :data:`LAWS`, as :func:`step_ms` but paired, and the
    :data:`RATIOS`: (median ms per law, [(median ratio, q1, q3) per ratio]). Each repeat runs
    every law's STEPS_A runs, then their STEPS_B runs, interleaved, so that a repeat's step
    times were measured within a few seconds of each other and a machine whose speed drifts
    (other jobs, shared caches) slows them alike; a ratio is the median over the repeats of
    the per-repeat ratios, a time the median of its repeats."""
    runs = [_runner(path, pos, psi, model, sw, threads, clock, *law) for law in LAWS]
    ms = np.empty((repeats, len(runs)))
    for r in range(repeats):
        a = [run(STEPS_A) for run in runs]
        b = [run(STEPS_B) for run in runs]
        ms[r] = [(b[j] - a[j]) / (STEPS_B - STEPS_A) * 1e3 for j in range(len(runs))]
    ratios = []
    for _, num, den in RATIOS:
        q1, med, q3 = np.percentile(ms[:, num] / ms[:, den], [25, 50, 75])
        ratios.append((float(med), float(q1), float(q3)))
    return [float(x) for x in np.median(ms, axis=0)], ratios


def step_ms(path, pos, psi, model, sw, threads, clock=time.perf_counter, repeats=REPEATS) -> float:
    """Time of one simulation step (ms) on ``clock``, recording every 0.5 s as a scenario does:
    best over ``repeats`` of the difference between runs of STEPS_B and STEPS_A steps, which
    cancels the per-run set-up."""
    run = _runner(path, pos, psi, model, sw, threads, clock)  # the paper's law
    best = math.inf
    for _ in range(repeats):
        best = min(best, (run(STEPS_B) - run(STEPS_A)) / (STEPS_B - STEPS_A))
    return best * 1e3

if __name__ == "__main__":
    main()
