"""Issue 10 item 3: references the vehicle can follow, N = 10 Otters on a straight 1 km path.

For the paper's law with raw references (``safety = "paper"``, no shaping) and for the
defaults (barrier filter + reference shaping), prints the 99th-percentile heading-reference
rate (against the Otter's largest yaw rate), the heading and speed tracking RMS, the
speed-reference standard deviation, the minimum separation and the steady cross-track
error of the barycentre (last 300 s).

    python benchmarks/bench_references.py [--n 10] [--length-m 1000]
"""

from __future__ import annotations

import argparse

import numpy as np

from usvswarm.metrics import compute_metrics
from usvswarm.params.reference import ReferenceParams
from usvswarm.params.sensing import BarrierParams
from usvswarm.params.vehicles import OtterParams
from usvswarm.planning.paths import SplinePath
from usvswarm.sim.engine import SimConfig, initial_formation, simulate


def figures(n: int, length_m: float, mechanism: bool) -> dict:
    """The item-3 numbers of one run (see module docstring)."""
    path = SplinePath.from_waypoints(np.array([[0.0, 0.0], [length_m / 2, 0.0], [length_m, 0.0]]))
    pos, psi = initial_formation(path, n, "grid", spacing_m=10.0)
    extra = {"barrier": BarrierParams(), "reference": ReferenceParams()} if mechanism else {}
    r = simulate(path, None, pos, psi, vehicle="otter",
                 config=SimConfig(dt_s=0.1, t_max_s=3.0 * length_m, record_dt_s=0.1), **extra)
    href = np.unwrap(r.heading_ref, axis=0)
    rate = np.abs(np.diff(href, axis=0)) / np.diff(r.t)[:, None]
    m = compute_metrics(r, path=path)
    steady = r.t >= r.t[-1] - 300.0
    return {
        "heading_ref_rate_p99_deg_s": float(np.degrees(np.percentile(rate, 99))),
        "heading_tracking_rms_deg": m["heading_tracking_rms_deg"],
        "speed_tracking_rms_mps": m["speed_tracking_rms_mps"],
        "speed_ref_std_mps": float(np.std(r.speed_ref[r.t > 60.0])),
        "min_separation_m": m["min_separation_m"],
        "steady_xte_rms_m": float(np.sqrt(np.mean(r.cross_track_m[steady] ** 2))),
        "arrived": r.arrived,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--length-m", type=float, default=1000.0)
    args = ap.parse_args(argv)
    r_max = np.degrees(OtterParams().max_yaw_rate_radps)
    print(f"N = {args.n} Otters, straight {args.length_m:.0f} m path; Otter max yaw rate "
          f"{r_max:.1f} deg/s")
    rows = {"paper law, raw references": figures(args.n, args.length_m, False),
            "barrier + shaping (default)": figures(args.n, args.length_m, True)}
    names = list(rows)
    print(f"{'':28s}" + "".join(f"{n:>30s}" for n in names))
    for k in next(iter(rows.values())):
        print(f"{k:28s}" + "".join(f"{rows[n][k]!s:>30s}" if isinstance(rows[n][k], bool)
                                   else f"{rows[n][k]:>30.3f}" for n in names))

if __name__ == "__main__":
    main()
