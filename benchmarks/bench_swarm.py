"""Benchmark of the swarm interaction kernel and the whole guidance step (issue #4).

For each swarm size N, vehicles are spread uniformly at a density giving ~30 neighbours
within ``visibility_m`` each. Timed per step (best of several repeats):

* ``verlet``    Verlet-list sum, serial, on a list built beforehand (what the engine runs on
                the steps that reuse the list; ``SwarmParams.verlet_skin_m`` default skin)
* ``build ms``  one Verlet-list build (paid every few steps: see ``bench_sim.py``)
* ``cell``      cell-list kernel, serial (rebuilt every step; one-off calls above N = 64)
* ``cell_par``  cell-list kernel with prange over vehicles (``interaction_sum_cell_list_parallel``)
* ``allpairs``  exact O(N^2) numba kernel
* ``numpy``     plain numpy O(N^2) reference (skipped above --numpy-max)
* ``limit``     per-core limit measured in the same run: a plain numba loop over the exact
                neighbour lists (CSR) doing one sqrt and one divide per pair, nothing else
* ``limit_simd`` the same loop compiled with the kernel's fastmath flags (vectorised with
                gathers): a stricter limit
* ``step``      the whole guidance step (VT + aggregation + shore + references), serial, with
                the Verlet list kept across calls (``guidance_step_neighbours``) and, in
                ``step_cell``, with the cell list (``guidance_step``)
* ``step_par``  the Verlet step on all numba threads (as the engine runs it for large swarms)

Rates are in-range (ordered) pair interactions per second; ``%simd`` is the ratio of a
kernel's per-core rate to limit_simd (the vectorised limit loop), ``%lim`` to limit.
Target (issue 12): Verlet >= 60 % of limit_simd. Times are the best of repeated calls
measured with the process CPU clock (``time.process_time``), which a machine shared with
other jobs disturbs much less than the wall clock (threaded kernels: wall clock); ``--wall``
uses the wall clock throughout. The
whole simulation step (guidance + vehicles) is timed by ``bench_sim.py``.

    python benchmarks/bench_swarm.py
    python benchmarks/bench_swarm.py --sizes 1024 16384 --threads 1
"""

from __future__ import annotations

import argparse
import math
import time

import numba
import numpy as np

from usvswarm.guidance.interaction import _FASTMATH
from usvswarm.guidance.step import neighbour_state_for
from usvswarm.guidance.swarm import (
    SwarmParams,
    guidance_step,
    guidance_step_neighbours,
    interaction_sum_all_pairs,
    interaction_sum_cell_list,
    interaction_sum_cell_list_parallel,
)
from usvswarm.guidance.verlet import verlet_build, verlet_sum
from usvswarm.guidance.virtual_target import VirtualTargetParams

NEIGHBOURS = 30.0


@numba.njit(cache=True, parallel=True)
def _guidance_step_threaded(positions, velocities, headings, active, s_m, path_ds_m, path_x,
                            path_y, path_psi, land_index, resolution_m, current_en, vt_params,
                            swarm_params, nb):
    """``guidance_step_neighbours`` with its per-vehicle ``prange`` loops on all numba threads."""
    return guidance_step_neighbours(positions, velocities, headings, active, s_m, path_ds_m,
                                    path_x, path_y, path_psi, land_index, resolution_m,
                                    current_en, vt_params, swarm_params, nb, np.empty((0, 2)),
                                    np.empty((2, 0)))


def _limit_loop_py(positions, ptr, nbr, alpha, beta, two_eta, eps, out):
    """Per-core limit: one sqrt and one divide per listed pair, nothing else."""
    for i in range(positions.shape[0]):
        xi = positions[i, 0]
        yi = positions[i, 1]
        sx = 0.0
        sy = 0.0
        for k in range(ptr[i], ptr[i + 1]):
            j = nbr[k]
            dx = xi - positions[j, 0]
            dy = yi - positions[j, 1]
            d = math.sqrt(dx * dx + dy * dy)
            w = alpha - beta / max(d - two_eta, eps)
            sx -= dx * w
            sy -= dy * w
        out[i, 0] = sx
        out[i, 1] = sy


