"""Benchmark: the COLREGs decision (SB-MPC) and the whole-step overhead of traffic.

Run:  python benchmarks/bench_colregs.py [--repeats 20] [--sim-s 30] [--step-repeats 3]

1. Time per SB-MPC decision (all behaviours x ships x horizon, numpy) for 1, 10 and 50
   known ships, against a decision with no ship known (the floor), same process.
2. Whole simulation step for 1000 Otter USVs (grid formation, cell-list neighbours) among
   20 ships: wall time of ``simulate`` with COLREGs on (decision every 5 s, per-vehicle
   domain repulsion every step) and with the ships only recorded (COLREGs off), against the
   same run without ships; ratios are what counts (timings are noisy on shared machines).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from usvswarm.params.traffic import TrafficSection
from usvswarm.traffic.sbmpc import SbMpc
from usvswarm.traffic.ships import ScriptedShip, Traffic


def _ships(n: int, rng, centre, spread=800.0, speed=(1.0, 5.0)):
    ang = rng.uniform(0, 2 * math.pi, n)
    rad = rng.uniform(200, spread, n)
    pos = np.asarray(centre) + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    course = ang + math.pi + rng.uniform(-0.5, 0.5, n)  # roughly towards the swarm
    return pos, course, rng.uniform(*speed, n)


def bench_decision(n_ships: int, repeats: int, rng) -> float:
    s = np.linspace(0.0, 3000.0, 3001)
    mpc = SbMpc(TrafficSection(), np.full(max(n_ships, 1), 50.0), np.full(max(n_ships, 1), 10.0), s,
                np.zeros_like(s), s, np.full_like(s, math.pi / 2), None, 1.0, 1.0)
    if n_ships:
        pos, course, sp = _ships(n_ships, rng, (0.0, 500.0))
        ships = np.column_stack([pos, course, sp])
    else:
        ships = np.full((1, 4), np.nan)
    times = []
    for k in range(repeats + 2):
        t0 = time.perf_counter()
        mpc.decide(5.0 * k, [0.0, 0.0], [0.0, 1.0], 0.0, 30.0, ships)
        times.append(time.perf_counter() - t0)
    return statistics.median(times[2:]) * 1e3


def bench_step(n: int, n_ships: int, sim_s: float, rng, repeats: int = 3) -> dict:
    from usvswarm.guidance.swarm import SwarmParams
    from usvswarm.planning.paths import SplinePath
    from usvswarm.sim.engine import SimConfig, initial_formation, simulate

    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [0.0, 1500.0], [0.0, 3000.0]]))
    pos, head = initial_formation(path, n, "grid", spacing_m=10.0)
    cfg = SimConfig(dt_s=0.1, t_max_s=sim_s, record_dt_s=5.0)
    swarm = SwarmParams(visibility_m=15.0)
    p, c, v = _ships(n_ships, rng, (0.0, 300.0))
    traffic = Traffic([ScriptedShip(f"s{i}", 60.0, 12.0, float(v[i]), p[i:i + 1], course_rad=float(c[i]))
                       for i in range(n_ships)])
    runs = (("no ships", None, None), ("ships, COLREGs off", traffic, TrafficSection(colregs=False)),
            ("ships, COLREGs on", traffic, TrafficSection()))
    for _, tr, prm in runs:  # compile and warm up every variant
        simulate(path, None, pos, head, swarm=swarm, config=SimConfig(dt_s=0.1, t_max_s=1.0),
                 traffic=tr, traffic_params=prm, initial_speed_mps=1.0)
    times = {name: [] for name, _, _ in runs}
    for r in range(repeats):  # interleaved and rotated, so load changes hit every variant alike
        for name, tr, prm in runs[r % 3:] + runs[:r % 3]:
            t0 = time.perf_counter()
            simulate(path, None, pos, head, swarm=swarm, config=cfg, traffic=tr,
                     traffic_params=prm, initial_speed_mps=1.0)
            times[name].append(time.perf_counter() - t0)
    return {name: statistics.median(v) for name, v in times.items()}


def bench_repulsion(n: int, n_ships: int, repeats: int, rng) -> float:
    """ms per call of the per-vehicle domain repulsion kernel (n USVs, n_ships ships)."""
    from usvswarm.traffic.domain import domain_table, ship_repulsion_kernel

    pos = rng.uniform(-200, 200, (n, 2))
    p, c, v = _ships(n_ships, rng, (0.0, 0.0), spread=300.0)
    ships = np.ascontiguousarray(np.column_stack([p, c, v]))
    dom = domain_table(np.full(n_ships, 60.0), np.full(n_ships, 12.0))
    act = np.ones(n, np.bool_)
    flag = np.zeros(n, np.bool_)
    times = []
    for _ in range(repeats + 2):
        sr = np.ones(n)
        hr = np.zeros(n)
        t0 = time.perf_counter()
        ship_repulsion_kernel(pos, act, ships, dom, 1.0, 0.2, 1.5, sr, hr, flag)
        times.append(time.perf_counter() - t0)
    return statistics.median(times[2:]) * 1e3


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--sim-s", type=float, default=30.0, help="simulated seconds per step run")
    ap.add_argument("--vehicles", type=int, default=1000)
    ap.add_argument("--ships", type=int, default=20)
    ap.add_argument("--step-repeats", type=int, default=3)
    a = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    floor = bench_decision(0, a.repeats, rng)
    print(f"SB-MPC decision ({len(TrafficSection().course_offsets_deg)} offsets x "
          f"{len(TrafficSection().speed_factors)} speeds, horizon 300 s at 5 s):")
    print(f"  {'ships':>5} {'ms/decision':>12} {'x no-ship floor':>16}")
    print(f"  {0:>5} {floor:>12.3f} {1.0:>16.1f}")
    for s in (1, 10, 50):
        ms = bench_decision(s, a.repeats, rng)
        print(f"  {s:>5} {ms:>12.3f} {ms / floor:>16.1f}")
    rep = bench_repulsion(a.vehicles, a.ships, a.repeats, rng)
    print(f"Domain repulsion kernel, {a.vehicles} USVs x {a.ships} ships: {rep:.3f} ms per step")
    steps = int(round(a.sim_s / 0.1))
    res = bench_step(a.vehicles, a.ships, a.sim_s, rng, a.step_repeats)
    base = res["no ships"]
    print(f"Whole step, {a.vehicles} Otter USVs among {a.ships} ships, {steps} steps of 0.1 s "
          f"(decision every 5 s):")
    for name, sec in res.items():
        print(f"  {name:<20} {1e3 * sec / steps:>8.3f} ms/step  x{sec / base:.3f}")


if __name__ == "__main__":
    main()
