"""Jump-point search on the padded flat grid: the exact octile optimum of the length cost.

Harabor & Grastien (2011) with corner cutting allowed (a diagonal move needs only its two
end cells traversable, the graph of :mod:`usvswarm.planning.cost`): straight and diagonal
scans skip the cells whose optimal paths are symmetric and stop at jump points (cells with
a forced neighbour, or the goal); A* with the octile heuristic runs over the jump points.
Fast where long walls bound wide open areas (coasts, mazes of rooms); each expansion scans
up to the next obstacle, so on open water or among small scattered obstacles a plain A*
(:mod:`usvswarm.planning.octile_astar`) is faster, see :mod:`usvswarm.planning.search_choice`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from usvswarm.planning.heap import heap_grow, heap_pop, heap_push

__all__ = ["jps_kernel", "octile"]

SQRT2 = math.sqrt(2.0)


@numba.njit(cache=True)
def _jump_straight(free, p, step, side, goal):
    """Scan from p (exclusive) by ``step`` (+-1: east/west, +-wp: south/north); jump point
    or -1. ``side`` is the offset to the cells beside the scan (wp across a row, 1 down a
    column): a blocked side cell with a free one beyond it forces a jump point."""
    n = p + step
    while True:
        if not free[n]:
            return -1
        if n == goal:
            return n
        if (free[n - side + step] and not free[n - side]) or (
            free[n + side + step] and not free[n + side]
        ):
            return n
        n += step


@numba.njit(cache=True)
def _jump_h(free, wp, p, dc, goal):
    """Scan east/west (dc = +-1) from p (exclusive); jump point or -1."""
    return _jump_straight(free, p, dc, wp, goal)


@numba.njit(cache=True)
def _jump_v(free, wp, p, dr, goal):
    """Scan north/south (dr = +-1) from p (exclusive); jump point or -1."""
    return _jump_straight(free, p, dr * wp, 1, goal)


@numba.njit(cache=True)
def _jump_d(free, wp, p, dr, dc, goal):
    """Scan diagonally (dr, dc) from p (exclusive); jump point or -1."""
    step = dr * wp + dc
    n = p + step
    while True:
        if not free[n]:
            return -1
        if n == goal:
            return n
        if (free[n + dr * wp - dc] and not free[n - dc]) or (
            free[n - dr * wp + dc] and not free[n - dr * wp]
        ):
            return n
        if _jump_h(free, wp, n, dc, goal) >= 0 or _jump_v(free, wp, n, dr, goal) >= 0:
            return n
        n += step


@numba.njit(cache=True)
def octile(dr, dc):
    """Octile distance (cells) of the displacement (dr, dc): max + (sqrt 2 - 1) min."""
    dr = abs(dr)
    dc = abs(dc)
    if dr > dc:
        return dr + (SQRT2 - 1.0) * dc
    return dc + (SQRT2 - 1.0) * dr


@numba.njit(cache=True)
def jps_kernel(free, wp, start, goal, g, parent, stamp, base, heap, budget):
    """Jump-point search, giving up after ``budget`` expansions (< 0: no limit). Returns
    (status, g_goal cells-units, expanded, heap), status 1 found, 0 no path, -1 budget spent."""
    gr, gc = goal // wp, goal % wp
    seen = base
    closed = base + 1
    stamp[start] = seen
    g[start] = 0.0
    parent[start] = start
    n = heap_push(heap, 0, octile(start // wp - gr, start % wp - gc), 0.0, start)
    expanded = 0
    dirs_r = np.empty(8, dtype=np.int64)
    dirs_c = np.empty(8, dtype=np.int64)
    while n > 0:
        p = np.int64(heap[0, 2])
        gp = heap[0, 1]
        n = heap_pop(heap, n)
        if stamp[p] == closed or gp > g[p]:
            continue
        stamp[p] = closed
        expanded += 1
        if p == goal:
            return 1, gp, expanded, heap
        if expanded > budget >= 0:
            return -1, np.inf, expanded, heap
        r, c = p // wp, p % wp
        # successors' directions (pruned by the incoming direction)
        m = 0
        if p == start:
            for dr in range(-1, 2):
                for dc in range(-1, 2):
                    if dr != 0 or dc != 0:
                        dirs_r[m] = dr
                        dirs_c[m] = dc
                        m += 1
        else:
            q = parent[p]
            qr, qc = q // wp, q % wp
            dr = (r > qr) - (r < qr)
            dc = (c > qc) - (c < qc)
            if dr != 0 and dc != 0:
                dirs_r[0], dirs_c[0] = dr, dc
                dirs_r[1], dirs_c[1] = 0, dc
                dirs_r[2], dirs_c[2] = dr, 0
                m = 3
                if not free[p - dc]:
                    dirs_r[m], dirs_c[m] = dr, -dc
                    m += 1
                if not free[p - dr * wp]:
                    dirs_r[m], dirs_c[m] = -dr, dc
                    m += 1
            elif dr == 0:
                dirs_r[0], dirs_c[0] = 0, dc
                m = 1
                if not free[p - wp]:
                    dirs_r[m], dirs_c[m] = -1, dc
                    m += 1
                if not free[p + wp]:
                    dirs_r[m], dirs_c[m] = 1, dc
                    m += 1
            else:
                dirs_r[0], dirs_c[0] = dr, 0
                m = 1
                if not free[p + 1]:
                    dirs_r[m], dirs_c[m] = dr, 1
                    m += 1
                if not free[p - 1]:
                    dirs_r[m], dirs_c[m] = dr, -1
                    m += 1
        for k in range(m):
            dr = dirs_r[k]
            dc = dirs_c[k]
            if dr == 0:
                jp = _jump_h(free, wp, p, dc, goal)
            elif dc == 0:
                jp = _jump_v(free, wp, p, dr, goal)
            else:
                jp = _jump_d(free, wp, p, dr, dc, goal)
            if jp < 0:
                continue
            st = stamp[jp]
            if st == closed:
                continue
            jr, jc = jp // wp, jp % wp
            ng = gp + octile(jr - r, jc - c)
            if st != seen or ng < g[jp]:
                stamp[jp] = seen
                g[jp] = ng
                parent[jp] = p
                if n == heap.shape[0]:
                    heap = heap_grow(heap)
                n = heap_push(heap, n, ng + octile(jr - gr, jc - gc), ng, jp)
    return 0, np.inf, expanded, heap