# One loop, compiled twice (not cached: numba's cache would not tell the two flag sets apart):
# plain numba (scalar IEEE) and with the kernel's fastmath flags (vectorised with gathers).
_limit_loop = numba.njit(_limit_loop_py)
_limit_loop_simd = numba.njit(fastmath=_FASTMATH, error_model="numpy")(_limit_loop_py)


def numpy_reference(positions, p: SwarmParams) -> np.ndarray:
    """Plain numpy O(N^2) S_i (all vehicles active, no coincident pairs)."""
    y = positions[:, None, :] - positions[None, :, :]
    d = np.sqrt((y**2).sum(-1))
    w = p.alpha - p.beta / np.maximum(d - 2 * p.eta_m, p.eps_m)
    w[(d > p.visibility_m) | (d < p.eps_m)] = 0.0
    return -(y * w[..., None]).sum(axis=1)


def swarm(n: int, p: SwarmParams, rng) -> np.ndarray:
    side = math.sqrt(n * math.pi * p.visibility_m**2 / NEIGHBOURS)
    return rng.uniform(0.0, side, (n, 2))


def neighbour_csr(positions, r):
    from scipy.spatial import cKDTree

    pairs = cKDTree(positions).query_pairs(r, output_type="ndarray")
    i = np.concatenate([pairs[:, 0], pairs[:, 1]])
    j = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.lexsort((j, i))
    i, j = i[order], j[order]
    ptr = np.zeros(positions.shape[0] + 1, np.int64)
    np.add.at(ptr, i + 1, 1)
    return np.cumsum(ptr), j.astype(np.int64)


CLOCK = time.process_time


def best_time(fn, min_total_s=0.2, max_repeats=200, clock=None) -> float:
    """Best time of repeated calls of ``fn`` (s), on ``CLOCK`` (or ``clock``)."""
    clock = clock or CLOCK
    fn()
    best = math.inf
    total = 0.0
    k = 0
    while (total < min_total_s and k < max_repeats) or k < 3:
        t0 = clock()
        fn()
        dt = clock() - t0
        best = min(best, dt)
        total += dt
        k += 1
    return best


