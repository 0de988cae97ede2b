"""Benchmark: usvswarm's constrained A* against pyastar2d and scikit-image on map families.

Run:  python benchmarks/bench_planner.py --sizes 800 2000 --repeats 5
      python benchmarks/bench_planner.py --families rocks-0.5% salt-25% --sizes 800

Map families (traversable masks; seeded, generated here, none of them tuned on): open water;
scattered small rocks (3x3 blobs covering 0.5 %, 2 % and 5 % of the map, like a mooring
field); salt-and-pepper noise (10 % and 25 % of the cells blocked); a maze of rooms (walls
with doors); coasts (low-frequency noise land, eroded by the 72 m safety distance at 3.6 m
per cell); islands (random disks, eroded likewise); and the built-in Portsmouth map. Each
map gets ``--queries`` start/goal pairs in its largest 8-connected component (two corner to
corner, the rest random and at least half the map apart).

Every planner solves the same queries on the same mask, in the same process:

* ours: ``usvswarm.planning.astar.astar`` (length cost, exact octile optimum; the column
  ``search`` says which search the front end chose on the map);
* pyastar2d (C++ A*): weights 1 on traversable cells, inf elsewhere, allow_diagonal=True
  (its diagonal move costs the cell weight, not sqrt(2): a different metric, so only its
  time is compared);
* scikit-image ``route_through_array(geometric=True, fully_connected=True)`` with cost 1 on
  traversable cells and 1e9 elsewhere: Dijkstra on our graph, timed where ``--skimage``
  allows, and the independent reference of the column ``optimal`` (our cost equals its
  cost to 1e-9 on every query).

Times are the sum over a map's queries, best of ``--repeats`` runs after a warm-up (numba
compilation excluded), in this thread's CPU time by default (``--clock wall`` for wall
time; all planners are single-threaded); ratios are peer / ours measured in the same run
(higher is better for us). The machine may be shared: compare ratios, not absolute times.
The column ``search`` is the front end's rule for the map: ``bucket`` A*, ``jps``, or
``b>jps`` (bucket A* within a budget of expansions, then jump-point search).

The second table times the travel-time A* with a current on the same maps and queries:
a uniform current and a gridded one (a tidal stream with eddies), against the no-current
search, and counts the nodes it expands with the LP-dual heuristic, with the Euclidean
``distance / (V + max |c|)`` one, and with none (Dijkstra).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy import ndimage

from usvswarm.planning.astar import _astar, astar
from usvswarm.planning.search_choice import LengthSearch, mask_stats
from usvswarm.planning.time_cost import TimeHeuristic

RES_M = 3.6
SAFETY_CELLS = 20  # 72 m at 3.6 m per cell
SPEED_MPS = 1.0
CURRENT_EN = (0.3, -0.2)  # m/s, uniform current of the time-cost table


# ---------------------------------------------------------------------------------------
# map families: each returns an (n, n) bool traversable mask
# ---------------------------------------------------------------------------------------
def _blobs(n, rng, frac, k):
    land = np.zeros((n, n), bool)
    m = int(frac * n * n / (k * k))
    r = rng.integers(0, n - k + 1, m)
    c = rng.integers(0, n - k + 1, m)
    for dr in range(k):
        for dc in range(k):
            land[r + dr, c + dc] = True
    return ~land


def _erode(land, cells):
    """Cells at least ``cells`` from land (the safety circle)."""
    if not land.any():
        return ~land
    return ndimage.distance_transform_edt(~land) >= cells


def _coast(n, rng):
    """Land where smoothed noise is high: a few large landmasses with ragged coasts."""
    z = ndimage.gaussian_filter(rng.standard_normal((n, n)), n / 12, mode="wrap")
    z += 0.25 * ndimage.gaussian_filter(rng.standard_normal((n, n)), n / 60, mode="wrap") * (
        z.std() / max(ndimage.gaussian_filter(rng.standard_normal((n, n)), n / 60).std(), 1e-12)
    )
    land = z > np.quantile(z, 0.7)
    return _erode(land, SAFETY_CELLS)


def _islands(n, rng):
    land = np.zeros((n, n), bool)
    r_max = max(6.0, 0.03 * n)
    r_safe = (3.0 + r_max) / 2 + SAFETY_CELLS
    for _ in range(int(n * n * 0.4 / (math.pi * r_safe**2))):
        r0, c0 = rng.uniform(0, n, 2)
        rad = rng.uniform(3, r_max)
        rr, cc = np.ogrid[:n, :n]
        lo_r, hi_r = int(max(0, r0 - rad)), int(min(n, r0 + rad + 1))
        lo_c, hi_c = int(max(0, c0 - rad)), int(min(n, c0 + rad + 1))
        land[lo_r:hi_r, lo_c:hi_c] |= (rr[lo_r:hi_r] - r0) ** 2 + (cc[:, lo_c:hi_c] - c0) ** 2 <= rad**2
    return _erode(land, SAFETY_CELLS)


def _maze(n, rng):
    """Rooms of ~n/16 cells in a grid, walls 2 cells thick, each wall with one door of 4-10
    cells at a random place; a random tenth of the walls is missing."""
    room = max(8, n // 16)
    trav = np.ones((n, n), bool)
    for i in range(room, n - 1, room):
        trav[i : i + 2, :] = False
        trav[:, i : i + 2] = False
    edges = list(range(0, n, room))
    for i in range(room, n - 1, room):  # horizontal walls at row i, one door per room
        for c0 in edges:
            c1 = min(c0 + room, n)
            if rng.random() < 0.1:
                trav[i : i + 2, c0 + 2 : c1] = True
                continue
            w = int(rng.integers(4, 11))
            d = int(rng.integers(c0 + 2, max(c0 + 3, c1 - w)))
            trav[i : i + 2, d : d + w] = True
    for j in range(room, n - 1, room):  # vertical walls at column j
        for r0 in edges:
            r1 = min(r0 + room, n)
            if rng.random() < 0.1:
                trav[r0 + 2 : r1, j : j + 2] = True
                continue
            w = int(rng.integers(4, 11))
            d = int(rng.integers(r0 + 2, max(r0 + 3, r1 - w)))
            trav[d : d + w, j : j + 2] = True
    return trav


def _one_island(n, rng):
    """Open water with one round island (a quarter of the width across) off centre."""
    rr, cc = np.ogrid[:n, :n]
    r0, c0 = n * rng.uniform(0.4, 0.6, 2)
    return (rr - r0) ** 2 + (cc - c0) ** 2 > (n / 8 + SAFETY_CELLS) ** 2


def _coast_moorings(n, rng):
    """A coast with a mooring field: the coast map plus 3x3 rocks on 0.5 % of the water."""
    return _coast(n, rng) & _blobs(n, rng, 0.005, 3)


FAMILIES = {
    "open": lambda n, rng: np.ones((n, n), bool),
    "rocks-0.5%": lambda n, rng: _blobs(n, rng, 0.005, 3),
    "rocks-2%": lambda n, rng: _blobs(n, rng, 0.02, 3),
    "rocks-5%": lambda n, rng: _blobs(n, rng, 0.05, 3),
    "salt-10%": lambda n, rng: rng.random((n, n)) >= 0.10,
    "salt-25%": lambda n, rng: rng.random((n, n)) >= 0.25,
    "maze": _maze,
    "coast": _coast,
    "islands": _islands,
    "one-island": _one_island,
    "coast+moor": _coast_moorings,
}
SEARCH_NAMES = {LengthSearch.JPS: "jps", LengthSearch.OCTILE_ASTAR: "bucket",
                LengthSearch.OCTILE_THEN_JPS: "b>jps"}
CLOCKS = {"cpu": time.thread_time, "wall": time.perf_counter}
_clock = time.thread_time


def portsmouth_mask():
    from usvswarm.maps.coastline import portsmouth
    from usvswarm.planning.cost import traversable_mask

    return traversable_mask(portsmouth(), SAFETY_CELLS * RES_M)


def queries(trav, rng, k):
    """``k`` (start, goal) cell pairs in the largest 8-connected component: NW-SE, NE-SW,
    then random pairs at least half the map apart (Chebyshev)."""
    lab, n = ndimage.label(trav, structure=np.ones((3, 3)))
    if n == 0:
        return []
    big = np.argmax(np.bincount(lab.ravel())[1:]) + 1
    cells = np.argwhere(lab == big)
    h, w = trav.shape
    out = []
    for score_s, score_t in (
        (cells[:, 0] + cells[:, 1], (h - 1 - cells[:, 0]) + (w - 1 - cells[:, 1])),
        (cells[:, 0] + (w - 1 - cells[:, 1]), (h - 1 - cells[:, 0]) + cells[:, 1]),
    ):
        out.append((tuple(cells[np.argmin(score_s)]), tuple(cells[np.argmin(score_t)])))
    tries = 0
    while len(out) < k and tries < 1000:
        tries += 1
        a, b = cells[rng.integers(len(cells), size=2)]
        if np.abs(a - b).max() >= max(h, w) // 2:
            out.append((tuple(a), tuple(b)))
    return [((int(s[0]), int(s[1])), (int(t[0]), int(t[1]))) for s, t in out[:k]]


def best_of(repeats, fn, *args, **kwargs):
    """(min seconds, last result) of ``fn(*args, **kwargs)`` over ``repeats`` runs."""
    best, out = math.inf, None
    for _ in range(repeats):
        t0 = _clock()
        out = fn(*args, **kwargs)
        best = min(best, _clock() - t0)
    return best, out


def ours_all(trav, qs, **kw):
    return [astar(trav, s, t, RES_M, **kw) for s, t in qs]


def pyastar_all(pyastar2d, wts, qs):
    return [pyastar2d.astar_path(wts, s, t, allow_diagonal=True) for s, t in qs]


def skimage_all(route_through_array, cost_img, qs):
    return [route_through_array(cost_img, s, t, fully_connected=True, geometric=True)
            for s, t in qs]


def gridded_current(trav, rng):
    """(2, H, W) east/north m/s: the uniform stream plus eddies, |c| up to ~0.6 V."""
    h, w = trav.shape
    psi = ndimage.gaussian_filter(rng.standard_normal((h, w)), max(h, w) / 20, mode="wrap")
    psi *= 0.25 * SPEED_MPS * max(h, w) / 20 / max(np.abs(np.gradient(psi)).max(), 1e-12) / (
        max(h, w) / 20
    )
    dpsi_dr, dpsi_dc = np.gradient(psi)
    u = CURRENT_EN[0] - dpsi_dr  # stream function with row = -north: u = -dpsi/dy
    v = CURRENT_EN[1] - dpsi_dc
    return np.stack([u, v])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[800, 2000])
    ap.add_argument("--families", nargs="+", default=list(FAMILIES) + ["portsmouth"])
    ap.add_argument("--queries", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--skimage", choices=["time", "check", "none"], default="time",
                    help="time scikit-image (and check optimality against it), only check "
                         "optimality (one untimed run), or skip it")
    ap.add_argument("--no-current", action="store_true", help="skip the time-cost table")
    ap.add_argument("--clock", choices=list(CLOCKS), default="cpu",
                    help="cpu: this thread's CPU time (steadier on a shared machine); wall")
    args = ap.parse_args(argv)
    global _clock
    _clock = CLOCKS[args.clock]

    try:
        import pyastar2d
    except ImportError:
        pyastar2d = None
    try:
        from skimage.graph import route_through_array
    except ImportError:
        route_through_array = None
    if args.skimage == "none":
        route_through_array = None

    warm = np.ones((8, 8), bool)
    astar(warm, (0, 0), (7, 7), 1.0)
    astar(warm, (0, 0), (7, 7), 1.0, current_en=CURRENT_EN, speed_mps=SPEED_MPS)
    astar(warm, (0, 0), (7, 7), 1.0, current_field=np.zeros((2, 8, 8)), speed_mps=SPEED_MPS)

    cases = []
    for fam in args.families:
        sizes = [800] if fam == "portsmouth" else args.sizes
        for n in sizes:
            rng = np.random.default_rng([args.seed, n, sorted(FAMILIES).index(fam)
                                         if fam in FAMILIES else 99])
            trav = portsmouth_mask() if fam == "portsmouth" else FAMILIES[fam](n, rng)
            qs = queries(trav, rng, args.queries)
            if qs:
                cases.append((fam, trav, qs, rng))

    head = (f"{'family':<12}{'size':>6}{'block%':>7}{'search':>8}{'ours ms':>9}{'exp':>9}"
            f"{'pyastar ms':>11}{'ratio':>7}{'skimage ms':>11}{'ratio':>7}  optimal")
    print(head)
    print("-" * len(head))
    worst = math.inf
    all_optimal = True
    for fam, trav, qs, _ in cases:
        n = trav.shape[0]
        st = mask_stats(trav)
        t_ours, outs = best_of(args.repeats, ours_all, trav, qs)
        row = (f"{fam:<12}{n:>6}{100 * (1 - trav.mean()):>7.1f}{SEARCH_NAMES[st.search]:>8}"
               f"{1e3 * t_ours:>9.2f}{sum(o.expanded for o in outs):>9}")
        if pyastar2d is not None:
            wts = np.where(trav, 1.0, np.inf).astype(np.float32)
            pyastar_all(pyastar2d, wts, qs)  # warm-up
            t_py, _ = best_of(args.repeats, pyastar_all, pyastar2d, wts, qs)
            worst = min(worst, t_py / t_ours)
            row += f"{1e3 * t_py:>11.2f}{t_py / t_ours:>7.2f}"
        else:
            row += f"{'-':>11}{'-':>7}"
        optimal = "-"
        if route_through_array is not None:
            cost_img = np.where(trav, 1.0, 1e9)
            rep = 1 if (args.skimage == "check" or n > 1000) else max(1, args.repeats // 2)
            t_sk, sk = best_of(rep, skimage_all, route_through_array, cost_img, qs)
            ok = all(abs(c * RES_M - o.cost) <= 1e-9 * max(1.0, o.cost)
                     for (_, c), o in zip(sk, outs))
            all_optimal &= ok
            optimal = "yes" if ok else "NO"
            row += (f"{1e3 * t_sk:>11.1f}{t_sk / t_ours:>7.1f}" if args.skimage == "time"
                    else f"{'-':>11}{'-':>7}")
        else:
            row += f"{'-':>11}{'-':>7}"
        print(row + f"  {optimal}", flush=True)
    print(f"ratio = peer time / our time over the same {args.queries} queries per map, best of "
          f"{args.repeats}; worst pyastar2d ratio {worst:.2f}; all optimal: {all_optimal}")
    if args.no_current:
        return

    print()
    head = (f"{'family':<12}{'size':>6}{'len ms':>9}{'unif ms':>9}{'grid ms':>9}"
            f"{'unif exp LP/eucl/none':>26}{'grid exp LP/eucl/none':>26}")
    print(head)
    print("-" * len(head))
    kw_u = dict(current_en=CURRENT_EN, speed_mps=SPEED_MPS)
    for fam, trav, qs, rng in cases:
        n = trav.shape[0]
        field = gridded_current(trav, rng)
        kw_g = dict(current_field=field, speed_mps=SPEED_MPS)
        rep = max(1, args.repeats // 2)
        t_len, _ = best_of(rep, ours_all, trav, qs)
        t_u, _ = best_of(rep, ours_all, trav, qs, **kw_u)
        t_g, _ = best_of(rep, ours_all, trav, qs, **kw_g)
        exp_u, exp_g = [], []
        for hk in (TimeHeuristic.LP_DUAL, TimeHeuristic.EUCLIDEAN, TimeHeuristic.NONE):
            ru = [_astar(trav, s, t, RES_M, heuristic=hk, **kw_u) for s, t in qs]
            rg = [_astar(trav, s, t, RES_M, heuristic=hk, **kw_g) for s, t in qs]
            exp_u.append(sum(r.expanded for r in ru))
            exp_g.append(sum(r.expanded for r in rg))
            if hk == TimeHeuristic.LP_DUAL:
                cu, cg = [r.cost for r in ru], [r.cost for r in rg]
            else:  # every heuristic is admissible: the same optimum
                assert np.allclose(cu, [r.cost for r in ru], rtol=1e-9)
                assert np.allclose(cg, [r.cost for r in rg], rtol=1e-9)
        print(f"{fam:<12}{n:>6}{1e3 * t_len:>9.1f}{1e3 * t_u:>9.1f}{1e3 * t_g:>9.1f}"
              f"{'/'.join(map(str, exp_u)):>26}{'/'.join(map(str, exp_g)):>26}", flush=True)
    print(f"uniform current {CURRENT_EN} m/s, gridded = that stream plus eddies; USV "
          f"{SPEED_MPS} m/s; times summed over the queries, best of {max(1, args.repeats // 2)}; "
          "exp = nodes expanded with the LP-dual / Euclidean / no heuristic (same costs)")


if __name__ == "__main__":
    main()
