"""Plain A* on the padded flat grid for the length cost: buckets of ``f``, exact counts.

8-connected moves of length 1 or sqrt(2) cells and the octile heuristic ``h`` (exact in free
space, consistent). Two things make it cheap per node:

* **Exact costs.** A cost ``a + b sqrt(2)`` is kept as its two integer move counts, packed
  into the 8 bytes of the ``g`` buffer (``a + b << 32``); every ``f``/``g`` is rounded once
  from integers, so equal costs compare exactly equal.
* **A bucket queue instead of a heap.** The open list is a ring of buckets of width
  ``1/16`` cell in ``f``, each a LIFO list (O(1) push and pop; the last node pushed, the
  deepest, comes first, so in open water the search runs down one optimal path). With a
  consistent ``h`` a successor's ``f`` is at least its parent's and at most ``2 sqrt 2``
  more, so 64 buckets cover the open list. Within a bucket the order is not exact, so
  this is a label-correcting A*: a node whose ``g`` improves is reopened, and the search
  stops only when the lowest open bucket starts at or above the goal's ``g`` -- then no
  open node can lead to a cheaper path (``f`` is a lower bound), so the goal's ``g`` is the
  optimum, and the parent chain is an optimal path (every ``g`` on it is final, or the
  goal could still improve).

Touches only the cells it reaches: fast on open water, among scattered small obstacles and
in dense clutter, where jump-point search (:mod:`usvswarm.planning.jps`) spends its time
scanning and its heap.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["octile_astar_kernel"]

SQRT2 = math.sqrt(2.0)
_LOW = (1 << 32) - 1
_INV_WIDTH = 16.0  # buckets per cell of f
_NB = 64  # ring size: > 2 sqrt(2) * 16 + 2, a power of two
_RING = _NB - 1


@numba.njit(cache=True)
def _grow(pool):
    new = np.empty((2 * pool.shape[0], 2), dtype=pool.dtype)
    new[: pool.shape[0]] = pool
    return new


@numba.njit(cache=True)
def octile_astar_kernel(free, wp, start, goal, gcode, parent, stamp, base, pool, budget):
    """Label-correcting A* over the 8 moves with a bucket queue (see the module docstring).

    ``gcode`` (int64 view of the g buffer) holds packed move counts; ``pool`` (M, 2) int64
    rows ``[node, next]`` hold the bucket lists (grown when full). ``stamp`` is ``base``
    for an open node, ``base + 1`` once expanded with its current ``g``. The search gives
    up after ``budget`` expansions (< 0: no limit). Returns (status, g_goal cells-units,
    expanded, pool) with status 1 found, 0 no path, -1 budget spent.
    """
    gr, gc = goal // wp, goal % wp
    seen = base
    closed = base + 1
    offs = np.empty(8, dtype=np.int64)
    drs = np.empty(8, dtype=np.int64)
    dcs = np.empty(8, dtype=np.int64)
    k = 0
    for dr in range(-1, 2):
        for dc in range(-1, 2):
            if dr != 0 or dc != 0:
                offs[k] = dr * wp + dc
                drs[k] = dr
                dcs[k] = dc
                k += 1
    heads = np.full(_NB, -1, dtype=np.int64)
    free_head = -1  # recycled pool rows
    n_alloc = 0
    n_open = 0
    g_goal = np.inf

    stamp[start] = seen
    gcode[start] = 0
    parent[start] = start
    dr0 = abs(start // wp - gr)
    dc0 = abs(start % wp - gc)
    hd = min(dr0, dc0)
    cur = np.int64(((max(dr0, dc0) - hd) + hd * SQRT2) * _INV_WIDTH)  # current bucket
    pool[0, 0] = start
    pool[0, 1] = -1
    heads[cur & _RING] = 0
    n_alloc = 1
    n_open = 1
    expanded = 0
    while n_open > 0:
        if cur / _INV_WIDTH >= g_goal:
            break  # every open f >= g_goal: nothing can improve the goal
        slot = cur & _RING
        e = heads[slot]
        if e < 0:
            cur += 1
            continue
        heads[slot] = pool[e, 1]
        pool[e, 1] = free_head
        free_head = e
        n_open -= 1
        p = pool[e, 0]
        if stamp[p] == closed:
            continue  # a duplicate row of a node expanded with its current g
        code = gcode[p]
        a = code & _LOW
        b = code >> 32
        r = p // wp
        c = p % wp
        hr = abs(r - gr)
        hc = abs(c - gc)
        hd = min(hr, hc)
        fp = (a + max(hr, hc) - hd) + (b + hd) * SQRT2
        if np.int64(fp * _INV_WIDTH) != cur or fp >= g_goal:
            continue  # stale (its g improved into an earlier bucket) or useless
        if expanded == budget:
            return -1, np.inf, expanded, pool
        stamp[p] = closed
        expanded += 1
        for k in range(8):
            q = p + offs[k]
            if not free[q]:
                continue
            diag = drs[k] != 0 and dcs[k] != 0
            na = a + (0 if diag else 1)
            nb = b + (1 if diag else 0)
            ng = na + nb * SQRT2
            st = stamp[q]
            if st == seen or st == closed:
                old = gcode[q]
                if not ng < (old & _LOW) + (old >> 32) * SQRT2:
                    continue
            gcode[q] = na + (nb << 32)
            parent[q] = p
            if q == goal:
                stamp[q] = seen
                g_goal = ng
                continue
            hr = abs(r + drs[k] - gr)
            hc = abs(c + dcs[k] - gc)
            hd = min(hr, hc)
            f = (na + max(hr, hc) - hd) + (nb + hd) * SQRT2
            stamp[q] = seen  # (re)opened
            if f >= g_goal:
                continue
            if free_head >= 0:
                e = free_head
                free_head = pool[e, 1]
            else:
                if n_alloc == pool.shape[0]:
                    pool = _grow(pool)
                e = n_alloc
                n_alloc += 1
            slot = np.int64(f * _INV_WIDTH) & _RING
            pool[e, 0] = q
            pool[e, 1] = heads[slot]
            heads[slot] = e
            n_open += 1
    if g_goal < np.inf:
        return 1, g_goal, expanded, pool
    return 0, np.inf, expanded, pool
