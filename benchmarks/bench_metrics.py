"""Benchmark: metrics of a run against the run's own simulation, measured in the same process.

Run:  python benchmarks/bench_metrics.py --repeats 5 [--vehicles 3] [--cpu]

Per repeat, as a user run does: plans the built-in Portsmouth scenario (a fresh path, so
its nearest-point tables are built inside the first metrics call), simulates it
(``simulate_scenario``, what ``run_scenario`` times as ``sim_wall_time_s``) and times
``compute_metrics`` on the result: the first call (a run) and the median of further calls
(a sweep reusing one plan). The pair metrics are also timed against the per-instant
implementation they replaced (one KD-tree per recorded instant, kept in
tests/unit/test_metrics_reference.py). Prints medians and the ratios to the simulation
time measured in the same run (timings on a shared machine are noisy; the ratios are what
to compare). The issue 12 target: metrics under 10 % of the simulation time.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path


def _per_instant_pairs(positions, eta_m, collision_m) -> None:
    """The pair metrics as computed before (a Python loop over the recorded instants): the
    reference kept in tests/unit/test_metrics_reference.py."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "unit"))
    import test_metrics_reference as ref

    ref._ref_pair_distance_stats(positions)
    for r in (2.0 * eta_m, collision_m):
        ref._ref_count_pair_events(positions, r)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--vehicles", type=int, default=3)
    ap.add_argument("--cpu", action="store_true",
                    help="time with the process CPU clock (less disturbed by other jobs)")
    args = ap.parse_args(argv)
    clock = time.process_time if args.cpu else time.perf_counter

    from usvswarm.metrics import compute_metrics, count_pair_events, pair_distance_stats
    from usvswarm.pipeline import plan_scenario, simulate_scenario
    from usvswarm.scenario import load_scenario

    sc = load_scenario("portsmouth").with_vehicles(args.vehicles)
    eta, col = sc.swarm.eta_m, sc.outputs.collision_m
    plan = plan_scenario(sc)
    compute_metrics(simulate_scenario(sc, plan), plan.grid, plan.path, eta_m=eta, collision_m=col)  # warm-up
    sim, first, met, pairs_new, pairs_old = [], [], [], [], []
    for _ in range(max(args.repeats, 1)):
        plan = plan_scenario(sc)
        t0 = clock()
        r = simulate_scenario(sc, plan)
        t1 = clock()
        compute_metrics(r, plan.grid, plan.path, eta_m=eta, collision_m=col)
        t2 = clock()
        again = []
        for _ in range(5):
            t3 = clock()
            compute_metrics(r, plan.grid, plan.path, eta_m=eta, collision_m=col)
            again.append(clock() - t3)
        t4 = clock()
        pair_distance_stats(r.positions)
        count_pair_events(r.positions, 2 * eta, count_initial=False)
        count_pair_events(r.positions, col)
        t5 = clock()
        _per_instant_pairs(r.positions, eta, col)
        t6 = clock()
        sim.append(t1 - t0)
        first.append(t2 - t1)
        met.append(statistics.median(again))
        pairs_new.append(t5 - t4)
        pairs_old.append(t6 - t5)
    s, f, m = statistics.median(sim), statistics.median(first), statistics.median(met)
    pn, po = statistics.median(pairs_new), statistics.median(pairs_old)
    T, N = r.positions.shape[:2]
    print(f"Portsmouth, N = {N}, T = {T} recorded instants, medians of {len(sim)}, "
          f"{'process CPU' if args.cpu else 'wall'} clock")
    print(f"  simulation                     {1e3 * s:8.1f} ms")
    print(f"  compute_metrics, first call    {1e3 * f:8.1f} ms  = {f / s:6.1%} of the simulation (a run)")
    print(f"  compute_metrics, again         {1e3 * m:8.1f} ms  = {m / s:6.1%} (one plan, many runs)")
    print(f"  pair metrics (now)             {1e3 * pn:8.1f} ms  = {pn / s:6.1%}")
    print(f"  pair metrics (loop)            {1e3 * po:8.1f} ms  = {po / s:6.1%}  ({po / pn:.0f}x slower)")


if __name__ == "__main__":
    main()
