"""Benchmark: usvswarm's constrained A* (jump-point search) against pyastar2d and scikit-image.

Run:  python benchmarks/bench_planner.py --sizes 800 2000 --repeats 3

Maps are seeded random disks of land (plus the built-in Portsmouth map when
``usvswarm.maps.coastline.portsmouth`` is importable), eroded by the 72 m safety distance
at 3.6 m per cell; queries go corner to corner through the obstacles. Each planner solves
the same traversable mask:

* ours: ``usvswarm.planning.astar.astar`` (length cost, exact octile optimum);
* pyastar2d (C++ A*): weights 1 on traversable cells, inf elsewhere, allow_diagonal=True
  (its diagonal move costs the cell weight, not sqrt(2), so its path is not octile-optimal;
  the octile length of its path is shown);
* scikit-image ``route_through_array(geometric=True, fully_connected=True)`` with cost 1 on
  traversable cells and 1e9 on blocked cells (Dijkstra, octile-optimal).

Times are medians over ``--repeats`` runs after a warm-up (numba compilation excluded).
The column ``cur ms`` times our travel-time A* with a uniform current (no peer does this).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from usvswarm.maps.grid import GridMap
from usvswarm.planning.astar import astar
from usvswarm.planning.cost import traversable_mask

RES_M = 3.6
SAFETY_M = 72.0
CURRENT_EN = (0.3, -0.2)  # m/s, for the time-cost A* column ("cur ms", no peer)


def octile_length_m(cells, res=RES_M) -> float:
    d = np.abs(np.diff(np.asarray(cells), axis=0)).sum(axis=1)
    n_diag = int(np.count_nonzero(d == 2))
    return res * ((len(d) - n_diag) + math.sqrt(2) * n_diag)


def disk_map(size: int, seed: int) -> GridMap:
    """Random disks of land (radius 3 to 0.03 size cells), corners open."""
    rng = np.random.default_rng(seed)
    land = np.zeros((size, size), bool)
    r_max = max(6.0, 0.03 * size)
    r_safe = (3.0 + r_max) / 2 + SAFETY_M / RES_M  # mean disk radius grown by the safety
    n = int(size * size * 0.4 / (math.pi * r_safe**2))  # ~ 1/3 of the map blocked after erosion
    for _ in range(n):
        r0, c0 = rng.uniform(0, size, 2)
        rad = rng.uniform(3, r_max)
        r_lo, r_hi = int(max(0, r0 - rad)), int(min(size, r0 + rad + 1))
        c_lo, c_hi = int(max(0, c0 - rad)), int(min(size, c0 + rad + 1))
        rr, cc = np.mgrid[r_lo:r_hi, c_lo:c_hi]
        land[r_lo:r_hi, c_lo:c_hi] |= (rr - r0) ** 2 + (cc - c0) ** 2 <= rad**2
    rr, cc = np.ogrid[:size, :size]
    corner = 2 * SAFETY_M / RES_M  # open water at the NW and SE corners (the query ends)
    land &= (rr**2 + cc**2 > corner**2) & ((size - 1 - rr) ** 2 + (size - 1 - cc) ** 2 > corner**2)
    return GridMap(land, RES_M, name=f"disks-{size}-seed{seed}")


def corner_query(trav: np.ndarray):
    """Traversable cells nearest the NW and SE corners in the largest component."""
    from scipy import ndimage

    lab, n = ndimage.label(trav, structure=np.ones((3, 3)))
    if n == 0:
        return None
    big = np.argmax(np.bincount(lab.ravel())[1:]) + 1
    cells = np.argwhere(lab == big)
    h, w = trav.shape
    s = cells[np.argmin(cells[:, 0] + cells[:, 1])]
    t = cells[np.argmin((h - 1 - cells[:, 0]) + (w - 1 - cells[:, 1]))]
    return (int(s[0]), int(s[1])), (int(t[0]), int(t[1]))


def timed(repeats, fn, *args, **kwargs):
    """(median seconds, last result) of ``fn(*args, **kwargs)`` over ``repeats`` runs."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[800, 2000])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--no-skimage", action="store_true", help="skip scikit-image (slow)")
    args = ap.parse_args(argv)

    try:
        import pyastar2d
    except ImportError:
        pyastar2d = None
    try:
        from skimage.graph import route_through_array
    except ImportError:
        route_through_array = None
    if args.no_skimage:
        route_through_array = None

    maps = [disk_map(n, args.seed + i) for i, n in enumerate(args.sizes)]
    try:
        from usvswarm.maps.coastline import portsmouth

        maps.append(portsmouth())
    except Exception as exc:  # noqa: BLE001 - optional map, report and go on
        print(f"(Portsmouth map skipped: {type(exc).__name__}: {exc})")

    # warm up numba (compile / load the cache) outside the timings
    warm = np.ones((8, 8), bool)
    astar(warm, (0, 0), (7, 7), 1.0)
    astar(warm, (0, 0), (7, 7), 1.0, current_en=CURRENT_EN, speed_mps=1.0)

    head = (
        f"{'map':<22}{'cells':>10}{'ours ms':>10}{'exp':>8}{'cur ms':>10}"
        f"{'pyastar ms':>12}{'ratio':>8}{'skimage ms':>12}{'ratio':>8}   cost m: ours / pyastar2d / skimage"
    )
    print(head)
    print("-" * len(head))
    for grid in maps:
        trav = traversable_mask(grid, SAFETY_M)
        q = corner_query(trav)
        if q is None:
            print(f"{grid.name:<22} (no water)")
            continue
        s, t = q
        res = grid.resolution_m
        t_ours, ours = timed(args.repeats, astar, trav, s, t, res)
        row = f"{grid.name:<22}{trav.size:>10}{1e3 * t_ours:>10.2f}{ours.expanded:>8}"
        t_cur, _ = timed(args.repeats, astar, trav, s, t, res, current_en=CURRENT_EN, speed_mps=1.0)
        row += f"{1e3 * t_cur:>10.1f}"
        costs = [f"{ours.cost:.2f}"]
        if pyastar2d is not None:
            weights = np.where(trav, 1.0, np.inf).astype(np.float32)
            pyastar2d.astar_path(weights, s, t, allow_diagonal=True)  # warm-up
            t_py, path = timed(
                args.repeats, pyastar2d.astar_path, weights, s, t, allow_diagonal=True
            )
            row += f"{1e3 * t_py:>12.2f}{t_py / t_ours:>8.1f}"
            costs.append(f"{octile_length_m(path, res):.2f}")
        else:
            row += f"{'-':>12}{'-':>8}"
            costs.append("-")
        if route_through_array is not None:
            cost_img = np.where(trav, 1.0, 1e9)
            t_sk, (path, _) = timed(
                args.repeats,
                route_through_array,
                cost_img,
                s,
                t,
                fully_connected=True,
                geometric=True,
            )
            row += f"{1e3 * t_sk:>12.2f}{t_sk / t_ours:>8.1f}"
            sk_len = octile_length_m(path, res)
            costs.append(
                f"{sk_len:.2f}"
                + (
                    " (ours optimal)"
                    if abs(sk_len - ours.cost) < 1e-6 * sk_len
                    else " (OURS NOT OPTIMAL)"
                )
            )
        else:
            row += f"{'-':>12}{'-':>8}"
            costs.append("-")
        print(row + "   " + " / ".join(costs))
    print("ratio = peer time / our length-cost time (higher is better for us); 'cur ms' = our")
    print(f"time-cost A* with a uniform current {CURRENT_EN} m/s at 1 m/s (no peer equivalent)")


if __name__ == "__main__":
    main()