def run_size(n, p: SwarmParams, rng, threads, numpy_max, allpairs_max) -> str:
    prm = p.as_array()
    pos = swarm(n, p, rng)
    act = np.ones(n, np.bool_)
    out = np.empty((n, 2))
    ptr, nbr = neighbour_csr(pos, p.visibility_m)
    npairs = max(nbr.shape[0], 1)
    lim_args = (pos, ptr, nbr, p.alpha, p.beta, 2 * p.eta_m, p.eps_m, out)
    t_lim = best_time(lambda: _limit_loop(*lim_args))
    t_simd = best_time(lambda: _limit_loop_simd(*lim_args))
    t_cell = best_time(lambda: interaction_sum_cell_list(pos, act, prm, out))
    ref = out.copy()
    vp = SwarmParams(visibility_m=p.visibility_m, neighbours="verlet")
    vprm = vp.as_array()
    nb = verlet_build(pos, act, vprm, neighbour_state_for(pos, vp))
    t_build = best_time(lambda: verlet_build(pos, act, vprm, nb), min_total_s=0.05)
    t_verlet = best_time(lambda: verlet_sum(pos, act, vprm, out, nb))
    if not np.allclose(out, ref, rtol=0, atol=1e-12 * max(1.0, np.abs(ref).max())):
        raise RuntimeError("Verlet list and cell list disagree")
    # threaded kernels: wall clock (the CPU clock adds up the threads)
    t_par = best_time(lambda: interaction_sum_cell_list_parallel(pos, act, prm, out),
                      clock=time.perf_counter)
    if not np.allclose(out, ref, rtol=0, atol=1e-9):
        raise RuntimeError("parallel and serial cell-list kernels disagree")
    all_s = np_s = f"{'-':>9}"
    if n <= allpairs_max:
        t_all = best_time(lambda: interaction_sum_all_pairs(pos, act, prm, out), min_total_s=0.05)
        all_s = f"{npairs / t_all / 1e6:8.1f}M"
    if n <= numpy_max:
        t_np = best_time(lambda: numpy_reference(pos, p), min_total_s=0.05)
        np_s = f"{npairs / t_np / 1e6:8.1f}M"
    zeros = np.zeros((n, 2))
    heads = np.zeros(n)
    path_x = np.linspace(0.0, 1000.0, 2001)
    path_y = np.zeros_like(path_x)
    land = np.full((2, 1, 1), -1, np.int64)
    cur = np.zeros((1, 2))
    vt = VirtualTargetParams().as_array()
    step_args = (pos, zeros, heads, act, 10.0, 0.5, path_x, path_y, path_y, land, 1.0, cur, vt,
                 SwarmParams(visibility_m=p.visibility_m).as_array())
    t_step_cell = best_time(lambda: guidance_step(*step_args))
    t_step = best_time(lambda: guidance_step_neighbours(*step_args, nb, np.empty((0, 2)),
                                                        np.empty((2, 0))))
    t_step_par = best_time(lambda: _guidance_step_threaded(*step_args, nb), clock=time.perf_counter)
    r_lim, r_simd = npairs / t_lim, npairs / t_simd
    r_cell, r_par, r_ver = npairs / t_cell, npairs / t_par, npairs / t_verlet
    return (f"{n:>6} {npairs:>9} {r_lim / 1e6:8.1f}M {r_simd / 1e6:8.1f}M {r_ver / 1e6:8.1f}M "
            f"{100 * r_ver / r_simd:5.0f}% {1e3 * t_build:8.2f} {r_cell / 1e6:8.1f}M "
            f"{100 * r_cell / r_lim:4.0f}% {100 * r_cell / r_simd:5.0f}% {r_par / 1e6:8.1f}M "
            f"{100 * r_par / (threads * r_lim):8.0f}% {all_s} {np_s} {1e3 * t_step:8.3f} "
            f"{1e3 * t_step_cell:9.3f} {1e3 * t_step_par:8.3f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 256, 1024, 4096, 16384])
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default: all)")
    ap.add_argument("--numpy-max", type=int, default=4096)
    ap.add_argument("--allpairs-max", type=int, default=16384)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--wall", action="store_true", help="time with the wall clock")
    args = ap.parse_args(argv)
    global CLOCK
    if args.wall:
        CLOCK = time.perf_counter
    if args.threads is not None:
        numba.set_num_threads(args.threads)
    threads = numba.get_num_threads()
    rng = np.random.default_rng(args.seed)
    p = SwarmParams(neighbours="cell-list")
    print(f"numba threads: {threads}; ~{NEIGHBOURS:.0f} neighbours within {p.visibility_m} m; "
          f"rates: in-range ordered pair interactions / s (M = 1e6); Verlet skin "
          f"{p.verlet_skin_m} m; {'wall' if args.wall else 'process CPU'} clock")
    print(f"{'N':>6} {'pairs':>9} {'limit':>9} {'lim_simd':>9} {'verlet':>9} {'%simd':>6} "
          f"{'build ms':>8} {'cell':>9} {'%lim':>5} {'%simd':>6} "
          f"{'cell_par':>9} {'%lim/core':>9} {'allpairs':>9} {'numpy':>9} {'step ms':>8} "
          f"{'step_cell':>9} {'step_par':>8}")
    for n in args.sizes:
        print(run_size(n, p, rng, threads, args.numpy_max, args.allpairs_max), flush=True)


if __name__ == "__main__":
    main()
